//! The formate-cut gear flank: the cutter's cone surface itself, placed in the gear's
//! body frame by the gear machine settings (no generating roll: Litvin & Fuentes 2004,
//! §21.3 "Derivation of gear tooth surfaces", eq. r_2(s_g, θ_g) = M_{2g} r_g(s_g, θ_g);
//! Litvin & Gutman 1981, Formate gear). No meshing equation is needed: a formate gear's
//! flank is a copy of the tool surface.

use super::cutter::Blade;
use super::machine::{cutter_at_hv, Frame, WorkSetting, V3};

/// Table 1's gear machine and cutter settings (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GearSettings {
    /// Machine root angle γ_m, rad.
    pub machine_root_angle: f64,
    /// Machine centre to back ΔA, m.
    pub machine_center_to_back: f64,
    /// Horizontal setting H of the cutter centre, m.
    pub horizontal: f64,
    /// Vertical setting V of the cutter centre, m.
    pub vertical: f64,
    /// Cutter blade angle, rad.
    pub blade_angle: f64,
    /// Cutter nominal radius R_n, m.
    pub nominal_radius: f64,
    /// Cutter point width W, m.
    pub point_width: f64,
}

/// One flank of the gear (body frame S_2: origin at the crossing point, z_2 the axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GearFlank {
    /// The blade that cuts this flank.
    pub(crate) blade: Blade,
    /// Cutter frame in S_2.
    pub cutter: Frame,
    /// Gear body frame S_2 in the gear machine frame.
    pub body_in_machine: Frame,
}

impl GearFlank {
    /// Formate flank cut by the inside (convex) or outside (concave) blade: point radius
    /// R_n ∓ W/2 (nominal radius and point width of Table 1, the usual duplex-blade reading).
    pub fn new(g: &GearSettings, side: super::cutter::BladeSide) -> Self {
        let half = 0.5 * g.point_width;
        let point_radius = match side {
            super::cutter::BladeSide::Inside => g.nominal_radius - half,
            super::cutter::BladeSide::Outside => g.nominal_radius + half,
        };
        let blade = Blade { point_radius, blade_angle: g.blade_angle, side };
        let work = WorkSetting {
            machine_root_angle: g.machine_root_angle,
            machine_center_to_back: g.machine_center_to_back,
            sliding_base: 0.0,
            blank_offset: 0.0,
        };
        let body_in_machine = work.work_frame();
        let cutter = body_in_machine.inverse().then(&cutter_at_hv(g.horizontal, g.vertical));
        GearFlank { blade, cutter, body_in_machine }
    }
    /// Point in S_2.
    pub fn point(&self, s: f64, theta: f64) -> V3 {
        self.cutter.point(&self.blade.point(s, theta))
    }
    /// Unit normal in S_2, out of the tooth's material.
    pub fn normal(&self, theta: f64) -> V3 {
        self.cutter.vector(&self.blade.normal(theta)) * self.blade.out_of_material()
    }
    /// ∂r/∂s, ∂r/∂θ in S_2.
    pub fn tangents(&self, s: f64, theta: f64) -> (V3, V3) {
        let (a, b) = self.blade.tangents(s, theta);
        (self.cutter.vector(&a), self.cutter.vector(&b))
    }
}
