//! Linear time-invariant model: modal analysis (§4.2, Table 2) and the frequency-domain
//! forced response used to check the time integration.
//!
//! Assembled in the absolute coordinates [x1 y1 z1 θ1 x2 y2 z2 θ2 θE θO] where M, K and
//! C are symmetric: M q̈ + (C + cm·h hᵀ) q̇ + (K + km·h hᵀ) q = h·(km·eL + cm·ėL), with
//! h = {h(1); −h(2)} so that δd = h·q (eqs. (6a), (7a), (8) linearised about the drive
//! side, μ = 0 as in the paper's linear analysis). The rigid-body mode (ω = 0) is
//! dropped. This assembly is independent of the reduced relative-coordinate equations in
//! [`super::dynamics`], so agreement between the two is a check of both.

use nalgebra::{Complex, DMatrix, DVector, SMatrix, SVector, SymmetricEigen};

use super::dynamics::GearPair;
use super::mesh::LoadedMesh;

/// Number of absolute coordinates.
pub const DOF: usize = 10;
/// Names of the absolute coordinates (for dominant-coordinate lists).
pub const NAMES: [&str; DOF] = ["x1", "y1", "z1", "theta_1", "x2", "y2", "z2", "theta_2", "theta_e", "theta_o"];

/// Share of a mode's kinetic energy above which a coordinate counts as dominant.
pub const DOMINANT_SHARE: f64 = 0.10;

type Mat = SMatrix<f64, DOF, DOF>;
type Vec10 = SVector<f64, DOF>;

/// Linear matrices at one torque.
#[derive(Debug, Clone)]
pub struct LinearModel {
    /// Mass matrix, kg (kg·m² on rotations).
    pub(crate) mass: Mat,
    /// Structural stiffness plus km·h hᵀ, N/m (N·m/rad on rotations).
    pub stiffness: Mat,
    /// Structural damping plus cm·h hᵀ.
    pub damping: Mat,
    /// Mesh vector over the absolute coordinates.
    pub h: Vec10,
    /// Mesh stiffness km, N/m.
    pub(crate) km: f64,
    /// Mesh damping cm, N·s/m.
    pub(crate) cm: f64,
}

/// One normal mode.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Mode {
    /// 1-based, by increasing frequency.
    pub index: usize,
    /// Undamped natural frequency, Hz.
    pub frequency_hz: f64,
    /// Modal damping ratio φᵀCφ / (2ω φᵀMφ).
    pub damping_ratio: f64,
    /// Coordinates with at least `DOMINANT_SHARE` of the modal kinetic energy, largest first.
    pub dominant: Vec<String>,
    /// Kinetic energy share of each coordinate (order of `NAMES`).
    pub energy_share: Vec<f64>,
    /// Mass-normalised mode shape over the absolute coordinates.
    pub shape: Vec<f64>,
}

/// Assemble the linear model for a loaded mesh.
pub fn linear_model(pair: &GearPair, mesh: &LoadedMesh) -> LinearModel {
    let s = &pair.params.system;
    let mut m = Mat::zeros();
    for (i, v) in [
        s.pinion_mass,
        s.pinion_mass,
        s.pinion_mass,
        s.pinion_inertia,
        s.gear_mass,
        s.gear_mass,
        s.gear_mass,
        s.gear_inertia,
        s.driver_inertia,
        s.load_inertia,
    ]
    .into_iter()
    .enumerate()
    {
        m[(i, i)] = v;
    }
    let mut k = Mat::zeros();
    let mut c = Mat::zeros();
    for j in 0..3 {
        k[(j, j)] = pair.pinion.k[j];
        c[(j, j)] = pair.pinion.c[j];
        k[(4 + j, 4 + j)] = pair.gear.k[j];
        c[(4 + j, 4 + j)] = pair.gear.c[j];
    }
    let mut spring = |a: usize, b: usize, kv: f64, cv: f64| {
        for (mat, v) in [(&mut k, kv), (&mut c, cv)] {
            mat[(a, a)] += v;
            mat[(b, b)] += v;
            mat[(a, b)] -= v;
            mat[(b, a)] -= v;
        }
    };
    spring(3, 8, pair.kt.0, pair.ct.0);
    spring(7, 9, pair.kt.1, pair.ct.1);
    let h = Vec10::from_column_slice(&[
        mesh.n1.x,
        mesh.n1.y,
        mesh.n1.z,
        mesh.lambda1,
        -mesh.n2.x,
        -mesh.n2.y,
        -mesh.n2.z,
        -mesh.lambda2,
        0.0,
        0.0,
    ]);
    let cm = pair.mesh_damping(mesh.km, mesh.lambda1, mesh.lambda2);
    let hh = h * h.transpose();
    LinearModel { mass: m, stiffness: k + hh * mesh.km, damping: c + hh * cm, h, km: mesh.km, cm }
}

/// Normal modes of the linear model, rigid-body mode removed, sorted by frequency.
pub fn modes(lm: &LinearModel) -> Vec<Mode> {
    let inv_sqrt = Vec10::from_fn(|i, _| 1.0 / lm.mass[(i, i)].sqrt());
    let a = Mat::from_fn(|i, j| inv_sqrt[i] * lm.stiffness[(i, j)] * inv_sqrt[j]);
    let a = (a + a.transpose()) * 0.5;
    let eig = SymmetricEigen::new(a);
    let mut order: Vec<usize> = (0..DOF).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    // The smallest eigenvalue is the rigid-body rotation (≈ 0 up to round-off).
    order
        .into_iter()
        .skip(1)
        .enumerate()
        .map(|(idx, col)| {
            let w2 = eig.eigenvalues[col].max(0.0);
            let w = w2.sqrt();
            let phi = eig.eigenvectors.column(col).component_mul(&inv_sqrt);
            let modal_mass = (phi.transpose() * lm.mass * phi)[(0, 0)];
            let modal_damp = (phi.transpose() * lm.damping * phi)[(0, 0)];
            let ke: Vec<f64> = (0..DOF).map(|i| lm.mass[(i, i)] * phi[i] * phi[i]).collect();
            let total: f64 = ke.iter().sum();
            let share: Vec<f64> = ke.iter().map(|e| e / total).collect();
            let mut dom: Vec<usize> = (0..DOF).filter(|&i| share[i] >= DOMINANT_SHARE).collect();
            dom.sort_by(|&i, &j| share[j].total_cmp(&share[i]));
            Mode {
                index: idx + 1,
                frequency_hz: w / std::f64::consts::TAU,
                damping_ratio: modal_damp / (2.0 * w * modal_mass),
                dominant: dom.into_iter().map(|i| NAMES[i].to_string()).collect(),
                energy_share: share,
                shape: phi.iter().copied().collect(),
            }
        })
        .collect()
}

/// Steady-state harmonic response to an LTE harmonic eL = E·cos(ωt).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HarmonicResponse {
    /// Complex amplitude of the dynamic mesh force, N.
    pub mesh_force: Complex<f64>,
    /// Complex amplitude of δd, m.
    pub dte: Complex<f64>,
}

/// Solve (K − ω²M + iωC)Q = h·(km + iωcm)·E for an LTE harmonic of amplitude E (m) at
/// ω (rad/s).
pub fn harmonic_response(lm: &LinearModel, omega: f64, amplitude: f64) -> HarmonicResponse {
    let n = DOF;
    let iw = Complex::new(0.0, omega);
    let a = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| {
        Complex::new(lm.stiffness[(i, j)] - omega * omega * lm.mass[(i, j)], 0.0) + iw * lm.damping[(i, j)]
    });
    let z = Complex::new(lm.km, 0.0) + iw * lm.cm;
    let rhs = DVector::<Complex<f64>>::from_fn(n, |i, _| z * lm.h[i] * amplitude);
    let q = a.lu().solve(&rhs).unwrap_or_else(|| DVector::from_element(n, Complex::new(f64::NAN, 0.0)));
    let dte: Complex<f64> = (0..n).map(|i| q[i] * lm.h[i]).sum();
    HarmonicResponse { mesh_force: z * (dte - amplitude), dte }
}
