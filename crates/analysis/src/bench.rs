//! Speed of the model: simulated seconds per wall second.

use std::time::Instant;

use hypoid_model::dynamics::{GearPair, ModelKind};
use hypoid_model::integrator::{SolverError, Stats, StepControl};
use hypoid_model::simulator::{SimConfig, Simulator};

use crate::sweep::{frequencies, run_sweep, Direction, SweepError, SweepPlan};

/// A benchmark case.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Case {
    pub name: &'static str,
    #[serde(skip)]
    pub kind: ModelKind,
    pub torque: f64,
    pub mesh_hz: f64,
}

/// The cases of the physics-core issue (linear; nonlinear at 113 N·m near the top-mode
/// resonance where the teeth separate, many contact switches) and the same two
/// operating points with the time-varying mesh, plus the paper's Fig. 8 point.
pub const CASES: [Case; 5] = [
    Case { name: "lti_226Nm_1000Hz", kind: ModelKind::Lti, torque: 226.0, mesh_hz: 1000.0 },
    Case { name: "nlti_113Nm_1440Hz_separating", kind: ModelKind::Nlti, torque: 113.0, mesh_hz: 1440.0 },
    Case { name: "nltv_113Nm_1440Hz_separating", kind: ModelKind::Nltv, torque: 113.0, mesh_hz: 1440.0 },
    Case { name: "nltv_509Nm_340Hz", kind: ModelKind::Nltv, torque: 509.0, mesh_hz: 340.0 },
    Case { name: "nltv_226Nm_1000Hz", kind: ModelKind::Nltv, torque: 226.0, mesh_hz: 1000.0 },
];

/// One timed run after a settling run that is not timed.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Timing {
    pub simulated_s: f64,
    pub wall_s: f64,
    pub realtime_factor: f64,
    pub samples: u64,
    pub steps: u64,
    pub contact_switches: u64,
}

pub fn run_case(
    pair: &GearPair,
    case: &Case,
    control: StepControl,
    sample_rate: f64,
    seconds: f64,
) -> Result<Timing, SolverError> {
    let z1 = pair.params.blank.pinion_teeth as f64;
    let cfg = SimConfig {
        kind: case.kind,
        torque: case.torque,
        speed: std::f64::consts::TAU * case.mesh_hz / z1,
        sample_rate,
        control,
    };
    let mut sim =
        Simulator::new(pair.clone(), cfg).map_err(|e| SolverError::OutOfRange { t: 0.0, what: e.to_string() })?;
    // Settle into the steady (separating) response first.
    sim.advance(0.2, |_| {})?;
    let before: Stats = sim.stats();
    let mut samples = 0u64;
    let mut checksum = 0.0;
    let t0 = sim.time();
    let start = Instant::now();
    sim.advance(t0 + seconds, |s| {
        samples += 1;
        checksum += s.mesh_force + s.dte + s.pinion_bearing[0] + s.gear_bearing[2];
    })?;
    let wall = start.elapsed().as_secs_f64();
    std::hint::black_box(checksum);
    let after = sim.stats();
    Ok(Timing {
        simulated_s: seconds,
        wall_s: wall,
        realtime_factor: seconds / wall,
        samples,
        steps: after.accepted - before.accepted,
        contact_switches: after.events - before.events,
    })
}

/// The timed sweep of `hypoid_dynamics bench --sweep`: one torque, both directions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepBench {
    /// The band and step, Hz.
    pub from_hz: f64,
    pub to_hz: f64,
    pub step_hz: f64,
    /// Mesh cycles settled and recorded per step.
    pub settle_cycles: f64,
    pub record_cycles: f64,
    /// Pinion torque, N·m.
    pub torque: f64,
}

/// 100–2000 Hz in 5 Hz steps at 113 N·m, `sweep`'s default cycles.
pub const SWEEP: SweepBench = SweepBench {
    from_hz: 100.0,
    to_hz: 2000.0,
    step_hz: 5.0,
    settle_cycles: 150.0,
    record_cycles: 50.0,
    torque: 113.0,
};

impl SweepBench {
    /// Model time of one branch, s.
    pub fn branch_model_seconds(&self) -> f64 {
        frequencies(self.from_hz, self.to_hz, self.step_hz)
            .iter()
            .map(|f| (self.settle_cycles + self.record_cycles) / f)
            .sum()
    }

    /// The study: the up and the down branch of one model.
    pub fn plan(&self, kind: ModelKind, control: StepControl) -> SweepPlan {
        SweepPlan {
            models: vec![kind],
            torques: vec![self.torque],
            directions: vec![Direction::Up, Direction::Down],
            from_hz: self.from_hz,
            to_hz: self.to_hz,
            step_hz: self.step_hz,
            settle_cycles: self.settle_cycles,
            record_cycles: self.record_cycles,
            samples_per_cycle: 32.0,
            lte_harmonics: None,
            stiffness: None,
            control,
            sensors: None,
        }
    }
}

/// Wall seconds of the up-and-down sweep of one model, the branches in parallel as
/// `sweep` runs them ([`run_sweep`]).
pub fn time_sweep(
    pair: &GearPair,
    bench: &SweepBench,
    kind: ModelKind,
    control: StepControl,
) -> Result<f64, SweepError> {
    let plan = bench.plan(kind, control);
    let start = Instant::now();
    run_sweep(pair, &plan, |_| {})?;
    Ok(start.elapsed().as_secs_f64())
}
