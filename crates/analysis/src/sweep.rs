//! Stepped frequency sweeps: steady-state response against mesh frequency with the state
//! carried from one step to the next (Kahraman & Singh 1990), so that jumps and the
//! hysteresis of up and down sweeps appear as in Figs. 12–16 of the paper.
//!
//! One branch is [`sweep`] (or [`sweep_with_sensors`]); the studies made of them are
//! [`run_sweep`] (every model × torque × direction of a [`SweepPlan`], in parallel, the
//! up and down branches compared: `hypoid_dynamics sweep`) and [`sweep_cases`] (labelled
//! branches of the paper's figures), read with [`jumps`], [`separation_bands`],
//! [`peak_force`] and [`mean_force_rms`].

use std::ops::RangeBounds;

use rayon::prelude::*;

use hypoid_model::dynamics::{GearPair, ModelKind};
use hypoid_model::integrator::{SolverError, StepControl};
use hypoid_model::simulator::{SimConfig, Simulator};

/// Sweep settings.
#[derive(Debug, Clone)]
pub struct SweepConfig {
    pub sim: SimConfig,
    /// Mesh frequencies of the steps, Hz, in sweep order.
    pub mesh_hz: Vec<f64>,
    /// Mesh cycles to settle at each step before recording.
    pub settle_cycles: f64,
    /// Mesh cycles recorded at each step.
    pub record_cycles: f64,
    /// Samples per mesh cycle while recording.
    pub samples_per_cycle: f64,
    /// Keep only the first n LTE harmonics (Fig. 15: the fundamental only).
    pub lte_harmonics: Option<usize>,
    /// A constant mesh stiffness, N/m, instead of the load-dependent one (Fig. 11).
    pub stiffness: Option<f64>,
}

pub use hypoid_model::response::SweepPoint;

#[derive(Default)]
struct Acc {
    n: f64,
    sum: [f64; 4],
    sq: [f64; 4],
    min: f64,
    max: f64,
}

impl Acc {
    fn add(&mut self, v: [f64; 4]) {
        if self.n == 0.0 {
            self.min = v[0];
            self.max = v[0];
        }
        self.n += 1.0;
        for (i, x) in v.iter().enumerate() {
            self.sum[i] += x;
            self.sq[i] += x * x;
        }
        self.min = self.min.min(v[0]);
        self.max = self.max.max(v[0]);
    }
    fn rms(&self, i: usize) -> f64 {
        let m = self.sum[i] / self.n;
        (self.sq[i] / self.n - m * m).max(0.0).sqrt()
    }
}

/// Run a stepped sweep from the static equilibrium at the first step's speed.
pub fn sweep<P: FnMut(usize)>(pair: &GearPair, cfg: &SweepConfig, progress: P) -> Result<Vec<SweepPoint>, SolverError> {
    sweep_with_sensors(pair, cfg, None, progress).map(|r| r.0)
}

/// [`sweep`], and with a sensor bank the RMS (about its mean) of each of its sensors
/// over each step's recorded window, `[sensor][step]`. With sensors the model is
/// sampled at the bank's rate throughout, settling included, so the sensors' filters
/// carry their state from step to step as the model does; the first step settles for
/// at least the bank's settling time.
pub fn sweep_with_sensors<P: FnMut(usize)>(
    pair: &GearPair,
    cfg: &SweepConfig,
    mut bank: Option<&mut hypoid_sensors::SensorBank>,
    mut progress: P,
) -> Result<(Vec<SweepPoint>, Vec<Vec<f64>>), SolverError> {
    let first = cfg.mesh_hz.first().copied().unwrap_or(100.0);
    let z1 = pair.params.blank.pinion_teeth as f64;
    let to_speed = |f: f64| std::f64::consts::TAU * f / z1;
    let mut sim = Simulator::new(pair.clone(), SimConfig { speed: to_speed(first), ..cfg.sim })
        .map_err(|e| SolverError::OutOfRange { t: 0.0, what: e.to_string() })?;
    if let Some(n) = cfg.lte_harmonics {
        sim.override_lte(Some(pair.mesh.at_torque(cfg.sim.torque).lte.truncated(n)));
    }
    if cfg.stiffness.is_some() {
        sim.override_stiffness(cfg.stiffness);
    }
    if cfg.lte_harmonics.is_some() || cfg.stiffness.is_some() {
        sim.reset_to_equilibrium();
    }
    let n_sensors = bank.as_ref().map(|b| b.len()).unwrap_or(0);
    let mut sensor_rms = vec![Vec::with_capacity(cfg.mesh_hz.len()); n_sensors];
    let mut out_buf = vec![0.0; n_sensors];
    if let Some(b) = bank.as_ref() {
        let _ = sim.set_sample_rate(b.sample_rate());
    }
    let mut out = Vec::with_capacity(cfg.mesh_hz.len());
    for (i, &f) in cfg.mesh_hz.iter().enumerate() {
        sim.set_speed(to_speed(f)).map_err(|e| SolverError::OutOfRange { t: sim.time(), what: e.to_string() })?;
        let mut settle = cfg.settle_cycles / f;
        if i == 0 {
            settle = settle.max(bank.as_ref().map(|b| b.settling_time()).unwrap_or(0.0));
        }
        let t_settle = sim.time() + settle;
        match bank.as_deref_mut() {
            Some(b) => sim.advance(t_settle, |s| b.step(&s.bearing_forces(), s.mesh_phase, &mut out_buf))?,
            None => sim.advance(t_settle, |_| {})?,
        }
        let rate = match bank.as_ref() {
            Some(b) => b.sample_rate(),
            None => {
                let _ = sim.set_sample_rate(cfg.samples_per_cycle * f);
                cfg.samples_per_cycle * f
            }
        };
        let c0 = sim.contact_time();
        let t0 = sim.time();
        // The half-open window [t0, t1): the sample at t1 is the phase of the one at t0.
        let t1 = t0 + cfg.record_cycles / f;
        let last = t1 - 0.5 / rate;
        let mut acc = Acc::default();
        let mut sens: Vec<(f64, f64, f64)> = vec![(0.0, 0.0, 0.0); n_sensors];
        sim.advance(t1, |s| {
            if let Some(b) = bank.as_deref_mut() {
                b.step(&s.bearing_forces(), s.mesh_phase, &mut out_buf);
            }
            if s.t < last {
                let pb =
                    (s.pinion_bearing[0].powi(2) + s.pinion_bearing[1].powi(2) + s.pinion_bearing[2].powi(2)).sqrt();
                let gb = (s.gear_bearing[0].powi(2) + s.gear_bearing[1].powi(2) + s.gear_bearing[2].powi(2)).sqrt();
                acc.add([s.mesh_force, s.dte, pb, gb]);
                for (a, v) in sens.iter_mut().zip(&out_buf) {
                    *a = (a.0 + 1.0, a.1 + v, a.2 + v * v);
                }
            }
        })?;
        for (r, &(n, sum, sq)) in sensor_rms.iter_mut().zip(&sens) {
            let m = sum / n.max(1.0_f64);
            r.push((sq / n.max(1.0) - m * m).max(0.0).sqrt());
        }
        // Time in each contact state from the solver's own counters (exact at the
        // switches it locates), not from the samples.
        let c1 = sim.contact_time();
        let span = sim.time() - t0;
        out.push(SweepPoint {
            mesh_hz: f,
            force_mean: acc.sum[0] / acc.n,
            force_rms: acc.rms(0),
            force_pp: acc.max - acc.min,
            dte_rms: acc.rms(1),
            pinion_bearing_rms: acc.rms(2),
            gear_bearing_rms: acc.rms(3),
            separated_fraction: (c1[1] - c0[1]) / span,
            back_fraction: (c1[2] - c0[2]) / span,
        });
        progress(i);
    }
    Ok((out, sensor_rms))
}

/// Evenly spaced frequencies from `from` towards `to` in steps of `step` (Hz): `to`
/// itself when the band holds a whole number of steps, never beyond it.
pub fn frequencies(from: f64, to: f64, step: f64) -> Vec<f64> {
    let n = (((to - from) / step).abs() + 1e-9).floor() as usize;
    let s = if to >= from { step.abs() } else { -step.abs() };
    (0..=n).map(|i| from + s * i as f64).collect()
}

/// Which way a branch is swept: up from the lowest frequency, or down from the highest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    Up,
    Down,
}

impl Direction {
    /// `up` or `down`, as in `sweep --direction` and its CSV.
    pub fn name(self) -> &'static str {
        match self {
            Direction::Up => "up",
            Direction::Down => "down",
        }
    }
}

impl std::fmt::Display for Direction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Virtual sensors swept beside the model: a bank of all of `specs` per branch, whose
/// model is then sampled at `sample_rate` throughout ([`sweep_with_sensors`]).
#[derive(Debug, Clone)]
pub struct SweepSensors {
    pub specs: Vec<hypoid_sensors::SensorSpec>,
    /// The bank's sample rate, Hz.
    pub sample_rate: f64,
}

/// A sweep study (`hypoid_dynamics sweep`): a stepped sweep branch for every model ×
/// torque × direction, all on the same steps (a down branch is the up one reversed).
#[derive(Debug, Clone)]
pub struct SweepPlan {
    pub models: Vec<ModelKind>,
    /// Pinion torques, N·m (< 0: coast).
    pub torques: Vec<f64>,
    pub directions: Vec<Direction>,
    /// The band, Hz: [`frequencies`]`(from_hz, to_hz, step_hz)`.
    pub from_hz: f64,
    pub to_hz: f64,
    pub step_hz: f64,
    /// As in [`SweepConfig`].
    pub settle_cycles: f64,
    pub record_cycles: f64,
    pub samples_per_cycle: f64,
    pub lte_harmonics: Option<usize>,
    pub stiffness: Option<f64>,
    pub control: StepControl,
    /// Sensors to sweep too (None: the model's outputs only).
    pub sensors: Option<SweepSensors>,
}

/// What one branch of a [`SweepPlan`] is.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BranchKey {
    pub model: ModelKind,
    pub torque: f64,
    pub direction: Direction,
}

impl SweepPlan {
    /// The steps of an up branch, Hz.
    pub fn frequencies(&self) -> Vec<f64> {
        frequencies(self.from_hz, self.to_hz, self.step_hz)
    }

    /// The branches in the order [`run_sweep`] reports them: by model, then torque,
    /// then direction, as given.
    pub fn branches(&self) -> Vec<BranchKey> {
        let mut out = Vec::with_capacity(self.models.len() * self.torques.len() * self.directions.len());
        for &model in &self.models {
            for &torque in &self.torques {
                for &direction in &self.directions {
                    out.push(BranchKey { model, torque, direction });
                }
            }
        }
        out
    }

    /// Model time the whole study simulates, s (settling and recording of every step of
    /// every branch), for work limits.
    pub fn model_seconds(&self) -> f64 {
        let per_branch: f64 = self.frequencies().iter().map(|f| (self.settle_cycles + self.record_cycles) / f).sum();
        per_branch * (self.models.len() * self.torques.len() * self.directions.len()) as f64
    }

    /// The sweep of one branch.
    fn config(&self, key: &BranchKey) -> SweepConfig {
        let mut mesh_hz = self.frequencies();
        if key.direction == Direction::Down {
            mesh_hz.reverse();
        }
        SweepConfig {
            sim: SimConfig {
                kind: key.model,
                torque: key.torque,
                speed: 100.0,
                sample_rate: 1000.0,
                control: self.control,
            },
            mesh_hz,
            settle_cycles: self.settle_cycles,
            record_cycles: self.record_cycles,
            samples_per_cycle: self.samples_per_cycle,
            lte_harmonics: self.lte_harmonics,
            stiffness: self.stiffness,
        }
    }
}

/// One swept branch.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepBranch {
    pub key: BranchKey,
    /// The steps in sweep order.
    pub points: Vec<SweepPoint>,
    /// RMS of each sensor of [`SweepPlan::sensors`] over each step, `[sensor][step]`
    /// (empty without sensors).
    pub sensor_rms: Vec<Vec<f64>>,
}

/// The up and down branches of one model and torque compared.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSummary {
    pub model: ModelKind,
    pub torque: f64,
    /// Index in [`SweepReport::branches`] of the (first) up branch, if swept.
    pub up: Option<usize>,
    /// Index of the down branch.
    pub down: Option<usize>,
    /// [`jumps`] of the two branches at [`JUMP_TOLERANCE`] (none without both).
    pub jumps: Jumps,
    /// [`separation_bands`] of each branch (empty when it was not swept).
    pub separated_up: Vec<(f64, f64)>,
    pub separated_down: Vec<(f64, f64)>,
    /// Largest back-side contact fraction of either branch.
    pub max_back_fraction: f64,
}

/// What [`run_sweep`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepReport {
    /// In the order of [`SweepPlan::branches`].
    pub branches: Vec<SweepBranch>,
    /// One per model × torque of the plan, models outer.
    pub summaries: Vec<SweepSummary>,
}

impl SweepReport {
    /// The points of a branch by index (empty for None).
    pub fn points(&self, branch: Option<usize>) -> &[SweepPoint] {
        branch.and_then(|i| self.branches.get(i)).map(|b| b.points.as_slice()).unwrap_or(&[])
    }
}

/// Progress of [`run_sweep`], from the branches' threads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SweepProgress {
    /// Branch `branch` (index in [`SweepPlan::branches`]) starts: `steps` of them.
    Started { branch: usize, key: BranchKey, steps: usize },
    /// A step of the branch is done.
    Stepped { branch: usize },
    /// The branch is done (not sent for a branch that failed).
    Finished { branch: usize },
}

/// Why a sweep study stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    /// The sensor bank cannot be built from the specs at the rate.
    #[error(transparent)]
    Sensors(#[from] hypoid_sensors::SensorError),
    /// The solver failed in a branch at this torque.
    #[error("solver at {torque} N·m: {source}")]
    Solver { torque: f64, source: SolverError },
}

/// Run every branch of the plan, in parallel, and compare the up and down branches of
/// each model and torque. Of several failing branches the first in plan order is
/// reported.
pub fn run_sweep<P: Fn(SweepProgress) + Sync>(
    pair: &GearPair,
    plan: &SweepPlan,
    progress: P,
) -> Result<SweepReport, SweepError> {
    let keys = plan.branches();
    let results: Vec<Result<SweepBranch, SweepError>> = keys
        .par_iter()
        .enumerate()
        .map(|(branch, key)| {
            let cfg = plan.config(key);
            progress(SweepProgress::Started { branch, key: *key, steps: cfg.mesh_hz.len() });
            let z1 = pair.params.blank.pinion_teeth;
            let mut bank = plan
                .sensors
                .as_ref()
                .map(|s| hypoid_sensors::SensorBank::new(&s.specs, s.sample_rate, z1))
                .transpose()?;
            let (points, sensor_rms) =
                sweep_with_sensors(pair, &cfg, bank.as_mut(), |_| progress(SweepProgress::Stepped { branch }))
                    .map_err(|source| SweepError::Solver { torque: key.torque, source })?;
            progress(SweepProgress::Finished { branch });
            Ok(SweepBranch { key: *key, points, sensor_rms })
        })
        .collect();
    let branches: Vec<SweepBranch> = results.into_iter().collect::<Result<_, _>>()?;
    let mut report = SweepReport { branches, summaries: vec![] };
    for &model in &plan.models {
        for &torque in &plan.torques {
            let summary = summarise(&report, model, torque);
            report.summaries.push(summary);
        }
    }
    Ok(report)
}

/// The up and down branches of a model and torque compared.
fn summarise(report: &SweepReport, model: ModelKind, torque: f64) -> SweepSummary {
    let find = |d: Direction| {
        report.branches.iter().position(|b| b.key.model == model && b.key.torque == torque && b.key.direction == d)
    };
    let (up, down) = (find(Direction::Up), find(Direction::Down));
    let (u, d) = (report.points(up), report.points(down));
    SweepSummary {
        model,
        torque,
        up,
        down,
        jumps: jumps(u, d, JUMP_TOLERANCE),
        separated_up: separation_bands(u),
        separated_down: separation_bands(d),
        max_back_fraction: u.iter().chain(d).map(|p| p.back_fraction).fold(0.0, f64::max),
    }
}

/// One labelled sweep of a figure or report, at the settings `sweep` defaults to: 150
/// mesh cycles settled and 50 recorded per step, 32 samples per cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepCase {
    pub label: String,
    pub model: ModelKind,
    pub torque: f64,
    /// As [`SweepConfig::lte_harmonics`].
    pub lte_harmonics: Option<usize>,
    /// As [`SweepConfig::stiffness`].
    pub stiffness: Option<f64>,
    pub direction: Direction,
}

/// The solver failed in a [`SweepCase`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("solver in {label}: {source}")]
pub struct CaseError {
    pub label: String,
    pub source: SolverError,
}

/// Sweep each case over [`frequencies`]`(from, to, step)` (reversed for a down case), in
/// parallel; each result in frequency order, whichever way it was swept.
pub fn sweep_cases(
    pair: &GearPair,
    control: StepControl,
    cases: &[SweepCase],
    from: f64,
    to: f64,
    step: f64,
) -> Result<Vec<Vec<SweepPoint>>, CaseError> {
    cases
        .par_iter()
        .map(|c| {
            let mut mesh_hz = frequencies(from, to, step);
            if c.direction == Direction::Down {
                mesh_hz.reverse();
            }
            let cfg = SweepConfig {
                sim: SimConfig { kind: c.model, torque: c.torque, speed: 100.0, sample_rate: 1000.0, control },
                mesh_hz,
                settle_cycles: 150.0,
                record_cycles: 50.0,
                samples_per_cycle: 32.0,
                lte_harmonics: c.lte_harmonics,
                stiffness: c.stiffness,
            };
            let mut r = sweep(pair, &cfg, |_| {}).map_err(|source| CaseError { label: c.label.clone(), source })?;
            r.sort_by(|a, b| a.mesh_hz.total_cmp(&b.mesh_hz));
            Ok(r)
        })
        .collect()
}

/// The step of largest RMS mesh force within `band` (Hz): (frequency, RMS), the first
/// of equal ones; (0, 0) when no step is in the band.
pub fn peak_force(branch: &[SweepPoint], band: impl RangeBounds<f64>) -> (f64, f64) {
    branch.iter().filter(|p| band.contains(&p.mesh_hz)).map(|p| (p.mesh_hz, p.force_rms)).fold((0.0, 0.0), |a, b| {
        if b.1 > a.1 {
            b
        } else {
            a
        }
    })
}

/// The mean RMS mesh force of the steps within `band` (Hz); 0 when none is.
pub fn mean_force_rms(branch: &[SweepPoint], band: impl RangeBounds<f64>) -> f64 {
    let v: Vec<f64> = branch.iter().filter(|p| band.contains(&p.mesh_hz)).map(|p| p.force_rms).collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// A jump of a sweep branch: between two neighbouring steps, from the last on the old
/// solution to the first on the new.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Jump {
    /// The last step before the jump, Hz.
    pub from_hz: f64,
    /// The first step after it, Hz.
    pub to_hz: f64,
    /// |ΔRMS mesh force| / the larger of the two.
    pub ratio: f64,
}

impl std::fmt::Display for Jump {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:.0} → {:.0} Hz", self.from_hz, self.to_hz)
    }
}

/// Where the up and down branches of a sweep part, and where each jumps.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Jumps {
    /// The jump of the up branch (None: none, or no down branch to compare with).
    pub up: Option<Jump>,
    /// The jump of the down branch.
    pub down: Option<Jump>,
    /// First and last frequency where the branches differ by more than `tolerance`.
    pub hysteresis_band: Option<(f64, f64)>,
    /// Width of that band, Hz.
    pub hysteresis_width_hz: f64,
}

impl std::fmt::Display for Jumps {
    /// `jump up 1370 → 1380 Hz, down 1290 → 1280 Hz; hysteresis 1290–1370 Hz (80 Hz wide)`
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let j = |x: Option<Jump>| x.map(|j| j.to_string()).unwrap_or_else(|| "none".into());
        write!(f, "jump up {}, down {}; hysteresis ", j(self.up), j(self.down))?;
        match self.hysteresis_band {
            Some((a, b)) => write!(f, "{a:.0}–{b:.0} Hz ({:.0} Hz wide)", b - a),
            None => write!(f, "none"),
        }
    }
}

/// Branches differ where their RMS mesh forces differ by more than this fraction.
pub const JUMP_TOLERANCE: f64 = 0.05;

/// The branch at the same frequency (within 1 µHz).
fn at(branch: &[SweepPoint], hz: f64) -> Option<&SweepPoint> {
    branch.iter().find(|p| (p.mesh_hz - hz).abs() < 1e-6)
}

/// Compare the branches at common frequencies. The branches differ where their RMS mesh
/// forces differ by more than `tolerance` (e.g. [`JUMP_TOLERANCE`]) of the larger: the
/// hysteresis band, where two steady solutions coexist. A branch jumps where, in its own
/// sweep order (whatever order the points come in), it leaves a frequency where the
/// branches differ for one where they agree, moving by more than `tolerance` itself,
/// with the teeth separated at one of the two: it falls onto the other branch's
/// solution. A resonance flank both branches follow is no jump, however steep. Of
/// several, the largest step is reported. Without both branches nothing is compared,
/// so no jump is reported.
pub fn jumps(up: &[SweepPoint], down: &[SweepPoint], tolerance: f64) -> Jumps {
    let differ = |hz: f64| match (at(up, hz), at(down, hz)) {
        (Some(u), Some(d)) => (u.force_rms - d.force_rms).abs() > tolerance * u.force_rms.max(d.force_rms),
        _ => false,
    };
    let jump = |branch: &[SweepPoint], ascending: bool| {
        let mut b = branch.to_vec();
        b.sort_by(|x, y| if ascending { x.mesh_hz.total_cmp(&y.mesh_hz) } else { y.mesh_hz.total_cmp(&x.mesh_hz) });
        b.windows(2)
            .filter(|w| w[0].separated_fraction > 0.0 || w[1].separated_fraction > 0.0)
            .filter(|w| differ(w[0].mesh_hz) && !differ(w[1].mesh_hz))
            .map(|w| {
                let (a, c) = (w[0].force_rms, w[1].force_rms);
                Jump { from_hz: w[0].mesh_hz, to_hz: w[1].mesh_hz, ratio: (c - a).abs() / a.max(c).max(1e-12) }
            })
            .filter(|j| j.ratio > tolerance)
            .max_by(|a, b| a.ratio.total_cmp(&b.ratio))
    };
    let differing: Vec<f64> = up.iter().map(|u| u.mesh_hz).filter(|&hz| differ(hz)).collect();
    let band = (!differing.is_empty()).then(|| {
        (
            differing.iter().copied().fold(f64::INFINITY, f64::min),
            differing.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    });
    Jumps {
        up: jump(up, true),
        down: jump(down, false),
        hysteresis_band: band,
        hysteresis_width_hz: band.map(|(a, b)| b - a).unwrap_or(0.0),
    }
}

/// The frequency bands (first, last step, Hz) where `holds` is true at consecutive steps
/// of a branch (taken in frequency order).
pub fn bands(branch: &[SweepPoint], holds: impl Fn(&SweepPoint) -> bool) -> Vec<(f64, f64)> {
    let mut b = branch.to_vec();
    b.sort_by(|x, y| x.mesh_hz.total_cmp(&y.mesh_hz));
    let mut out: Vec<(f64, f64)> = vec![];
    let mut open = false;
    for p in &b {
        match (holds(p), open) {
            (true, true) => {
                if let Some(last) = out.last_mut() {
                    last.1 = p.mesh_hz;
                }
            }
            (true, false) => out.push((p.mesh_hz, p.mesh_hz)),
            _ => {}
        }
        open = holds(p);
    }
    out
}

/// The separation bands of a branch: where the teeth leave contact for some time.
pub fn separation_bands(branch: &[SweepPoint]) -> Vec<(f64, f64)> {
    bands(branch, |p| p.separated_fraction > 0.0)
}

/// `350 Hz, 1290–1540 Hz` (or `none`).
pub fn describe_bands(b: &[(f64, f64)]) -> String {
    if b.is_empty() {
        return "none".into();
    }
    let one = |&(a, c): &(f64, f64)| if a == c { format!("{a:.0} Hz") } else { format!("{a:.0}–{c:.0} Hz") };
    b.iter().map(one).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(hz: f64, rms: f64, sep: f64) -> SweepPoint {
        SweepPoint {
            mesh_hz: hz,
            force_mean: 0.0,
            force_rms: rms,
            force_pp: 0.0,
            dte_rms: 0.0,
            pinion_bearing_rms: 0.0,
            gear_bearing_rms: 0.0,
            separated_fraction: sep,
            back_fraction: 0.0,
        }
    }

    /// A softening jump: the down branch holds the upper solution to 1290 Hz, the up
    /// branch jumps at 1380 Hz; plus an isolated separating point at 350 Hz that both
    /// branches share (a resonance flank, not a jump).
    fn branches() -> (Vec<SweepPoint>, Vec<SweepPoint>) {
        let freqs: Vec<f64> = (0..=14).map(|i| 300.0 + 100.0 * i as f64).chain([1290.0, 1370.0, 1380.0]).collect();
        let mut f = freqs.clone();
        f.sort_by(f64::total_cmp);
        let lower = |hz: f64| if hz == 350.0 { 500.0 } else { 1000.0 + hz * 0.1 };
        let upper = 4000.0;
        let sep = |hz: f64, high: bool| if high || hz == 350.0 { 0.3 } else { 0.0 };
        let mut all = f.clone();
        all.push(350.0);
        all.sort_by(f64::total_cmp);
        let up: Vec<SweepPoint> = all
            .iter()
            .map(|&hz| {
                let high = (1380.0..=1500.0).contains(&hz);
                pt(hz, if high { upper } else { lower(hz) }, sep(hz, high))
            })
            .collect();
        let down: Vec<SweepPoint> = all
            .iter()
            .rev()
            .map(|&hz| {
                let high = (1290.0..=1500.0).contains(&hz);
                pt(hz, if high { upper } else { lower(hz) }, sep(hz, high))
            })
            .collect();
        (up, down)
    }

    #[test]
    fn jumps_only_where_the_branches_differ_whatever_the_order() {
        let (up, down) = branches();
        let j = jumps(&up, &down, 0.05);
        assert_eq!(j.up.map(|x| (x.from_hz, x.to_hz)), Some((1370.0, 1380.0)), "{j}");
        assert_eq!(j.down.map(|x| (x.from_hz, x.to_hz)), Some((1290.0, 1200.0)), "{j}");
        assert_eq!(j.hysteresis_band, Some((1290.0, 1370.0)));
        // The same points in another order give the same jumps (validate sorts its branches).
        let mut d2 = down.clone();
        d2.sort_by(|a, b| a.mesh_hz.total_cmp(&b.mesh_hz));
        assert_eq!(jumps(&up, &d2, 0.05), j);
        // A separating spike both branches share is no jump, however steep.
        let same: Vec<SweepPoint> =
            up.iter().map(|p| if p.mesh_hz < 1000.0 { *p } else { pt(p.mesh_hz, 1000.0, 0.0) }).collect();
        let mut same_down = same.clone();
        same_down.reverse();
        let none = jumps(&same, &same_down, 0.05);
        assert!(none.up.is_none() && none.down.is_none() && none.hysteresis_band.is_none(), "{none}");
        // One branch alone: nothing to compare, no jump.
        let lone = jumps(&up, &[], 0.05);
        assert!(lone.up.is_none() && lone.hysteresis_band.is_none());
        assert_eq!(j.to_string(), "jump up 1370 → 1380 Hz, down 1290 → 1200 Hz; hysteresis 1290–1370 Hz (80 Hz wide)");
    }

    #[test]
    fn separation_is_reported_as_bands() {
        let (up, down) = branches();
        assert_eq!(separation_bands(&up), vec![(350.0, 350.0), (1380.0, 1500.0)]);
        assert_eq!(separation_bands(&down), vec![(350.0, 350.0), (1290.0, 1500.0)]);
        assert_eq!(describe_bands(&separation_bands(&down)), "350 Hz, 1290–1500 Hz");
        assert_eq!(describe_bands(&[]), "none");
    }

    #[test]
    fn frequencies_never_pass_the_end() {
        assert_eq!(frequencies(100.0, 2000.0, 400.0), vec![100.0, 500.0, 900.0, 1300.0, 1700.0]);
        assert_eq!(frequencies(2000.0, 1000.0, 500.0), vec![2000.0, 1500.0, 1000.0]);
        assert_eq!(frequencies(100.0, 100.3, 0.1).len(), 4);
    }

    fn plan(directions: Vec<Direction>) -> SweepPlan {
        let map = hypoid_config::default_map();
        SweepPlan {
            models: vec![ModelKind::Nlti, ModelKind::Lti],
            torques: vec![113.0, 509.0],
            directions,
            from_hz: 1300.0,
            to_hz: 1400.0,
            step_hz: 50.0,
            settle_cycles: 20.0,
            record_cycles: 5.0,
            samples_per_cycle: 32.0,
            lte_harmonics: None,
            stiffness: None,
            control: hypoid_config::step_control(&map).unwrap(),
            sensors: None,
        }
    }

    #[test]
    fn a_plan_is_every_model_torque_and_direction() {
        let p = plan(vec![Direction::Up, Direction::Down]);
        let keys = p.branches();
        assert_eq!(keys.len(), 8);
        assert_eq!(keys[0], BranchKey { model: ModelKind::Nlti, torque: 113.0, direction: Direction::Up });
        assert_eq!(keys[3], BranchKey { model: ModelKind::Nlti, torque: 509.0, direction: Direction::Down });
        assert_eq!(keys[4].model, ModelKind::Lti);
        let per_branch = 25.0 / 1300.0 + 25.0 / 1350.0 + 25.0 / 1400.0;
        assert!((p.model_seconds() - 8.0 * per_branch).abs() < 1e-12);
        assert_eq!(p.config(&keys[1]).mesh_hz, vec![1400.0, 1350.0, 1300.0]);
    }

    #[test]
    fn run_sweep_is_the_branches_swept_and_compared() {
        let map = hypoid_config::default_map();
        let pair = GearPair::new(&hypoid_config::model_params(&map).unwrap()).unwrap();
        let mut p = plan(vec![Direction::Up, Direction::Down]);
        p.models.truncate(1);
        p.torques.truncate(1);
        let steps = std::sync::atomic::AtomicUsize::new(0);
        let r = run_sweep(&pair, &p, |e| {
            if let SweepProgress::Stepped { .. } = e {
                steps.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
        })
        .unwrap();
        assert_eq!(steps.into_inner(), 6);
        assert_eq!(r.branches.len(), 2);
        let keys = p.branches();
        for (b, k) in r.branches.iter().zip(&keys) {
            assert_eq!(b.key, *k);
            assert_eq!(b.points, sweep(&pair, &p.config(k), |_| {}).unwrap());
            assert!(b.sensor_rms.is_empty());
        }
        let s = &r.summaries[0];
        assert_eq!((s.up, s.down), (Some(0), Some(1)));
        assert_eq!(s.jumps, jumps(r.points(s.up), r.points(s.down), JUMP_TOLERANCE));
        assert_eq!(s.separated_down, separation_bands(&r.branches[1].points));
        assert!(r.points(None).is_empty());
        // One direction: the other is absent, and so are the jumps.
        let mut up = p.clone();
        up.directions = vec![Direction::Up];
        let r1 = run_sweep(&pair, &up, |_| {}).unwrap();
        assert_eq!((r1.summaries[0].up, r1.summaries[0].down), (Some(0), None));
        assert!(r1.summaries[0].jumps.up.is_none() && r1.summaries[0].separated_down.is_empty());
    }

    #[test]
    fn peaks_and_means_within_a_band() {
        let (up, _) = branches();
        assert_eq!(peak_force(&up, 1000.0..=2000.0), (1380.0, 4000.0));
        assert_eq!(peak_force(&up, 300.0..=400.0), (400.0, 1040.0));
        assert_eq!(peak_force(&up, 5000.0..), (0.0, 0.0));
        assert_eq!(mean_force_rms(&up, 350.0..=350.0), 500.0);
        let all = up.iter().map(|p| p.force_rms).sum::<f64>() / up.len() as f64;
        assert_eq!(mean_force_rms(&up, ..), all);
        assert_eq!(mean_force_rms(&[], ..), 0.0);
    }
}
