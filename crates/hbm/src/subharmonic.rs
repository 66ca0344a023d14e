//! Sub-harmonic (period-k) solutions and branch switching at a period doubling.
//!
//! A period-k solution is a solution of the balance in the base frequency Ω/k
//! ([`super::system::Hb::with_period_multiple`]): the same code, with the excitation at
//! every k-th harmonic. A period-one solution of H harmonics is also one of the period-2
//! balance of 2H harmonics, with its coefficients at the even harmonics only
//! ([`embed`]).
//!
//! **The direction at a period doubling.** At a period-one solution the period-2
//! Jacobian ∂R/∂Z is block-diagonal in the parity of the harmonics: the receptance acts
//! per harmonic, and the AFT product matrix of ∂f/∂u (a signal of period T, so only even
//! harmonics of Ω/2) couples harmonics j and l through G_{j±l}, which vanish unless j
//! and l have the same parity ([`super::aft::Aft::add_product_matrix`]). The even block
//! is the period-one Jacobian; the odd block J_oo is singular exactly where the
//! linearised equation has a solution with δx(t + T) = −δx(t), i.e. where a Floquet
//! multiplier is −1 (Hill's form of the multipliers, Krack & Gross 2019, §3.4 and §5.2;
//! Seydel 2010, §7.6.2 on period doubling). Its null vector is the Fourier series, at the
//! odd harmonics of Ω/2, of that Floquet eigensolution. Why the null vector of J_oo and
//! not the monodromy eigenvector itself: the two are the same solution (the test checks
//! that the state at t = 0 of one is parallel to the other), but the null vector is
//! already in the unknowns of the balance, where the eigenvector would have to be
//! integrated over 2T and transformed.
//!
//! **Switching** ([`follow_period_doubling`]): the period-2 branch leaves the period
//! doubling along v (odd harmonics only, so orthogonal to the period-one branch, which
//! has none). The given period-one point Z₁ lies next to the doubling, not on it, so
//! the doubling is located first: one corrector step from Z₁ + δ·v with the projection
//! on v held at a small δ lands on the period-2 branch where it leaves the period-one
//! curve (Ω_pd + O(δ²)); from there the predictor is along v, the corrector keeps the
//! projection on the tangent fixed, and the pseudo-arclength continuation goes on
//! ([`continue_from`]). Without that step the secant from Z₁ to the first period-2
//! point runs mostly along the period-one branch (to Ω_pd), and the continuation
//! followed the period-one branch instead (NLvib's oscillator: from Ω = 0.73799 the
//! doubling is at 0.73838). It ends where the odd part returns to zero — the branch meets the
//! period-one curve again at another period doubling, and beyond it would continue as
//! the same solutions shifted by T (odd part of opposite sign).

use nalgebra::DVector;

use super::continuation::{continue_from, Branch, BranchPoint, ContinuationSettings};
use super::newton::Solver;
use super::system::HbError;

/// Coefficients of a solution with `harmonics` harmonics (m channels, the layout of
/// [`super::aft`], channel-major) as a solution of the period-k balance with
/// k·`harmonics` harmonics of Ω/k: harmonic i becomes harmonic k·i, the others are 0.
pub fn embed(z: &DVector<f64>, m: usize, harmonics: usize, k: usize) -> DVector<f64> {
    let (l1, l) = (2 * harmonics + 1, 2 * k * harmonics + 1);
    let mut out = DVector::zeros(m * l);
    for j in 0..m {
        out[j * l] = z[j * l1];
        for i in 1..=harmonics {
            out[j * l + 2 * k * i - 1] = z[j * l1 + 2 * i - 1];
            out[j * l + 2 * k * i] = z[j * l1 + 2 * i];
        }
    }
    out
}

/// Whether coefficient `i` of one channel (layout of [`super::aft`]) belongs to a
/// harmonic that is not a multiple of k (a sub-harmonic of the excitation).
pub fn is_subharmonic(i: usize, k: usize) -> bool {
    i > 0 && !i.div_ceil(2).is_multiple_of(k)
}

/// The part of `z` (m channels) at harmonics not multiple of k; zero elsewhere.
pub fn subharmonic_part(z: &DVector<f64>, m: usize, k: usize) -> DVector<f64> {
    let l = z.len() / m.max(1);
    DVector::from_fn(z.len(), |i, _| if is_subharmonic(i % l, k) { z[i] } else { 0.0 })
}

/// The odd block of the period-2 Jacobian at a period-one solution (module doc).
#[derive(Debug, Clone)]
pub struct DoublingMode {
    /// Its singular vector of the smallest singular value, as coefficients of the full
    /// period-2 layout (zero at the even harmonics), unit length.
    pub direction: DVector<f64>,
    /// Smallest singular value over the largest.
    pub sigma_min: f64,
    /// Sign of its determinant: it changes where a multiplier passes −1.
    pub det_sign: f64,
}

/// [`DoublingMode`] at `z2` (a period-one solution embedded in the period-2 balance of
/// `solver`, [`embed`]) at Ω = `omega`.
pub fn doubling_mode(solver: &mut Solver, z2: &DVector<f64>, omega: f64) -> Result<DoublingMode, HbError> {
    if solver.hb.period_multiple() != 2 {
        return Err(HbError::Setup("the period-doubling mode needs the period-2 balance".into()));
    }
    let m = solver.hb.sys.m();
    let l = solver.hb.l();
    let jac = solver.eval(z2, omega, true)?.jacobian.ok_or(HbError::SingularJacobian { omega })?;
    let idx: Vec<usize> = (0..m * l).filter(|i| is_subharmonic(i % l, 2)).collect();
    let n = idx.len();
    let joo = nalgebra::DMatrix::from_fn(n, n, |r, c| jac[(idx[r], idx[c])]);
    let det_sign = joo.clone().lu().determinant().signum();
    let svd = joo.svd(false, true);
    let v_t = svd.v_t.as_ref().ok_or(HbError::SingularJacobian { omega })?;
    let (imin, smin) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .ok_or(HbError::SingularJacobian { omega })?;
    let smax = svd.singular_values.max();
    let mut direction = DVector::zeros(m * l);
    for (r, &i) in idx.iter().enumerate() {
        direction[i] = v_t[(imin, r)];
    }
    let nrm = direction.norm();
    if !(nrm.is_finite() && nrm > 0.0) {
        return Err(HbError::SingularJacobian { omega });
    }
    Ok(DoublingMode { direction: direction / nrm, sigma_min: smin / smax.max(f64::MIN_POSITIVE), det_sign })
}

/// A period-2 branch switched onto at a period doubling.
#[derive(Debug, Clone)]
pub struct SubharmonicBranch {
    /// k (2).
    pub period_multiple: usize,
    /// The continuation's branch (Z in the period-2 layout, Ω the excitation frequency);
    /// its first point is the period-one solution it left from.
    pub branch: Branch,
    /// Ω of the period doubling it left from (located from the given period-one point).
    pub from_omega: f64,
    /// Ω where the sub-harmonic part returned to zero (the branch back on the
    /// period-one curve), interpolated; None if the continuation ended otherwise.
    pub rejoin_omega: Option<f64>,
    /// Euclidean norm of the sub-harmonic part of each point (unscaled).
    pub sub_amplitude: Vec<f64>,
}

/// Sub-harmonic parts of two successive points whose dot product is negative, with the
/// smaller below this fraction of the largest seen, mark the return to the period-one
/// curve (the part passed through zero between them).
const REJOIN_FRACTION: f64 = 0.25;

/// The sub-harmonic part of the step onto the doubling, as a fraction of the first
/// step along the period-2 branch ([`follow_period_doubling`]).
const LOCATE_FRACTION: f64 = 0.01;

/// Switches at the period-one solution `z1` (H harmonics, at Ω = `omega`, a point next
/// to a period doubling) onto the period-2 branch and follows it with the settings `s`
/// (its `omega_start` is replaced by `omega`; `omega_end` bounds it) until it returns to
/// the period-one curve. `solver` is the period-2 balance with 2H harmonics; `eps` the
/// first step along the doubling mode (in units of z).
pub fn follow_period_doubling(
    solver: &mut Solver,
    z1: &DVector<f64>,
    omega: f64,
    eps: f64,
    s: &ContinuationSettings,
) -> Result<SubharmonicBranch, HbError> {
    let m = solver.hb.sys.m();
    let h2 = solver.hb.aft.harmonics;
    if solver.hb.period_multiple() != 2 || !h2.is_multiple_of(2) || z1.len() != m * (h2 + 1) {
        return Err(HbError::Setup(format!(
            "period doubling: a period-2 balance of 2H harmonics for a solution of H (got {h2} harmonics, {} coefficients)",
            z1.len()
        )));
    }
    let z2 = embed(z1, m, h2 / 2, 2);
    let mode = doubling_mode(solver, &z2, omega)?;
    let d = z2.len();
    let zs = solver.hb.sys.z_scale;
    let along = |v: &DVector<f64>| {
        let mut dir = DVector::zeros(d + 1);
        dir.rows_mut(0, d).copy_from(v);
        dir
    };
    // Onto the doubling itself. `z1` is a point of the period-one branch next to it, not
    // on it; from there a secant to the first period-2 point would run mostly along the
    // period-one branch (to the doubling's Ω), and the continuation would follow that
    // instead. One corrector step with the sub-harmonic part held at a small δ along the
    // mode lands on the period-2 branch at Ω_pd + O(δ²), where it leaves the period-one
    // curve: δ small against `eps`, but large enough that z1 + δ·v is no solution of the
    // balance (its residual is J_oo δ v, and J_oo is only near-singular at z1). The
    // turn check is off for this step (ds_min = ds): its secant is along the period-one
    // branch by design.
    let delta = LOCATE_FRACTION * eps / zs;
    let locate = ContinuationSettings { ds: delta, ds_min: delta, max_steps: 8, ..*s };
    let at = continue_from(solver, &z2, omega, &along(&mode.direction), &locate, &mut |p| p.len() >= 2)?;
    let Some(start) = at.points.get(1) else {
        return Err(HbError::StepTooSmall { omega, reason: "no period-2 solution next to the period doubling".into() });
    };
    let (zb, wb) = (start.z.clone(), start.omega);
    // The mode again at the doubling (J_oo singular there), oriented as the step taken.
    let odd = subharmonic_part(&zb, m, 2);
    let mut mode = doubling_mode(solver, &(&zb - &odd), wb)?;
    if mode.direction.dot(&odd) < 0.0 {
        mode.direction = -mode.direction;
    }
    let dir = along(&mode.direction);
    let settings = ContinuationSettings { ds: eps / zs, ..*s };
    let mut largest = 0.0f64;
    let mut stop = |pts: &[BranchPoint]| {
        let n = pts.len();
        let a = subharmonic_part(&pts[n - 1].z, m, 2);
        largest = largest.max(a.norm());

        if n < 3 {
            return false;
        }
        let b = subharmonic_part(&pts[n - 2].z, m, 2);
        a.dot(&b) < 0.0 && a.norm().min(b.norm()) < REJOIN_FRACTION * largest
    };
    let branch = continue_from(solver, &zb, wb, &dir, &settings, &mut stop)?;
    let sub: Vec<DVector<f64>> = branch.points.iter().map(|p| subharmonic_part(&p.z, m, 2)).collect();
    let sub_amplitude: Vec<f64> = sub.iter().map(|v| v.norm()).collect();
    let n = sub.len();
    let rejoin_omega = (n >= 4 && sub[n - 1].dot(&sub[n - 2]) < 0.0).then(|| {
        // Signed amplitudes along the last point's predecessor; Ω as the parabola through
        // the last three points in that amplitude, at 0 (near a period doubling Ω is
        // quadratic in the sub-harmonic amplitude, so a line would be off by its
        // curvature).
        let r = &sub[n - 2] / sub_amplitude[n - 2].max(f64::MIN_POSITIVE);
        let a: Vec<f64> = (n - 3..n).map(|i| sub[i].dot(&r)).collect();
        let w: Vec<f64> = (n - 3..n).map(|i| branch.points[i].omega).collect();
        let mut out = 0.0;
        for i in 0..3 {
            let mut li = 1.0;
            for j in 0..3 {
                if j != i {
                    li *= (0.0 - a[j]) / (a[i] - a[j]);
                }
            }
            out += li * w[i];
        }
        out
    });
    Ok(SubharmonicBranch { period_multiple: 2, branch, from_omega: wb, rejoin_omega, sub_amplitude })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::newton::NewtonSettings;
    use crate::oscillator::UnilateralChain;
    use crate::system::Hb;

    /// A period-one solution solved in the period-2 balance: its residual there is its
    /// period-one residual (the excitation and the law land on the even harmonics), and
    /// Newton in the period-2 balance from it stays on it with no odd part.
    #[test]
    fn a_period_one_solution_solves_the_period_two_balance() {
        // (At contact the same is checked along NLvib's branch, tests/hbm.rs.)
        let sys = UnilateralChain { force: [0.0, 0.02], ..UnilateralChain::nlvib() }.local_system();
        let (h, nn, w) = (7, 64, 0.78);
        let mut s1 = Solver::new(Hb::new(&sys, h, nn).expect("hb"), NewtonSettings::default());
        let guess = crate::gear::GearHbm::linear_guess(&s1.hb, w).expect("linear");
        let (z1, _) = s1.solve(&guess, w).expect("period 1");
        let mut s2 =
            Solver::new(Hb::with_period_multiple(&sys, 2 * h, 2 * nn, 2).expect("hb2"), NewtonSettings::default());
        let z2 = embed(&z1, 1, h, 2);
        let r = s2.eval(&z2, w, false).expect("eval").residual;
        assert!(r.amax() < 1e-12, "residual {:e}", r.amax());
        let (z, _) = s2.solve(&z2, w).expect("period 2");
        assert!((&z - &z2).amax() < 1e-12);
        assert_eq!(subharmonic_part(&z, 1, 2).amax(), 0.0);
        // The odd block is decoupled: the mode is odd and a unit vector.
        let mode = doubling_mode(&mut s2, &z2, w).expect("mode");
        assert!((mode.direction.norm() - 1.0).abs() < 1e-12);
        assert_eq!((&mode.direction - subharmonic_part(&mode.direction, 1, 2)).amax(), 0.0);
        let jac = s2.eval(&z2, w, true).expect("jac").jacobian.expect("jacobian");
        let l = 4 * h + 1;
        let mut coupling = 0.0f64;
        for r in 0..l {
            for c in 0..l {
                if is_subharmonic(r, 2) != is_subharmonic(c, 2) {
                    coupling = coupling.max(jac[(r, c)].abs());
                }
            }
        }
        assert!(coupling < 1e-12, "odd–even coupling {coupling:e}");
    }
}
