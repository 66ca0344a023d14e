//! Pseudo-arclength continuation of harmonic balance solutions in one parameter (the
//! frequency Ω, or the torque at a fixed frequency: [`Problem`]), with step control, fold
//! detection and refinement. Below, Ω stands for the parameter.
//!
//! Variables scaled to order one: y = (Z/z_scale, Ω/Ω_scale). Predictor along the unit
//! tangent t (the null vector of [∂R/∂Z ∂R/∂Ω], oriented by the previous one), corrector
//! by Newton on R(y) = 0 with t·(y − y_pred) = 0 (Keller 1977; Krack & Gross 2019, §4.3).
//! The step grows when the corrector converges in fewer than `target_iter` iterations and
//! shrinks when it needs more or fails; it passes turning points because Ω is an unknown.
//! A fold (saddle-node) is where the tangent's Ω component changes sign; it is located by
//! bisection of the arc length between the two points that bracket it. (The sign of
//! det ∂R/∂Z changes there too; it is not computed: it cost one more LU per point, a
//! fifth of the NLTV curve's time, and the fold is found from Ω.) A sign change of the
//! augmented Jacobian's determinant marks a branch point (reported, not followed).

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
    pub omega_start: f64,
    pub omega_end: f64,
    /// Ω scale of the arc length, rad/s.
    pub omega_scale: f64,
    /// Initial, largest and smallest arc-length step (scaled units).
    pub ds: f64,
    pub ds_max: f64,
    pub ds_min: f64,
    /// Largest Ω change per step, as a fraction of Ω_scale (keeps the curve sampled on
    /// flat stretches where arc length is almost all Ω).
    pub max_step_omega: f64,
    pub max_steps: usize,
    /// Corrector iterations aimed at.
    pub target_iter: usize,
    pub max_corrector_iter: usize,
}

/// A solution on the branch.
#[derive(Debug, Clone)]
pub struct BranchPoint {
    pub z: DVector<f64>,
    pub omega: f64,
    /// dΩ/ds of the unit tangent (scaled): > 0 while the branch runs towards higher Ω.
    pub tangent_omega: f64,
    pub iterations: usize,
    /// Sign of the augmented Jacobian's determinant.
    pub det_augmented_sign: f64,
}

/// A located fold.
#[derive(Debug, Clone)]
pub struct Fold {
    pub z: DVector<f64>,
    pub omega: f64,
    /// Between points index − 1 and index of the branch.
    pub index: usize,
}

#[derive(Debug, Clone)]
pub struct Branch {
    pub points: Vec<BranchPoint>,
    pub folds: Vec<Fold>,
    /// Indices after which the augmented determinant changed sign (branch points).
    pub branch_points: Vec<usize>,
}

struct Scaled<'s, P: Problem> {
    solver: &'s mut P,
    zs: f64,
    ws: f64,
}

/// Result of a corrector: the point, its tangent and iterations.
struct Corrected {
    y: DVector<f64>,
    t: DVector<f64>,
    iterations: usize,
    det_aug: f64,
}

impl<P: Problem> Scaled<'_, P> {
    fn split(&self, y: &DVector<f64>) -> (DVector<f64>, f64) {
        let d = y.len() - 1;
        (y.rows(0, d) * self.zs, y[d] * self.ws)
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

    /// Unit tangent oriented along `prev`, and the sign of the augmented determinant.
    fn tangent(&self, j: &DMatrix<f64>, prev: &DVector<f64>) -> Result<(DVector<f64>, f64), HbError> {
        let d = j.nrows();
        let mut a = DMatrix::zeros(d + 1, d + 1);
        a.view_mut((0, 0), (d, d + 1)).copy_from(j);
        a.set_row(d, &prev.transpose());
        let mut rhs = DVector::zeros(d + 1);
        rhs[d] = 1.0;
        let lu = a.lu();
        let det = lu.determinant().signum();
        let t = lu.solve(&rhs).ok_or(HbError::SingularJacobian { omega: f64::NAN })?;
        let n = t.norm();
        if !(n.is_finite() && n > 0.0) {
            return Err(HbError::SingularJacobian { omega: f64::NAN });
        }
        Ok((t / n, det))
    }

    /// Newton from the predictor `pred` on R = 0, t·(y − pred) = 0.
    fn correct(
        &mut self,
        pred: &DVector<f64>,
        t: &DVector<f64>,
        tol: f64,
        max_iter: usize,
    ) -> Result<Corrected, HbError> {
        let mut y = pred.clone();
        let d = y.len() - 1;
        for it in 0..=max_iter {
            let (r, j) = self.jac(&y)?;
            let norm = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if norm <= tol {
                let (tn, det_aug) = self.tangent(&j, t)?;
                return Ok(Corrected { y, t: tn, iterations: it, det_aug });
            }
            if it == max_iter || !norm.is_finite() {
                break;
            }
            let mut a = DMatrix::zeros(d + 1, d + 1);
            a.view_mut((0, 0), (d, d + 1)).copy_from(&j);
            a.set_row(d, &t.transpose());
            let mut g = DVector::zeros(d + 1);
            g.rows_mut(0, d).copy_from(&r);
            g[d] = t.dot(&(&y - pred));
            let dy = a.lu().solve(&(-g)).ok_or(HbError::SingularJacobian { omega: y[d] * self.ws })?;
            y += dy;
            if y[d] <= 0.0 {
                return Err(HbError::NonFinite { omega: y[d] * self.ws });
            }
        }
        let (_, w) = self.split(&y);
        Err(HbError::NoConvergence { omega: w, residual: f64::NAN, iterations: max_iter })
    }
}

/// Follow the branch from a solution `z0` at `s.omega_start` (solved here first) to
/// `s.omega_end`.
pub fn continue_branch<P: Problem>(
    solver: &mut P,
    z0: &DVector<f64>,
    s: &ContinuationSettings,
) -> Result<Branch, HbError> {
    let (z, it0) = solver.solve(z0, s.omega_start)?;
    let tol = solver.tol();
    let max_corr = s.max_corrector_iter;
    let mut sc = Scaled { zs: solver.z_scale(), ws: s.omega_scale, solver };
    let d = z.len();
    let mut y = DVector::zeros(d + 1);
    y.rows_mut(0, d).copy_from(&(&z / sc.zs));
    y[d] = s.omega_start / sc.ws;
    let dir = (s.omega_end - s.omega_start).signum();
    let mut seed = DVector::zeros(d + 1);
    seed[d] = dir;
    let (_, j) = sc.jac(&y)?;
    let (mut t, mut det_aug) = sc.tangent(&j, &seed)?;
    let mut points = vec![BranchPoint {
        z: z.clone(),
        omega: s.omega_start,
        tangent_omega: t[d],
        iterations: it0,
        det_augmented_sign: det_aug,
    }];
    let mut folds = vec![];
    let mut branch_points = vec![];
    let mut ds = s.ds;
    let end = s.omega_end / sc.ws;
    // (y, tangent, step taken from it) of each accepted point, for fold refinement.
    let mut hist: Vec<(DVector<f64>, DVector<f64>, f64)> = vec![];
    for _ in 0..s.max_steps {
        // Cap the Ω advance per step.
        let step = ds.min(s.max_step_omega / t[d].abs().max(1e-12));
        let pred = &y + &t * step;
        match sc.correct(&pred, &t, tol, max_corr) {
            // A turn sharper than ~25° in one step may have jumped between parts of
            // the curve (or reversed along it): retry with half the step.
            Ok(c) if c.t.dot(&t) < 0.9 && step > 4.0 * s.ds_min => {
                ds = step * 0.5;
            }
            Ok(c) => {
                hist.push((y.clone(), t.clone(), step));
                if c.det_aug != det_aug {
                    branch_points.push(points.len());
                }
                det_aug = c.det_aug;
                y = c.y;
                t = c.t;
                let (z, w) = sc.split(&y);
                points.push(BranchPoint {
                    z,
                    omega: w,
                    tangent_omega: t[d],
                    iterations: c.iterations,
                    det_augmented_sign: c.det_aug,
                });
                // A fold: Ω turns between the last three solutions (the solutions, not the
                // tangents, decide: the mesh force jumps at re-contact, so the AFT
                // Jacobian and with it the tangent are only approximate near separation).
                let n = points.len();
                if n >= 3 {
                    let (w0, w1, w2) = (points[n - 3].omega, points[n - 2].omega, points[n - 1].omega);
                    if (w1 - w0) * (w2 - w1) < 0.0 {
                        let (ya, ta, sa) = &hist[hist.len() - 2];
                        let span = sa + step;
                        folds.push(locate_fold(&mut sc, ya, ta, span, (w1 - w0).signum(), tol, max_corr, n - 2));
                    }
                }
                let fac = ((s.target_iter as f64) / (c.iterations.max(1) as f64)).sqrt().clamp(0.5, 2.0);
                ds = (step * fac).min(s.ds_max).max(s.ds_min);
                if (y[d] - end) * dir >= 0.0 {
                    break;
                }
                // Back well below the start: the branch does not reach the end.
                if (y[d] - s.omega_start / sc.ws) * dir < -0.5 * (end - s.omega_start / sc.ws).abs() {
                    break;
                }
            }
            Err(e) => {
                ds = step * 0.5;
                if ds < s.ds_min {
                    return Err(HbError::StepTooSmall { omega: y[d] * sc.ws, reason: e.to_string() });
                }
            }
        }
    }
    // Land the last point exactly on the end frequency (when the branch got there).
    if let [.., a, b] = points.as_slice() {
        if (b.omega - s.omega_end) * dir > 0.0 && (a.omega - s.omega_end) * dir < 0.0 {
            let w = (s.omega_end - a.omega) / (b.omega - a.omega);
            let guess = &a.z + (&b.z - &a.z) * w;
            let it_before = b.iterations;
            let (z, it) = sc.solver.solve(&guess, s.omega_end)?;
            if let Some(last) = points.last_mut() {
                last.z = z;
                last.omega = s.omega_end;
                last.iterations = it.max(it_before);
            }
        }
    }
    Ok(Branch { points, folds, branch_points })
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
            match sc.correct(&(&cur.0 + &cur.1 * h), &cur.1, tol, max_corr) {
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
