//! Memory over a long run (issue 29 item 13): the node recording with split files and a
//! Cyclone DDS subscriber attached, its resident set sampled every 10 s. A benchmark
//! more than a test: 30 minutes by default, so it is `#[ignore]`d; run it with
//! `HYPOID_SOAK_SECONDS=1800 cargo test --release --test soak -- --ignored --nocapture`.
//! It fails if the resident set grows by more than 2 MiB from the end of the warm-up
//! (the first sixth of the run) to the end.

mod common;

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn rss_kib(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines().find(|l| l.starts_with("VmRSS:"))?.split_whitespace().nth(1)?.parse().ok()
}

#[test]
#[ignore = "30 minutes: run by hand (see the module doc)"]
fn memory_is_flat_over_a_long_recorded_run() {
    let seconds: u64 = std::env::var("HYPOID_SOAK_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(1800);
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("soak_bag");
    let _ = std::fs::remove_dir_all(&dir);
    let domain = common::free_domain();
    let mut node = Command::new(env!("CARGO_BIN_EXE_hypoid_dynamics"))
        .args(["--ros-args", "-p", "record.enabled:=true", "-p", "record.max_bytes:=67108864"])
        .arg("-p")
        .arg(format!("record.path:={}", dir.display()))
        .envs(common::node_env(domain))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start node");
    let mut peer = common::python_command("soak_peer.py", domain);
    peer.args(["--domain", &domain.to_string(), "--duration", &(seconds + 5).to_string()]);
    let peer = common::PeerProcess::spawn(peer);
    let t0 = Instant::now();
    let mut samples: Vec<(f64, u64)> = vec![];
    while t0.elapsed() < Duration::from_secs(seconds) {
        std::thread::sleep(Duration::from_secs(10));
        if let Some(kib) = rss_kib(node.id()) {
            samples.push((t0.elapsed().as_secs_f64(), kib));
        }
    }
    let _ = Command::new("kill").arg("-INT").arg(node.id().to_string()).status();
    let code = node.wait().ok().and_then(|s| s.code());
    let r = peer.wait_json(Duration::from_secs(120));
    let files = std::fs::read_dir(&dir).map(|d| d.filter(|e| e.is_ok()).count()).unwrap_or(0);
    let warm = seconds as f64 / 6.0;
    let after: Vec<&(f64, u64)> = samples.iter().filter(|(t, _)| *t >= warm).collect();
    let (first, last) = (after.first().map(|s| s.1).unwrap_or(0), after.last().map(|s| s.1).unwrap_or(0));
    let peak = samples.iter().map(|s| s.1).max().unwrap_or(0);
    println!(
        "measured: {seconds} s, RSS {} KiB at 10 s, {first} KiB after warm-up ({warm:.0} s), {last} KiB at the end, \
         peak {peak} KiB; {files} entries in the bag directory; peer counts {}",
        samples.first().map(|s| s.1).unwrap_or(0),
        r["counts"]
    );
    for (t, kib) in samples.iter().step_by(18) {
        println!("  t = {t:>6.0} s  RSS {kib} KiB");
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(code, Some(0));
    assert!(last <= first + 2048, "RSS grew {} KiB after warm-up", last as i64 - first as i64);
}
