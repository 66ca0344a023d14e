//! Stepped frequency sweeps: steady-state response against mesh frequency with the state
//! carried from one step to the next (Kahraman & Singh 1990), so that jumps and the
//! hysteresis of up and down sweeps appear as in Figs. 12–16 of the paper.

use crate::physics::dynamics::GearPair;
use crate::physics::integrator::SolverError;
use crate::physics::simulator::{SimConfig, Simulator};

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

/// Steady-state figures of one step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SweepPoint {
    /// Mesh frequency, Hz.
    pub mesh_hz: f64,
    /// Mean mesh force, N.
    pub force_mean: f64,
    /// RMS of the mesh force about its mean, N.
    pub force_rms: f64,
    /// Peak-to-peak mesh force, N.
    pub force_pp: f64,
    /// RMS of δd about its mean, m.
    pub dte_rms: f64,
    /// RMS of the pinion bearing force magnitude about its mean, N.
    pub pinion_bearing_rms: f64,
    /// RMS of the gear bearing force magnitude about its mean, N.
    pub gear_bearing_rms: f64,
    /// Fraction of recorded time separated.
    pub separated_fraction: f64,
    /// Fraction of recorded time in back-side contact.
    pub back_fraction: f64,
}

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
pub fn sweep<P: FnMut(usize)>(
    pair: &GearPair,
    cfg: &SweepConfig,
    mut progress: P,
) -> Result<Vec<SweepPoint>, SolverError> {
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
    let mut out = Vec::with_capacity(cfg.mesh_hz.len());
    for (i, &f) in cfg.mesh_hz.iter().enumerate() {
        sim.set_speed(to_speed(f)).map_err(|e| SolverError::OutOfRange { t: sim.time(), what: e.to_string() })?;
        let t_settle = sim.time() + cfg.settle_cycles / f;
        sim.advance(t_settle, |_| {})?;
        let _ = sim.set_sample_rate(cfg.samples_per_cycle * f);
        let c0 = sim.contact_time();
        let t0 = sim.time();
        let mut acc = Acc::default();
        sim.advance(t0 + cfg.record_cycles / f, |s| {
            let pb = (s.pinion_bearing[0].powi(2) + s.pinion_bearing[1].powi(2) + s.pinion_bearing[2].powi(2)).sqrt();
            let gb = (s.gear_bearing[0].powi(2) + s.gear_bearing[1].powi(2) + s.gear_bearing[2].powi(2)).sqrt();
            acc.add([s.mesh_force, s.dte, pb, gb]);
        })?;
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
    Ok(out)
}

/// Evenly spaced frequencies from `from` towards `to` in steps of `step` (Hz): `to`
/// itself when the band holds a whole number of steps, never beyond it.
pub fn frequencies(from: f64, to: f64, step: f64) -> Vec<f64> {
    let n = (((to - from) / step).abs() + 1e-9).floor() as usize;
    let s = if to >= from { step.abs() } else { -step.abs() };
    (0..=n).map(|i| from + s * i as f64).collect()
}

/// Where the up and down branches of a sweep part, and where each jumps.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Jumps {
    /// Frequency (Hz) after the largest relative step in RMS mesh force along the up
    /// branch among neighbours of which one separates (None without separation).
    pub up_jump_hz: Option<f64>,
    /// Same along the down branch.
    pub down_jump_hz: Option<f64>,
    /// First and last frequency where the branches differ by more than `tolerance`.
    pub hysteresis_band: Option<(f64, f64)>,
    /// Width of that band, Hz.
    pub hysteresis_width_hz: f64,
}

/// Compare branches at common frequencies; a jump is a step of more than `jump_ratio`
/// (e.g. 0.25 = 25 %) between neighbouring points where the teeth separate at one of
/// them (a nonlinear jump, not the flank of a linear resonance).
pub fn jumps(up: &[SweepPoint], down: &[SweepPoint], tolerance: f64, jump_ratio: f64) -> Jumps {
    let big_step = |b: &[SweepPoint]| {
        b.windows(2)
            .filter(|w| w[0].separated_fraction > 0.0 || w[1].separated_fraction > 0.0)
            .map(|w| {
                let (a, c) = (w[0].force_rms, w[1].force_rms);
                ((c - a).abs() / a.max(c).max(1e-12), w[1].mesh_hz)
            })
            .filter(|(r, _)| *r > jump_ratio)
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map(|x| x.1)
    };
    let differ: Vec<f64> = up
        .iter()
        .filter_map(|u| {
            let d = down.iter().find(|d| (d.mesh_hz - u.mesh_hz).abs() < 1e-6)?;
            ((u.force_rms - d.force_rms).abs() > tolerance * u.force_rms.max(d.force_rms)).then_some(u.mesh_hz)
        })
        .collect();
    let band = (!differ.is_empty()).then(|| {
        (differ.iter().copied().fold(f64::INFINITY, f64::min), differ.iter().copied().fold(f64::NEG_INFINITY, f64::max))
    });
    Jumps {
        up_jump_hz: big_step(up),
        down_jump_hz: big_step(down),
        hysteresis_band: band,
        hysteresis_width_hz: band.map(|(a, b)| b - a).unwrap_or(0.0),
    }
}
