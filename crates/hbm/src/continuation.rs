//! Pseudo-arclength continuation of harmonic balance solutions in one parameter (the
//! frequency Ω, or the torque at a fixed frequency: [`Problem`]), with step control, fold
//! detection and refinement. Below, Ω stands for the parameter.
//!
//! Variables scaled to order one: y = (Z/z_scale, Ω/Ω_scale). Predictor along the
//! secant of the last two solutions (the first step along the unit tangent, the null
//! vector of [∂R/∂Z ∂R/∂Ω]), corrector on R(y) = 0 with t·(y − y_pred) = 0 (Keller
//! 1977; Krack & Gross 2019, §4.3; the secant predictor: Allgower & Georg 1990, §2.2).
//! The corrector reuses one LU factorisation of the augmented Jacobian over many
//! points, with Broyden updates, and renews it only when its steps stop contracting
//! (`Factor`, `Scaled::correct`): the continuation's cost is then mostly residual
//! evaluations, not dense factorisations. The step follows the predictor's error
//! (`step_factor`) and shrinks when the corrector fails; it passes turning points
//! because Ω is an unknown. A fold (saddle-node) is where Ω turns between solutions; it
//! is located by repeated shorter steps between the two points that bracket it. (The
//! sign of det ∂R/∂Z changes there too; it is not computed: it cost one more LU per
//! point, and the fold is found from Ω.) A sign change of the augmented Jacobian's
//! determinant between factorisations marks a branch point (reported, not followed).

use nalgebra::{DMatrix, DVector};

use super::newton::Solver;
use super::system::{Eval, HbError};

/// What the continuation follows: R(z, p) = 0 in the unknowns z and one parameter p > 0
/// (the frequency Ω for [`Solver`], the torque for [`super::gear::TorqueProblem`]).
pub trait Problem {
    /// Typical size of z (tolerances and arc length).
    fn z_scale(&self) -> f64;
    /// Converged when max|R| ≤ tol·z_scale.
    fn tol(&self) -> f64;
    /// R and, if asked, ∂R/∂z at (z, p).
    fn eval(&mut self, z: &DVector<f64>, p: f64, jacobian: bool) -> Result<Eval, HbError>;
    /// ∂R/∂p.
    fn d_param(&mut self, z: &DVector<f64>, p: f64) -> Result<DVector<f64>, HbError>;
    /// Newton at fixed p from z0: the solution and its iterations.
    fn solve(&mut self, z0: &DVector<f64>, p: f64) -> Result<(DVector<f64>, usize), HbError>;
    /// Continue with the plain predictor–corrector (the tangent at every point, Newton
    /// with a new factorisation at every iterate, the step by iteration count) rather
    /// than the chord–Broyden corrector with the secant predictor.
    fn plain(&self) -> bool {
        false
    }
}

impl Problem for Solver<'_> {
    fn z_scale(&self) -> f64 {
        self.hb.sys.z_scale
    }
    fn tol(&self) -> f64 {
        self.newton.tol
    }
    fn eval(&mut self, z: &DVector<f64>, p: f64, jacobian: bool) -> Result<Eval, HbError> {
        Solver::eval(self, z, p, jacobian)
    }
    fn d_param(&mut self, z: &DVector<f64>, p: f64) -> Result<DVector<f64>, HbError> {
        self.d_omega(z, p)
    }
    fn solve(&mut self, z0: &DVector<f64>, p: f64) -> Result<(DVector<f64>, usize), HbError> {
        Solver::solve(self, z0, p)
    }
}

/// Continuation settings (Ω in rad/s of τ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuationSettings {
    /// Ω at which the branch starts (solved there first), rad/s.
    pub omega_start: f64,
    /// Ω at which the branch ends, rad/s.
    pub omega_end: f64,
    /// Ω scale of the arc length, rad/s.
    pub omega_scale: f64,
    /// Initial arc-length step (scaled units).
    pub ds: f64,
    /// Largest arc-length step (scaled units).
    pub ds_max: f64,
    /// Smallest arc-length step (scaled units).
    pub ds_min: f64,
    /// Largest Ω change per step, as a fraction of Ω_scale (keeps the curve sampled on
    /// flat stretches where arc length is almost all Ω).
    pub max_step_omega: f64,
    /// Most predictor–corrector steps (retries included) before the branch is returned
    /// as far as it got.
    pub max_steps: usize,
    /// Renewals of the factorisation in one corrector above which the step does not
    /// grow (it was the corrector's Newton iterations aimed at before the chord
    /// corrector: see `step_factor`).
    pub target_iter: usize,
    /// Bounds the corrector: at most 3× this many linear solves, and at most
    /// min(this, `MAX_RENEWALS`) renewals of the factorisation.
    pub max_corrector_iter: usize,
}

/// A solution on the branch.
#[derive(Debug, Clone)]
pub struct BranchPoint {
    /// The solution: the condensed coefficients Z (see [`super::system`]).
    pub z: DVector<f64>,
    /// The continuation parameter: Ω (rad/s) for a frequency branch.
    pub omega: f64,
    /// dΩ/ds of the unit secant from the previous point (the tangent at the first), scaled:
    /// > 0 while the branch runs towards higher Ω.
    pub tangent_omega: f64,
    /// Linear solves of the corrector at this point.
    pub(crate) iterations: usize,
    /// Sign of the augmented Jacobian's determinant.
    pub det_augmented_sign: f64,
}

/// A located fold.
#[derive(Debug, Clone)]
pub struct Fold {
    /// The solution at the fold.
    pub(crate) z: DVector<f64>,
    /// The parameter (Ω, rad/s, for a frequency branch) at the fold.
    pub omega: f64,
    /// Between points index − 1 and index of the branch.
    pub index: usize,
}

/// A branch of solutions followed by continuation.
#[derive(Debug, Clone)]
pub struct Branch {
    /// The solutions, in the order of the arc length.
    pub points: Vec<BranchPoint>,
    /// The folds (turning points in the parameter) located along it.
    pub folds: Vec<Fold>,
    /// Indices after which the augmented determinant changed sign (branch points).
    pub branch_points: Vec<usize>,
    /// LU factorisations of the augmented Jacobian made along the branch (its fold
    /// refinements included): the continuation's main cost.
    pub factorisations: usize,
}

struct Scaled<'s, P: Problem> {
    solver: &'s mut P,
    zs: f64,
    ws: f64,
    /// The factorisation the chord corrector reuses (see [`Factor`]).
    factor: Option<Factor>,
    /// Factorisations made (for the cost report in the tests and README).
    factorisations: usize,
    /// [`Problem::plain`].
    plain: bool,
}

/// An LU factorisation of the augmented Jacobian A_f = [∂R/∂y; r_fᵀ] at some point of
/// the branch, reused by the corrector at the following points for as long as it
/// converges fast with it (the chord, or modified Newton, method: Deuflhard 2011,
/// §2.1.4; the Jacobian reuse of stiff ODE solvers).
///
/// Why: on the NLTV system (279 unknowns) one dense LU with its Jacobian costs as
/// much as some twenty residual evaluations, while between neighbouring points the
/// Jacobian often changes little. The converged points are unchanged (the same
/// residual tolerance decides convergence); only the path to them is cheaper.
///
/// The corrector's constraint row t (the predictor's direction) changes every step;
/// the factor is used with it by a rank-one replacement of the last row (Sherman &
/// Morrison 1950): with u = A_f⁻¹·e_d (the factor's unnormalised tangent, r_f·u = 1),
/// A = A_f + e_d·(t − r_f)ᵀ has A⁻¹b = x − u·(t·x − b_d)/(t·u), x = A_f⁻¹b. It needs
/// t·u ≠ 0: the factor is renewed when t turns more than [`ROW_COSINE`] away from the
/// factor's tangent.
struct Factor {
    lu: nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
    /// A_f⁻¹·e_d.
    u: DVector<f64>,
    /// u/|u|.
    tangent: DVector<f64>,
    det_sign: f64,
}

impl Factor {
    /// A⁻¹·b for the factor with its last row replaced by `t` (the struct doc).
    fn solve(&self, t: &DVector<f64>, b: &DVector<f64>) -> Option<DVector<f64>> {
        let d = b.len() - 1;
        let x = self.lu.solve(b)?;
        let tu = t.dot(&self.u);
        if !(tu.is_finite() && tu.abs() > f64::EPSILON) {
            return None;
        }
        let c = (t.dot(&x) - b[d]) / tu;
        Some(x - &self.u * c)
    }
}

/// Result of a corrector: the point, the secant from the point it started at
/// (unit), the linear solves it took and the sign of the augmented determinant of the
/// factorisation it used.
struct Corrected {
    y: DVector<f64>,
    t: DVector<f64>,
    iterations: usize,
    det_aug: f64,
    /// |y − predictor| (scaled).
    distance: f64,
    /// Factorisations renewed in this corrector.
    renewals: usize,
}

/// Chord steps shrinking the residual's max-norm by less than this, twice in a row,
/// renew the factorisation. One renewal (Jacobian and LU) costs about 20–40 residual
/// evaluations on the NLTV system, so a contraction of 1/2 per step is still cheaper
/// than renewing; on the NLTV curve at 113 N·m 0.2, 0.35 and 0.5 took the same time
/// within the machine's noise (389, 290 and 242 factorisations).
const CHORD_CONTRACTION: f64 = 0.5;

/// The factor's tangent and the predictor's direction must agree to this cosine (45°),
/// else the factor is renewed: the row replacement of [`Factor`] divides by their
/// product, and a branch turned this far from the factor's point has another Jacobian.
const ROW_COSINE: f64 = 0.7;

impl<P: Problem> Scaled<'_, P> {
    fn split(&self, y: &DVector<f64>) -> (DVector<f64>, f64) {
        let d = y.len() - 1;
        (y.rows(0, d) * self.zs, y[d] * self.ws)
    }

    /// Scaled residual at y.
    fn residual(&mut self, y: &DVector<f64>) -> Result<DVector<f64>, HbError> {
        let (z, w) = self.split(y);
        Ok(self.solver.eval(&z, w, false)?.residual / self.zs)
    }

    /// Scaled residual and [∂R/∂Z, ∂R/∂Ω] (scaled) at y.
    fn jac(&mut self, y: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>), HbError> {
        let (z, w) = self.split(y);
        let e = self.solver.eval(&z, w, true)?;
        let jz = e.jacobian.ok_or(HbError::SingularJacobian { omega: w })?;
        let dw = self.solver.d_param(&z, w)? * (self.ws / self.zs);
        let d = jz.nrows();
        let mut j = DMatrix::zeros(d, d + 1);
        j.view_mut((0, 0), (d, d)).copy_from(&jz);
        j.set_column(d, &dw);
        Ok((e.residual / self.zs, j))
    }

    /// B⁻¹·g: the factor (with its last row replaced by `t`) and then the Broyden
    /// updates in order.
    fn apply(
        &self,
        g: &DVector<f64>,
        t: &DVector<f64>,
        updates: &[(DVector<f64>, DVector<f64>, f64)],
        at: f64,
    ) -> Result<DVector<f64>, HbError> {
        let f = self.factor.as_ref().ok_or(HbError::SingularJacobian { omega: at * self.ws })?;
        let mut h = f.solve(t, g).ok_or(HbError::SingularJacobian { omega: at * self.ws })?;
        for (a, s, c) in updates {
            let k = s.dot(&h) / c;
            h.axpy(k, a, 1.0);
        }
        Ok(h)
    }

    /// y + λ·dy, its residual and the residual's max-norm.
    fn trial(
        &mut self,
        y: &DVector<f64>,
        dy: &DVector<f64>,
        lam: f64,
    ) -> Result<(DVector<f64>, DVector<f64>, f64), HbError> {
        let yt = y + dy * lam;
        let d = yt.len() - 1;
        if yt[d] <= 0.0 {
            return Err(HbError::NonFinite { omega: yt[d] * self.ws });
        }
        let rt = self.residual(&yt)?;
        let n = max_abs(&rt);
        Ok((yt, rt, n))
    }

    /// Renews the factorisation at y with constraint row `row`; returns the residual at y.
    fn refactor(&mut self, y: &DVector<f64>, row: &DVector<f64>) -> Result<DVector<f64>, HbError> {
        let (r, j) = self.jac(y)?;
        let d = j.nrows();
        let mut a = DMatrix::zeros(d + 1, d + 1);
        a.view_mut((0, 0), (d, d + 1)).copy_from(&j);
        a.set_row(d, &row.transpose());
        let lu = a.lu();
        let det_sign = lu.determinant().signum();
        let mut e = DVector::zeros(d + 1);
        e[d] = 1.0;
        let u = lu.solve(&e).ok_or(HbError::SingularJacobian { omega: y[d] * self.ws })?;
        let n = u.norm();
        if !(n.is_finite() && n > 0.0) {
            return Err(HbError::SingularJacobian { omega: y[d] * self.ws });
        }
        self.factor = Some(Factor { tangent: &u / n, lu, u, det_sign });
        self.factorisations += 1;
        Ok(r)
    }

    /// Unit tangent of the factorised point (the null vector of its ∂R/∂y, oriented
    /// by the row it was made with: t·row > 0), and the sign of the augmented determinant.
    fn factor_tangent(&self) -> Result<(DVector<f64>, f64), HbError> {
        let f = self.factor.as_ref().ok_or(HbError::SingularJacobian { omega: f64::NAN })?;
        Ok((f.tangent.clone(), f.det_sign))
    }

    /// Corrector from the predictor `pred` = `from` + step·`t` on R = 0 with the
    /// arc-length condition t·(y − pred) = 0. Steps with the kept factorisation (the
    /// chord method, improved by Broyden's update after each step) while they shrink
    /// the residual; the factorisation is renewed at the current iterate when a step
    /// does not, or when two in a row shrink it by less than [`CHORD_CONTRACTION`]
    /// (from a renewal the step is Newton's, halved if it does not decrease the
    /// residual). Fails after [`MAX_RENEWALS`] renewals, [`MAX_STALLS`] Newton steps
    /// without decrease, or 3·`max_iter` solves.
    fn correct(
        &mut self,
        from: &DVector<f64>,
        pred: &DVector<f64>,
        t: &DVector<f64>,
        tol: f64,
        max_iter: usize,
        fallback: bool,
    ) -> Result<Corrected, HbError> {
        if self.plain {
            let mut c = self.correct_newton(from, pred, t, tol, max_iter)?;
            c.t = self.factor_tangent()?.0;
            return Ok(c);
        }
        match self.correct_fast(from, pred, t, tol, max_iter) {
            Ok(c) => Ok(c),
            // Where the fast corrector gives up at every step (next to the kinks of the
            // sampled balance: 1240 Hz NLTV over 900–1500 Hz, and the fold in torque at
            // 68 N·m NLTI at 1330 Hz, both 113 N·m), plain Newton with a fresh Jacobian
            // at every iterate and no damping, the corrector before the reuse, still
            // converges after a non-monotone start. With `fallback` (the caller's
            // last attempts failed) it is tried before the step is halved again, so
            // that the continuation does not stop where the plain one passed.
            Err(HbError::NoConvergence { .. }) if fallback => self.correct_newton(from, pred, t, tol, max_iter),
            Err(e) => Err(e),
        }
    }

    /// The corrector's result at the converged point y: the unit secant from `from`,
    /// the distance from the predictor `pred` and the current factor's determinant sign.
    fn converged(
        &self,
        from: &DVector<f64>,
        pred: &DVector<f64>,
        y: DVector<f64>,
        iterations: usize,
        renewals: usize,
    ) -> Result<Corrected, HbError> {
        let d = y.len() - 1;
        let s = &y - from;
        let n = s.norm();
        if !(n.is_finite() && n > 0.0) {
            return Err(HbError::NonFinite { omega: y[d] * self.ws });
        }
        let det_aug = self.factor.as_ref().map_or(1.0, |f| f.det_sign);
        let distance = (&y - pred).norm();
        Ok(Corrected { t: s / n, y, iterations, det_aug, distance, renewals })
    }

    /// The plain Newton corrector (a renewed factorisation at every iterate, full steps).
    fn correct_newton(
        &mut self,
        from: &DVector<f64>,
        pred: &DVector<f64>,
        t: &DVector<f64>,
        tol: f64,
        max_iter: usize,
    ) -> Result<Corrected, HbError> {
        let d = pred.len() - 1;
        let mut y = pred.clone();
        let mut last = f64::NAN;
        for it in 0..=max_iter {
            let r = self.refactor(&y, t)?;
            let norm = max_abs(&r);
            last = norm;
            if norm <= tol {
                return self.converged(from, pred, y, it, it + 1);
            }
            if it == max_iter || !norm.is_finite() {
                break;
            }
            let g = augmented(&r, t, &y, pred);
            let dy = -self.apply(&g, t, &[], y[d])?;
            // Halved (up to NEWTON_HALVINGS times, the smallest taken if none helps) when
            // the full step does not decrease the augmented residual: with the contact
            // layer of continuation in torque the residual is C¹ but steep inside the
            // layer, and full steps cycled there (1300 Hz NLTV, 63.40 N·m: 2- to
            // 5-cycles at 1e2–1e5 times the tolerance, at every step size).
            let before = max_abs(&g);
            let mut lam = 1.0;
            let mut yt = &y + &dy;
            for _ in 0..NEWTON_HALVINGS {
                if yt[d] > 0.0 {
                    let rt = self.residual(&yt)?;
                    if max_abs(&augmented(&rt, t, &yt, pred)) < before {
                        break;
                    }
                }
                lam *= 0.5;
                yt = &y + &dy * lam;
            }
            y = yt;
            if y[d] <= 0.0 {
                return Err(HbError::NonFinite { omega: y[d] * self.ws });
            }
        }
        let (_, w) = self.split(&y);
        Err(HbError::NoConvergence { omega: w, residual: last, iterations: max_iter })
    }

    /// The chord–Broyden corrector of [`Scaled::correct`].
    fn correct_fast(
        &mut self,
        from: &DVector<f64>,
        pred: &DVector<f64>,
        t: &DVector<f64>,
        tol: f64,
        max_iter: usize,
    ) -> Result<Corrected, HbError> {
        let d = pred.len() - 1;
        let mut y = pred.clone();
        let stale_row = self.factor.as_ref().is_none_or(|f| f.tangent.dot(t) < ROW_COSINE);
        // `fresh`: the factor was made at the current iterate (its step is Newton's).
        let (mut r, mut fresh) = if stale_row { (self.refactor(&y, t)?, true) } else { (self.residual(&y)?, false) };
        let mut renewals = usize::from(stale_row);
        let mut norm = max_abs(&r);
        let (mut solves, mut stalls, mut slow) = (0, 0, 0);
        // Broyden's updates of the factor's inverse since it was made (see `step`),
        // and the next step when the last update already gave it.
        let mut updates: Vec<(DVector<f64>, DVector<f64>, f64)> = vec![];
        let mut next: Option<DVector<f64>> = None;
        loop {
            if norm <= tol {
                return self.converged(from, pred, y, solves, renewals);
            }
            if solves >= 3 * max_iter
                || renewals > MAX_RENEWALS.min(max_iter)
                || stalls >= MAX_STALLS
                || !norm.is_finite()
            {
                break;
            }
            let dy = match next.take() {
                Some(v) => v,
                None => {
                    solves += 1;
                    -self.apply(&augmented(&r, t, &y, pred), t, &updates, y[d])?
                }
            };
            let before = norm;
            let (mut yt, mut rt, mut nt) = self.trial(&y, &dy, 1.0)?;
            let mut lam = 1.0;
            if fresh && nt >= before {
                // A Newton step that does not decrease the residual: the residual is
                // only piecewise smooth (the contact pattern changes within the step),
                // so halve it, as the fixed-frequency Newton does.
                let mut l = 0.5;
                for _ in 0..BACKTRACKS {
                    let (y2, r2, n2) = self.trial(&y, &dy, l)?;
                    if n2 < nt {
                        (yt, rt, nt, lam) = (y2, r2, n2, l);
                    }
                    if nt < before {
                        break;
                    }
                    l *= 0.5;
                }
                if nt >= before {
                    stalls += 1;
                }
            }
            // A Newton step (from a fresh factor) is taken even when it does not
            // decrease the residual (as before the reuse: a kink can block a decrease
            // for one iteration); a chord step only when it does.
            let accepted = fresh || nt < before;
            fresh = false;
            slow = if nt > CHORD_CONTRACTION * before { slow + 1 } else { 0 };
            if accepted {
                y = yt;
                r = rt;
                norm = nt;
            }
            if norm <= tol {
                continue;
            }
            // Renew the factorisation when a step made no progress, or when the
            // steps stay slow (two in a row: the first step from a stale factor is
            // often slow, and the update below mends that).
            if !accepted || slow >= 2 {
                r = self.refactor(&y, t)?;
                norm = max_abs(&r);
                renewals += 1;
                fresh = true;
                updates.clear();
                continue;
            }
            // Broyden's ("good") update of the inverse with the step just taken,
            // Δ = λ·dy: h_{k+1}(x) = h_k(x) + a·(Δ·h_k(x))/c, a = Δ − h_k(ΔF),
            // c = Δ·h_k(ΔF) (Kelley 1995, §7.3). h_k(F_new) is computed once and
            // gives both h_k(ΔF) = h_k(F_new) + dy (h_k(F_old) = −dy) and the next step.
            solves += 1;
            let h_new = self.apply(&augmented(&r, t, &y, pred), t, &updates, y[d])?;
            let delta = &dy * lam;
            let h_df = &h_new + &dy;
            let c = delta.dot(&h_df);
            if c.abs() > 1e-12 * delta.norm_squared() && c.is_finite() {
                let a = &delta - &h_df;
                let next_h = &h_new + &a * (delta.dot(&h_new) / c);
                updates.push((a, delta, c));
                next = Some(-next_h);
            } else {
                next = Some(-h_new);
            }
        }
        let (_, w) = self.split(&y);
        Err(HbError::NoConvergence { omega: w, residual: norm, iterations: solves })
    }
}

/// The secant predictor's error relative to the step aimed at: for a branch of
/// curvature κ it is about κ·step, the angle the branch turns per step, so this is
/// ~17° a step (the turn at which a step is rejected is 25°, see [`continue_branch`]).
/// Chosen so that the NLTV curve at 113 N·m has about as many points as with the
/// iteration-count control used before the chord corrector (568 against 556; 0.2 gave
/// 677, 0.5 gave 530 and more failed steps).
const PREDICTOR_ERROR: f64 = 0.3;

/// Step factor after an accepted point (Allgower & Georg 1990, §6.1, with the
/// predictor distance as the measure): sqrt(nominal / observed) of the relative
/// predictor error, limited to [1/2, 2]; not above 1 when the corrector needed more
/// renewals of the factorisation than `target_iter` Newton iterations would (the
/// corrector struggles: the contact pattern changes within the step).
fn step_factor(step: f64, c: &Corrected, target_iter: usize) -> f64 {
    let rel = c.distance / step.max(f64::MIN_POSITIVE);
    let fac = (PREDICTOR_ERROR / rel.max(1e-12)).sqrt().clamp(0.5, 2.0);
    if c.renewals > target_iter {
        fac.min(1.0)
    } else {
        fac
    }
}

/// The corrector's residual [R; t·(y − pred)].
fn augmented(r: &DVector<f64>, t: &DVector<f64>, y: &DVector<f64>, pred: &DVector<f64>) -> DVector<f64> {
    let d = r.len();
    let mut g = DVector::zeros(d + 1);
    g.rows_mut(0, d).copy_from(r);
    g[d] = t.dot(&(y - pred));
    g
}

/// Successive turns of Ω closer than this (relative) are one zigzag of the sampled
/// balance rather than a pair of folds. The sampled mesh force is piecewise linear
/// in Z with kinks where a sample changes contact state, so near a fold the branch
/// of the N-sample balance can turn back and forth within a few hundredths of a Hz
/// (seen on the NLTI curve at 113 N·m: turns at 1380.236, 1380.205 and 1380.220 Hz,
/// one fold); a hysteresis this narrow (0.14 Hz at 1400 Hz) would be far below the
/// fold's own reproducibility (its position moves by some 0.5 Hz with the path that
/// reaches it) and below any physical meaning.
const FOLD_ZIGZAG: f64 = 1e-4;

/// Factorisations renewed in one corrector before it gives up (the continuation then
/// halves the step). Where more are needed the corrector is on the non-smooth part of
/// the balance next to a fold, where Newton creeps by halved steps (seen at 1355 Hz
/// NLTV, 113 N·m: ten renewals for a factor 5 in the residual); a shorter step gets
/// there for less.
const MAX_RENEWALS: usize = 4;

/// Failed correctors in a row (each followed by halving the step) after which the
/// plain Newton corrector is tried too (`Scaled::correct`): a failure or two is usually
/// a step across a change of the contact pattern that a shorter one passes cheaply.
const FALLBACK_AFTER: usize = 2;

/// Jumps over a gap of the sampled balance tried before the continuation stops.
const MAX_JUMPS: i32 = 4;

/// Halvings of a Newton step that does not decrease the residual.
const BACKTRACKS: usize = 3;

/// Halvings of a step of the plain Newton corrector that does not decrease the residual
/// (as the fixed-frequency Newton, [`super::newton`]).
const NEWTON_HALVINGS: usize = 10;

/// With the plain corrector, a corrected point farther than this fraction of the step
/// from its predictor is rejected and the step halved (see `follow`).
const LANDING_DISTANCE: f64 = 0.5;

/// Newton steps (each with its halvings) in one corrector that do not decrease the
/// residual before it gives up: near a fold on the separating branch the undamped
/// Newton iteration on the piecewise-linear balance can cycle between two contact
/// patterns (seen at 1355 Hz NLTV, 113 N·m: a 2-cycle at a relative residual of 2.5e-4),
/// and every further iteration would cost a factorisation; the continuation then
/// halves its step, as it did after `max_corrector_iter` iterations before.
const MAX_STALLS: usize = 2;

fn max_abs(v: &DVector<f64>) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// Follow the branch from a solution `z0` at `s.omega_start` (solved here first) to
/// `s.omega_end`.
pub fn continue_branch<P: Problem>(
    solver: &mut P,
    z0: &DVector<f64>,
    s: &ContinuationSettings,
) -> Result<Branch, HbError> {
    let (z, it0) = solver.solve(z0, s.omega_start)?;
    let plain = solver.plain();
    let mut sc = Scaled { zs: solver.z_scale(), ws: s.omega_scale, solver, factor: None, factorisations: 0, plain };
    let d = z.len();
    let mut y = DVector::zeros(d + 1);
    y.rows_mut(0, d).copy_from(&(&z / sc.zs));
    y[d] = s.omega_start / sc.ws;
    let dir = (s.omega_end - s.omega_start).signum();
    let mut seed = DVector::zeros(d + 1);
    seed[d] = dir;
    sc.refactor(&y, &seed)?;
    let (t, det_aug) = sc.factor_tangent()?;
    follow(sc, y, t, det_aug, it0, s, &mut |_| false)
}

/// Follow a branch from the point `z` at `omega` (a solution, not solved again) with
/// the first predictor along `direction` (δz, δΩ, unscaled), to `s.omega_end` or until
/// `stop` (called with the points so far after each accepted one) returns true.
///
/// For branch switching ([`super::subharmonic`]): at a bifurcation the tangent of the
/// branch through the point is not the null vector of ∂R/∂y (there are two), so the
/// caller gives the new branch's direction; the first corrector then fixes the
/// projection on it (t·(y − y_pred) = 0, Keller 1977), which keeps it off the old branch
/// when the direction is orthogonal to that (Seydel 2010, §5.6.1).
pub fn continue_from<P: Problem>(
    solver: &mut P,
    z: &DVector<f64>,
    omega: f64,
    direction: &DVector<f64>,
    s: &ContinuationSettings,
    stop: &mut dyn FnMut(&[BranchPoint]) -> bool,
) -> Result<Branch, HbError> {
    let plain = solver.plain();
    let sc = Scaled { zs: solver.z_scale(), ws: s.omega_scale, solver, factor: None, factorisations: 0, plain };
    let d = z.len();
    if direction.len() != d + 1 {
        return Err(HbError::Setup(format!("direction of {} components for {} unknowns + 1", direction.len(), d)));
    }
    let mut y = DVector::zeros(d + 1);
    y.rows_mut(0, d).copy_from(&(z / sc.zs));
    y[d] = omega / sc.ws;
    let mut t = DVector::zeros(d + 1);
    t.rows_mut(0, d).copy_from(&(direction.rows(0, d) / sc.zs));
    t[d] = direction[d] / sc.ws;
    let n = t.norm();
    if !(n.is_finite() && n > 0.0) {
        return Err(HbError::Setup("branch direction of zero length".into()));
    }
    t /= n;
    follow(sc, y, t, 1.0, 0, &ContinuationSettings { omega_start: omega, ..*s }, stop)
}

/// The predictor–corrector loop of [`continue_branch`] and [`continue_from`], from the
/// solution y (scaled) with tangent t.
fn follow<P: Problem>(
    mut sc: Scaled<P>,
    y: DVector<f64>,
    t: DVector<f64>,
    det_aug: f64,
    it0: usize,
    s: &ContinuationSettings,
    stop: &mut dyn FnMut(&[BranchPoint]) -> bool,
) -> Result<Branch, HbError> {
    let d = y.len() - 1;
    let dir = (s.omega_end - s.omega_start).signum();
    let mut w = Walk::start(&sc, y, t, det_aug, it0, s);
    let end = s.omega_end / sc.ws;
    for _ in 0..s.max_steps {
        // Cap the Ω advance per step.
        let step = w.ds.min(s.max_step_omega / w.t[d].abs().max(1e-12));
        let Some(corrected) = w.correct(&mut sc, step, s) else {
            w.ds = step * 0.5;
            continue;
        };
        match corrected {
            // A turn sharper than ~25° in one step may have jumped between parts of
            // the curve (or reversed along it): retry with half the step.
            Ok(c) if c.t.dot(&w.t) < 0.9 && step > 4.0 * s.ds_min => {
                w.ds = step * 0.5;
            }
            Ok(c) => {
                w.accept(&mut sc, c, step, s);
                if (w.y[d] - end) * dir >= 0.0 || stop(&w.points) {
                    break;
                }
                // Back well below the start: the branch does not reach the end.
                if (w.y[d] - s.omega_start / sc.ws) * dir < -0.5 * (end - s.omega_start / sc.ws).abs() {
                    break;
                }
            }
            Err(e) => w.fail(e, step, s, sc.ws)?,
        }
    }
    land_on_end(&mut sc, &mut w.points, s, dir)?;
    Ok(Branch { points: w.points, folds: w.folds, branch_points: w.branch_points, factorisations: sc.factorisations })
}

/// The state of [`follow`]: the branch so far and the step control.
struct Walk {
    /// The last accepted solution (scaled), its tangent (or secant) and the sign of the
    /// augmented determinant there.
    y: DVector<f64>,
    t: DVector<f64>,
    det_aug: f64,
    points: Vec<BranchPoint>,
    folds: Vec<Fold>,
    branch_points: Vec<usize>,
    /// (y, tangent, step taken from it) of each accepted point, for fold refinement.
    hist: Vec<(DVector<f64>, DVector<f64>, f64)>,
    /// The next step (arc length, scaled).
    ds: f64,
    /// Failed correctors since the last accepted point, and jumps tried (see `fail`).
    failures: usize,
    jumps: i32,
    /// The solver's residual tolerance and the corrector's bound (fixed for the walk).
    tol: f64,
    max_corr: usize,
}

impl Walk {
    /// At the first point y (scaled, at `s.omega_start`, reached in `it0` solves).
    fn start<P: Problem>(
        sc: &Scaled<P>,
        y: DVector<f64>,
        t: DVector<f64>,
        det_aug: f64,
        it0: usize,
        s: &ContinuationSettings,
    ) -> Walk {
        let d = y.len() - 1;
        let points = vec![BranchPoint {
            z: y.rows(0, d) * sc.zs,
            omega: s.omega_start,
            tangent_omega: t[d],
            iterations: it0,
            det_augmented_sign: det_aug,
        }];
        Walk {
            y,
            t,
            det_aug,
            points,
            folds: vec![],
            branch_points: vec![],
            hist: vec![],
            ds: s.ds,
            failures: 0,
            jumps: 0,
            tol: sc.solver.tol(),
            max_corr: s.max_corrector_iter,
        }
    }

    /// The corrector from the predictor `step` along the tangent; None when the plain
    /// corrector landed so far from its predictor that the step is to be halved.
    fn correct<P: Problem>(
        &self,
        sc: &mut Scaled<P>,
        step: f64,
        s: &ContinuationSettings,
    ) -> Option<Result<Corrected, HbError>> {
        let d = self.y.len() - 1;
        let pred = &self.y + &self.t * step;
        match sc.correct(&self.y, &pred, &self.t, self.tol, self.max_corr, self.failures >= FALLBACK_AFTER) {
            // The plain corrector returns the tangent at the new point, not the secant,
            // so the turn test of `follow` does not see a landing on a parallel branch
            // (1330 Hz NLTV in torque: from 85.19 N·m on the lower branch, force RMS
            // 2176 N, to 87.54 N·m on the upper one, 3132 N). A point that far from its
            // predictor is such a landing: halve the step. Below 4·ds_min it counts as a
            // failed corrector, so that the halving ends (before the contact layer of
            // continuation in torque there was no point near the predictor at the gaps
            // of the sampled balance, and this check then shrank and grew the step
            // without end).
            Ok(c) if sc.plain && c.distance > LANDING_DISTANCE * step => {
                if step > 4.0 * s.ds_min {
                    return None;
                }
                Some(Err(HbError::NoConvergence {
                    omega: c.y[d] * sc.ws,
                    residual: f64::NAN,
                    iterations: c.iterations,
                }))
            }
            other => Some(other),
        }
    }

    /// Takes the corrected point `c`, reached by `step`: records it (a branch point
    /// where the augmented determinant changes sign, a fold where Ω turns) and sets
    /// the next step.
    fn accept<P: Problem>(&mut self, sc: &mut Scaled<P>, c: Corrected, step: f64, s: &ContinuationSettings) {
        let d = self.y.len() - 1;
        self.failures = 0;
        self.jumps = 0;
        self.hist.push((self.y.clone(), self.t.clone(), step));
        let fac = if sc.plain {
            // The iteration-count control of the plain corrector.
            ((s.target_iter as f64) / (c.iterations.max(1) as f64)).sqrt().clamp(0.5, 2.0)
        } else {
            step_factor(step, &c, s.target_iter)
        };
        if c.det_aug != self.det_aug {
            self.branch_points.push(self.points.len());
        }
        self.det_aug = c.det_aug;
        self.y = c.y;
        self.t = c.t;
        let (z, w) = sc.split(&self.y);
        self.points.push(BranchPoint {
            z,
            omega: w,
            tangent_omega: self.t[d],
            iterations: c.iterations,
            det_augmented_sign: c.det_aug,
        });
        self.check_fold(sc, step);
        self.ds = (step * fac).min(s.ds_max).max(s.ds_min);
    }

    /// A fold: Ω turns between the last three solutions (the solutions, not the
    /// tangents, decide: the mesh force jumps at re-contact, so the AFT Jacobian and
    /// with it the tangent are only approximate near separation). `step` led to the last.
    fn check_fold<P: Problem>(&mut self, sc: &mut Scaled<P>, step: f64) {
        let n = self.points.len();
        if n < 3 {
            return;
        }
        let (w0, w1, w2) = (self.points[n - 3].omega, self.points[n - 2].omega, self.points[n - 1].omega);
        if (w1 - w0) * (w2 - w1) >= 0.0 {
            return;
        }
        let (ya, ta, sa) = &self.hist[self.hist.len() - 2];
        let span = sa + step;
        let f = locate_fold(sc, ya, ta, span, (w1 - w0).signum(), self.tol, self.max_corr, n - 2);
        // Two successive turns within FOLD_ZIGZAG of each other in Ω are a zigzag of
        // the sampled balance, not two folds: drop both.
        match self.folds.last() {
            Some(g) if (f.omega - g.omega).abs() <= FOLD_ZIGZAG * f.omega.abs() => {
                self.folds.pop();
            }
            _ => self.folds.push(f),
        }
    }

    /// A failed corrector (error `e`) at `step`: halve the step, or jump a gap of the
    /// sampled balance; an error after `MAX_JUMPS` jumps.
    fn fail(&mut self, e: HbError, step: f64, s: &ContinuationSettings, ws: f64) -> Result<(), HbError> {
        let d = self.y.len() - 1;
        self.failures += 1;
        self.ds = step * 0.5;
        if self.ds < s.ds_min {
            // No solution near the last point at any step: the sampled balance
            // jumps there (a sample changes contact state, and the damping force
            // cm·ṡ appears at once, eq. (9)), so its branch has a gap, which the
            // shrinking steps approach without end. Jump it: steps of 2, 4, 8…
            // times the initial one, up to `ds_max`.
            self.jumps += 1;
            self.ds = (s.ds * f64::powi(2.0, self.jumps)).min(s.ds_max);
            if self.jumps > MAX_JUMPS {
                return Err(HbError::StepTooSmall { omega: self.y[d] * ws, reason: e.to_string() });
            }
        }
        Ok(())
    }
}

/// Lands the last point exactly on the end frequency when the branch got past it
/// (`dir`: the sense of the branch in Ω).
fn land_on_end<P: Problem>(
    sc: &mut Scaled<P>,
    points: &mut [BranchPoint],
    s: &ContinuationSettings,
    dir: f64,
) -> Result<(), HbError> {
    let [.., a, b] = &*points else { return Ok(()) };
    if !((b.omega - s.omega_end) * dir > 0.0 && (a.omega - s.omega_end) * dir < 0.0) {
        return Ok(());
    }
    let w = (s.omega_end - a.omega) / (b.omega - a.omega);
    let guess = &a.z + (&b.z - &a.z) * w;
    let it_before = b.iterations;
    // Next to a fold at fixed Ω, ∂R/∂Z is nearly singular and Newton from the
    // interpolation can fail (NLTV, 150.92 N·m, an end at 1450 Hz 0.1 Hz below the upper
    // branch's fold); then from either neighbour, and if none converges the branch
    // keeps its last point, a solution less than one step past the end.
    let mut landed = None;
    for g in [guess, a.z.clone(), b.z.clone()] {
        match sc.solver.solve(&g, s.omega_end) {
            Ok(v) => {
                landed = Some(v);
                break;
            }
            Err(HbError::NoConvergence { .. }) => {}
            Err(e) => return Err(e),
        }
    }
    if let (Some((z, it)), Some(last)) = (landed, points.last_mut()) {
        last.z = z;
        last.omega = s.omega_end;
        last.iterations = it.max(it_before);
    }
    Ok(())
}

/// The fold after y0 (tangent t0), within arc length `span` of it, where Ω, moving in
/// direction `dir` at y0, turns: the predictor–corrector repeated from y0 with an
/// eighth of the step until Ω turns back, then again from the solution before the last
/// one with an eighth of that, four times (to span/4096 in arc length). The fold is the
/// solution of most extreme Ω found (Ω is quadratic in arc length there, so its error
/// is far below the arc-length resolution).
#[allow(clippy::too_many_arguments)]
fn locate_fold<P: Problem>(
    sc: &mut Scaled<P>,
    y0: &DVector<f64>,
    t0: &DVector<f64>,
    span: f64,
    dir: f64,
    tol: f64,
    max_corr: usize,
    index: usize,
) -> Fold {
    let d = y0.len() - 1;
    let mut base = (y0.clone(), t0.clone());
    let mut best = y0.clone();
    let mut h = span / 8.0;
    for _ in 0..4 {
        let mut before = base.clone();
        let mut cur = base.clone();
        let mut turned = false;
        for _ in 0..40 {
            match sc.correct(&cur.0, &(&cur.0 + &cur.1 * h), &cur.1, tol, max_corr, false) {
                Ok(c) if (c.y[d] - cur.0[d]) * dir < 0.0 => {
                    turned = true;
                    break;
                }
                Ok(c) => {
                    before = cur;
                    cur = (c.y, c.t);
                    if (cur.0[d] - best[d]) * dir > 0.0 {
                        best = cur.0.clone();
                    }
                }
                Err(_) => h *= 0.5,
            }
        }
        if !turned {
            break;
        }
        base = before;
        h /= 8.0;
    }
    let (z, omega) = sc.split(&best);
    Fold { z, omega, index }
}
