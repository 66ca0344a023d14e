//! Issue 10: nothing another process does may stop the node or cut its recording.
//! Each test runs a real node against real Eclipse Cyclone DDS peers (PyPI
//! `cyclonedds`) and checks the recording with the independent reader (PyPI `mcap` +
//! `mcap-ros2-support`). They run one at a time (a lock): each starts several peers,
//! and on a 2-core machine running them together would measure the machine, not the
//! node.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use serde_json::Value;

static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("resilience");
    std::fs::create_dir_all(&dir).expect("tmp dir");
    let p = dir.join(name);
    let _ = std::fs::remove_file(&p);
    let _ = std::fs::remove_dir_all(&p);
    p
}

/// A node process, killed if the test panics before it stops it: a leaked node would
/// go on publishing on its domain into a later test that draws the same domain.
struct NodeProc(Option<Child>);

impl NodeProc {
    fn id(&self) -> u32 {
        self.0.as_ref().map_or(0, Child::id)
    }
    fn take(mut self) -> Child {
        self.0.take().expect("running")
    }
}

impl Drop for NodeProc {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn start_node(domain: u32, args: &[&str], env: &[(&str, &str)]) -> NodeProc {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_hypoid_dynamics"));
    cmd.args(["node", "--ros-args"])
        .args(args)
        .envs(common::node_env(domain))
        .env("RUST_LOG", "info,rustdds=error,rustdds::network::udp_listener=off,ros2_client=warn");
    for (k, v) in env {
        cmd.env(k, v);
    }
    NodeProc(Some(cmd.stdout(Stdio::null()).stderr(Stdio::piped()).spawn().expect("node")))
}

fn signal(pid: u32, sig: &str) {
    let _ = Command::new("kill").arg(format!("-{sig}")).arg(pid.to_string()).status();
}

/// Wait up to `limit` for the child to exit; then kill it. Exit code, log, and
/// how long it took.
fn wait_exit(mut child: Child, limit: Duration) -> (Option<i32>, String, Duration) {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if let Ok(Some(_)) = child.try_wait() {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let took = t0.elapsed();
    let _ = child.kill();
    let out = child.wait_with_output().expect("output");
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned(), took)
}

fn stop_node(node: NodeProc) -> (Option<i32>, String) {
    signal(node.id(), "INT");
    let (code, log, _) = wait_exit(node.take(), Duration::from_secs(20));
    (code, log)
}

/// The node's tick count from its shutdown line (`...: N ticks, ...`).
fn ticks(log: &str) -> u64 {
    log.lines()
        .find_map(|l| l.split("of model time: ").nth(1)?.split(" ticks").next()?.trim().parse().ok())
        .unwrap_or_else(|| panic!("no tick count in the log:\n{log}"))
}

/// `recorded N messages (B bytes of payload, D dropped) ...`: (N, D).
fn recorded(log: &str) -> (u64, u64) {
    let l = log.lines().find(|l| l.contains("recorded ") && l.contains("dropped)")).expect("recorded line");
    let n = l.split("recorded ").nth(1).and_then(|s| s.split(' ').next()).and_then(|s| s.parse().ok());
    let d = l.split(", ").nth(1).and_then(|s| s.split(' ').next()).and_then(|s| s.parse().ok());
    (n.expect("recorded count"), d.expect("dropped count"))
}

/// The independent reader's summary of a recording: a bag directory of one file (these
/// runs stay far below the 1 GiB split).
fn decode(bag: &Path) -> Value {
    let files = hypoid_bag::bag_dir::files(bag).expect("bag directory").files;
    assert_eq!(files.len(), 1, "{files:?}");
    common::read_bag(&files[0])
}

/// Blocks `[first_index, length]` are contiguous: each starts where the last ended.
fn assert_contiguous(blocks: &[(u64, u64)], what: &str) {
    assert!(blocks.len() > 10, "{what}: only {} waveform blocks", blocks.len());
    let mut gaps = vec![];
    for w in blocks.windows(2) {
        if w[1].0 != w[0].0 + w[0].1 {
            gaps.push((w[0].0 + w[0].1, w[1].0));
        }
    }
    assert!(gaps.is_empty(), "{what}: waveform gaps (expected index, got): {gaps:?}");
}

fn peer_blocks(r: &Value) -> Vec<(u64, u64)> {
    r["topics"]["waveform"]["blocks"]
        .as_array()
        .map(|a| a.iter().filter_map(|b| Some((b["first_index"].as_u64()?, b["length"].as_u64()?))).collect())
        .unwrap_or_default()
}

fn bag_blocks(d: &Value) -> Vec<(u64, u64)> {
    let mut b: Vec<(u64, u64)> = d["waveform"]
        .as_array()
        .map(|a| a.iter().filter_map(|x| Some((x[0].as_u64()?, x[1].as_u64()?))).collect())
        .unwrap_or_default();
    b.sort();
    b
}

/// The largest gap between consecutive mesh_force stamps the peer received, s.
fn largest_scalar_gap(r: &Value) -> f64 {
    let mut s = common::f64s(&r["topics"]["mesh_force"]["stamp"]);
    s.sort_by(f64::total_cmp);
    s.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max)
}

/// The bag holds every tick on every output topic, and a contiguous waveform.
fn assert_recording_complete(bag: &Path, log: &str) {
    let n = ticks(log);
    let d = decode(bag);
    for t in ["mesh_force", "pinion_bearing_force", "gear_bearing_force", "transmission_error"] {
        let c = d["topics"][format!("/hypoid_dynamics/{t}")]["count"].as_u64();
        assert_eq!(c, Some(n), "{t}: recorded vs ticks");
    }
    let blocks = bag_blocks(&d);
    assert_contiguous(&blocks, "recording");
    assert_eq!(blocks.first().map(|b| b.0), Some(0), "the recorded waveform starts at sample 0");
    let (_, dropped) = recorded(log);
    assert_eq!(dropped, 0, "record_dropped");
    eprintln!("measured: {n} ticks, all recorded; {} contiguous waveform blocks", blocks.len());
}

#[test]
fn stop_and_continue_twice_leaves_dds_working_and_the_recording_whole() {
    let _g = serial();
    let domain = common::free_domain();
    let bag = tmp("stop_continue");
    let bag_s = format!("record.path:={}", bag.display());
    let node = start_node(domain, &["-p", "record.enabled:=true", "-p", &bag_s], &[]);
    std::thread::sleep(Duration::from_secs(3));
    for _ in 0..2 {
        signal(node.id(), "STOP");
        std::thread::sleep(Duration::from_secs(2));
        signal(node.id(), "CONT");
        std::thread::sleep(Duration::from_secs(2));
    }
    // A peer started only now must discover the node and get a contiguous stream.
    let r = common::run_peer(
        domain,
        ["--node-fqn", "/hypoid_dynamics", "--wait-discovery", "15", "--duration", "3"],
        Duration::from_secs(60),
    );
    let (code, log) = stop_node(node);
    assert_eq!(code, Some(0), "{log}");
    let got = r["topics"]["mesh_force"]["count"].as_u64().unwrap_or(0);
    assert!(got > 1000, "the fresh peer received {got} mesh_force samples: {r}");
    assert_contiguous(&peer_blocks(&r), "fresh peer");
    // 0.15.1's two ways of dying on EINTR: the event loop's and discovery's.
    assert!(!log.contains("poll failed") && !log.contains("Failed in waiting of poll"), "{log}");
    assert_recording_complete(&bag, &log);
}

/// One healthy peer subscribes throughout while others (a) exit normally, (b) are
/// SIGKILLed, (c) never read and stop acknowledging, (d) are SIGSTOPped.
fn misbehaving_peers(record: bool) {
    let _g = serial();
    let domain = common::free_domain();
    let bag = tmp(if record { "misbehaving" } else { "unused" });
    let rec = if record { format!("record.path:={}", bag.display()) } else { "record.enabled:=false".into() };
    let node = start_node(domain, &["-p", &format!("record.enabled:={record}"), "-p", &rec], &[]);
    let healthy = common::spawn_peer(
        domain,
        ["--node-fqn", "/hypoid_dynamics", "--wait-discovery", "15", "--duration", "30", "--waveform-all"],
    );
    std::thread::sleep(Duration::from_secs(3));
    let mut stall = common::python_command("stall.py", domain);
    stall.args(["--domain", &domain.to_string(), "--duration", "45"]);
    let stall = common::PeerProcess::spawn(stall);
    let normal = common::spawn_peer(domain, ["--node-fqn", "/hypoid_dynamics", "--duration", "2"]);
    std::thread::sleep(Duration::from_secs(2));
    let killed = common::spawn_peer(domain, ["--node-fqn", "/hypoid_dynamics", "--duration", "40"]);
    let stopped = common::spawn_peer(domain, ["--node-fqn", "/hypoid_dynamics", "--duration", "40"]);
    std::thread::sleep(Duration::from_secs(3));
    signal(killed.id(), "KILL");
    signal(stopped.id(), "STOP");
    let (status, _, err) = normal.wait_output(Duration::from_secs(30));
    assert!(status.success(), "the normal peer: {err}");
    // The healthy peer runs on for > 20 s past the kill: beyond the dead peers' lease.
    let r = healthy.wait_json(Duration::from_secs(90));
    let (code, log) = stop_node(node);
    signal(stopped.id(), "CONT");
    drop((stall, killed, stopped));
    assert_eq!(code, Some(0), "{log}");
    let blocks = peer_blocks(&r);
    assert_contiguous(&blocks, "healthy peer");
    let gap = largest_scalar_gap(&r);
    let n = r["topics"]["mesh_force"]["count"].as_u64().unwrap_or(0);
    eprintln!(
        "measured: healthy peer got {n} mesh_force, {} waveform blocks, largest scalar gap {:.1} ms",
        blocks.len(),
        gap * 1e3
    );
    assert!(n > 20_000, "healthy peer got {n} mesh_force samples");
    assert!(gap <= 0.020, "healthy peer: a {:.1} ms gap in mesh_force", gap * 1e3);
    assert!(!log.contains("publish failed"), "{log}");
    if record {
        assert_recording_complete(&bag, &log);
    }
}

#[test]
fn misbehaving_peers_cost_a_healthy_peer_nothing_with_recording() {
    misbehaving_peers(true);
}

#[test]
fn misbehaving_peers_cost_a_healthy_peer_nothing_without_recording() {
    misbehaving_peers(false);
}

#[test]
fn dead_dds_ends_the_node_non_zero_with_the_recording_closed() {
    let _g = serial();
    let domain = common::free_domain();
    let bag = tmp("dds_dead");
    let bag_s = format!("record.path:={}", bag.display());
    // The vendored rustdds' test-only switch: its event loop exits after 3 s, as the
    // unpatched loop did on EINTR.
    let node = start_node(
        domain,
        &["-p", "record.enabled:=true", "-p", &bag_s],
        &[("RUSTDDS_TEST_FAULT_EXIT_EVENT_LOOP_MS", "3000")],
    );
    let (code, log, took) = wait_exit(node.take(), Duration::from_secs(30));
    // How long the node ran, in model time (its own count of ticks, from the shutdown
    // line): the loop never runs ahead of the wall clock (late ticks are skipped, not
    // caught up), so this stays within the wall time to the exit however loaded the
    // machine is, and a node that ran on after DDS died would pile up ticks here.
    let model_s: f64 = log
        .lines()
        .find_map(|l| l.split("shutting down after ").nth(1)?.split(" s of model time").next()?.trim().parse().ok())
        .unwrap_or_else(|| panic!("no model time in the shutdown line:\n{log}"));
    eprintln!(
        "measured: the node exited after {model_s:.3} s of model time, {took:.1?} of wall time \
         (DDS died at about 3 s), code {code:?}"
    );
    assert_eq!(code, Some(1), "{log}");
    assert!(model_s < (3 + 5) as f64, "exited only after {model_s:.3} s of model time: {log}");
    assert!(log.contains("watchdog") && log.contains("DDS is dead"), "{log}");
    // Closed with its summary: the strict independent reader reads it.
    let d = decode(&bag);
    let n = d["topics"]["/hypoid_dynamics/mesh_force"]["count"].as_u64().unwrap_or(0);
    assert!(n >= 2000, "{n} mesh_force recorded");
    assert_eq!(n, ticks(&log), "every tick recorded");
}

/// Run tests/peer/bad_cmd.py against a running node: its JSON report.
fn bad_commands(domain: u32, mode: &str) -> Value {
    let mut cmd = common::python_command("bad_cmd.py", domain);
    cmd.args(["--domain", &domain.to_string(), "--mode", mode]);
    common::PeerProcess::spawn(cmd).wait_json(Duration::from_secs(60))
}

fn diag_value(r: &Value, key: &str) -> String {
    r["diagnostics"][key].as_str().unwrap_or_else(|| panic!("no {key} in {r}")).to_string()
}

#[test]
fn malformed_commands_are_counted_and_their_warnings_throttled() {
    let _g = serial();
    let domain = common::free_domain();
    let node = start_node(domain, &["-p", "record.enabled:=false"], &[]);
    let r = bad_commands(domain, "malformed");
    let (code, log) = stop_node(node);
    assert_eq!(code, Some(0), "{log}");
    let sent = r["sent"].as_u64().unwrap_or(0);
    let counted: u64 = diag_value(&r, "malformed_commands").parse().unwrap_or(0);
    let warnings = log.lines().filter(|l| l.contains("malformed command")).count();
    eprintln!("measured: {sent} malformed commands sent, {counted} counted, {warnings} warning lines");
    assert_eq!(sent, 2000);
    assert!(counted >= 1000, "malformed_commands {counted} of {sent}");
    assert!(warnings <= 5, "{warnings} warning lines for {sent} bad commands");
    assert_eq!(diag_value(&r, "accepted_commands"), "0");
}

#[test]
fn a_writer_of_another_type_on_a_command_topic_is_not_taken() {
    // The writer is rustdds, which (unlike Cyclone) does not refuse a type mismatch
    // itself: only the node's own check stands between a Vector3 and a torque command.
    use rustdds::{DomainParticipantBuilder, QosPolicyBuilder, TopicKind};
    #[derive(serde::Serialize)]
    struct Vector3 {
        x: f64,
        y: f64,
        z: f64,
    }
    let _g = serial();
    let domain = common::free_domain();
    let node = start_node(domain, &["-p", "record.enabled:=false"], &[]);
    let peer =
        common::spawn_peer(domain, ["--node-fqn", "/hypoid_dynamics", "--wait-discovery", "15", "--duration", "5"]);
    let dp = DomainParticipantBuilder::new(domain as u16)
        .with_only_networks([std::net::IpAddr::from([127, 0, 0, 1])])
        .build()
        .expect("participant");
    let q = QosPolicyBuilder::new()
        .reliability(rustdds::policy::Reliability::Reliable { max_blocking_time: rustdds::Duration::from_millis(100) })
        .build();
    let t = dp
        .create_topic(
            "rt/hypoid_dynamics/cmd/input_torque".into(),
            "geometry_msgs::msg::dds_::Vector3_".into(),
            &q,
            TopicKind::NoKey,
        )
        .expect("topic");
    let w =
        dp.create_publisher(&q).expect("publisher").create_datawriter_no_key_cdr::<Vector3>(&t, None).expect("writer");
    // A count of writes, not a span of wall time: at least WRITES of them, 2 ms apart,
    // and for at least the 5 s the peer listens (so they overlap its run when
    // discovery is quick). The 60 s only bounds the wait on a loaded machine.
    const WRITES: u64 = 2000;
    let t0 = Instant::now();
    let mut sent = 0;
    while (sent < WRITES || t0.elapsed() < Duration::from_secs(5)) && t0.elapsed() < Duration::from_secs(60) {
        if w.write(Vector3 { x: 123.456, y: 0.0, z: 0.0 }, None).is_ok() {
            sent += 1;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let r = peer.wait_json(Duration::from_secs(60));
    let (code, log) = stop_node(node);
    assert_eq!(code, Some(0), "{log}");
    let last = &r["topics"]["diagnostics"]["last"]["status"][0]["values"];
    eprintln!("measured: {sent} Vector3 written on cmd/input_torque; node torque {}", last["pinion_torque_nm"]);
    assert!(sent >= WRITES, "only {sent} of {WRITES} written in 60 s");
    assert_eq!(last["accepted_commands"], "0", "{last}");
    let torque: f64 = last["pinion_torque_nm"].as_str().and_then(|s| s.parse().ok()).unwrap_or(f64::NAN);
    assert!((torque - 226.0).abs() < 1e-9, "the Vector3 became a torque command: {torque}");
}

#[test]
fn a_second_node_of_the_same_name_is_reported_loudly() {
    let _g = serial();
    let domain = common::free_domain();
    let a = start_node(domain, &["-p", "record.enabled:=false"], &[]);
    let b = start_node(domain, &["-p", "record.enabled:=false"], &[]);
    let r = common::run_peer(
        domain,
        ["--node-fqn", "/hypoid_dynamics", "--wait-discovery", "15", "--duration", "4"],
        Duration::from_secs(60),
    );
    let (ca, la) = stop_node(a);
    let (cb, lb) = stop_node(b);
    assert_eq!((ca, cb), (Some(0), Some(0)), "{la}\n{lb}");
    for log in [&la, &lb] {
        assert!(log.contains("another node named /hypoid_dynamics is in the graph"), "{log}");
    }
    let msgs = r["topics"]["diagnostics"]["messages_seen"].to_string();
    assert!(msgs.contains("another node named /hypoid_dynamics"), "diagnostics messages: {msgs}");
}

/// A twin that is SIGKILLed never withdraws its ros_discovery_info entry: the warning
/// must end once its participant's lease (3 s here) has run out, not stay for the
/// node's lifetime.
#[test]
fn a_killed_twin_stops_being_reported_once_its_lease_expires() {
    let _g = serial();
    let domain = common::free_domain();
    let a = start_node(domain, &["-p", "record.enabled:=false"], &[]);
    let mut twin = common::python_command("twin.py", domain);
    twin.args(["--domain", &domain.to_string(), "--lease", "3"]);
    let twin = common::PeerProcess::spawn(twin);
    let peer = ["--node-fqn", "/hypoid_dynamics", "--wait-discovery", "15", "--duration", "5"];
    let before = common::run_peer(domain, peer, Duration::from_secs(60));
    let dup = |r: &Value| {
        r["topics"]["diagnostics"]["last"]["status"][0]["values"]["duplicate_node_name"].as_str().map(str::to_string)
    };
    // The control: while the twin lives, the node reports it.
    assert_eq!(dup(&before).as_deref(), Some("true"), "twin not reported: {}", before["topics"]["diagnostics"]["last"]);
    signal(twin.id(), "KILL");
    let _ = twin.kill();
    // Lease 3 s, rustdds' participant clean-up every 2 s, the node's check every 1 s.
    std::thread::sleep(Duration::from_secs(8));
    let after = common::run_peer(domain, peer, Duration::from_secs(60));
    let (code, log) = stop_node(a);
    assert_eq!(code, Some(0), "{log}");
    assert_eq!(
        dup(&after).as_deref(),
        Some("false"),
        "twin still reported 8 s after its death: {}\n{log}",
        after["topics"]["diagnostics"]["last"]
    );
    let msgs = after["topics"]["diagnostics"]["messages_seen"].to_string();
    assert!(!msgs.contains("another node named"), "diagnostics messages after the twin's death: {msgs}");
}

/// Domains stay apart against a third-party DDS: the node on one domain and Cyclone
/// peers on it and on another, with stray datagrams relayed both ways between the two
/// domains (what reaches an unused discovery slot, 11, of one goes to participant 0's
/// port of the other). Both sides' announcements carry their domain id (Cyclone's
/// too: PID_DOMAIN_ID) and the node ignores another domain's, so the peer across gets
/// nothing while the peer on the node's domain (the control) gets the stream.
#[test]
fn stray_datagrams_from_another_domain_cross_nothing_to_cyclone() {
    let _g = serial();
    let (d1, d2) = (common::free_domain(), common::free_domain());
    let port = |d: u32, slot: u32| (7400 + 250 * d + 10 + 2 * slot) as u16;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let relays: Vec<_> = [(d1, d2), (d2, d1)]
        .into_iter()
        .map(|(from, to)| {
            let sock = std::net::UdpSocket::bind(("127.0.0.1", port(from, 11))).expect("relay port");
            sock.set_read_timeout(Some(Duration::from_millis(50))).expect("timeout");
            let stop = stop.clone();
            std::thread::spawn(move || {
                let (mut buf, mut n) = (vec![0u8; 65536], 0u64);
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    if let Ok((len, _)) = sock.recv_from(&mut buf) {
                        if sock.send_to(&buf[..len], ("127.0.0.1", port(to, 0))).is_ok() {
                            n += 1;
                        }
                    }
                }
                n
            })
        })
        .collect();
    // The peer across first, so that it holds participant 0 of its domain (the relay's
    // target) before anything arrives.
    let across = common::spawn_peer(d2, ["--node-fqn", "/hypoid_dynamics", "--wait-discovery", "8", "--duration", "4"]);
    std::thread::sleep(Duration::from_millis(500));
    let node = start_node(d1, &["-p", "record.enabled:=false"], &[]);
    let same = common::spawn_peer(d1, ["--node-fqn", "/hypoid_dynamics", "--wait-discovery", "8", "--duration", "4"]);
    let a = across.wait_json(Duration::from_secs(60));
    let s = same.wait_json(Duration::from_secs(60));
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let n: Vec<u64> = relays.into_iter().map(|t| t.join().unwrap_or(0)).collect();
    let _ = stop_node(node);
    let count = |r: &Value| -> u64 {
        ["mesh_force", "waveform", "diagnostics"].iter().map(|t| r["topics"][t]["count"].as_u64().unwrap_or(0)).sum()
    };
    let (ca, cs) = (count(&a), count(&s));
    eprintln!(
        "measured: {} datagrams relayed from domain {d1} to {d2}, {} back; peer on {d2} got {ca} messages, peer on {d1} (control) {cs}",
        n[0], n[1]
    );
    assert!(n[0] > 0 && n[1] > 0, "the relay must carry datagrams both ways ({n:?})");
    assert!(cs > 100, "control: the peer on the node's domain got {cs}");
    assert_eq!(ca, 0, "messages crossed from domain {d1} to a Cyclone peer on {d2}");
}
