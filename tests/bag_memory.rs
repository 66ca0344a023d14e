//! Long recordings (issue 12): `info`, `replay`, `resim` and `recover` on a generated
//! bag of ≥ 200 MiB in bounded memory. Each tool runs as a child process; its peak RSS
//! is read from /proc/<pid>/status (VmHWM, sampled while it runs) and from the kernel's
//! own account at exit (wait4's ru_maxrss), and the larger of the two must stay under
//! [`RSS_BOUND`]. Reading the whole bag into memory, as these tools once did, needs more
//! than the bag's size, so the bound fails such a reader.
//!
//! The bag is made here (a bag directory of two files written with the library's
//! writer, uncompressed so that its size on disk is its size in memory), in a temporary
//! directory that is removed at the end, also when the test fails.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use hypoid_bag::bag::BagWriter;
use hypoid_bag::metadata_yaml::{self, BagStats, FileStats};
use hypoid_messages::{hypoid_msgs, std_msgs};
use hypoid_node::node_params::Compression;
use hypoid_node::wire::cdr_payload;

/// Peak resident memory allowed to any tool on the bag, bytes.
const RSS_BOUND: u64 = 100 << 20;
/// The generated bag's size at least, bytes.
const BAG_BYTES: u64 = 200 << 20;

/// Removes the directory when the test ends, however it ends.
struct TempDir(PathBuf);
impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Samples per channel in one generated waveform block: 8 channels × 8 B × 4096 =
/// 256 KiB a message.
const BLOCK: usize = 4096;

/// Writes a two-file bag directory `dir` of at least [`BAG_BYTES`]: the node's topic
/// table, speed and torque commands at the start (so `resim` has something to drive
/// the model with), then waveform blocks. Log times are 0.25 ms apart, so the whole
/// bag spans about 0.2 s of model time and `resim` stays quick.
fn make_bag(dir: &Path) -> u64 {
    hypoid_bag::bag_dir::create(dir).expect("bag dir");
    let topics = hypoid_node::resim::topics("/hypoid_dynamics", &[], hypoid_messages::topics::Qos::RELIABLE);
    let params = hypoid_node::resim::params_metadata(&hypoid_config::default_map());
    let mut stats = BagStats { topics: topics.clone(), files: vec![] };
    let t0: u64 = 1_000_000_000;
    let per_file = BAG_BYTES / 2 + (1 << 20);
    let mut k: u64 = 0;
    let mut total = 0u64;
    for n in 0..2u64 {
        let path = hypoid_bag::bag_dir::split_file(dir, n);
        let mut w = BagWriter::create_new(&path, Compression::None, &topics).expect("writer");
        w.write_metadata(hypoid_bag::bag::PARAMS_METADATA, params.clone()).expect("metadata");
        let mut f =
            FileStats { path: path.file_name().expect("name").to_string_lossy().into_owned(), ..Default::default() };
        if n == 0 {
            for (topic, v) in [(6usize, 300.0), (7usize, 226.0)] {
                w.write(topic, 1, t0, t0, &cdr_payload(&std_msgs::Float64 { data: v })).expect("command");
                f.add(topic, t0, 1);
            }
        }
        let mut bytes = 0u64;
        while bytes < per_file {
            let t = t0 + k * 250_000;
            let ramp: Vec<f64> = (0..BLOCK).map(|i| (k as usize * BLOCK + i) as f64 * 1e-3).collect();
            let m = hypoid_msgs::DynamicsWaveform {
                sample_rate: 25600.0,
                mesh_force: ramp.clone(),
                dynamic_te: ramp.clone(),
                pinion_bearing_force_x: ramp.clone(),
                pinion_bearing_force_y: ramp.clone(),
                pinion_bearing_force_z: ramp.clone(),
                gear_bearing_force_x: ramp.clone(),
                gear_bearing_force_y: ramp.clone(),
                gear_bearing_force_z: ramp,
                ..Default::default()
            };
            let data = cdr_payload(&m);
            k += 1;
            w.write(4, k as u32, t, t, &data).expect("waveform");
            f.add(4, t, 1);
            bytes += data.len() as u64;
        }
        w.finish().expect("finish");
        total += std::fs::metadata(&path).expect("size").len();
        stats.files.push(f);
    }
    metadata_yaml::write(dir, &stats.metadata()).expect("metadata.yaml");
    total
}

/// Peak RSS (bytes) of a finished child: max of VmHWM samples and ru_maxrss.
struct Ran {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    peak: u64,
    hwm: u64,
    maxrss: u64,
    wall: Duration,
    /// CPU time (user + system) of the run, from wait4's rusage.
    cpu: Duration,
}

fn vm_hwm(pid: i32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse::<u64>().ok().map(|kb| kb * 1024)
}

#[allow(clippy::zombie_processes)] // reaped by wait4 below, which std's Child cannot see
fn run_measured(args: &[&std::ffi::OsStr], env: &[(String, String)], out_dir: &Path, what: &str) -> Ran {
    let out_file = out_dir.join(format!("{what}.stdout"));
    let err_file = out_dir.join(format!("{what}.stderr"));
    let child = Command::new(env!("CARGO_BIN_EXE_hypoid_dynamics"))
        .args(args)
        .envs(env.iter().map(|(k, v)| (k.as_str(), v.as_str())))
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out_file).expect("stdout file"))
        .stderr(std::fs::File::create(&err_file).expect("stderr file"))
        .spawn()
        .expect("spawn");
    let pid = child.id() as libc::pid_t;
    let t = Instant::now();
    let mut hwm = 0u64;
    let (status, usage) = loop {
        if let Some(h) = vm_hwm(pid) {
            hwm = hwm.max(h);
        }
        let mut status = 0;
        // SAFETY: wait4 writes only into the two locals it is given; rusage is plain data.
        let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
        let r = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
        assert!(r >= 0, "wait4: {}", std::io::Error::last_os_error());
        if r == pid {
            break (status, usage);
        }
        if t.elapsed() > Duration::from_secs(300) {
            // SAFETY: kill and a blocking wait4 on our own child.
            unsafe {
                libc::kill(pid, libc::SIGKILL);
                libc::wait4(pid, &mut status, 0, std::ptr::null_mut());
            }
            panic!("{what} still running after 300 s");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let wall = t.elapsed();
    let maxrss = usage.ru_maxrss as u64 * 1024;
    let tv = |t: libc::timeval| Duration::from_secs(t.tv_sec as u64) + Duration::from_micros(t.tv_usec as u64);
    Ran {
        code: libc::WIFEXITED(status).then(|| libc::WEXITSTATUS(status)),
        stdout: std::fs::read_to_string(&out_file).unwrap_or_default(),
        stderr: std::fs::read_to_string(&err_file).unwrap_or_default(),
        peak: hwm.max(maxrss),
        hwm,
        maxrss,
        wall,
        cpu: tv(usage.ru_utime) + tv(usage.ru_stime),
    }
}

fn mib(b: u64) -> f64 {
    b as f64 / 1048576.0
}

#[test]
fn tools_stream_a_large_bag_in_bounded_memory() {
    let base = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("bag_memory_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    std::fs::create_dir_all(&base).expect("tmp");
    let _cleanup = TempDir(base.clone());
    let bag = base.join("large");
    let t = Instant::now();
    let size = make_bag(&bag);
    eprintln!("measured: generated a {:.1} MiB bag directory (2 files) in {:.1?}", mib(size), t.elapsed());
    assert!(size >= BAG_BYTES, "the bag is only {size} bytes");
    let os = |s: &str| std::ffi::OsString::from(s);
    let mut report = vec![];
    let check = |what: &str, r: &Ran, report: &mut Vec<String>| {
        let line = format!(
            "{what}: peak RSS {:.1} MiB (VmHWM {:.1}, ru_maxrss {:.1}), {:.2?} wall, {:.2?} CPU",
            mib(r.peak),
            mib(r.hwm),
            mib(r.maxrss),
            r.wall,
            r.cpu
        );
        eprintln!("measured: {line}");
        assert_eq!(r.code, Some(0), "{what}: {}", r.stderr);
        assert!(r.peak < RSS_BOUND, "{what}: peak RSS {:.1} MiB over the {} MiB bound", mib(r.peak), RSS_BOUND >> 20);
        report.push(line);
    };

    // info answers from the summaries: few bytes read, well under a second of CPU time
    // (CPU, not wall time: on a shared machine a run waiting for a core does no more work).
    let info = run_measured(&[&os("info"), &os("--json"), bag.as_os_str()], &[], &base, "info");
    check("info", &info, &mut report);
    let i: serde_json::Value = serde_json::from_str(&info.stdout).expect("info json");
    let read = i["bytes_read"].as_u64().unwrap_or(u64::MAX);
    eprintln!("measured: info read {read} of {size} bytes ({})", i["method"]);
    assert_eq!(i["method"], "summary", "{i}");
    assert!(read < 1 << 20, "info read {read} bytes of a {size}-byte bag");
    assert!(info.cpu < Duration::from_secs(1), "info used {:?} of CPU ({:?} wall)", info.cpu, info.wall);
    assert_eq!(i["metadata_yaml"], "ok");
    let messages = i["messages"].as_u64().unwrap_or(0);
    assert!(messages > 800, "{messages} messages");
    // Each single file too.
    for f in hypoid_bag::bag_dir::files(&bag).expect("files").files {
        let r = run_measured(&[&os("info"), &os("--json"), f.as_os_str()], &[], &base, "info_file");
        check("info of one file", &r, &mut report);
        let j: serde_json::Value = serde_json::from_str(&r.stdout).expect("info json");
        assert_eq!(j["method"], "summary");
    }

    // replay as fast as it goes, onto a domain of its own.
    let domain = common::free_domain();
    let rep = run_measured(
        &[&os("replay"), bag.as_os_str(), &os("--rate"), &os("1000000")],
        &common::node_env(domain),
        &base,
        "replay",
    );
    check("replay", &rep, &mut report);
    assert!(rep.stderr.contains(&format!("replayed {messages} messages")), "{}", rep.stderr);

    // resim drives the model from the commands; the outputs stream past.
    let resim_out = base.join("resim.mcap");
    let rs = run_measured(&[&os("resim"), bag.as_os_str(), &os("--out"), resim_out.as_os_str()], &[], &base, "resim");
    check("resim", &rs, &mut report);

    // recover copies every file into a new bag directory.
    let fixed = base.join("fixed");
    let rc = run_measured(&[&os("recover"), bag.as_os_str(), &os("--out"), fixed.as_os_str()], &[], &base, "recover");
    check("recover", &rc, &mut report);
    let j = hypoid_bag::metadata_yaml::read(&fixed).expect("read").expect("metadata.yaml");
    assert_eq!(j.message_count, messages);
    eprintln!("{}", report.join("\n"));
}
