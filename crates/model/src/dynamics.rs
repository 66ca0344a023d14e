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
//!
//! Time-varying mesh (NLTV, §4.3): n, λ, the friction vectors, km and eL are taken from
//! [`super::mesh_table`] at the instantaneous mesh phase and the commanded torque. Then
//! - δd = n(1)(φ)·x1 − n(2)(φ)·x2 + a2, and δ̇d includes ωm·(dn(1)/dφ·x1 − dn(2)/dφ·x2):
//!   the exact rate of the paper's δd with its time-varying h (eq. (9) uses δ̇d);
//! - a2 keeps the paper's definition with the instantaneous λ, and its equation is
//!   ä2 = λ1(φ)·θ̈1 − λ2(φ)·θ̈2: the terms in λ̇·θ̇ and λ̈·θ are dropped, as the paper's
//!   transformation of §4.1 does (they are products of the small vibratory rotation and
//!   the small variation of λ);
//! - W0 = T1/Λ1(φ) follows the instantaneous ratio as §3 says; the load torque is the
//!   constant T2 = T1·Λ̄2/Λ̄1 with cycle means, so the rigid-body mode carries no net
//!   torque over a cycle;
//! - cm = 2ζm·sqrt(k̄m·me(λ̄)) from the cycle means (a constant damper: the paper's cm
//!   has no time dependence).
//!
//! The backlash window. Each flank touches at its unloaded position ε0 = eL − W0/k (§3:
//! km = W0/(eL − ε0)), taken with its cycle mean removed so that the window does not
//! move when the load changes (the params' LTE series have zero mean at every load, so
//! their ε0 means would shift by W0/km): along the drive line of action the drive flank
//! touches at P_d = ε0d − ⟨ε0d⟩ and the coast flank at P_c = ε0c/κ − ⟨ε0c/κ⟩ − b_c, both
//! computed with |T1| so a torque reversal crosses the backlash. The drive deflection is
//! s = δd − P_d (at rest s = W0/km, so eq. (9)'s drive branch is unchanged); the coast
//! flank's, measured along its own line of action, is
//!   s_b = δc − κ·P_c,   δc = nc(1)·x1 − nc(2)·x2 + κ·a2,   κ = λc1/λ1,
//! i.e. the coast-flank approach λc1·θ1 − λc2·θ2 = κ·a2 (exact while λc2/λc1 = λ2/λ1,
//! which the conjugate ratio makes true to round-off). δd is thus measured from the
//! drive flank's mean unloaded contact: at rest under drive it is the static deflection
//! W0/km plus the LTE variation. The time-invariant model's coast flank is the drive
//! flank mirrored (κ = −1, nc = −n, the same LTE along its own line), so driving with −T
//! gives the mirror image of +T about δd = −b_c/2. Friction
//! acts along the sliding direction with the magnitude of the normal force on whichever
//! flank is engaged (it does not reverse with the flank: sliding does not).

use std::sync::Arc;

use nalgebra::{SVector, Vector3};

use super::backlash::{Contact, Deflection, MeshLaw};
use super::bearing::Support;
use super::contact_path;
use super::geometry::{mean_point_mesh, GeometryError};
use super::integrator::HybridOde;
use super::mesh::{LoadedMesh, MeshModel};
use super::mesh_table::{ch, Flank, MeshTables, TvMesh};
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

/// Which physics (§4.2–4.3 of the paper).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum ModelKind {
    /// Linear time-invariant: mean-point mesh, the drive-side law everywhere, no separation.
    Lti,
    /// Nonlinear time-invariant: mean-point mesh, three-branch backlash law.
    Nlti,
    /// Nonlinear time-varying: mesh tables over roll angle and torque, backlash, coast flank.
    Nltv,
}

impl ModelKind {
    /// Lower-case name ("lti", "nlti", "nltv"), as in the CLI and the node's messages.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Lti => "lti",
            ModelKind::Nlti => "nlti",
            ModelKind::Nltv => "nltv",
        }
    }
}

/// The geared rotor system built from its parameters.
#[derive(Debug, Clone)]
pub struct GearPair {
    /// The parameters the pair was built from.
    pub params: ModelParams,
    /// Mean-point mesh (time-invariant models) with km and the LTE per torque level.
    pub mesh: MeshModel,
    /// Tables of the time-varying model: the params' own, or built from the blank data.
    pub tables: Arc<MeshTables>,
    /// Pinion bearing support, K_1b and C_1b of eq. (8b).
    pub(crate) pinion: Support,
    /// Gear bearing support, K_2b and C_2b of eq. (8c).
    pub(crate) gear: Support,
    /// kt1, kt2: shaft torsional stiffnesses, N·m/rad.
    pub kt: (f64, f64),
    /// ct1, ct2: shaft torsional damping, N·m·s/rad.
    pub ct: (f64, f64),
}

impl GearPair {
    /// Builds the pair: the mean-point mesh from the blank data, the mesh tables (the
    /// params' own or the default ones of [`contact_path`]), supports and shaft damping.
    /// Errors on blank data out of range or tables that do not fit the gear set.
    pub fn new(params: &ModelParams) -> Result<GearPair, GeometryError> {
        let geometry = mean_point_mesh(&params.blank)?;
        let mesh = MeshModel::new(geometry, &params.mesh);
        let tables = match &params.mesh.tables {
            Some(t) => t.clone(),
            None => Arc::new(contact_path::default_tables(params, &mesh).map_err(|e| {
                GeometryError::OutOfRange(format!(
                    "mesh.contact.*: the default mesh tables cannot be built ({e}); check lengthwise_travel \
                     against the face width and cutter_radius"
                ))
            })?),
        };
        check_tables(&tables, params)?;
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
        Ok(GearPair { params: params.clone(), mesh, tables, pinion, gear, kt, ct })
    }

    /// Equivalent torsional mesh mass me = 1/(λ1²/I1 + λ2²/I2), kg.
    pub fn mesh_mass(&self, lambda1: f64, lambda2: f64) -> f64 {
        let s = &self.params.system;
        1.0 / (lambda1 * lambda1 / s.pinion_inertia + lambda2 * lambda2 / s.gear_inertia)
    }

    /// Mesh damping cm = 2ζm·sqrt(km·me), N·s/m.
    pub fn mesh_damping(&self, km: f64, lambda1: f64, lambda2: f64) -> f64 {
        2.0 * self.params.damping.mesh * (km * self.mesh_mass(lambda1, lambda2)).sqrt()
    }

    /// The right-hand side at an operating point. For `Nltv` this allocates the blended
    /// tables; later changes go through [`GearPairOde::set_mesh`] and
    /// [`GearPairOde::set_phase`], which do not.
    pub fn ode(&self, kind: ModelKind, mesh: LoadedMesh, phase: PhaseSegment) -> GearPairOde {
        let s = &self.params.system;
        let tv = (kind == ModelKind::Nltv).then(|| TvMesh::new(self.tables.clone(), mesh.torque));
        let mut ode = GearPairOde {
            kind,
            law: MeshLaw { km: mesh.km, kc: mesh.km, cm: 0.0 },
            mesh,
            phase,
            z1: self.params.blank.pinion_teeth as f64,
            mu: 0.0,
            backlash: self.params.mesh.backlash,
            w0: 0.0,
            t1: mesh.torque,
            t2: 0.0,
            f1: Vector3::zeros(),
            f2: Vector3::zeros(),
            big_l1: 0.0,
            big_l2: 0.0,
            inv_m1: 1.0 / s.pinion_mass,
            inv_m2: 1.0 / s.gear_mass,
            inv_i: [1.0 / s.driver_inertia, 1.0 / s.pinion_inertia, 1.0 / s.gear_inertia, 1.0 / s.load_inertia],
            pinion: self.pinion,
            gear: self.gear,
            kt: self.kt,
            ct: self.ct,
            tv,
            lte_override: false,
            km_override: None,
            coast_loaded: false,
            ref_d: 0.0,
            ref_c: 0.0,
        };
        ode.set_mesh(self, mesh, false, None);
        ode
    }
}

/// Tables must fit the gear set and keep Λ = λ + μτ away from zero for either sense of
/// rotation (W0 = T1/Λ).
fn check_tables(t: &MeshTables, params: &ModelParams) -> Result<(), GeometryError> {
    if t.z1 != params.blank.pinion_teeth {
        return Err(GeometryError::OutOfRange(format!(
            "mesh tables are for z1 = {} teeth, the gear set has {}",
            t.z1, params.blank.pinion_teeth
        )));
    }
    let mu = params.mesh.friction;
    for r in &t.rows {
        for (l, tau, name) in [(r.h1[4], r.g1[4], "λy(1)"), (r.h2[4], r.g2[4], "λy(2)")] {
            if (l.abs() - mu * tau.abs()) <= 0.1 * l.abs() {
                return Err(GeometryError::OutOfRange(format!(
                    "mesh tables line {}: with mesh.friction {mu} the friction radius τ = {tau} m nearly cancels {name} = {l} m",
                    r.line
                )));
            }
        }
    }
    Ok(())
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
    /// Constant speed `omega` (rad/s) from time `t0` (s) and pinion angle `theta0` (rad).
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
/// stepping loop needs, precomputed. Changing the operating point does not allocate.
#[derive(Debug, Clone)]
pub struct GearPairOde {
    /// Which physics.
    pub(crate) kind: ModelKind,
    /// km, kc and cm; in NLTV km and kc here are cycle means (the instant's are in
    /// [`MeshInstant`]).
    pub law: MeshLaw,
    /// Mean-point mesh at the torque (NLTI, LTI), and the LTE series.
    pub mesh: LoadedMesh,
    /// Nominal pinion rotation (angle, speed) of the segment under way.
    pub(crate) phase: PhaseSegment,
    /// Pinion teeth z1 (mesh phase = z1 × pinion angle).
    pub z1: f64,
    /// μ signed with the direction of rotation.
    mu: f64,
    /// b_c, m.
    backlash: f64,
    /// Nominal W0 = T1/Λ̄1, N (instantaneous in NLTV: [`MeshInstant::w0`]).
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
    /// The blended tables (NLTV only).
    tv: Option<TvMesh>,
    /// NLTV: take eL from `mesh.lte` instead of the tables.
    lte_override: bool,
    /// NLTV: a constant km (N/m) instead of the tables' (both flanks).
    km_override: Option<f64>,
    /// T1 < 0: the coast flank carries the load.
    coast_loaded: bool,
    /// Cycle means of the unloaded positions ε0 of the drive flank and (in the drive
    /// measure, ε0c/κ) of the coast flank, m: removed so the backlash window stays put.
    ref_d: f64,
    ref_c: f64,
}

/// The drive-flank mesh at one instant (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshInstant {
    /// Line-of-action unit vectors n(1) in S1 and n(2) in S2.
    pub(crate) n1: Vector3<f64>,
    pub(crate) n2: Vector3<f64>,
    /// dn/dφ, per rad of mesh phase.
    pub(crate) dn1: Vector3<f64>,
    pub(crate) dn2: Vector3<f64>,
    /// λy(1), λy(2), m.
    pub(crate) lambda1: f64,
    pub(crate) lambda2: f64,
    /// Λl = λl + μτl, m.
    pub(crate) big_l1: f64,
    pub(crate) big_l2: f64,
    /// n + μ·v: direction of the contact force with friction.
    pub(crate) f1: Vector3<f64>,
    pub(crate) f2: Vector3<f64>,
    /// km, N/m.
    pub km: f64,
    /// eL, m, and deL/dφ, m/rad.
    pub(crate) el: f64,
    pub(crate) del: f64,
    /// T1/Λ1, N: the drive flank's static load when it carries the torque (T1 ≥ 0); not
    /// meaningful in coast driving (see [`CoastInstant::w0`]).
    pub w0: f64,
}

/// One flank from the tables at one instant (see `GearPairOde::flank_values`).
struct FlankValues {
    n1: Vector3<f64>,
    n2: Vector3<f64>,
    dn1: Vector3<f64>,
    dn2: Vector3<f64>,
    l1: f64,
    l2: f64,
    f1: Vector3<f64>,
    f2: Vector3<f64>,
    big_l1: f64,
    big_l2: f64,
    km: f64,
    el: (f64, f64),
}

/// The coast flank at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoastInstant {
    /// Coast-flank line-of-action unit vectors in S1 and S2.
    pub(crate) n1: Vector3<f64>,
    pub(crate) n2: Vector3<f64>,
    /// Their derivatives dn/dφ, per rad of mesh phase.
    pub(crate) dn1: Vector3<f64>,
    pub(crate) dn2: Vector3<f64>,
    /// κ = λc1/λ1.
    pub kappa: f64,
    /// Λcl = λcl + μτl of the coast flank, m.
    pub(crate) big_l1: f64,
    pub(crate) big_l2: f64,
    /// n + μ·v of the coast flank.
    pub(crate) f1: Vector3<f64>,
    pub(crate) f2: Vector3<f64>,
    /// kc, N/m.
    pub kc: f64,
    /// Coast-flank LTE eLc, m.
    pub el: f64,
    /// deLc/dφ, m per rad of mesh phase.
    pub(crate) del: f64,
    /// T1/Λc1, N: the coast flank's static load when it carries the torque (T1 < 0).
    pub w0: f64,
}

/// Mesh quantities at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshKinematics {
    /// DTE of the loaded flank, m: δd, or in coast driving the coast approach δc/κ (in
    /// the drive sign, so a mirror-image coast flank gives δd).
    pub dte: f64,
    /// eL along the drive line of action, m (in coast driving the coast flank's LTE, eLc/κ).
    pub el: f64,
    /// Deflections of both flanks (m, m/s); the coast part only when asked for.
    pub d: Deflection,
    /// The drive flank at this instant.
    pub m: MeshInstant,
}

#[inline]
fn v3(y: &State, i: usize) -> Vector3<f64> {
    Vector3::new(y[i], y[i + 1], y[i + 2])
}

#[inline]
fn vv(o: &[(f64, f64)], i: usize) -> (Vector3<f64>, Vector3<f64>) {
    (Vector3::new(o[i].0, o[i + 1].0, o[i + 2].0), Vector3::new(o[i].1, o[i + 1].1, o[i + 2].1))
}

impl GearPairOde {
    /// New operating point: mesh (torque, km, LTE) and, for NLTV, whether eL and km are
    /// overridden. No allocation.
    pub fn set_mesh(&mut self, pair: &GearPair, mesh: LoadedMesh, lte_override: bool, km_override: Option<f64>) {
        self.mesh = mesh;
        self.t1 = mesh.torque;
        self.mu = pair.params.mesh.friction * self.phase.omega0.signum();
        self.lte_override = lte_override;
        self.km_override = km_override;
        self.coast_loaded = mesh.torque < 0.0;
        let mu = self.mu;
        // Cycle means of both flanks: λ1, λ2, τ1, τ2 of the drive, then of the coast flank.
        let (lambda1, lambda2, tau1, tau2, km, kc, coast) = match &mut self.tv {
            Some(tv) => {
                tv.retorque(mesh.torque.abs());
                let (d, c) = (&tv.drive.mean, &tv.coast.mean);
                let km = km_override.unwrap_or(d[ch::KM]);
                let kc = km_override.unwrap_or(c[ch::KM]);
                (d[ch::L1], d[ch::L2], d[ch::T1], d[ch::T2], km, kc, (c[ch::L1], c[ch::L2], c[ch::T1], c[ch::T2]))
            }
            None => (
                mesh.lambda1,
                mesh.lambda2,
                mesh.tau1,
                mesh.tau2,
                mesh.km,
                mesh.km,
                (-mesh.lambda1, -mesh.lambda2, mesh.tau1, mesh.tau2),
            ),
        };
        self.big_l1 = lambda1 + mu * tau1;
        self.big_l2 = lambda2 + mu * tau2;
        let (loaded_l1, loaded_l2) = if self.coast_loaded {
            (coast.0 + mu * coast.2, coast.1 + mu * coast.3)
        } else {
            (self.big_l1, self.big_l2)
        };
        self.w0 = mesh.torque / loaded_l1;
        self.t2 = self.w0 * loaded_l2;
        self.f1 = mesh.n1 + mesh.slide1 * mu;
        self.f2 = mesh.n2 + mesh.slide2 * mu;
        self.law = MeshLaw { km, kc, cm: pair.mesh_damping(km, lambda1, lambda2) };
        self.set_references();
    }

    /// ref_d, ref_c: cycle means of ε0 = eL − |T1|/(|Λ|·k) per flank (no allocation).
    fn set_references(&mut self) {
        let ta = self.t1.abs();
        let mu = self.mu;
        let lte_mean = self.mesh.lte.mean;
        let Some(tv) = &self.tv else {
            let m = &self.mesh;
            self.ref_d = lte_mean - ta / (self.big_l1.abs() * m.km);
            self.ref_c = -(lte_mean - ta / ((-m.lambda1 + mu * m.tau1).abs() * m.km));
            return;
        };
        let km_of = |v: f64| self.km_override.unwrap_or(v);
        let el_of = |v: f64| if self.lte_override { lte_mean } else { v };
        self.ref_d = tv.cycle_mean(Flank::Drive, |r| {
            el_of(r[ch::EL]) - ta / ((r[ch::L1] + mu * r[ch::T1]).abs() * km_of(r[ch::KM]))
        });
        let d = &tv.drive;
        self.ref_c = tv.cycle_mean_indexed(Flank::Coast, |i, r| {
            let kappa = r[ch::L1] / d.spline.node(i, ch::L1);
            (el_of(r[ch::EL]) - ta / ((r[ch::L1] + mu * r[ch::T1]).abs() * km_of(r[ch::KM]))) / kappa
        });
    }

    /// New phase law (speed segment). μ takes the sign of the speed at the segment's start
    /// (a ramp through zero keeps it until the ramp ends; zero speed counts as forward).
    /// No allocation.
    pub fn set_phase(&mut self, pair: &GearPair, phase: PhaseSegment) {
        let flip = phase.omega0.signum() != self.phase.omega0.signum();
        self.phase = phase;
        if flip {
            let (m, lo, ko) = (self.mesh, self.lte_override, self.km_override);
            self.set_mesh(pair, m, lo, ko);
        }
    }

    /// Mesh phase φ = z1·θ(t), rad.
    #[inline]
    pub fn mesh_phase(&self, t: f64) -> f64 {
        self.z1 * self.phase.angle(t)
    }

    /// Mesh frequency, Hz.
    pub fn mesh_frequency(&self, t: f64) -> f64 {
        self.z1 * self.phase.speed(t) / std::f64::consts::TAU
    }

    /// A flank's tabulated values at mesh phase φ, with friction folded into the force
    /// directions and radii (f = n + μv, Λ = λ + μτ) and km overridden if asked.
    #[inline]
    fn flank_values(&self, tv: &TvMesh, flank: Flank, phase: f64) -> FlankValues {
        let mu = self.mu;
        let o = tv.eval_all(flank, phase, mu != 0.0);
        let (n1, dn1) = vv(&o, ch::N1);
        let (n2, dn2) = vv(&o, ch::N2);
        let (l1, l2) = (o[ch::L1].0, o[ch::L2].0);
        let (mut f1, mut f2, mut big_l1, mut big_l2) = (n1, n2, l1, l2);
        if mu != 0.0 {
            f1 = n1 + vv(&o, ch::V1).0 * mu;
            f2 = n2 + vv(&o, ch::V2).0 * mu;
            big_l1 = l1 + mu * o[ch::T1].0;
            big_l2 = l2 + mu * o[ch::T2].0;
        }
        let km = self.km_override.unwrap_or(o[ch::KM].0);
        FlankValues { n1, n2, dn1, dn2, l1, l2, f1, f2, big_l1, big_l2, km, el: o[ch::EL] }
    }

    /// The drive flank at time t.
    #[inline]
    pub fn instant(&self, t: f64) -> MeshInstant {
        let phase = self.mesh_phase(t);
        let Some(tv) = &self.tv else {
            let m = &self.mesh;
            let (el, del) = m.lte.eval(phase);
            return MeshInstant {
                n1: m.n1,
                n2: m.n2,
                dn1: Vector3::zeros(),
                dn2: Vector3::zeros(),
                lambda1: m.lambda1,
                lambda2: m.lambda2,
                big_l1: self.big_l1,
                big_l2: self.big_l2,
                f1: self.f1,
                f2: self.f2,
                km: self.law.km,
                el,
                del,
                w0: self.w0,
            };
        };
        let v = self.flank_values(tv, Flank::Drive, phase);
        let (n1, n2, dn1, dn2, lambda1, lambda2) = (v.n1, v.n2, v.dn1, v.dn2, v.l1, v.l2);
        let (el, del) = if self.lte_override { self.mesh.lte.eval(phase) } else { v.el };
        let (f1, f2, big_l1, big_l2, km) = (v.f1, v.f2, v.big_l1, v.big_l2, v.km);
        MeshInstant { n1, n2, dn1, dn2, lambda1, lambda2, big_l1, big_l2, f1, f2, km, el, del, w0: self.t1 / big_l1 }
    }

    /// The coast flank at time t (the mirrored drive flank in the time-invariant models).
    #[inline]
    pub fn coast(&self, t: f64, m: &MeshInstant) -> CoastInstant {
        let Some(tv) = &self.tv else {
            let mesh = &self.mesh;
            let mu = self.mu;
            return CoastInstant {
                n1: -m.n1,
                n2: -m.n2,
                dn1: Vector3::zeros(),
                dn2: Vector3::zeros(),
                kappa: -1.0,
                big_l1: -m.lambda1 + mu * mesh.tau1,
                big_l2: -m.lambda2 + mu * mesh.tau2,
                f1: -m.n1 + mesh.slide1 * mu,
                f2: -m.n2 + mesh.slide2 * mu,
                kc: m.km,
                el: m.el,
                del: m.del,
                w0: self.t1 / (-m.lambda1 + mu * mesh.tau1),
            };
        };
        let v = self.flank_values(tv, Flank::Coast, self.mesh_phase(t));
        let (n1, n2, dn1, dn2, l1, f1, f2, big_l1, big_l2, kc) =
            (v.n1, v.n2, v.dn1, v.dn2, v.l1, v.f1, v.f2, v.big_l1, v.big_l2, v.km);
        let (el, del) = if self.lte_override { (m.el, m.del) } else { v.el };
        CoastInstant {
            n1,
            n2,
            dn1,
            dn2,
            kappa: l1 / m.lambda1,
            big_l1,
            big_l2,
            f1,
            f2,
            kc,
            el,
            del,
            w0: self.t1 / big_l1,
        }
    }

    /// Where each flank touches, along the drive line of action (m, the origin of δd):
    /// the unloaded positions ε0 = eL − W0/k of §3 with their cycle means removed, the
    /// coast flank a backlash b_c behind. They depend on the load magnitude only, not on
    /// its sign, so a torque reversal crosses the backlash.
    #[inline]
    fn touch_positions(&self, m: &MeshInstant, c: Option<&CoastInstant>) -> (f64, Option<f64>) {
        let ta = self.t1.abs();
        let pd = m.el - ta / (m.big_l1.abs() * m.km) - self.ref_d;
        let pc = c.map(|c| (c.el - ta / (c.big_l1.abs() * c.kc)) / c.kappa - self.ref_c - self.backlash);
        (pd, pc)
    }

    /// δd, eL and the deflections at (t, y); `coast` also measures the coast flank (it
    /// must be given when the coast flank carries the load).
    #[inline]
    fn kinematics_with(&self, t: f64, y: &State, m: &MeshInstant, coast: Option<&CoastInstant>) -> MeshKinematics {
        let (x1, x2, v1, v2) = (v3(y, 0), v3(y, 3), v3(y, 9), v3(y, 12));
        let wm = self.z1 * self.phase.speed(t);
        let dte = m.n1.dot(&x1) - m.n2.dot(&x2) + y[7];
        let mut dte_rate = m.n1.dot(&v1) - m.n2.dot(&v2) + y[16];
        if self.tv.is_some() {
            dte_rate += wm * (m.dn1.dot(&x1) - m.dn2.dot(&x2));
        }
        let (pd, pc) = self.touch_positions(m, coast);
        let s = dte - pd;
        let sd = dte_rate - m.del * wm;
        let (Some(c), Some(pc)) = (coast, pc) else {
            let el = pd + m.w0 / m.km;
            return MeshKinematics { dte, el, d: Deflection { s, sd, sb: 0.0, sbd: 0.0 }, m: *m };
        };
        let dc = c.n1.dot(&x1) - c.n2.dot(&x2) + c.kappa * y[7];
        let mut dc_rate = c.n1.dot(&v1) - c.n2.dot(&v2) + c.kappa * y[16];
        if self.tv.is_some() {
            dc_rate += wm * (c.dn1.dot(&x1) - c.dn2.dot(&x2));
        }
        let d = Deflection { s, sd, sb: dc - c.kappa * pc, sbd: dc_rate - c.del * wm };
        if self.coast_loaded {
            // DTE and loaded TE of the loaded (coast) flank, in the drive flank's sign.
            let el = pc + c.w0 / (c.kc * c.kappa);
            return MeshKinematics { dte: dc / c.kappa, el, d, m: *m };
        }
        MeshKinematics { dte, el: pd + m.w0 / m.km, d, m: *m }
    }

    /// δd, eL and both flanks' deflections at (t, y).
    fn kinematics(&self, t: f64, y: &State) -> (MeshKinematics, CoastInstant) {
        let m = self.instant(t);
        let c = self.coast(t, &m);
        (self.kinematics_with(t, y, &m, Some(&c)), c)
    }

    /// The mesh force law's state for the model kind (the linear model stays on the
    /// loaded flank).
    #[inline]
    pub fn effective(&self, mode: Contact) -> Contact {
        match self.kind {
            ModelKind::Lti if self.coast_loaded => Contact::BackSide,
            ModelKind::Lti => Contact::DriveSide,
            ModelKind::Nlti | ModelKind::Nltv => mode,
        }
    }

    #[inline]
    fn law_at(&self, m: &MeshInstant, kc: f64) -> MeshLaw {
        MeshLaw { km: m.km, kc, cm: self.law.cm }
    }

    /// Kinematics, dynamic mesh force along the drive line of action (N, negative on the
    /// coast flank) and the loaded flank's static load (N, signed the same way) at (t, y)
    /// in state `mode`. The coast flank is evaluated only when it is engaged or loaded.
    #[inline]
    pub fn outputs(&self, t: f64, y: &State, mode: Contact) -> (MeshKinematics, f64, f64) {
        let m = self.instant(t);
        let mode = self.effective(mode);
        let c = (self.coast_loaded || mode == Contact::BackSide).then(|| self.coast(t, &m));
        let k = self.kinematics_with(t, y, &m, c.as_ref());
        let law = self.law_at(&m, c.as_ref().map_or(m.km, |c| c.kc));
        let force = match mode {
            Contact::BackSide => -law.force(Contact::BackSide, &k.d),
            other => law.force(other, &k.d),
        };
        let static_force = match (&c, self.coast_loaded) {
            (Some(c), true) => -c.w0,
            _ => m.w0,
        };
        (k, force, static_force)
    }

    /// Static equilibrium at time t (mean force W0, δd = eL): a start without transient
    /// from the mean load.
    pub fn equilibrium(&self, t: f64) -> State {
        let m = self.instant(t);
        let c = self.coast(t, &m);
        let (f, f1, f2) = if self.coast_loaded { (c.w0, c.f1, c.f2) } else { (m.w0, m.f1, m.f2) };
        let x1 = -(f1 * f).component_div(&self.pinion.k);
        let x2 = (f2 * f).component_div(&self.gear.k);
        let a1 = -self.t1 / self.kt.0;
        let a3 = self.t2 / self.kt.1;
        let (pd, pc) = self.touch_positions(&m, Some(&c));
        // The loaded flank deflected by its static load: s = W0/km, or s_b = W0/kc.
        let a2 = match (self.coast_loaded, pc) {
            (true, Some(pc)) => (c.kappa * pc + c.w0 / c.kc - c.n1.dot(&x1) + c.n2.dot(&x2)) / c.kappa,
            _ => pd + m.w0 / m.km - m.n1.dot(&x1) + m.n2.dot(&x2),
        };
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
        let mode = self.effective(mode);
        let m = self.instant(t);
        // Force on the gear (+) and pinion (−) as p·(direction), moments as p·Λ.
        let (p1, p2, q1, q2) = match mode {
            Contact::DriveSide => {
                let c = if self.coast_loaded { Some(self.coast(t, &m)) } else { None };
                let k = self.kinematics_with(t, y, &m, c.as_ref());
                let f = self.law_at(&m, m.km).force(Contact::DriveSide, &k.d);
                (m.f1 * f, m.f2 * f, f * m.big_l1, f * m.big_l2)
            }
            Contact::BackSide => {
                let c = self.coast(t, &m);
                let k = self.kinematics_with(t, y, &m, Some(&c));
                let f = self.law_at(&m, c.kc).force(Contact::BackSide, &k.d);
                (c.f1 * f, c.f2 * f, f * c.big_l1, f * c.big_l2)
            }
            Contact::Separated => (Vector3::zeros(), Vector3::zeros(), 0.0, 0.0),
        };
        let (x1, v1, x2, v2) = (v3(y, 0), v3(y, 9), v3(y, 3), v3(y, 12));
        let acc1 = -(self.pinion.k.component_mul(&x1) + self.pinion.c.component_mul(&v1) + p1) * self.inv_m1;
        let acc2 = -(self.gear.k.component_mul(&x2) + self.gear.c.component_mul(&v2) - p2) * self.inv_m2;
        let shaft1 = self.kt.0 * y[6] + self.ct.0 * y[15];
        let shaft2 = self.kt.1 * y[8] + self.ct.1 * y[17];
        let [ie, i1, i2, io] = self.inv_i;
        let th_e = (self.t1 + shaft1) * ie;
        let th_1 = (-shaft1 - q1) * i1;
        let th_2 = (-shaft2 + q2) * i2;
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
        d[16] = m.lambda1 * th_1 - m.lambda2 * th_2;
        d[17] = th_2 - th_o;
        d
    }

    #[inline]
    fn guard(&self, t: f64, y: &State, mode: Contact) -> f64 {
        match self.kind {
            ModelKind::Lti => f64::INFINITY,
            ModelKind::Nlti | ModelKind::Nltv => {
                let m = self.instant(t);
                if mode == Contact::DriveSide && !self.coast_loaded {
                    let k = self.kinematics_with(t, y, &m, None);
                    return self.law_at(&m, m.km).guard(mode, &k.d);
                }
                let c = self.coast(t, &m);
                let k = self.kinematics_with(t, y, &m, Some(&c));
                self.law_at(&m, c.kc).guard(mode, &k.d)
            }
        }
    }

    fn classify(&self, t: f64, y: &State) -> Contact {
        match self.kind {
            ModelKind::Lti => self.effective(Contact::DriveSide),
            ModelKind::Nlti | ModelKind::Nltv => {
                let (k, c) = self.kinematics(t, y);
                self.law_at(&k.m, c.kc).classify(&k.d)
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
