//! The hypoid pair as a [`LocalSystem`]: the NLTI model of [`hypoid_model::dynamics`]
//! (eqs. (8a)–(8d) of Cheng & Lim 2003, reduced as in §4.1, with the backlash law (9)–(10)
//! of [`hypoid_model::backlash`]) at a constant pinion speed, and its frequency
//! response by harmonic balance with continuation and stability.
//!
//! The matrices are not re-derived here: they are read from the time integration's own
//! right-hand side, [`GearPairOde`], which is affine in the state within each contact
//! state. With q the 9 displacements (x1 y1 z1 x2 y2 z2 a1 a2 a3):
//! - separated: q̈ = A·q + B·q̇ + g, read column by column from unit states;
//! - the drive (back) flank adds b_d·Fd (b_c·Fc), Fd = km·s + cm·ṡ, Fc = kc·s_b + cm·ṡ_b
//!   the force of [`hypoid_model::backlash::MeshLaw`]; b_d and b_c are read as the
//!   difference of the right-hand sides with and without contact over the force;
//! - s = W_d·q + r_d(τ), s_b = W_c·q + r_c(τ): the deflections of
//!   [`GearPairOde::outputs`], r the loaded transmission error with the touch positions
//!   (§3), read over one mesh cycle as a Fourier series.
//!
//! Every piece is checked against the right-hand side at construction (the rates must be
//! the time derivatives of the deflections, which holds for NLTI). The time-varying
//! model's mesh vectors vary with the phase, so it is not condensed this way: its
//! system is built on all 9 coordinates in [`super::nltv`]; both go through the same
//! continuation, outputs and stability here. Contact is the law's own `classify`, so
//! harmonic balance and time integration share one force function.

use nalgebra::{Complex, DMatrix, DVector, SVector};

use super::aft::Aft;
use super::continuation::{continue_branch, Branch, ContinuationSettings, Problem};
use super::floquet::{self, Bifurcation, Floquet};
use super::layer::layer_fraction;
use super::newton::{NewtonSettings, Solver};
use super::system::{At, Eval, Hb, HbError, LocalSystem, NonlinearLaw};
use hypoid_model::backlash::{Contact, Deflection, MeshLaw};
use hypoid_model::dynamics::{GearPair, GearPairOde, ModelKind, PhaseSegment, State};
use hypoid_model::integrator::{HybridOde, StepControl};
use hypoid_model::response::SweepPoint;
use hypoid_model::simulator::sample_of;

/// The three-branch law of [`MeshLaw`] on the channels (s, s_b), with the re-contact
/// layer of `contact_layer` (`layer` in metres; 0: the law itself).
struct GearLaw {
    law: MeshLaw,
    layer: f64,
}

impl NonlinearLaw for GearLaw {
    fn eval(&self, at: At, u: &[f64], ud: &[f64], f: &mut [f64], dfdu: &mut [f64], dfdud: &mut [f64]) {
        let d = Deflection { s: u[0], sd: ud[0], sb: u[1], sbd: ud[1] };
        let c = self.law.classify(&d);
        f.iter_mut().chain(dfdu.iter_mut()).chain(dfdud.iter_mut()).for_each(|v| *v = 0.0);
        match c {
            Contact::DriveSide => {
                let force = self.law.force(c, &d);
                let (h, hs, hsd) = layer_fraction(d.s, d.sd, self.law.km, self.law.cm, self.layer, at.interval());
                f[0] = force * h;
                dfdu[0] = self.law.km * h + force * hs;
                dfdud[0] = self.law.cm * h + force * hsd;
            }
            Contact::BackSide => {
                let force = self.law.force(c, &d);
                let (h, hs, hsd) = layer_fraction(d.sb, d.sbd, self.law.kc, self.law.cm, self.layer, at.interval());
                f[1] = force * h;
                dfdu[3] = self.law.kc * h + force * hs;
                dfdud[3] = self.law.cm * h + force * hsd;
            }
            Contact::Separated => {}
        }
    }
}

/// Pinion speed of the reference right-hand side the matrices are read from, rad/s
/// (anything positive: in NLTI only the rate terms scale with it, and they are read per
/// unit mesh frequency).
const REFERENCE_SPEED: f64 = 500.0;

/// The gear pair at one torque, ready for harmonic balance.
pub struct GearHbm {
    /// The gear pair.
    pub(crate) pair: GearPair,
    /// The model balanced (NLTI or NLTV).
    pub(crate) kind: ModelKind,
    /// Pinion torque, N·m.
    pub torque: f64,
    /// The harmonic-balance form of eqs. (8a)–(8d) reduced as in §4.1, with the mesh
    /// force law (9)–(10) as its nonlinear element.
    pub sys: LocalSystem,
    /// The balance's coordinates are scale[i]·q_i (NLTV scales the rotations a1, a3 to
    /// lengths: [`super::nltv::system`]; NLTI's are the displacements themselves).
    scale: [f64; 9],
    z1: f64,
}

impl std::fmt::Debug for GearHbm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "GearHbm {{ {} at {} N·m }}", self.kind.name(), self.torque)
    }
}

fn unit(i: usize) -> State {
    let mut y = State::zeros();
    y[i] = 1.0;
    y
}

fn check(what: &str, a: f64, b: f64, scale: f64) -> Result<(), HbError> {
    if (a - b).abs() > 1e-9 * scale.max(f64::MIN_POSITIVE) {
        return Err(HbError::Setup(format!(
            "{what}: {a:e} vs {b:e} — the model is not of the form harmonic balance assumes here"
        )));
    }
    Ok(())
}

impl GearHbm {
    /// The `kind` model (NLTI or NLTV) of `pair` at pinion torque `torque` (N·m, > 0).
    pub fn new(pair: &GearPair, kind: ModelKind, torque: f64) -> Result<GearHbm, HbError> {
        Self::with_contact_layer(pair, kind, torque, 0.0)
    }

    /// [`GearHbm::new`] with the engaged flank's force ramped over a layer of
    /// `layer`·z_scale in its contact guard (`contact_layer`; 0: the law itself).
    pub fn with_contact_layer(pair: &GearPair, kind: ModelKind, torque: f64, layer: f64) -> Result<GearHbm, HbError> {
        if !(layer.is_finite() && layer >= 0.0) {
            return Err(HbError::Setup(format!("re-contact layer must be finite and ≥ 0, got {layer}")));
        }
        if !(torque.is_finite() && torque > 0.0) {
            return Err(HbError::Setup(format!("torque must be finite and > 0 (drive), got {torque}")));
        }
        let (sys, scale) =
            match kind {
                ModelKind::Nlti => (nlti_system(pair, torque, layer)?, [1.0; 9]),
                ModelKind::Nltv => super::nltv::system(pair, torque, layer)?,
                ModelKind::Lti => return Err(HbError::Setup(
                    "harmonic balance is for the nonlinear models (nlti, nltv); lti is linear: use `sweep --model lti`"
                        .into(),
                )),
            };
        let z1 = pair.params.blank.pinion_teeth as f64;
        Ok(GearHbm { pair: pair.clone(), kind, torque, sys, scale, z1 })
    }
}

/// The NLTI pair at `torque` condensed onto the two flank deflections (module doc), with
/// the contact layer `layer`·z_scale.
fn nlti_system(pair: &GearPair, torque: f64, layer: f64) -> Result<LocalSystem, HbError> {
    let kind = ModelKind::Nlti;
    let z1 = pair.params.blank.pinion_teeth as f64;
    let wm0 = REFERENCE_SPEED * z1;
    let ode = pair.ode(kind, pair.mesh.at_torque(torque), PhaseSegment::constant(0.0, 0.0, REFERENCE_SPEED));
    let sep = |y: &State| ode.rhs(0.0, y, Contact::Separated);
    let g = sep(&State::zeros());
    let mut a = DMatrix::zeros(9, 9);
    let mut b = DMatrix::zeros(9, 9);
    for i in 0..9 {
        let da = sep(&unit(i)) - g;
        let db = sep(&unit(9 + i)) - g;
        for r in 0..9 {
            check("d q / dt", da[r], 0.0, 1.0)?;
            check("d q / dt", db[r], if r == i { 1.0 } else { 0.0 }, 1.0)?;
            a[(r, i)] = da[9 + r];
            b[(r, i)] = db[9 + r];
        }
    }
    let defl = |t: f64, y: &State| ode.outputs(t, y, Contact::BackSide).0.d;
    let d0 = defl(0.0, &State::zeros());
    let mut w = DMatrix::zeros(2, 9);
    for i in 0..9 {
        let dq = defl(0.0, &unit(i));
        let dv = defl(0.0, &unit(9 + i));
        let (ws, wc) = (dq.s - d0.s, dq.sb - d0.sb);
        check("∂ṡ/∂q̇ = ∂s/∂q", dv.sd - d0.sd, ws, 1.0)?;
        check("∂ṡb/∂q̇ = ∂sb/∂q", dv.sbd - d0.sbd, wc, 1.0)?;
        check("∂s/∂q̇", dv.s - d0.s, 0.0, 1.0)?;
        check("∂ṡ/∂q", dq.sd - d0.sd, 0.0, 1.0)?;
        w[(0, i)] = ws;
        w[(1, i)] = wc;
    }
    // Offsets over one mesh cycle (the LTE has at most 16 harmonics: 128 samples
    // resolve them exactly), and their rates per unit mesh frequency.
    let mut aft = Aft::new(40, 128);
    let sample = |f: &dyn Fn(&Deflection) -> f64| -> Vec<f64> {
        (0..128).map(|n| f(&defl(aft_tau(n, 128) / wm0, &State::zeros()))).collect()
    };
    let mut offset = vec![vec![0.0; 81], vec![0.0; 81]];
    aft.analyze(&sample(&|d| d.s), &mut offset[0]);
    aft.analyze(&sample(&|d| d.sb), &mut offset[1]);
    let rates = [sample(&|d| d.sd / wm0), sample(&|d| d.sbd / wm0)];
    let scale_r = offset[0].iter().chain(&offset[1]).fold(0.0f64, |m, v| m.max(v.abs()));
    for (j, c) in offset.iter().enumerate() {
        let mut dc = vec![0.0; 81];
        super::aft::derivative(c, &mut dc);
        let mut ds = vec![0.0; 128];
        aft.synthesize(&dc, &mut ds);
        for (x, y) in ds.iter().zip(&rates[j]) {
            check("offset rate = d offset/dτ", *x, *y, scale_r)?;
        }
    }
    // Where the forces act.
    let ye = ode.equilibrium(0.0);
    let m = ode.instant(0.0);
    let c = ode.coast(0.0, &m);
    let law = MeshLaw { km: m.km, kc: c.kc, cm: ode.law.cm };
    let de = defl(0.0, &ye);
    let fd = law.force(Contact::DriveSide, &de);
    let fc = law.force(Contact::BackSide, &de);
    let ds = ode.rhs(0.0, &ye, Contact::Separated);
    let bd = (ode.rhs(0.0, &ye, Contact::DriveSide) - ds) / fd;
    let bc = (ode.rhs(0.0, &ye, Contact::BackSide) - ds) / fc;
    let mut bf = DMatrix::zeros(9, 2);
    for r in 0..9 {
        bf[(r, 0)] = bd[9 + r];
        bf[(r, 1)] = bc[9 + r];
    }
    // A second state must give the same directions (the rhs is affine per state).
    let y2 = ye * 1.7 + unit(16) * 1e-3;
    let d2 = defl(0.0, &y2);
    let s2 = ode.rhs(0.0, &y2, Contact::Separated);
    let r2 = (ode.rhs(0.0, &y2, Contact::DriveSide) - s2) / law.force(Contact::DriveSide, &d2);
    let bscale = bd.amax();
    for r in 9..18 {
        check("force direction", r2[r], bd[r], bscale)?;
    }
    // The engaged drive mesh into the linear part, so that A is regular (a2 has no
    // stiffness of its own when the teeth are apart).
    let wd = w.row(0).into_owned();
    let bdv = bf.column(0).into_owned();
    a += &bdv * &wd * law.km;
    b += &bdv * &wd * law.cm;
    let mut gv = DVector::zeros(9);
    for r in 0..9 {
        gv[r] = Complex::new(g[9 + r], 0.0);
    }
    let z_scale = (ode.w0 / law.km).abs().max(1e-9);
    let sys = LocalSystem {
        a,
        b,
        forcing: vec![gv],
        w,
        bf,
        kref: vec![law.km, 0.0],
        cref: vec![law.cm, 0.0],
        offset,
        law: Box::new(GearLaw { law, layer: layer * z_scale }),
        z_scale,
    };
    Ok(sys)
}

impl GearHbm {
    /// The time integration's right-hand side at mesh frequency Ω (rad/s).
    pub fn ode_at(&self, omega: f64) -> GearPairOde {
        self.pair.ode(
            self.kind,
            self.pair.mesh.at_torque(self.torque),
            PhaseSegment::constant(0.0, 0.0, omega / self.z1),
        )
    }

    /// Mesh frequency (Hz) ↔ Ω (rad/s of the mesh phase).
    pub fn omega(hz: f64) -> f64 {
        std::f64::consts::TAU * hz
    }

    /// The linear (always engaged) response at Ω: the start of a continuation.
    pub fn linear_guess(hb: &Hb, omega: f64) -> Result<DVector<f64>, HbError> {
        let rec = hb.receptance(omega)?;
        let (m, l, h) = (hb.sys.m(), hb.l(), hb.aft.harmonics);
        let mut z = DVector::zeros(m * l);
        for j in 0..m {
            z[j * l] = rec.p[0][j].re;
            for k in 1..=h {
                z[j * l + 2 * k - 1] = rec.p[k][j].re;
                z[j * l + 2 * k] = -rec.p[k][j].im;
            }
        }
        Ok(z)
    }

    /// Outputs of a solution, and its state at τ = 0 (t = 0) for time integration. The
    /// outputs are the time integration's own ([`sample_of`] at each AFT sample of the
    /// periodic state), so that harmonic balance and `sweep` report the same quantities.
    pub fn evaluate(&self, hb: &mut Hb, z: &DVector<f64>, omega: f64) -> Result<(SweepPoint, State), HbError> {
        let rec = hb.receptance(omega)?;
        let q = hb.coordinates(z, &rec);
        let nn = hb.aft.samples;
        let l = hb.l();
        // The samples span k excitation periods (a period-k balance); the rates and times
        // are in the base frequency Ω/k.
        let wb = hb.base_omega(omega);
        let mut qs = vec![vec![0.0; nn]; 9];
        let mut vs = vec![vec![0.0; nn]; 9];
        let mut dc = vec![0.0; l];
        for i in 0..9 {
            let row: Vec<f64> = q.row(i).iter().copied().collect();
            hb.aft.synthesize(&row, &mut qs[i]);
            super::aft::derivative(&row, &mut dc);
            hb.aft.synthesize(&dc, &mut vs[i]);
            let d = self.scale[i];
            vs[i].iter_mut().for_each(|v| *v *= wb / d);
            qs[i].iter_mut().for_each(|v| *v /= d);
        }
        let ode = self.ode_at(omega);
        let state = |n: usize| State::from_fn(|i, _| if i < 9 { qs[i][n] } else { vs[i - 9][n] });
        let (mut force, mut dte, mut pb, mut gb) = (vec![], vec![], vec![], vec![]);
        let (mut sep, mut back) = (0usize, 0usize);
        for n in 0..nn {
            let t = hb.aft.tau(n) / wb;
            let y = state(n);
            let p = sample_of(&ode, t, &y, ode.classify(t, &y));
            force.push(p.mesh_force);
            dte.push(p.dte);
            let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            pb.push(norm(p.pinion_bearing));
            gb.push(norm(p.gear_bearing));
            match p.contact {
                Contact::Separated => sep += 1,
                Contact::BackSide => back += 1,
                Contact::DriveSide => {}
            }
        }
        let stats = |v: &[f64]| {
            let n = v.len() as f64;
            let mean = v.iter().sum::<f64>() / n;
            let rms = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
            let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
            (mean, rms, hi - lo)
        };
        let (fm, fr, fpp) = stats(&force);
        let r = SweepPoint {
            mesh_hz: omega / std::f64::consts::TAU,
            force_mean: fm,
            force_rms: fr,
            force_pp: fpp,
            dte_rms: stats(&dte).1,
            pinion_bearing_rms: stats(&pb).1,
            gear_bearing_rms: stats(&gb).1,
            separated_fraction: sep as f64 / nn as f64,
            back_fraction: back as f64 / nn as f64,
        };
        Ok((r, state(0)))
    }

    /// Floquet multipliers of the solution whose state at t = 0 is `y0`, by the
    /// monodromy of the time integration ([`floquet`]).
    pub fn stability(&self, omega: f64, y0: &State, control: StepControl) -> Result<Floquet, HbError> {
        self.stability_over(omega, y0, control, 1)
    }

    /// [`GearHbm::stability`] of a period-k solution: the monodromy over k mesh periods.
    pub fn stability_over(
        &self,
        omega: f64,
        y0: &State,
        control: StepControl,
        periods: usize,
    ) -> Result<Floquet, HbError> {
        let ode = self.ode_at(omega);
        let period = periods as f64 * std::f64::consts::TAU / omega;
        // Perturb each displacement by a fraction of the static deflection scale, each
        // rate by that times Ω.
        let zs = self.sys.z_scale;
        let scale = SVector::<f64, 18>::from_fn(|i, _| {
            let base = if matches!(i % 9, 6 | 8) { zs / 0.03 } else { zs };
            if i < 9 {
                base
            } else {
                base * omega
            }
        });
        floquet::multipliers(&ode, &floquet::Orbit { t0: 0.0, y0: *y0, period, control, scale, rel: 1e-4 })
            .map_err(|e| HbError::Setup(format!("stability at {} Hz: {e}", omega / std::f64::consts::TAU)))
    }
}

fn aft_tau(n: usize, nn: usize) -> f64 {
    std::f64::consts::TAU * n as f64 / nn as f64
}

/// One point of the frequency response curve.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CurvePoint {
    /// Outputs of the solution, as those of a time-integrated sweep point.
    #[serde(flatten)]
    pub response: SweepPoint,
    /// Asymptotically stable (all Floquet multipliers inside the unit circle).
    pub stable: bool,
    /// Largest |Floquet multiplier|.
    pub max_multiplier: f64,
    /// Linear solves of the corrector (chord and Newton steps, see
    /// [`super::continuation`]); Newton iterations for a fixed-frequency solve.
    pub newton_iterations: usize,
}

/// A fold (turning point) of the curve.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FoldPoint {
    /// Outputs of the solution at the fold.
    #[serde(flatten)]
    pub response: SweepPoint,
}

/// A change of stability between two neighbouring solutions.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StabilityChange {
    /// Which bifurcation.
    pub kind: Bifurcation,
    /// Between this mesh frequency, Hz …
    pub from_hz: f64,
    /// … and this one, Hz.
    pub to_hz: f64,
}

/// Settings of a frequency response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurveSettings {
    /// Mesh frequency the curve starts at, Hz.
    pub from_hz: f64,
    /// Mesh frequency the curve ends at, Hz.
    pub to_hz: f64,
    /// Harmonics H of the balance.
    pub harmonics: usize,
    /// AFT samples N per period (> 2H).
    pub samples: usize,
    /// Compute Floquet multipliers per point.
    pub stability: bool,
    /// Integrator settings of the monodromy.
    pub control: StepControl,
    /// Newton settings of fixed-frequency solves.
    pub newton: NewtonSettings,
    /// Largest frequency step of the continuation, Hz.
    pub max_step_hz: f64,
    /// With `stability`: the monodromy is integrated at every this-many-th point of
    /// the curve (and wherever [`GearHbm::curve`] needs it); 1 = at every point.
    pub stability_stride: usize,
}

/// The default number of harmonics: in the convergence study (tests/hbm.rs, README) the
/// RMS mesh force and DTE at H = 15 are within 0.001 % of H = 80 at 1000 Hz (in contact)
/// and at 1340 and 1450 Hz (separated 37 % and 26 % of the cycle), 113 N·m; H = 5 is
/// already within 0.005 %. The mesh force jumps only by the damping force at re-contact,
/// so the spectrum of δd falls off fast.
pub const DEFAULT_HARMONICS: usize = 15;
pub use super::aft::DEFAULT_SAMPLES;
/// Points between monodromy samples along a curve (see [`GearHbm::curve`]): on the
/// 100–2000 Hz curves at 113 and 509 N·m, NLTI and NLTV, the flags so obtained equal
/// those of the monodromy at every point (tests/hbm_speed.rs, `sparse_stability_equals_full`).
pub const DEFAULT_STABILITY_STRIDE: usize = 12;

impl Default for CurveSettings {
    fn default() -> Self {
        CurveSettings {
            from_hz: 100.0,
            to_hz: 2000.0,
            harmonics: DEFAULT_HARMONICS,
            samples: DEFAULT_SAMPLES,
            stability: true,
            control: StepControl { rtol: 1e-9, atol: 1e-15, h_max: 1e-3, ..Default::default() },
            newton: NewtonSettings::default(),
            max_step_hz: 10.0,
            stability_stride: DEFAULT_STABILITY_STRIDE,
        }
    }
}

/// A frequency response curve.
#[derive(Debug, Clone)]
pub struct Curve {
    /// The solutions, in the order of the arc length.
    pub points: Vec<CurvePoint>,
    /// Its folds (turning points in frequency: the jumps of a slow sweep).
    pub folds: Vec<FoldPoint>,
    /// Where the stability changes along it.
    pub stability_changes: Vec<StabilityChange>,
    /// Mesh frequencies after which the augmented Jacobian changed sign (branch points).
    pub branch_points_hz: Vec<f64>,
    /// The continuation's raw branch (Z and Ω per point).
    pub branch: Branch,
    /// Floquet multipliers per point where the monodromy was integrated (None where
    /// the flag was carried over from its neighbours, see [`GearHbm::curve`]; empty
    /// without stability).
    pub floquet: Vec<Option<Floquet>>,
    /// Initial states of each point for time integration.
    pub states: Vec<State>,
    /// AFT samples per period the curve was solved on: `CurveSettings::samples`, or
    /// the first of [`GearHbm::curve`]'s finer grids on which the continuation passed.
    pub samples: usize,
    /// Why each grid tried before `samples` failed (empty: the first one served).
    pub failed_grids: Vec<(usize, String)>,
}

impl GearHbm {
    /// The frequency response from `s.from_hz` to `s.to_hz` by continuation.
    ///
    /// Where the continuation stops (a step below the minimum) the whole curve is
    /// computed again on grids of 3N/2, 5N/4 and 7N/4 samples per period, as
    /// [`GearHbm::solutions_at`] does at one frequency, and the first that passes is
    /// returned ([`Curve::samples`], [`Curve::failed_grids`]). Why: the mesh force
    /// jumps by cm·ṡ where a flank re-engages (eq. (9)), so the N-sample balance is
    /// discontinuous where a sample changes contact state, and near a fold the branch
    /// can have a gap there that no step crosses (NLTV, 151.13 N·m, 256 samples: stops
    /// at 1325.7 Hz). The jumps of another grid lie elsewhere (384 samples passes).
    /// The whole curve is recomputed rather than the gap alone, so that every point
    /// of a curve solves the same balance. Not the contact layer of continuation in
    /// torque ([`TORQUE_CONTACT_LAYER`]), which also passes: it changes the law, and
    /// moved the lower fold at 151.13 N·m 0.5–2.0 Hz lower than the layer-free fold
    /// on the same grid (384, 320, 448 samples).
    pub fn curve(&self, s: &CurveSettings) -> Result<Curve, HbError> {
        let n = s.samples;
        let mut failed = vec![];
        let mut first = None;
        for samples in [n, n * 3 / 2, n * 5 / 4, n * 7 / 4] {
            match self.curve_on(&CurveSettings { samples, ..*s }) {
                Ok(mut c) => {
                    c.failed_grids = failed;
                    return Ok(c);
                }
                Err(e @ HbError::StepTooSmall { .. }) => {
                    failed.push((samples, e.to_string()));
                    first.get_or_insert(e);
                }
                Err(e) => return Err(e),
            }
        }
        Err(first.unwrap_or(HbError::Setup("no grid to try".into())))
    }

    /// [`GearHbm::curve`] on `s.samples` samples only.
    fn curve_on(&self, s: &CurveSettings) -> Result<Curve, HbError> {
        let hb = Hb::new(&self.sys, s.harmonics, s.samples)?;
        let w0 = Self::omega(s.from_hz);
        let z0 = Self::linear_guess(&hb, w0)?;
        let mut solver = Solver::new(hb, s.newton);
        let ws = Self::omega(100.0);
        let cs = ContinuationSettings {
            omega_start: w0,
            omega_end: Self::omega(s.to_hz),
            omega_scale: ws,
            ds: 0.05,
            ds_max: 0.5,
            ds_min: 1e-7,
            max_step_omega: Self::omega(s.max_step_hz) / ws,
            max_steps: 20000,
            target_iter: 4,
            max_corrector_iter: 12,
        };
        let branch = continue_branch(&mut solver, &z0, &cs)?;
        let mut responses = vec![];
        let mut states = vec![];
        for p in &branch.points {
            let (r, y) = self.evaluate(&mut solver.hb, &p.z, p.omega)?;
            responses.push(r);
            states.push(y);
        }
        let floq = if s.stability { self.sparse_stability(s, &branch, &responses, &states)? } else { vec![] };
        let mut points = vec![];
        let mut last_known: Option<&Floquet> = None;
        for (i, (p, r)) in branch.points.iter().zip(&responses).enumerate() {
            let (stable, mm) = match floq.get(i) {
                Some(Some(f)) => {
                    last_known = Some(f);
                    (f.stable(), f.max_modulus())
                }
                // Between two monodromy samples of equal verdict: theirs (the struct
                // doc of `sparse_stability`); |μ| is not known here.
                Some(None) => (last_known.is_none_or(|f| f.stable()), f64::NAN),
                None => (true, f64::NAN),
            };
            points.push(CurvePoint { response: *r, stable, max_multiplier: mm, newton_iterations: p.iterations });
        }
        let mut folds = vec![];
        for f in &branch.folds {
            folds.push(FoldPoint { response: self.evaluate(&mut solver.hb, &f.z, f.omega)?.0 });
        }
        let mut changes = vec![];
        let known: Vec<(usize, &Floquet)> =
            floq.iter().enumerate().filter_map(|(i, f)| f.as_ref().map(|f| (i, f))).collect();
        for w in known.windows(2) {
            let ((i, a), (j, b)) = (w[0], w[1]);
            if let Some(kind) = floquet::crossing(a, b) {
                changes.push(StabilityChange {
                    kind,
                    from_hz: points[i].response.mesh_hz,
                    to_hz: points[j].response.mesh_hz,
                });
            }
        }
        let bp = branch.branch_points.iter().map(|&i| branch.points[i].omega / std::f64::consts::TAU).collect();
        Ok(Curve {
            points,
            folds,
            stability_changes: changes,
            branch_points_hz: bp,
            branch,
            floquet: floq,
            states,
            samples: s.samples,
            failed_grids: vec![],
        })
    }
}

impl GearHbm {
    /// Floquet multipliers along a branch, by the monodromy at a subset of its points
    /// (None elsewhere), such that every point's stability is known:
    ///
    /// - at every `s.stability_stride`-th point and the last;
    /// - at both points around each fold (a real multiplier crosses +1 there);
    /// - at both points around each change of the contact pattern (a flank starts or
    ///   stops separating, or the back flank starts or stops touching: at such a
    ///   grazing the monodromy, with its saltation at the switches, jumps);
    /// - then, between two sampled points whose numbers of unstable multipliers
    ///   differ, at the middle point, repeatedly, until the change lies between
    ///   neighbours (where the monodromy at every point would put it).
    ///
    /// A point not sampled lies between two sampled points with the same number of
    /// unstable multipliers and no fold or grazing between them, and takes their
    /// verdict. Why this holds: the multipliers move continuously along a branch
    /// except at grazing; the number outside the unit circle changes only at a
    /// bifurcation, and the one period-one bifurcations a harmonic balance branch
    /// passes without a fold (period doubling, Neimark–Sacker) would have to enter and
    /// leave within one stride to be missed. That is what the stride is chosen
    /// against: the default is validated by the monodromy at every point on the
    /// curves of the test (see [`DEFAULT_STABILITY_STRIDE`]). Costs on the NLTV curve
    /// at 113 N·m: about 70 of its 568 points instead of all (README).
    pub fn sparse_stability(
        &self,
        s: &CurveSettings,
        branch: &Branch,
        responses: &[SweepPoint],
        states: &[State],
    ) -> Result<Vec<Option<Floquet>>, HbError> {
        let n = branch.points.len();
        let mut out: Vec<Option<Floquet>> = vec![None; n];
        if n == 0 {
            return Ok(out);
        }
        let stride = s.stability_stride.max(1);
        let mut need = vec![false; n];
        for i in (0..n).step_by(stride) {
            need[i] = true;
        }
        need[n - 1] = true;
        for f in &branch.folds {
            for i in [f.index.saturating_sub(1), f.index] {
                if i < n {
                    need[i] = true;
                }
            }
        }
        let pattern = |r: &SweepPoint| (r.separated_fraction > 0.0, r.back_fraction > 0.0);
        for i in 1..n {
            if pattern(&responses[i - 1]) != pattern(&responses[i]) {
                need[i - 1] = true;
                need[i] = true;
            }
        }
        let at = |i: usize, out: &mut Vec<Option<Floquet>>| -> Result<(), HbError> {
            if out[i].is_none() {
                out[i] = Some(self.stability(branch.points[i].omega, &states[i], s.control)?);
            }
            Ok(())
        };
        for i in 0..n {
            if need[i] {
                at(i, &mut out)?;
            }
        }
        // Bisect every bracket whose ends differ in their number of unstable multipliers.
        loop {
            let known: Vec<usize> = (0..n).filter(|&i| out[i].is_some()).collect();
            let split = known.windows(2).find_map(|w| {
                let (a, b) = (w[0], w[1]);
                let count = |i: usize| out[i].as_ref().map(Floquet::unstable_count);
                (b > a + 1 && count(a) != count(b)).then_some((a + b) / 2)
            });
            match split {
                Some(m) => at(m, &mut out)?,
                None => break,
            }
        }
        Ok(out)
    }
}

/// A solution at a given frequency: outputs, stability and state at t = 0.
#[derive(Debug, Clone)]
pub struct Solution {
    /// Its outputs and stability.
    pub point: CurvePoint,
    /// The state at t = 0, for time integration (SI).
    pub state: State,
    /// The condensed coefficients Z of the balance.
    pub z: DVector<f64>,
    /// AFT samples per period it was solved with.
    pub samples: usize,
}

impl GearHbm {
    /// Every solution of `curve` at mesh frequency `hz`: each segment of the branch that
    /// crosses it, solved there by Newton from the segment's interpolation (duplicates,
    /// the same solution reached from two segments, removed).
    ///
    /// Why a finer AFT grid on failure: the mesh force jumps by the damping force cm·ṡ
    /// when a flank re-engages (eq. (9)), so the sampled residual jumps where a sample
    /// changes contact state. At a few frequencies the root of the N-sample balance
    /// lies on such a jump and there is none to converge to (seen at 1340 Hz NLTI and
    /// 1240 Hz NLTV, 113 N·m: the damped Newton stalls at 2e-5 and 3e-4 relative);
    /// with 3N/2 (then 5N/4, 7N/4) samples, grids that do not contain the first one's
    /// points, the jumps are elsewhere and Newton converges (N: the curve's
    /// [`Curve::samples`]). The samples used are in [`Solution::samples`].
    pub fn solutions_at(&self, s: &CurveSettings, curve: &Curve, hz: f64) -> Result<Vec<Solution>, HbError> {
        let w = Self::omega(hz);
        let mut solvers = vec![];
        let n = curve.samples;
        let grids = [n, n * 3 / 2, n * 5 / 4, n * 7 / 4];
        for n in grids {
            solvers.push(Solver::new(Hb::new(&self.sys, s.harmonics, n)?, s.newton));
        }
        let mut out: Vec<Solution> = vec![];
        for p in curve.branch.points.windows(2) {
            let (a, b) = (&p[0], &p[1]);
            if (a.omega - w) * (b.omega - w) > 0.0 || a.omega == b.omega {
                continue;
            }
            let f = (w - a.omega) / (b.omega - a.omega);
            let guess = &a.z + (&b.z - &a.z) * f;
            let mut found = None;
            let mut last = None;
            for (k, solver) in solvers.iter_mut().enumerate() {
                match solver.solve(&guess, w) {
                    Ok(v) => {
                        found = Some((v, k));
                        break;
                    }
                    Err(e @ HbError::NoConvergence { .. }) => last = Some(e),
                    Err(e) => return Err(e),
                }
            }
            let Some(((z, it), k)) = found else {
                return Err(last.unwrap_or(HbError::NoConvergence { omega: w, residual: f64::NAN, iterations: 0 }));
            };
            if out.iter().any(|o| (&o.z - &z).amax() < 1e-6 * self.sys.z_scale) {
                continue;
            }
            let (r, y) = self.evaluate(&mut solvers[k].hb, &z, w)?;
            let fl = if s.stability { Some(self.stability(w, &y, s.control)?) } else { None };
            let (stable, mm) = fl.as_ref().map_or((true, f64::NAN), |f| (f.stable(), f.max_modulus()));
            out.push(Solution {
                point: CurvePoint { response: r, stable, max_multiplier: mm, newton_iterations: it },
                state: y,
                z,
                samples: grids[k],
            });
        }
        Ok(out)
    }

    /// The full 9-coordinate balance of a solution (relative; see [`Hb::full_residual`]).
    pub fn full_residual(&self, s: &CurveSettings, z: &DVector<f64>, hz: f64) -> Result<f64, HbError> {
        let mut hb = Hb::new(&self.sys, s.harmonics, s.samples)?;
        let w = Self::omega(hz);
        let rec = hb.receptance(w)?;
        let q = hb.coordinates(z, &rec);
        Ok(hb.full_residual(&q, w))
    }

    /// Newton at `hz` from `z` given with another number of harmonics (coefficients
    /// truncated or padded with zeros): for convergence studies.
    pub fn resolve(
        &self,
        s: &CurveSettings,
        z: &DVector<f64>,
        from_harmonics: usize,
        hz: f64,
    ) -> Result<Solution, HbError> {
        let hb = Hb::new(&self.sys, s.harmonics, s.samples)?;
        let (m, l_old, l) = (self.sys.m(), 2 * from_harmonics + 1, hb.l());
        let mut guess = DVector::zeros(m * l);
        for j in 0..m {
            for i in 0..l.min(l_old) {
                guess[j * l + i] = z[j * l_old + i];
            }
        }
        let mut solver = Solver::new(hb, s.newton);
        let w = Self::omega(hz);
        let (z, it) = solver.solve(&guess, w)?;
        let (r, y) = self.evaluate(&mut solver.hb, &z, w)?;
        let fl = if s.stability { Some(self.stability(w, &y, s.control)?) } else { None };
        let (stable, mm) = fl.as_ref().map_or((true, f64::NAN), |f| (f.stable(), f.max_modulus()));
        Ok(Solution {
            point: CurvePoint { response: r, stable, max_multiplier: mm, newton_iterations: it },
            state: y,
            z,
            samples: s.samples,
        })
    }
}

/// The balance at a fixed mesh frequency with the pinion torque as the parameter: for
/// continuation in torque ([`GearHbm::torque_curve`]). Each torque has its own system
/// (mesh stiffness, LTE, static load and, in NLTV, the blended tables change with it), so
/// it is built when the torque changes; the last two are kept (a residual and its
/// difference quotient in torque alternate between two).
pub struct TorqueProblem<'p> {
    pair: &'p GearPair,
    kind: ModelKind,
    omega: f64,
    harmonics: usize,
    samples: usize,
    newton: NewtonSettings,
    z_scale: f64,
    /// The contact layer of every system built, in units of its z_scale.
    layer: f64,
    cache: Vec<GearHbm>,
}

/// The contact layer of NLTV continuation in torque (`contact_layer`), in units of the
/// system's z_scale. Measured at 1300 and 1330 Hz, 509 → 60 N·m: with 1e-4 the
/// continuation passed 63.47 N·m but stalled at the next re-engaging sample (the
/// layer's corner is sharper than the steps can follow); with 1e-3 it passed the fold
/// but near it each sample's bridge is a small S of its own, and at 1330 Hz the branch
/// turned back along the lower branch after three such turns at 84.55–84.61 N·m; from
/// 1e-2, about the change of a re-engaging sample's s over one sample interval
/// (1.2e-2·z_scale at 63.47 N·m), the branch is smooth through the lower fold. The
/// lower folds then are at 63.39 and 84.54 N·m, against 63.41 and 84.6 N·m
/// interpolated between the frequency curves' folds at 63/64 and 80/85/86 N·m; with
/// 3e-2 they moved to 63.31 and 84.39 N·m (the layer then changes the solutions).
/// NLTI keeps the law itself (its S-curve in torque passes without it).
pub const TORQUE_CONTACT_LAYER: f64 = 1e-2;

impl<'p> TorqueProblem<'p> {
    /// With the layer [`TORQUE_CONTACT_LAYER`] for NLTV, none for NLTI.
    pub fn new(
        pair: &'p GearPair,
        kind: ModelKind,
        hz: f64,
        torque: f64,
        s: &CurveSettings,
    ) -> Result<TorqueProblem<'p>, HbError> {
        let layer = if kind == ModelKind::Nltv { TORQUE_CONTACT_LAYER } else { 0.0 };
        Self::with_layer(pair, kind, hz, torque, s, layer)
    }

    /// With the contact layer `layer` (units of z_scale; 0: the law itself).
    pub fn with_layer(
        pair: &'p GearPair,
        kind: ModelKind,
        hz: f64,
        torque: f64,
        s: &CurveSettings,
        layer: f64,
    ) -> Result<TorqueProblem<'p>, HbError> {
        let g = GearHbm::with_contact_layer(pair, kind, torque, layer)?;
        Ok(TorqueProblem {
            pair,
            kind,
            layer,
            omega: GearHbm::omega(hz),
            harmonics: s.harmonics,
            samples: s.samples,
            newton: s.newton,
            // One scale for the whole branch: the first torque's static deflection.
            z_scale: g.sys.z_scale,
            cache: vec![g],
        })
    }

    /// The system at `torque` (built if it is not one of the last two).
    pub fn at(&mut self, torque: f64) -> Result<&GearHbm, HbError> {
        if let Some(i) = self.cache.iter().position(|g| g.torque == torque) {
            return Ok(&self.cache[i]);
        }
        let g = GearHbm::with_contact_layer(self.pair, self.kind, torque, self.layer)?;
        if self.cache.len() >= 2 {
            self.cache.remove(0);
        }
        self.cache.push(g);
        Ok(&self.cache[self.cache.len() - 1])
    }
}

impl Problem for TorqueProblem<'_> {
    fn z_scale(&self) -> f64 {
        self.z_scale
    }
    /// In torque every evaluation rebuilds or switches the system (one per torque), the
    /// step is limited by the torque range rather than by factorisations, and on the
    /// NLTI S-curve at 1330 Hz the chord corrector with the secant predictor stalls at a
    /// gap of the sampled balance next to the fold at 68.4 N·m, which the plain one
    /// passes: keep the plain one here.
    fn plain(&self) -> bool {
        true
    }
    fn tol(&self) -> f64 {
        self.newton.tol
    }
    fn eval(&mut self, z: &DVector<f64>, torque: f64, jacobian: bool) -> Result<Eval, HbError> {
        let (h, n, w) = (self.harmonics, self.samples, self.omega);
        let g = self.at(torque)?;
        let mut hb = Hb::new(&g.sys, h, n)?;
        let rec = hb.receptance(w)?;
        let e = hb.eval(z, &rec, jacobian);
        if !e.residual.iter().all(|v| v.is_finite()) {
            return Err(HbError::NonFinite { omega: w });
        }
        Ok(e)
    }
    /// By a forward difference (relative step 1e-6 of the torque): the system is rebuilt
    /// at the shifted torque, smooth in it through km(T), eL(T) and W0 = T/Λ.
    fn d_param(&mut self, z: &DVector<f64>, torque: f64) -> Result<DVector<f64>, HbError> {
        let dt = 1e-6 * torque.abs().max(1e-9);
        let r0 = self.eval(z, torque, false)?.residual;
        let r1 = self.eval(z, torque + dt, false)?.residual;
        Ok((r1 - r0) / dt)
    }
    fn solve(&mut self, z0: &DVector<f64>, torque: f64) -> Result<(DVector<f64>, usize), HbError> {
        let (h, n, w, newton) = (self.harmonics, self.samples, self.omega, self.newton);
        let g = self.at(torque)?;
        let mut solver = Solver::new(Hb::new(&g.sys, h, n)?, newton);
        solver.solve(z0, w)
    }
}

/// One point of a response against torque.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TorquePoint {
    /// Pinion torque, N·m.
    pub torque_nm: f64,
    /// The solution's outputs and stability.
    #[serde(flatten)]
    pub point: CurvePoint,
}

/// The response at one mesh frequency against torque.
#[derive(Debug, Clone)]
pub struct TorqueCurve {
    /// The solutions, in the order of the arc length.
    pub points: Vec<TorquePoint>,
    /// Folds in torque: where a slow torque ramp at this speed jumps, N·m and figures.
    pub folds: Vec<TorquePoint>,
    /// Where the stability changes along it.
    pub stability_changes: Vec<TorqueStabilityChange>,
    /// The continuation's raw branch (Z and torque per point).
    pub branch: Branch,
}

/// A change of stability between two neighbouring solutions of a torque curve.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TorqueStabilityChange {
    /// Which bifurcation.
    pub(crate) kind: Bifurcation,
    /// Between this torque, N·m …
    pub(crate) from_nm: f64,
    /// … and this one, N·m.
    pub(crate) to_nm: f64,
}

impl GearHbm {
    /// The response at mesh frequency `hz` from torque `from` to `to` (N·m, drive) by
    /// continuation in torque, with stability and folds in torque. `self` is the system at
    /// `from` (its start is solved from the linear response there); `s.from_hz`/`s.to_hz`
    /// are not used.
    pub fn torque_curve(&self, s: &CurveSettings, hz: f64, to: f64) -> Result<TorqueCurve, HbError> {
        let from = self.torque;
        if !(to.is_finite() && to > 0.0 && to != from) {
            return Err(HbError::Setup(format!("torque range {from} → {to} N·m: the end must be > 0 and differ")));
        }
        let w = Self::omega(hz);
        let z0 = {
            let hb = Hb::new(&self.sys, s.harmonics, s.samples)?;
            Self::linear_guess(&hb, w)?
        };
        let mut prob = TorqueProblem::new(&self.pair, self.kind, hz, from, s)?;
        let span = (to - from).abs();
        let cs = ContinuationSettings {
            omega_start: from,
            omega_end: to,
            // Arc length: torque in units of a tenth of the range, like Ω in 100 Hz.
            omega_scale: 0.1 * span,
            ds: 0.05,
            ds_max: 0.5,
            ds_min: 1e-7,
            // At most 2 % of the range a step.
            max_step_omega: 0.2,
            max_steps: 20000,
            target_iter: 4,
            max_corrector_iter: 12,
        };
        // The parameter is the torque here: say so (HbError's fields name it Ω).
        let branch = continue_branch(&mut prob, &z0, &cs).map_err(|e| match e {
            HbError::StepTooSmall { omega, reason } => HbError::Setup(format!(
                "continuation in torque stopped at {omega} N·m: step below the minimum ({reason})"
            )),
            other => other,
        })?;
        let mut points = vec![];
        let mut floq = vec![];
        for p in &branch.points {
            let t = p.omega;
            let g = prob.at(t)?;
            let mut hb = Hb::new(&g.sys, s.harmonics, s.samples)?;
            let (r, y) = g.evaluate(&mut hb, &p.z, w)?;
            let (stable, mm) = if s.stability {
                let f = g.stability(w, &y, s.control)?;
                let out = (f.stable(), f.max_modulus());
                floq.push(f);
                out
            } else {
                (true, f64::NAN)
            };
            let point = CurvePoint { response: r, stable, max_multiplier: mm, newton_iterations: p.iterations };
            points.push(TorquePoint { torque_nm: t, point });
        }
        let mut folds = vec![];
        for f in &branch.folds {
            let g = prob.at(f.omega)?;
            let mut hb = Hb::new(&g.sys, s.harmonics, s.samples)?;
            let r = g.evaluate(&mut hb, &f.z, w)?.0;
            let point = CurvePoint { response: r, stable: false, max_multiplier: f64::NAN, newton_iterations: 0 };
            folds.push(TorquePoint { torque_nm: f.omega, point });
        }
        let mut changes = vec![];
        for (i, p) in floq.windows(2).enumerate() {
            if let Some(kind) = floquet::crossing(&p[0], &p[1]) {
                changes.push(TorqueStabilityChange {
                    kind,
                    from_nm: points[i].torque_nm,
                    to_nm: points[i + 1].torque_nm,
                });
            }
        }
        Ok(TorqueCurve { points, folds, stability_changes: changes, branch })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A real Fourier series (layout of [`super::aft`]) at τ.
    fn series(c: &[f64], tau: f64) -> f64 {
        let h = (c.len().saturating_sub(1)) / 2;
        c.first().copied().unwrap_or(0.0)
            + (1..=h)
                .map(|k| {
                    let (s, co) = (k as f64 * tau).sin_cos();
                    c[2 * k - 1] * co + c[2 * k] * s
                })
                .sum::<f64>()
    }

    /// The system read from the right-hand side gives it back: at arbitrary states and
    /// times, in each contact state, A·q + B·q̇ + g + Bf·(f − kref·z − cref·ż) equals
    /// `GearPairOde::rhs`.
    #[test]
    fn the_condensed_system_is_the_time_integrations() {
        let map = hypoid_config::default_map();
        let pair = GearPair::new(&hypoid_config::model_params(&map).expect("params")).expect("geometry");
        let g = GearHbm::new(&pair, ModelKind::Nlti, 226.0).expect("hbm");
        let omega = GearHbm::omega(1234.0);
        let ode = g.ode_at(omega);
        let s = &g.sys;
        let eq = ode.equilibrium(0.0);
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let law = MeshLaw { km: s.kref[0], kc: ode.coast(0.0, &ode.instant(0.0)).kc, cm: s.cref[0] };
        let mut worst = 0.0f64;
        for _ in 0..20 {
            let t = rnd().abs() * 1e-2;
            let tau = omega * t;
            let mut y = eq;
            for i in 0..9 {
                y[i] += 2e-5 * rnd() * eq.amax().max(1e-6) * 10.0;
                y[9 + i] += 2e-2 * rnd();
            }
            let q = DVector::from_fn(9, |i, _| y[i]);
            let v = DVector::from_fn(9, |i, _| y[9 + i]);
            let z = &s.w * &q;
            let zd = &s.w * &v;
            let off = |j: usize| series(&s.offset[j], tau);
            let offd = |j: usize| {
                let c = &s.offset[j];
                let h = (c.len() - 1) / 2;
                (1..=h)
                    .map(|k| {
                        let (sn, co) = (k as f64 * tau).sin_cos();
                        k as f64 * (c[2 * k] * co - c[2 * k - 1] * sn)
                    })
                    .sum::<f64>()
                    * omega
            };
            let d = Deflection { s: z[0] + off(0), sd: zd[0] + offd(0), sb: z[1] + off(1), sbd: zd[1] + offd(1) };
            let reference = ode.outputs(t, &y, Contact::BackSide).0.d;
            for (a, b) in [(d.s, reference.s), (d.sb, reference.sb), (d.sd, reference.sd), (d.sbd, reference.sbd)] {
                assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()) + 1e-15, "deflection {a} vs {b}");
            }
            for mode in [Contact::DriveSide, Contact::Separated, Contact::BackSide] {
                let (fd, fc) = match mode {
                    Contact::DriveSide => (law.force(mode, &d), 0.0),
                    Contact::BackSide => (0.0, law.force(mode, &d)),
                    Contact::Separated => (0.0, 0.0),
                };
                let phi = DVector::from_column_slice(&[fd - s.kref[0] * z[0] - s.cref[0] * zd[0], fc]);
                let g0 = s.forcing[0].map(|c| c.re);
                let acc = &s.a * &q + &s.b * &v + g0 + &s.bf * phi;
                let r = ode.rhs(t, &y, mode);
                for i in 0..9 {
                    let e = (acc[i] - r[9 + i]).abs() / (1.0 + r[9 + i].abs());
                    worst = worst.max(e);
                }
            }
        }
        assert!(worst < 1e-9, "relative difference {worst:e}");
    }
}
