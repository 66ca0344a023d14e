//! Unloaded tooth contact analysis: r₁ = r₂, n₁ ∥ n₂ in the fixed frame.
//!
//! For a pinion roll angle φ₁ and a tooth pair k, the unknowns are the pinion surface
//! parameters (s₁, θ₁, ψ₁), the gear's (s₂, θ₂) and the gear angle φ₂. The equations
//! (Litvin & Fuentes 2004, §9.4 eqs. (9.4.1)–(9.4.3) and §21.6; Litvin & Zhang, NASA
//! CR-4342, 1991, §5):
//!
//!   r_f⁽¹⁾(s₁, θ₁, ψ₁, φ₁) − r_f⁽²⁾(s₂, θ₂, φ₂) = 0          (3 equations)
//!   n_f⁽¹⁾ · ∂r_f⁽²⁾/∂s₂ = 0,  n_f⁽¹⁾ · ∂r_f⁽²⁾/∂θ₂ = 0        (normals collinear, 2)
//!   f(s₁, θ₁, ψ₁) = 0                                         (pinion meshing equation)
//!
//! six equations in six unknowns. With line contact (a conjugate pair) the Jacobian is
//! rank-deficient by one; then one more equation s₂ = s₂* picks the point of the contact
//! line and the 7×6 system is solved in the least-squares sense. The iteration is a
//! Gauss–Newton/Newton step through an SVD of a finite-difference Jacobian, written here
//! rather than taken from a solver crate: the systems are tiny and fixed in size, the
//! start values come from continuation along the roll angle, and the SVD keeps the
//! rank-deficient (line-contact) case well behaved.

use nalgebra::{DMatrix, DVector};

use super::machine::V3;
use super::GearSet;

/// Unknowns (s₁, θ₁, ψ₁, s₂, θ₂, φ₂).
pub type Unknowns = [f64; 6];

/// One solved contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Pinion roll angle φ₁, rad.
    pub(crate) phi1: f64,
    /// Tooth pair k (0 the base pair).
    pub(crate) pair: i32,
    /// The solved unknowns.
    pub(crate) x: Unknowns,
    /// Contact point in the fixed frame, m.
    pub point: V3,
    /// Unit gear out-of-material normal in the fixed frame.
    pub(crate) normal: V3,
    /// Largest scaled residual at the solution.
    pub residual: f64,
    /// Iterations taken.
    pub(crate) iterations: usize,
}

const STEPS: [f64; 6] = [1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-7];
/// Position residuals in units of this length (mm), so all equations are O(1).
const LREF: f64 = 1e-3;

impl GearSet {
    /// Pinion point and outward normal in the fixed frame, tooth k at roll φ₁.
    pub fn pinion_fixed(&self, k: i32, phi1: f64, s: f64, th: f64, psi: f64) -> (V3, V3, f64) {
        let g = self.pinion.point(s, th, psi);
        let place = self
            .pinion_axis
            .motion(phi1)
            .then(&self.pinion_axis.motion(self.pinion_pitch() * k as f64))
            .then(&self.pinion_body);
        (place.point(&g.r), place.vector(&g.n), g.residual)
    }
    /// Gear point, outward normal and tangents in the fixed frame, tooth k at angle φ₂.
    pub fn gear_fixed(&self, k: i32, phi2: f64, s: f64, th: f64) -> (V3, V3, V3, V3) {
        let place = self.gear_axis.motion(phi2).then(&self.gear_axis.motion(self.gear_pitch() * k as f64));
        let (ts, tt) = self.gear.tangents(s, th);
        (
            place.point(&self.gear.point(s, th)),
            place.vector(&self.gear.normal(th)),
            place.vector(&ts),
            place.vector(&tt),
        )
    }
    fn equations(&self, k: i32, phi1: f64, x: &Unknowns, fix_s2: Option<f64>) -> DVector<f64> {
        let (p1, n1, f) = self.pinion_fixed(k, phi1, x[0], x[1], x[2]);
        let (p2, _, ts, tt) = self.gear_fixed(k, x[5], x[3], x[4]);
        let d = (p1 - p2) / LREF;
        let mut e = vec![d.x, d.y, d.z, n1.dot(&ts.normalize()), n1.dot(&tt.normalize()), f];
        if let Some(s2) = fix_s2 {
            e.push((x[3] - s2) / LREF);
        }
        DVector::from_vec(e)
    }
    /// Solves the contact of pair k at roll φ₁ from the start `x0`.
    pub fn solve_contact(&self, k: i32, phi1: f64, x0: &Unknowns, fix_s2: Option<f64>) -> Option<Contact> {
        let mut x = *x0;
        let rows = if fix_s2.is_some() { 7 } else { 6 };
        for it in 1..=40 {
            let f = self.equations(k, phi1, &x, fix_s2);
            let mut j = DMatrix::<f64>::zeros(rows, 6);
            for c in 0..6 {
                let mut xp = x;
                let mut xm = x;
                xp[c] += STEPS[c];
                xm[c] -= STEPS[c];
                let col =
                    (self.equations(k, phi1, &xp, fix_s2) - self.equations(k, phi1, &xm, fix_s2)) / (2.0 * STEPS[c]);
                j.set_column(c, &col);
            }
            let svd = j.svd(true, true);
            let smax = svd.singular_values.max();
            let dx = svd.solve(&f, smax * 1e-10).ok()?;
            // Trust region: no step longer than 5 mm / 0.1 rad.
            let scale = (0..6).map(|i| dx[i].abs() / if i == 0 || i == 3 { 5e-3 } else { 0.1 }).fold(1.0, f64::max);
            for i in 0..6 {
                x[i] -= dx[i] / scale;
            }
            if !x.iter().all(|v| v.is_finite()) {
                return None;
            }
            let small = (0..6).all(|i| dx[i].abs() < 1e-13 * (1.0 + x[i].abs()));
            let r = self.equations(k, phi1, &x, fix_s2).amax();
            if (small || r < 1e-13) && scale == 1.0 {
                if r > 1e-9 {
                    return None;
                }
                let (p2, n2, _, _) = self.gear_fixed(k, x[5], x[3], x[4]);
                return Some(Contact { phi1, pair: k, x, point: p2, normal: n2, residual: r, iterations: it });
            }
        }
        None
    }
}
