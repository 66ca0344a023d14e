//! The gear tooth's blank limits in its axial section (the "projected tooth"), and the
//! pinion limits expressed on it.
//!
//! A point of the gear is rotated into the axial section: L along the gear axis from
//! the crossing point, ρ its distance from the axis. The cut root line of a formate gear
//! in that section (the cutter tip plane z_m = 0 through the machine centre) is
//! (L, ρ) = (x cos γ_m − ΔA, x sin γ_m), x the distance from the machine centre; ξ is the
//! coordinate along it, η the height above it (towards the tooth top). Limits:
//! - toe and heel: ξ = R_m ∓ b/2 (Table 1's mean cone distance and face width, taken
//!   along the root line: \[inferred\], the pitch-line value differs by < 0.5 mm);
//! - gear top (face cone): η = h + (ξ − R_m)·tan(Γ_f − γ_m), h = addendum + dedendum of
//!   Table 1 at the mean section, Γ_f Table 1's face angle;
//! - pinion tip: η = c, the clearance above the gear root (\[inferred\]: Table 1 gives no
//!   pinion blank; the pinion's face cone is taken parallel to the gear root at
//!   c = `tca.clearance`, and the pinion's face width as covering the gear's);
//! - the gear fillet (s₂ = 0) lies below the pinion tip, the pinion fillet is s₁ = 0.

use super::machine::V3;

/// The gear blank in its axial section (see the module docs for the limits).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BlankSection {
    /// Gear machine root angle γ_m (Table 1), rad: the slope of the cut root line.
    pub machine_root_angle: f64,
    /// Gear machine center to back ΔA (Table 1), m.
    pub machine_center_to_back: f64,
    /// Mean cone distance R_m (Table 1), m, taken along the root line.
    pub mean_cone_distance: f64,
    /// Gear face width b (Table 1), m.
    pub face_width: f64,
    /// Whole depth h = addendum + dedendum at the mean section (Table 1), m.
    pub whole_depth: f64,
    /// Gear dedendum (Table 1), m: the pitch height above the root.
    pub dedendum: f64,
    /// Gear face angle Γ_f (Table 1), rad.
    pub face_angle: f64,
    /// Clearance c of the pinion tip above the gear root, m (inferred, `tca.clearance`).
    pub clearance: f64,
}

/// Which limit a contact point crosses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Edge {
    /// The toe end of the face, ξ < R_m − b/2.
    Toe,
    /// The heel end of the face, ξ > R_m + b/2.
    Heel,
    /// Above the gear's face cone (the gear tooth top).
    GearTop,
    /// Below the pinion tip line η = c.
    PinionTip,
    /// Below the pinion fillet (s₁ < 0 on the pinion blade).
    PinionFillet,
}

impl BlankSection {
    /// (L, ρ) of a point given in the gear body frame.
    pub fn axial(p: &V3) -> (f64, f64) {
        (p.z, (p.x * p.x + p.y * p.y).sqrt())
    }
    fn dirs(&self) -> ((f64, f64), (f64, f64)) {
        let (s, c) = self.machine_root_angle.sin_cos();
        ((c, s), (-s, c))
    }
    /// (ξ, η) from (L, ρ).
    pub fn xi_eta(&self, l: f64, rho: f64) -> (f64, f64) {
        let (u, n) = self.dirs();
        let d = (l + self.machine_center_to_back, rho);
        (d.0 * u.0 + d.1 * u.1, d.0 * n.0 + d.1 * n.1)
    }
    /// (L, ρ) from (ξ, η).
    pub fn l_rho(&self, xi: f64, eta: f64) -> (f64, f64) {
        let (u, n) = self.dirs();
        (xi * u.0 + eta * n.0 - self.machine_center_to_back, xi * u.1 + eta * n.1)
    }
    /// Height η of the gear top (face cone) at ξ, m.
    pub(crate) fn face_height(&self, xi: f64) -> f64 {
        self.whole_depth + (xi - self.mean_cone_distance) * (self.face_angle - self.machine_root_angle).tan()
    }
    /// The first limit crossed by (ξ, η), if any (None: inside the working flank).
    pub fn edge(&self, xi: f64, eta: f64) -> Option<Edge> {
        let half = 0.5 * self.face_width;
        if xi < self.mean_cone_distance - half {
            Some(Edge::Toe)
        } else if xi > self.mean_cone_distance + half {
            Some(Edge::Heel)
        } else if eta > self.face_height(xi) {
            Some(Edge::GearTop)
        } else if eta < self.clearance {
            Some(Edge::PinionTip)
        } else {
            None
        }
    }
    /// The working-flank boundary as a closed polygon in (L, ρ), m.
    pub fn outline(&self) -> Vec<(f64, f64)> {
        let half = 0.5 * self.face_width;
        let (t, h) = (self.mean_cone_distance - half, self.mean_cone_distance + half);
        let pts = [(t, 0.0), (h, 0.0), (h, self.face_height(h)), (t, self.face_height(t)), (t, 0.0)];
        pts.iter().map(|&(x, e)| self.l_rho(x, e)).collect()
    }
    /// The pinion-tip line (η = c) from toe to heel in (L, ρ), m.
    pub fn tip_line(&self) -> Vec<(f64, f64)> {
        let half = 0.5 * self.face_width;
        [self.mean_cone_distance - half, self.mean_cone_distance + half]
            .iter()
            .map(|&x| self.l_rho(x, self.clearance))
            .collect()
    }
}
