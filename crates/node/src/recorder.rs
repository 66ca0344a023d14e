//! Recording to MCAP as rosbag2 and Foxglove read it: profile `ros2`, `ros2msg` schemas
//! with the full dependency text, `cdr` message encoding, `offered_qos_profiles` channel
//! metadata; log time = when published or received, publish time = header stamp.
//!
//! The recording taps the model, not DDS: the real-time loop hands each tick's outputs
//! (one `Arc` shared with the publisher) straight to this recorder's bounded queue, so
//! nothing a DDS peer does can take a message out of the recording. `record` and
//! `record_outputs` never block — when the queue is full the messages are dropped and
//! counted. CDR serialisation happens here, on the recorder's thread, not in the loop.
//!
//! The thread drains its queue every `POLL` (10 ms) rather than waking per message: a
//! producer then almost never finds it asleep on the channel, so a tick costs no thread
//! hand-off (the per-message wake-ups were most of the old path's CPU).
//!
//! The open chunk is finished and flushed at least every `flush_interval` (1 s), so a
//! SIGKILL loses at most about that much; `finish` (SIGINT, SIGTERM) closes the file with
//! its summary and indexes.
//!
//! A recording is a rosbag2 bag directory, created new (never an existing one):
//! `<name>_0.mcap`, `<name>_1.mcap`, ... split at `max_bytes` or `max_duration`, and
//! `metadata.yaml`, rewritten atomically when the bag starts, at each split and at the
//! end, with what reached the files. After a SIGKILL it is stale (it lacks the last
//! file's counts); `recover` rebuilds it. `written` counts only messages whose chunk
//! reached the file (flushed or closed); what a failed write or flush took with it is
//! counted as dropped. A write error (full disk, a vanished directory) is logged with
//! the OS's text, shown in the status; recording stops, the node goes on.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TryRecvError, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use log::{error, info, warn};

use super::engine::Out;
use super::node_params::Compression;
use hypoid_bag::metadata_yaml::{BagStats, FileStats};

/// How often the recording thread drains its queue. It sleeps rather than blocks on the
/// queue, so a hand-off never wakes it (the sender takes no syscall); 50 ms is 10 of the
/// loop's 5 ms batches in the queue, and a wake-up a batch cost more than the writing.
const POLL: Duration = Duration::from_millis(50);

use super::wire::cdr_payload;
pub use hypoid_messages::topics::{command_topics, topic_table, TopicSpec, HISTORY_DEPTH};

/// Why a recording could not start, or a new file of it could not be opened; each text
/// names the path and the OS's reason.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    #[error(
        "{}: names a bag directory (rosbag2 layout: metadata.yaml and NAME_0.mcap, NAME_1.mcap, ... inside); \
         give it without .mcap",
        .0.display()
    )]
    /// The path ends in `.mcap`: a bag is a directory.
    McapName(PathBuf),
    #[error(
        "{}: cannot create: {source} (a recording never writes into an existing path: choose another or remove it)",
        .dir.display()
    )]
    /// The bag directory already exists.
    Exists {
        /// The bag directory.
        dir: PathBuf,
        /// The OS's error.
        source: std::io::Error,
    },
    #[error("{}: cannot create: {source}", .dir.display())]
    /// The bag directory could not be created.
    CreateDir {
        /// The bag directory.
        dir: PathBuf,
        /// The OS's error.
        source: std::io::Error,
    },
    #[error(transparent)]
    /// Writing a bag file failed.
    Bag(#[from] hypoid_bag::bag::BagError),
    #[error(transparent)]
    /// Writing `metadata.yaml` failed.
    Metadata(#[from] hypoid_bag::metadata_yaml::MetadataError),
    #[error("cannot start the recording thread: {0}")]
    /// The recording thread could not be spawned.
    Thread(#[source] std::io::Error),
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
    /// The bag directory, created by [`Recorder::start`]; its files are
    /// `<name>_0.mcap`, `<name>_1.mcap`, ... ([`hypoid_bag::bag_dir::split_file`]).
    pub dir: PathBuf,
    /// When `dir` is taken: true picks `<dir>-2`, `<dir>-3`, ... (the default name);
    /// false is an error (a path the user gave is never written into).
    pub unique: bool,
    /// Chunk compression.
    pub compression: Compression,
    /// Split when a file reaches this many bytes (0: never).
    pub max_bytes: u64,
    /// Split after this many seconds of log time (0: never).
    pub max_duration: f64,
    /// Finish and flush the open chunk at least this often.
    pub flush_interval: Duration,
    /// Capacity of the queue to the recording thread, entries (at least 1).
    pub queue: usize,
    /// Metadata records written at the start of every file (name → key/values).
    pub metadata: Vec<(String, std::collections::BTreeMap<String, String>)>,
}

/// Counters shared with /diagnostics (atomics: read without locks).
#[derive(Debug, Default)]
pub struct RecorderStatus {
    /// Messages in chunks that reached the file.
    pub written: AtomicU64,
    /// Messages the queue had no room for, or that a failed write took with it.
    pub dropped: AtomicU64,
    /// Payload bytes of `written`.
    pub bytes: AtomicU64,
    /// Bag files started (the first counts).
    pub files: AtomicU64,
    /// Set when a write failed and the recording stopped.
    pub failed: AtomicBool,
    /// The error that stopped the recording, with the OS's text.
    pub error: std::sync::Mutex<Option<String>>,
}

/// What the recorder's queue carries.
enum Entry {
    /// A received message (command, /clock), already serialised.
    Item(RecordItem),
    /// One tick's outputs: serialised here, log time = when the loop produced them.
    Outputs { log_time: u64, msgs: Arc<Vec<Out>> },
}

/// Handle to the recording thread.
pub struct Recorder {
    tx: Option<SyncSender<Entry>>,
    /// Counters shared with /diagnostics.
    pub status: Arc<RecorderStatus>,
    /// The bag directory.
    pub path: PathBuf,
    thread: Option<JoinHandle<()>>,
}

/// ns since the epoch of a header stamp.
pub fn stamp_ns(t: &hypoid_messages::builtin_interfaces::Time) -> u64 {
    (t.sec.max(0) as u64) * 1_000_000_000 + t.nanosec as u64
}

/// ns since the epoch, now.
pub fn now_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos() as u64).unwrap_or(0)
}

/// The default bag directory: `hypoid_dynamics_<UTC date-time>` in the working directory.
pub fn default_dir() -> PathBuf {
    let t = humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string();
    PathBuf::from(format!("hypoid_dynamics_{}", t.trim_end_matches('Z').replace([':', '-'], "").replace('T', "_")))
}

/// Payload bytes a second the node records at `p`'s rates, before compression: the
/// scalar topics at the publish rate, nine waveform channels and one per sensor at the
/// sample rate, and /diagnostics once a second (about 2 kB). (Sensor levels, one message
/// a window, are left out: tens of messages a second.)
pub fn estimated_bytes_per_s(p: &super::node_params::NodeParams) -> f64 {
    use hypoid_messages::{geometry_msgs, hypoid_msgs};
    let header = |frame: &str| hypoid_messages::std_msgs::Header { frame_id: frame.into(), ..Default::default() };
    // Frame ids as a node named hypoid_dynamics gives them.
    let mesh_frame = "hypoid_dynamics/mesh";
    let mesh = cdr_payload(&hypoid_msgs::MeshForce { header: header(mesh_frame), ..Default::default() }).len();
    let wrench = cdr_payload(&geometry_msgs::WrenchStamped {
        header: header("hypoid_dynamics/pinion_bearing"),
        ..Default::default()
    });
    let te = cdr_payload(&hypoid_msgs::TransmissionError { header: header(mesh_frame), ..Default::default() }).len();
    let per_tick = (mesh + 2 * wrench.len() + te + 4 * 31) as f64;
    let per_sample = 8.0 * (8 + p.sensors.len()) as f64 + 1.0;
    p.publish_rate_hz * per_tick + p.sample_rate_hz * per_sample + 2000.0
}

struct Open {
    writer: hypoid_bag::bag::BagWriter,
    first_log: Option<u64>,
    bytes: u64,
    /// Written into the open chunk since the last flush: (messages, payload bytes).
    pending: (u64, u64),
    /// The same messages topic by topic, for `metadata.yaml` once they reach the file.
    pending_stats: FileStats,
}

fn open(dir: &Path, cfg: &RecorderConfig, topics: &[TopicSpec], n: u64) -> Result<Open, RecorderError> {
    let path = hypoid_bag::bag_dir::split_file(dir, n);
    let mut writer = hypoid_bag::bag::BagWriter::create_new(&path, cfg.compression, topics)?;
    for (name, values) in &cfg.metadata {
        writer.write_metadata(name, values.clone())?;
    }
    // The header and channels on disk now: metadata.yaml names this file from here on.
    writer.flush()?;
    info!("recording to {}", path.display());
    Ok(Open { writer, first_log: None, bytes: 0, pending: (0, 0), pending_stats: FileStats::default() })
}

/// Creates the bag directory as `cfg` says; the error names it and the OS's reason.
fn create_dir(cfg: &RecorderConfig) -> Result<PathBuf, RecorderError> {
    if cfg.dir.extension().is_some_and(|e| e == "mcap") {
        return Err(RecorderError::McapName(cfg.dir.clone()));
    }
    let r = if cfg.unique {
        hypoid_bag::bag_dir::create_unused(&cfg.dir)
    } else {
        hypoid_bag::bag_dir::create(&cfg.dir).map(|()| cfg.dir.clone())
    };
    r.map_err(|source| {
        let dir = cfg.dir.clone();
        if source.kind() == std::io::ErrorKind::AlreadyExists {
            RecorderError::Exists { dir, source }
        } else {
            RecorderError::CreateDir { dir, source }
        }
    })
}

impl Recorder {
    /// Create the first file (an error if it cannot be created or already exists) and
    /// start recording `topics` (the order gives `RecordItem::topic`).
    pub fn start(cfg: RecorderConfig, topics: Vec<TopicSpec>) -> Result<Recorder, RecorderError> {
        let dir = create_dir(&cfg)?;
        let first = open(&dir, &cfg, &topics, 0)?;
        let mut stats = BagStats { topics: topics.clone(), files: vec![] };
        stats
            .files
            .push(FileStats { path: file_name(&hypoid_bag::bag_dir::split_file(&dir, 0)), ..Default::default() });
        hypoid_bag::metadata_yaml::write(&dir, &stats.metadata())?;
        let (tx, rx) = mpsc::sync_channel(cfg.queue.max(1));
        let status = Arc::new(RecorderStatus::default());
        status.files.store(1, Ordering::Relaxed);
        let st = status.clone();
        let path = dir.clone();
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || run(cfg, dir, topics, stats, first, rx, &st))
            .map_err(RecorderError::Thread)?;
        Ok(Recorder { tx: Some(tx), status, path, thread: Some(thread) })
    }

    /// The recording thread has ended (at [`Recorder::finish`], or by a panic).
    pub fn thread_ended(&self) -> bool {
        self.thread.as_ref().is_none_or(|t| t.is_finished())
    }

    fn push(&self, e: Entry, n: u64) -> bool {
        let ok = match &self.tx {
            Some(tx) => match tx.try_send(e) {
                Ok(()) => true,
                Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => false,
            },
            None => false,
        };
        if !ok {
            self.status.dropped.fetch_add(n, Ordering::Relaxed);
        }
        ok
    }

    /// Queue a received message; never blocks. False (and counted) if dropped.
    pub fn record(&self, item: RecordItem) -> bool {
        self.push(Entry::Item(item), 1)
    }

    /// Queue one tick's outputs; never blocks. False (and all counted) if dropped.
    pub fn record_outputs(&self, log_time: u64, msgs: &Arc<Vec<Out>>) -> bool {
        self.push(Entry::Outputs { log_time, msgs: msgs.clone() }, msgs.len() as u64)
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

/// The recording thread's state.
struct Writer<'a> {
    cfg: RecorderConfig,
    dir: PathBuf,
    topics: Vec<TopicSpec>,
    /// What reached the files, for `metadata.yaml` (the last entry is the open file).
    stats: BagStats,
    cur: Option<Open>,
    n_file: u64,
    seq: Vec<u32>,
    st: &'a RecorderStatus,
    /// Serialisation buffer, reused message after message.
    buf: Vec<u8>,
}

fn file_name(p: &Path) -> String {
    p.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
}

impl Writer<'_> {
    fn fail(&mut self, e: String) {
        error!("recording stopped: {e}");
        self.st.failed.store(true, Ordering::Relaxed);
        if let Ok(mut g) = self.st.error.lock() {
            g.get_or_insert(e);
        }
        // What was in the open chunk never reached the file; the file is closed at its
        // last complete chunk, so it stays readable (summary-less: read linearly).
        if let Some(o) = self.cur.take() {
            self.st.dropped.fetch_add(o.pending.0, Ordering::Relaxed);
            match o.writer.abandon() {
                Ok(len) => warn!("recording closed at its last complete chunk ({len} bytes on disk)"),
                Err(e) => error!("cannot close the recording's file: {e}"),
            }
        }
        // Best effort: metadata.yaml then says what the files hold.
        self.write_metadata();
    }

    /// The open chunk reached the file: count its messages.
    fn commit(&mut self, pending: (u64, u64), stats: &FileStats) {
        let (messages, bytes) = pending;
        self.st.written.fetch_add(messages, Ordering::Relaxed);
        self.st.bytes.fetch_add(bytes, Ordering::Relaxed);
        if let Some(f) = self.stats.files.last_mut() {
            f.merge(stats);
        }
    }

    /// Rewrites metadata.yaml (atomically) with what reached the files.
    fn write_metadata(&self) -> bool {
        match hypoid_bag::metadata_yaml::write(&self.dir, &self.stats.metadata()) {
            Ok(()) => true,
            Err(e) => {
                error!("cannot write the bag's metadata: {e}");
                false
            }
        }
    }

    /// Finishes the open file with its summary and indexes; false if that failed.
    fn finish_file(&mut self) -> bool {
        let Some(o) = self.cur.take() else { return true };
        let (pending, stats) = (o.pending, o.pending_stats.clone());
        match o.writer.finish() {
            Ok(()) => {
                self.commit(pending, &stats);
                true
            }
            Err(e) => {
                self.st.dropped.fetch_add(pending.0, Ordering::Relaxed);
                self.fail(e.to_string());
                false
            }
        }
    }

    fn split(&mut self) -> bool {
        if !self.finish_file() {
            return false;
        }
        self.n_file += 1;
        match open(&self.dir, &self.cfg, &self.topics, self.n_file) {
            Ok(o) => {
                self.st.files.fetch_add(1, Ordering::Relaxed);
                self.cur = Some(o);
                let path = file_name(&hypoid_bag::bag_dir::split_file(&self.dir, self.n_file));
                self.stats.files.push(FileStats { path, ..Default::default() });
                self.write_metadata();
                true
            }
            Err(e) => {
                self.fail(e.to_string());
                false
            }
        }
    }

    fn write(&mut self, topic: usize, log_time: u64, publish_time: u64, data: &[u8]) {
        let Some(o) = self.cur.as_ref() else {
            // Not recording any more: what still arrives is dropped and counted.
            self.st.dropped.fetch_add(1, Ordering::Relaxed);
            return;
        };
        // Split before writing when this file is full.
        let cfg = &self.cfg;
        let split = (cfg.max_bytes > 0 && o.bytes >= cfg.max_bytes)
            || (cfg.max_duration > 0.0
                && o.first_log.is_some_and(|f| log_time.saturating_sub(f) as f64 * 1e-9 >= cfg.max_duration));
        if split && !self.split() {
            // The message that was to start the next file reached none.
            self.st.dropped.fetch_add(1, Ordering::Relaxed);
            return;
        }
        let Some(s) = self.seq.get_mut(topic) else { return };
        *s = s.wrapping_add(1);
        let seq = *s;
        let Some(o) = self.cur.as_mut() else { return };
        match o.writer.write(topic, seq, log_time, publish_time, data) {
            Ok(()) => {
                o.first_log.get_or_insert(log_time);
                o.bytes += data.len() as u64 + 31;
                o.pending.0 += 1;
                o.pending.1 += data.len() as u64;
                o.pending_stats.add(topic, log_time, 1);
            }
            Err(e) => {
                self.st.dropped.fetch_add(1, Ordering::Relaxed);
                self.fail(e.to_string());
            }
        }
    }

    fn entry(&mut self, e: Entry) {
        match e {
            Entry::Item(i) => self.write(i.topic, i.log_time, i.publish_time, &i.data),
            Entry::Outputs { log_time, msgs } => {
                // A batch holds several ticks (`publish_batch_period`), handed over at
                // `log_time` together: each message is logged that much earlier than
                // the hand-off as its stamp is older than the batch's newest, so
                // log times keep the ticks' spacing (ros2 bag play paces by them).
                let newest = msgs.iter().map(|m| stamp_ns(m.stamp())).max().unwrap_or(0);
                let mut buf = std::mem::take(&mut self.buf);
                for m in msgs.iter() {
                    let topic = m.record_into(&mut buf);
                    let stamp = stamp_ns(m.stamp());
                    self.write(topic, log_time.saturating_sub(newest.saturating_sub(stamp)), stamp, &buf);
                }
                self.buf = buf;
            }
        }
    }

    fn flush(&mut self) {
        let Some(mut o) = self.cur.take() else { return };
        match o.writer.flush() {
            Ok(()) => {
                let stats = std::mem::take(&mut o.pending_stats);
                self.commit(std::mem::take(&mut o.pending), &stats);
                self.cur = Some(o);
            }
            Err(e) => {
                self.cur = Some(o);
                self.fail(e.to_string());
            }
        }
    }

    fn close(&mut self) {
        if self.cur.is_some() && self.finish_file() {
            self.write_metadata();
            info!("recording closed ({} messages) in {}", self.st.written.load(Ordering::Relaxed), self.dir.display());
        }
    }
}

fn run(
    cfg: RecorderConfig,
    dir: PathBuf,
    topics: Vec<TopicSpec>,
    stats: BagStats,
    first: Open,
    rx: Receiver<Entry>,
    st: &RecorderStatus,
) {
    let flush_interval = cfg.flush_interval;
    let seq = vec![0u32; topics.len()];
    let mut w = Writer { cfg, dir, topics, stats, cur: Some(first), n_file: 0, seq, st, buf: Vec::with_capacity(8192) };
    let mut last_flush = Instant::now();
    let mut open = true;
    while open {
        loop {
            match rx.try_recv() {
                Ok(e) => w.entry(e),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    open = false;
                    break;
                }
            }
            // Checked per entry, not only once the queue drains: under a sustained
            // backlog the queue never drains, and the 1 s SIGKILL promise rests on this.
            if last_flush.elapsed() >= flush_interval {
                last_flush = Instant::now();
                w.flush();
            }
        }
        if last_flush.elapsed() >= flush_interval {
            last_flush = Instant::now();
            w.flush();
        }
        if open {
            std::thread::sleep(POLL);
        }
    }
    w.close();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::cdr_payload_into;
    use hypoid_messages::topics::Qos;

    #[test]
    fn payload_into_a_reused_buffer_is_the_payload() {
        use hypoid_messages::{geometry_msgs, std_msgs};
        // A string before doubles: CDR alignment must count from after the 4-byte
        // encapsulation header, whatever the buffer held before.
        let w = geometry_msgs::WrenchStamped {
            header: std_msgs::Header { frame_id: "pinion_bearing".into(), ..Default::default() },
            wrench: geometry_msgs::Wrench {
                force: geometry_msgs::Vector3 { x: 1.5, y: -2.0, z: 3.25 },
                ..Default::default()
            },
        };
        let mut buf = vec![7u8; 1000];
        cdr_payload_into(&w, &mut buf);
        assert_eq!(buf, cdr_payload(&w));
        let f = std_msgs::Float64 { data: 0.125 };
        cdr_payload_into(&f, &mut buf);
        assert_eq!(buf, cdr_payload(&f));
    }

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("hypoid_recorder_{name}_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn config(dir: PathBuf, queue: usize, flush_interval: Duration) -> RecorderConfig {
        RecorderConfig {
            dir,
            unique: false,
            compression: Compression::DEFAULT,
            max_bytes: 0,
            max_duration: 0.0,
            flush_interval,
            queue,
            metadata: vec![],
        }
    }

    /// A producer that never lets the queue drain: the open chunk must still reach the
    /// file every flush interval (it used to be flushed only once the queue was empty,
    /// so under a sustained backlog nothing was committed and a SIGKILL lost it all).
    /// Counted, not timed (a loaded machine stretches any interval): with a zero flush
    /// interval each message is committed as soon as it is written, so the committed
    /// count never lags the pushed count by more than the queue and the one message in
    /// hand, however the threads are scheduled; before the fix it lagged by the whole
    /// backlog.
    #[test]
    fn flushes_on_time_under_a_sustained_backlog() {
        const QUEUE: u64 = 256;
        const PUSHES: u64 = 1000;
        let dir = scratch("backlog");
        let topics = topic_table(|n| n.replace("~/", "/t/"), &[], Qos::RELIABLE);
        let r = Recorder::start(config(dir.clone(), QUEUE as usize, Duration::ZERO), topics).expect("start");
        // 64 KiB of noise a message: zstd makes the writer far slower than a producer
        // that only clones it, so the 256-deep queue stays full (the producer refills
        // it at once).
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let data: Vec<u8> = (0..65536)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x as u8
            })
            .collect();
        // PUSHES accepted messages; 60 s only bounds the wait for them.
        let t = Instant::now();
        let (mut pushed, mut refused, mut lag) = (0u64, 0u64, 0u64);
        while pushed < PUSHES && t.elapsed() < Duration::from_secs(60) {
            let item = RecordItem { topic: 4, log_time: now_ns(), publish_time: 0, data: data.clone() };
            if r.record(item) {
                pushed += 1;
            } else {
                refused += 1;
            }
            lag = lag.max(pushed - r.status.written.load(Ordering::Relaxed));
        }
        let written = r.status.written.load(Ordering::Relaxed);
        eprintln!(
            "measured: pushed {pushed}, refused {refused}, {written} committed; committed count at most {lag} behind \
             (queue {QUEUE}) in {:.1?}",
            t.elapsed()
        );
        assert_eq!(pushed, PUSHES, "only {pushed} messages queued in 60 s");
        // The queue was full most of the time (the producer outruns the writer).
        assert!(refused > pushed, "pushed {pushed}, refused {refused}: no backlog, the test proves nothing");
        assert!(written > 0 && lag <= QUEUE + 1, "commits lagged {lag} messages behind the producer (queue {QUEUE})");
        r.finish();
        let m = hypoid_bag::metadata_yaml::read(&dir).expect("read").expect("metadata.yaml");
        assert_eq!(m.message_count, pushed, "metadata.yaml counts every message queued");
        assert_eq!(m.relative_file_paths.len(), 1);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn splits_are_files_of_the_bag_and_metadata_yaml_lists_them() {
        let dir = scratch("split").join("b");
        let topics = topic_table(|n| n.replace("~/", "/t/"), &[], Qos::RELIABLE);
        let mut cfg = config(dir.clone(), 1024, Duration::from_secs(1));
        cfg.max_bytes = 1000;
        let r = Recorder::start(cfg, topics).expect("start");
        let data = cdr_payload(&hypoid_messages::std_msgs::Float64 { data: 1.0 });
        for k in 0..300u64 {
            let item = RecordItem { topic: 7, log_time: 1_000 + k, publish_time: 0, data: data.clone() };
            while !r.record(item.clone()) {
                std::thread::sleep(POLL);
            }
        }
        r.finish();
        let m = hypoid_bag::metadata_yaml::read(&dir).expect("read").expect("metadata.yaml");
        assert!(m.files.len() >= 3, "{} files", m.files.len());
        assert_eq!(m.message_count, 300);
        assert_eq!(m.files.iter().map(|f| f.message_count).sum::<u64>(), 300);
        assert_eq!(m.starting_time.nanoseconds_since_epoch, 1_000);
        assert_eq!(m.duration.nanoseconds, 299);
        for (n, f) in m.files.iter().enumerate() {
            assert_eq!(f.path, format!("b_{n}.mcap"));
            let (msgs, _, _) = hypoid_bag::bag::read(&dir.join(&f.path), true).expect("a complete file");
            assert_eq!(msgs.len() as u64, f.message_count, "{}", f.path);
        }
        // A name ending in .mcap is refused, with its text.
        let mcap = Recorder::start(config(dir.with_extension("mcap"), 8, Duration::from_secs(1)), vec![]);
        assert_eq!(
            mcap.err().map(|e| e.to_string()),
            Some(format!(
                "{}: names a bag directory (rosbag2 layout: metadata.yaml and NAME_0.mcap, NAME_1.mcap, ... \
                 inside); give it without .mcap",
                dir.with_extension("mcap").display()
            ))
        );
        // An existing directory is refused, the default policy takes the next name.
        let again = Recorder::start(config(dir.clone(), 8, Duration::from_secs(1)), vec![]);
        assert!(again.is_err_and(|e| e.to_string().contains("never writes into")));
        let mut c = config(dir.clone(), 8, Duration::from_secs(1));
        c.unique = true;
        let other = Recorder::start(c, vec![]).expect("unique");
        assert_eq!(other.path.file_name().and_then(|s| s.to_str()), Some("b-2"));
        other.finish();
        let _ = std::fs::remove_dir_all(dir.parent().expect("parent"));
    }

    /// A batch of several ticks handed over at once keeps the ticks' spacing in its log
    /// times, ending at the hand-off; the header stamps are the publish times.
    #[test]
    fn a_batch_of_ticks_is_logged_at_the_ticks_spacing() {
        use hypoid_messages::{builtin_interfaces, hypoid_msgs};
        let dir = scratch("batch_log_time");
        let topics = topic_table(|n| n.replace("~/", "/t/"), &[], Qos::RELIABLE);
        let r = Recorder::start(config(dir.clone(), 64, Duration::from_millis(10)), topics).expect("start");
        let msgs: Vec<Out> = (0..5)
            .map(|k| {
                let mut m = hypoid_msgs::MeshForce::default();
                m.header.stamp = builtin_interfaces::Time { sec: 1_700_000_000, nanosec: 1_000_000 * k };
                Out::Mesh(m)
            })
            .collect();
        let handed = stamp_ns(msgs[4].stamp()) + 300_000;
        assert!(r.record_outputs(handed, &Arc::new(msgs)));
        r.finish();
        let m = hypoid_bag::metadata_yaml::read(&dir).expect("read").expect("metadata.yaml");
        let (rec, _, _) = hypoid_bag::bag::read(&dir.join(&m.relative_file_paths[0]), true).expect("bag");
        assert_eq!(rec.len(), 5);
        for (k, x) in rec.iter().enumerate() {
            let expect = handed - 1_000_000 * (4 - k as u64);
            assert!(x.log_time.abs_diff(expect) <= 1, "message {k}: log time {} for {expect}", x.log_time);
            assert!(x.log_time.abs_diff(x.publish_time + 300_000) <= 1, "message {k}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A full disk (Linux's /dev/full answers every write with ENOSPC): the error keeps
    /// the OS's text (the mcap crate's own says only "I/O error from writing").
    #[test]
    fn a_full_disk_is_reported_with_the_os_text() {
        let full = Path::new("/dev/full");
        if !full.exists() {
            eprintln!("no /dev/full here: skipped");
            return;
        }
        let topics = topic_table(|n| n.replace("~/", "/t/"), &[], Qos::RELIABLE);
        let e = match hypoid_bag::bag::BagWriter::create(full, Compression::None, &topics) {
            Ok(_) => panic!("writing to /dev/full succeeded"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains("No space left on device"), "the OS's text: {e}");
    }
}
