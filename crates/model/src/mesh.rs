//! Mesh characteristics at a torque level: mesh vectors h(1), h(2) (eqs. (6)–(7)),
//! friction vectors g(1), g(2), averaged mesh stiffness km and the LTE eL.
//!
//! In this time-invariant form the vectors are those of the mean point
//! ([`super::geometry`]); km and eL come per torque level from the parameters and are
//! interpolated linearly in torque (clamped at the end levels). The query
//! [`LoadedMesh::at_phase`] takes the mesh phase, so a time-varying table (vectors and km
//! varying with pinion roll angle) can stand behind the same call.
//!
//! Reduced model (§4.1): only the rotation about each member's own Y axis is kept, so of
//! each 6-vector h(l) = {n_x n_y n_z λ_x λ_y λ_z} the force part and λ_y are used.

use nalgebra::Vector3;

use super::geometry::MeanPointMesh;
use super::lte::Lte;
use super::params::MeshParams;

/// Mesh vectors and characteristics at one torque.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadedMesh {
    /// Pinion torque this was built for, N·m.
    pub torque: f64,
    /// Line-of-action unit vector in the pinion frame S1.
    pub n1: Vector3<f64>,
    /// λy(1), m.
    pub lambda1: f64,
    /// Line-of-action unit vector in the gear frame S2.
    pub n2: Vector3<f64>,
    /// λy(2), m.
    pub lambda2: f64,
    /// Unit sliding direction in S1 (force part of g(1)).
    pub slide1: Vector3<f64>,
    /// τy(1): friction rotation radius of the pinion, m.
    pub tau1: f64,
    /// Unit sliding direction in S2 (force part of g(2)).
    pub slide2: Vector3<f64>,
    /// τy(2), m.
    pub tau2: f64,
    /// Averaged mesh stiffness km, N/m.
    pub km: f64,
    /// Loaded transmission error along the line of action.
    pub lte: Lte,
}

/// Values of the mesh at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshSample {
    /// eL, m.
    pub el: f64,
    /// deL/dφ, m per rad of mesh phase.
    pub del_dphase: f64,
}

impl LoadedMesh {
    /// Mesh values at mesh phase φ (rad, 2π per mesh cycle).
    #[inline]
    pub fn at_phase(&self, phase: f64) -> MeshSample {
        let (el, del_dphase) = self.lte.eval(phase);
        MeshSample { el, del_dphase }
    }
}

/// The torque-dependent, mean-point mesh model.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshModel {
    /// The mean-point mesh the vectors come from.
    pub geometry: MeanPointMesh,
    levels: Vec<(f64, f64, Lte)>,
}

impl MeshModel {
    /// `params.levels` must be non-empty and sorted by torque (validated upstream).
    pub fn new(geometry: MeanPointMesh, params: &MeshParams) -> MeshModel {
        let levels = params.levels.iter().map(|l| (l.torque, l.stiffness, Lte::from_series(&l.lte))).collect();
        MeshModel { geometry, levels }
    }

    /// Torque levels of the model, N·m.
    pub fn torque_levels(&self) -> impl Iterator<Item = f64> + '_ {
        self.levels.iter().map(|l| l.0)
    }

    /// The mesh at pinion torque `torque` (N·m): km and LTE interpolated linearly between
    /// the neighbouring levels, held constant beyond the first and last.
    pub fn at_torque(&self, torque: f64) -> LoadedMesh {
        let (km, lte) = self.interpolate(torque);
        self.with(torque, km, lte)
    }

    /// The mesh with a given km and LTE (used by analyses that override them).
    pub fn with(&self, torque: f64, km: f64, lte: Lte) -> LoadedMesh {
        let g = &self.geometry;
        let v3 = |h: &nalgebra::Vector6<f64>| Vector3::new(h[0], h[1], h[2]);
        LoadedMesh {
            torque,
            n1: v3(&g.h1),
            lambda1: g.h1[4],
            n2: v3(&g.h2),
            lambda2: g.h2[4],
            slide1: v3(&g.g1),
            tau1: g.g1[4],
            slide2: v3(&g.g2),
            tau2: g.g2[4],
            km,
            lte,
        }
    }

    fn interpolate(&self, torque: f64) -> (f64, Lte) {
        // Levels are load magnitudes: coast torque (< 0) uses |T1|.
        let torque = torque.abs();
        let l = &self.levels;
        if l.len() == 1 || torque <= l[0].0 {
            return (l[0].1, l[0].2);
        }
        let last = l.len() - 1;
        if torque >= l[last].0 {
            return (l[last].1, l[last].2);
        }
        let i = l.iter().position(|x| x.0 > torque).unwrap_or(last).max(1);
        let (a, b) = (&l[i - 1], &l[i]);
        let w = (torque - a.0) / (b.0 - a.0);
        (a.1 + w * (b.1 - a.1), Lte::blend(&a.2, &b.2, w))
    }
}
