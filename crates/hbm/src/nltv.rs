//! The NLTV hypoid pair (§4.3 of Cheng & Lim 2003: eqs. (8a)–(8d) with the mesh
//! vectors h(φ), the friction vectors, km(φ) and eL(φ) from the mesh tables, and the
//! backlash law (9)–(10)) as a [`LocalSystem`] for harmonic balance at constant speed.
//!
//! Why not the NLTI condensation ([`super::gear`]): there the deflections are fixed
//! linear forms s = W·q of the 9 coordinates, so the balance condenses exactly onto the
//! two flank deflections. Here W, the force directions and the a2 row of the inertia
//! coupling (ä2 = λ1(φ)θ̈1 − λ2(φ)θ̈2) all vary with the mesh phase φ, and the rate ṡ
//! picks up Ω·(dn/dφ)·x terms, so the time-varying part couples all 9 coordinates and
//! no smaller set of channels carries it. The balance is therefore kept on all 9
//! coordinates (W = Bf = I): a time-invariant reference part (the cycle-mean engaged
//! system, A0, B0, g0: it keeps S_k regular) is balanced per harmonic, and everything
//! else,
//!   φ(τ, q, q̇) = (A(τ) − A0)·q + (B(τ) − B0)·q̇ + g(τ) − g0 + b_d(τ)·Fd + b_c(τ)·Fc,
//! the time-varying mesh (stiffness km(τ), mesh vectors and lever arms, LTE through the
//! touch positions) together with the backlash law, is evaluated sample by sample in
//! the time domain and brought back by AFT, with its exact Jacobian ∂φ/∂q, ∂φ/∂q̇. The
//! response is periodic in the mesh period because every coefficient is (the tables are
//! periodic in φ and φ = Ω·t at constant speed).
//!
//! As for NLTI the coefficients are not re-derived: at each sample phase they are read
//! from the time integration's own right-hand side [`GearPairOde::rhs`] and
//! [`GearPairOde::outputs`] (affine in the state within each contact state at a fixed
//! instant) and checked against it; the only use of the structure is that Ω enters the
//! deflection rates alone (ṡ = W(τ)·q̇ + Ω·(W′(τ)·q + r′(τ)), the δ̇d of §4.3 with its
//! dn/dφ term and ėL = Ω·deL/dφ), which the reading verifies by the rates of unit velocity
//! states. The contact state is the law's own `classify`, so harmonic balance and time
//! integration share one force function.

use std::sync::{Arc, Mutex};

use nalgebra::{Complex, DMatrix, DVector, SMatrix, SVector};

use super::system::{At, HbError, LocalSystem, NonlinearLaw};
use hypoid_model::backlash::{Contact, Deflection, MeshLaw};
use hypoid_model::dynamics::{GearPair, GearPairOde, ModelKind, PhaseSegment, State};
use hypoid_model::integrator::HybridOde;

type V9 = SVector<f64, 9>;
type M9 = SMatrix<f64, 9, 9>;

/// Pinion speed of the reference right-hand side, rad/s: any positive value (the rates
/// are read per unit mesh frequency).
const REFERENCE_SPEED: f64 = 500.0;

/// Samples of the table built (and checked) at construction: the default AFT grid.
const CHECKED_SAMPLES: usize = super::aft::DEFAULT_SAMPLES;

/// The right-hand side at one mesh phase, per contact state (SI):
/// separated q̈ = a·q + b·q̇ + g; the drive (back) flank adds b_d·Fd (b_c·Fc) with
/// Fd = km·s + cm·ṡ, Fc = kc·s_b + cm·ṡ_b (eq. (9) as in [`MeshLaw`]);
/// s = wd·q + s0, ṡ = wd·q̇ + Ω·(wdr·q + sd0), and likewise s_b with wc, wcr, sb0, sbd0.
#[derive(Debug, Clone)]
struct PhaseCoefficients {
    a: M9,
    b: M9,
    g: V9,
    bd: V9,
    bc: V9,
    wd: V9,
    wdr: V9,
    s0: f64,
    sd0: f64,
    wc: V9,
    wcr: V9,
    sb0: f64,
    sbd0: f64,
    km: f64,
    kc: f64,
}

fn unit(i: usize) -> State {
    let mut y = State::zeros();
    y[i] = 1.0;
    y
}

fn lower(y: &State) -> V9 {
    V9::from_fn(|i, _| y[9 + i])
}

fn check(what: &str, tau: f64, a: f64, b: f64, scale: f64) -> Result<(), HbError> {
    if (a - b).abs() > 1e-9 * scale.max(f64::MIN_POSITIVE) {
        return Err(HbError::Setup(format!(
            "nltv at mesh phase {tau:.4} rad, {what}: {a:e} vs {b:e} — the model is not of the form harmonic balance \
             assumes here"
        )));
    }
    Ok(())
}

/// Reads [`PhaseCoefficients`] from a reference right-hand side.
struct Reader {
    ode: GearPairOde,
    /// Mesh frequency of the reference, rad/s (t = τ/wm).
    wm: f64,
}

impl Reader {
    /// The coefficients at mesh phase τ; with `checked`, every piece is verified against
    /// the right-hand side (an error names the first that is not of the assumed form).
    fn at(&self, tau: f64, checked: bool) -> Result<PhaseCoefficients, HbError> {
        let (ode, wm) = (&self.ode, self.wm);
        let t = tau / wm;
        let sep = |y: &State| ode.rhs(t, y, Contact::Separated);
        let r0 = sep(&State::zeros());
        let (mut a, mut b) = (M9::zeros(), M9::zeros());
        for i in 0..9 {
            let da = sep(&unit(i)) - r0;
            let db = sep(&unit(9 + i)) - r0;
            if checked {
                for r in 0..9 {
                    check("dq/dt", tau, da[r], 0.0, 1.0)?;
                    check("dq/dt", tau, db[r], if r == i { 1.0 } else { 0.0 }, 1.0)?;
                }
            }
            a.set_column(i, &lower(&da));
            b.set_column(i, &lower(&db));
        }
        let g = lower(&r0);
        // Deflections of both flanks (outputs in back-side mode measure both).
        let defl = |y: &State| ode.outputs(t, y, Contact::BackSide).0.d;
        let d0 = defl(&State::zeros());
        let (mut wd, mut wdr, mut wc, mut wcr) = (V9::zeros(), V9::zeros(), V9::zeros(), V9::zeros());
        for i in 0..9 {
            let dq = defl(&unit(i));
            let dv = defl(&unit(9 + i));
            wd[i] = dq.s - d0.s;
            wc[i] = dq.sb - d0.sb;
            wdr[i] = (dq.sd - d0.sd) / wm;
            wcr[i] = (dq.sbd - d0.sbd) / wm;
            if checked {
                check("∂ṡ/∂q̇ = ∂s/∂q", tau, dv.sd - d0.sd, wd[i], 1.0)?;
                check("∂ṡb/∂q̇ = ∂sb/∂q", tau, dv.sbd - d0.sbd, wc[i], 1.0)?;
                check("∂s/∂q̇", tau, dv.s - d0.s, 0.0, 1.0)?;
                check("∂sb/∂q̇", tau, dv.sb - d0.sb, 0.0, 1.0)?;
            }
        }
        let m = ode.instant(t);
        let c = ode.coast(t, &m);
        let law = MeshLaw { km: m.km, kc: c.kc, cm: ode.law.cm };
        // Where the forces act: the right-hand side with a flank engaged, less the
        // separated one, per unit of that flank's force (at the static equilibrium,
        // where neither force is zero).
        let ye = ode.equilibrium(t);
        let de = defl(&ye);
        let rs = sep(&ye);
        let fd = law.force(Contact::DriveSide, &de);
        let fc = law.force(Contact::BackSide, &de);
        let bd = lower(&(ode.rhs(t, &ye, Contact::DriveSide) - rs)) / fd;
        let bc = lower(&(ode.rhs(t, &ye, Contact::BackSide) - rs)) / fc;
        let k = PhaseCoefficients {
            a,
            b,
            g,
            bd,
            bc,
            wd,
            wdr,
            s0: d0.s,
            sd0: d0.sd / wm,
            wc,
            wcr,
            sb0: d0.sb,
            sbd0: d0.sbd / wm,
            km: m.km,
            kc: c.kc,
        };
        if checked {
            // The assembled model gives the right-hand side back at another state, in
            // each contact state (it is affine per state at a fixed instant).
            let y2 = ye * 1.7 + unit(16) * 1e-3 + unit(3) * 1e-6;
            let (q, v) = (V9::from_fn(|i, _| y2[i]), lower(&y2));
            let d = k.deflection(&q, &v, wm);
            for mode in [Contact::Separated, Contact::DriveSide, Contact::BackSide] {
                let r = lower(&ode.rhs(t, &y2, mode));
                let mine = k.a * q + k.b * v + k.g + k.flank_force(mode, &d, ode.law.cm);
                let scale = r.amax();
                for i in 0..9 {
                    check("assembled right-hand side", tau, mine[i], r[i], scale)?;
                }
            }
        }
        Ok(k)
    }
}

impl PhaseCoefficients {
    fn deflection(&self, q: &V9, v: &V9, omega: f64) -> Deflection {
        Deflection {
            s: self.wd.dot(q) + self.s0,
            sd: self.wd.dot(v) + omega * (self.wdr.dot(q) + self.sd0),
            sb: self.wc.dot(q) + self.sb0,
            sbd: self.wc.dot(v) + omega * (self.wcr.dot(q) + self.sbd0),
        }
    }

    fn law(&self, cm: f64) -> MeshLaw {
        MeshLaw { km: self.km, kc: self.kc, cm }
    }

    /// b_d·Fd or b_c·Fc in contact state `mode` (eq. (9)).
    fn flank_force(&self, mode: Contact, d: &Deflection, cm: f64) -> V9 {
        let law = self.law(cm);
        match mode {
            Contact::DriveSide => self.bd * law.force(mode, d),
            Contact::BackSide => self.bc * law.force(mode, d),
            Contact::Separated => V9::zeros(),
        }
    }
}

/// The coefficients at the N sample phases of one AFT grid.
struct Table {
    samples: usize,
    at: Vec<PhaseCoefficients>,
}

/// φ of the module doc on the 9 coordinates, at the sample phases.
struct TvLaw {
    reader: Reader,
    /// The balance's coordinates are D·q (see [`system`]).
    d: V9,
    a0: M9,
    b0: M9,
    g0: V9,
    cm: f64,
    /// Width of the contact layer, m (`contact_layer`; 0: none).
    layer: f64,
    /// The tables of the grids asked for (the first, at construction, is checked; the
    /// structure does not change with N).
    table: Mutex<Vec<Arc<Table>>>,
}

impl TvLaw {
    /// Tables kept: the curve's grid and the finer ones [`super::gear::GearHbm::solutions_at`]
    /// retries with.
    const TABLES: usize = 4;

    fn table(&self, samples: usize) -> Arc<Table> {
        let mut guard = self.table.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(t) = guard.iter().find(|t| t.samples == samples) {
            return t.clone();
        }
        let at = (0..samples)
            .map(|n| std::f64::consts::TAU * n as f64 / samples as f64)
            .map(|tau| self.reader.at(tau, false))
            .collect::<Result<Vec<_>, _>>()
            // Unchecked reading returns no errors (only the checks do).
            .unwrap_or_default();
        let t = Arc::new(Table { samples, at });
        if guard.len() >= Self::TABLES {
            guard.remove(1);
        }
        guard.push(t.clone());
        t
    }
}

impl TvLaw {
    /// The sample's coefficients, q, q̇ (unscaled), deflections and contact state.
    fn state(&self, at: At, u: &[f64], ud: &[f64]) -> (Arc<Table>, V9, V9, Deflection, Contact) {
        let table = self.table(at.samples);
        let k = &table.at[at.n % table.at.len().max(1)];
        let (q, v) =
            (V9::from_column_slice(u).component_div(&self.d), V9::from_column_slice(ud).component_div(&self.d));
        let d = k.deflection(&q, &v, at.omega);
        let mode = k.law(self.cm).classify(&d);
        (table.clone(), q, v, d, mode)
    }
}

impl TvLaw {
    /// The contact layer's fraction h of the engaged flank's force and ∂h/∂s, ∂h/∂ṡ of
    /// that flank ([`super::layer::layer_fraction`]; `dt`: the sample interval, s).
    fn ramp(&self, k: &PhaseCoefficients, mode: Contact, d: &Deflection, dt: f64) -> (f64, f64, f64) {
        match mode {
            Contact::DriveSide => super::layer::layer_fraction(d.s, d.sd, k.km, self.cm, self.layer, dt),
            Contact::BackSide => super::layer::layer_fraction(d.sb, d.sbd, k.kc, self.cm, self.layer, dt),
            Contact::Separated => (1.0, 0.0, 0.0),
        }
    }
}

impl NonlinearLaw for TvLaw {
    fn eval(&self, at: At, u: &[f64], ud: &[f64], f: &mut [f64], dfdu: &mut [f64], dfdud: &mut [f64]) {
        let (table, q, v, d, mode) = self.state(at, u, ud);
        let k = &table.at[at.n % table.at.len().max(1)];
        let w = at.omega;
        let mut ja = k.a - self.a0;
        let mut jb = k.b - self.b0;
        // With the contact layer's fraction h(g) of the guard g
        // ([`super::layer::layer_fraction`]): ∂(hF)/∂q = h·∂F/∂q + F·(∂h/∂s·∂s/∂q + ∂h/∂ṡ·∂ṡ/∂q),
        // and the same in q̇.
        let (h, gs, gsd) = self.ramp(k, mode, &d, at.interval());
        let phi = ja * q + jb * v + k.g - self.g0 + k.flank_force(mode, &d, self.cm) * h;
        // ∂F/∂q = k·w + cm·Ω·w′, ∂F/∂q̇ = cm·w on the engaged flank (∂s/∂q = w,
        // ∂ṡ/∂q = Ω·w′, ∂ṡ/∂q̇ = w).
        let force = k.law(self.cm).force(mode, &d);
        let cm = self.cm;
        match mode {
            Contact::DriveSide => {
                let (dq, dv) = (k.wd * k.km + k.wdr * (cm * w), k.wd * cm);
                let (gq, gv) = (k.wd * gs + k.wdr * (w * gsd), k.wd * gsd);
                ja += k.bd * (dq * h + gq * force).transpose();
                jb += k.bd * (dv * h + gv * force).transpose();
            }
            Contact::BackSide => {
                let (dq, dv) = (k.wc * k.kc + k.wcr * (cm * w), k.wc * cm);
                let (gq, gv) = (k.wc * gs + k.wcr * (w * gsd), k.wc * gsd);
                ja += k.bc * (dq * h + gq * force).transpose();
                jb += k.bc * (dv * h + gv * force).transpose();
            }
            Contact::Separated => {}
        }
        // Back to the scaled coordinates: f = D·φ, ∂f/∂u = D·∂φ/∂q·D⁻¹.
        f.copy_from_slice(phi.component_mul(&self.d).as_slice());
        for r in 0..9 {
            for c in 0..9 {
                let s = self.d[r] / self.d[c];
                dfdu[r * 9 + c] = ja[(r, c)] * s;
                dfdud[r * 9 + c] = jb[(r, c)] * s;
            }
        }
    }

    /// φ alone (the same expression as in `eval`, without the two 9×9 derivatives).
    fn force(&self, at: At, u: &[f64], ud: &[f64], f: &mut [f64], _: &mut [f64], _: &mut [f64]) {
        let (table, q, v, d, mode) = self.state(at, u, ud);
        let k = &table.at[at.n % table.at.len().max(1)];
        let h = self.ramp(k, mode, &d, at.interval()).0;
        let phi = (k.a - self.a0) * q + (k.b - self.b0) * v + k.g - self.g0 + k.flank_force(mode, &d, self.cm) * h;
        f.copy_from_slice(phi.component_mul(&self.d).as_slice());
    }
}

/// The NLTV pair at `torque` (N·m, drive) as a [`LocalSystem`] on its 9 coordinates,
/// scaled: the balance's unknowns are D·q with the rotations a1, a3 (rad) times the
/// mean lever arms |λ1|, |λ2| (m), so that all are lengths of like size and one scale
/// serves the tolerances and the arc length (in rad, a3's vibration is some hundred
/// static deflections of the mesh and the continuation crawled along it). Returns
/// the system and D. `layer`: the contact layer in units of z_scale
/// (`contact_layer`; 0: the law itself).
pub fn system(pair: &GearPair, torque: f64, layer: f64) -> Result<(LocalSystem, [f64; 9]), HbError> {
    let z1 = pair.params.blank.pinion_teeth as f64;
    let ode = pair.ode(ModelKind::Nltv, pair.mesh.at_torque(torque), PhaseSegment::constant(0.0, 0.0, REFERENCE_SPEED));
    let z_scale = (ode.w0 / ode.law.km).abs().max(1e-9);
    let cm = ode.law.cm;
    let reader = Reader { ode, wm: REFERENCE_SPEED * z1 };
    let at = (0..CHECKED_SAMPLES)
        .map(|n| reader.at(std::f64::consts::TAU * n as f64 / CHECKED_SAMPLES as f64, true))
        .collect::<Result<Vec<_>, _>>()?;
    // The reference: the cycle mean of the engaged system (drive flank in contact,
    // without the Ω-proportional rate term), so that S_k is regular at every harmonic.
    // Ω enters the deflection rates alone, in proportion: a reference at twice the
    // speed must give the same model at its own Ω (checked at a few phases).
    let fast =
        pair.ode(ModelKind::Nltv, pair.mesh.at_torque(torque), PhaseSegment::constant(0.0, 0.0, 2.0 * REFERENCE_SPEED));
    for n in [0, CHECKED_SAMPLES / 3, (2 * CHECKED_SAMPLES) / 3] {
        let k = &at[n];
        let tau = std::f64::consts::TAU * n as f64 / CHECKED_SAMPLES as f64;
        let w2 = 2.0 * reader.wm;
        let y = fast.equilibrium(tau / w2) * 1.3 + unit(16) * 1e-3 + unit(12) * 1e-3 + unit(4) * 1e-6;
        let d = fast.outputs(tau / w2, &y, Contact::BackSide).0.d;
        let mine = k.deflection(&V9::from_fn(|i, _| y[i]), &lower(&y), w2);
        for (what, a, b) in [("ṡ at 2Ω", mine.sd, d.sd), ("ṡb at 2Ω", mine.sbd, d.sbd), ("s", mine.s, d.s)] {
            check(what, tau, a, b, 1.0)?;
        }
        for (mode, dir) in [(Contact::Separated, V9::zeros()), (Contact::DriveSide, k.bd), (Contact::BackSide, k.bc)] {
            let r = lower(&fast.rhs(tau / w2, &y, mode));
            let (q, v) = (V9::from_fn(|i, _| y[i]), lower(&y));
            let f = k.law(cm).force(mode, &mine);
            let own = k.a * q + k.b * v + k.g + dir * f;
            let scale = r.amax();
            for i in 0..9 {
                check("right-hand side at 2Ω", tau, own[i], r[i], scale)?;
            }
        }
    }
    let nn = at.len() as f64;
    let (mut a0, mut b0, mut g0) = (M9::zeros(), M9::zeros(), V9::zeros());
    for k in &at {
        a0 += k.a + k.bd * (k.wd * k.km).transpose();
        b0 += k.b + k.bd * (k.wd * cm).transpose();
        g0 += k.g;
    }
    a0 /= nn;
    b0 /= nn;
    g0 /= nn;
    let lm = pair.mesh.at_torque(torque);
    let mut d = V9::repeat(1.0);
    d[6] = lm.lambda1.abs();
    d[8] = lm.lambda2.abs();
    let dd = M9::from_diagonal(&d);
    let dinv = M9::from_diagonal(&d.map(|v| 1.0 / v));
    let (a0s, b0s, g0s) = (dd * a0 * dinv, dd * b0 * dinv, g0.component_mul(&d));
    let law = TvLaw {
        reader,
        d,
        a0,
        b0,
        g0,
        cm,
        layer: layer * z_scale,
        table: Mutex::new(vec![Arc::new(Table { samples: CHECKED_SAMPLES, at })]),
    };
    let sys = LocalSystem {
        a: DMatrix::from_fn(9, 9, |r, c| a0s[(r, c)]),
        b: DMatrix::from_fn(9, 9, |r, c| b0s[(r, c)]),
        forcing: vec![DVector::from_fn(9, |r, _| Complex::new(g0s[r], 0.0))],
        w: DMatrix::identity(9, 9),
        bf: DMatrix::identity(9, 9),
        kref: vec![0.0; 9],
        cref: vec![0.0; 9],
        offset: vec![vec![]; 9],
        law: Box::new(law),
        z_scale,
    };
    Ok((sys, d.into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 9-coordinate system gives the time integration's right-hand side back: at
    /// sample phases of a grid other than the checked one, at random states about the
    /// equilibrium and a speed other than the reference, the reference part plus φ
    /// (in the scaled coordinates, scaled back) equals `GearPairOde::rhs` in the contact
    /// state the ODE classifies.
    #[test]
    fn the_nine_coordinate_system_is_the_time_integrations() {
        let map = hypoid_config::default_map();
        let pair = GearPair::new(&hypoid_config::model_params(&map).expect("params")).expect("geometry");
        let (sys, d) = system(&pair, 113.0, 0.0).expect("nltv system");
        let z1 = pair.params.blank.pinion_teeth as f64;
        let omega = std::f64::consts::TAU * 1333.0;
        let ode = pair.ode(ModelKind::Nltv, pair.mesh.at_torque(113.0), PhaseSegment::constant(0.0, 0.0, omega / z1));
        let samples = 100;
        let mut seed = 11u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let (mut worst, mut modes) = (0.0f64, [0usize; 3]);
        for n in (0..samples).step_by(7) {
            let tau = std::f64::consts::TAU * n as f64 / samples as f64;
            let t = tau / omega;
            let eq = ode.equilibrium(t);
            for _ in 0..4 {
                let mut y = eq;
                for i in 0..9 {
                    y[i] += 2e-5 * rnd() * eq.amax().max(1e-6) * 10.0;
                    y[9 + i] += 2e-2 * rnd();
                }
                // a2 over ±2.5 backlash widths: every contact state.
                y[7] += 5.0 * pair.params.mesh.backlash * rnd();
                let u: Vec<f64> = (0..9).map(|i| y[i] * d[i]).collect();
                let ud: Vec<f64> = (0..9).map(|i| y[9 + i] * d[i]).collect();
                let (mut f, mut du, mut dud) = (vec![0.0; 9], vec![0.0; 81], vec![0.0; 81]);
                sys.law.eval(At { n, samples, tau, omega }, &u, &ud, &mut f, &mut du, &mut dud);
                let mode = ode.classify(t, &y);
                modes[mode as usize] += 1;
                let r = ode.rhs(t, &y, mode);
                for i in 0..9 {
                    let lin: f64 = (0..9).map(|c| sys.a[(i, c)] * u[c] + sys.b[(i, c)] * ud[c]).sum();
                    let acc = (lin + sys.forcing[0][i].re + f[i]) / d[i];
                    worst = worst.max((acc - r[9 + i]).abs() / (1.0 + r[9 + i].abs()));
                }
            }
        }
        assert!(worst < 1e-9, "relative difference {worst:e} (contact states {modes:?})");
        assert!(modes.iter().all(|&m| m > 0), "every contact state visited: {modes:?}");
    }
}
