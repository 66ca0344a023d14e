//! A recording onto a disk that fills: the node says so, goes on publishing, and leaves a
//! bag a user's tools read. The "full disk" is a file-size limit (RLIMIT_FSIZE, `ulimit
//! -f`, with SIGXFSZ ignored): writes past it fail as on a full filesystem (EFBIG rather
//! than ENOSPC), for this process only, without root or a filesystem of our own.

mod common;

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::Duration;

use serde_json::Value;

#[test]
fn a_recording_that_runs_out_of_space_is_closed_readable() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("full_disk_bag");
    let _ = std::fs::remove_dir_all(&dir);
    let domain = common::free_domain();
    // 2048 KiB per file: uncompressed, the node fills that in about a second.
    let child = Command::new("bash")
        .args(["-c", "trap '' XFSZ; ulimit -f 2048; exec \"$0\" \"$@\""])
        .arg(env!("CARGO_BIN_EXE_hypoid_dynamics"))
        .args(["--ros-args", "--log-level", "info", "-p", "record.enabled:=true", "-p", "record.compression:=none"])
        .arg("-p")
        .arg(format!("record.path:={}", dir.display()))
        .envs(common::node_env(domain))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start node");
    std::thread::sleep(Duration::from_secs(5));
    let (code, log) = common::interrupt(child, Duration::from_secs(15));
    assert_eq!(code, Some(0), "{log}");
    assert!(log.contains("recording stopped:"), "the node says why: {log}");
    assert!(log.contains("recording closed at its last complete chunk"), "{log}");
    // It went on publishing: its shutdown counts show seconds of mesh_force after the stop.
    let counts = common::node_counts(&log);
    let mesh = counts.iter().find(|(t, _)| t.ends_with("mesh_force")).map(|c| c.1).unwrap_or(0);
    assert!(mesh > 3000, "mesh_force messages in 5 s: {mesh}\n{log}");
    let o = Command::new(common::python())
        .arg(common::peer_dir().join("read_torn.py"))
        .arg(&dir)
        .env("PYTHONPYCACHEPREFIX", common::target_dir().join("pycache"))
        .output()
        .expect("python");
    assert!(o.status.success(), "read_torn.py: {}", String::from_utf8_lossy(&o.stderr));
    let r: Value = serde_json::from_slice(&o.stdout).expect("json");
    eprintln!("measured: {r}");
    let files = r["files"].as_object().cloned().unwrap_or_default();
    assert_eq!(files.len(), 1, "{r}");
    for (name, f) in &files {
        assert_eq!(f["closed"], true, "{name} ends without the MCAP magic: {r}");
        let n = f["messages"].as_u64().unwrap_or(0);
        assert!(n > 100, "{name}: {n} messages");
        assert_eq!(r["metadata_files"][name].as_u64(), Some(n), "metadata.yaml describes the file as it is: {r}");
    }
    assert_eq!(r["leftovers"], Value::Array(vec![]), "temporaries left: {r}");
    let _ = std::fs::remove_dir_all(&dir);
}
