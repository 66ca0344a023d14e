//! Default time-varying mesh tables for a gear set without loaded tooth contact
//! analysis: the mean-point mesh of [`super::geometry`] made time-varying by the travel
//! of each tooth pair's contact point through its engagement, and by the alternation
//! between one and two pairs in contact (§4.3, Figs. 6–7 of the paper).
//!
//! This stands in for the paper's CAPP analysis, which we do not have. Every choice
//! below is a modelling choice, not a result; users with their own LTCA bring tables
//! instead (`mesh.tables`). The choices:
//! 1. Loaded contact ratio εL(T) = εlight + (εheavy − εlight)·T/(T + Tε): more of the
//!    flank carries load as torque rises (the paper: "larger tooth surface areas are in
//!    contact under higher torque"). With 1 < εL < 2 the number of pairs alternates
//!    between 1 and 2 (Fig. 7): pair j is engaged while uj = (x + j)/εL ∈ (0, 1), x the
//!    fraction of the mesh cycle.
//! 2. A pair's contact point moves through its engagement along the tooth trace τ by
//!    `lengthwise_travel` per mesh cycle (a localized bearing pattern: it covers part of
//!    the face, not all of it) and along the flank normal by λ1·2π/z1 per cycle (the
//!    normal pitch: one pitch of pinion roll moves the flank that far along n; this
//!    component changes no λ), centred on the mean point at uj = ½.
//! 3. The flank normal turns about the pitch-plane normal by s/rc as the point moves a
//!    lengthwise distance s: the tooth trace of a face-milled gear is an arc of the cutter
//!    radius rc (Table 1's gear cutter nominal radius). Along the profile the normal of a
//!    generated flank stays close to the line of action, as for involutes, so no turn is
//!    modelled there. The turned normal is then made conjugate, n·v12 = 0 at the moved
//!    point (v12 the relative velocity): this keeps λ2/λ1 = z2/z1 at every node.
//! 4. Pair stiffness rises and falls over the engagement as sin(π·uj) (ease-off makes a
//!    pair pick up load gradually); pairs share load in proportion to stiffness
//!    (compatibility of deflection, as in eq. (3)). The equivalent vectors are the
//!    load-weighted sums of eqs. (4)–(5), written as a unit normal with the radii
//!    scaled by the same factor (so the force measure is the load along that unit normal).
//! 5. km(θ) follows the summed pair stiffness, scaled so its cycle mean equals the
//!    level's km (the Table 2 calibration, and Fig. 5's trend); the coast flank's is
//!    `coast_stiffness_ratio` times that.
//! 6. eL(θ) is the level's LTE series (Fig. 4's trend, see the params file) sampled at
//!    φ = z1·θ, the same excitation as the time-invariant model. The coast rows carry
//!    the same series (used only for what they are printed for: a back-side contact in
//!    forward drive uses the coast flank's vectors and stiffness, not its LTE).
//! 7. The coast flank normal is −cos αc·ν + sin αc·m (ν the in-plane flank direction of
//!    the drive flank, m the pitch-plane normal), αc its own pressure angle: hypoid
//!    flanks are asymmetric.
//!
//! At light load εL is smaller, so a single pair carries the load for longer and the
//! equivalent point follows it further: the vectors vary more, as Fig. 6 shows.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3, Vector6};

use super::geometry::{GeometryError, MeanPointMesh};
use super::lte::Lte;
use super::mesh::MeshModel;
use super::mesh_table::{Flank, MeshRow, MeshTables};
use super::params::ModelParams;

/// Loaded contact ratio at torque T (N·m).
pub fn contact_ratio(p: &super::params::ContactPathParams, torque: f64) -> f64 {
    p.contact_ratio_light + (p.contact_ratio_heavy - p.contact_ratio_light) * torque / (torque + p.contact_ratio_torque)
}

fn check(p: &ModelParams) -> Result<(), GeometryError> {
    let c = &p.mesh.contact;
    let bad = |what: &str| Err(GeometryError::OutOfRange(format!("mesh.contact.{what}")));
    if c.nodes < 8 {
        return bad("nodes must be at least 8");
    }
    if !(c.cutter_radius > 0.0 && c.cutter_radius.is_finite()) {
        return bad("cutter_radius must be > 0");
    }
    if !(c.lengthwise_travel >= 0.0 && c.lengthwise_travel.is_finite()) {
        return bad("lengthwise_travel must be ≥ 0");
    }
    for (name, e) in [("contact_ratio_light", c.contact_ratio_light), ("contact_ratio_heavy", c.contact_ratio_heavy)] {
        if !(e > 1.0 && e < 3.0) {
            return bad(&format!("{name} must be in (1, 3), got {e}"));
        }
    }
    if !(c.contact_ratio_torque > 0.0 && c.contact_ratio_torque.is_finite()) {
        return bad("contact_ratio_torque must be > 0");
    }
    if !(c.coast_pressure_angle > 0.0 && c.coast_pressure_angle < 0.8) {
        return bad("coast_pressure_angle must be in (0, 0.8) rad");
    }
    if !(c.coast_stiffness_ratio > 0.0 && c.coast_stiffness_ratio.is_finite()) {
        return bad("coast_stiffness_ratio must be > 0");
    }
    Ok(())
}

struct Pair {
    h1: Vector6<f64>,
    h2: Vector6<f64>,
    g1: Vector6<f64>,
    g2: Vector6<f64>,
    k: f64,
}

fn six(frame: &Matrix3<f64>, r: &Vector3<f64>, v: &Vector3<f64>) -> Vector6<f64> {
    let f = frame.transpose() * v;
    let m = frame.transpose() * r.cross(v);
    Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z)
}

/// One tooth pair at engagement progress u ∈ (0, 1) on a flank with normal `n0` at P.
fn pair(g: &MeanPointMesh, u_ratio: f64, n0: &Vector3<f64>, p: &ModelParams, u: f64, el: f64) -> Pair {
    let c = &p.mesh.contact;
    let z1 = p.blank.pinion_teeth as f64;
    let s = (u - 0.5) * el; // mesh cycles from the mean point
    let s_len = s * c.lengthwise_travel;
    let s_n = s * g.lambda1() * std::f64::consts::TAU / z1;
    let tau = g.trace.normalize();
    let r = g.point + tau * s_len + n0 * s_n;
    let turn = Rotation3::from_axis_angle(&Unit::new_normalize(g.pitch_normal), s_len / c.cutter_radius);
    let (e1, e2, o1) = (g.pinion_axis, g.gear_axis, g.pinion_origin);
    let (r1, r2) = (r - o1, r);
    let v12 = u_ratio * e1.cross(&r1) - e2.cross(&r2);
    let vhat = v12.normalize();
    let mut n = turn * n0;
    n = (n - vhat * n.dot(&vhat)).normalize();
    let v = (v12 - n * v12.dot(&n)).normalize();
    Pair {
        h1: six(&g.pinion_frame, &r1, &n),
        h2: six(&g.gear_frame, &r2, &n),
        g1: six(&g.pinion_frame, &r1, &v),
        g2: six(&g.gear_frame, &r2, &v),
        k: (std::f64::consts::PI * u).sin(),
    }
}

fn arr(v: &Vector6<f64>) -> [f64; 6] {
    [v[0], v[1], v[2], v[3], v[4], v[5]]
}

/// The rows of the default tables (both flanks, every torque level of the params).
pub fn default_rows(p: &ModelParams, g: &MeanPointMesh) -> Result<Vec<MeshRow>, GeometryError> {
    check(p)?;
    let c = &p.mesh.contact;
    let z1 = p.blank.pinion_teeth as f64;
    let u_ratio = p.blank.gear_teeth as f64 / z1;
    let period = std::f64::consts::TAU / z1;
    let m = g.pitch_normal;
    let (sc, cc) = c.coast_pressure_angle.sin_cos();
    let coast_normal = (-cc * g.in_plane + sc * m).normalize();
    let mut rows = Vec::new();
    for (flank, n0, k_ratio) in [(Flank::Drive, g.normal, 1.0), (Flank::Coast, coast_normal, c.coast_stiffness_ratio)] {
        for level in &p.mesh.levels {
            let el = contact_ratio(c, level.torque);
            let lte = Lte::from_series(&level.lte);
            let mut level_rows = Vec::with_capacity(c.nodes);
            let mut ks = Vec::with_capacity(c.nodes);
            for i in 0..c.nodes {
                let x = i as f64 / c.nodes as f64;
                let pairs: Vec<Pair> = (0..3)
                    .map(|j| (x + j as f64) / el)
                    .filter(|&u| u > 0.0 && u < 1.0)
                    .map(|u| pair(g, u_ratio, &n0, p, u, el))
                    .collect();
                let ksum: f64 = pairs.iter().map(|q| q.k).sum();
                let mut h1 = Vector6::zeros();
                let mut h2 = Vector6::zeros();
                let mut g1 = Vector6::zeros();
                let mut g2 = Vector6::zeros();
                for q in &pairs {
                    let w = q.k / ksum;
                    h1 += q.h1 * w;
                    h2 += q.h2 * w;
                    g1 += q.g1 * w;
                    g2 += q.g2 * w;
                }
                let nn = h1.fixed_rows::<3>(0).norm();
                let vn = g1.fixed_rows::<3>(0).norm();
                h1 /= nn;
                h2 /= h2.fixed_rows::<3>(0).norm();
                g1 /= vn;
                g2 /= g2.fixed_rows::<3>(0).norm();
                ks.push(ksum * nn * nn);
                level_rows.push(MeshRow {
                    flank,
                    torque: level.torque,
                    roll_angle: period * x,
                    h1: arr(&h1),
                    h2: arr(&h2),
                    g1: arr(&g1),
                    g2: arr(&g2),
                    km: 0.0,
                    el: lte.eval(std::f64::consts::TAU * x).0,
                    pairs: pairs.len() as u32,
                    line: 0,
                });
            }
            let mean = ks.iter().sum::<f64>() / ks.len() as f64;
            for (r, k) in level_rows.iter_mut().zip(&ks) {
                r.km = level.stiffness * k_ratio * k / mean;
            }
            rows.extend(level_rows);
        }
    }
    Ok(rows)
}

/// The default tables of a gear set (see the module doc).
pub fn default_tables(p: &ModelParams, mesh: &MeshModel) -> Result<MeshTables, GeometryError> {
    let rows = default_rows(p, &mesh.geometry)?;
    MeshTables::from_rows(rows, p.blank.pinion_teeth, 1)
        .map_err(|e| GeometryError::OutOfRange(format!("default mesh tables: {e}")))
}
