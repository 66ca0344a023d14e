//! The stepping loop allocates nothing: a counting global allocator around
//! `Simulator::advance`, with contact switches, speed ramps and torque changes.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only the test's own thread is counted: the test harness allocates on its threads.
    static COUNT_HERE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNT_HERE.try_with(|c| c.get()).unwrap_or(false) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

use hypoid_dynamics::config;
use hypoid_dynamics::physics::dynamics::{GearPair, ModelKind};
use hypoid_dynamics::physics::simulator::{SimConfig, Simulator};

#[test]
fn advance_does_not_allocate() {
    for kind in [ModelKind::Nlti, ModelKind::Nltv] {
        run(kind);
    }
}

fn run(kind: ModelKind) {
    let map = config::default_map();
    let pair = GearPair::new(&config::model_params(&map).expect("params")).expect("geometry");
    let control = config::step_control(&map).expect("solver");
    let speed = std::f64::consts::TAU * 1440.0 / 10.0;
    let cfg = SimConfig { kind, torque: 113.0, speed, sample_rate: 25600.0, control };
    let mut sim = Simulator::new(pair, cfg).expect("sim");
    sim.advance(0.05, |_| {}).expect("warm up");
    let mut n = 0u64;
    COUNT_HERE.with(|c| c.set(true));
    let before = ALLOCS.load(Ordering::SeqCst);
    for tick in 1..=200 {
        let t = 0.05 + tick as f64 * 1e-3;
        if tick == 50 {
            sim.command_speed(speed * 0.9, 2000.0).expect("ramp");
        }
        if tick == 120 {
            sim.set_torque(150.0).expect("torque");
        }
        sim.advance(t, |_| n += 1).expect("advance");
    }
    let after = ALLOCS.load(Ordering::SeqCst);
    COUNT_HERE.with(|c| c.set(false));
    assert_eq!(after - before, 0, "allocations in the stepping loop ({kind:?})");
    assert_eq!(n, 5120, "0.2 s at 25.6 kHz");
    assert!(sim.stats().events > 10, "the run should switch contact: {:?}", sim.stats());
}
