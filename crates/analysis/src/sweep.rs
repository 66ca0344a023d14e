//! Stepped frequency sweeps: steady-state response against mesh frequency with the state
//! carried from one step to the next (Kahraman & Singh 1990), so that jumps and the
//! hysteresis of up and down sweeps appear as in Figs. 12–16 of the paper.

use hypoid_model::dynamics::GearPair;
use hypoid_model::integrator::SolverError;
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
}
