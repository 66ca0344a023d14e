//! The stepping loop allocates nothing: a counting global allocator around
//! `Simulator::advance`, with contact switches, speed ramps and torque changes; and
//! around the node's whole tick path: the model, the waveform blocks, the scalar
//! messages and the batch handed to the publisher and the recorder (reused through
//! `ros::batch::BatchPool` and `Engine::recycle`).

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

use std::sync::Arc;

use hypoid_config as config;
use hypoid_model::dynamics::{GearPair, ModelKind};
use hypoid_model::simulator::{SimConfig, Simulator};
use hypoid_node::batch::{BatchPool, SLOTS};
use hypoid_node::engine::{Engine, Input, Out};
use hypoid_node::node_params::NodeParams;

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

/// One tick as the node's loop runs it: fill the current batch, share it with the
/// consumers (which let go at once here), give the next batch's old messages back.
/// Returns the batch's message count and its waveform blocks.
fn tick(e: &mut Engine, pool: &mut BatchPool, t: f64) -> (usize, usize) {
    let cur = pool.current();
    e.tick(t, |m| cur.push(m));
    let waves = cur.iter().filter(|m| matches!(m, Out::Wave(_) | Out::SensorWave(..))).count();
    let b = pool.share();
    let (publisher, recorder) = (Arc::clone(&b), b);
    let n = publisher.len();
    drop((publisher, recorder));
    e.recycle(pool.current());
    (n, waves)
}

#[test]
fn the_tick_path_allocates_nothing_once_warm() {
    // The third case runs the example housing's three virtual sensors (issue 15) too.
    for (model, sensors) in [("nlti", false), ("nltv", false), ("nlti", true)] {
        let mut map = if sensors {
            config::load_map(Some(std::path::Path::new("params/axle_housing_sensors.yaml")), "hypoid_dynamics")
                .expect("sensor params")
        } else {
            config::default_map()
        };
        map.insert("model".into(), config::ParamValue::String(model.into()));
        let p = NodeParams::from_map(&map).expect("defaults");
        assert_eq!(p.sensors.len(), if sensors { 3 } else { 0 });
        let sim = Simulator::new(GearPair::new(&p.model).expect("pair"), p.sim_config()).expect("sim");
        let mut e =
            Engine::new(sim, p.sample_rate_hz, p.waveform_block, 0.0).with_sensors(&p.sensors).expect("sensors");
        let model = if sensors { "nlti with sensors" } else { model };
        let mut pool = BatchPool::default();
        e.recycle(pool.current());
        let dt = 1.0 / p.publish_rate_hz;
        let mut k = 0u64;
        // Warm-up: every slot used once, the spare stocks filled, a speed change.
        e.apply(Input::Speed(e.sim.speed() * 1.2), &p.limits);
        while k < 3 * SLOTS as u64 {
            k += 1;
            tick(&mut e, &mut pool, k as f64 * dt);
        }
        let (mut messages, mut waves) = (0, 0);
        COUNT_HERE.with(|c| c.set(true));
        let before = ALLOCS.load(Ordering::SeqCst);
        for _ in 0..2000 {
            k += 1;
            let (n, w) = tick(&mut e, &mut pool, k as f64 * dt);
            messages += n;
            waves += w;
        }
        let n = ALLOCS.load(Ordering::SeqCst) - before;
        COUNT_HERE.with(|c| c.set(false));
        assert!(messages >= 8000 && waves >= 150, "{model}: {messages} messages, {waves} waveform blocks");
        assert_eq!(pool.allocated, 0, "{model}: batches replaced");
        assert_eq!(n, 0, "{model}: {n} allocations in 2000 ticks ({messages} messages, {waves} waveform blocks)");
    }
}
