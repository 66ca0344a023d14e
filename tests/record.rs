//! Recording (issues 4 and 12): the node's bag directory read by independent readers
//! (PyPI `mcap` + `mcap-ros2-support` for the MCAP files, PyPI `rosbags` for the rosbag2
//! layout and metadata.yaml), splits, SIGKILL recovery, damaged files, deterministic resim.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hypoid_dynamics"))
}

fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("record");
    std::fs::create_dir_all(&dir).expect("tmp dir");
    let p = dir.join(name);
    let _ = std::fs::remove_file(&p);
    let _ = std::fs::remove_dir_all(&p);
    p
}

fn start_node(domain: u32, bag: &Path, extra: &[&str]) -> Child {
    bin()
        .args(["node", "--ros-args", "-p", "record.enabled:=true", "-p"])
        .arg(format!("record.path:={}", bag.display()))
        .args(extra)
        .envs(common::node_env(domain))
        .env("RUST_LOG", "info,rustdds=error,rustdds::network::udp_listener=off,ros2_client=warn")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("node")
}

fn sigint_and_wait(mut child: Child) -> (Option<i32>, String) {
    let _ = Command::new("kill").arg("-INT").arg(child.id().to_string()).status();
    let deadline = Instant::now() + Duration::from_secs(15);
    while Instant::now() < deadline {
        if let Ok(Some(_)) = child.try_wait() {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let out = child.wait_with_output().expect("output");
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// The independent reader's summary of a bag.
fn decode(bag: &Path) -> Value {
    common::read_bag(bag)
}

fn node_counts(log: &str) -> Vec<(String, u64)> {
    common::node_counts(log)
}

#[test]
fn node_recording_decodes_with_an_independent_reader() {
    let domain = common::free_domain();
    let bag = tmp("node");
    let node = start_node(domain, &bag, &[]);
    let r = common::run_peer(
        domain,
        [
            "--node-fqn",
            "/hypoid_dynamics",
            "--wait-discovery",
            "15",
            "--duration",
            "2.5",
            "--speed",
            "250",
            "--torque",
            "300",
        ],
        Duration::from_secs(60),
    );
    let (code, log) = sigint_and_wait(node);
    assert_eq!(code, Some(0), "{log}");
    // A short run at the default split size (1 GiB): one file in the bag directory.
    let d = decode(&bag.join("node_0.mcap"));
    assert_eq!(d["profile"], "ros2");
    let expect_types = [
        ("/hypoid_dynamics/mesh_force", "hypoid_msgs/msg/MeshForce"),
        ("/hypoid_dynamics/pinion_bearing_force", "geometry_msgs/msg/WrenchStamped"),
        ("/hypoid_dynamics/gear_bearing_force", "geometry_msgs/msg/WrenchStamped"),
        ("/hypoid_dynamics/transmission_error", "hypoid_msgs/msg/TransmissionError"),
        ("/hypoid_dynamics/waveform", "hypoid_msgs/msg/DynamicsWaveform"),
        ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
        ("/hypoid_dynamics/cmd/input_speed", "std_msgs/msg/Float64"),
        ("/hypoid_dynamics/cmd/input_torque", "std_msgs/msg/Float64"),
        ("/tf_static", "tf2_msgs/msg/TFMessage"),
    ];
    for (topic, ty) in expect_types {
        let t = &d["topics"][topic];
        assert_eq!(t["type"], ty, "{topic}: {t}");
        assert_eq!(t["schema_encoding"], "ros2msg");
        assert_eq!(t["encoding"], "cdr");
        // Version 9's form, as Jazzy's recorder writes channel QoS (enums by name).
        let qos = t["qos"].as_str().unwrap_or("");
        assert!(qos.contains("reliability: reliable") && qos.contains("history: keep_last"), "{topic} QoS: {qos}");
        let durable = if topic == "/tf_static" { "transient_local" } else { "volatile" };
        assert!(qos.contains(&format!("durability: {durable}")), "{topic} QoS: {qos}");
    }
    // The `rosbag2` record Jazzy's MCAP plugin writes at close: the version that tells
    // rosbag2 how to read the channel QoS, and the distro.
    let rec = &d["metadata"]["rosbag2"];
    assert_eq!(rec["ROS_DISTRO"], "jazzy", "{}", d["metadata"]);
    let meta = rec["serialized_metadata"].as_str().unwrap_or("");
    assert!(meta.contains("rosbag2_bagfile_information:") && meta.contains("version: 9"), "{meta}");
    assert!(meta.contains("node_0.mcap") && meta.contains("/hypoid_dynamics/mesh_force"), "{meta}");
    // rosbag2 (Jazzy) records each channel's REP-2016 type hash.
    use hypoid_messages::RosMessage;
    assert_eq!(
        d["topics"]["/hypoid_dynamics/mesh_force"]["type_hash"].as_str(),
        Some(hypoid_messages::hypoid_msgs::MeshForce::TYPE_HASH)
    );
    assert_eq!(
        d["topics"]["/hypoid_dynamics/cmd/input_speed"]["type_hash"].as_str(),
        Some(hypoid_messages::std_msgs::Float64::TYPE_HASH)
    );
    // Counts equal the node's own counters, topic by topic.
    for (topic, n) in node_counts(&log) {
        assert_eq!(d["topics"][&topic]["count"].as_u64(), Some(n), "{topic}: bag vs node counter");
    }
    assert!(d["topics"]["/hypoid_dynamics/cmd/input_torque"]["count"].as_u64().unwrap_or(0) > 10);
    // Spot checks: what the peer received is in the bag, stamp for stamp.
    let mut bag_mesh: Vec<(i64, f64)> = d["mesh_force"]
        .as_array()
        .map(|a| a.iter().filter_map(|x| Some((x[0].as_i64()?, x[1].as_f64()?))).collect())
        .unwrap_or_default();
    bag_mesh.sort_by_key(|x| x.0);
    let stamps = common::f64s(&r["topics"]["mesh_force"]["stamp"]);
    let forces = common::f64s(&r["topics"]["mesh_force"]["force"]);
    assert!(stamps.len() > 500);
    let mut matched = 0;
    for i in (0..stamps.len()).step_by(97) {
        // The peer reports stamps as f64 seconds (~0.2 µs resolution at today's epoch);
        // ticks are 1 ms apart, so the nearest recorded stamp within 1 µs is the one.
        let ns = (stamps[i] * 1e9).round() as i64;
        let j = bag_mesh.partition_point(|x| x.0 < ns);
        let near = [j.wrapping_sub(1), j].into_iter().filter_map(|k| bag_mesh.get(k)).min_by_key(|x| (x.0 - ns).abs());
        let f = match near {
            Some(&(s, f)) if (s - ns).abs() < 1000 => f,
            _ => panic!("peer's mesh_force at {ns} ns not in the bag"),
        };
        assert!((f - forces[i]).abs() <= 1e-9 * f.abs(), "force at {ns}: bag {f} vs peer {}", forces[i]);
        matched += 1;
    }
    assert!(matched > 5);
    // publish time = header stamp; log time = when published (not before the stamp).
    for x in d["mesh_force"].as_array().into_iter().flatten().step_by(50) {
        assert_eq!(x[0].as_u64(), x[2].as_u64());
        assert!(x[3].as_u64() >= x[2].as_u64());
    }
    // Waveform blocks contiguous in the recording.
    let w = d["waveform"].as_array().cloned().unwrap_or_default();
    for p in w.windows(2) {
        assert_eq!(p[1][0].as_u64(), p[0][0].as_u64().zip(p[0][1].as_u64()).map(|(a, b)| a + b));
    }
}

#[test]
fn sigkill_loses_at_most_the_flush_interval() {
    let domain = common::free_domain();
    let bag = tmp("killed");
    // Split every ~2 MB (about a second at the default rates), so the SIGKILL cuts the
    // last of several files.
    let mut node = start_node(domain, &bag, &["-p", "record.max_bytes:=2000000"]);
    std::thread::sleep(Duration::from_millis(3500));
    let _ = Command::new("kill").arg("-KILL").arg(node.id().to_string()).status();
    let killed_at =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).expect("clock").as_nanos() as u64;
    let _ = node.wait();
    let files: Vec<PathBuf> = hypoid_bag::bag_dir::files(&bag).expect("bag directory").files;
    assert!(files.len() >= 2, "split files: {files:?}");
    // Not finished: strict tools refuse it with a clear message naming the cut file.
    let info = bin().args(["info"]).arg(&bag).output().expect("info");
    let err = String::from_utf8_lossy(&info.stderr);
    assert_eq!(info.status.code(), Some(1), "{err}");
    assert!(err.contains("truncated or corrupt") && err.contains("recover"), "{err}");
    // The files before the last were closed at their split: info answers for each.
    for f in &files[..files.len() - 1] {
        let o = bin().args(["info", "--json"]).arg(f).output().expect("info");
        assert!(o.status.success(), "{}: {}", f.display(), String::from_utf8_lossy(&o.stderr));
    }
    // metadata.yaml was last written at the last split: it lacks the cut file's messages.
    let listed = hypoid_bag::metadata_yaml::read(&bag).expect("read").expect("metadata.yaml").message_count;
    // recover of the directory: a new bag with every file complete and metadata.yaml rebuilt.
    let fixed = tmp("recovered");
    let rec = bin().args(["recover"]).arg(&bag).arg("--out").arg(&fixed).output().expect("recover");
    assert!(rec.status.success(), "{}", String::from_utf8_lossy(&rec.stderr));
    let r = read_rosbag2(&fixed);
    let total = r["message_count"].as_u64().unwrap_or(0);
    // (Equal only when the kill came before the cut file's first flush.)
    assert!(total >= listed, "recovered {total} messages, the stale metadata.yaml listed {listed}");
    assert_eq!(r["decoded"].as_u64(), Some(total), "{:?}", r["decode_errors"]);
    let rfiles = r["files"].as_array().cloned().unwrap_or_default();
    assert_eq!(rfiles.len(), files.len(), "{rfiles:?}");
    for f in &rfiles {
        assert_eq!(f["message_count"], f["counted"], "{f}");
    }
    let i = info_json(&fixed);
    assert_eq!(i["metadata_yaml"], "ok", "{i}");
    assert_eq!(i["messages"].as_u64(), Some(total));
    assert_eq!(i["method"], "summary");
    // At most about a second is lost.
    // (The last file may hold nothing when the kill came right after a split.)
    let last_log = rfiles
        .iter()
        .rev()
        .map(|f| decode(&fixed.join(f["path"].as_str().unwrap_or(""))))
        .filter_map(|d| d["mesh_force"].as_array().and_then(|m| m.iter().filter_map(|x| x[3].as_u64()).max()))
        .next()
        .unwrap_or(0);
    let lost = (killed_at - last_log) as f64 * 1e-9;
    eprintln!(
        "measured: {} files, {total} messages recovered (stale metadata.yaml listed {listed}), {lost:.3} s lost at SIGKILL",
        rfiles.len()
    );
    assert!(lost < 1.3, "lost {lost:.3} s of recording at SIGKILL (flush interval 1 s)");
}

/// PyPI `rosbags`' view of a bag (tests/peer/read_rosbag2.py): it opens a directory
/// through metadata.yaml, as `ros2 bag` does, and deserializes every message.
fn read_rosbag2(bag: &Path) -> Value {
    let msg_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("msg/msg");
    let out = Command::new(common::python())
        .arg(common::peer_dir().join("read_rosbag2.py"))
        .arg(bag)
        .arg(&msg_dir)
        .output()
        .expect("python");
    assert!(out.status.success(), "read_rosbag2.py {}: {}", bag.display(), String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("json")
}

fn info_json(bag: &Path) -> Value {
    let o = bin().args(["info", "--json"]).arg(bag).output().expect("info");
    assert!(o.status.success(), "info {}: {}", bag.display(), String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("info json")
}

#[test]
fn a_split_recording_is_a_rosbag2_bag_that_rosbags_reads() {
    let domain = common::free_domain();
    let bag = tmp("split");
    let node = start_node(domain, &bag, &["-p", "record.max_bytes:=2000000"]);
    let _ = common::run_peer(
        domain,
        [
            "--node-fqn",
            "/hypoid_dynamics",
            "--wait-discovery",
            "15",
            "--duration",
            "3",
            "--speed",
            "250",
            "--torque",
            "300",
        ],
        Duration::from_secs(60),
    );
    let (code, log) = sigint_and_wait(node);
    assert_eq!(code, Some(0), "{log}");
    assert!(log.contains("recording every topic to the bag directory") && log.contains("MB/s"), "{log}");
    let r = read_rosbag2(&bag);
    assert_eq!(r["ros_distro"], "jazzy");
    let files = r["files"].as_array().cloned().unwrap_or_default();
    assert!(files.len() >= 2, "split into {} files", files.len());
    // Per file: what metadata.yaml says = what rosbags counts in the file itself = info.
    let mut sum = 0;
    for f in &files {
        let name = f["path"].as_str().unwrap_or("");
        assert_eq!(f["message_count"], f["counted"], "{f}");
        let i = info_json(&bag.join(name));
        assert_eq!(i["messages"], f["counted"], "info of {name}");
        assert_eq!(i["method"], "summary", "info of {name}");
        sum += f["counted"].as_u64().unwrap_or(0);
    }
    let total = r["message_count"].as_u64().unwrap_or(0);
    assert_eq!(sum, total);
    // Every message deserializes (Jazzy type store + hypoid_msgs' .msg files).
    assert_eq!(r["decoded"].as_u64(), Some(total), "{:?}", r["decode_errors"]);
    // Topics, types, type hashes and QoS from metadata.yaml; counts equal the node's.
    use hypoid_messages::RosMessage;
    let t = &r["topics"]["/hypoid_dynamics/mesh_force"];
    assert_eq!(t["type"], "hypoid_msgs/msg/MeshForce");
    assert_eq!(t["type_hash"].as_str(), Some(hypoid_messages::hypoid_msgs::MeshForce::TYPE_HASH));
    assert_eq!(t["reliability"][0], "reliable");
    assert_eq!(t["history"][0], "keep_last");
    let counts = node_counts(&log);
    assert!(counts.len() >= 8, "{counts:?}");
    for (topic, n) in &counts {
        let t = &r["topics"][topic];
        assert_eq!(t["metadata_count"].as_u64(), Some(*n), "{topic}: metadata.yaml vs node counter");
        assert_eq!(t["count"].as_u64(), Some(*n), "{topic}: messages read vs node counter");
    }
    assert!(r["topics"]["/hypoid_dynamics/cmd/input_torque"]["count"].as_u64().unwrap_or(0) > 10);
    assert_eq!(counts.iter().map(|c| c.1).sum::<u64>(), total);
    // info of the directory: the same totals, from the summaries, metadata.yaml current.
    let i = info_json(&bag);
    assert_eq!(i["messages"].as_u64(), Some(total));
    assert_eq!(i["method"], "summary");
    assert_eq!(i["metadata_yaml"], "ok");
    assert_eq!(i["files"].as_array().map(Vec::len), Some(files.len()));
    eprintln!("measured: {} files, {total} messages, all decoded by rosbags; counts equal the node's", files.len());
}

fn run(args: &[&str], bag: &Path) -> Output {
    let mut c = bin();
    c.args(&args[..1]).arg(bag).args(&args[1..]);
    c.output().expect("run")
}

/// A bag directory whose last file was cut right after a split (its header written,
/// no message yet): `info` still points to `recover`, which rebuilds the bag from the
/// complete files (seen on a loaded machine in `sigkill_loses_at_most_the_flush_interval`,
/// whose kill can land there). A single file with nothing readable says so.
#[test]
fn a_bag_cut_right_after_a_split_points_to_recover() {
    let good = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/sweep_1350_1550Hz_113Nm.mcap");
    let bytes = std::fs::read(&good).expect("sample bag");
    let dir = tmp("cut_after_split");
    std::fs::create_dir_all(&dir).expect("dir");
    std::fs::write(dir.join("cut_after_split_0.mcap"), &bytes).expect("write");
    // Magic and the Header record only.
    std::fs::write(dir.join("cut_after_split_1.mcap"), &bytes[..40]).expect("write");
    let info = bin().args(["info"]).arg(&dir).output().expect("info");
    let err = String::from_utf8_lossy(&info.stderr);
    assert_eq!(info.status.code(), Some(1), "{err}");
    assert!(err.contains("truncated or corrupt") && err.contains("recover"), "{err}");
    let fixed = tmp("cut_after_split_fixed");
    let rec = bin().args(["recover"]).arg(&dir).arg("--out").arg(&fixed).output().expect("recover");
    assert!(rec.status.success(), "{}", String::from_utf8_lossy(&rec.stderr));
    let i = info_json(&fixed);
    assert_eq!(i["metadata_yaml"], "ok", "{i}");
    let single = tmp("cut_header_only.mcap");
    std::fs::write(&single, &bytes[..40]).expect("write");
    let o = bin().args(["info"]).arg(&single).output().expect("info");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("nothing to recover"), "{err}");
}

#[test]
fn damaged_files_give_clear_errors() {
    let good = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/sweep_1350_1550Hz_113Nm.mcap");
    let bytes = std::fs::read(&good).expect("sample bag");
    let truncated = tmp("truncated.mcap");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).expect("write");
    let corrupt = tmp("corrupt.mcap");
    let mut c = bytes.clone();
    for b in &mut c[bytes.len() / 3..bytes.len() / 3 + 64] {
        *b ^= 0x5a;
    }
    std::fs::write(&corrupt, &c).expect("write");
    // Found by the fuzz target: a record length that overflows inside the mcap crate.
    let overflow = tmp("overflow.mcap");
    let mut ov = b"\x89MCAP0\r\n".to_vec();
    ov.extend([0xffu8; 16]);
    ov.push(0x0a);
    std::fs::write(&overflow, &ov).expect("write");
    // Found by the fuzz target: a Header string length of 2.9 GB in a 43-byte file.
    let huge = tmp("huge_length.mcap");
    std::fs::write(
        &huge,
        [
            0x89u8, 0x4d, 0x43, 0x41, 0x50, 0x30, 0xd, 0xa, 0x1b, 0x1, 0x0, 0x0, 0x0, 0x0, 0x0, 0x0, 0x0, 0x0, 0x1,
            0x5, 0x0, 0x0, 0x0, 0x0, 0x0, 0x0, 0x0, 0x77, 0x41, 0x30, 0xb0, 0x43, 0x50, 0x0, 0x0, 0xd, 0xa, 0x1b, 0x1,
            0x0, 0x0, 0x0, 0x0,
        ],
    )
    .expect("write");
    let text = tmp("not_mcap.mcap");
    std::fs::write(&text, "this is not a bag\n").expect("write");
    let out2 = tmp("resim_out.mcap");
    let out2s = out2.display().to_string();
    // info answers from the summary section, as `ros2 bag info` does, so a corrupt
    // chunk in an otherwise complete file is found by the tools that read the chunks.
    let all: Vec<Vec<&str>> = vec![vec!["info"], vec!["resim", "--out", &out2s], vec!["replay"]];
    let reading: Vec<Vec<&str>> = vec![vec!["resim", "--out", &out2s], vec!["replay"]];
    for (bag, needle, tools) in [
        (&truncated, "truncated or corrupt", &all),
        (&corrupt, "truncated or corrupt", &reading),
        (&text, "not an MCAP file", &all),
    ] {
        for args in tools {
            let o = run(args, bag);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(1), "{args:?} {}: {err}", bag.display());
            assert!(err.contains(needle) && err.contains(&bag.display().to_string()), "{args:?}: {err}");
            assert!(!err.contains("panicked"), "{err}");
        }
    }
    // All the fuzz target's findings (unbounded length fields in Header and Channel records).
    let findings: [&[u8]; 4] = [
        &[
            0x89, 0x4d, 0x43, 0x41, 0x50, 0x30, 0x0d, 0x0a, 0x1b, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
            0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x04, 0x08, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
            0x00, 0x00, 0x5b, 0xf9, 0xff, 0xff, 0xff, 0xff, 0xff, 0xd2, 0x03,
        ],
        &[
            0x89, 0x4d, 0x43, 0x41, 0x50, 0x30, 0x0d, 0x0a, 0x1b, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
            0x01, 0x05, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xff, 0xff, 0xff, 0xff, 0x89, 0x4d, 0x43, 0x41, 0x50,
            0x30, 0x00, 0x00, 0x0d, 0x2d, 0x1b, 0x01, 0x00, 0x00, 0x00, 0x00,
        ],
        &[
            0x89, 0x4d, 0x43, 0x41, 0x50, 0x30, 0x0d, 0x0a, 0x08, 0x44, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x0a,
            0xff, 0x00, 0x88, 0x88, 0x88, 0x88, 0x88, 0x88, 0x88, 0x88, 0x88, 0x00, 0x00, 0x00, 0x00, 0x00, 0x79, 0x00,
            0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
            0x00, 0x00, 0x00, 0x00, 0x00, 0x0a, 0xff, 0x00, 0x88, 0x88, 0x88, 0x88, 0x88, 0x88, 0x88, 0x88, 0x88, 0x00,
            0x00, 0x00, 0x00, 0x00, 0x79, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
            0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
            0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        ],
        &[
            0x89, 0x4d, 0x43, 0x41, 0x50, 0x30, 0x0d, 0x0a, 0x1b, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
            0x01, 0x05, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x77, 0x41, 0x30, 0xb0, 0x43, 0x50, 0x00, 0x00, 0x0d,
            0x0a, 0x1b, 0x01, 0x00, 0x00, 0x00, 0x00,
        ],
    ];
    for (i, bytes) in findings.iter().enumerate() {
        let f = tmp(&format!("finding_{i}.mcap"));
        std::fs::write(&f, bytes).expect("write");
        for args in [vec!["info"], vec!["recover", "--out", &out2s]] {
            let o = run(&args, &f);
            assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"), "{args:?} finding {i}");
            assert!(o.status.code() == Some(0) || o.status.code() == Some(1), "{args:?} finding {i}");
        }
    }
    // Mutations anywhere in a file: an error or a result, never a panic.
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let small = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/runup_1000_6000rpm_509Nm.mcap");
    let base = std::fs::read(&small).expect("bag");
    let m = tmp("mutant.mcap");
    for _ in 0..12 {
        let mut b = base.clone();
        let cut = (next() as usize) % b.len();
        match next() % 3 {
            0 => b.truncate(cut),
            1 => b[cut] ^= 1 << (next() % 8),
            _ => {
                for x in &mut b[cut..(cut + 16).min(base.len())] {
                    *x = next() as u8;
                }
            }
        }
        std::fs::write(&m, &b).expect("write");
        let o = run(&["info"], &m);
        assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(o.status.code() == Some(0) || o.status.code() == Some(1));
    }
}

#[test]
fn resim_is_deterministic() {
    let input = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/sweep_1350_1550Hz_113Nm.mcap");
    let (a, b) = (tmp("resim_a.mcap"), tmp("resim_b.mcap"));
    for out in [&a, &b] {
        let o = bin().args(["resim"]).arg(&input).arg("--out").arg(out).output().expect("resim");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let read = |p: &Path| hypoid_bag::bag::read(p, true).expect("read").0;
    let (ma, mb) = (read(&a), read(&b));
    assert!(ma.len() > 10_000);
    assert_eq!(ma.len(), mb.len());
    let same = ma.iter().zip(&mb).all(|(x, y)| x.topic == y.topic && x.data == y.data && x.log_time == y.log_time);
    assert!(same, "two resims differ");
    // The commands are carried into the output.
    let cmds = |v: &[hypoid_bag::bag::BagMessage]| v.iter().filter(|m| m.topic.contains("/cmd/")).count();
    assert_eq!(cmds(&read(&input)), cmds(&ma));
    let d = decode(&a);
    assert_eq!(d["topics"]["/hypoid_dynamics/mesh_force"]["type"], "hypoid_msgs/msg/MeshForce");
}

#[test]
fn replay_publishes_the_recording_to_a_dds_peer() {
    let domain = common::free_domain();
    let bag = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/runup_1000_6000rpm_509Nm.mcap");
    let ready = tmp("replay_peer.ready");
    let _ = std::fs::remove_file(&ready);
    let ready_arg = ready.display().to_string();
    let peer = common::spawn_peer(
        domain,
        ["--node-fqn", "/hypoid_dynamics", "--wait-discovery", "30", "--duration", "8", "--ready-file", &ready_arg],
    );
    // The replay starts once the peer's readers exist: under load Python's start-up
    // took longer than the fixed 1.5 s this test once slept, and a quarter of the
    // replay went out before anyone listened (1 run in 4 with two builds beside it).
    let t = std::time::Instant::now();
    while !ready.exists() {
        assert!(t.elapsed() < Duration::from_secs(60), "the peer never got ready");
        std::thread::sleep(Duration::from_millis(20));
    }
    // --delay: the peer must have matched before the first message (volatile QoS:
    // what goes out before is not delivered; 0.5 s was too short on a loaded machine).
    let rep = bin().args(["replay", "--delay", "3"]).arg(&bag).envs(common::node_env(domain)).output().expect("replay");
    assert!(rep.status.success(), "{}", String::from_utf8_lossy(&rep.stderr));
    let r = peer.wait_json(Duration::from_secs(60));
    let stamps = common::f64s(&r["topics"]["mesh_force"]["stamp"]);
    let forces = common::f64s(&r["topics"]["mesh_force"]["force"]);
    let (msgs, _, _) = hypoid_bag::bag::read(&bag, true).expect("bag");
    let recorded: Vec<&hypoid_bag::bag::BagMessage> =
        msgs.iter().filter(|m| m.topic == "/hypoid_dynamics/mesh_force").collect();
    assert!(
        stamps.len() as f64 > 0.8 * recorded.len() as f64,
        "received {} of {} (first {:?} s, last {:?} s; the bag's {:?}–{:?} ns; peer discovery {})",
        stamps.len(),
        recorded.len(),
        stamps.first(),
        stamps.last(),
        recorded.first().map(|m| m.publish_time),
        recorded.last().map(|m| m.publish_time),
        r["discovery"]
    );
    // Values arrive as recorded (stamps near epoch 0 are exact in f64).
    for (s, f) in stamps.iter().zip(&forces).step_by(101) {
        let ns = (s * 1e9).round() as u64;
        let m = recorded.iter().find(|m| m.publish_time == ns).unwrap_or_else(|| panic!("stamp {ns} not in the bag"));
        let v: hypoid_messages::hypoid_msgs::MeshForce = hypoid_bag::bag::decode(&m.data).expect("decode");
        assert!((v.force - f).abs() <= 1e-12 * f.abs(), "{} vs {f}", v.force);
    }
    let w = r["topics"]["waveform"]["count"].as_u64().unwrap_or(0);
    assert!(w > 200, "waveform blocks replayed: {w}");
}

#[test]
fn unwritable_path_is_a_bad_parameter_at_start_up() {
    let domain = common::free_domain();
    let node = start_node(domain, Path::new("/proc/no/such/dir/run"), &[]);
    let out = node.wait_with_output().expect("node");
    let log = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{log}");
    assert!(log.contains("record.path") && log.contains("/proc/no/such/dir/run"), "{log}");
    assert!(log.contains("cannot create"), "{log}");
    // record.path names a directory: a .mcap name is a mistake, said so at start-up.
    let node = start_node(domain, &tmp("run.mcap"), &[]);
    let out = node.wait_with_output().expect("node");
    let log = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{log}");
    assert!(log.contains("record.path") && log.contains("bag directory"), "{log}");
}

#[test]
fn an_existing_file_is_never_overwritten() {
    let domain = common::free_domain();
    // An existing bag directory (or anything else at the path) is never written into.
    let bag = tmp("existing");
    std::fs::create_dir_all(&bag).expect("dir");
    let precious = bag.join("existing_0.mcap");
    std::fs::write(&precious, b"precious").expect("write");
    let node = start_node(domain, &bag, &[]);
    let out = node.wait_with_output().expect("node");
    let log = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{log}");
    assert!(log.contains("record.path") && log.contains("never writes into"), "{log}");
    assert_eq!(std::fs::read(&precious).ok().as_deref(), Some(&b"precious"[..]), "the file is untouched");
    assert_eq!(std::fs::read_dir(&bag).map(|d| d.count()).ok(), Some(1), "nothing added");
}

#[test]
fn resim_reproduces_every_sample_bag() {
    // Same code, same commands, same parameters (the recording carries them): resim
    // must give the recorded outputs bit for bit; the integrator reads no clock and has
    // no randomness, so any difference is a defect, not round-off.
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags");
    let mut bags: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("bags/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    bags.sort();
    assert!(bags.len() >= 2, "{bags:?}");
    let outputs = |msgs: &[hypoid_bag::bag::BagMessage]| -> Vec<(String, u64, Vec<u8>)> {
        let mut v: Vec<_> = msgs
            .iter()
            .filter(|m| !m.topic.contains("/cmd/"))
            .map(|m| (m.topic.clone(), m.publish_time, m.data.clone()))
            .collect();
        v.sort();
        v
    };
    for bag in &bags {
        let name = bag.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        let out = tmp(&format!("resim_{name}"));
        let o = bin().arg("resim").arg(bag).arg("--out").arg(&out).output().expect("resim");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{name}: {err}");
        assert!(!err.contains("carries no parameters"), "{name} must carry its parameters: {err}");
        let (a, _, _) = hypoid_bag::bag::read(bag, true).expect("recorded");
        let (b, _, _) = hypoid_bag::bag::read(&out, true).expect("resimulated");
        let (ra, rb) = (outputs(&a), outputs(&b));
        assert!(ra.len() > 10_000, "{name}: {} outputs", ra.len());
        assert_eq!(ra.len(), rb.len(), "{name}: output counts");
        let differ = ra.iter().zip(&rb).filter(|(x, y)| x != y).count();
        assert_eq!(differ, 0, "{name}: {differ} of {} output messages differ", ra.len());
        eprintln!("measured: {name}: {} output messages resimulated bit for bit", ra.len());
    }
    // The run-up is linear in speed, as its command says (1000 → 6000 rpm over 2.5 s).
    let runup = dir.join("runup_1000_6000rpm_509Nm.mcap");
    let (msgs, _, _) = hypoid_bag::bag::read(&runup, true).expect("runup");
    let tau = std::f64::consts::TAU;
    let (w0, w1) = (1000.0 * tau / 60.0, 6000.0 * tau / 60.0);
    for t in [0.5, 1.0, 1.5, 2.0] {
        let ns = (t * 1e9_f64).round() as u64;
        let m = msgs
            .iter()
            .find(|m| m.topic == "/hypoid_dynamics/mesh_force" && m.publish_time == ns)
            .unwrap_or_else(|| panic!("no mesh_force at {t} s"));
        let v: hypoid_messages::hypoid_msgs::MeshForce = hypoid_bag::bag::decode(&m.data).expect("decode");
        let want = w0 + (w1 - w0) * t / 2.5;
        assert!((v.pinion_speed - want).abs() < 1e-9 * want, "speed at {t} s: {} vs {want}", v.pinion_speed);
    }
}
