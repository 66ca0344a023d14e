//! Is DDS alive? rustdds runs its protocol in two threads of its own, the participant's
//! event loop ("RustDDS Participant N event loop") and discovery ("RustDDS discovery
//! thread"). If either exits (as 0.15.1's did on EINTR before the vendored patch, or on
//! any error it treats as fatal), publishing goes on silently into a void. rustdds has
//! no API for their liveness, so this reads the kernel's list of the process's threads.
//! Linux names a thread with its first 15 bytes.
//!
//! The checks run on a thread of their own, once a second: reading `/proc` is file
//! I/O and has no place on the real-time loop, which only loads one atomic flag a tick
//! ([`Watchdog::verdict`]). Besides the rustdds threads, the node's own threads carry a
//! [`Life`] guard that marks them ended however they end (return or panic), and
//! [`Progress`] tells whether batches handed to the publisher leave it.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The kernel's names of this process's threads (Linux; empty elsewhere).
pub fn thread_names() -> Vec<String> {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else { return vec![] };
    dir.filter_map(|e| e.ok())
        .filter_map(|e| std::fs::read_to_string(e.path().join("comm")).ok())
        .map(|s| s.trim_end().to_string())
        .collect()
}

/// The rustdds threads among them.
pub fn dds_thread_names() -> Vec<String> {
    thread_names().into_iter().filter(|n| n.starts_with("RustDDS")).collect()
}

/// Both rustdds threads running: `Some(true)`; one or both gone: `Some(false)`; cannot
/// tell on this system: `None`.
pub fn dds_threads_alive() -> Option<bool> {
    let names = thread_names();
    if names.is_empty() {
        return None;
    }
    let has = |prefix: &str| names.iter().any(|n| n.starts_with(prefix));
    Some(has("RustDDS Partici") && has("RustDDS discove"))
}

/// Set when the thread holding the guard ends, by return or by panic.
pub struct LifeGuard(Arc<AtomicBool>);

impl Drop for LifeGuard {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
    }
}

/// Whether a thread has ended (see [`life`]).
#[derive(Clone)]
pub struct Life(Arc<AtomicBool>);

impl Life {
    /// Whether the thread has ended (its [`LifeGuard`] was dropped).
    pub fn ended(&self) -> bool {
        self.0.load(Ordering::Acquire)
    }
}

/// A guard to move into a thread and the handle that watches it.
pub fn life() -> (LifeGuard, Life) {
    let f = Arc::new(AtomicBool::new(false));
    (LifeGuard(f.clone()), Life(f))
}

/// Batches handed to the publisher and batches it has finished writing: if batches
/// wait and none leaves for [`STALL`], the path to DDS is stuck.
#[derive(Default)]
pub struct Progress {
    /// Batches handed to the publisher.
    pub queued: AtomicU64,
    /// Batches the publisher has finished writing.
    pub written: AtomicU64,
}

/// How long batches may wait with none leaving before the publisher counts as stuck.
/// Far beyond any pause the never-blocking writer has (microseconds), and short of
/// what a user would sit through.
pub const STALL: Duration = Duration::from_secs(5);

/// The stall rule on the counters' history: `Some(reason)` once `queued > written` and
/// `written` has not moved for `STALL`.
/// A gap between two observations longer than [`PAUSE`] means the process (or the
/// machine) was stopped — SIGSTOP, a debugger, a frozen container — and the publisher
/// had no chance to run either: the clock restarts.
#[derive(Debug, Default)]
pub struct StallCheck {
    last_written: u64,
    since: Option<Instant>,
    last_seen: Option<Instant>,
}

/// See [`StallCheck`]: twice the watchdog's period.
pub const PAUSE: Duration = Duration::from_secs(2);

impl StallCheck {
    /// Feed one observation of the counters at `now`; `Some(reason)` once the publisher
    /// counts as stuck.
    pub fn observe(&mut self, queued: u64, written: u64, now: Instant) -> Option<String> {
        let paused = self.last_seen.is_some_and(|t| now.saturating_duration_since(t) > PAUSE);
        self.last_seen = Some(now);
        if paused || written != self.last_written || queued <= written {
            self.last_written = written;
            // The clock starts at the first observation that finds batches waiting.
            self.since = (queued > written).then_some(now);
            return None;
        }
        let since = *self.since.get_or_insert(now);
        let stuck = now.saturating_duration_since(since);
        (stuck >= STALL).then(|| {
            format!(
                "the publisher has written nothing for {:.1} s with {} batch(es) waiting: messages do not leave",
                stuck.as_secs_f64(),
                queued - written
            )
        })
    }
}

/// Runs `check` once a second on its own thread; the first reason it returns is
/// kept and the verdict flag set, and checking stops.
pub struct Watchdog {
    dead: Arc<AtomicBool>,
    reason: Arc<Mutex<Option<String>>>,
    stop: Option<std::sync::mpsc::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Watchdog {
    /// Start the `watchdog` thread: `check` runs every `period` until it returns a
    /// reason or the watchdog is stopped.
    pub fn start<F>(period: Duration, mut check: F) -> std::io::Result<Watchdog>
    where
        F: FnMut() -> Option<String> + Send + 'static,
    {
        let dead = Arc::new(AtomicBool::new(false));
        let reason = Arc::new(Mutex::new(None));
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let (d, r) = (dead.clone(), reason.clone());
        let thread = std::thread::Builder::new().name("watchdog".into()).spawn(move || {
            // A message or a hang-up on the channel stops it; a timeout is the tick.
            while let Err(std::sync::mpsc::RecvTimeoutError::Timeout) = rx.recv_timeout(period) {
                if let Some(why) = check() {
                    if let Ok(mut g) = r.lock() {
                        *g = Some(why);
                    }
                    d.store(true, Ordering::Release);
                    return;
                }
            }
        })?;
        Ok(Watchdog { dead, reason, stop: Some(tx), thread: Some(thread) })
    }

    /// Why the node must stop, once the watchdog has found it; one atomic load
    /// otherwise (the lock is taken only on the way out).
    pub fn verdict(&self) -> Option<String> {
        if !self.dead.load(Ordering::Acquire) {
            return None;
        }
        Some(self.reason.lock().ok().and_then(|g| g.clone()).unwrap_or_else(|| "unknown".into()))
    }
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stall_is_reported_only_after_batches_wait_unmoved_for_the_stall_time() {
        let t0 = Instant::now();
        let mut c = StallCheck::default();
        let at = |s: f64| t0 + Duration::from_secs_f64(s);
        // Flowing: written follows queued.
        for i in 0..10u64 {
            assert_eq!(c.observe(i * 100, i * 100 - i.min(1), at(i as f64)), None);
        }
        // Idle (nothing waits) for long: not a stall.
        assert_eq!(c.observe(1000, 1000, at(20.0)), None);
        assert_eq!(c.observe(1000, 1000, at(40.0)), None);
        // Batches wait and nothing leaves: a stall after STALL, not before.
        for s in 41..46 {
            assert_eq!(c.observe(1010, 1000, at(s as f64)), None);
        }
        assert_eq!(c.observe(1020, 1000, at(45.9)), None);
        let why = c.observe(1030, 1000, at(46.0)).expect("stall");
        assert!(why.contains("30 batch(es) waiting"), "{why}");
        // One batch leaving resets it.
        assert_eq!(c.observe(1040, 1001, at(47.0)), None);
        for s in 48..52 {
            assert_eq!(c.observe(1050, 1001, at(s as f64)), None);
        }
        assert!(c.observe(1050, 1001, at(52.0)).is_some());
        // A pause of the whole process (no observation for 10 s) is not a stall.
        let mut p = StallCheck::default();
        assert_eq!(p.observe(10, 5, at(0.0)), None);
        assert_eq!(p.observe(10, 5, at(1.0)), None);
        assert_eq!(p.observe(10, 5, at(11.0)), None);
        for s in 12..16 {
            assert_eq!(p.observe(10, 5, at(s as f64)), None);
        }
        assert!(p.observe(10, 5, at(16.0)).is_some());
    }

    #[test]
    fn a_life_guard_marks_its_thread_ended_even_by_panic() {
        let (g, l) = life();
        let h = std::thread::spawn(move || {
            let _g = g;
            panic!("on purpose");
        });
        let _ = h.join();
        assert!(l.ended());
        let (g2, l2) = life();
        assert!(!l2.ended());
        drop(g2);
        assert!(l2.ended());
    }

    #[test]
    fn the_watchdog_keeps_the_first_reason_and_stops_on_drop() {
        let n = Arc::new(AtomicU64::new(0));
        let m = n.clone();
        let w = Watchdog::start(Duration::from_millis(5), move || {
            let k = m.fetch_add(1, Ordering::Relaxed);
            (k >= 3).then(|| format!("check {k}"))
        })
        .expect("start");
        let t = Instant::now();
        while w.verdict().is_none() && t.elapsed() < Duration::from_secs(10) {
            std::thread::sleep(Duration::from_millis(5));
        }
        assert_eq!(w.verdict().as_deref(), Some("check 3"));
        // Checking stopped at the first reason.
        std::thread::sleep(Duration::from_millis(50));
        assert_eq!(n.load(Ordering::Relaxed), 4);
        // Drop does not wait for the period: a count (the check never ran, so no period
        // passed), and the drop is awaited up to 60 s, a bound on waiting only (the
        // period is an hour).
        let checks = Arc::new(AtomicU64::new(0));
        let c = checks.clone();
        let quiet = Watchdog::start(Duration::from_secs(3600), move || {
            c.fetch_add(1, Ordering::Relaxed);
            None
        })
        .expect("start");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            drop(quiet);
            let _ = tx.send(());
        });
        assert!(rx.recv_timeout(Duration::from_secs(60)).is_ok(), "drop waited for the period");
        assert_eq!(checks.load(Ordering::Relaxed), 0, "the check ran: a period passed before the drop returned");
    }

    #[test]
    fn sees_this_thread_by_name() {
        let h = std::thread::Builder::new()
            .name("watchdog-probe".into())
            .spawn(|| thread_names().iter().any(|n| n == "watchdog-probe"))
            .expect("spawn");
        assert_eq!(h.join().ok(), Some(true));
        // No participant in this process: DDS is not alive.
        assert_eq!(dds_threads_alive(), Some(false));
    }
}
