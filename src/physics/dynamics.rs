//! Equations of motion of the hypoid geared rotor system, eqs. (8a)–(8d), reduced as in
//! §4.1 of the paper.
//!
//! Coordinates kept: pinion and gear translations x, y, z in their own frames (Y axial)
//! and the rotation of each about its own Y axis (θ1, θ2), driver θE and load θO torsion;
//! the pitch and yaw rotations are dropped as in §4.1. The four rotations are replaced by
//! relative coordinates that remove the rigid-body mode:
//!   a1 = θ1 − θE (rad), a2 = λ1·θ1 − λ2·θ2 (m), a3 = θ2 − θO (rad).
//! (The paper writes a2 = λ2θ2 − λ1θ1 with its opposite sign of h(2); with the common
//! normal n used here, a2 is the torsional part of the mesh approach δd.) State: 9
//! displacements then 9 velocities, 18 states.
//!
//! Sign convention (departs from the paper's printed signs, which are not consistent
//! between eqs. (8a) and (8b)): n is the unit normal along which the pinion pushes the
//! gear; h(1) = {n; λ1}, h(2) = {n; λ2} in each member's frame; δd = h(1)·q1 − h(2)·q2
//! (the paper's DTE). The mesh force F (N, > 0 on the drive side) acts as −F·(h(1) + μ·g(1))
//! on the pinion and +F·(h(2) + μ·g(2)) on the gear, g(l) = {v; τ} with v the direction
//! in which the pinion surface slides over the gear (eqs. (4b), (5b), (6b), (7b)). The
//! driver torque T1 acts on θE; the load torque is T2 = W0·Λ2 with
//! W0 = T1/Λ1 the equivalent normal load of §3 (Λl = λl + μ·τl; the paper's λ − μτ in its
//! sign of τ), so the rigid-body mode carries no net torque and the gear set turns at the
//! commanded pinion speed; the mesh phase integrates that speed.

use nalgebra::{SVector, Vector3};

use super::backlash::{Contact, MeshLaw};
use super::bearing::Support;
use super::geometry::{mean_point_mesh, GeometryError};
use super::integrator::HybridOde;
use super::mesh::{LoadedMesh, MeshModel};
use super::params::ModelParams;

/// Number of states (9 displacements, 9 velocities).
pub const STATES: usize = 18;
/// The state vector: [x1 y1 z1 x2 y2 z2 a1 a2 a3 | their rates], SI.
pub type State = SVector<f64, STATES>;

/// Names and units of the 9 displacement coordinates, in state order.
pub const COORDINATES: [(&str, &str); 9] = [
    ("x1", "m"),
    ("y1", "m"),
    ("z1", "m"),
    ("x2", "m"),
    ("y2", "m"),
    ("z2", "m"),
    ("a1", "rad"),
    ("a2", "m"),
    ("a3", "rad"),
];

/// Which physics: linear (no backlash) or nonlinear with backlash; both with the
/// time-invariant (mean-point) mesh vectors of this module.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum ModelKind {
    /// Linear time-invariant: the drive-side law everywhere, no separation.
    Lti,
    /// Nonlinear time-invariant: three-branch backlash law.
    Nlti,
}

/// The geared rotor system built from its parameters.
#[derive(Debug, Clone)]
pub struct GearPair {
    pub params: ModelParams,
    pub mesh: MeshModel,
    pub pinion: Support,
    pub gear: Support,
    /// kt1, kt2: shaft torsional stiffnesses, N·m/rad.
    pub kt: (f64, f64),
    /// ct1, ct2: shaft torsional damping, N·m·s/rad.
    pub ct: (f64, f64),
}

impl GearPair {
    pub fn new(params: &ModelParams) -> Result<GearPair, GeometryError> {
        let geometry = mean_point_mesh(&params.blank)?;
        let s = &params.system;
        let z = params.damping.support;
        let pinion = Support::new(s.pinion_mass, s.pinion_lateral_stiffness(), s.axial_support_stiffness, z);
        let gear = Support::new(s.gear_mass, s.gear_lateral_stiffness(), s.axial_support_stiffness, z);
        let pair = |i1: f64, i2: f64| i1 * i2 / (i1 + i2);
        let zt = params.damping.shaft;
        let kt = (s.pinion_torsional_stiffness, s.gear_torsional_stiffness);
        let ct = (
            2.0 * zt * (kt.0 * pair(s.driver_inertia, s.pinion_inertia)).sqrt(),
            2.0 * zt * (kt.1 * pair(s.gear_inertia, s.load_inertia)).sqrt(),
        );
        Ok(GearPair { params: params.clone(), mesh: MeshModel::new(geometry, &params.mesh), pinion, gear, kt, ct })
    }

    /// Equivalent torsional mesh mass me = 1/(λ1²/I1 + λ2²/I2), kg.
    pub fn mesh_mass(&self, m: &LoadedMesh) -> f64 {
        let s = &self.params.system;
        1.0 / (m.lambda1 * m.lambda1 / s.pinion_inertia + m.lambda2 * m.lambda2 / s.gear_inertia)
    }

    /// Mesh damping cm = 2ζm·sqrt(km·me), N·s/m.
    pub fn mesh_damping(&self, m: &LoadedMesh) -> f64 {
        2.0 * self.params.damping.mesh * (m.km * self.mesh_mass(m)).sqrt()
    }

    /// The right-hand side at an operating point.
    pub fn ode(&self, kind: ModelKind, mesh: LoadedMesh, phase: PhaseSegment) -> GearPairOde {
        let s = &self.params.system;
        let mu = self.params.mesh.friction * phase.omega0.signum();
        let big_l1 = mesh.lambda1 + mu * mesh.tau1;
        let big_l2 = mesh.lambda2 + mu * mesh.tau2;
        let w0 = mesh.torque / big_l1;
        GearPairOde {
            kind,
            law: MeshLaw { km: mesh.km, cm: self.mesh_damping(&mesh), backlash: self.params.mesh.backlash },
            mesh,
            phase,
            z1: self.params.blank.pinion_teeth as f64,
            w0,
            t1: mesh.torque,
            t2: w0 * big_l2,
            f1: mesh.n1 + mesh.slide1 * mu,
            f2: mesh.n2 + mesh.slide2 * mu,
            big_l1,
            big_l2,
            inv_m1: 1.0 / s.pinion_mass,
            inv_m2: 1.0 / s.gear_mass,
            inv_i: [1.0 / s.driver_inertia, 1.0 / s.pinion_inertia, 1.0 / s.gear_inertia, 1.0 / s.load_inertia],
            pinion: self.pinion,
            gear: self.gear,
            kt: self.kt,
            ct: self.ct,
        }
    }
}

/// Nominal pinion rotation over a segment of constant angular acceleration:
/// θ(t) = θ0 + Ω0·(t − t0) + ½α(t − t0)², so run-ups are continuous in phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseSegment {
    /// Segment start, s.
    pub t0: f64,
    /// Nominal pinion angle at t0, rad.
    pub theta0: f64,
    /// Pinion speed at t0, rad/s.
    pub omega0: f64,
    /// Pinion angular acceleration, rad/s².
    pub alpha: f64,
}

impl PhaseSegment {
    pub fn constant(t0: f64, theta0: f64, omega: f64) -> Self {
        PhaseSegment { t0, theta0, omega0: omega, alpha: 0.0 }
    }
    /// Nominal pinion angle, rad.
    #[inline]
    pub fn angle(&self, t: f64) -> f64 {
        let d = t - self.t0;
        self.theta0 + d * (self.omega0 + 0.5 * self.alpha * d)
    }
    /// Pinion speed, rad/s.
    #[inline]
    pub fn speed(&self, t: f64) -> f64 {
        self.omega0 + self.alpha * (t - self.t0)
    }
}

/// The right-hand side of the reduced equations at one operating point: everything the
/// stepping loop needs, precomputed, no allocation.
#[derive(Debug, Clone, Copy)]
pub struct GearPairOde {
    pub kind: ModelKind,
    pub law: MeshLaw,
    pub mesh: LoadedMesh,
    pub phase: PhaseSegment,
    /// Pinion teeth z1 (mesh phase = z1 × pinion angle).
    pub z1: f64,
    /// W0 = T1/Λ1, N.
    pub w0: f64,
    /// Driver torque T1, N·m.
    pub t1: f64,
    /// Load torque T2, N·m.
    pub t2: f64,
    f1: Vector3<f64>,
    f2: Vector3<f64>,
    big_l1: f64,
    big_l2: f64,
    inv_m1: f64,
    inv_m2: f64,
    inv_i: [f64; 4],
    pinion: Support,
    gear: Support,
    kt: (f64, f64),
    ct: (f64, f64),
}

/// Mesh quantities at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshKinematics {
    /// δd, m.
    pub dte: f64,
    /// eL, m.
    pub el: f64,
    /// s = δd − eL + W0/km, m.
    pub s: f64,
    /// ṡ, m/s.
    pub sd: f64,
}

#[inline]
fn v3(y: &State, i: usize) -> Vector3<f64> {
    Vector3::new(y[i], y[i + 1], y[i + 2])
}

impl GearPairOde {
    /// Mesh phase φ = z1·θ(t), rad.
    #[inline]
    pub fn mesh_phase(&self, t: f64) -> f64 {
        self.z1 * self.phase.angle(t)
    }

    /// Mesh frequency, Hz.
    pub fn mesh_frequency(&self, t: f64) -> f64 {
        self.z1 * self.phase.speed(t) / std::f64::consts::TAU
    }

    #[inline]
    pub fn kinematics(&self, t: f64, y: &State) -> MeshKinematics {
        let m = &self.mesh;
        let dte = m.n1.dot(&v3(y, 0)) - m.n2.dot(&v3(y, 3)) + y[7];
        let dte_rate = m.n1.dot(&v3(y, 9)) - m.n2.dot(&v3(y, 12)) + y[16];
        let ms = m.at_phase(self.mesh_phase(t));
        let wm = self.z1 * self.phase.speed(t);
        MeshKinematics { dte, el: ms.el, s: dte - ms.el + self.w0 / self.law.km, sd: dte_rate - ms.del_dphase * wm }
    }

    /// The mesh force law's state for the model kind.
    #[inline]
    fn effective(&self, mode: Contact) -> Contact {
        match self.kind {
            ModelKind::Lti => Contact::DriveSide,
            ModelKind::Nlti => mode,
        }
    }

    /// Mesh force, N.
    #[inline]
    pub fn mesh_force(&self, k: &MeshKinematics, mode: Contact) -> f64 {
        self.law.force(self.effective(mode), k.s, k.sd)
    }

    /// Static equilibrium at time t (mean force W0, δd = eL): a start without transient
    /// from the mean load.
    pub fn equilibrium(&self, t: f64) -> State {
        let f = self.w0;
        let x1 = -(self.f1 * f).component_div(&self.pinion.k);
        let x2 = (self.f2 * f).component_div(&self.gear.k);
        let a1 = -self.t1 / self.kt.0;
        let a3 = f * self.big_l2 / self.kt.1;
        let el = self.mesh.at_phase(self.mesh_phase(t)).el;
        let a2 = el - self.mesh.n1.dot(&x1) + self.mesh.n2.dot(&x2);
        let mut y = State::zeros();
        y.fixed_rows_mut::<3>(0).copy_from(&x1);
        y.fixed_rows_mut::<3>(3).copy_from(&x2);
        y[6] = a1;
        y[7] = a2;
        y[8] = a3;
        y
    }

    /// Support forces of pinion and gear in their own frames, N.
    #[inline]
    pub fn bearing_forces(&self, y: &State) -> (Vector3<f64>, Vector3<f64>) {
        (self.pinion.force(&v3(y, 0), &v3(y, 9)), self.gear.force(&v3(y, 3), &v3(y, 12)))
    }
}

impl HybridOde<STATES> for GearPairOde {
    type Mode = Contact;

    #[inline]
    fn rhs(&self, t: f64, y: &State, mode: Contact) -> State {
        let k = self.kinematics(t, y);
        let f = self.mesh_force(&k, mode);
        let (x1, v1, x2, v2) = (v3(y, 0), v3(y, 9), v3(y, 3), v3(y, 12));
        let acc1 = -(self.pinion.k.component_mul(&x1) + self.pinion.c.component_mul(&v1) + self.f1 * f) * self.inv_m1;
        let acc2 = -(self.gear.k.component_mul(&x2) + self.gear.c.component_mul(&v2) - self.f2 * f) * self.inv_m2;
        let shaft1 = self.kt.0 * y[6] + self.ct.0 * y[15];
        let shaft2 = self.kt.1 * y[8] + self.ct.1 * y[17];
        let [ie, i1, i2, io] = self.inv_i;
        let th_e = (self.t1 + shaft1) * ie;
        let th_1 = (-shaft1 - f * self.big_l1) * i1;
        let th_2 = (-shaft2 + f * self.big_l2) * i2;
        let th_o = (-self.t2 + shaft2) * io;
        let mut d = State::zeros();
        for i in 0..9 {
            d[i] = y[i + 9];
        }
        d[9] = acc1.x;
        d[10] = acc1.y;
        d[11] = acc1.z;
        d[12] = acc2.x;
        d[13] = acc2.y;
        d[14] = acc2.z;
        d[15] = th_1 - th_e;
        d[16] = self.mesh.lambda1 * th_1 - self.mesh.lambda2 * th_2;
        d[17] = th_2 - th_o;
        d
    }

    #[inline]
    fn guard(&self, t: f64, y: &State, mode: Contact) -> f64 {
        match self.kind {
            ModelKind::Lti => f64::INFINITY,
            ModelKind::Nlti => {
                let k = self.kinematics(t, y);
                self.law.guard(mode, k.s, k.sd)
            }
        }
    }

    fn classify(&self, t: f64, y: &State) -> Contact {
        match self.kind {
            ModelKind::Lti => Contact::DriveSide,
            ModelKind::Nlti => {
                let k = self.kinematics(t, y);
                self.law.classify(k.s, k.sd)
            }
        }
    }

    fn abs_scale(&self) -> State {
        // Displacements in m or rad weigh 1; rates are scaled by a 2 kHz reference so a
        // displacement tolerance means the same at the top of the band.
        let w = std::f64::consts::TAU * 2000.0;
        State::from_fn(|i, _| if i < 9 { 1.0 } else { w })
    }
}
