//! Time-varying, load-dependent mesh characteristics (§2 and §4.3 of the paper): the
//! mesh vectors h(1), h(2) (eqs. (1), (6)–(7)), the friction vectors g(1), g(2)
//! (eqs. (2), (4b), (5b), (7b)), the mesh stiffness km and the LTE eL, tabulated over
//! one mesh cycle of pinion roll angle at several torque levels, for the drive and the
//! coast flank. This is what the paper's loaded tooth contact analysis (CAPP) hands to
//! its dynamic model.
//!
//! - Angle: a periodic cubic spline per torque level ([`super::spline`]), exact at the
//!   nodes and C2 (hence C1) across the wrap of the cycle. The period is one mesh cycle,
//!   2π/z1 rad of pinion roll; roll angle θ corresponds to mesh phase φ = z1·θ (the phase
//!   of the LTE series of §2).
//! - Torque: linear between neighbouring levels, held constant beyond the first and last
//!   (as [`super::mesh::MeshModel`] does for the mean-point model). All levels of a file
//!   share one set of roll angles so that the blend of two levels is the spline of the
//!   blended data, computed in place when the torque changes (no allocation).
//! - Flanks: the drive flank carries the load in forward drive; the coast flank is the
//!   one that meets in back-side contact. A file without coast rows gets the drive flank
//!   mirrored (h → −h, same km and sliding), which is the time-invariant model's back side.
//!
//! Sign convention of the rows (same as the mean-point model, [`super::dynamics`]): n is the
//! direction of the force of the pinion on the gear at that flank's contact; h(l) =
//! {n; r_l × n} in the member's own frame; δ = h(1)·q1 − h(2)·q2 is the approach of that
//! flank pair. So the drive rows have λy(1), λy(2) > 0 and the coast rows < 0. g(l) =
//! {v; r_l × v} with v the unit direction in which the pinion surface slides over the gear
//! in forward drive (the same for both flanks).
//!
//! The reduced model of §4.1 uses the force parts and the y-moments only; the x and z
//! moments are carried through the file for completeness.

use std::sync::Arc;

use super::spline::{Knots, PeriodicSpline, ValueSlope};

/// Which flank pair a row belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub enum Flank {
    /// The flank pair that carries the load in forward drive.
    Drive,
    /// The opposite flank pair, which meets in back-side contact.
    Coast,
}

impl Flank {
    /// Lower-case name ("drive", "coast"), as in the `flank` column of mesh table files.
    pub fn name(self) -> &'static str {
        match self {
            Flank::Drive => "drive",
            Flank::Coast => "coast",
        }
    }
}

/// One row of a mesh table: the mesh at one roll angle, torque and flank (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct MeshRow {
    /// The flank pair of the row.
    pub flank: Flank,
    /// Pinion torque of the level, N·m (> 0).
    pub torque: f64,
    /// Pinion roll angle, rad (mesh phase / z1).
    pub roll_angle: f64,
    /// h(1) = {n; λ} in S1 (1, 1, 1, m, m, m).
    pub h1: [f64; 6],
    /// h(2) in S2.
    pub h2: [f64; 6],
    /// g(1) = {v; τ} in S1.
    pub g1: [f64; 6],
    /// g(2) in S2.
    pub g2: [f64; 6],
    /// Mesh stiffness km, N/m.
    pub km: f64,
    /// Loaded transmission error eL along the line of action, m.
    pub el: f64,
    /// Tooth pairs in contact.
    pub pairs: u32,
    /// Where the row came from (a line number, for error messages; 0 if generated).
    pub line: usize,
}

/// A table that cannot be used, with the line and column of the culprit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}{}: {message}", column.map(|c| format!(", column {c}")).unwrap_or_default())]
pub struct TableError {
    /// Line of the offending row (0 if the table was generated).
    pub line: usize,
    /// Column name, when one column is at fault.
    pub column: Option<&'static str>,
    /// What is wrong.
    pub message: String,
}

fn err(line: usize, column: Option<&'static str>, message: impl Into<String>) -> TableError {
    TableError { line, column, message: message.into() }
}

/// Channels interpolated for the reduced model, in this order.
pub mod ch {
    /// n(1), the line of action in S1: channels 0, 1, 2.
    pub const N1: usize = 0;
    /// λy(1), m.
    pub const L1: usize = 3;
    /// n(2), the line of action in S2: channels 4, 5, 6.
    pub const N2: usize = 4;
    /// λy(2), m.
    pub const L2: usize = 7;
    /// Mesh stiffness km, N/m.
    pub const KM: usize = 8;
    /// Loaded transmission error eL, m.
    pub const EL: usize = 9;
    /// Channels needed without friction.
    pub const FRICTIONLESS: usize = 10;
    /// v(1), the sliding direction in S1: channels 10, 11, 12.
    pub const V1: usize = 10;
    /// τy(1), m.
    pub const T1: usize = 13;
    /// v(2), the sliding direction in S2: channels 14, 15, 16.
    pub const V2: usize = 14;
    /// τy(2), m.
    pub const T2: usize = 17;
    /// Number of channels (with friction).
    pub const ALL: usize = 18;
}

fn channels_of(r: &MeshRow) -> [f64; ch::ALL] {
    [
        r.h1[0], r.h1[1], r.h1[2], r.h1[4], r.h2[0], r.h2[1], r.h2[2], r.h2[4], r.km, r.el, r.g1[0], r.g1[1], r.g1[2],
        r.g1[4], r.g2[0], r.g2[1], r.g2[2], r.g2[4],
    ]
}

/// The tables of one flank: a spline per torque level.
#[derive(Debug, Clone, PartialEq)]
pub struct FlankTable {
    /// Torque levels, N·m, increasing.
    pub torques: Vec<f64>,
    /// The spline of the channels over roll angle, per level.
    pub(crate) levels: Vec<PeriodicSpline<{ ch::ALL }>>,
    /// Tooth pairs in contact per level and node.
    pub pairs: Vec<Vec<u32>>,
    /// Cycle means of the channels per level (trapezoidal over the periodic grid).
    pub means: Vec<[f64; ch::ALL]>,
}

/// Validated mesh tables.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshTables {
    /// Pinion teeth (period = 2π/z1).
    pub z1: u32,
    /// Roll angles of the nodes, rad.
    pub knots: Knots,
    /// The drive flank's tables.
    pub drive: FlankTable,
    /// The coast flank's tables (the mirrored drive flank when `coast_mirrored`).
    pub coast: FlankTable,
    /// True when the file had no coast rows and the drive flank was mirrored.
    pub coast_mirrored: bool,
    /// The rows as loaded (periodic duplicate dropped), for writing and plotting.
    pub rows: Vec<MeshRow>,
}

/// Tolerance on the norm of n and v (unit vectors), and on the values of a closing row
/// that repeats the first one a period later (relative to the column's scale).
const UNIT_TOL: f64 = 1e-6;
const PERIODIC_TOL: f64 = 1e-6;

fn check_row(r: &MeshRow) -> Result<(), TableError> {
    let l = r.line;
    let named: [(&'static str, &[f64]); 6] = [
        ("h1", &r.h1),
        ("h2", &r.h2),
        ("g1", &r.g1),
        ("g2", &r.g2),
        ("km", std::slice::from_ref(&r.km)),
        ("el", std::slice::from_ref(&r.el)),
    ];
    for (name, vals) in named {
        if vals.iter().any(|v| !v.is_finite()) {
            return Err(err(l, Some(name), "value is not finite"));
        }
    }
    if !(r.torque.is_finite() && r.torque > 0.0) {
        return Err(err(l, Some("torque"), format!("torque must be > 0 N·m, got {}", r.torque)));
    }
    if !r.roll_angle.is_finite() {
        return Err(err(l, Some("roll_angle"), "value is not finite"));
    }
    for (name, v) in
        [("h1_nx..h1_nz", &r.h1), ("h2_nx..h2_nz", &r.h2), ("g1_vx..g1_vz", &r.g1), ("g2_vx..g2_vz", &r.g2)]
    {
        let norm = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if (norm - 1.0).abs() > UNIT_TOL {
            return Err(err(l, Some(name), format!("must be a unit vector, its norm is {norm:.9}")));
        }
    }
    if r.km <= 0.0 {
        return Err(err(l, Some("km"), format!("mesh stiffness must be > 0 N/m, got {}", r.km)));
    }
    if r.pairs == 0 {
        return Err(err(l, Some("pairs"), "at least one tooth pair must be in contact"));
    }
    let (sign, want) = match r.flank {
        Flank::Drive => (1.0, "> 0 on the drive flank"),
        Flank::Coast => (-1.0, "< 0 on the coast flank"),
    };
    for (name, lam) in [("h1_ly", r.h1[4]), ("h2_ly", r.h2[4])] {
        if !(sign * lam > 0.0 && lam.is_finite()) {
            return Err(err(
                l,
                Some(name),
                format!("directional rotation radius {lam} m must be {want} (sign convention)"),
            ));
        }
    }
    Ok(())
}

/// The coast flank as the mirror image of the drive flank.
fn mirrored(r: &MeshRow) -> MeshRow {
    let neg = |v: [f64; 6]| v.map(|x| -x);
    MeshRow { flank: Flank::Coast, h1: neg(r.h1), h2: neg(r.h2), ..r.clone() }
}

impl MeshTables {
    /// Validates and builds the tables. `rows` in any order of flank and torque; within a
    /// (flank, torque) level, in increasing roll angle. `min_levels`: torque levels each
    /// flank must have (2 for a user's file, so that load dependence is given).
    pub fn from_rows(rows: Vec<MeshRow>, z1: u32, min_levels: usize) -> Result<MeshTables, TableError> {
        if z1 == 0 {
            return Err(err(0, None, "pinion tooth number must be > 0"));
        }
        let period = std::f64::consts::TAU / z1 as f64;
        if rows.is_empty() {
            return Err(err(0, None, "the table has no rows"));
        }
        for r in &rows {
            check_row(r)?;
        }
        // Levels in order of first appearance, per flank.
        let mut groups: Vec<(Flank, f64, Vec<MeshRow>)> = Vec::new();
        for r in rows {
            match groups.iter_mut().find(|g| g.0 == r.flank && g.1 == r.torque) {
                Some(g) => g.2.push(r),
                None => groups.push((r.flank, r.torque, vec![r])),
            }
        }
        for g in &mut groups {
            let rows = &mut g.2;
            for w in rows.windows(2) {
                if w[1].roll_angle.partial_cmp(&w[0].roll_angle) != Some(std::cmp::Ordering::Greater) {
                    return Err(err(
                        w[1].line,
                        Some("roll_angle"),
                        format!(
                            "roll angles of the {} flank at {} N·m must increase: {} after {}",
                            g.0.name(),
                            g.1,
                            w[1].roll_angle,
                            w[0].roll_angle
                        ),
                    ));
                }
            }
            let (first, last) = (&rows[0], &rows[rows.len() - 1]);
            let span = last.roll_angle - first.roll_angle;
            if (span - period).abs() <= 1e-9 * period {
                // A closing row one period after the first must repeat it.
                let (a, b) = (channels_of(first), channels_of(last));
                for (k, (x, y)) in a.iter().zip(&b).enumerate() {
                    let scale = if k == ch::KM {
                        first.km
                    } else if k == ch::EL {
                        1e-6
                    } else {
                        1.0
                    };
                    if (x - y).abs() > PERIODIC_TOL * scale {
                        return Err(err(
                            last.line,
                            None,
                            format!(
                                "not periodic: this row closes the cycle (roll angle {} = first + 2π/z1) but differs from line {} ({x} vs {y})",
                                last.roll_angle, first.line
                            ),
                        ));
                    }
                }
                rows.pop();
            } else if span >= period {
                return Err(err(
                    last.line,
                    Some("roll_angle"),
                    format!(
                        "the {} flank at {} N·m spans {span} rad, more than one mesh cycle 2π/z1 = {period} rad",
                        g.0.name(),
                        g.1
                    ),
                ));
            }
            if rows.len() < 4 {
                return Err(err(rows[0].line, None, format!("at least 4 roll angles per level, got {}", rows.len())));
            }
        }
        let reference: Vec<f64> = groups[0].2.iter().map(|r| r.roll_angle).collect();
        for g in &groups[1..] {
            let angles: Vec<f64> = g.2.iter().map(|r| r.roll_angle).collect();
            if angles.len() != reference.len() {
                return Err(err(
                    g.2[0].line,
                    None,
                    format!(
                        "every level must use the same roll angles: the {} flank at {} N·m has {} nodes, the first level {}",
                        g.0.name(),
                        g.1,
                        angles.len(),
                        reference.len()
                    ),
                ));
            }
            if let Some(k) = angles.iter().zip(&reference).position(|(a, b)| (a - b).abs() > 1e-12 * period) {
                return Err(err(
                    g.2[k].line,
                    Some("roll_angle"),
                    format!(
                        "every level must use the same roll angles: {} here, {} in the first level",
                        angles[k], reference[k]
                    ),
                ));
            }
        }
        let knots =
            Knots::new(reference, period).ok_or_else(|| err(0, None, "roll angles do not form a periodic grid"))?;
        let drive_levels: Vec<_> = groups.iter().filter(|g| g.0 == Flank::Drive).collect();
        if drive_levels.len() < min_levels.max(1) {
            return Err(err(
                0,
                Some("torque"),
                format!(
                    "at least {min_levels} torque levels of the drive flank are needed, found {}",
                    drive_levels.len()
                ),
            ));
        }
        let mut coast_groups: Vec<(Flank, f64, Vec<MeshRow>)> =
            groups.iter().filter(|g| g.0 == Flank::Coast).cloned().collect();
        let coast_mirrored = coast_groups.is_empty();
        if coast_mirrored {
            coast_groups =
                drive_levels.iter().map(|g| (Flank::Coast, g.1, g.2.iter().map(mirrored).collect())).collect();
        } else if coast_groups.len() < min_levels {
            return Err(err(
                coast_groups[0].2[0].line,
                Some("torque"),
                format!("at least {min_levels} torque levels of the coast flank are needed (or none: the drive flank is then mirrored)"),
            ));
        }
        let build = |mut gs: Vec<(Flank, f64, Vec<MeshRow>)>| -> FlankTable {
            gs.sort_by(|a, b| a.1.total_cmp(&b.1));
            let n = knots.len();
            let mut t = FlankTable { torques: vec![], levels: vec![], pairs: vec![], means: vec![] };
            for (_, torque, rows) in gs {
                let vals: Vec<[f64; ch::ALL]> = rows.iter().map(channels_of).collect();
                let mut mean = [0.0; ch::ALL];
                for i in 0..n {
                    let h = if i + 1 < n {
                        knots.nodes()[i + 1] - knots.nodes()[i]
                    } else {
                        knots.nodes()[0] + period - knots.nodes()[n - 1]
                    };
                    let (a, b) = (channels_of(&rows[i]), channels_of(&rows[(i + 1) % n]));
                    for c in 0..ch::ALL {
                        mean[c] += 0.5 * h * (a[c] + b[c]) / period;
                    }
                }
                t.torques.push(torque);
                t.levels.push(PeriodicSpline::new(&knots, vals));
                t.pairs.push(rows.iter().map(|r| r.pairs).collect());
                t.means.push(mean);
            }
            t
        };
        let mut all_rows: Vec<MeshRow> = groups.iter().flat_map(|g| g.2.iter().cloned()).collect();
        all_rows.sort_by(|a, b| {
            (a.flank as u8)
                .cmp(&(b.flank as u8))
                .then(a.torque.total_cmp(&b.torque))
                .then(a.roll_angle.total_cmp(&b.roll_angle))
        });
        let drive = build(drive_levels.into_iter().cloned().collect());
        let coast = build(coast_groups);
        Ok(MeshTables { z1, knots, drive, coast, coast_mirrored, rows: all_rows })
    }

    /// The tables of flank `f`.
    pub fn flank(&self, f: Flank) -> &FlankTable {
        match f {
            Flank::Drive => &self.drive,
            Flank::Coast => &self.coast,
        }
    }
}

/// (lower level, upper level, weight of the upper) for a torque, clamped at the ends.
pub fn level_weights(torques: &[f64], torque: f64) -> (usize, usize, f64) {
    let last = torques.len() - 1;
    if torques.len() == 1 || torque <= torques[0] {
        return (0, 0, 0.0);
    }
    if torque >= torques[last] {
        return (last, last, 0.0);
    }
    let i = torques.partition_point(|&t| t <= torque).clamp(1, last);
    (i - 1, i, (torque - torques[i - 1]) / (torques[i] - torques[i - 1]))
}

/// One flank blended to the current torque: what the stepping loop evaluates.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ActiveFlank {
    /// The channels' spline blended to the torque.
    pub spline: PeriodicSpline<{ ch::ALL }>,
    /// Cycle means of the channels at this torque.
    pub mean: [f64; ch::ALL],
}

impl ActiveFlank {
    fn at(table: &FlankTable, torque: f64) -> ActiveFlank {
        let mut a = ActiveFlank { spline: table.levels[0].clone(), mean: table.means[0] };
        a.retorque(table, torque);
        a
    }
    fn retorque(&mut self, table: &FlankTable, torque: f64) {
        let (lo, hi, w) = level_weights(&table.torques, torque);
        self.spline.blend_from(&table.levels[lo], &table.levels[hi], w);
        for c in 0..ch::ALL {
            self.mean[c] = table.means[lo][c] + w * (table.means[hi][c] - table.means[lo][c]);
        }
    }
}

/// The time-varying mesh at the current torque, both flanks. Cloning copies the blended
/// splines; changing torque blends in place.
#[derive(Debug, Clone, PartialEq)]
pub struct TvMesh {
    /// The tables blended from.
    pub(crate) tables: Arc<MeshTables>,
    /// The drive flank at `torque`.
    pub(crate) drive: ActiveFlank,
    /// The coast flank at `torque`.
    pub(crate) coast: ActiveFlank,
    /// Pinion torque of the blend, N·m.
    pub(crate) torque: f64,
}

impl TvMesh {
    /// Both flanks of `tables` blended to `torque` (N·m, held at the first and last
    /// levels beyond them); allocates the blended splines.
    pub fn new(tables: Arc<MeshTables>, torque: f64) -> TvMesh {
        let drive = ActiveFlank::at(&tables.drive, torque);
        let coast = ActiveFlank::at(&tables.coast, torque);
        TvMesh { tables, drive, coast, torque }
    }

    /// Re-blend both flanks for a new torque (N·m). No allocation.
    pub fn retorque(&mut self, torque: f64) {
        let t = &self.tables;
        self.drive.retorque(&t.drive, torque);
        self.coast.retorque(&t.coast, torque);
        self.torque = torque;
    }

    /// The first N channels of a flank at mesh phase φ (rad); slopes per rad of φ.
    #[inline]
    pub fn eval<const N: usize>(&self, flank: Flank, phase: f64) -> [ValueSlope; N] {
        let t = &self.tables;
        let inv_z1 = 1.0 / t.z1 as f64;
        let loc = t.knots.locate(phase * inv_z1);
        let f = match flank {
            Flank::Drive => &self.drive,
            Flank::Coast => &self.coast,
        };
        let mut o = f.spline.eval::<N>(loc);
        for v in o.iter_mut() {
            v.1 *= inv_z1;
        }
        o
    }

    /// Cycle mean of f(node values) over the knots of a flank (trapezoidal, periodic).
    pub fn cycle_mean(&self, flank: Flank, f: impl Fn(&[f64; ch::ALL]) -> f64) -> f64 {
        self.cycle_mean_indexed(flank, |_, r| f(r))
    }

    /// The same with the knot index (to pair a coast node with the drive node).
    pub fn cycle_mean_indexed(&self, flank: Flank, f: impl Fn(usize, &[f64; ch::ALL]) -> f64) -> f64 {
        let k = &self.tables.knots;
        let sp = match flank {
            Flank::Drive => &self.drive.spline,
            Flank::Coast => &self.coast.spline,
        };
        let (n, x, p) = (k.len(), k.nodes(), k.period());
        let mut sum = 0.0;
        for i in 0..n {
            let j = (i + 1) % n;
            let h = if j == 0 { x[0] + p - x[i] } else { x[j] - x[i] };
            sum += 0.5 * h * (f(i, sp.row(i)) + f(j, sp.row(j)));
        }
        sum / p
    }

    /// All channels (with friction) or the frictionless ones, padded to all.
    #[inline]
    pub fn eval_all(&self, flank: Flank, phase: f64, friction: bool) -> [ValueSlope; ch::ALL] {
        if friction {
            return self.eval::<{ ch::ALL }>(flank, phase);
        }
        let f = self.eval::<{ ch::FRICTIONLESS }>(flank, phase);
        std::array::from_fn(|c| if c < ch::FRICTIONLESS { f[c] } else { (0.0, 0.0) })
    }
}

/// Tables for tests of this crate and of the crates that read table files
/// (feature `test-support`).
#[cfg(any(test, feature = "test-support"))]
pub mod test_support {
    use super::*;
    use std::f64::consts::TAU;

    /// A small valid table: constant unit vectors, km and eL varying with angle.
    pub fn sample_rows(z1: u32, n: usize, torques: &[f64]) -> Vec<MeshRow> {
        let p = TAU / z1 as f64;
        let mut rows = Vec::new();
        let mut line = 2;
        for &t in torques {
            for i in 0..n {
                let th = p * i as f64 / n as f64;
                let a = 0.1 * (z1 as f64 * th).sin();
                let (s, c) = a.sin_cos();
                rows.push(MeshRow {
                    flank: Flank::Drive,
                    torque: t,
                    roll_angle: th,
                    h1: [c, s, 0.0, 0.0, 0.025 * (1.0 + 0.01 * a), 0.0],
                    h2: [c, 0.0, s, 0.0, 0.1075, 0.0],
                    g1: [0.0, 0.0, 1.0, 0.0, 0.01, 0.0],
                    g2: [0.0, 1.0, 0.0, 0.0, 0.02, 0.0],
                    km: 4e8 + t * 1e5 + 1e7 * a,
                    el: 1e-6 * a,
                    pairs: if i < n / 2 { 1 } else { 2 },
                    line,
                });
                line += 1;
            }
        }
        rows
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh_table::test_support::sample_rows;

    #[test]
    fn builds_mirrors_the_coast_and_interpolates_torque() {
        let t = MeshTables::from_rows(sample_rows(10, 16, &[100.0, 500.0]), 10, 2).unwrap();
        assert!(t.coast_mirrored);
        let mut tv = TvMesh::new(Arc::new(t), 300.0);
        let d = tv.eval_all(Flank::Drive, 0.0, true);
        let c = tv.eval_all(Flank::Coast, 0.0, true);
        assert!((d[ch::KM].0 - (4e8 + 300.0 * 1e5)).abs() < 1e-3);
        assert_eq!(c[ch::L1].0, -d[ch::L1].0);
        assert_eq!(c[ch::KM].0, d[ch::KM].0);
        tv.retorque(1000.0);
        let d = tv.eval_all(Flank::Drive, 0.0, true);
        assert!((d[ch::KM].0 - (4e8 + 500.0 * 1e5)).abs() < 1e-3, "clamped above the last level");
        // Slope per rad of mesh phase: km = … + 1e7·0.1·sin(φ) → 1e6 at φ = 0.
        assert!((d[ch::KM].1 - 1e6).abs() < 1e6 * 0.01, "{}", d[ch::KM].1);
    }

    #[test]
    fn level_weights_clamp_and_interpolate() {
        let t = [113.0, 226.0, 509.0];
        assert_eq!(level_weights(&t, 50.0), (0, 0, 0.0));
        assert_eq!(level_weights(&t, 900.0), (2, 2, 0.0));
        let (a, b, w) = level_weights(&t, 300.0);
        assert_eq!((a, b), (1, 2));
        assert!((w - 74.0 / 283.0).abs() < 1e-15);
        assert_eq!(level_weights(&t, 226.0), (1, 2, 0.0));
    }
}
