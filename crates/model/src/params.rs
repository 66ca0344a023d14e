//! Physical parameters of the geared rotor system (SI), independent of any file format.
//!
//! Values from Table 1 of the paper and the inferred ones are told apart in
//! `params/cheng_lim_2003.yaml`; here they are plain numbers.

use std::sync::Arc;

use super::geometry::GearBlank;
use super::mesh_table::MeshTables;

/// Inertia, mass and stiffness data (Table 1, "System Parameters"), plus the inferred
/// bending levers.
#[derive(Debug, Clone, PartialEq)]
pub struct SystemParams {
    /// Pinion mass moment of inertia about its axis, kg·m².
    pub pinion_inertia: f64,
    /// Pinion assembly mass, kg.
    pub pinion_mass: f64,
    /// Driver mass moment of inertia, kg·m².
    pub driver_inertia: f64,
    /// Load mass moment of inertia, kg·m².
    pub load_inertia: f64,
    /// Gear assembly mass, kg.
    pub gear_mass: f64,
    /// Gear mass moment of inertia about its axis, kg·m².
    pub gear_inertia: f64,
    /// Pinion shaft bending stiffness, N·m/rad.
    pub pinion_bending_stiffness: f64,
    /// Pinion shaft torsional stiffness kt1, N·m/rad.
    pub pinion_torsional_stiffness: f64,
    /// Gear shaft bending stiffness, N·m/rad.
    pub gear_bending_stiffness: f64,
    /// Gear shaft torsional stiffness kt2, N·m/rad.
    pub gear_torsional_stiffness: f64,
    /// Axial support stiffness of each member, N/m.
    pub axial_support_stiffness: f64,
    /// Lateral support stiffness of each member, N/m.
    pub lateral_support_stiffness: f64,
    /// Lever arm turning the pinion shaft bending stiffness into a lateral stiffness
    /// kb/L², m (inferred; fitted to Table 2's pure pinion translation mode).
    pub pinion_bending_lever: f64,
    /// Same for the gear shaft, m (inferred; fitted to Table 2's pure gear translation mode).
    pub gear_bending_lever: f64,
}

impl SystemParams {
    /// Effective lateral stiffness of the pinion support: support plus shaft bending, N/m.
    pub fn pinion_lateral_stiffness(&self) -> f64 {
        self.lateral_support_stiffness + self.pinion_bending_stiffness / self.pinion_bending_lever.powi(2)
    }
    /// Effective lateral stiffness of the gear support, N/m.
    pub fn gear_lateral_stiffness(&self) -> f64 {
        self.lateral_support_stiffness + self.gear_bending_stiffness / self.gear_bending_lever.powi(2)
    }
}

/// Damping ratios (inferred: the paper gives 0.01–0.02 for shaft/bearing damping only).
#[derive(Debug, Clone, PartialEq)]
pub struct DampingParams {
    /// Mesh damping ratio ζm: cm = 2ζm·sqrt(km·me), me the equivalent torsional mesh mass.
    pub mesh: f64,
    /// Support damping ratio: c = 2ζ·sqrt(k·m) per support direction.
    pub support: f64,
    /// Shaft torsional damping ratio: ct = 2ζ·sqrt(kt·I1·I2/(I1+I2)).
    pub shaft: f64,
}

/// The loaded transmission error at one torque level as the Fourier series of §2,
/// in its translational form along the line of action (m).
#[derive(Debug, Clone, PartialEq)]
pub struct LteSeries {
    /// Mean e0, m.
    pub mean: f64,
    /// Cosine coefficients e_rc, r = 1..n, m.
    pub cos: Vec<f64>,
    /// Sine coefficients e_rs, r = 1..n, m.
    pub sin: Vec<f64>,
}

/// Mesh characteristics at one pinion torque level.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshLevel {
    /// Pinion torque, N·m.
    pub torque: f64,
    /// Averaged mesh stiffness km, N/m.
    pub stiffness: f64,
    /// Loaded transmission error.
    pub lte: LteSeries,
}

/// Mesh parameters: backlash, friction and the torque-dependent characteristics.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshParams {
    /// Total backlash along the line of action b_c, m.
    pub backlash: f64,
    /// Coulomb friction coefficient μ (the paper's results use 0).
    pub friction: f64,
    /// Levels sorted by increasing torque (at least one).
    pub levels: Vec<MeshLevel>,
    /// Tables of the time-varying model (from a file); None: built from the blank data
    /// by [`super::contact_path`] with `contact`.
    pub tables: Option<Arc<MeshTables>>,
    /// Inputs of the default tables.
    pub contact: ContactPathParams,
}

/// Inputs of the default time-varying mesh tables ([`super::contact_path`]). All inferred
/// except the cutter radius (Table 1); the params file says how each was chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactPathParams {
    /// Roll-angle nodes per mesh cycle.
    pub nodes: usize,
    /// Radius of the tooth trace (gear cutter nominal radius), m.
    pub cutter_radius: f64,
    /// Lengthwise travel of a tooth pair's contact point per mesh cycle, m.
    pub lengthwise_travel: f64,
    /// Loaded contact ratio εL(T) = light + (heavy − light)·T/(T + torque_scale).
    pub contact_ratio_light: f64,
    pub contact_ratio_heavy: f64,
    /// N·m.
    pub contact_ratio_torque: f64,
    /// Normal pressure angle of the coast flank, rad.
    pub coast_pressure_angle: f64,
    /// Coast-flank stiffness over drive-flank km.
    pub coast_stiffness_ratio: f64,
}

/// Everything the physics model needs.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelParams {
    pub blank: GearBlank,
    pub system: SystemParams,
    pub damping: DampingParams,
    pub mesh: MeshParams,
}
