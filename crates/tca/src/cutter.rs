//! The head cutter's blade surface: a cone of revolution swept by a straight blade.
//!
//! In the cutter frame S_t (axis z_t, tip plane z_t = 0), a blade point at distance s
//! from the tip along the straight edge, at angular position θ, is (Litvin & Fuentes
//! 2004, eq. (21.2.1) with the blade as a straight line; the tip's edge radius is
//! neglected, so s = 0 is the fillet boundary of the generated flank — \[inferred\]: Table
//! 1 gives no edge radius):
//!
//!   r_t(s, θ) = ((R_p + σ s sin α) cos θ, (R_p + σ s sin α) sin θ, −s cos α),
//!
//! R_p the point (tip) radius, α the blade angle, σ = +1 for an outside blade (radius
//! grows from the tip: it cuts the concave flank), σ = −1 for an inside blade (convex
//! flank). Unit normal n_t = r_s × r_θ / |…| = (cos α cos θ, cos α sin θ, σ sin α),
//! pointing away from the cutter axis. The cutter's spin does not change the surface.

use super::machine::V3;

/// Which blade of the head cutter cuts the flank.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BladeSide {
    /// Outside blade, σ = +1: cuts the concave flank.
    Outside,
    /// Inside blade, σ = −1: cuts the convex flank.
    Inside,
}

/// A straight blade of a head cutter and the cone it sweeps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blade {
    /// Radius at the blade tip, m.
    pub point_radius: f64,
    /// Blade angle α, rad.
    pub blade_angle: f64,
    /// Outside or inside blade.
    pub(crate) side: BladeSide,
}

impl Blade {
    /// σ = +1 for an outside blade, −1 for an inside blade.
    pub(crate) fn sigma(&self) -> f64 {
        match self.side {
            BladeSide::Outside => 1.0,
            BladeSide::Inside => -1.0,
        }
    }
    /// Radius of the cone at blade distance s.
    pub fn radius(&self, s: f64) -> f64 {
        self.point_radius + self.sigma() * s * self.blade_angle.sin()
    }
    /// Point r_t(s, θ) of the cone in the cutter frame S_t, m (s from the tip along the
    /// blade, m; θ the angular position, rad).
    pub(crate) fn point(&self, s: f64, theta: f64) -> V3 {
        let rho = self.radius(s);
        let (st, ct) = theta.sin_cos();
        V3::new(rho * ct, rho * st, -s * self.blade_angle.cos())
    }
    /// Unit normal (away from the cutter axis).
    pub fn normal(&self, theta: f64) -> V3 {
        let (sa, ca) = self.blade_angle.sin_cos();
        let (st, ct) = theta.sin_cos();
        V3::new(ca * ct, ca * st, self.sigma() * sa)
    }
    /// ∂r/∂s and ∂r/∂θ.
    pub fn tangents(&self, s: f64, theta: f64) -> (V3, V3) {
        let (sa, ca) = self.blade_angle.sin_cos();
        let (st, ct) = theta.sin_cos();
        let rho = self.radius(s);
        (V3::new(self.sigma() * sa * ct, self.sigma() * sa * st, -ca), V3::new(-rho * st, rho * ct, 0.0))
    }
    /// Sign that turns the cutter normal into the outward normal of the cut tooth (out of
    /// its material, into the slot): the slot is the cutter's swept volume, so the tooth
    /// beside an outside blade lies outside the cone (−n_t) and beside an inside blade
    /// inside it (+n_t).
    pub fn out_of_material(&self) -> f64 {
        -self.sigma()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_is_unit_and_normal_to_the_tangents() {
        for side in [BladeSide::Outside, BladeSide::Inside] {
            let b = Blade { point_radius: 0.11, blade_angle: 0.39, side };
            for &(s, t) in &[(0.0, 0.0), (0.01, 0.7), (0.004, -2.0)] {
                let n = b.normal(t);
                let (rs, rt) = b.tangents(s, t);
                assert!((n.norm() - 1.0).abs() < 1e-15);
                assert!(n.dot(&rs).abs() < 1e-15 && n.dot(&rt).abs() < 1e-15);
                let c = rs.cross(&rt).normalize();
                assert!((c - n).norm() < 1e-14, "{side:?}: normal sense");
            }
        }
    }
}
