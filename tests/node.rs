//! The node against a real third-party DDS peer: Eclipse Cyclone DDS (PyPI `cyclonedds`)
//! driven by tests/peer/peer.py. Each test uses its own ROS_DOMAIN_ID and keeps
//! discovery on loopback, so they run in parallel without crosstalk.

mod common;

use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

use hypoid_config as config;
use hypoid_model::dynamics::GearPair;
use serde_json::Value;

/// The node as a child process, killed (SIGINT first) when dropped.
struct Node(common::NodeProcess);

impl Node {
    fn start(domain: u32, ros_args: &[&str]) -> Node {
        Node(common::NodeProcess::spawn(domain, &[&["node", "--ros-args"][..], ros_args].concat()))
    }

    /// As `ros2 run` and launch_ros start it: `hypoid_dynamics --ros-args ...`.
    fn start_as_ros2_run(domain: u32, ros_args: &[&str]) -> Node {
        Node(common::NodeProcess::spawn(domain, &[&["--ros-args"][..], ros_args].concat()))
    }

    /// SIGINT, then wait: the exit status and the node's log.
    fn stop(self) -> (Option<i32>, String) {
        self.0.stop()
    }
}

fn lambda1(torque: f64) -> f64 {
    let pair = GearPair::new(&config::default_params().expect("params")).expect("geometry");
    pair.mesh.at_torque(torque).lambda1
}

fn col(v: &Value, topic: &str, field: &str) -> Vec<f64> {
    common::f64s(&v["topics"][topic][field])
}

/// Samples of mesh_force (t ≥ t_from) from the peer's report.
fn mesh_after(r: &Value, t_from: f64) -> (Vec<f64>, Vec<f64>) {
    let t = col(r, "mesh_force", "t");
    let f = col(r, "mesh_force", "force");
    let s = col(r, "mesh_force", "static_force");
    let keep: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= t_from).collect();
    (keep.iter().map(|&i| f[i]).collect(), keep.iter().map(|&i| s[i]).collect())
}

/// Dominant frequency (Hz) of a signal (mean removed) and the bin width.
fn dominant_frequency(x: &[f64], rate: f64) -> (f64, f64) {
    use rustfft::{num_complex::Complex, FftPlanner};
    let n = x.len();
    let mean = x.iter().sum::<f64>() / n as f64;
    // Hann window: leakage from the start-up transient must not hide the peak.
    let mut buf: Vec<Complex<f64>> = x
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let w = 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / n as f64).cos();
            Complex::new((v - mean) * w, 0.0)
        })
        .collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    let k = (1..n / 2).max_by(|&a, &b| buf[a].norm().total_cmp(&buf[b].norm())).unwrap_or(0);
    (k as f64 * rate / n as f64, rate / n as f64)
}

#[test]
fn interoperates_with_cyclone_dds() {
    let domain = common::free_domain();
    let node = Node::start(domain, &["-p", "record.enabled:=false"]);
    // Mesh frequency 340 Hz, near mode 3 (the fundamental dominates; at 400 Hz the
    // second harmonic would excite mode 7 and dominate instead).
    let (speed, torque) = (213.6, 300.0);
    let r = common::run_peer(
        domain,
        [
            "--node-fqn",
            "/hypoid_dynamics",
            "--wait-discovery",
            "15",
            "--duration",
            "4",
            "--speed",
            &speed.to_string(),
            "--torque",
            &torque.to_string(),
            "--nan-at",
            "1.0",
            "--param-at",
            "3.0",
            "--get-param",
            "limits.max_speed",
            "--set-param",
            "limits.max_speed=600",
            "--set-param",
            "publish_rate_hz=10",
        ],
        Duration::from_secs(90),
    );
    let (code, log) = node.stop();
    assert_eq!(code, Some(0), "node exit; log:\n{log}");
    assert_eq!(r["discovery"]["complete"], true, "{}", r["discovery"]);

    // The node is listed in ros_discovery_info.
    let seen = r["nodes_seen"].as_array().cloned().unwrap_or_default();
    assert!(seen.iter().any(|n| n == "/hypoid_dynamics"), "nodes seen: {seen:?}");

    // Mean mesh force = W0 of the commanded torque (after the step's transient).
    let (f, w0s) = mesh_after(&r, 1.5);
    assert!(f.len() > 1000, "mesh_force samples after 1.5 s: {}", f.len());
    let w0 = torque / lambda1(torque);
    let mean = f.iter().sum::<f64>() / f.len() as f64;
    eprintln!("measured: mean mesh force {mean:.3} N vs W0 {w0:.3} N ({:+.4} %)", 100.0 * (mean - w0) / w0);
    assert!((mean - w0).abs() < 0.01 * w0, "mean mesh force {mean} vs W0 {w0}");
    assert!(w0s.iter().all(|s| (s - w0).abs() < 1e-6 * w0), "static_force is W0");

    // Waveform: contiguous blocks; its mesh force's dominant frequency is the mesh
    // frequency 10·Ω/2π within one FFT bin.
    let blocks = r["topics"]["waveform"]["blocks"].as_array().cloned().unwrap_or_default();
    assert!(blocks.len() > 100, "waveform blocks: {}", blocks.len());
    for w in blocks.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert_eq!(
            b["first_index"].as_u64(),
            a["first_index"].as_u64().zip(a["length"].as_u64()).map(|(i, l)| i + l),
            "blocks must be contiguous"
        );
    }
    let rate = blocks[0]["sample_rate"].as_f64().unwrap_or(0.0);
    assert_eq!(rate, 25600.0);
    let tail: Vec<f64> = blocks.iter().rev().take(128).rev().flat_map(|b| common::f64s(&b["mesh_force"])).collect();
    let (fdom, bin) = dominant_frequency(&tail, rate);
    let fmesh = 10.0 * speed / std::f64::consts::TAU;
    eprintln!(
        "measured: waveform dominant {fdom:.3} Hz vs mesh {fmesh:.3} Hz (bin {bin:.3} Hz), {} blocks",
        blocks.len()
    );
    assert!((fdom - fmesh).abs() <= bin, "dominant {fdom} Hz vs mesh {fmesh} Hz (bin {bin} Hz)");

    // The NaN command was rejected, counted, and outputs went on.
    let nan_t = r["commands"]["nan_t"].as_f64().expect("nan sent");
    let t = col(&r, "mesh_force", "t");
    assert!(t.iter().any(|&x| x > nan_t + 2.0), "outputs after the NaN");
    let speeds = col(&r, "mesh_force", "pinion_speed");
    assert!(speeds.iter().all(|s| s.is_finite()));
    let last = &r["topics"]["diagnostics"]["last"]["status"][0]["values"];
    let rejected: f64 = last["rejected_speed_commands"].as_str().and_then(|s| s.parse().ok()).unwrap_or(0.0);
    assert!(rejected >= 1.0, "diagnostics: {last}");
    for key in ["real_time_factor", "tick_compute_p99_us", "overruns", "contact_separated_fraction", "solver_health"] {
        assert!(last.get(key).is_some(), "diagnostics lacks {key}: {last}");
    }

    // Bearing forces as WrenchStamped with their frames; TE relative = dynamic − static.
    assert_eq!(r["topics"]["pinion_bearing_force"]["frame_id"][0], "hypoid_dynamics/pinion_bearing");
    assert_eq!(r["topics"]["gear_bearing_force"]["frame_id"][0], "hypoid_dynamics/gear_bearing");
    assert!(col(&r, "pinion_bearing_force", "fy").iter().any(|v| v.abs() > 100.0));
    let (d, l, rel) = (
        col(&r, "transmission_error", "dynamic"),
        col(&r, "transmission_error", "loaded_static"),
        col(&r, "transmission_error", "relative"),
    );
    assert!(!d.is_empty() && (0..d.len()).all(|i| (rel[i] - (d[i] - l[i])).abs() < 1e-15));

    // Parameters through the standard services.
    let p = &r["params"];
    assert_eq!(p["get_before"]["limits.max_speed"].as_f64(), Some(1000.0), "{p}");
    assert_eq!(p["set"]["limits.max_speed"]["successful"], true, "{p}");
    assert_eq!(p["get"]["limits.max_speed"].as_f64(), Some(600.0), "{p}");
    assert_eq!(p["set"]["publish_rate_hz"]["successful"], false, "{p}");
    assert!(p["set"]["publish_rate_hz"]["reason"].as_str().unwrap_or("").contains("start-up"), "{p}");
}

#[test]
fn params_file_and_overrides_change_behaviour() {
    let domain = common::free_domain();
    let file = common::write_tmp(
        "node_params.yaml",
        "hypoid_dynamics:\n  ros__parameters:\n    publish_rate_hz: 200.0\n    initial_torque: 113.0\n",
    );
    let file_s = file.display().to_string();
    let node =
        Node::start(domain, &["--params-file", &file_s, "-p", "record.enabled:=false", "-p", "initial_speed:=300.0"]);
    let r = common::run_peer(
        domain,
        ["--node-fqn", "/hypoid_dynamics", "--wait-discovery", "15", "--duration", "3"],
        Duration::from_secs(60),
    );
    let (code, log) = node.stop();
    assert_eq!(code, Some(0), "{log}");
    // The rate from the header stamps (one per tick, model time): what the parameter
    // sets, independent of when a loaded machine lets the peer take the samples.
    let mut st = col(&r, "mesh_force", "stamp");
    st.sort_by(f64::total_cmp);
    assert!(st.len() > 100, "{} samples", st.len());
    let mut dt: Vec<f64> = st.windows(2).map(|w| w[1] - w[0]).collect();
    dt.sort_by(f64::total_cmp);
    let median = dt[dt.len() / 2];
    assert!((1.0 / median - 200.0).abs() < 0.5, "publish rate from the file: {} Hz", 1.0 / median);
    let s = col(&r, "mesh_force", "static_force");
    let w0 = 113.0 / lambda1(113.0);
    assert!(s.iter().all(|x| (x - w0).abs() < 1e-6 * w0), "initial_torque from the file");
    let sp = col(&r, "mesh_force", "pinion_speed");
    assert!(sp.iter().all(|x| (x - 300.0).abs() < 1e-9), "initial_speed from -p");
}

#[test]
fn namespace_and_node_remaps_with_the_time_varying_model() {
    let domain = common::free_domain();
    let node = Node::start(
        domain,
        &["-r", "__ns:=/bench", "-r", "__node:=axle", "-p", "record.enabled:=false", "-p", "model:=nltv"],
    );
    let r = common::run_peer(
        domain,
        // Drive at 200 N·m, then coast at −200 N·m (the coast flank takes the load).
        ["--node-fqn", "/bench/axle", "--wait-discovery", "15", "--duration", "2.5", "--torque", "200"]
            .into_iter()
            .chain(["--torque-at", "1.0=-200"]),
        Duration::from_secs(60),
    );
    let (code, log) = node.stop();
    assert_eq!(code, Some(0), "{log}");
    assert!(r["topics"]["mesh_force"]["count"].as_u64().unwrap_or(0) > 100, "{}", r["discovery"]);
    let seen = r["nodes_seen"].as_array().cloned().unwrap_or_default();
    assert!(seen.iter().any(|n| n == "/bench/axle"), "{seen:?}");
    // NLTV: W0 = T1/λy(1)(φ) follows the mesh phase; the mean force still carries the torque.
    let tq = col(&r, "mesh_force", "pinion_torque");
    let last = tq.last().copied().unwrap_or(0.0);
    let keep =
        |v: Vec<f64>| -> Vec<f64> { v.into_iter().zip(&tq).filter(|(_, t)| **t == last).map(|(x, _)| x).collect() };
    let w0 = keep(col(&r, "mesh_force", "static_force"));
    let f = keep(col(&r, "mesh_force", "force"));
    assert!(w0.len() > 100, "samples at the last torque {last}: {}", w0.len());
    assert_eq!(last, -200.0, "the coast command was accepted");
    assert!(w0.iter().all(|&x| x < 0.0), "coast: static force negative along the drive line");
    let contact = keep(col(&r, "mesh_force", "contact"));
    let back = contact.iter().filter(|&&c| c == 2.0).count() as f64 / contact.len() as f64;
    assert!(back > 0.9, "coast flank engaged (BACK_SIDE) {back}");
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let (lo, hi) = w0.iter().fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(hi - lo > 0.01 * mean(&w0), "static_force should vary with the mesh phase in NLTV: {lo}..{hi}");
    assert!((mean(&f) / mean(&w0) - 1.0).abs() < 0.05, "mean force {} vs mean W0 {}", mean(&f), mean(&w0));
}

/// `ros2 bag play --clock` and rclcpp's `ClockQoS` publish /clock best effort, keep
/// last 1: the node must follow it (a reliable /clock reader matched nothing of it).
#[test]
fn follows_a_best_effort_sim_time_clock() {
    follows_sim_time_from_clock("best_effort");
}

/// A reliable /clock (what some simulators offer) drives the node too.
#[test]
fn follows_a_reliable_sim_time_clock() {
    follows_sim_time_from_clock("reliable");
}

fn follows_sim_time_from_clock(clock_qos: &str) {
    let domain = common::free_domain();
    let node = Node::start(domain, &["-p", "use_sim_time:=true", "-p", "record.enabled:=false"]);
    // /clock at 200 Hz running at half speed from t = 1000 s.
    let r = common::run_peer(
        domain,
        [
            "--node-fqn",
            "/hypoid_dynamics",
            "--wait-discovery",
            "15",
            "--duration",
            "3",
            "--clock-hz",
            "200",
            "--clock-start",
            "1000",
            "--clock-scale",
            "0.5",
            "--clock-qos",
            clock_qos,
        ],
        Duration::from_secs(60),
    );
    let (code, log) = node.stop();
    assert_eq!(code, Some(0), "{log}");
    // ros2-client's own /clock reader has the right type now (vendor/ros2-client):
    // no "Inconsistent topic update ... Clock_ ... Time_" from rustdds.
    assert!(!log.contains("Inconsistent topic"), "{log}");
    let stamps = col(&r, "mesh_force", "stamp");
    assert!(stamps.len() > 100, "mesh_force under sim time: {}", stamps.len());
    let (lo, hi) = (stamps.iter().cloned().fold(f64::INFINITY, f64::min), stamps.iter().cloned().fold(0.0, f64::max));
    assert!(lo >= 1000.0 && hi <= 1002.0, "stamps follow /clock: {lo}..{hi}");
    // Half-speed clock: the node ticks once per 1 ms of /clock time, not of wall time.
    // Checked on stamps and counts rather than messages per wall second, which a loaded
    // machine bends. (1) Model time is /clock time: the stamps step 1 ms a tick.
    let mut st = stamps.clone();
    st.sort_by(f64::total_cmp);
    let mut dt: Vec<f64> = st.windows(2).map(|w| w[1] - w[0]).collect();
    dt.sort_by(f64::total_cmp);
    let median = dt[dt.len() / 2];
    assert!((median - 1e-3).abs() < 1e-6, "one tick per ms of /clock time: median stamp step {median} s");
    // (2) Never ahead of the clock: the peer sends 1000 + 0.5·t at its time t, so a
    // message it received at t carries at most that stamp, however late either process
    // ran. A node ticking on its wall clock from the first /clock would be at about
    // 1000 + t.
    let t = col(&r, "mesh_force", "t");
    assert_eq!(t.len(), stamps.len(), "one receive time per stamp");
    let ahead = stamps.iter().zip(&t).map(|(s, t)| s - (1000.0 + 0.5 * t)).fold(f64::MIN, f64::max);
    eprintln!(
        "measured: {} ticks, stamps {lo:.3}..{hi:.3} s, median step {:.6} s, stamp - /clock sent by its receipt <= {:+.4} s",
        st.len(),
        median,
        ahead
    );
    assert!(ahead <= 1e-6, "a stamp {ahead:.6} s ahead of the /clock sent by the time it was received");
    // (3) It followed the clock: at least 500 ticks (0.5 s) of the 1.5 s of /clock sent.
    assert!(st.len() >= 500, "{} ticks of /clock time received ({lo}..{hi})", st.len());
}

#[test]
fn broken_params_file_exits_2() {
    let file: PathBuf =
        common::write_tmp("broken_node.yaml", "/**:\n  ros__parameters:\n    limits: {max_speed: -5.0}\n");
    let out = Command::new(env!("CARGO_BIN_EXE_hypoid_dynamics"))
        .args(["node", "--ros-args", "--params-file"])
        .arg(&file)
        .envs(common::node_env(0))
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("limits.max_speed") && err.contains("must be > 0"), "{err}");
    let out = Command::new(env!("CARGO_BIN_EXE_hypoid_dynamics"))
        .args(["node", "--ros-args", "-p", "sample_rate_hz:=fast"])
        .envs(common::node_env(0))
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn lowering_a_limit_at_run_time_clamps_the_running_command() {
    let domain = common::free_domain();
    let node = Node::start(domain, &["-p", "record.enabled:=false"]);
    let r = common::run_peer(
        domain,
        [
            "--node-fqn",
            "/hypoid_dynamics",
            "--wait-discovery",
            "15",
            "--duration",
            "3",
            "--set-param",
            "limits.max_torque=100.0",
            "--param-at",
            "1.0",
        ],
        Duration::from_secs(60),
    );
    let (code, log) = node.stop();
    assert_eq!(code, Some(0), "{log}");
    assert_eq!(r["params"]["set"]["limits.max_torque"]["successful"], true, "{}", r["params"]);
    let tq = col(&r, "mesh_force", "pinion_torque");
    assert_eq!(tq.first().copied(), Some(226.0), "starts at initial_torque");
    assert_eq!(tq.last().copied(), Some(100.0), "ends clamped to the new limit");
    assert!(log.contains("clamped to 100 N·m"), "{log}");
}

#[test]
fn without_clock_the_node_says_it_waits() {
    let domain = common::free_domain();
    let node = Node::start(domain, &["-p", "use_sim_time:=true", "-p", "record.enabled:=false"]);
    let r = common::run_peer(
        domain,
        ["--node-fqn", "/hypoid_dynamics", "--wait-discovery", "15", "--duration", "2.5"],
        Duration::from_secs(60),
    );
    let (code, log) = node.stop();
    assert_eq!(code, Some(0), "{log}");
    assert!(log.contains("waiting for /clock"), "{log}");
    let msgs = r["topics"]["diagnostics"]["messages_seen"].to_string();
    assert!(msgs.contains("use_sim_time: waiting for /clock"), "diagnostics: {msgs}");
    assert_eq!(r["topics"]["mesh_force"]["count"].as_u64(), Some(0), "no model time passes");
}

/// What rclcpp puts on /rosout, the node puts there: the start-up INFO and the WARN
/// for a rejected NaN command reach a Cyclone /rosout reader as rcl_interfaces/msg/Log
/// with rclcpp's logger name (`bench.axle` for /bench/axle), the source file and line,
/// and a wall-clock stamp. Started as `ros2 run`/launch_ros start executables.
#[test]
fn logs_reach_rosout_as_rclcpp_sends_them() {
    let domain = common::free_domain();
    // `--log-level info`: the tests' RUST_LOG keeps INFO off otherwise.
    let node = Node::start_as_ros2_run(
        domain,
        &["-r", "__ns:=/bench", "-r", "__node:=axle", "--log-level", "info", "-p", "record.enabled:=false"],
    );
    let mut peer = common::python_command("rosout.py", domain);
    peer.args(["--domain", &domain.to_string(), "--node-fqn", "/bench/axle", "--duration", "3"]);
    let r = common::PeerProcess::spawn(peer).wait_json(Duration::from_secs(60));
    let (code, log) = node.stop();
    assert_eq!(code, Some(0), "{log}");
    let logs = r["logs"].as_array().cloned().unwrap_or_default();
    let ours: Vec<&Value> = logs.iter().filter(|l| l["name"] == "bench.axle").collect();
    let find = |level: u64, needle: &str| {
        ours.iter().find(|l| l["level"] == level && l["msg"].as_str().is_some_and(|m| m.contains(needle))).copied()
    };
    let start = find(20, "node /bench/axle on ROS_DOMAIN_ID")
        .unwrap_or_else(|| panic!("no start-up INFO on /rosout: {logs:?}"));
    let nan = find(30, "rejected torque command NaN")
        .unwrap_or_else(|| panic!("no WARN for the NaN command on /rosout: {logs:?}"));
    for l in [start, nan] {
        assert!(l["file"].as_str().is_some_and(|f| f.ends_with(".rs")), "file: {l}");
        assert!(l["line"].as_u64().is_some_and(|n| n > 0), "line: {l}");
        assert!(l["function"].as_str().is_some_and(|f| f.starts_with("hypoid_node")), "function: {l}");
    }
    // Wall-clock stamps, as rcutils logging stamps records: the WARN after the command.
    let sent = r["nan_sent_wall"].as_f64().unwrap_or(f64::NAN);
    let stamp = nan["stamp"].as_f64().unwrap_or(f64::NAN);
    assert!(stamp >= sent - 0.01 && stamp < sent + 5.0, "WARN stamped {stamp}, NaN sent at {sent}");
    // The same lines went to stderr.
    assert!(log.contains("rejected torque command NaN"), "{log}");
    // No DDS library chatter on /rosout (rclcpp leaves external libraries' logs off it).
    assert!(ours.iter().all(|l| l["function"].as_str().is_some_and(|f| f.starts_with("hypoid"))), "{ours:?}");
}

/// `--disable-rosout-logs` keeps records off /rosout and `--disable-stdout-logs` off
/// stderr, as rcl's switches do; `-e/--enclave` is accepted with a warning.
#[test]
fn rcl_logging_switches_and_enclave_are_taken() {
    let domain = common::free_domain();
    let node = Node::start_as_ros2_run(
        domain,
        &["--disable-rosout-logs", "-e", "/hypoid", "--log-level", "info", "-p", "record.enabled:=false"],
    );
    let mut peer = common::python_command("rosout.py", domain);
    peer.args(["--domain", &domain.to_string(), "--duration", "2"]);
    let r = common::PeerProcess::spawn(peer).wait_json(Duration::from_secs(60));
    let (code, log) = node.stop();
    assert_eq!(code, Some(0), "{log}");
    let ours = r["logs"].as_array().map(|a| a.iter().filter(|l| l["name"] == "hypoid_dynamics").count());
    assert_eq!(ours, Some(0), "records on /rosout despite --disable-rosout-logs: {r}");
    assert!(log.contains("rejected torque command NaN") && log.contains("--enclave `/hypoid`"), "{log}");
    assert!(log.contains("ROS_DOMAIN_ID"), "no start-up INFO on stderr: {log}");
    let quiet = Node::start_as_ros2_run(
        domain,
        &["--disable-stdout-logs", "--log-level", "info", "-p", "record.enabled:=false"],
    );
    std::thread::sleep(Duration::from_millis(1500));
    let (code, log) = quiet.stop();
    assert_eq!(code, Some(0), "{log}");
    assert!(!log.contains("ROS_DOMAIN_ID"), "start-up INFO on stderr despite --disable-stdout-logs: {log}");
}

/// A params file shared by a whole launch: keys of other nodes under `/**` are ignored
/// with one warning listing them (rclcpp ignores overrides of undeclared parameters);
/// under the node's own name an unknown key still stops it (exit 2), naming the key.
#[test]
fn a_shared_params_file_warns_where_the_nodes_own_section_refuses() {
    let shared = common::write_tmp(
        "shared_launch.yaml",
        "/**:\n  ros__parameters:\n    camera_fps: 30\n    lidar.rate: 10\n/*/hypoid_dynamics:\n  ros__parameters:\n    publish_rate_hz: 500.0\n",
    );
    let domain = common::free_domain();
    let file = shared.to_string_lossy().into_owned();
    let node = Node::start_as_ros2_run(domain, &["-r", "__ns:=/bench", "--params-file", &file, "--log-level", "info"]);
    std::thread::sleep(Duration::from_millis(1500));
    let (code, log) = node.stop();
    assert_eq!(code, Some(0), "{log}");
    let warn: Vec<&str> = log.lines().filter(|l| l.contains("ignoring 2 parameter(s)")).collect();
    assert_eq!(warn.len(), 1, "one warning: {log}");
    assert!(warn[0].contains("camera_fps") && warn[0].contains("lidar.rate"), "{}", warn[0]);
    // `/*/hypoid_dynamics` matched /bench/hypoid_dynamics.
    assert!(log.contains("500 Hz topics"), "{log}");
    let own =
        common::write_tmp("own_section.yaml", "/bench/hypoid_dynamics:\n  ros__parameters:\n    camera_fps: 30\n");
    let out = Command::new(env!("CARGO_BIN_EXE_hypoid_dynamics"))
        .args(["--ros-args", "-r", "__ns:=/bench", "--params-file"])
        .arg(&own)
        .envs(common::node_env(domain))
        .output()
        .expect("run");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("camera_fps") && err.contains("unknown parameter"), "{err}");
}

/// Outputs are stamped after their cause, also when a sensor bank takes long to build:
/// the first mesh_force that carries a commanded torque is stamped no earlier than the
/// command was written (it was 50–313 ms earlier with benches/sensors_8x20.yaml, whose
/// bank took that long to build after the model clock had started).
#[test]
fn a_command_is_stamped_after_it_was_written_with_sensors() {
    let domain = common::free_domain();
    let params = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/sensors_8x20.yaml");
    let node = Node::start(domain, &["--params-file", params, "-p", "record.enabled:=false"]);
    let r = common::run_peer(
        domain,
        [
            "--wait-discovery",
            "20",
            "--duration",
            "3.5",
            "--torque",
            "226",
            "--torque-step-at",
            "1.0",
            "--torque-step-to",
            "300",
            "--torque-step-count",
            "4",
            "--torque-step-period",
            "0.5",
        ],
        Duration::from_secs(90),
    );
    let (code, log) = node.stop();
    assert_eq!(code, Some(0), "{log}");
    let t0_wall = r["t0_wall"].as_f64().expect("t0_wall");
    let events = r["latency"]["events"].as_array().cloned().unwrap_or_default();
    let leads: Vec<f64> =
        events.iter().filter_map(|e| Some(e["stamp"].as_f64()? - (t0_wall + e["cmd_t"].as_f64()?))).collect();
    eprintln!("measured: stamp of the first output − command write time: {leads:?} s");
    assert!(leads.len() >= 3, "the node echoed {} of 4 torque steps: {events:?}", leads.len());
    // 2 ms for relating the peer's monotonic clock to the wall clock.
    let earliest = leads.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(earliest >= -0.002, "an output stamped {:.1} ms before the command that caused it", -earliest * 1e3);
}

/// Run-time limits are bounded by the model's range: `set_parameters` refuses
/// `limits.max_speed` = 1e300 (it was accepted, and a speed command of 1e300 then failed
/// the solver every tick) and `use_sim_time` (read at start-up; it answered success and
/// changed nothing), saying why; a 1e300 command is rejected and printed in short form.
#[test]
fn run_time_limits_and_start_up_parameters_are_refused_with_reasons() {
    let domain = common::free_domain();
    let node = Node::start(domain, &["-p", "record.enabled:=false"]);
    let r = common::run_peer(
        domain,
        [
            "--wait-discovery",
            "15",
            "--duration",
            "2.5",
            "--speed-at",
            "1.5=1e300",
            "--param-at",
            "0.5",
            "--set-param",
            "limits.max_speed=1e300",
            "--set-param",
            "use_sim_time=bool:true",
            "--set-param",
            "limits.max_torque=800",
        ],
        Duration::from_secs(60),
    );
    let (code, log) = node.stop();
    assert_eq!(code, Some(0), "{log}");
    let set = &r["params"]["set"];
    let speed = &set["limits.max_speed"];
    assert_eq!(speed["successful"], false, "{set}");
    let reason = speed["reason"].as_str().unwrap_or("");
    assert!(reason.contains("at most 4021.2") && reason.contains("got 1.0000e300"), "{reason}");
    assert_eq!(set["use_sim_time"]["successful"], false, "{set}");
    assert!(set["use_sim_time"]["reason"].as_str().unwrap_or("").contains("read-only"), "{set}");
    assert_eq!(set["limits.max_torque"]["successful"], true, "within the range: {set}");
    assert!(log.contains("rejected speed command 1.0000e300 rad/s"), "{log}");
    assert!(!log.contains("0000000000000000"), "a number printed in full: {log}");
    assert!(!log.contains("solver failed"), "{log}");
    assert!(col(&r, "mesh_force", "pinion_speed").iter().all(|s| s.is_finite() && s.abs() < 1000.0));
}

/// RViz and Foxglove can place the outputs: /tf_static (read late, transient local, as
/// tf2_ros' listener reads it) holds the gear-set, bearing and mesh frames under the
/// node's name, placed in a configured base, and every output names its frame.
#[test]
fn frames_are_named_and_placed_on_tf_static() {
    let domain = common::free_domain();
    let node = Node::start_as_ros2_run(
        domain,
        &[
            "-r",
            "__ns:=/bench",
            "-p",
            "frames.base:=base_link",
            "-p",
            "frames.base_xyz:=[0.5, 0.0, 0.2]",
            "-p",
            "record.enabled:=false",
        ],
    );
    // Join late: the one TFMessage must still arrive (transient local).
    std::thread::sleep(Duration::from_millis(1500));
    let mut peer = common::python_command("tf_static.py", domain);
    peer.args(["--domain", &domain.to_string(), "--node-fqn", "/bench/hypoid_dynamics"]);
    let r = common::PeerProcess::spawn(peer).wait_json(Duration::from_secs(60));
    let (code, log) = node.stop();
    assert_eq!(code, Some(0), "{log}");
    let f = &r["frames"];
    assert_eq!(f["mesh_force"], "bench/hypoid_dynamics/mesh", "{f}");
    assert_eq!(f["transmission_error"], "bench/hypoid_dynamics/mesh", "{f}");
    assert_eq!(f["waveform"], "bench/hypoid_dynamics/mesh", "{f}");
    assert_eq!(f["pinion_bearing_force"], "bench/hypoid_dynamics/pinion_bearing", "{f}");
    assert_eq!(f["gear_bearing_force"], "bench/hypoid_dynamics/gear_bearing", "{f}");
    let t = r["transforms"].as_array().cloned().unwrap_or_default();
    let pairs: Vec<(String, String)> = t
        .iter()
        .map(|x| (x["parent"].as_str().unwrap_or("").into(), x["child"].as_str().unwrap_or("").into()))
        .collect();
    let g = "bench/hypoid_dynamics/gear_set".to_string();
    assert!(pairs.contains(&("base_link".into(), g.clone())), "{pairs:?}");
    for child in ["pinion_bearing", "gear_bearing", "mesh"] {
        assert!(pairs.contains(&(g.clone(), format!("bench/hypoid_dynamics/{child}"))), "{child}: {pairs:?}");
    }
    let base = &t[pairs.iter().position(|p| p.0 == "base_link").unwrap_or(0)];
    assert_eq!(common::f64s(&base["xyz"]), vec![0.5, 0.0, 0.2]);
    // The mesh point of the paper's gear set sits about 0.15 m from the gear axis.
    let mesh = &t[pairs.iter().position(|p| p.1.ends_with("/mesh")).unwrap_or(0)];
    let p = common::f64s(&mesh["xyz"]);
    let r_gear = (p[0] * p[0] + p[1] * p[1]).sqrt();
    assert!((0.12..0.16).contains(&r_gear), "mesh point {p:?}: {r_gear} m from the gear axis");
}
