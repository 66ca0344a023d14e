//! The node's log: stderr (env_logger's format, as ever) and `/rosout`.
//!
//! rclcpp publishes every record of a node's logger to `/rosout` as
//! rcl_interfaces/msg/Log (stamp, level, logger name, message, file, function, line), so
//! `ros2 topic echo /rosout`, rqt_console and Foxglove's log panel show it. Here the
//! `log` crate's records are the node's log: [`init`] installs one logger that prints
//! them (unless `--disable-stdout-logs`) and, once [`attach`] has been given the node,
//! also queues those of this project's crates (targets `hypoid_*`) for `/rosout`. Other
//! crates' records (rustdds, ros2-client) stay on stderr, as rclcpp leaves external
//! libraries' logs off `/rosout` by default.
//!
//! Why a queue and a thread: the real-time loop logs (a rejected command, a solver
//! failure), and it never calls into DDS. A record is handed over with `try_send`; a full
//! queue drops it and counts it ([`dropped`]). The records are those that pass the
//! `--log-level` filter, after the rate limits at their call sites, so `/rosout` carries
//! exactly the stderr lines, no more often.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, SyncSender, TrySendError};
use std::sync::{Mutex, OnceLock};
use std::time::SystemTime;

use ros2_client::log::LogLevel;
use ros2_client::rosout::{NodeLoggingHandle, RosoutRaw};

/// Records waiting for the `/rosout` thread.
const QUEUE: usize = 256;

/// One record on its way to `/rosout`.
struct Entry {
    stamp: SystemTime,
    level: LogLevel,
    msg: String,
    file: String,
    function: String,
    line: u32,
}

/// Where `/rosout` records go once the node exists.
#[derive(Default)]
struct Sink {
    tx: Mutex<Option<SyncSender<Entry>>>,
    dropped: AtomicU64,
}

static SINK: OnceLock<Sink> = OnceLock::new();

fn sink() -> &'static Sink {
    SINK.get_or_init(Sink::default)
}

/// Records the `/rosout` queue had no room for.
pub fn dropped() -> u64 {
    sink().dropped.load(Ordering::Relaxed)
}

/// The logger: env_logger's filter and format, and a copy of the project's records for
/// `/rosout`.
struct NodeLogger {
    inner: env_logger::Logger,
    stdout: bool,
}

impl log::Log for NodeLogger {
    fn enabled(&self, metadata: &log::Metadata) -> bool {
        self.inner.enabled(metadata)
    }

    fn log(&self, record: &log::Record) {
        if !self.inner.matches(record) {
            return;
        }
        if self.stdout {
            self.inner.log(record);
        }
        if record.target().starts_with("hypoid") {
            forward(record);
        }
    }

    fn flush(&self) {
        self.inner.flush();
    }
}

/// rcutils' severities for the log crate's (rcl_interfaces/msg/Log: DEBUG 10 … ERROR 40;
/// TRACE has no ROS 2 equal and is sent as DEBUG).
fn level(l: log::Level) -> LogLevel {
    match l {
        log::Level::Error => LogLevel::Error,
        log::Level::Warn => LogLevel::Warn,
        log::Level::Info => LogLevel::Info,
        log::Level::Debug | log::Level::Trace => LogLevel::Debug,
    }
}

fn forward(record: &log::Record) {
    let s = sink();
    let Ok(tx) = s.tx.lock() else { return };
    let Some(tx) = tx.as_ref() else { return };
    let entry = Entry {
        stamp: SystemTime::now(),
        level: level(record.level()),
        msg: record.args().to_string(),
        file: record.file().unwrap_or("").to_string(),
        // The log crate knows the module, not the function: the closest to rclcpp's
        // `__func__` there is.
        function: record.module_path().unwrap_or("").to_string(),
        line: record.line().unwrap_or(0),
    };
    if let Err(TrySendError::Full(_)) = tx.try_send(entry) {
        s.dropped.fetch_add(1, Ordering::Relaxed);
    }
}

/// Install the logger with env_logger's `filter` (once per process; later calls do
/// nothing). `stdout: false` is `--disable-stdout-logs`.
pub fn init(filter: &str, stdout: bool) {
    let inner = env_logger::Builder::new().parse_filters(filter).format_timestamp_micros().build();
    let max = inner.filter();
    if log::set_boxed_logger(Box::new(NodeLogger { inner, stdout })).is_ok() {
        log::set_max_level(max);
    }
}

/// The `/rosout` writer thread; records stop flowing to it when it is dropped.
pub struct Rosout {
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Drop for Rosout {
    fn drop(&mut self) {
        if let Ok(mut tx) = sink().tx.lock() {
            tx.take();
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// rclcpp's logger name of a node: its namespace and name joined by dots
/// (`/bench/axle` → `bench.axle`).
pub fn logger_name(fqn: &str) -> String {
    fqn.trim_start_matches('/').replace('/', ".")
}

/// Start publishing the project's log records to `/rosout` through `handle`, as logger
/// `name` ([`logger_name`]).
pub fn attach(handle: NodeLoggingHandle, name: String) -> std::io::Result<Rosout> {
    let (tx, rx) = mpsc::sync_channel::<Entry>(QUEUE);
    let thread = std::thread::Builder::new().name("ros-rosout".into()).spawn(move || {
        for e in rx {
            let ns = e.stamp.duration_since(SystemTime::UNIX_EPOCH).map(|d| d.as_nanos() as i64).unwrap_or(0);
            let stamp = ros2_client::builtin_interfaces::Time::from_nanos(ns);
            handle.rosout_raw(stamp, e.level, &name, &e.msg, &e.file, &e.function, e.line);
        }
    })?;
    if let Ok(mut slot) = sink().tx.lock() {
        *slot = Some(tx);
    }
    Ok(Rosout { thread: Some(thread) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logger_names_are_rclcpps() {
        assert_eq!(logger_name("/hypoid_dynamics"), "hypoid_dynamics");
        assert_eq!(logger_name("/bench/axle"), "bench.axle");
    }

    #[test]
    fn severities_are_rcutils() {
        assert_eq!(level(log::Level::Warn) as u8, 30);
        assert_eq!(level(log::Level::Error) as u8, 40);
        assert_eq!(level(log::Level::Trace) as u8, 10);
    }
}
