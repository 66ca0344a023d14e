//! The validation suite of the physics core: each check returns measured numbers; the
//! tests in `tests/validation.rs` hold them to their thresholds and
//! `hypoid_dynamics validate` writes them to docs/validation-report.md.

use nalgebra::{SMatrix, SVector, SymmetricEigen, Vector2};

use super::sweep::{frequencies, separation_bands, sweep, SweepConfig, SweepPoint, JUMP_TOLERANCE};
use hypoid_model::dynamics::{GearPair, ModelKind};
use hypoid_model::integrator::{HybridOde, Integrator, SolverError, StepControl};
use hypoid_model::lte::Lte;
use hypoid_model::modal::{harmonic_response, linear_model};
use hypoid_model::simulator::{SimConfig, Simulator};

/// Least-squares slope of log(y) against log(x).
pub fn log_slope(x: &[f64], y: &[f64]) -> f64 {
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let n = lx.len() as f64;
    let mx = lx.iter().sum::<f64>() / n;
    let my = ly.iter().sum::<f64>() / n;
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

// ---------------------------------------------------------------------------------------
// 1-DOF oscillator with a clearance: ẍ = −ω²·g(x), g = x − b (x > b), 0 (|x| ≤ b),
// x + b (x < −b). From x0 = b + A at rest the motion is analytic in each branch.

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Branch {
    Right,
    Gap,
    Left,
}

/// The clearance oscillator.
pub struct Clearance {
    pub w: f64,
    pub b: f64,
    pub a: f64,
}

impl HybridOde<2> for Clearance {
    type Mode = Branch;
    fn rhs(&self, _t: f64, y: &Vector2<f64>, m: Branch) -> Vector2<f64> {
        let g = match m {
            Branch::Right => y[0] - self.b,
            Branch::Gap => 0.0,
            Branch::Left => y[0] + self.b,
        };
        Vector2::new(y[1], -self.w * self.w * g)
    }
    fn guard(&self, _t: f64, y: &Vector2<f64>, m: Branch) -> f64 {
        match m {
            Branch::Right => y[0] - self.b,
            Branch::Gap => (self.b - y[0]).min(y[0] + self.b),
            Branch::Left => -self.b - y[0],
        }
    }
    fn classify(&self, _t: f64, y: &Vector2<f64>) -> Branch {
        if y[0] > self.b {
            Branch::Right
        } else if y[0] < -self.b {
            Branch::Left
        } else {
            Branch::Gap
        }
    }
    fn abs_scale(&self) -> Vector2<f64> {
        Vector2::new(1.0, self.w)
    }
}

impl Clearance {
    /// Analytic switch times over `n` switches.
    pub fn switch_times(&self, n: usize) -> Vec<f64> {
        let quarter = std::f64::consts::FRAC_PI_2 / self.w;
        let half = 2.0 * quarter;
        let gap = 2.0 * self.b / (self.a * self.w);
        let mut t = vec![quarter];
        while t.len() < n {
            let last = *t.last().unwrap_or(&0.0);
            t.push(last + if t.len() % 2 == 1 { gap } else { half });
        }
        t
    }
    /// Analytic state at time t.
    pub fn exact(&self, t: f64) -> Vector2<f64> {
        let (w, b, a) = (self.w, self.b, self.a);
        let period = 2.0 * std::f64::consts::PI / w + 4.0 * b / (a * w);
        let tau = t.rem_euclid(period);
        let q = std::f64::consts::FRAC_PI_2 / w;
        let gap = 2.0 * b / (a * w);
        let h = 2.0 * q;
        if tau < q {
            Vector2::new(b + a * (w * tau).cos(), -a * w * (w * tau).sin())
        } else if tau < q + gap {
            Vector2::new(b - a * w * (tau - q), -a * w)
        } else if tau < q + gap + h {
            let s = tau - q - gap;
            Vector2::new(-b - a * (w * s).sin(), -a * w * (w * s).cos())
        } else if tau < q + 2.0 * gap + h {
            let s = tau - q - gap - h;
            Vector2::new(-b + a * w * s, a * w)
        } else {
            let s = tau - q - 2.0 * gap - h;
            Vector2::new(b + a * (w * s).sin(), a * w * (w * s).cos())
        }
    }
}

/// Result of the clearance-oscillator runs.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ClearanceResult {
    /// (rtol, final state error relative to amplitude, accepted steps).
    pub runs: Vec<(f64, f64, u64)>,
    /// −1/slope of log(steps) vs log(tol): the order seen by the step control.
    pub order_from_steps: f64,
    /// Slope of log(error) vs log(tol) (1 = tolerance proportionality).
    pub error_vs_tol_slope: f64,
    /// Fixed-step runs: (h, error).
    pub fixed: Vec<(f64, f64)>,
    /// Slope of log(error) vs log(h) with fixed steps: the order.
    pub fixed_order: f64,
    /// Largest error of located switch times at the tightest tolerance, s.
    pub max_switch_time_error: f64,
    pub switches: usize,
}

pub fn clearance_oscillator() -> Result<ClearanceResult, SolverError> {
    let sys = Clearance { w: std::f64::consts::TAU * 100.0, b: 1e-4, a: 1e-3 };
    let periods = 10.0;
    let period = 2.0 * std::f64::consts::PI / sys.w + 4.0 * sys.b / (sys.a * sys.w);
    let t_end = periods * period + 0.3 * period;
    let y0 = Vector2::new(sys.b + sys.a, 0.0);
    let run = |control: StepControl| -> Result<(f64, u64, Vec<f64>), SolverError> {
        let mut it = Integrator::new(0.0, y0, Branch::Right, control);
        let mut switches = vec![];
        let mut last = Branch::Right;
        it.advance(&sys, t_end, |_, a, _, m| {
            if m != last {
                switches.push(a);
                last = m;
            }
        })?;
        let err = (it.y[0] - sys.exact(t_end)[0]).abs() / sys.a;
        Ok((err, it.stats.accepted, switches))
    };
    let mut runs = vec![];
    let mut max_switch_err = 0.0;
    let mut switches = 0;
    let tols = [1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10];
    for (i, &tol) in tols.iter().enumerate() {
        let c =
            StepControl { rtol: tol, atol: tol * sys.a, h_max: period, event_time_tol: 1e-13, ..Default::default() };
        let (err, steps, sw) = run(c)?;
        runs.push((tol, err, steps));
        if i == tols.len() - 1 {
            let exact = sys.switch_times(sw.len());
            switches = sw.len();
            max_switch_err = sw.iter().zip(&exact).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        }
    }
    let t: Vec<f64> = runs.iter().map(|r| r.0).collect();
    let e: Vec<f64> = runs.iter().map(|r| r.1).collect();
    let s: Vec<f64> = runs.iter().map(|r| r.2 as f64).collect();
    let mut fixed = vec![];
    for n in [50.0, 100.0, 200.0] {
        let h = period / n;
        let c = StepControl { fixed: Some(h), h_max: h, event_time_tol: 1e-14, ..Default::default() };
        fixed.push((h, run(c)?.0));
    }
    let fh: Vec<f64> = fixed.iter().map(|f| f.0).collect();
    let fe: Vec<f64> = fixed.iter().map(|f| f.1).collect();
    Ok(ClearanceResult {
        order_from_steps: -1.0 / log_slope(&t, &s),
        error_vs_tol_slope: log_slope(&t, &e),
        fixed_order: log_slope(&fh, &fe),
        runs,
        fixed,
        max_switch_time_error: max_switch_err,
        switches,
    })
}

// ---------------------------------------------------------------------------------------
// Linear 3-DOF chain, damped, with an exact modal solution.

const CHAIN: usize = 3;

pub struct Chain {
    m: SMatrix<f64, 6, 6>,
}

impl Chain {
    fn matrices() -> (SMatrix<f64, CHAIN, CHAIN>, SMatrix<f64, CHAIN, CHAIN>) {
        let mass = SMatrix::<f64, CHAIN, CHAIN>::from_diagonal(&SVector::from([1.0, 2.0, 0.5]));
        let k = 4e6;
        let stiff =
            SMatrix::<f64, CHAIN, CHAIN>::from_row_slice(&[2.0 * k, -k, 0.0, -k, 2.0 * k, -k, 0.0, -k, 1.5 * k]);
        (mass, stiff)
    }
    pub fn new() -> Chain {
        let (mass, stiff) = Self::matrices();
        let minv = mass.try_inverse().unwrap_or_default();
        let mut m = SMatrix::<f64, 6, 6>::zeros();
        for i in 0..CHAIN {
            m[(i, CHAIN + i)] = 1.0;
        }
        let a = -minv * stiff;
        for i in 0..CHAIN {
            for j in 0..CHAIN {
                m[(CHAIN + i, j)] = a[(i, j)];
            }
        }
        Chain { m }
    }
    /// Exact undamped solution from rest at displacement x0.
    pub fn exact(t: f64, x0: &SVector<f64, CHAIN>) -> SVector<f64, CHAIN> {
        let (mass, stiff) = Self::matrices();
        let ms = mass.map(|v| if v > 0.0 { 1.0 / v.sqrt() } else { 0.0 });
        let a = ms * stiff * ms;
        let e = SymmetricEigen::new(a);
        let q0 = e.eigenvectors.transpose() * mass.map(|v| v.sqrt()) * x0;
        let q = SVector::<f64, CHAIN>::from_fn(|i, _| q0[i] * (e.eigenvalues[i].sqrt() * t).cos());
        ms * e.eigenvectors * q
    }
}

impl Default for Chain {
    fn default() -> Self {
        Self::new()
    }
}

impl HybridOde<6> for Chain {
    type Mode = ();
    fn rhs(&self, _t: f64, y: &SVector<f64, 6>, _m: ()) -> SVector<f64, 6> {
        self.m * y
    }
    fn guard(&self, _: f64, _: &SVector<f64, 6>, _: ()) -> f64 {
        f64::INFINITY
    }
    fn classify(&self, _: f64, _: &SVector<f64, 6>) {}
    fn abs_scale(&self) -> SVector<f64, 6> {
        SVector::from([1.0, 1.0, 1.0, 3000.0, 3000.0, 3000.0])
    }
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct ChainResult {
    pub runs: Vec<(f64, f64, u64)>,
    pub order_from_steps: f64,
    pub error_vs_tol_slope: f64,
    /// Relative drift of the energy over `periods` of the lowest mode at rtol 1e-13.
    pub energy_drift: f64,
    pub periods: f64,
}

pub fn linear_chain() -> Result<ChainResult, SolverError> {
    let sys = Chain::new();
    let x0 = SVector::<f64, CHAIN>::from([1e-3, -5e-4, 2e-4]);
    let y0 = SVector::<f64, 6>::from([x0[0], x0[1], x0[2], 0.0, 0.0, 0.0]);
    let t_end = 0.05;
    let mut runs = vec![];
    for tol in [1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10] {
        let c = StepControl { rtol: tol, atol: tol * 1e-3, h_max: 1.0, ..Default::default() };
        let mut it = Integrator::new(0.0, y0, (), c);
        it.advance(&sys, t_end, |_, _, _, _| {})?;
        let ex = Chain::exact(t_end, &x0);
        let err = (0..CHAIN).map(|i| (it.y[i] - ex[i]).abs()).fold(0.0, f64::max) / 1e-3;
        runs.push((tol, err, it.stats.accepted));
    }
    let t: Vec<f64> = runs.iter().map(|r| r.0).collect();
    let e: Vec<f64> = runs.iter().map(|r| r.1).collect();
    let s: Vec<f64> = runs.iter().map(|r| r.2 as f64).collect();
    // Energy of the undamped chain over 1e4 periods of its lowest mode.
    let (mass, stiff) = Chain::matrices();
    let energy = |y: &SVector<f64, 6>| {
        let x = SVector::<f64, CHAIN>::from([y[0], y[1], y[2]]);
        let v = SVector::<f64, CHAIN>::from([y[3], y[4], y[5]]);
        0.5 * (v.transpose() * mass * v)[(0, 0)] + 0.5 * (x.transpose() * stiff * x)[(0, 0)]
    };
    let ms = mass.map(|v| if v > 0.0 { 1.0 / v.sqrt() } else { 0.0 });
    let w_low = SymmetricEigen::new(ms * stiff * ms).eigenvalues.min().sqrt();
    let periods = 1e4;
    let span = periods * std::f64::consts::TAU / w_low;
    let c = StepControl { rtol: 1e-13, atol: 1e-18, h_max: 1.0, ..Default::default() };
    let mut it = Integrator::new(0.0, y0, (), c);
    it.advance(&sys, span, |_, _, _, _| {})?;
    let e0 = energy(&y0);
    Ok(ChainResult {
        order_from_steps: -1.0 / log_slope(&t, &s),
        error_vs_tol_slope: log_slope(&t, &e),
        runs,
        energy_drift: (energy(&it.y) - e0).abs() / e0,
        periods,
    })
}

// ---------------------------------------------------------------------------------------
// The gear model itself.

/// One frequency of the forced-response comparison.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct ForcedPoint {
    pub mesh_hz: f64,
    /// |F| from time integration, N.
    pub time_domain: f64,
    /// |F| from (K − ω²M + iωC)⁻¹F, N.
    pub frequency_domain: f64,
    pub error_percent: f64,
}

/// Amplitude and phase of a signal at frequency f (Hz) over an integer number of periods.
pub fn single_bin(samples: &[f64], rate: f64, f: f64) -> f64 {
    let n = samples.len() as f64;
    let (mut re, mut im) = (0.0, 0.0);
    for (k, v) in samples.iter().enumerate() {
        let ph = std::f64::consts::TAU * f * k as f64 / rate;
        re += v * ph.cos();
        im += v * ph.sin();
    }
    2.0 * (re * re + im * im).sqrt() / n
}

/// LTI model driven by a 0.1 µm single-harmonic LTE at `torque`: the dynamic mesh force
/// amplitude from time integration against the frequency-domain solution.
pub fn forced_response(
    pair: &GearPair,
    torque: f64,
    mesh_hz: &[f64],
    control: StepControl,
) -> Result<Vec<ForcedPoint>, SolverError> {
    let amp = 1e-7;
    let lte = Lte::single(amp);
    let mesh = pair.mesh.with(torque, pair.mesh.at_torque(torque).km, lte);
    let lm = linear_model(pair, &mesh);
    let z1 = pair.params.blank.pinion_teeth as f64;
    let zeta_min = hypoid_model::modal::modes(&lm).iter().map(|m| m.damping_ratio).fold(1.0, f64::min);
    let mut out = vec![];
    for &f in mesh_hz {
        let w = std::f64::consts::TAU * f;
        let fd = harmonic_response(&lm, w, amp).mesh_force.norm();
        let spc = 64.0;
        let mut sim = Simulator::new(
            pair.clone(),
            SimConfig { kind: ModelKind::Lti, torque, speed: w / z1, sample_rate: spc * f, control },
        )
        .map_err(|e| SolverError::OutOfRange { t: 0.0, what: e.to_string() })?;
        sim.override_lte(Some(lte));
        sim.reset_to_equilibrium();
        // Settle for 12 time constants of the least damped mode (≥ 204 Hz), whole periods.
        let settle = (12.0 / (zeta_min * std::f64::consts::TAU * 200.0) * f).ceil() / f;
        sim.advance(settle, |_| {})?;
        let _ = sim.set_sample_rate(spc * f);
        let cycles = 20.0;
        let mut buf = Vec::with_capacity((spc * cycles) as usize + 1);
        sim.advance(settle + cycles / f - 0.5 / (spc * f), |s| buf.push(s.mesh_force))?;
        let td = single_bin(&buf, spc * f, f);
        out.push(ForcedPoint {
            mesh_hz: f,
            time_domain: td,
            frequency_domain: fd,
            error_percent: 100.0 * (td - fd) / fd,
        });
    }
    Ok(out)
}

/// Statics: mean mesh force over whole mesh cycles at steady state against W0.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct StaticsPoint {
    pub torque: f64,
    pub w0: f64,
    pub mean_force: f64,
    pub error_percent: f64,
}

pub fn statics(pair: &GearPair, control: StepControl) -> Result<Vec<StaticsPoint>, SolverError> {
    let mut out = vec![];
    for torque in [113.0, 226.0, 509.0, 790.0] {
        let f = 600.0;
        let z1 = pair.params.blank.pinion_teeth as f64;
        let mut sim = Simulator::new(
            pair.clone(),
            SimConfig {
                kind: ModelKind::Nlti,
                torque,
                speed: std::f64::consts::TAU * f / z1,
                sample_rate: 64.0 * f,
                control,
            },
        )
        .map_err(|e| SolverError::OutOfRange { t: 0.0, what: e.to_string() })?;
        sim.advance(0.5, |_| {})?;
        let _ = sim.set_sample_rate(64.0 * f);
        let mut sum = 0.0;
        let mut n = 0.0;
        sim.advance(0.5 + 100.0 / f - 0.25 / (64.0 * f), |s| {
            sum += s.mesh_force;
            n += 1.0;
        })?;
        let w0 = sim.ode().w0;
        let mean = sum / n;
        out.push(StaticsPoint { torque, w0, mean_force: mean, error_percent: 100.0 * (mean - w0) / w0 });
    }
    Ok(out)
}

/// Up and down sweeps across the top mode at a torque.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SeparationResult {
    pub torque: f64,
    pub up: Vec<SweepPoint>,
    pub down: Vec<SweepPoint>,
    /// Largest separated fraction seen in either direction.
    pub max_separated: f64,
    /// Largest back-side fraction.
    pub max_back: f64,
    /// Bands (Hz) where the up branch separates.
    pub separated_up: Vec<(f64, f64)>,
    /// Bands (Hz) where the down branch separates.
    pub separated_down: Vec<(f64, f64)>,
    /// Jumps and the hysteresis band (where the up and down branches' RMS mesh force
    /// differ by more than 5 %), as `sweep` reports them.
    pub jumps: super::sweep::Jumps,
}

pub fn separation_sweep(
    pair: &GearPair,
    kind: ModelKind,
    torque: f64,
    control: StepControl,
) -> Result<SeparationResult, SolverError> {
    let mk = |from: f64, to: f64| SweepConfig {
        sim: SimConfig { kind, torque, speed: 0.0, sample_rate: 1000.0, control },
        mesh_hz: frequencies(from, to, 10.0),
        settle_cycles: 150.0,
        record_cycles: 50.0,
        samples_per_cycle: 32.0,
        lte_harmonics: None,
        stiffness: None,
    };
    let up = sweep(pair, &mk(1000.0, 1900.0), |_| {})?;
    let down = sweep(pair, &mk(1900.0, 1000.0), |_| {})?;
    let all = up.iter().chain(&down);
    let max_separated = all.clone().map(|p| p.separated_fraction).fold(0.0, f64::max);
    let max_back = all.map(|p| p.back_fraction).fold(0.0, f64::max);
    let (separated_up, separated_down) = (separation_bands(&up), separation_bands(&down));
    let jumps = super::sweep::jumps(&up, &down, JUMP_TOLERANCE);
    Ok(SeparationResult { torque, up, down, max_separated, max_back, separated_up, separated_down, jumps })
}
