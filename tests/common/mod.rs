//! Shared helpers for the integration tests that drive hypoid_dynamics from a
//! third-party DDS peer (Eclipse Cyclone DDS via PyPI `cyclonedds`, see tests/peer/).
//! What they need from outside the cargo graph (the Python venv, Cyclone's C library)
//! comes from `bash .ci/setup`, never from a test.
//!
//! Include with `mod common;`. Every test binary uses a different subset, hence the
//! blanket `dead_code` allowance.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::fs;
use std::io::{Read, Write};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Mutex, OnceLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde_json::Value;

/// Directory holding peer.py and requirements.txt.
pub fn peer_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests").join("peer")
}

/// The cargo target directory these tests were built into. `CARGO_TARGET_TMPDIR` is
/// `<target>/tmp` and is baked in at compile time, so this holds even when the test
/// binary runs without cargo's environment.
pub fn target_dir() -> PathBuf {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    tmp.parent().map(Path::to_path_buf).unwrap_or_else(|| tmp.to_path_buf())
}

// ------------------------------------------------------------------ Python venv

/// Bumped when the way the venv is built changes, so old venvs count as stale.
/// `.ci/setup` writes the same format.
const VENV_FORMAT: &str = "pyenv-v1";

/// FNV-1a: a hash that stays the same across Rust releases (unlike DefaultHasher),
/// and that `.ci/setup` recomputes in a few lines of Python.
fn fnv1a64(parts: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for b in p.iter().chain(&[0xffu8]) {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// The test venv's directory: `$HYPOID_PYENV`, else `<target>/pyenv` (the rule
/// `.ci/setup` follows).
pub fn venv_dir() -> PathBuf {
    std::env::var_os("HYPOID_PYENV").map(PathBuf::from).unwrap_or_else(|| target_dir().join("pyenv"))
}

/// What `.ci/setup` writes to `<venv>/.hypoid-stamp` for the current requirements.txt
/// and base interpreter (`$HYPOID_PYTHON`, default `python3`).
fn venv_stamp() -> String {
    let base_python = std::env::var("HYPOID_PYTHON").unwrap_or_else(|_| "python3".to_string());
    let req = peer_dir().join("requirements.txt");
    let req_text = fs::read(&req).unwrap_or_else(|e| panic!("cannot read {}: {e}", req.display()));
    format!("{VENV_FORMAT} {:016x}", fnv1a64(&[VENV_FORMAT.as_bytes(), base_python.as_bytes(), &req_text]))
}

fn find_venv() -> PathBuf {
    let venv = venv_dir();
    let py = venv.join("bin").join("python");
    let stamp = venv.join(".hypoid-stamp");
    let want = venv_stamp();
    let have = fs::read_to_string(&stamp).ok();
    if py.exists() && have.as_deref().map(str::trim_end) == Some(want.as_str()) {
        return py;
    }
    let why = match (py.exists(), have) {
        (false, _) => format!("{} does not exist", py.display()),
        (true, None) => format!("{} is missing (a half-built venv)", stamp.display()),
        (true, Some(h)) => format!(
            "it is stale: its stamp is `{}`, tests/peer/requirements.txt (or $HYPOID_PYTHON) now needs `{want}`",
            h.trim_end()
        ),
    };
    panic!(
        "the tests' Python venv {} is not ready: {why}.\n\
         The tests do not install anything: run `bash .ci/setup` first (it builds the venv \
         from tests/peer/requirements.txt, and installs Cyclone DDS's C library).",
        venv.display()
    );
}

/// The Python interpreter of the test venv (`<target>/pyenv`, or `$HYPOID_PYENV`),
/// which `bash .ci/setup` builds from tests/peer/requirements.txt. The tests never
/// build or change it: a missing venv, or one whose stamp does not match the current
/// requirements, panics naming `bash .ci/setup`.
pub fn python() -> PathBuf {
    static PY: OnceLock<PathBuf> = OnceLock::new();
    PY.get_or_init(find_venv).clone()
}

// ------------------------------------------------------------------ DDS isolation

/// Cyclone DDS configuration that keeps all traffic on 127.0.0.1: that interface
/// only, no multicast (discovery is unicast SPDP to the participant-index ports of
/// 127.0.0.1, which is where rustdds listens and also sends), participant index
/// auto (up to 32 participants per domain on the host), a 1 s SPDP period so a
/// peer started before the node finds it quickly, and a receive buffer of up to
/// 4 MiB (the kernel's rmem_max here) for rustdds' bursts of reliable fragments.
pub fn cyclone_config_xml() -> String {
    concat!(
        r#"<CycloneDDS xmlns="https://cdds.io/config"><Domain Id="any">"#,
        r#"<General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces>"#,
        r#"<AllowMulticast>false</AllowMulticast></General>"#,
        r#"<Discovery><ParticipantIndex>auto</ParticipantIndex>"#,
        r#"<MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>"#,
        r#"<SPDPInterval>1s</SPDPInterval>"#,
        r#"<Peers><Peer address="127.0.0.1"/></Peers></Discovery>"#,
        r#"<Internal><SocketReceiveBufferSize min="default" max="4MB"/></Internal>"#,
        r#"</Domain></CycloneDDS>"#
    )
    .to_string()
}

/// Environment for a Cyclone peer process on `domain`: `ROS_DOMAIN_ID` and a
/// loopback-only `CYCLONEDDS_URI`.
pub fn cyclone_env(domain: u32) -> Vec<(String, String)> {
    vec![("ROS_DOMAIN_ID".to_string(), domain.to_string()), ("CYCLONEDDS_URI".to_string(), cyclone_config_xml())]
}

/// Environment for the node under test on `domain`: `ROS_DOMAIN_ID`, the standard
/// ROS 2 "localhost only" switches (Jazzy's `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`
/// and the older `ROS_LOCALHOST_ONLY=1`), which the node should map to rustdds'
/// `DomainParticipantBuilder::with_only_networks([127.0.0.1])` (otherwise rustdds
/// sends discovery multicast out of every multicast-capable interface), and
/// `RUST_LOG` quietening rustdds' loopback warnings.
pub fn node_env(domain: u32) -> Vec<(String, String)> {
    vec![
        ("ROS_DOMAIN_ID".to_string(), domain.to_string()),
        ("ROS_AUTOMATIC_DISCOVERY_RANGE".to_string(), "LOCALHOST".to_string()),
        ("ROS_LOCALHOST_ONLY".to_string(), "1".to_string()),
        ("RUST_LOG".to_string(), "warn,rustdds=error".to_string()),
    ]
}

/// Domains handed out in this process, each held by a TCP listener so that other
/// test processes skip it. TCP and UDP port spaces are separate, so the listener on
/// `7400 + 250*d + 249` never gets in the way of DDS (all UDP).
static DOMAIN_GUARDS: Mutex<Vec<TcpListener>> = Mutex::new(Vec::new());
static DOMAIN_NEXT: AtomicU32 = AtomicU32::new(0);

/// A `ROS_DOMAIN_ID` in 1..=101 not handed out before in this process and not held
/// by another process using this function (e.g. test binaries run in parallel by
/// nextest). Domain 0 is left alone for whatever else runs on the machine. ROS 2's
/// guidance for Linux: 0..=101, whose DDS ports (7400 + 250·d + 10 + 2·id + 1, up to
/// 32 725 for d = 101 and participant id 32) stay below Linux's ephemeral range
/// (32 768–60 999), where any process's ephemeral socket could sit on a discovery port.
/// The TCP port bound as the cross-process lock is only a lock: TCP and UDP ports are
/// separate.
pub fn free_domain() -> u32 {
    const DOMAINS: u32 = 101;
    let start = std::process::id() % DOMAINS;
    for _ in 0..DOMAINS {
        let k = DOMAIN_NEXT.fetch_add(1, Ordering::Relaxed);
        let d = 1 + (start + k) % DOMAINS;
        if let Ok(l) = TcpListener::bind(("127.0.0.1", (7400 + 250 * d + 249) as u16)) {
            DOMAIN_GUARDS.lock().unwrap_or_else(|e| e.into_inner()).push(l);
            return d;
        }
    }
    panic!("no free ROS domain id in 1..=101");
}

// ------------------------------------------------------------------ running Python

/// A `Command` running `script` (a path relative to tests/peer/, e.g. "peer.py" or
/// another helper script) with the venv's Python and the peer environment for `domain`.
/// Bytecode caches go under the target dir so the source tree stays clean.
pub fn python_command(script: &str, domain: u32) -> Command {
    let mut cmd = Command::new(python());
    cmd.arg(peer_dir().join(script))
        .current_dir(peer_dir())
        .envs(cyclone_env(domain))
        .env("PYTHONUNBUFFERED", "1")
        .env("PYTHONPYCACHEPREFIX", target_dir().join("pycache"))
        .stdin(Stdio::null());
    cmd
}

/// SIGINT `child` (as Ctrl-C would), wait up to `timeout`, then SIGKILL: its exit code
/// and what it printed on stderr.
pub fn interrupt(mut child: Child, timeout: Duration) -> (Option<i32>, String) {
    let _ = Command::new("kill").arg("-INT").arg(child.id().to_string()).status();
    let deadline = Instant::now() + timeout;
    while matches!(child.try_wait(), Ok(None)) {
        if Instant::now() > deadline {
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    match child.wait_with_output() {
        Ok(out) => (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned()),
        Err(e) => (None, format!("waiting for the node: {e}")),
    }
}

/// The hypoid_dynamics binary as a child process on `domain` (the node's test
/// environment, [`node_env`]), stderr captured; killed if dropped unstopped.
pub struct NodeProcess(Option<Child>);

impl NodeProcess {
    /// Start the binary with `args` (e.g. `node --ros-args ...` or `--ros-args ...`).
    pub fn spawn(domain: u32, args: &[&str]) -> NodeProcess {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_hypoid_dynamics"));
        cmd.args(args).envs(node_env(domain)).stdout(Stdio::null()).stderr(Stdio::piped());
        NodeProcess(Some(cmd.spawn().expect("start node")))
    }

    /// SIGINT, then wait (10 s at most): the exit status and the node's log.
    pub fn stop(mut self) -> (Option<i32>, String) {
        let child = self.0.take().expect("running");
        interrupt(child, Duration::from_secs(10))
    }
}

impl Drop for NodeProcess {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// A running peer (or any Python helper); killed on drop if still running.
pub struct PeerProcess {
    child: Option<Child>,
    out: Option<JoinHandle<String>>,
    err: Option<JoinHandle<String>>,
    what: String,
}

fn reader_thread<R: Read + Send + 'static>(mut r: R) -> JoinHandle<String> {
    std::thread::spawn(move || {
        let mut buf = Vec::new();
        let _ = r.read_to_end(&mut buf);
        String::from_utf8_lossy(&buf).into_owned()
    })
}

impl PeerProcess {
    /// Start `cmd` with stdout and stderr captured (drained by threads, so a chatty
    /// process never blocks on a full pipe).
    pub fn spawn(mut cmd: Command) -> PeerProcess {
        let what = format!("{cmd:?}");
        let mut child =
            cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap_or_else(|e| panic!("spawn {what}: {e}"));
        let out = child.stdout.take().map(reader_thread);
        let err = child.stderr.take().map(reader_thread);
        PeerProcess { child: Some(child), out, err, what }
    }

    pub fn id(&self) -> u32 {
        self.child.as_ref().map(Child::id).unwrap_or(0)
    }

    /// Wait up to `timeout` for exit; returns (status, stdout, stderr). On timeout the
    /// process is killed and the test panics, showing its stderr.
    pub fn wait_output(mut self, timeout: Duration) -> (ExitStatus, String, String) {
        let mut child = self.child.take().expect("child");
        let deadline = Instant::now() + timeout;
        let status = loop {
            match child.try_wait() {
                Ok(Some(s)) => break Some(s),
                Ok(None) if Instant::now() >= deadline => break None,
                Ok(None) => std::thread::sleep(Duration::from_millis(20)),
                Err(e) => panic!("waiting for {}: {e}", self.what),
            }
        };
        if status.is_none() {
            let _ = child.kill();
            let _ = child.wait();
        }
        let out = self.out.take().map(|h| h.join().unwrap_or_default()).unwrap_or_default();
        let err = self.err.take().map(|h| h.join().unwrap_or_default()).unwrap_or_default();
        match status {
            Some(s) => (s, out, err),
            None => panic!(
                "{} did not finish within {timeout:?}; killed\n--- stdout ---\n{out}\n--- stderr ---\n{err}",
                self.what
            ),
        }
    }

    /// Wait for the peer and parse its JSON report (the last non-empty stdout line).
    /// Panics, with stderr, on timeout, non-zero exit, bad JSON or `"ok": false`.
    pub fn wait_json(self, timeout: Duration) -> Value {
        let what = self.what.clone();
        let (status, out, err) = self.wait_output(timeout);
        let line = out.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("");
        let parsed: Result<Value, _> = serde_json::from_str(line);
        match parsed {
            Ok(v) if status.success() && v.get("ok") == Some(&Value::Bool(true)) => v,
            Ok(v) => panic!("{what} failed ({status}): {v}\n--- stderr ---\n{err}"),
            Err(e) => panic!("{what} ({status}) printed no JSON ({e})\n--- stdout ---\n{out}\n--- stderr ---\n{err}"),
        }
    }

    /// Kill now (if still running) and return what it printed.
    pub fn kill(mut self) -> (String, String) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
        let out = self.out.take().map(|h| h.join().unwrap_or_default()).unwrap_or_default();
        let err = self.err.take().map(|h| h.join().unwrap_or_default()).unwrap_or_default();
        (out, err)
    }
}

impl Drop for PeerProcess {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Start tests/peer/peer.py on `domain` with `args` (see `peer.py --help`); collect
/// the report later with [`PeerProcess::wait_json`]. Use this when the node must be
/// started after the peer, or to run both concurrently.
pub fn spawn_peer<I, S>(domain: u32, args: I) -> PeerProcess
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let mut cmd = python_command("peer.py", domain);
    cmd.args(args);
    PeerProcess::spawn(cmd)
}

/// Run tests/peer/peer.py to completion and return its JSON report.
pub fn run_peer<I, S>(domain: u32, args: I, timeout: Duration) -> Value
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    spawn_peer(domain, args).wait_json(timeout)
}

// ------------------------------------------------------------------ reading the report

/// A JSON array of numbers as f64s; `null` (how the peer writes NaN/inf) becomes NaN.
pub fn f64s(v: &Value) -> Vec<f64> {
    v.as_array().map(|a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect()).unwrap_or_default()
}

/// `q`-quantile (0..=1) of `xs` by linear interpolation; NaN for an empty slice.
pub fn quantile(xs: &[f64], q: f64) -> f64 {
    let mut v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let pos = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (i, frac) = (pos.floor() as usize, pos.fract());
    if i + 1 < v.len() {
        v[i] * (1.0 - frac) + v[i + 1] * frac
    } else {
        v[i]
    }
}

/// Writes `text` to a file under the target tmp dir and returns its path (for
/// params files or logs a test wants to keep).
pub fn write_tmp(name: &str, text: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    fs::create_dir_all(&dir).expect("create CARGO_TARGET_TMPDIR");
    let p = dir.join(name);
    let mut f = fs::File::create(&p).unwrap_or_else(|e| panic!("create {}: {e}", p.display()));
    f.write_all(text.as_bytes()).expect("write tmp file");
    p
}

// ------------------------------------------------------------------ recordings

/// The independent reader's summary of one MCAP file (tests/peer/read_bag.py: PyPI
/// `mcap` + `mcap-ros2-support`).
pub fn read_bag(file: &Path) -> Value {
    let out = Command::new(python()).arg(peer_dir().join("read_bag.py")).arg(file).output().expect("python");
    assert!(out.status.success(), "read_bag.py: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("json")
}

/// `topic=count` pairs from the node's shutdown log line ("message counts: ...").
pub fn node_counts(log: &str) -> Vec<(String, u64)> {
    let line =
        log.lines().find(|l| l.contains("message counts:")).unwrap_or_else(|| panic!("no counts in log:\n{log}"));
    line.split("message counts:")
        .nth(1)
        .unwrap_or("")
        .split_whitespace()
        .filter_map(|kv| kv.split_once('=').and_then(|(k, v)| Some((k.to_string(), v.parse().ok()?))))
        .collect()
}
