//! What a new user hits on the command line (issue 11): absurd numbers are refused up
//! front with exit 2 and a message naming the argument and the limit, within 2 s and
//! without a panic; the node's `limits.*` parameters bound the offline commands too and
//! raise them the same way.

use std::path::PathBuf;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hypoid_dynamics"))
}

fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli_limits");
    std::fs::create_dir_all(&dir).expect("tmp dir");
    dir.join(name)
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Run with the output directory inside the test's tmp dir.
fn run(args: &[&str]) -> Output {
    bin().args(args).current_dir(tmp("")).output().expect("run")
}

#[test]
fn each_case_of_the_issue_is_refused_naming_argument_and_limit() {
    let bag = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/sweep_1350_1550Hz_113Nm.mcap");
    let bag = bag.to_str().expect("utf-8 path");
    // (arguments, exit code, what stderr must say)
    let cases: Vec<(Vec<&str>, i32, Vec<&str>)> = vec![
        // 1. allocations of terabytes
        (
            vec!["sweep", "--torque", "113", "--from", "100", "--to", "1500", "--step", "1e-9"],
            2,
            vec!["--step", "10000"],
        ),
        (
            vec!["spectrum", "--torque", "113", "--mesh-hz", "300", "--cycles", "1000000000"],
            2,
            vec!["--cycles", "4096"],
        ),
        // 2. silent nonsense, near hangs, beyond the node's limits
        (vec!["spectrum", "--torque", "113", "--mesh-hz", "1e9"], 2, vec!["--mesh-hz", "limits.max_speed = 1000"]),
        (
            vec!["waterfall", "--torque", "113", "--from-rpm", "1000", "--to-rpm", "1e9"],
            2,
            vec!["--to-rpm", "limits.max_speed"],
        ),
        (
            vec!["simulate", "--torque", "226", "--speed", "1e9", "--duration", "0.1"],
            2,
            vec!["--speed", "limits.max_speed"],
        ),
        (
            vec!["sweep", "--torque", "113", "--from", "100", "--to", "1e9", "--step", "1e8"],
            2,
            vec!["--to", "limits.max_speed"],
        ),
        (
            vec!["simulate", "--torque", "1e9", "--speed", "100", "--duration", "0.1"],
            2,
            vec!["--torque", "limits.max_torque = 1000", "-p limits.max_torque:="],
        ),
        (vec!["spectrum", "--torque", "5000", "--mesh-hz", "300"], 2, vec!["--torque", "limits.max_torque"]),
        (
            vec!["simulate", "--torque", "100", "--speed", "100", "--duration", "0.1", "--ramp-to", "900"],
            2,
            vec!["--duration", "limits.max_acceleration = 1000"],
        ),
        // the work limit: tiny frequencies, long runs, many samples
        (
            vec!["sweep", "--torque", "113", "--from", "0.001", "--to", "1", "--step", "0.5"],
            2,
            vec!["work limit", "--from"],
        ),
        (vec!["spectrum", "--torque", "113", "--mesh-hz", "0.01"], 2, vec!["work limit", "--cycles"]),
        (
            vec!["simulate", "--torque", "100", "--speed", "100", "--duration", "1e6"],
            2,
            vec!["--duration", "work limit"],
        ),
        (
            vec!["simulate", "--torque", "100", "--speed", "100", "--duration", "1000"],
            2,
            vec!["--duration", "--sample-rate", "1e7 samples"],
        ),
        (
            vec!["simulate", "--torque", "100", "--speed", "100", "--duration", "1", "--sample-rate", "1e9"],
            2,
            vec!["--sample-rate", "1000000 Hz"],
        ),
        (
            vec!["sweep", "--torque", "113", "--from", "1000", "--to", "1500", "--step", "10", "--km", "1e30"],
            2,
            vec!["--km"],
        ),
        (
            vec![
                "sweep",
                "--torque",
                "113",
                "--from",
                "1000",
                "--to",
                "1500",
                "--step",
                "10",
                "--record-cycles",
                "0.01",
            ],
            2,
            vec!["--record-cycles", "≥ 1"],
        ),
        (
            vec!["waterfall", "--torque", "113", "--from-rpm", "1000", "--to-rpm", "2000", "--max-order", "100"],
            2,
            vec!["--max-order", "32"],
        ),
        (
            vec!["waterfall", "--torque", "113", "--from-rpm", "1000", "--to-rpm", "2000", "--steps", "100000"],
            2,
            vec!["--steps", "1000"],
        ),
        (vec!["replay", bag, "--rate", "1e-9"], 2, vec!["--rate", "0.001"]),
        (vec!["bench", "--seconds", "1e9"], 2, vec!["--seconds", "1e7"]),
        (vec!["bench", "--seconds", "1000", "--sample-rate", "1"], 2, vec!["work limit", "--seconds"]),
        (vec!["bench", "--seconds", "nan"], 2, vec!["--seconds", "finite"]),
        // 10. consistency
        (
            vec!["sweep", "--torque", "0", "--from", "1000", "--to", "1010", "--step", "10"],
            2,
            vec!["--torque 0", "loaded flank"],
        ),
        (vec!["modes", "--torque", "0"], 2, vec!["--torque 0", "loaded flank"]),
        (vec!["simulate", "--torque", "100", "--speed", "100", "--duration", "-1"], 2, vec!["--duration", "> 0", "-1"]),
        (
            vec!["sweep", "--torque", "113", "--from", "1500", "--to", "100", "--step", "10", "--direction", "up"],
            2,
            vec!["--from 1500 Hz is above --to 100 Hz"],
        ),
        (
            vec!["simulate", "--torque", "100", "--speed", "100", "--duration", "0.1", "--out", "x.txt"],
            2,
            vec!["--out x.txt", ".csv", ".mcap"],
        ),
        (vec!["mesh-tables", "--out", "x.txt"], 2, vec!["--out x.txt", ".csv"]),
        (vec!["validate", "--out", "x.txt"], 2, vec!["--out x.txt", ".md"]),
        (vec!["recover", bag, "--out", "x.txt"], 2, vec!["--out x.txt", ".mcap"]),
        (vec!["resim", bag, "--out", "x.txt"], 2, vec!["--out x.txt", ".mcap"]),
        (vec!["modes", "-p", "limits.max_torque=5"], 2, vec!["-p", "NAME:=VALUE"]),
        (vec!["modes", "-p", "limits.max_torqe:=5"], 2, vec!["limits.max_torqe", "unknown"]),
        (
            vec![
                "simulate",
                "--torque",
                "100",
                "--speed",
                "300",
                "--duration",
                "0.001",
                "-p",
                "solver.max_step:=1e-300",
            ],
            2,
            vec!["solver.max_step", "1e-7"],
        ),
        (
            vec!["waterfall", "--torque", "509", "--from-rpm", "3000", "--to-rpm", "3100", "--max-order", "1e-6"],
            2,
            vec!["--max-order", "1–32"],
        ),
        (vec!["mesh-tables", "--check", "/nonexistent/mesh.csv"], 1, vec!["/nonexistent/mesh.csv: cannot read"]),
    ];
    let err_file = tmp("cases_stderr.txt");
    for (args, code, needles) in &cases {
        let args: Vec<String> = args.iter().map(|a| a.to_string()).collect();
        let Ran { code: got, signal, stderr: e, cpu } = run_measured(&args, &[], &err_file);
        assert_eq!((got, signal), (Some(*code), None), "{args:?}: {e}");
        for n in needles {
            assert!(e.contains(n), "{args:?}: stderr should say `{n}`: {e}");
        }
        assert!(!e.contains("panicked") && !e.contains("line 0"), "{args:?}: {e}");
        // CPU time: a shared machine's wait for a core is not the command's work.
        assert!(cpu < Duration::from_secs(2), "{args:?} took {cpu:?} of CPU");
    }
}

#[test]
fn limits_are_raised_as_on_the_node_and_coast_torque_is_accepted() {
    // A coast torque gives the modes of |T| (the linear model's coast flank mirrors the drive).
    let o = run(&["modes", "--json", "--torque=-200,200"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let f = |i: usize| -> Vec<f64> {
        v["torques"][i]["modes"].as_array().expect("modes").iter().filter_map(|m| m["frequency_hz"].as_f64()).collect()
    };
    assert_eq!(v["torques"][0]["torque_nm"].as_f64(), Some(-200.0));
    assert_eq!(f(0), f(1));
    let o = run(&["modes", "--torque", "-200,113"]);
    assert!(o.status.success(), "a list starting with a coast torque: {}", text(&o.stderr));
    // Beyond the default limit, then raised with -p as the node's parameter.
    let o = run(&["modes", "--torque", "1500"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    let o = run(&["modes", "--torque", "1500", "-p", "limits.max_torque:=2000"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("beyond the highest mesh level"), "{}", text(&o.stderr));
    // The same limit in a params file.
    let params = tmp("limits.yaml");
    std::fs::write(&params, "/**:\n  ros__parameters:\n    limits:\n      max_torque: 100.0\n").expect("write");
    let o = run(&["modes", "--torque", "113", "--params", params.to_str().expect("path")]);
    assert!(text(&o.stderr).contains("limits.max_torque = 100 N·m"), "{}", text(&o.stderr));
}

#[test]
fn help_version_and_reports_say_what_they_do() {
    let o = run(&["--version"]);
    assert_eq!(text(&o.stdout).trim(), format!("hypoid_dynamics {}", env!("CARGO_PKG_VERSION")));
    let o = run(&["--help"]);
    let help = text(&o.stdout);
    let line = help.lines().find(|l| l.trim_start().starts_with("simulate")).unwrap_or_default();
    assert!(line.contains("CSV") && line.contains("MCAP"), "{line}");
    let o = run(&["bench", "--help"]);
    assert!(!text(&o.stdout).contains("issue"), "{}", text(&o.stdout));
    let o = run(&["node", "--help"]);
    assert!(text(&o.stdout).contains("--log-level") && text(&o.stdout).contains("-p name:=value"));
    // mesh-tables --check prints a verdict.
    let good = tmp("good_tables.csv");
    let o = run(&["mesh-tables", "--out", good.to_str().expect("path")]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let o = run(&["mesh-tables", "--check", good.to_str().expect("path")]);
    assert!(o.status.success() && text(&o.stdout).contains(": OK, a valid mesh table file"), "{}", text(&o.stdout));
    // waterfall lists every file it writes.
    let o =
        run(&["waterfall", "--torque", "509", "--from-rpm", "3000", "--to-rpm", "3100", "--steps", "2", "--out", "wf"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    for f in ["waterfall.csv", "waterfall.json", "waterfall_order.png", "waterfall_order.svg"] {
        assert!(text(&o.stderr).contains(&format!("wrote wf/{f}")), "{f}: {}", text(&o.stderr));
        assert!(tmp("wf").join(f).exists(), "{f}");
    }
}

#[test]
fn info_of_a_cut_file_says_how_much_recover_gets_back() {
    // Several chunks (4 MiB each before compression), cut inside the last.
    let src = tmp("three_chunks.mcap");
    let o = run(&[
        "simulate",
        "--torque",
        "226",
        "--speed",
        "300",
        "--duration",
        "5",
        "--out",
        src.to_str().expect("path"),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let bytes = std::fs::read(&src).expect("bag");
    let cut = tmp("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).expect("write");
    let o = run(&["info", cut.to_str().expect("path")]);
    let e = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("truncated or corrupt") && e.contains("recover"), "{e}");
    let fixed = tmp("cut_fixed.mcap");
    let o = run(&["recover", cut.to_str().expect("path"), "--out", fixed.to_str().expect("path")]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let o = run(&["info", "--json", fixed.to_str().expect("path")]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let n = v["messages"].as_u64().expect("messages");
    assert!(n > 0 && e.contains(&format!("{n} messages are readable up to the damage")), "{n}: {e}");
}

#[test]
fn no_command_writes_over_its_input() {
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/sweep_1350_1550Hz_113Nm.mcap");
    let bag = tmp("own_input.mcap");
    std::fs::copy(&src, &bag).expect("copy");
    let original = std::fs::read(&bag).expect("read");
    let link = tmp("own_input_link.mcap");
    let hard = tmp("own_input_hard.mcap");
    let _ = std::fs::remove_file(&link);
    let _ = std::fs::remove_file(&hard);
    std::os::unix::fs::symlink(&bag, &link).expect("symlink");
    std::fs::hard_link(&bag, &hard).expect("hard link");
    let b = bag.to_str().expect("path").to_string();
    let dotted = format!("{}/../cli_limits/own_input.mcap", tmp("").display());
    let (l, h) = (link.to_str().expect("path").to_string(), hard.to_str().expect("path").to_string());
    let tables = tmp("own_tables.csv");
    let o = run(&["mesh-tables", "--out", tables.to_str().expect("path")]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let tables_before = std::fs::read(&tables).expect("tables");
    let t = tables.to_str().expect("path").to_string();
    let set_tables = format!("mesh.tables:={t}");
    let cases: Vec<Vec<&str>> = vec![
        vec!["recover", &b, "--out", &b],
        vec!["recover", &b, "--out", &dotted],
        vec!["recover", &b, "--out", &l],
        vec!["recover", &l, "--out", &h],
        vec!["resim", &b, "--out", &b],
        vec!["resim", &b, "--out", &h],
        vec!["simulate", "--torque", "100", "--speed", "100", "--duration", "0.01", "-p", &set_tables, "--out", &t],
        vec!["mesh-tables", "-p", &set_tables, "--out", &t],
    ];
    for args in &cases {
        let o = run(args);
        let e = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains("is the input"), "{args:?}: {e}");
        assert_eq!(std::fs::read(&bag).expect("read"), original, "{args:?} changed its input");
        assert_eq!(std::fs::read(&tables).expect("read"), tables_before, "{args:?} changed the tables");
    }
    // Another file is fine.
    let other = tmp("own_input_recovered.mcap");
    let o = run(&["recover", &b, "--out", other.to_str().expect("path")]);
    assert!(o.status.success(), "{}", text(&o.stderr));
}

/// A small deterministic generator (xorshift64*): the same cases on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// A number of any magnitude and sign: ±m·10^e, e in −320..320.
    fn number(&mut self) -> String {
        let sign = if self.next().is_multiple_of(2) { "" } else { "-" };
        let e = (self.unit() * 640.0) as i32 - 320;
        format!("{sign}{:.3}e{e}", 1.0 + 9.0 * self.unit())
    }
    /// An integer of any size (and sometimes negative).
    fn integer(&mut self) -> String {
        let bits = self.next() % 64;
        let v = self.next() >> (63 - bits);
        if self.next().is_multiple_of(5) {
            format!("-{v}")
        } else {
            v.to_string()
        }
    }
}

/// Values a user may type for a number: huge, tiny, negative, zero, NaN, infinite,
/// beyond every integer type, not a number at all.
const SPECIAL: [&str; 22] = [
    "1e300",
    "-1e300",
    "1e-300",
    "-1e-300",
    "0",
    "-0",
    "-1",
    "nan",
    "-NaN",
    "inf",
    "-inf",
    "1e999",
    "18446744073709551616",
    "-18446744073709551616",
    "4294967297",
    "1e9",
    "-1e9",
    "1e-9",
    "0.5",
    "abc",
    "",
    "1,2",
];

/// CPU time (user + system) a refused or accepted run of the property test may take.
/// CPU time, not wall time: the machine may be shared, and a run waiting for a core is
/// not a run doing too much.
const RUN_LIMIT: Duration = Duration::from_secs(5);
/// Wall time after which a run is taken to hang (killed, and the test fails).
const HANG_LIMIT: Duration = Duration::from_secs(60);

/// How a run ended.
struct Ran {
    code: Option<i32>,
    signal: Option<i32>,
    stderr: String,
    cpu: Duration,
}

/// Runs `args` with `env`, stderr to `err_file`; reaps it with wait4 for its CPU time.
/// A run past [`HANG_LIMIT`] of wall time is killed and fails the test.
#[allow(clippy::zombie_processes)] // reaped by wait4 below, which std's Child cannot see
fn run_measured(args: &[String], env: &[(&str, &str)], err_file: &std::path::Path) -> Ran {
    let err = std::fs::File::create(err_file).expect("stderr file");
    let child = bin()
        .args(args)
        .current_dir(tmp(""))
        .envs(env.iter().copied())
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(err)
        .spawn()
        .expect("spawn");
    let pid = child.id() as libc::pid_t;
    let t = Instant::now();
    let (status, usage) = loop {
        let mut status = 0;
        // SAFETY: wait4 writes only into the two locals it is given; rusage is plain data.
        let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
        let r = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
        assert!(r >= 0, "wait4: {}", std::io::Error::last_os_error());
        if r == pid {
            break (status, usage);
        }
        if t.elapsed() > HANG_LIMIT {
            // SAFETY: kill and a blocking wait4 on our own child.
            unsafe {
                libc::kill(pid, libc::SIGKILL);
                libc::wait4(pid, &mut status, 0, std::ptr::null_mut());
            }
            panic!("{args:?} still running after {HANG_LIMIT:?}");
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let tv = |t: libc::timeval| Duration::from_secs(t.tv_sec as u64) + Duration::from_micros(t.tv_usec as u64);
    Ran {
        code: libc::WIFEXITED(status).then(|| libc::WEXITSTATUS(status)),
        signal: libc::WIFSIGNALED(status).then(|| libc::WTERMSIG(status)),
        stderr: std::fs::read_to_string(err_file).unwrap_or_default(),
        cpu: tv(usage.ru_utime) + tv(usage.ru_stime),
    }
}

#[test]
fn random_arguments_never_panic_abort_or_run_past_the_limit() {
    // Accepted runs are held to 2 s of model time (a fraction of a second of wall time)
    // by lowering the work limit; everything else must be refused up front.
    let work_limit = "2";
    let dir = tmp("prop");
    std::fs::create_dir_all(&dir).expect("dir");
    let d = |f: &str| dir.join(f).to_str().expect("path").to_string();
    let bag = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bags/sweep_1350_1550Hz_113Nm.mcap");
    let bag = bag.to_str().expect("path").to_string();
    // (base arguments, the numeric options to vary: name and whether it is an integer)
    type Spec = (Vec<String>, Vec<(&'static str, bool)>);
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<String>>();
    let specs: Vec<Spec> = vec![
        (s(&["modes", "--torque", "113"]), vec![("--torque", false)]),
        (
            s(&["simulate", "--torque", "100", "--speed", "300", "--duration", "0.01", "--out", &d("p.csv")]),
            vec![
                ("--torque", false),
                ("--speed", false),
                ("--duration", false),
                ("--ramp-to", false),
                ("--sample-rate", false),
            ],
        ),
        (
            s(&["simulate", "--torque", "100", "--speed-rpm", "3000", "--duration", "0.01", "--out", &d("p.mcap")]),
            vec![("--speed-rpm", false), ("--duration", false), ("--ramp-to-rpm", false), ("--sample-rate", false)],
        ),
        (
            s(&[
                "sweep",
                "--torque",
                "113",
                "--from",
                "1000",
                "--to",
                "1010",
                "--step",
                "10",
                "--settle-cycles",
                "5",
                "--record-cycles",
                "2",
                "--quiet",
                "--out",
                &d("sweep"),
            ]),
            vec![
                ("--torque", false),
                ("--from", false),
                ("--to", false),
                ("--step", false),
                ("--settle-cycles", false),
                ("--record-cycles", false),
                ("--harmonics", true),
                ("--km", false),
            ],
        ),
        (
            s(&["spectrum", "--torque", "226", "--cycles", "4", "--settle-cycles", "5", "--out", &d("spectrum")]),
            vec![("--mesh-hz", false), ("--speed", false), ("--speed-rpm", false)],
        ),
        (
            s(&[
                "spectrum",
                "--torque",
                "226",
                "--mesh-hz",
                "580",
                "--cycles",
                "4",
                "--settle-cycles",
                "5",
                "--out",
                &d("spectrum"),
            ]),
            vec![("--torque", false), ("--cycles", true), ("--settle-cycles", false)],
        ),
        (
            s(&[
                "waterfall",
                "--torque",
                "509",
                "--from-rpm",
                "3000",
                "--to-rpm",
                "3100",
                "--steps",
                "2",
                "--quiet",
                "--out",
                &d("waterfall"),
            ]),
            vec![
                ("--torque", false),
                ("--from-rpm", false),
                ("--to-rpm", false),
                ("--steps", true),
                ("--max-order", false),
            ],
        ),
        (
            s(&["bench", "--seconds", "0.01", "--repeat", "1", "--sample-rate", "1000"]),
            vec![("--seconds", false), ("--repeat", true), ("--sample-rate", false)],
        ),
        (
            s(&["resim", &bag, "--out", &d("resim.mcap")]),
            vec![("-p limits.max_speed", false), ("-p limits.max_torque", false)],
        ),
        (s(&["calibrate"]), vec![("-p system.pinion_mass", false)]),
        (s(&["mesh-tables"]), vec![("-p mesh.contact.nodes", true), ("-p mesh.contact.lengthwise_travel", false)]),
    ];
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut jobs: Vec<Vec<String>> = vec![];
    for (base, options) in &specs {
        for &(opt, integer) in options {
            let mut values: Vec<String> = SPECIAL.iter().map(|v| v.to_string()).collect();
            values.extend((0..6).map(|_| if integer { rng.integer() } else { rng.number() }));
            for v in values {
                let mut args = base.clone();
                match opt.strip_prefix("-p ") {
                    Some(key) => args.extend(["-p".to_string(), format!("{key}:={v}")]),
                    None => match args.iter().position(|a| a == opt) {
                        Some(i) => args[i + 1] = v,
                        None => args.extend([opt.to_string(), v]),
                    },
                }
                jobs.push(args);
            }
        }
    }
    // replay opens DDS for any rate it accepts: only values it must refuse.
    for v in ["0", "-1", "nan", "inf", "-inf", "1e-300", "1e300", "1e-9", "abc"] {
        jobs.push(s(&["replay", &bag, "--rate", v]));
    }
    // Files that are not recordings.
    for i in 0..4 {
        let f = d(&format!("garbage_{i}.mcap"));
        let mut bytes: Vec<u8> = (0..64 + 997 * i).map(|_| rng.next() as u8).collect();
        if i % 2 == 1 {
            bytes.splice(0..0, b"\x89MCAP0\r\n".iter().copied());
        }
        std::fs::write(&f, bytes).expect("write");
        jobs.push(s(&["info", &f]));
        jobs.push(s(&["recover", &f, "--out", &d(&format!("garbage_{i}_fixed.mcap"))]));
        jobs.push(s(&["resim", &f, "--out", &d(&format!("garbage_{i}_resim.mcap"))]));
    }
    let total = jobs.len();
    let started = Instant::now();
    let queue = std::sync::Arc::new(std::sync::Mutex::new(jobs));
    let workers: Vec<_> = (0..2)
        .map(|w| {
            let queue = queue.clone();
            let err_file = dir.join(format!("stderr_{w}.txt"));
            std::thread::spawn(move || {
                let mut seen = (0usize, 0usize, Duration::ZERO); // (accepted, refused, most CPU)
                loop {
                    let Some(args) = queue.lock().expect("queue").pop() else { break };
                    let env = [
                        ("HYPOID_DYNAMICS_MAX_MODEL_SECONDS", work_limit),
                        ("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"),
                    ];
                    let Ran { code, signal, stderr: e, cpu: dt } = run_measured(&args, &env, &err_file);
                    assert!(signal.is_none() && !e.contains("panicked"), "{args:?}: signal {signal:?} or panic: {e}");
                    assert!(dt < RUN_LIMIT, "{args:?} used {dt:?} of CPU, past {RUN_LIMIT:?}");
                    assert!(matches!(code, Some(0..=2)), "{args:?}: exit {code:?}: {e}");
                    if code == Some(0) {
                        seen.0 += 1;
                    } else {
                        seen.1 += 1;
                        assert!(e.contains("error"), "{args:?}: exit {code:?} without a message: {e}");
                    }
                    seen.2 = seen.2.max(dt);
                }
                seen
            })
        })
        .collect();
    let mut sum = (0, 0, Duration::ZERO);
    for w in workers {
        let (a, r, most_cpu) = w.join().expect("worker");
        sum = (sum.0 + a, sum.1 + r, sum.2.max(most_cpu));
    }
    println!(
        "{total} runs in {:?}: {} accepted, {} refused, most CPU time in one run {:?}",
        started.elapsed(),
        sum.0,
        sum.1,
        sum.2
    );
    assert_eq!(sum.0 + sum.1, total);
    assert!(sum.0 > 20 && sum.1 > 200, "both outcomes exercised: {sum:?}");
}
