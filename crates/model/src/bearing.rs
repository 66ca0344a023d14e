//! Supports of pinion and gear: diagonal stiffness and viscous damping in each member's
//! frame (Y axial, X and Z lateral), the K_lb and C_lb of eq. (8b)–(8c) restricted to
//! the translations kept in §4.1.

use nalgebra::Vector3;

/// One member's support.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Support {
    /// Stiffness along X, Y, Z of the member frame, N/m.
    pub k: Vector3<f64>,
    /// Damping along X, Y, Z, N·s/m.
    pub c: Vector3<f64>,
}

impl Support {
    /// Support of a member of mass `m` (kg) with lateral stiffness `k_lat` on X and Z,
    /// axial `k_ax` on Y (N/m), damped at ratio `zeta` per direction: c = 2ζ·sqrt(k·m).
    pub fn new(m: f64, k_lat: f64, k_ax: f64, zeta: f64) -> Support {
        let k = Vector3::new(k_lat, k_ax, k_lat);
        let c = k.map(|ki| 2.0 * zeta * (ki * m).sqrt());
        Support { k, c }
    }

    /// Force carried by the support (stiffness × displacement + damping × velocity), N,
    /// in the member frame: what the housing feels.
    #[inline]
    pub fn force(&self, x: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        self.k.component_mul(x) + self.c.component_mul(v)
    }
}
