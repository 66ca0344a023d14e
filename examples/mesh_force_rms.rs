//! A short time simulation of the paper's gear set at 113 N·m and 1800 rpm, and the RMS
//! of the dynamic mesh force.
//!
//! Shows: the built-in parameters as a flat map (`hypoid_config::default_map`) giving
//! the model parameters, the model kind (`model`, NLTI by default) and the solver
//! settings (`solver.*`); a `hypoid_model::simulator::Simulator` started in static
//! equilibrium and advanced 0.1 s, its samples read on a fixed 25.6 kHz grid. The RMS is
//! taken about the mean over the last 0.05 s (the first half lets the start settle; the
//! slowest modes, ~200 Hz at 2 % damping, decay with a time constant of ~40 ms, so this
//! is near steady state, not at it: `hypoid_dynamics sweep` settles for a set number of
//! mesh cycles).
//!
//! Run: `cargo run --release --example mesh_force_rms`
//!
//! Output (this build):
//!
//! ```text
//! model nlti, 113 N·m, 1800 rpm (mesh 300 Hz), 0.1 s at 25600 Hz
//! static load W0 = 4301.2 N
//! last 0.050 s (1281 samples): mesh force mean 4300.8 N, RMS about the mean 29.09 N, peak-to-peak 121.46 N
//! samples off the drive flank: 0; solver steps 1322 accepted, 172 rejected
//! ```

use hypoid_model::dynamics::GearPair;
use hypoid_model::simulator::{SimConfig, Simulator};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let map = hypoid_config::default_map();
    let params = hypoid_config::model_params(&map)?;
    let kind = hypoid_config::model_kind(&map)?;
    let control = hypoid_config::step_control(&map)?;
    let pair = GearPair::new(&params)?;

    let (torque, rpm, duration, rate) = (113.0, 1800.0, 0.1, 25_600.0);
    let speed = rpm * std::f64::consts::TAU / 60.0; // rad/s
    let mesh_hz = speed / std::f64::consts::TAU * params.blank.pinion_teeth as f64;
    let mut sim = Simulator::new(pair, SimConfig { kind, torque, speed, sample_rate: rate, control })?;

    let (mut n, mut sum, mut sq, mut min, mut max) = (0.0, 0.0, 0.0, f64::INFINITY, f64::NEG_INFINITY);
    let mut separated = 0usize;
    sim.advance(duration, |s| {
        if s.t >= duration / 2.0 {
            n += 1.0;
            sum += s.mesh_force;
            sq += s.mesh_force * s.mesh_force;
            min = min.min(s.mesh_force);
            max = max.max(s.mesh_force);
            separated += (s.contact != hypoid_model::backlash::Contact::DriveSide) as usize;
        }
    })?;
    let mean = sum / n;
    let rms = (sq / n - mean * mean).max(0.0).sqrt();
    println!("model {}, {torque} N·m, {rpm} rpm (mesh {mesh_hz:.0} Hz), {duration} s at {rate} Hz", kind.name());
    println!("static load W0 = {:.1} N", sim.sample_now().static_force);
    println!(
        "last {:.3} s ({} samples): mesh force mean {mean:.1} N, RMS about the mean {rms:.2} N, peak-to-peak {:.2} N",
        duration / 2.0,
        n as usize,
        max - min
    );
    println!(
        "samples off the drive flank: {separated}; solver steps {} accepted, {} rejected",
        sim.stats().accepted,
        sim.stats().rejected
    );
    Ok(())
}
