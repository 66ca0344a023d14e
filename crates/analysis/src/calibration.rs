//! Fitting the inferred parameters that Table 2 pins down.
//!
//! - Bending levers: the pure-translation modes (Table 2 modes 5 and 8) of the §4.1 model
//!   are exactly sqrt(k_lat/m) (isotropic lateral support, direction orthogonal to the
//!   line of action), so L = sqrt(kb / (m·(2πf)² − k_support)) solves them in closed form.
//! - km per torque: bisection on km so that the highest mode equals Table 2's mode 9 at
//!   that torque (mode 9 is the mesh mode; it rises monotonically with km).
//!
//! These are calibrations, not validations: the fitted modes match by construction and
//! are reported as such.

use super::table2::{PAPER, TORQUES};
use hypoid_model::dynamics::GearPair;
use hypoid_model::modal::{linear_model, modes};
use hypoid_model::params::ModelParams;

/// The fitted values.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Calibration {
    /// m
    pub pinion_bending_lever: f64,
    /// m
    pub gear_bending_lever: f64,
    /// (torque N·m, km N/m) for the Table 2 torques.
    pub stiffness: Vec<(f64, f64)>,
}

fn lever(kb: f64, mass: f64, f_hz: f64, k_support: f64) -> Option<f64> {
    let extra = mass * (std::f64::consts::TAU * f_hz).powi(2) - k_support;
    (extra > 0.0 && kb > 0.0).then(|| (kb / extra).sqrt())
}

/// km (N/m) giving the highest mode `f9` (Hz) at `torque`, by bisection on log km.
pub fn fit_stiffness(params: &ModelParams, torque: f64, f9: f64) -> Option<f64> {
    let pair = GearPair::new(params).ok()?;
    let top = |km: f64| {
        let base = pair.mesh.at_torque(torque);
        let mesh = pair.mesh.with(torque, km, base.lte);
        modes(&linear_model(&pair, &mesh)).last().map(|m| m.frequency_hz)
    };
    let (mut lo, mut hi) = (1e6f64.ln(), 1e11f64.ln());
    if top(lo.exp())? > f9 || top(hi.exp())? < f9 {
        return None;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if top(mid.exp())? < f9 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some((0.5 * (lo + hi)).exp())
}

/// Fit levers, then km at each Table 2 torque. None if a target is unreachable.
pub fn calibrate(params: &ModelParams) -> Option<Calibration> {
    let s = &params.system;
    let pl = lever(s.pinion_bending_stiffness, s.pinion_mass, PAPER[7].frequency_hz[0], s.lateral_support_stiffness)?;
    let gl = lever(s.gear_bending_stiffness, s.gear_mass, PAPER[4].frequency_hz[0], s.lateral_support_stiffness)?;
    let mut p = params.clone();
    p.system.pinion_bending_lever = pl;
    p.system.gear_bending_lever = gl;
    let stiffness = TORQUES
        .iter()
        .enumerate()
        .map(|(i, &t)| fit_stiffness(&p, t, PAPER[8].frequency_hz[i]).map(|k| (t, k)))
        .collect::<Option<Vec<_>>>()?;
    Some(Calibration { pinion_bending_lever: pl, gear_bending_lever: gl, stiffness })
}
