//! A matched peer hears the node again soon after an outage longer than the DDS
//! participant lease (issue 29, item 10), without any new participant joining the
//! domain: the node stopped (SIGSTOP) for longer than the peer's lease, or every
//! datagram lost, both ways, for longer than it.
//!
//! When the node itself was stopped, the time it was stopped does not count against
//! the peer's lease (it could not hear the peer; what the peer sent meanwhile waits
//! in its sockets), so the node keeps the peer; when datagrams were lost, it drops
//! the peer when the lease runs out, and must rediscover it from the peer's next SPDP
//! announcement (DDSI-RTPS 8.5.3). Either way the peer must hear it again within 5 s.
//!
//! The Cyclone peer (tests/peer/lease_peer.py) runs in a private network namespace
//! (`unshare -rn`), where it starts the node, so that it can cut loopback for the
//! blackout. It announces a 3 s lease, so a 7 s outage outlasts it (the node checks
//! leases every 2 s).

mod common;

use std::process::Command;
use std::time::Duration;

use serde_json::Value;

/// Seconds within which the peer must hear the node again after the outage.
const RECOVERY_S: f64 = 5.0;

fn run(mode: &str) -> (Value, String) {
    let domain = common::free_domain();
    let log = common::target_dir().join("tmp").join(format!("lease_{mode}_{domain}_node.log"));
    let py = common::python_command("lease_peer.py", domain);
    let mut cmd = Command::new("unshare");
    cmd.arg("-rn").arg(py.get_program()).args(py.get_args());
    for (k, v) in py.get_envs() {
        if let Some(v) = v {
            cmd.env(k, v);
        }
    }
    if let Some(dir) = py.get_current_dir() {
        cmd.current_dir(dir);
    }
    let mut node_env = common::node_env(domain);
    // Discovery's lease decisions in the node's log, for the failure message.
    node_env.retain(|(k, _)| k != "RUST_LOG");
    cmd.envs(node_env).env("RUST_LOG", "warn,rustdds=error,rustdds::discovery=info");
    cmd.args(["--domain", &domain.to_string(), "--mode", mode, "--pause", "7", "--after", "7", "--lease", "3"])
        .arg("--node-log")
        .arg(&log)
        .arg("--")
        .arg(env!("CARGO_BIN_EXE_hypoid_dynamics"))
        .args(["node", "--ros-args", "-p", "record.enabled:=false"]);
    let report = common::PeerProcess::spawn(cmd).wait_json(Duration::from_secs(90));
    let node_log = std::fs::read_to_string(&log).unwrap_or_default();
    (report, node_log)
}

fn check(mode: &str) {
    let (r, node_log) = run(mode);
    let lost = node_log.matches("deleting participant proxy").count();
    let unknown = node_log.matches("alive update for unknown").count();
    let rediscovered = node_log.matches("rediscovering it").count();
    let stalls = node_log.matches("Discovery was stalled").count();
    eprintln!(
        "{mode}: {r} (node log: {lost} lease expiries, {unknown} alive updates for unknown \
         participants, {rediscovered} rediscoveries after expiry, {stalls} stalls seen)"
    );
    assert!(r["before_batches"].as_u64().unwrap_or(0) > 0, "{mode}: no samples before the outage: {r}");
    let recovered = r["recovered_after"].as_f64();
    assert!(
        recovered.is_some_and(|s| s <= RECOVERY_S),
        "{mode}: the peer did not hear the node within {RECOVERY_S} s of the outage's end: {r}\n\
         --- node log ---\n{node_log}"
    );
    match mode {
        // The node could not hear the peer while it was stopped: that time does not
        // count against the peer's lease, and the node announces itself at once.
        "stop-node" => {
            assert!(stalls > 0, "the node did not notice its stall\n{node_log}");
            assert_eq!(lost, 0, "the node dropped the peer for the node's own stall\n{node_log}");
        }
        // The peer's lease ran out in the node: rediscovered from its next SPDP message.
        _ => {
            assert!(lost > 0, "{mode}: the outage did not outlast the peer's lease in the node: {r}\n{node_log}");
            assert!(rediscovered > 0, "{mode}: the peer was not rediscovered after expiry\n{node_log}");
        }
    }
    assert_eq!(r["node_exit"].as_i64(), Some(0), "{mode}: the node did not exit cleanly: {r}\n{node_log}");
}

/// The node stopped for longer than the peer's lease.
#[test]
fn a_peer_hears_the_node_again_after_a_stop_longer_than_the_lease() {
    check("stop-node");
}

/// No datagram passes, either way, for longer than the peer's lease.
#[test]
fn a_peer_hears_the_node_again_after_a_blackout_longer_than_the_lease() {
    check("blackout");
}
