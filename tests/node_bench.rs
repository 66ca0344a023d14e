//! Benchmark of the node at its default rates (1 kHz scalar topics, 25.6 kHz waveform)
//! against the Cyclone DDS peer: node CPU, tick compute and jitter from /diagnostics,
//! and command-to-first-output latency seen by the peer. A benchmark, not a test: it
//! asserts nothing about speed and is ignored by default. Run:
//!   cargo test --release --test node_bench -- --ignored --nocapture
//! Environment: BENCH_SECONDS (20), BENCH_MODEL (nlti), BENCH_BEST_EFFORT=1,
//! BENCH_RT_PRIORITY, BENCH_RECORD=1 (record to a file under target/tmp),
//! BENCH_CHURN=1 (a second peer that joins and leaves every 5 s throughout),
//! BENCH_PARAMS="name:=value ..." (more node parameters, e.g. publish_batch_period:=0.005),
//! BENCH_NODE_BIN (another build of the node to run, for A/B comparisons),
//! BENCH_PARAMS_FILE (a params file, e.g. benches/sensors_8x20.yaml: issue 15's sensor load),
//! BENCH_PEER_ARGS (more arguments of the peer, e.g. `--sensor acc1 --sensor acc2` to
//! subscribe to those sensors' topics too).

mod common;

use std::process::{Command, Stdio};
use std::time::Duration;

fn cpu_ticks(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let rest = s.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    Some(f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?)
}

/// CPU ticks per thread name (threads of one name summed: rustdds' and zstd's pools).
fn thread_ticks(pid: u32) -> std::collections::BTreeMap<String, u64> {
    let mut m = std::collections::BTreeMap::new();
    let Ok(dir) = std::fs::read_dir(format!("/proc/{pid}/task")) else { return m };
    for e in dir.flatten() {
        let Ok(s) = std::fs::read_to_string(e.path().join("stat")) else { continue };
        let (Some(a), Some(b)) = (s.find('('), s.rfind(')')) else { continue };
        let name = s[a + 1..b].to_string();
        let f: Vec<&str> = s[b + 1..].split_whitespace().collect();
        let t = f.get(11).and_then(|v| v.parse::<u64>().ok()).unwrap_or(0)
            + f.get(12).and_then(|v| v.parse::<u64>().ok()).unwrap_or(0);
        *m.entry(name).or_insert(0) += t;
    }
    m
}

#[test]
#[ignore]
fn node_at_default_rates() {
    let seconds: f64 = std::env::var("BENCH_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(20.0);
    let best_effort = std::env::var("BENCH_BEST_EFFORT").is_ok_and(|v| v == "1");
    let rt_prio = std::env::var("BENCH_RT_PRIORITY").unwrap_or_else(|_| "0".into());
    let model = format!("model:={}", std::env::var("BENCH_MODEL").unwrap_or_else(|_| "nlti".into()));
    let domain = common::free_domain();
    let qos = if best_effort { "scalar_qos:=best_effort" } else { "scalar_qos:=reliable" };
    let prio = format!("realtime_priority:={rt_prio}");
    let record = std::env::var("BENCH_RECORD").is_ok_and(|v| v == "1");
    let churn = std::env::var("BENCH_CHURN").is_ok_and(|v| v == "1");
    let bag = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("node_bench");
    let _ = std::fs::remove_dir_all(&bag);
    let rec = if record { format!("record.path:={}", bag.display()) } else { "record.enabled:=false".into() };
    // BENCH_NODE_BIN: another build of the node, for A/B comparisons on the same machine.
    let bin = std::env::var("BENCH_NODE_BIN").unwrap_or_else(|_| env!("CARGO_BIN_EXE_hypoid_dynamics").into());
    let mut node = Command::new(bin)
        .args(["node", "--ros-args"])
        .args(std::env::var("BENCH_PARAMS_FILE").map(|f| vec!["--params-file".to_string(), f]).unwrap_or_default())
        .args(["-p", &format!("record.enabled:={record}"), "-p", &rec, "-p", qos, "-p", &prio, "-p", &model])
        .args(
            std::env::var("BENCH_PARAMS")
                .unwrap_or_default()
                .split_whitespace()
                .flat_map(|p| ["-p".to_string(), p.to_string()]),
        )
        .envs(common::node_env(domain))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("node");
    let pid = node.id();
    let peer = common::spawn_peer(
        domain,
        [
            "--node-fqn".to_string(),
            "/hypoid_dynamics".into(),
            "--wait-discovery".into(),
            "15".into(),
            "--duration".into(),
            format!("{seconds}"),
            "--speed".into(),
            "213.6".into(),
            "--torque".into(),
            "226".into(),
            "--torque-step-at".into(),
            "2".into(),
            "--torque-step-to".into(),
            "300".into(),
            "--torque-step-count".into(),
            format!("{}", ((seconds - 3.0) / 0.1) as u32),
            "--torque-step-period".into(),
            "0.1".into(),
        ]
        .into_iter()
        .chain(best_effort.then(|| "--best-effort-scalars".to_string()))
        .chain(std::env::var("BENCH_PEER_ARGS").unwrap_or_default().split_whitespace().map(str::to_string)),
    );
    // The churning peer: joins for 2.5 s, leaves (exits), every 5 s.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let churner = churn.then(|| {
        let stop = stop.clone();
        std::thread::spawn(move || {
            let mut joins = 0;
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let p = common::spawn_peer(domain, ["--node-fqn", "/hypoid_dynamics", "--duration", "2.5"]);
                let _ = p.wait_output(Duration::from_secs(30));
                joins += 1;
                std::thread::sleep(Duration::from_millis(500));
            }
            joins
        })
    });
    std::thread::sleep(Duration::from_secs(5));
    let hz = 100.0; // USER_HZ
    let (c0, t0) = (cpu_ticks(pid).unwrap_or(0), std::time::Instant::now());
    let th0 = thread_ticks(pid);
    std::thread::sleep(Duration::from_secs_f64((seconds - 6.0).max(2.0)));
    let (c1, t1) = (cpu_ticks(pid).unwrap_or(0), std::time::Instant::now());
    let th1 = thread_ticks(pid);
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let joins = churner.map(|h| h.join().unwrap_or(0));
    let r = peer.wait_json(Duration::from_secs_f64(seconds + 60.0));
    let _ = Command::new("kill").arg("-INT").arg(pid.to_string()).status();
    let _ = node.wait();
    let cpu = (c1 - c0) as f64 / hz / (t1 - t0).as_secs_f64();
    let lat = common::f64s(&r["latency"]["samples_s"]);
    let d = &r["topics"]["diagnostics"]["last"]["status"][0]["values"];
    println!(
        "scalar QoS {}, realtime_priority {rt_prio}, recording {}, churning peer {}",
        if best_effort { "best_effort" } else { "reliable" },
        if record { "on" } else { "off" },
        joins.map_or("off".to_string(), |j| format!("joined and left {j} times"))
    );
    println!("node CPU: {:.1} % of one core over {:.1} s", 100.0 * cpu, (t1 - t0).as_secs_f64());
    // Threads that ended in the window are missing here; the total above has them.
    let per: Vec<String> = th1
        .iter()
        .map(|(k, v)| (k, v.saturating_sub(th0.get(k).copied().unwrap_or(0))))
        .filter(|(_, d)| *d > 0)
        .map(|(k, d)| format!("{k} {:.1}", 100.0 * d as f64 / hz / (t1 - t0).as_secs_f64()))
        .collect();
    println!("per thread (% of one core): {}", per.join(", "));
    println!(
        "command→first output latency (peer): p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms over {} steps",
        1e3 * common::quantile(&lat, 0.5),
        1e3 * common::quantile(&lat, 0.99),
        1e3 * lat.iter().cloned().fold(0.0, f64::max),
        lat.len()
    );
    println!(
        "last diagnostics window: tick compute mean {} µs p99 {} µs max {} µs; jitter mean {} µs p99 {} µs max {} µs; RTF {}; overruns {}; dropped {}",
        d["tick_compute_mean_us"], d["tick_compute_p99_us"], d["tick_compute_max_us"],
        d["tick_jitter_mean_us"], d["tick_jitter_p99_us"], d["tick_jitter_max_us"],
        d["real_time_factor"], d["overruns"], d["dropped_messages"]
    );
    println!("record_messages {}, record_dropped {}", d["record_messages"], d["record_dropped"]);
    let mesh = r["topics"]["mesh_force"]["stamp"].clone();
    let mut s = common::f64s(&mesh);
    s.sort_by(f64::total_cmp);
    let gap = s.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    println!("main peer: {} mesh_force, largest gap {:.1} ms", s.len(), gap * 1e3);
}
