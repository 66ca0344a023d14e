//! Recording to MCAP as rosbag2 and Foxglove read it: profile `ros2`, `ros2msg` schemas
//! with the full dependency text, `cdr` message encoding, `offered_qos_profiles` channel
//! metadata; log time = when published or received, publish time = header stamp.
//!
//! Writing runs on its own thread behind a bounded queue: `record` never blocks — when
//! the queue is full the message is dropped and counted, so the real-time loop cannot be
//! stalled by a slow disk. The open chunk is finished and flushed at least every
//! `flush_interval` (1 s), so a SIGKILL loses at most about that much; `finish` (SIGINT,
//! SIGTERM) closes the file with its summary and indexes. Files split at `max_bytes` or
//! `max_duration`. A write error (unwritable path, full disk) is logged, counted and
//! shown in the status; recording stops, the node goes on.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use log::{error, info};

use super::node_params::Compression;

/// The QoS the node offers on every topic (reliable, keep last 10, volatile), as
/// rosbag2's `offered_qos_profiles` YAML with its enums as integers.
pub const OFFERED_QOS: &str = "- history: 1\n  depth: 10\n  reliability: 1\n  durability: 2\n  deadline:\n    sec: 0\n    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n  avoid_ros_namespace_conventions: false\n";

/// One recorded topic.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicSpec {
    /// ROS topic name, e.g. `/hypoid_dynamics/mesh_force`.
    pub topic: String,
    /// `pkg/msg/Type`.
    pub schema_name: String,
    /// `ros2msg` schema text.
    pub schema: String,
}

impl TopicSpec {
    pub fn of<M: super::msgs::RosMessage>(topic: &str) -> TopicSpec {
        TopicSpec {
            topic: topic.into(),
            schema_name: format!("{}/msg/{}", M::PACKAGE, M::NAME),
            schema: M::SCHEMA.into(),
        }
    }
}

/// The node's topic table, in [`super::engine::Out`] order, then the command topics and
/// (index 8) /clock. `resolve` turns `~/x` and `/x` names into the recorded ones.
pub fn topic_table(resolve: impl Fn(&str) -> String) -> Vec<TopicSpec> {
    use super::msgs::{diagnostic_msgs, geometry_msgs, hypoid_msgs, rosgraph_msgs, std_msgs};
    vec![
        TopicSpec::of::<hypoid_msgs::MeshForce>(&resolve("~/mesh_force")),
        TopicSpec::of::<geometry_msgs::WrenchStamped>(&resolve("~/pinion_bearing_force")),
        TopicSpec::of::<geometry_msgs::WrenchStamped>(&resolve("~/gear_bearing_force")),
        TopicSpec::of::<hypoid_msgs::TransmissionError>(&resolve("~/transmission_error")),
        TopicSpec::of::<hypoid_msgs::DynamicsWaveform>(&resolve("~/waveform")),
        TopicSpec::of::<diagnostic_msgs::DiagnosticArray>(&resolve("/diagnostics")),
        TopicSpec::of::<std_msgs::Float64>(&resolve("~/cmd/input_speed")),
        TopicSpec::of::<std_msgs::Float64>(&resolve("~/cmd/input_torque")),
        TopicSpec::of::<rosgraph_msgs::Clock>(&resolve("/clock")),
    ]
}

/// A message to record.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordItem {
    /// Index into the recorder's topic list.
    pub topic: usize,
    /// ns since the epoch.
    pub log_time: u64,
    /// ns since the epoch.
    pub publish_time: u64,
    /// CDR payload with its 4-byte encapsulation header.
    pub data: Vec<u8>,
}

/// Recorder settings.
#[derive(Debug, Clone, PartialEq)]
pub struct RecorderConfig {
    /// First file; splits are named `<stem>_1.mcap`, `<stem>_2.mcap`, ...
    pub path: PathBuf,
    pub compression: Compression,
    /// Split when a file reaches this many bytes (0: never).
    pub max_bytes: u64,
    /// Split after this many seconds of log time (0: never).
    pub max_duration: f64,
    pub flush_interval: Duration,
    pub queue: usize,
}

/// Counters shared with /diagnostics (atomics: read without locks).
#[derive(Debug, Default)]
pub struct RecorderStatus {
    pub written: AtomicU64,
    pub dropped: AtomicU64,
    pub bytes: AtomicU64,
    pub files: AtomicU64,
    pub failed: AtomicBool,
}

/// Handle to the recording thread.
pub struct Recorder {
    tx: Option<SyncSender<RecordItem>>,
    pub status: Arc<RecorderStatus>,
    thread: Option<JoinHandle<()>>,
}

/// The CDR payload of a message as ROS 2 sends it (little-endian encapsulation).
pub fn cdr_payload<M: serde::Serialize>(m: &M) -> Vec<u8> {
    let mut out = vec![0u8, 1, 0, 0];
    match cdr_encoding::to_vec::<_, byteorder::LittleEndian>(m) {
        Ok(body) => out.extend_from_slice(&body),
        Err(e) => error!("CDR serialisation failed: {e}"),
    }
    out
}

/// ns since the epoch of a header stamp.
pub fn stamp_ns(t: &super::msgs::builtin_interfaces::Time) -> u64 {
    (t.sec.max(0) as u64) * 1_000_000_000 + t.nanosec as u64
}

/// ns since the epoch, now.
pub fn now_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos() as u64).unwrap_or(0)
}

/// The default file name: `hypoid_dynamics_<UTC date-time>.mcap` in the working directory.
pub fn default_path() -> PathBuf {
    let t = humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string();
    PathBuf::from(format!("hypoid_dynamics_{}.mcap", t.trim_end_matches('Z').replace([':', '-'], "").replace('T', "_")))
}

fn split_path(base: &Path, n: u64) -> PathBuf {
    if n == 0 {
        return base.to_path_buf();
    }
    let stem = base.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_else(|| "recording".into());
    base.with_file_name(format!("{stem}_{n}.mcap"))
}

struct Open {
    writer: super::bag::BagWriter,
    first_log: Option<u64>,
    bytes: u64,
}

fn open(cfg: &RecorderConfig, topics: &[TopicSpec], n: u64) -> Result<Open, String> {
    let path = split_path(&cfg.path, n);
    let writer = super::bag::BagWriter::create(&path, cfg.compression, topics).map_err(|e| e.to_string())?;
    info!("recording to {}", path.display());
    Ok(Open { writer, first_log: None, bytes: 0 })
}

impl Recorder {
    /// Start recording `topics` (the order gives `RecordItem::topic`).
    pub fn start(cfg: RecorderConfig, topics: Vec<TopicSpec>) -> Recorder {
        let (tx, rx) = mpsc::sync_channel(cfg.queue.max(1));
        let status = Arc::new(RecorderStatus::default());
        let st = status.clone();
        let thread = std::thread::Builder::new().name("recorder".into()).spawn(move || run(cfg, topics, rx, &st)).ok();
        Recorder { tx: Some(tx), status, thread }
    }

    /// Queue a message; never blocks. False (and counted) if dropped.
    pub fn record(&self, item: RecordItem) -> bool {
        let ok = match &self.tx {
            Some(tx) => match tx.try_send(item) {
                Ok(()) => true,
                Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => false,
            },
            None => false,
        };
        if !ok {
            self.status.dropped.fetch_add(1, Ordering::Relaxed);
        }
        ok
    }

    /// Write what is queued, close the file with its summary and indexes.
    pub fn finish(mut self) {
        self.close();
    }

    fn close(&mut self) {
        self.tx = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        self.close();
    }
}

fn run(cfg: RecorderConfig, topics: Vec<TopicSpec>, rx: Receiver<RecordItem>, st: &RecorderStatus) {
    let mut n_file = 0u64;
    let fail = |e: String| {
        error!("recording stopped: {e}");
        st.failed.store(true, Ordering::Relaxed);
    };
    let mut cur = match open(&cfg, &topics, 0) {
        Ok(o) => {
            st.files.store(1, Ordering::Relaxed);
            Some(o)
        }
        Err(e) => {
            fail(e);
            None
        }
    };
    let mut seq = vec![0u32; topics.len()];
    let mut last_flush = Instant::now();
    loop {
        let item = match rx.recv_timeout(cfg.flush_interval / 4) {
            Ok(i) => Some(i),
            Err(RecvTimeoutError::Timeout) => None,
            Err(RecvTimeoutError::Disconnected) => break,
        };
        if let (Some(item), true) = (item, cur.is_some()) {
            // Split before writing when this file is full.
            let split = cur.as_ref().is_some_and(|o| {
                (cfg.max_bytes > 0 && o.bytes >= cfg.max_bytes)
                    || (cfg.max_duration > 0.0
                        && o.first_log
                            .is_some_and(|f| item.log_time.saturating_sub(f) as f64 * 1e-9 >= cfg.max_duration))
            });
            if split {
                if let Some(o) = cur.take() {
                    if let Err(e) = o.writer.finish() {
                        fail(e.to_string());
                    }
                }
                n_file += 1;
                cur = match open(&cfg, &topics, n_file) {
                    Ok(o) => {
                        st.files.fetch_add(1, Ordering::Relaxed);
                        Some(o)
                    }
                    Err(e) => {
                        fail(e);
                        None
                    }
                };
            }
            if let Some(o) = cur.as_mut() {
                let Some(s) = seq.get_mut(item.topic) else { continue };
                *s = s.wrapping_add(1);
                match o.writer.write(item.topic, *s, item.log_time, item.publish_time, &item.data) {
                    Ok(()) => {
                        o.first_log.get_or_insert(item.log_time);
                        o.bytes += item.data.len() as u64 + 31;
                        st.written.fetch_add(1, Ordering::Relaxed);
                        st.bytes.fetch_add(item.data.len() as u64, Ordering::Relaxed);
                    }
                    Err(e) => {
                        fail(e.to_string());
                        cur = None;
                    }
                }
            }
        } else if cur.is_none() {
            // Not recording any more: what still arrives is dropped and counted.
            st.dropped.fetch_add(1, Ordering::Relaxed);
        }
        if last_flush.elapsed() >= cfg.flush_interval {
            last_flush = Instant::now();
            if let Some(o) = cur.as_mut() {
                if let Err(e) = o.writer.flush() {
                    fail(e.to_string());
                    cur = None;
                }
            }
        }
    }
    if let Some(o) = cur {
        match o.writer.finish() {
            Ok(_) => info!("recording closed ({} messages)", st.written.load(Ordering::Relaxed)),
            Err(e) => fail(e.to_string()),
        }
    }
}
