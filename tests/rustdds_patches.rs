//! Regression tests of the vendored rustdds' patches (vendor/rustdds/PATCHES.md),
//! through rustdds' own API, in this process, on loopback. Serial (a lock): they set a
//! process-wide environment variable and signal rustdds' threads.

mod common;

use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use rustdds::no_key::{DataReader, DataWriter};
use rustdds::policy::{History, Reliability};
use rustdds::{DomainParticipant, DomainParticipantBuilder, QosPolicies, QosPolicyBuilder, TopicKind};
use serde::{Deserialize, Serialize};

static SERIAL: Mutex<()> = Mutex::new(());

/// Heap in use and its high-water mark, for the pending-gap test: a global allocator
/// that counts bytes (all threads: rustdds allocates on its own).
struct Counting;
static HEAP: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
static HEAP_PEAK: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

// SAFETY: forwards to the system allocator; the counters are plain atomics.
unsafe impl std::alloc::GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: std::alloc::Layout) -> *mut u8 {
        let n = HEAP.fetch_add(l.size(), Ordering::Relaxed) + l.size();
        HEAP_PEAK.fetch_max(n, Ordering::Relaxed);
        unsafe { std::alloc::System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: std::alloc::Layout) {
        HEAP.fetch_sub(l.size(), Ordering::Relaxed);
        unsafe { std::alloc::System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: std::alloc::Layout, new: usize) -> *mut u8 {
        if new >= l.size() {
            let n = HEAP.fetch_add(new - l.size(), Ordering::Relaxed) + new - l.size();
            HEAP_PEAK.fetch_max(n, Ordering::Relaxed);
        } else {
            HEAP.fetch_sub(l.size() - new, Ordering::Relaxed);
        }
        unsafe { std::alloc::System.realloc(p, l, new) }
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
struct Sample {
    data: f64,
}

fn participant(domain: u32) -> DomainParticipant {
    DomainParticipantBuilder::new(domain as u16)
        .with_only_networks([std::net::IpAddr::from([127, 0, 0, 1])])
        .build()
        .expect("participant")
}

fn qos(blocking_ms: i64) -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::Reliable { max_blocking_time: rustdds::Duration::from_millis(blocking_ms) })
        .history(History::KeepLast { depth: 10 })
        .build()
}

/// Reliable (100 ms blocking), KEEP_LAST `depth`, with the given durability.
fn reliable(durability: rustdds::policy::Durability, depth: i32) -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::Reliable { max_blocking_time: rustdds::Duration::from_millis(100) })
        .durability(durability)
        .history(History::KeepLast { depth })
        .build()
}

/// The values `r` receives until it has `n` or `limit` has passed.
fn take_values(r: &mut Reader, mut got: Vec<f64>, n: usize, limit: Duration) -> Vec<f64> {
    let t0 = Instant::now();
    while got.len() < n && t0.elapsed() < limit {
        while let Ok(Some(s)) = r.take_next_sample() {
            got.push(s.value().data);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    got
}

type Writer = DataWriter<Sample>;
type Reader = DataReader<Sample>;

fn writer(dp: &DomainParticipant, topic: &str, ty: &str, q: &QosPolicies) -> Writer {
    let t = dp.create_topic(topic.into(), ty.into(), q, TopicKind::NoKey).expect("topic");
    dp.create_publisher(q).expect("publisher").create_datawriter_no_key_cdr::<Sample>(&t, None).expect("writer")
}

fn reader(dp: &DomainParticipant, topic: &str, ty: &str, q: &QosPolicies) -> Reader {
    let t = dp.create_topic(topic.into(), ty.into(), q, TopicKind::NoKey).expect("topic");
    dp.create_subscriber(q).expect("subscriber").create_datareader_no_key_cdr::<Sample>(&t, None).expect("reader")
}

/// Write until `r` has received a sample (rustdds 0.15.1's matched-subscriptions
/// query is a placeholder that panics): true once one arrived within `limit`.
fn wait_matched(w: &Writer, r: &mut Reader, limit: Duration) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        let _ = w.write(Sample { data: -1.0 }, None);
        if let Ok(Some(_)) = r.take_next_sample() {
            while let Ok(Some(_)) = r.take_next_sample() {}
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

/// Write one sample every 10 ms for `span`, taking what `r` receives: the count.
fn exchange(w: &Writer, r: &mut Reader, span: Duration) -> usize {
    let t0 = Instant::now();
    let mut got = 0;
    let mut i = 0.0;
    while t0.elapsed() < span {
        let _ = w.write(Sample { data: i }, None);
        i += 1.0;
        while let Ok(Some(_)) = r.take_next_sample() {
            got += 1;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    got
}

/// (tid, name) of this process's rustdds threads.
fn dds_threads() -> Vec<(i32, String)> {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else { return vec![] };
    dir.filter_map(|e| e.ok())
        .filter_map(|e| {
            let tid = e.file_name().to_string_lossy().parse().ok()?;
            let name = std::fs::read_to_string(e.path().join("comm")).ok()?.trim_end().to_string();
            name.starts_with("RustDDS").then_some((tid, name))
        })
        .collect()
}

#[test]
fn eintr_in_the_event_loops_is_not_fatal() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    extern "C" fn nothing(_: libc::c_int) {}
    // SAFETY: a handler that does nothing, installed without SA_RESTART so that a
    // blocked epoll_wait returns EINTR, as after a SIGSTOP/SIGCONT.
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = nothing as extern "C" fn(libc::c_int) as usize;
        libc::sigemptyset(&mut sa.sa_mask);
        sa.sa_flags = 0;
        assert_eq!(libc::sigaction(libc::SIGUSR1, &sa, std::ptr::null_mut()), 0);
    }
    let domain = common::free_domain();
    let (a, b) = (participant(domain), participant(domain));
    let q = qos(100);
    let w = writer(&a, "eintr", "test::Sample_", &q);
    let mut r = reader(&b, "eintr", "test::Sample_", &q);
    assert!(wait_matched(&w, &mut r, Duration::from_secs(10)), "no match before the signals");
    let before = dds_threads();
    assert_eq!(before.len(), 4, "two participants, two rustdds threads each: {before:?}");
    let pid = std::process::id() as libc::pid_t;
    for _ in 0..5 {
        for (tid, _) in &before {
            // SAFETY: signals a thread of this process with a handled signal.
            unsafe { libc::syscall(libc::SYS_tgkill, pid, *tid, libc::SIGUSR1) };
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(300));
    let after = dds_threads();
    assert_eq!(after.len(), before.len(), "rustdds threads after EINTR: {after:?} (before: {before:?})");
    let got = exchange(&w, &mut r, Duration::from_secs(2));
    eprintln!("measured: {} rustdds threads before and after, {got} samples delivered after the signals", after.len());
    assert!(got > 50, "samples delivered after the signals: {got}");
}

#[test]
fn a_reader_that_stops_acknowledging_never_blocks_a_keep_last_writer() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let domain = common::free_domain();
    let q = qos(1);
    // The reader's participant loses its event loop (test switch, PATCHES.md) a little
    // after it has matched: from then on it acknowledges nothing.
    std::env::set_var("RUSTDDS_TEST_FAULT_EXIT_EVENT_LOOP_MS", "5000");
    let b = participant(domain);
    std::env::remove_var("RUSTDDS_TEST_FAULT_EXIT_EVENT_LOOP_MS");
    let mut r = reader(&b, "stall", "test::Sample_", &q);
    let a = participant(domain);
    let w = writer(&a, "stall", "test::Sample_", &q);
    assert!(wait_matched(&w, &mut r, Duration::from_secs(4)), "no match before the reader's loop stops");
    let t0 = Instant::now();
    while dds_threads().iter().filter(|(_, n)| n.starts_with("RustDDS Partici")).count() > 1 {
        assert!(t0.elapsed() < Duration::from_secs(15), "the reader's event loop did not stop");
        std::thread::sleep(Duration::from_millis(20));
    }
    // 0.15.1 refused every write past 8192 unacknowledged samples (after blocking).
    let mut failed = None;
    for i in 0..20_000 {
        if w.write(Sample { data: i as f64 }, None).is_err() {
            failed = Some(i);
            break;
        }
    }
    assert_eq!(failed, None, "a write failed behind a reader that stopped acknowledging");
    eprintln!("measured: 20000 writes accepted behind a reader that acknowledges nothing");
}

#[test]
fn an_announcement_from_another_domain_is_ignored() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (d1, d2) = (common::free_domain(), common::free_domain());
    let port = |d: u32, pid: u32| (7400 + 250 * d + 10 + 2 * pid) as u16;
    let stop = Arc::new(AtomicBool::new(false));
    let relayed = Arc::new([AtomicU64::new(0), AtomicU64::new(0)]);
    // Two stray paths: what reaches an unused discovery slot (id 11) of one domain goes
    // to participant 0 of the other, both ways.
    let relays: Vec<_> = [(d1, d2, 0usize), (d2, d1, 1usize)]
        .into_iter()
        .map(|(from, to, k)| {
            let sock = UdpSocket::bind(("127.0.0.1", port(from, 11))).expect("relay port");
            sock.set_read_timeout(Some(Duration::from_millis(50))).expect("timeout");
            let (stop, relayed) = (stop.clone(), relayed.clone());
            std::thread::spawn(move || {
                let mut buf = vec![0u8; 65536];
                while !stop.load(Ordering::Relaxed) {
                    if let Ok((n, _)) = sock.recv_from(&mut buf) {
                        if sock.send_to(&buf[..n], ("127.0.0.1", port(to, 0))).is_ok() {
                            relayed[k].fetch_add(1, Ordering::Relaxed);
                        }
                    }
                }
            })
        })
        .collect();
    let (a, b) = (participant(d1), participant(d2));
    let q = qos(100);
    let w = writer(&a, "isolation", "test::Sample_", &q);
    let mut r = reader(&b, "isolation", "test::Sample_", &q);
    let got = exchange(&w, &mut r, Duration::from_secs(4));
    stop.store(true, Ordering::Relaxed);
    for t in relays {
        let _ = t.join();
    }
    let (ab, ba) = (relayed[0].load(Ordering::Relaxed), relayed[1].load(Ordering::Relaxed));
    eprintln!("measured: {ab} + {ba} datagrams relayed between domains {d1} and {d2}; {got} samples crossed");
    assert!(ab > 0 && ba > 0, "the relay must carry announcements both ways ({ab}, {ba})");
    assert_eq!(got, 0, "samples crossed from domain {d1} to {d2}");
}

#[test]
fn a_writer_of_another_type_is_not_matched() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let domain = common::free_domain();
    let (a, b) = (participant(domain), participant(domain));
    let q = qos(100);
    let w_other = writer(&a, "typed", "geometry_msgs::msg::dds_::Vector3_", &q);
    let w_same = writer(&a, "typed2", "std_msgs::msg::dds_::Float64_", &q);
    let mut r = reader(&b, "typed", "std_msgs::msg::dds_::Float64_", &q);
    let mut r_same = reader(&b, "typed2", "std_msgs::msg::dds_::Float64_", &q);
    // The control: the same type on the same participants is delivered.
    assert!(wait_matched(&w_same, &mut r_same, Duration::from_secs(10)), "same type: no match");
    let same = exchange(&w_same, &mut r_same, Duration::from_secs(1));
    let other = exchange(&w_other, &mut r, Duration::from_secs(2));
    eprintln!("measured: same type {same} samples delivered, other type {other}");
    assert!(same > 20, "control: {same}");
    assert_eq!(other, 0, "a writer of another type was matched");
}

#[test]
fn endpoints_announce_the_user_data_set_for_their_type() {
    use rustdds::{DomainParticipantStatusEvent, StatusEvented};
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let domain = common::free_domain();
    let (a, b) = (participant(domain), participant(domain));
    let ud = b"typehash=RIHS01_0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef;".to_vec();
    a.set_endpoint_user_data("test::Typed_", ud.clone());
    let q = qos(100);
    let _w = writer(&a, "announced", "test::Typed_", &q);
    let _r = reader(&a, "announced_r", "test::Typed_", &q);
    let _plain = writer(&a, "plain", "test::Plain_", &q);
    let listener = b.status_listener();
    let (mut wd, mut rd, mut plain) = (None, None, None);
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(10) && (wd.is_none() || rd.is_none() || plain.is_none()) {
        match listener.try_recv_status() {
            Some(DomainParticipantStatusEvent::WriterDetected { writer }) if writer.topic_name == "announced" => {
                wd = Some(writer.user_data)
            }
            Some(DomainParticipantStatusEvent::WriterDetected { writer }) if writer.topic_name == "plain" => {
                plain = Some(writer.user_data)
            }
            Some(DomainParticipantStatusEvent::ReaderDetected { reader }) if reader.topic_name == "announced_r" => {
                rd = Some(reader.user_data)
            }
            Some(_) => {}
            None => std::thread::sleep(Duration::from_millis(10)),
        }
    }
    eprintln!("measured: writer user data {:?}", wd.as_deref().map(String::from_utf8_lossy));
    assert_eq!(wd.as_deref(), Some(&ud[..]), "the writer's USER_DATA as set");
    assert_eq!(rd.as_deref(), Some(&ud[..]), "the reader's USER_DATA as set");
    assert_eq!(plain.as_deref(), Some(&[][..]), "another type announces none");
}

/// PATCH(pending-gap-bounded): a reader that matches a writer late costs memory in
/// proportion to what the writer still holds (its history depth), not to all it ever
/// wrote. Unpatched, the writer put every sequence number since 1 into the new
/// reader's pending-GAP set, and the node's heap grew with every peer that joined.
#[test]
fn a_late_reader_costs_the_history_not_everything_ever_written() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let domain = common::free_domain();
    let (a, b) = (participant(domain), participant(domain));
    // Volatile, as every ROS 2 publisher (ros2-client's profiles say it explicitly).
    let q = reliable(rustdds::policy::Durability::Volatile, 10);
    let w = writer(&a, "late", "test::Sample_", &q);
    // A reader matched all along (on a third participant): without one the writer
    // would take no sequence number for these writes at all (PATCH(skip-unread)), and
    // the late reader would have nothing to be told it missed.
    let c = participant(domain);
    let mut early = reader(&c, "late", "test::Sample_", &q);
    assert!(wait_matched(&w, &mut early, Duration::from_secs(20)), "the early reader matches");
    let written = 400_000;
    for i in 0..written {
        let _ = w.write(Sample { data: i as f64 }, None);
    }
    // Let the event loop take the writes in.
    std::thread::sleep(Duration::from_millis(500));
    let base = HEAP.load(Ordering::Relaxed);
    HEAP_PEAK.store(base, Ordering::Relaxed);
    let mut r = reader(&b, "late", "test::Sample_", &q);
    let matched = wait_matched(&w, &mut r, Duration::from_secs(20));
    let got = exchange(&w, &mut r, Duration::from_secs(1));
    let peak = HEAP_PEAK.load(Ordering::Relaxed).saturating_sub(base);
    eprintln!("measured: {written} samples written before the reader matched; heap peak while matching +{peak} bytes; {got} samples after");
    assert!(matched && got > 20, "the late reader gets the new samples: matched {matched}, got {got}");
    // 400 000 sequence numbers in a BTreeSet (and its clone in a repair round) are
    // several MB; the history (10 samples) and a reader are tens of kB.
    assert!(peak < 2_000_000, "matching a late reader took {peak} bytes of heap");
}

/// deferred-wakes: a burst of writes on three topics inside `with_deferred_wakes` wakes
/// the participant's event loop once (counted on the writing thread), not once a
/// write as outside it; nothing written is lost by deferring (all of it arrives), and
/// a panic inside the closure does not leave the thread's wakes held.
#[test]
fn a_burst_of_writes_wakes_the_event_loop_once() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let domain = common::free_domain();
    let (a, b) = (participant(domain), participant(domain));
    let q = qos(100);
    let topics = ["burst_a", "burst_b", "burst_c"];
    let ws: Vec<Writer> = topics.iter().map(|t| writer(&a, t, "Sample", &q)).collect();
    let mut rs: Vec<Reader> = topics.iter().map(|t| reader(&b, t, "Sample", &q)).collect();
    for (w, r) in ws.iter().zip(rs.iter_mut()) {
        assert!(wait_matched(w, r, Duration::from_secs(10)), "not matched");
    }
    let before = rustdds::wakes_by_this_thread();
    for w in &ws {
        w.write(Sample { data: 0.5 }, None).expect("write");
    }
    let plain = rustdds::wakes_by_this_thread() - before;
    let before = rustdds::wakes_by_this_thread();
    rustdds::with_deferred_wakes(|| {
        for k in 0..9 {
            ws[k % 3].write(Sample { data: k as f64 }, None).expect("write");
        }
        // Nested: still held until the outermost returns.
        rustdds::with_deferred_wakes(|| ws[0].write(Sample { data: 9.0 }, None).expect("write"));
        assert_eq!(rustdds::wakes_by_this_thread(), before, "a wake inside the closure");
    });
    let burst = rustdds::wakes_by_this_thread() - before;
    eprintln!("measured: event-loop wakes for 3 plain writes {plain}, for a deferred burst of 10 {burst}");
    assert_eq!(plain, 3, "one wake per write outside the closure");
    assert_eq!(burst, 1, "one wake for the burst");
    // Everything arrives: the 3 plain, the 10 of the burst.
    let t0 = Instant::now();
    let mut got = vec![0usize; 3];
    while got.iter().sum::<usize>() < 13 && t0.elapsed() < Duration::from_secs(10) {
        for (g, r) in got.iter_mut().zip(rs.iter_mut()) {
            while let Ok(Some(x)) = r.take_next_sample() {
                // Not the matching probes (-1) that were still in flight.
                if x.value().data >= 0.0 {
                    *g += 1;
                }
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    assert_eq!(got, vec![5, 4, 4], "samples received per topic");
    // A panic inside: the wakes are released on unwind, and later writes wake again.
    let before = rustdds::wakes_by_this_thread();
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        rustdds::with_deferred_wakes(|| {
            ws[1].write(Sample { data: 1.0 }, None).expect("write");
            panic!("inside the closure");
        })
    }));
    assert!(r.is_err());
    assert_eq!(rustdds::wakes_by_this_thread() - before, 1, "the held wake is done on unwind");
    ws[2].write(Sample { data: 2.0 }, None).expect("write");
    assert_eq!(rustdds::wakes_by_this_thread() - before, 2, "wakes are not held after a panic");
}

#[test]
fn a_writer_waiting_for_acknowledgements_is_woken() {
    // PATCH(notify-only-waiters): the send buffer skips its condvar notify when nobody
    // waits. A thread in `wait_for_acknowledgments` does wait on it: if it were not
    // counted, it would sleep its whole max_wait (600 s here) every time instead of
    // waking at the ACKNACK.
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let domain = common::free_domain();
    let (a, b) = (participant(domain), participant(domain));
    let q = qos(100);
    let w = writer(&a, "acked", "Sample", &q);
    let mut r = reader(&b, "acked", "Sample", &q);
    assert!(wait_matched(&w, &mut r, Duration::from_secs(10)), "not matched");
    // No bound on how quick a wake-up is (a loaded machine stretches any): the waiter's
    // own timeout is far beyond any acknowledgement round trip, so one that is not woken
    // does not come back at all. This thread waits up to 60 s for each acknowledged
    // write: a bound on waiting for the event, 10 times shorter than the waiter's sleep.
    const MAX_WAIT: Duration = Duration::from_secs(600);
    const WRITES: usize = 20;
    let (tx, rx) = std::sync::mpsc::channel();
    let waiter = std::thread::spawn(move || {
        for k in 0..WRITES {
            w.write(Sample { data: k as f64 }, None).expect("write");
            let t0 = Instant::now();
            let acked = w.wait_for_acknowledgments(MAX_WAIT).map_err(|e| format!("{e:?}"));
            if tx.send((k, acked, t0.elapsed())).is_err() {
                return;
            }
            while let Ok(Some(_)) = r.take_next_sample() {}
        }
    });
    let mut longest = Duration::ZERO;
    for k in 0..WRITES {
        let (got, acked, took) = rx.recv_timeout(Duration::from_secs(60)).unwrap_or_else(|_| {
            panic!("write {k}: not back within 60 s: the waiter sleeps to its {MAX_WAIT:?} timeout, not woken")
        });
        assert_eq!(got, k);
        assert_eq!(acked, Ok(true), "write {k} not acknowledged");
        longest = longest.max(took);
    }
    waiter.join().expect("waiter thread");
    eprintln!(
        "measured: {WRITES} acknowledged writes, longest wait {:.1} ms (the waiter's timeout {MAX_WAIT:?})",
        longest.as_secs_f64() * 1e3
    );
}

/// The sequence number of the last sample `w` stored, as `write_with_options` reports it.
fn write_sn(w: &Writer, x: f64) -> i64 {
    match w.write_with_options(Sample { data: x }, rustdds::WriteOptions::default()) {
        Ok(id) => i64::from(id.sequence_number),
        Err(e) => panic!("write failed: {e:?}"),
    }
}

/// PATCH(skip-unread): a VOLATILE writer with no matched reader drops what it is
/// given before serializing it, taking no sequence number (nobody can ever read it:
/// a reader that matches later is owed nothing written before, DDS 1.4 2.2.3.4); once
/// a reader matches, every sample reaches it, in order; when the reader leaves, the
/// writer drops again. A TRANSIENT_LOCAL writer keeps storing with no reader (its
/// late joiners are owed its history) and a late reader gets that history.
#[test]
fn a_volatile_writer_with_no_reader_stores_nothing() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let domain = common::free_domain();
    let (a, b) = (participant(domain), participant(domain));
    let q = reliable(rustdds::policy::Durability::Volatile, 100);
    let w = writer(&a, "unread", "test::Sample_", &q);
    let before: Vec<i64> = (0..1000).map(|i| write_sn(&w, i as f64)).collect();
    assert!(before.iter().all(|&sn| sn == 0), "no reader: nothing stored, last sequence numbers {:?}", &before[..5]);
    // A reader joins: from the first sample it receives on, it receives all, in order.
    let mut r = reader(&b, "unread", "test::Sample_", &q);
    assert!(wait_matched(&w, &mut r, Duration::from_secs(20)), "the reader matches");
    let first = write_sn(&w, 0.0);
    assert!(first > 0, "a matched reader: the sample is stored (sequence number {first})");
    let n = 200;
    // Taken as they come: the reader's own history keeps 100.
    let mut got = vec![];
    for i in 1..n {
        assert_eq!(write_sn(&w, i as f64), first + i as i64, "contiguous sequence numbers");
        std::thread::sleep(Duration::from_millis(2));
        while let Ok(Some(s)) = r.take_next_sample() {
            got.push(s.value().data);
        }
    }
    let mut got = take_values(&mut r, got, n, Duration::from_secs(10));
    // (less the probes of `wait_matched` still on their way)
    got.retain(|x| *x >= 0.0);
    let want: Vec<f64> = (0..n).map(|i| i as f64).collect();
    assert_eq!(got, want, "every sample written while matched arrives, in order");
    // The reader leaves (its participant goes): the writer drops again.
    drop(r);
    drop(b);
    let t0 = Instant::now();
    let mut last = write_sn(&w, 0.0);
    while t0.elapsed() < Duration::from_secs(20) {
        let sn = write_sn(&w, 0.0);
        if sn == last {
            break;
        }
        last = sn;
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(write_sn(&w, 0.0), last, "after the reader left, writes store nothing again");
    // TRANSIENT_LOCAL: stored with no reader, and a late reader gets the history.
    let qt = reliable(rustdds::policy::Durability::TransientLocal, 100);
    let wt = writer(&a, "durable", "test::Sample_", &qt);
    let sns: Vec<i64> = (0..10).map(|i| write_sn(&wt, i as f64)).collect();
    assert_eq!(sns, (1..=10).collect::<Vec<i64>>(), "a durable writer stores with no reader");
    let c = participant(domain);
    let mut rt = reader(&c, "durable", "test::Sample_", &qt);
    let hist = take_values(&mut rt, vec![], 10, Duration::from_secs(20));
    assert_eq!(
        hist,
        (0..10).map(|i| i as f64).collect::<Vec<f64>>(),
        "the late reader of a durable writer gets its history"
    );
}
