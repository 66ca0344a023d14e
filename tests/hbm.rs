//! Harmonic balance (src/physics/hbm) against NLvib's published benchmark and against
//! the crate's time integration of the same equations. Measured figures are printed
//! (`cargo test --release --test hbm -- --nocapture`) and quoted in the README.

use hypoid_analysis::sweep::{frequencies, jumps, sweep, SweepConfig, JUMP_TOLERANCE};
use hypoid_config as config;
use hypoid_hbm::continuation::{continue_branch, ContinuationSettings, Problem};
use hypoid_hbm::floquet::{self, Bifurcation, Orbit};
use hypoid_hbm::gear::{Curve, CurveSettings, GearHbm, TorqueProblem, DEFAULT_HARMONICS};
use hypoid_hbm::newton::{NewtonSettings, Solver};
use hypoid_hbm::oscillator::UnilateralChain;
use hypoid_hbm::system::Hb;
use hypoid_model::dynamics::{GearPair, ModelKind, State};
use hypoid_model::integrator::{HybridOde, Integrator, StepControl};
use hypoid_model::simulator::{SimConfig, Simulator};
use nalgebra::{DVector, SVector};

fn pair() -> (GearPair, StepControl) {
    let map = config::default_map();
    let pair = GearPair::new(&config::model_params(&map).expect("params")).expect("geometry");
    (pair, config::step_control(&map).expect("solver"))
}

/// NLvib's continuation range, Ω from 0.8 down to 0.5, steps up to 0.01.
fn nlvib_continuation() -> ContinuationSettings {
    ContinuationSettings {
        omega_start: 0.8,
        omega_end: 0.5,
        omega_scale: 0.8,
        ds: 0.01,
        ds_max: 0.05,
        ds_min: 1e-8,
        max_step_omega: 0.01,
        max_steps: 5000,
        target_iter: 4,
        max_corrector_iter: 12,
    }
}

/// NLvib's `twoDOFoscillator_unilateralSpring.m`: the same system, H = 21, N = 2¹⁰,
/// Ω from 0.8 to 0.5, through the same continuation code as the gear. What the example
/// documents (its header and its three selected points): turning points, a period
/// doubling near the amplitude peak, stable period-one solutions near Ω = 0.635, a
/// Neimark–Sacker bifurcation with unstable solutions near Ω = 0.6. Stability here by
/// the monodromy of the time integration of the same oscillator; the HB amplitude
/// against a direct time integration at stable points.
#[test]
fn nlvib_two_dof_unilateral_spring() {
    let osc = UnilateralChain::nlvib();
    let sys = osc.local_system();
    let hb = Hb::new(&sys, 21, 1024).expect("hb");
    let mut solver = Solver::new(hb, NewtonSettings::default());
    let cs = nlvib_continuation();
    let b = continue_branch(&mut solver, &DVector::zeros(43), &cs).expect("continuation");
    let last = b.points.last().expect("points");
    assert!((last.omega - 0.5).abs() < 1e-12, "the branch reaches Ω = 0.5: ends at {}", last.omega);
    let control = StepControl { rtol: 1e-10, atol: 1e-12, h_max: 0.05, ..Default::default() };
    let mut rows = vec![];
    for p in &b.points {
        let rec = solver.hb.receptance(p.omega).expect("rec");
        let q = solver.hb.coordinates(&p.z, &rec);
        let full = solver.hb.full_residual(&q, p.omega);
        assert!(full < 1e-8, "Ω = {}: the full 2-DOF balance has residual {full:e}", p.omega);
        let amp = q[(1, 1)].hypot(q[(1, 2)]);
        // State at t = 0: q = Σ c_k, q̇ = Ω Σ k s_k.
        let mut y = SVector::<f64, 4>::zeros();
        for i in 0..2 {
            y[i] = q[(i, 0)] + (1..=21).map(|k| q[(i, 2 * k - 1)]).sum::<f64>();
            y[2 + i] = p.omega * (1..=21).map(|k| k as f64 * q[(i, 2 * k)]).sum::<f64>();
        }
        let sys_t = UnilateralChain { omega: p.omega, ..osc };
        let period = std::f64::consts::TAU / p.omega;
        let f = floquet::multipliers(
            &sys_t,
            &Orbit { t0: 0.0, y0: y, period, control, scale: SVector::repeat(1.0), rel: 1e-6 },
        )
        .expect("monodromy");
        rows.push((p.omega, amp, f, y));
    }
    let folds: Vec<f64> = b.folds.iter().map(|f| f.omega).collect();
    eprintln!("NLvib benchmark: {} points, {} folds at Ω = {folds:.4?}", b.points.len(), folds.len());
    let mut changes = vec![];
    for w in rows.windows(2) {
        if let Some(k) = floquet::crossing(&w[0].2, &w[1].2) {
            changes.push((k, w[0].0, w[1].0, w[0].1));
            eprintln!("  {:?} between Ω = {:.4} and {:.4} (amplitude {:.4})", k, w[0].0, w[1].0, w[0].1);
        }
    }
    let peak = rows.iter().map(|r| r.1).fold(0.0, f64::max);
    let peak_w = rows.iter().find(|r| r.1 == peak).map(|r| r.0).unwrap_or(0.0);
    eprintln!("  peak amplitude of q2's fundamental {peak:.4} at Ω = {peak_w:.4}");
    assert!(folds.len() >= 2, "turning points");
    let pd: Vec<_> = changes.iter().filter(|c| c.0 == Bifurcation::PeriodDoubling).collect();
    assert!(!pd.is_empty(), "a period doubling");
    assert!(pd.iter().any(|c| c.3 > 0.8 * peak), "a period doubling near the amplitude peak: {pd:?}");
    assert!(changes.iter().any(|c| c.0 == Bifurcation::NeimarkSacker), "a Neimark–Sacker bifurcation");
    // The last descent (the branch after its peak, down to 0.5): stable near 0.635,
    // unstable by a complex pair near 0.6.
    let tail_start = rows.iter().position(|r| r.1 == peak).unwrap_or(0);
    let near =
        |w: f64| rows[tail_start..].iter().min_by(|a, b| (a.0 - w).abs().total_cmp(&(b.0 - w).abs())).expect("tail");
    let (p635, p600) = (near(0.635), near(0.6));
    eprintln!(
        "  Ω = {:.4}: max |μ| {:.4}; Ω = {:.4}: max |μ| {:.4}, critical μ = {:.4}",
        p635.0,
        p635.2.max_modulus(),
        p600.0,
        p600.2.max_modulus(),
        p600.2.critical()
    );
    assert!(p635.2.stable(), "stable period-one solution near Ω = 0.635");
    assert!(
        !p600.2.stable() && p600.2.critical().im.abs() > 1e-3,
        "beyond the Neimark–Sacker bifurcation near Ω = 0.6"
    );
    // Direct time integration from the HB state at stable points: 400 periods, then the
    // fundamental of q2 over the last 10 periods against HB's.
    let mut worst = 0.0f64;
    for r in rows.iter().filter(|r| r.2.stable()).step_by(15) {
        let sys_t = UnilateralChain { omega: r.0, ..osc };
        let period = std::f64::consts::TAU / r.0;
        let mut it = Integrator::new(0.0, r.3, sys_t.classify(0.0, &r.3), control);
        it.advance(&sys_t, 400.0 * period, |_, _, _, _| {}).expect("integration");
        let n = 2000;
        let (mut c, mut s) = (0.0, 0.0);
        let t0 = it.t;
        let mut prev = t0;
        for k in 1..=n {
            let t = t0 + 10.0 * period * k as f64 / n as f64;
            it.advance(&sys_t, t, |_, _, _, _| {}).expect("integration");
            let _ = prev;
            prev = t;
            c += it.y[1] * (r.0 * t).cos();
            s += it.y[1] * (r.0 * t).sin();
        }
        let amp_t = 2.0 * c.hypot(s) / n as f64;
        let e = (amp_t - r.1).abs() / r.1;
        eprintln!("  Ω = {:.4}: HB {:.6}, time integration {:.6}, error {:.2e}", r.0, r.1, amp_t, e);
        worst = worst.max(e);
    }
    eprintln!("  worst HB vs time integration amplitude error {worst:.2e}");
    assert!(worst < 2e-3, "HB (H = 21) against time integration: {worst:e}");
}

/// The mesh force RMS and DTE RMS of `sweep` (time integration, state carried between
/// steps) against the stable HB solution nearest to it, at 21 frequencies from 100 to
/// 2000 Hz, both directions, 113 and 509 N·m.
/// RMS mesh force and DTE of harmonic balance against the stepped sweep (time
/// integration: 300 settling cycles, 512 samples a cycle) at 21 frequencies 100–2000 Hz
/// up and down, each sweep point against the nearest stable HB solution at its
/// frequency; the full 9-coordinate balance of each. Returns the worst relative errors.
fn against_sweep(kind: ModelKind, torque: f64) -> (f64, f64) {
    let (pair, control) = pair();
    let s = CurveSettings::default();
    let hz: Vec<f64> = frequencies(100.0, 2000.0, 95.0);
    assert!(hz.len() >= 20);
    let g = GearHbm::new(&pair, kind, torque).expect("hbm");
    let t = std::time::Instant::now();
    let curve = g.curve(&s).expect("curve");
    eprintln!(
        "{} {torque} N·m: {} points in {:.2} s, folds at {:?} Hz, stability changes {:?}",
        kind.name(),
        curve.points.len(),
        t.elapsed().as_secs_f64(),
        curve.folds.iter().map(|f| (f.response.mesh_hz * 10.0).round() / 10.0).collect::<Vec<_>>(),
        curve.stability_changes.iter().map(|c| (c.kind.name(), c.from_hz.round(), c.to_hz.round())).collect::<Vec<_>>()
    );
    let mut worst = (0.0f64, 0.0f64);
    for dir in ["up", "down"] {
        let mut f = hz.clone();
        if dir == "down" {
            f.reverse();
        }
        let cfg = SweepConfig {
            sim: SimConfig { kind, torque, speed: 100.0, sample_rate: 1000.0, control },
            mesh_hz: f,
            settle_cycles: 300.0,
            record_cycles: 20.0,
            samples_per_cycle: 512.0,
            lte_harmonics: None,
            stiffness: None,
        };
        let pts = sweep(&pair, &cfg, |_| {}).expect("sweep");
        for p in &pts {
            let sols = g.solutions_at(&s, &curve, p.mesh_hz).expect("hb at frequency");
            let best = sols
                .iter()
                .filter(|x| x.point.stable)
                .min_by(|a, b| {
                    (a.point.response.force_rms - p.force_rms)
                        .abs()
                        .total_cmp(&(b.point.response.force_rms - p.force_rms).abs())
                })
                .expect("a stable HB solution");
            let r = &best.point.response;
            let ef = (r.force_rms - p.force_rms).abs() / p.force_rms;
            let ed = (r.dte_rms - p.dte_rms).abs() / p.dte_rms;
            let full =
                g.full_residual(&CurveSettings { samples: best.samples, ..s }, &best.z, p.mesh_hz).expect("full");
            assert!(full < 1e-9, "{} Hz: full 9-coordinate balance {full:e}", p.mesh_hz);
            eprintln!(
                "  {dir:>4} {:6.0} Hz: force RMS sweep {:8.2} HB {:8.2} ({:+.3} %), DTE RMS ({:+.3} %), sep {:.3}/{:.3}, {} HB solutions",
                p.mesh_hz,
                p.force_rms,
                r.force_rms,
                100.0 * (r.force_rms - p.force_rms) / p.force_rms,
                100.0 * (r.dte_rms - p.dte_rms) / p.dte_rms,
                p.separated_fraction,
                r.separated_fraction,
                sols.len()
            );
            worst = (worst.0.max(ef), worst.1.max(ed));
        }
    }
    eprintln!(
        "{} {torque} N·m: worst force RMS error {:.3} %, DTE RMS {:.3} %",
        kind.name(),
        100.0 * worst.0,
        100.0 * worst.1
    );
    worst
}

#[test]
fn gear_against_sweep() {
    for torque in [113.0, 509.0] {
        let worst = against_sweep(ModelKind::Nlti, torque);
        assert!(worst.0 < 0.01 && worst.1 < 0.01, "{torque} N·m: {worst:?}");
    }
}

/// The same for the time-varying model (mesh vectors, km and LTE from the tables):
/// within 1 % of its own time integration.
#[test]
fn nltv_against_sweep() {
    for torque in [113.0, 509.0] {
        let worst = against_sweep(ModelKind::Nltv, torque);
        assert!(worst.0 < 0.01 && worst.1 < 0.01, "nltv {torque} N·m: {worst:?}");
    }
}

/// The folds at 113 N·m against the jumps of the stepped sweep of the same model (10 Hz
/// steps, up and down, 1200–1500 Hz): each fold within its jump's step, ± one step.
/// Returns the curve's system, settings, curve and the (lower, upper) fold.
fn folds_against_jumps(kind: ModelKind) -> (GearHbm, CurveSettings, Curve, f64, f64) {
    let (pair, control) = pair();
    let s = CurveSettings { from_hz: 1200.0, to_hz: 1500.0, ..Default::default() };
    let g = GearHbm::new(&pair, kind, 113.0).expect("hbm");
    let curve = g.curve(&s).expect("curve");
    let folds: Vec<f64> = curve.folds.iter().map(|f| f.response.mesh_hz).collect();
    let step = 10.0;
    let run = |f: Vec<f64>| {
        let cfg = SweepConfig {
            sim: SimConfig { kind, torque: 113.0, speed: 100.0, sample_rate: 1000.0, control },
            mesh_hz: f,
            settle_cycles: 150.0,
            record_cycles: 20.0,
            samples_per_cycle: 64.0,
            lte_harmonics: None,
            stiffness: None,
        };
        sweep(&pair, &cfg, |_| {}).expect("sweep")
    };
    let up = run(frequencies(1200.0, 1500.0, step));
    let down = run(frequencies(1500.0, 1200.0, step));
    let j = jumps(&up, &down, JUMP_TOLERANCE);
    eprintln!("{} 113 N·m: HB folds at {folds:.2?} Hz; sweep {j}", kind.name());
    let (ju, jd) = (j.up.expect("up jump"), j.down.expect("down jump"));
    assert_eq!(folds.len(), 2, "two folds: {folds:?}");
    let (lo, hi) = (folds[0].min(folds[1]), folds[0].max(folds[1]));
    // The up branch leaves the lower solution at the upper fold, the down branch the
    // upper solution at the lower fold: each between its last and first step, ± a step.
    let within = |fold: f64, a: f64, b: f64| fold >= a.min(b) - step && fold <= a.max(b) + step;
    assert!(within(hi, ju.from_hz, ju.to_hz), "upper fold {hi} vs up jump {ju}");
    assert!(within(lo, jd.from_hz, jd.to_hz), "lower fold {lo} vs down jump {jd}");
    (g, s, curve, lo, hi)
}

/// The folds at 113 N·m against the jumps, and an unstable solution between them leaves
/// when perturbed.
/// The RMS mesh force (N) of a time integration at constant speed (mesh frequency `hz`)
/// from state `y`, over 20 mesh cycles after 400 of settling, 64 samples a cycle.
fn settled_force_rms(pair: &GearPair, control: StepControl, kind: ModelKind, torque: f64, hz: f64, y: State) -> f64 {
    let speed = GearHbm::omega(hz) / 10.0;
    let mut sim =
        Simulator::new(pair.clone(), SimConfig { kind, torque, speed, sample_rate: 64.0 * hz, control }).expect("sim");
    sim.set_state(y);
    sim.advance(400.0 / hz, |_| {}).expect("settle");
    let (mut n, mut sum, mut sq) = (0.0, 0.0, 0.0);
    let t0 = sim.time();
    sim.advance(t0 + 20.0 / hz - 0.5 / (64.0 * hz), |p| {
        n += 1.0;
        sum += p.mesh_force;
        sq += p.mesh_force * p.mesh_force;
    })
    .expect("record");
    (sq / n - (sum / n).powi(2)).max(0.0).sqrt()
}

fn folds_and_unstable_branch(kind: ModelKind) {
    let (pair, control) = pair();
    let (g, s, curve, lo, hi) = folds_against_jumps(kind);
    // Between the folds: three solutions, the middle one unstable by a real multiplier > 1.
    let mid = 0.5 * (lo + hi);
    let sols = g.solutions_at(&s, &curve, mid).expect("solutions");
    let unstable: Vec<_> = sols.iter().filter(|x| !x.point.stable).collect();
    eprintln!(
        "{} at {mid:.1} Hz: {} solutions, force RMS {:?}, stable {:?}, max |μ| {:?}",
        kind.name(),
        sols.len(),
        sols.iter().map(|x| x.point.response.force_rms.round()).collect::<Vec<_>>(),
        sols.iter().map(|x| x.point.stable).collect::<Vec<_>>(),
        sols.iter().map(|x| (x.point.max_multiplier * 1000.0).round() / 1000.0).collect::<Vec<_>>()
    );
    assert_eq!(sols.len(), 3);
    assert_eq!(unstable.len(), 1);
    let u = unstable[0];
    // Perturb (0.1 % of each displacement's static scale), integrate 400 mesh cycles.
    for sign in [1.0, -1.0] {
        let mut y = u.state;
        y[7] += sign * 1e-3 * g.sys.z_scale;
        let rms = settled_force_rms(&pair, control, kind, 113.0, mid, y);
        let ur = u.point.response.force_rms;
        let nearest_stable = sols
            .iter()
            .filter(|x| x.point.stable)
            .map(|x| x.point.response.force_rms)
            .min_by(|a, b| (a - rms).abs().total_cmp(&(b - rms).abs()))
            .unwrap_or(f64::NAN);
        eprintln!(
            "  unstable solution (force RMS {ur:.1} N) perturbed by {sign:+}e-3·z: after 400 cycles {rms:.1} N (nearest stable {nearest_stable:.1} N)"
        );
        // Left it: nearer the stable solution than half their distance (in NLTV the
        // middle and upper solutions differ by < 1 % in RMS, so a fixed margin would not do).
        assert!(
            (rms - nearest_stable).abs() < 0.5 * (ur - nearest_stable).abs(),
            "left the unstable solution: {rms} N against unstable {ur} N, stable {nearest_stable} N"
        );
        assert!((rms - nearest_stable).abs() < 0.02 * nearest_stable, "settled on a stable one");
    }
}

#[test]
fn gear_folds_and_unstable_branch() {
    folds_and_unstable_branch(ModelKind::Nlti);
}

/// The same for NLTV: its folds against its own sweep's jumps, the middle solution
/// unstable by Floquet, and leaving when perturbed.
#[test]
fn nltv_folds_and_unstable_branch() {
    folds_and_unstable_branch(ModelKind::Nltv);
}

/// RMS mesh force and DTE against the number of harmonics at three frequencies, 113 N·m;
/// the default must be within 0.5 % of the largest H given.
fn convergence_in_harmonics(kind: ModelKind, hs: &[usize]) {
    let (pair, _) = pair();
    let g = GearHbm::new(&pair, kind, 113.0).expect("hbm");
    let top = hs[hs.len() - 1];
    let base = CurveSettings { from_hz: 900.0, to_hz: 1500.0, stability: false, ..Default::default() };
    let curve = g.curve(&base).expect("curve");
    // 1000 Hz (in contact throughout), 1330 Hz upper branch, 1450 Hz (separating).
    // (1340 Hz until issue 13's angles; there the 256-sample balance has no root on one
    // segment, which `solutions_at` now handles on a finer grid, but the study keeps
    // 1330 Hz so that every H is solved on the same 512-sample grid.)
    for (hz, pick_max) in [(1000.0, false), (1330.0, true), (1450.0, true)] {
        let sols = g.solutions_at(&base, &curve, hz).expect("solutions");
        let start = sols
            .iter()
            .max_by(|a, b| {
                let k = if pick_max { 1.0 } else { -1.0 };
                (k * a.point.response.force_rms).total_cmp(&(k * b.point.response.force_rms))
            })
            .expect("solution");
        let reference = g
            .resolve(&CurveSettings { harmonics: top, samples: 512, ..base }, &start.z, DEFAULT_HARMONICS, hz)
            .expect("reference H");
        let rf = reference.point.response;
        let mut line = format!("{} {hz} Hz (sep {:.3}):", kind.name(), rf.separated_fraction);
        for &h in hs {
            let sol = g
                .resolve(&CurveSettings { harmonics: h, samples: 512, ..base }, &start.z, DEFAULT_HARMONICS, hz)
                .expect("solve");
            let r = sol.point.response;
            let ef = (r.force_rms - rf.force_rms) / rf.force_rms;
            let ed = (r.dte_rms - rf.dte_rms) / rf.dte_rms;
            line += &format!(" H={h}: {:.2} N ({:+.3} %, DTE {:+.3} %);", r.force_rms, 100.0 * ef, 100.0 * ed);
            if h == DEFAULT_HARMONICS {
                assert!(ef.abs() < 5e-3 && ed.abs() < 5e-3, "{hz} Hz: default H off by {ef} / {ed}");
            }
        }
        eprintln!("{line}");
    }
}

#[test]
fn gear_convergence_in_harmonics() {
    convergence_in_harmonics(ModelKind::Nlti, &[5, 10, 15, 20, 25, 30, 40, 60, 80]);
}

/// NLTV against H = 40 (9·81 unknowns; the same 0.5 % bound for the default).
#[test]
fn nltv_convergence_in_harmonics() {
    convergence_in_harmonics(ModelKind::Nltv, &[5, 10, 15, 20, 30, 40]);
}

#[test]
fn linear_model_and_coast_torque_are_refused() {
    let (pair, _) = pair();
    assert!(GearHbm::new(&pair, ModelKind::Lti, 113.0).is_err());
    assert!(GearHbm::new(&pair, ModelKind::Nlti, -113.0).is_err());
    assert!(GearHbm::new(&pair, ModelKind::Nltv, -113.0).is_err());
    assert!(GearHbm::new(&pair, ModelKind::Nltv, f64::NAN).is_err());
}

/// Stability by two independent methods on NLvib's oscillator: Hill's method (the
/// quadratic eigenvalue problem of the linearised harmonic balance, the 2n exponents of
/// smallest |Im λ|, multipliers e^{λT}) against the monodromy of the time integration.
#[test]
fn nlvib_hill_against_monodromy() {
    use nalgebra::DMatrix;
    let osc = UnilateralChain::nlvib();
    let sys = osc.local_system();
    let (h, nn) = (21, 1024);
    let hb = Hb::new(&sys, h, nn).expect("hb");
    let mut solver = Solver::new(hb, NewtonSettings::default());
    let cs = nlvib_continuation();
    let b = continue_branch(&mut solver, &DVector::zeros(43), &cs).expect("continuation");
    let l = 2 * h + 1;
    let n = 2;
    let mut dh = DMatrix::<f64>::zeros(l, l);
    for k in 1..=h {
        dh[(2 * k - 1, 2 * k)] = k as f64;
        dh[(2 * k, 2 * k - 1)] = -(k as f64);
    }
    let control = StepControl { rtol: 1e-10, atol: 1e-12, h_max: 0.05, ..Default::default() };
    let (mut agree, mut total, mut worst, mut linear) = (0, 0, 0.0f64, 0);
    for p in b.points.iter().step_by(12) {
        let w = p.omega;
        let ch = solver.hb.forces(&p.z, w);
        let mut jl = vec![0.0; l * l];
        solver.hb.aft.add_product_matrix(&ch.dfdu, 1.0, &mut jl);
        let jl = DMatrix::from_row_slice(l, l, &jl);
        let d2 = &dh * &dh;
        let dim = n * l;
        let mut k0 = DMatrix::<f64>::zeros(dim, dim);
        let mut k1 = DMatrix::<f64>::zeros(dim, dim);
        for i in 0..n {
            for j in 0..n {
                for r in 0..l {
                    for c in 0..l {
                        let id = if i == j { 1.0 } else { 0.0 };
                        let (a, bb) = (sys.a[(i, j)], sys.b[(i, j)]);
                        let dr = if r == c { 1.0 } else { 0.0 };
                        k1[(i * l + r, j * l + c)] = 2.0 * w * dh[(r, c)] * id - bb * dr;
                        k0[(i * l + r, j * l + c)] = w * w * d2[(r, c)] * id
                            - w * bb * dh[(r, c)]
                            - a * dr
                            - sys.bf[(i, 0)] * sys.w[(0, j)] * jl[(r, c)];
                    }
                }
            }
        }
        let mut comp = DMatrix::<f64>::zeros(2 * dim, 2 * dim);
        comp.view_mut((0, dim), (dim, dim)).copy_from(&DMatrix::identity(dim, dim));
        comp.view_mut((dim, 0), (dim, dim)).copy_from(&(-&k0));
        comp.view_mut((dim, dim), (dim, dim)).copy_from(&(-&k1));
        // The 2n exponents of smallest |Im λ| (the plain selection; see the note below).
        let mut lam: Vec<_> = comp.complex_eigenvalues().iter().copied().collect();
        lam.sort_by(|x, y| x.im.abs().total_cmp(&y.im.abs()));
        let period = std::f64::consts::TAU / w;
        let hill_max = lam[..2 * n].iter().map(|x| (x * period).exp().norm()).fold(0.0, f64::max);
        // Monodromy from the HB state at t = 0.
        let rec = solver.hb.receptance(w).expect("rec");
        let q = solver.hb.coordinates(&p.z, &rec);
        let mut y = SVector::<f64, 4>::zeros();
        for i in 0..2 {
            y[i] = q[(i, 0)] + (1..=h).map(|k| q[(i, 2 * k - 1)]).sum::<f64>();
            y[2 + i] = w * (1..=h).map(|k| k as f64 * q[(i, 2 * k)]).sum::<f64>();
        }
        let sys_t = UnilateralChain { omega: w, ..osc };
        let f = floquet::multipliers(
            &sys_t,
            &Orbit { t0: 0.0, y0: y, period, control, scale: SVector::repeat(1.0), rel: 1e-6 },
        )
        .expect("monodromy");
        let mono_max = f.max_modulus();
        let e = (hill_max - mono_max).abs();
        eprintln!("  Ω = {w:.4}: max |μ| Hill {hill_max:.4}, monodromy {mono_max:.4} (difference {e:.1e})");
        let touches = ch.f.iter().any(|f| *f != 0.0);
        total += 1;
        if (hill_max > 1.0) == (mono_max > 1.0) {
            agree += 1;
        }
        if touches {
            worst = worst.max(e);
        } else {
            // Without contact the orbit is that of the linear chain: both methods must
            // give its multipliers.
            assert!(e < 1e-6, "Ω = {w}: Hill {hill_max} vs monodromy {mono_max} without contact");
            linear += 1;
        }
    }
    // Where the unilateral spring is engaged the plain smallest-|Im| selection of
    // Hill's method is known to be unreliable for non-smooth forces (it can pick
    // truncation artefacts); this records how far it is from the monodromy, which is
    // what the crate uses (and which the fold and perturbation tests confirm).
    eprintln!(
        "Hill vs monodromy: {linear} points without contact agree (< 1e-6); with contact the largest |μ| differs by up to \
         {worst:.2e}; stability verdicts agree at {agree} of {total} points"
    );
    assert!(linear >= 3);
}

/// The `hbm` subcommand: JSON with `sweep`'s field names plus `stable` and the folds;
/// bad arguments exit 2.
#[test]
fn hbm_command_line() {
    let exe = env!("CARGO_BIN_EXE_hypoid_dynamics");
    let out = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("hbm_cli");
    let _ = std::fs::remove_dir_all(&out);
    let run = |args: &[&str]| std::process::Command::new(exe).args(args).output().expect("run");
    let o = run(&[
        "hbm",
        "--torque",
        "113",
        "--from",
        "1250",
        "--to",
        "1450",
        "--json",
        "--out",
        out.to_str().unwrap_or("."),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let c = &doc["curves"][0];
    let pts = c["points"].as_array().expect("points");
    for key in ["mesh_hz", "force_rms", "force_pp", "dte_rms", "pinion_bearing_rms", "separated_fraction", "stable"] {
        assert!(pts[0].get(key).is_some(), "point field {key}");
    }
    assert!(pts.iter().any(|p| p["stable"] == false), "the unstable branch is in the output");
    assert_eq!(c["folds"].as_array().map(|f| f.len()), Some(2));
    for f in ["hbm.csv", "hbm.json", "hbm_mesh_force_rms.png", "hbm_dte_rms.svg"] {
        assert!(out.join(f).exists(), "{f}");
    }
    // Continuation in torque at one frequency: folds in torque in the JSON.
    let o = run(&[
        "hbm",
        "--continue-in",
        "torque",
        "--at-hz",
        "1330",
        "--torque",
        "509",
        "--torque-to",
        "60",
        "--no-stability",
        "--json",
        "--out",
        out.to_str().unwrap_or("."),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(doc["folds"].as_array().map(|f| f.len()), Some(2), "two folds in torque");
    assert!(doc["points"][0].get("torque_nm").is_some() && doc["points"][0].get("force_rms").is_some());
    assert!(out.join("hbm_torque.csv").exists());
    for bad in [
        vec!["hbm", "--torque", "113", "--from", "1450", "--to", "1250"],
        vec!["hbm", "--torque", "-113", "--from", "100", "--to", "200"],
        vec!["hbm", "--torque", "113", "--from", "100", "--to", "200", "--model", "lti"],
        vec!["hbm", "--torque", "113", "--continue-in", "torque", "--at-hz", "1330"],
        vec!["hbm", "--torque", "113,200", "--continue-in", "torque", "--at-hz", "1330", "--torque-to", "60"],
        vec!["hbm", "--torque", "113", "--continue-in", "speed", "--from", "100", "--to", "200"],
        vec!["hbm", "--torque", "113", "--from", "100", "--to", "200", "--harmonics", "0"],
        vec!["hbm", "--torque", "abc", "--from", "100", "--to", "200"],
        vec!["hbm", "--torque", "113", "--from", "100", "--to", "200", "--overlay", "/nonexistent.csv"],
    ] {
        let o = run(&bad);
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
}

/// Continuation in torque at a fixed mesh frequency inside the 113 N·m jump band
/// (1330 Hz): from 509 N·m (one solution) down to 60 N·m. Where the band covers
/// 1330 Hz the response is three-valued in torque, so the branch folds twice; at
/// 113 N·m the torque branch passes through each solution the frequency curve has at
/// 1330 Hz (the same balance reached along the other parameter).
#[test]
fn torque_continuation_folds() {
    let (pair, _) = pair();
    let hz = 1330.0;
    let s = CurveSettings { stability: false, ..Default::default() };
    let g = GearHbm::new(&pair, ModelKind::Nlti, 509.0).expect("hbm");
    let t = std::time::Instant::now();
    let tc = g.torque_curve(&s, hz, 60.0).expect("torque curve");
    let folds: Vec<f64> = tc.folds.iter().map(|f| f.torque_nm).collect();
    eprintln!(
        "{hz} Hz, 509 → 60 N·m: {} points in {:.2} s, folds in torque at {folds:.2?} N·m (force RMS {:?} N)",
        tc.points.len(),
        t.elapsed().as_secs_f64(),
        tc.folds.iter().map(|f| f.point.response.force_rms.round()).collect::<Vec<_>>()
    );
    assert_eq!(folds.len(), 2, "an S-curve in torque: {folds:?}");
    let last = tc.points.last().expect("points");
    assert!((last.torque_nm - 60.0).abs() < 1e-9, "reaches 60 N·m: {}", last.torque_nm);
    // Against the frequency curve at 113 N·m.
    let g113 = GearHbm::new(&pair, ModelKind::Nlti, 113.0).expect("hbm");
    let fc = g113.curve(&CurveSettings { from_hz: 1200.0, to_hz: 1500.0, ..s }).expect("curve");
    let at = g113.solutions_at(&s, &fc, hz).expect("solutions");
    // Each crossing of 113 N·m solved there (Newton in Z at that torque) from the
    // interpolation between the two branch points around it.
    let mut prob = TorqueProblem::new(&pair, ModelKind::Nlti, hz, 509.0, &s).expect("problem");
    let mut hb = Hb::new(&g113.sys, s.harmonics, s.samples).expect("hb");
    let mut crossings = vec![];
    for w in tc.branch.points.windows(2) {
        if (w[0].omega - 113.0) * (w[1].omega - 113.0) > 0.0 {
            continue;
        }
        let f = (113.0 - w[0].omega) / (w[1].omega - w[0].omega);
        let guess = &w[0].z + (&w[1].z - &w[0].z) * f;
        let (z, _) = prob.solve(&guess, 113.0).expect("solve at 113 N·m");
        crossings.push(g113.evaluate(&mut hb, &z, GearHbm::omega(hz)).expect("outputs").0.force_rms);
    }
    let mut from_freq: Vec<f64> = at.iter().map(|x| x.point.response.force_rms).collect();
    from_freq.sort_by(f64::total_cmp);
    eprintln!("  at 113 N·m: torque branch crosses at force RMS {crossings:.1?} N; frequency curve {from_freq:.1?} N");
    assert_eq!(crossings.len(), from_freq.len());
    for c in &crossings {
        let near = from_freq.iter().map(|f| (f - c).abs() / f).fold(f64::INFINITY, f64::min);
        assert!(near < 1e-6, "crossing {c} N against {from_freq:?}");
    }
}

/// The fold of the frequency curve at `torque` (1200–1450 Hz, NLTV) that ends the branch
/// of `kind`: the lower branch's (the fold of least separation) or the upper one's (most).
fn frequency_fold(pair: &GearPair, s: &CurveSettings, torque: f64, upper: bool) -> f64 {
    let g = GearHbm::new(pair, ModelKind::Nltv, torque).expect("hbm");
    // To 1500 Hz: above 150 N·m the upper branch's own fold is at 1450–1451 Hz, and a
    // curve ending at 1450 Hz solves its last point there, next to that fold, where
    // fixed-frequency Newton failed (150.92 N·m, before the end was retried from the
    // neighbours), and the curve would not reach the fold this test needs.
    let c = g.curve(&CurveSettings { from_hz: 1200.0, to_hz: 1500.0, ..*s }).expect("curve");
    let sep = |f: &&hypoid_hbm::gear::FoldPoint| f.response.separated_fraction;
    let f = if upper {
        c.folds.iter().max_by(|a, b| sep(a).total_cmp(&sep(b)))
    } else {
        c.folds.iter().min_by(|a, b| sep(a).total_cmp(&sep(b)))
    };
    f.expect("a fold near 1300 Hz").response.mesh_hz
}

/// NLTV in torque at 1300 Hz from 509 down to 60 N·m (issue 14): before the contact
/// layer of `TorqueProblem` the continuation stopped at 63.47 N·m, at the lower branch's
/// fold. Now: it reaches 60 N·m; every point solves its balance; the branch passes
/// 113 N·m at the solutions the frequency curve has at 1300 Hz (the layer changes the
/// balance near contact switches, so to 1 %, not to round-off as for NLTI), the
/// lowest torque it turns at (the lower branch's fold) lies within 0.5 N·m of where the
/// frequency curves' lower-branch fold passes 1300 Hz, and the highest torque it reaches
/// (the upper branch's fold) within 1.5 N·m of where theirs does; and it turns exactly
/// twice.
#[test]
fn nltv_torque_continuation() {
    let (pair, _) = pair();
    let hz = 1300.0;
    let w = GearHbm::omega(hz);
    let s = CurveSettings { stability: false, ..Default::default() };
    let g = GearHbm::new(&pair, ModelKind::Nltv, 509.0).expect("hbm");
    let t = std::time::Instant::now();
    let tc = g.torque_curve(&s, hz, 60.0).expect("torque curve");
    let folds: Vec<f64> = tc.folds.iter().map(|f| f.torque_nm).collect();
    let tmax = tc.points.iter().map(|p| p.torque_nm).fold(f64::NEG_INFINITY, f64::max);
    let tmin_turn = folds.iter().copied().fold(f64::INFINITY, f64::min);
    eprintln!(
        "NLTV {hz} Hz, 509 → 60 N·m: {} points in {:.1} s, turns in torque at {folds:.2?} N·m; highest torque after the start {tmax:.2} N·m",
        tc.points.len(),
        t.elapsed().as_secs_f64()
    );
    let last = tc.points.last().expect("points");
    assert!((last.torque_nm - 60.0).abs() < 1e-9, "reaches 60 N·m: {}", last.torque_nm);
    // Exactly the two folds of the S (before the contact layer was two sample intervals
    // wide in time the branch zigzagged near the upper one: twelve turns, 145.2–149.1 N·m).
    assert_eq!(folds.len(), 2, "folds in torque {folds:?}");
    let mut prob = TorqueProblem::new(&pair, ModelKind::Nltv, hz, 509.0, &s).expect("problem");
    let worst = tc
        .branch
        .points
        .iter()
        .map(|p| prob.eval(&p.z, p.omega, false).expect("residual").residual.amax() / prob.z_scale())
        .fold(0.0f64, f64::max);
    assert!(worst <= prob.tol(), "largest residual {worst:e} (relative)");
    // The lower branch's fold: between the frequency curves' at ±0.5 N·m.
    let (lo, hi) =
        (frequency_fold(&pair, &s, tmin_turn - 0.5, false), frequency_fold(&pair, &s, tmin_turn + 0.5, false));
    eprintln!("  lower fold {tmin_turn:.2} N·m: frequency curves' lower-branch fold {lo:.2} Hz at −0.5 N·m, {hi:.2} Hz at +0.5 N·m");
    assert!(lo < hz && hz < hi, "lower fold at {tmin_turn} N·m: {lo} / {hi} Hz");
    // The upper branch's fold: the highest torque after the start's descent.
    let top =
        tc.points.iter().skip_while(|p| p.torque_nm > 120.0).map(|p| p.torque_nm).fold(f64::NEG_INFINITY, f64::max);
    // Between the frequency curves at ∓1.5 N·m: the upper branch's fold (where it ends,
    // going down in frequency) below 1300 Hz at the lower torque, above it at the
    // higher. Wider than the lower fold's ∓0.5 N·m because the layer that carries
    // the torque branch through this fold moves it (the frequency curves have none):
    // the frequency curves' folds at 147.42 and 151.13 N·m, 1297.04 and 1304.46 Hz,
    // put the layer-free fold at about 148.9 N·m by linear interpolation, the torque
    // branch at 149.42 N·m. (Before `GearHbm::curve` retried on finer grids, the
    // 151.13 N·m curve stopped at 1325.7 Hz and this check was one-sided.)
    let (lo, hi) = (frequency_fold(&pair, &s, top - 1.5, true), frequency_fold(&pair, &s, top + 1.5, true));
    eprintln!(
        "  upper fold {top:.2} N·m: frequency curves' upper-branch fold {lo:.2} Hz at −1.5 N·m, {hi:.2} Hz at +1.5 N·m"
    );
    assert!(lo < hz && hz < hi, "upper fold at {top} N·m: {lo} / {hi} Hz");
    // At 113 N·m against the frequency curve.
    let g113 = GearHbm::new(&pair, ModelKind::Nltv, 113.0).expect("hbm");
    let fc = g113.curve(&CurveSettings { from_hz: 1200.0, to_hz: 1450.0, ..s }).expect("curve");
    let mut from_freq: Vec<f64> =
        g113.solutions_at(&s, &fc, hz).expect("solutions").iter().map(|x| x.point.response.force_rms).collect();
    from_freq.sort_by(f64::total_cmp);
    // Each crossing solved at 113 N·m (Newton in Z, the balance of the continuation)
    // from the interpolation between the two branch points around it.
    let mut crossings = vec![];
    for p in tc.branch.points.windows(2) {
        let (a, b) = (&p[0], &p[1]);
        if (a.omega - 113.0) * (b.omega - 113.0) > 0.0 {
            continue;
        }
        let f = (113.0 - a.omega) / (b.omega - a.omega);
        let (z, _) = prob.solve(&(&a.z + (&b.z - &a.z) * f), 113.0).expect("solve at 113 N·m");
        let g = prob.at(113.0).expect("system");
        let mut hb = Hb::new(&g.sys, s.harmonics, s.samples).expect("hb");
        crossings.push(g.evaluate(&mut hb, &z, w).expect("outputs").0.force_rms);
    }
    eprintln!("  at 113 N·m: torque branch crosses at force RMS {crossings:.1?} N; frequency curve {from_freq:.1?} N");
    assert!(crossings.len() >= from_freq.len(), "{crossings:?} against {from_freq:?}");
    for f in &from_freq {
        let near = crossings.iter().map(|c| (f - c).abs() / f).fold(f64::INFINITY, f64::min);
        assert!(near < 1e-2, "frequency-curve solution {f} N against crossings {crossings:?}");
    }
}

/// A frequency curve whose continuation stops on the default grid is recomputed on a
/// finer one (`GearHbm::curve`): NLTV at 151.13 N·m, where the 256-sample branch has a gap
/// near its lower fold (it stopped at 1325.7 Hz). The curve must name the grid that
/// failed and the one it was solved on, every point must solve the full 9-coordinate
/// balance on that grid, it must have both folds of the jump band and the two stability
/// changes at them, and both stable solutions at 1400 Hz must be what a time
/// integration from them keeps (force RMS within 1 % after 400 mesh cycles).
#[test]
fn nltv_curve_retried_on_a_finer_grid() {
    let (pair, control) = pair();
    let torque = 151.13;
    let g = GearHbm::new(&pair, ModelKind::Nltv, torque).expect("hbm");
    // The CLI's whole band (over 1250–1500 Hz alone the 256-sample branch passes, with a
    // zigzag of three turns at 1305–1307 Hz).
    let s = CurveSettings { from_hz: 100.0, to_hz: 2000.0, ..CurveSettings::default() };
    let t = std::time::Instant::now();
    let c = g.curve(&s).expect("curve");
    let folds: Vec<f64> = c.folds.iter().map(|f| f.response.mesh_hz).collect();
    eprintln!(
        "NLTV {torque} N·m, 100–2000 Hz: {} points on {} samples in {:.1} s (failed: {:?}), folds {folds:.2?} Hz, stability changes {:?}",
        c.points.len(),
        c.samples,
        t.elapsed().as_secs_f64(),
        c.failed_grids.iter().map(|f| f.0).collect::<Vec<_>>(),
        c.stability_changes.iter().map(|x| (x.kind.name(), x.from_hz, x.to_hz)).collect::<Vec<_>>()
    );
    assert_eq!(c.failed_grids.first().map(|f| f.0), Some(256), "the default grid failed first");
    assert!(c.samples > 256, "solved on a finer grid: {}", c.samples);
    let fine = CurveSettings { samples: c.samples, ..s };
    let worst = c
        .branch
        .points
        .iter()
        .map(|p| g.full_residual(&fine, &p.z, p.omega / std::f64::consts::TAU).expect("full"))
        .fold(0.0f64, f64::max);
    assert!(worst < 1e-9, "full 9-coordinate balance {worst:e}");
    assert_eq!(folds.len(), 2, "folds {folds:?}");
    assert!(folds.iter().any(|f| (1440.0..1460.0).contains(f)) && folds.iter().any(|f| (1295.0..1315.0).contains(f)));
    assert_eq!(c.stability_changes.len(), 2, "{:?}", c.stability_changes);
    let hz = 1400.0;
    let sols = g.solutions_at(&s, &c, hz).expect("solutions");
    let stable: Vec<_> = sols.iter().filter(|x| x.point.stable).collect();
    assert_eq!((sols.len(), stable.len()), (3, 2), "three solutions at {hz} Hz, two stable");
    for x in stable {
        let rms = settled_force_rms(&pair, control, ModelKind::Nltv, torque, hz, x.state);
        let hb = x.point.response.force_rms;
        eprintln!(
            "  {hz} Hz: HB force RMS {hb:.1} N ({} samples), time integration after 400 cycles {rms:.1} N",
            x.samples
        );
        assert!((rms - hb).abs() < 0.01 * hb, "HB {hb} N against time integration {rms} N");
    }
}

/// The state at t = 0 of a 2-DOF solution of the oscillator from its coordinates' Fourier
/// coefficients (H harmonics of the base frequency `wb`): q = Σ c_k, q̇ = wb·Σ k·s_k.
fn chain_state(q: &nalgebra::DMatrix<f64>, wb: f64) -> SVector<f64, 4> {
    let h = (q.ncols() - 1) / 2;
    let mut y = SVector::<f64, 4>::zeros();
    for i in 0..2 {
        y[i] = q[(i, 0)] + (1..=h).map(|k| q[(i, 2 * k - 1)]).sum::<f64>();
        y[2 + i] = wb * (1..=h).map(|k| k as f64 * q[(i, 2 * k)]).sum::<f64>();
    }
    y
}

/// Branch switching at NLvib's period doubling (issue 14): the period-one branch of
/// `nlvib_two_dof_unilateral_spring`, its period doublings from the monodromy; at the
/// first one (near the amplitude peak) the period-2 balance (42 harmonics of Ω/2, 2048
/// samples over 2T: the same resolution) is entered along the null vector of its odd
/// block and continued until the sub-harmonic part returns to zero, which must happen
/// inside the other period doubling's bracket. NLvib's example reports a period doubling
/// on this branch (Krack & Gross 2019, the example's header), not where its period-2
/// branch goes; the expectation is the usual one for a pair of period doublings on one
/// branch, a period-2 "bubble" between them. Then: the doubling mode against the
/// monodromy's eigenvector of μ ≈ −1; a stable period-2 solution against a time
/// integration from its state (stays period-2; amplitudes to the truncation level);
/// the period-one solution at that Ω unstable with a multiplier < −1.
#[test]
#[ignore = "unfinished (issue 14): the period-2 branch turns back at a kink, see the README's \"Not done\"; run with --ignored"]
fn nlvib_period_doubling_branch() {
    use hypoid_hbm::subharmonic::{self, embed, follow_period_doubling};
    let osc = UnilateralChain::nlvib();
    let sys = osc.local_system();
    let (h, nn) = (21, 1024);
    let mut solver = Solver::new(Hb::new(&sys, h, nn).expect("hb"), NewtonSettings::default());
    let cs = nlvib_continuation();
    let b = continue_branch(&mut solver, &DVector::zeros(2 * h + 1), &cs).expect("continuation");
    let control = StepControl { rtol: 1e-10, atol: 1e-12, h_max: 0.05, ..Default::default() };
    let orbit = |w: f64, y: SVector<f64, 4>, periods: f64| Orbit {
        t0: 0.0,
        y0: y,
        period: periods * std::f64::consts::TAU / w,
        control,
        scale: SVector::repeat(1.0),
        rel: 1e-6,
    };
    let mut fl = vec![];
    for p in &b.points {
        let rec = solver.hb.receptance(p.omega).expect("rec");
        let y = chain_state(&solver.hb.coordinates(&p.z, &rec), p.omega);
        let sys_t = UnilateralChain { omega: p.omega, ..osc };
        fl.push(floquet::multipliers(&sys_t, &orbit(p.omega, y, 1.0)).expect("monodromy"));
    }
    let pd: Vec<usize> =
        (1..fl.len()).filter(|&i| floquet::crossing(&fl[i - 1], &fl[i]) == Some(Bifurcation::PeriodDoubling)).collect();
    let om = |i: usize| b.points[i].omega;
    eprintln!(
        "period doublings (monodromy) between Ω = {:?}",
        pd.iter().map(|&i| format!("{:.5}–{:.5}", om(i - 1), om(i))).collect::<Vec<_>>()
    );
    // The two around the amplitude peak (the branch runs from Ω = 0.8 down); a third one
    // lies in the Neimark–Sacker region near 0.58, where the branch is already unstable.
    assert!(pd.len() >= 2, "two period doublings on the branch");
    let mut bad: Vec<String> = vec![];
    // The HB's own test: the sign of det J_oo of the period-2 balance at the embedded
    // period-one solutions changes inside each bracket.
    let mut s2 = Solver::new(Hb::with_period_multiple(&sys, 2 * h, 2 * nn, 2).expect("hb2"), NewtonSettings::default());
    let mut modes = vec![];
    for p in &b.points {
        modes.push(subharmonic::doubling_mode(&mut s2, &embed(&p.z, 1, h, 2), p.omega).expect("mode"));
    }
    let hb_pd: Vec<usize> = (1..modes.len()).filter(|&i| modes[i].det_sign != modes[i - 1].det_sign).collect();
    eprintln!(
        "  det J_oo changes sign between Ω = {:?}",
        hb_pd.iter().map(|&i| format!("{:.5}–{:.5}", om(i - 1), om(i))).collect::<Vec<_>>()
    );
    // Reported, not required: det J_oo changes sign at every real eigenvalue of the odd
    // block through zero, and with the stiff unilateral spring the truncated block has
    // many spurious ones (the unreliability of Hill's method for non-smooth forces,
    // `nlvib_hill_against_monodromy`); the monodromy decides where the doublings are.
    for &i in &pd[..2] {
        eprintln!(
            "  monodromy bracket ending at Ω = {:.5}: det J_oo changes sign there too: {}",
            om(i),
            hb_pd.contains(&i)
        );
    }
    // The doubling mode against the monodromy's eigenvector of its real multiplier
    // nearest −1 (at the bracket point nearer the doubling, by the mode's σ_min). The
    // switch is made at the lower doubling (0.739): the upper one lies 5e-5 from the fold
    // at 0.7556, where the even block is singular too and a step of the sub-harmonic
    // part moves the even part by far more than the step (tried: the corrector halves
    // its step to nothing and the branch does not develop).
    let (a, c) = (pd[1] - 1, pd[1]);
    let at = if modes[a].sigma_min < modes[c].sigma_min { a } else { c };
    let p = &b.points[at];
    let z2 = embed(&p.z, 1, h, 2);
    assert!(solver.hb.forces(&p.z, p.omega).f.iter().any(|f| *f != 0.0), "in contact at the doubling");
    // The period-2 Jacobian there is block-diagonal in the parity of the harmonics (the
    // subharmonic module doc), with the spring engaged.
    let jac = s2.eval(&z2, p.omega, true).expect("jac").jacobian.expect("jacobian");
    let mut coupling = 0.0f64;
    for r in 0..z2.len() {
        for c in 0..z2.len() {
            if subharmonic::is_subharmonic(r, 2) != subharmonic::is_subharmonic(c, 2) {
                coupling = coupling.max(jac[(r, c)].abs());
            }
        }
    }
    if coupling >= 1e-12 {
        bad.push(format!("odd–even coupling {coupling:e}"));
    }
    let rec2 = s2.hb.receptance(p.omega).expect("rec");
    let eps = 1e-6;
    let dq = (s2.hb.coordinates(&(&z2 + &modes[at].direction * eps), &rec2) - s2.hb.coordinates(&z2, &rec2)) / eps;
    let dy = chain_state(&dq, p.omega / 2.0);
    let rec = solver.hb.receptance(p.omega).expect("rec");
    let y1 = chain_state(&solver.hb.coordinates(&p.z, &rec), p.omega);
    let sys_t = UnilateralChain { omega: p.omega, ..osc };
    let mono = floquet::monodromy(&sys_t, &orbit(p.omega, y1, 1.0)).expect("monodromy");
    let mu = fl[at]
        .multipliers
        .iter()
        .filter(|m| m.im.abs() < 1e-9)
        .min_by(|x, y| (x.re + 1.0).abs().total_cmp(&(y.re + 1.0).abs()))
        .expect("a real multiplier")
        .re;
    let md = nalgebra::DMatrix::from_fn(4, 4, |i, j| mono[(i, j)] - if i == j { mu } else { 0.0 });
    let svd = md.svd(false, true);
    let vt = svd.v_t.expect("v");
    let imin = (0..4).min_by(|&x, &y| svd.singular_values[x].total_cmp(&svd.singular_values[y])).expect("min");
    let ev = DVector::from_fn(4, |i, _| vt[(imin, i)]);
    let dyv = DVector::from_fn(4, |i, _| dy[i]);
    let cos = ev.dot(&dyv).abs() / (ev.norm() * dyv.norm());
    eprintln!(
        "  switch at Ω = {:.5} (σ_min/σ_max of J_oo {:.2e}); monodromy multiplier {mu:.4}; |cos| between the \
         doubling mode's state and its eigenvector {cos:.6}",
        p.omega, modes[at].sigma_min
    );
    if cos <= 0.98 {
        bad.push(format!("the doubling mode is not the Floquet eigensolution of μ ≈ −1: |cos| {cos}"));
    }
    // Switch and follow.
    let t = std::time::Instant::now();
    let sb = follow_period_doubling(&mut s2, &p.z, p.omega, 0.01, &cs).expect("period-2 branch");
    let rejoin = sb.rejoin_omega.unwrap_or(f64::NAN);
    let (lo, hi) = (om(pd[0] - 1).min(om(pd[0])), om(pd[0] - 1).max(om(pd[0])));
    let peak = sb.sub_amplitude.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "  period-2 branch: {} points in {:.2} s, from Ω = {:.5}, rejoins at Ω = {rejoin:.5} (bracket {lo:.5}–{hi:.5}); \
         largest sub-harmonic part {peak:.4}; {} folds",
        sb.branch.points.len(),
        t.elapsed().as_secs_f64(),
        sb.from_omega,
        sb.branch.folds.len()
    );
    if !(rejoin >= lo && rejoin <= hi) {
        bad.push(format!("rejoins at {rejoin}, outside the other period doubling's bracket {lo}–{hi}"));
    }
    if peak <= 0.05 {
        bad.push(format!("no sub-harmonic part to speak of: {peak}"));
    }
    let mut worst_full = 0.0f64;
    for q in &sb.branch.points {
        let rec = s2.hb.receptance(q.omega).expect("rec");
        let c = s2.hb.coordinates(&q.z, &rec);
        worst_full = worst_full.max(s2.hb.full_residual(&c, q.omega));
    }
    eprintln!("  full 2-DOF balance over 2T: worst relative residual {worst_full:.1e}");
    if worst_full >= 1e-8 {
        bad.push(format!("the full balance over 2T has residual {worst_full:e}"));
    }
    // Stability of the period-2 solutions (monodromy over 2T); the stable one of largest
    // sub-harmonic part.
    let mut best: Option<(usize, SVector<f64, 4>, f64)> = None;
    let mut stable_count = 0;
    for (i, q) in sb.branch.points.iter().enumerate().skip(1) {
        let rec = s2.hb.receptance(q.omega).expect("rec");
        let y = chain_state(&s2.hb.coordinates(&q.z, &rec), q.omega / 2.0);
        let sys_t = UnilateralChain { omega: q.omega, ..osc };
        let f = floquet::multipliers(&sys_t, &orbit(q.omega, y, 2.0)).expect("monodromy");
        if f.stable() {
            stable_count += 1;
            if best.is_none_or(|(j, _, _)| sb.sub_amplitude[i] > sb.sub_amplitude[j]) {
                best = Some((i, y, f.max_modulus()));
            }
        }
    }
    let (ib, y2, mm) = best.expect("a stable period-2 solution");
    let q = &sb.branch.points[ib];
    let w = q.omega;
    eprintln!(
        "  {stable_count} of {} period-2 points stable; at Ω = {w:.5} max |μ| (over 2T) {mm:.4}, sub-harmonic part {:.4}",
        sb.branch.points.len() - 1,
        sb.sub_amplitude[ib]
    );
    // The period-one solution at that Ω, on the branch between the two doublings.
    let (i0, i1) = (pd[0], pd[1]);
    let seg = (i0..i1).find(|&i| (om(i) - w) * (om(i + 1) - w) <= 0.0).expect("the period-one branch crosses Ω");
    let f = (w - om(seg)) / (om(seg + 1) - om(seg));
    let guess = &b.points[seg].z + (&b.points[seg + 1].z - &b.points[seg].z) * f;
    let (z1, _) = solver.solve(&guess, w).expect("period one at Ω");
    if (&z1 - &guess).amax() >= 0.05 {
        bad.push("Newton left the period-one segment".into());
    }
    let rec = solver.hb.receptance(w).expect("rec");
    let y1 = chain_state(&solver.hb.coordinates(&z1, &rec), w);
    let sys_t = UnilateralChain { omega: w, ..osc };
    let f1 = floquet::multipliers(&sys_t, &orbit(w, y1, 1.0)).expect("monodromy");
    let most_negative = f1.multipliers.iter().filter(|m| m.im.abs() < 1e-9).map(|m| m.re).fold(f64::INFINITY, f64::min);
    eprintln!("  period one at Ω = {w:.5}: multipliers {:.4?}", f1.multipliers);
    if most_negative >= -1.0 {
        bad.push(format!("the period-one solution has no multiplier < −1: {most_negative}"));
    }
    // Time integration from the period-2 state: 300 periods of 2T, then 10 more sampled.
    let period = std::f64::consts::TAU / w;
    let mut it = Integrator::new(0.0, y2, sys_t.classify(0.0, &y2), control);
    it.advance(&sys_t, 600.0 * period, |_, _, _, _| {}).expect("integration");
    let n = 4000;
    let t0 = it.t;
    let mut xs = vec![];
    for k in 1..=n {
        let t = t0 + 20.0 * period * k as f64 / n as f64;
        it.advance(&sys_t, t, |_, _, _, _| {}).expect("integration");
        xs.push((t, it.y));
    }
    // Period 2 (x(t + 2T) = x(t)), not period one (x(t + T) ≠ x(t)): per 200 samples a period.
    let spt = n / 20;
    let (mut d1, mut d2) = (0.0f64, 0.0f64);
    for i in 0..n - 2 * spt {
        d1 = d1.max((xs[i + spt].1 - xs[i].1).amax());
        d2 = d2.max((xs[i + 2 * spt].1 - xs[i].1).amax());
    }
    let rec = s2.hb.receptance(w).expect("rec");
    let c2 = s2.hb.coordinates(&q.z, &rec);
    let amp_hb = |k: usize| c2[(1, 2 * k - 1)].hypot(c2[(1, 2 * k)]);
    let amp_t = |k: usize| {
        let wk = w * k as f64 / 2.0;
        let (c, s) =
            xs.iter().fold((0.0, 0.0), |(c, s), (t, y)| (c + y[1] * (wk * t).cos(), s + y[1] * (wk * t).sin()));
        2.0 * c.hypot(s) / n as f64
    };
    let (e_half, e_one) = ((amp_t(1) - amp_hb(1)).abs() / amp_hb(1), (amp_t(2) - amp_hb(2)).abs() / amp_hb(2));
    eprintln!(
        "  time integration from it, after 300·2T: max |x(t+T) − x(t)| {d1:.3e}, max |x(t+2T) − x(t)| {d2:.3e}; q2 at Ω/2 \
         HB {:.6} / time {:.6} (error {e_half:.2e}), at Ω HB {:.6} / time {:.6} (error {e_one:.2e})",
        amp_hb(1),
        amp_t(1),
        amp_hb(2),
        amp_t(2)
    );
    if d2 >= 1e-3 * d1 {
        bad.push(format!("does not stay period-2: {d2:e} against {d1:e}"));
    }
    if d1 <= 1e-2 {
        bad.push(format!("period one in time: {d1:e}"));
    }
    if !(e_half < 5e-3 && e_one < 2e-3) {
        bad.push(format!("HB against time integration: {e_half:e}, {e_one:e}"));
    }
    assert!(bad.is_empty(), "{bad:#?}");
}
