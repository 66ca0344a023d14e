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
    /// Loaded contact ratio εL(T) = light + (heavy − light)·T/(T + T_s), T the pinion
    /// torque: its light-load limit (T → 0).
    pub contact_ratio_light: f64,
    /// The heavy-load limit of εL (T → ∞).
    pub contact_ratio_heavy: f64,
    /// The torque scale T_s of εL(T), N·m.
    pub contact_ratio_torque: f64,
    /// Normal pressure angle of the coast flank, rad.
    pub coast_pressure_angle: f64,
    /// Coast-flank stiffness over drive-flank km.
    pub coast_stiffness_ratio: f64,
}

/// Everything the physics model needs.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelParams {
    /// Gear blank data (Table 1, "Gear data", and the inferred design angles).
    pub blank: GearBlank,
    /// Inertias, masses and stiffnesses.
    pub system: SystemParams,
    /// Damping ratios.
    pub damping: DampingParams,
    /// Backlash, friction, mesh levels and tables.
    pub mesh: MeshParams,
}

// The built-in defaults: the gear set of `params/cheng_lim_2003.yaml`, which
// hypoid_config's test `the_defaults_are_the_params_file` holds equal to these.

/// Table 1's system data and the fitted bending levers.
impl Default for SystemParams {
    fn default() -> Self {
        SystemParams {
            pinion_inertia: 8.3e-3,
            pinion_mass: 12.0,
            driver_inertia: 5.5e-3,
            load_inertia: 0.10,
            gear_mass: 49.5,
            gear_inertia: 0.52,
            pinion_bending_stiffness: 1.0e6,
            pinion_torsional_stiffness: 1.0e4,
            gear_bending_stiffness: 8.0e6,
            gear_torsional_stiffness: 5.0e5,
            axial_support_stiffness: 1.0e8,
            lateral_support_stiffness: 3.0e8,
            pinion_bending_lever: 0.116657,
            gear_bending_lever: 0.374727,
        }
    }
}

/// Damping ratios of 0.02 (the paper: 0.01–0.02).
impl Default for DampingParams {
    fn default() -> Self {
        DampingParams { mesh: 0.02, support: 0.02, shaft: 0.02 }
    }
}

/// The contact path of the time-varying mesh.
impl Default for ContactPathParams {
    fn default() -> Self {
        ContactPathParams {
            nodes: 64,
            cutter_radius: 0.1143,
            lengthwise_travel: 0.012,
            contact_ratio_light: 1.1,
            contact_ratio_heavy: 1.9,
            contact_ratio_torque: 250.0,
            coast_pressure_angle: 0.3491,
            coast_stiffness_ratio: 0.9,
        }
    }
}

/// 0.1 mm backlash, no friction, the four torque levels (113, 226, 509, 790 N·m).
impl Default for MeshParams {
    fn default() -> Self {
        let level = |torque: f64, stiffness: f64, cos: [f64; 3], sin: [f64; 3]| MeshLevel {
            torque,
            stiffness,
            lte: LteSeries { mean: 0.0, cos: cos.to_vec(), sin: sin.to_vec() },
        };
        MeshParams {
            backlash: 1.0e-4,
            friction: 0.0,
            levels: vec![
                level(113.0, 3.4325e8, [1.8e-6, 0.30e-6, 0.12e-6], [0.5e-6, 0.10e-6, 0.05e-6]),
                level(226.0, 4.9657e8, [1.2e-6, 0.30e-6, 0.12e-6], [0.3e-6, 0.10e-6, 0.05e-6]),
                level(509.0, 5.5936e8, [0.5e-6, 0.28e-6, 0.12e-6], [0.1e-6, 0.10e-6, 0.05e-6]),
                level(790.0, 5.67e8, [0.4e-6, 0.28e-6, 0.12e-6], [0.1e-6, 0.10e-6, 0.05e-6]),
            ],
            tables: None,
            contact: ContactPathParams::default(),
        }
    }
}

/// The paper's gear set.
impl Default for ModelParams {
    fn default() -> Self {
        ModelParams {
            blank: GearBlank::default(),
            system: SystemParams::default(),
            damping: DampingParams::default(),
            mesh: MeshParams::default(),
        }
    }
}
