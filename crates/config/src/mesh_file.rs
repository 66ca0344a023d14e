//! The mesh table file: time-varying mesh characteristics from a user's loaded tooth
//! contact analysis, or the default tables written by `hypoid_dynamics mesh-tables`.
//!
//! Format: CSV, one row per (flank, torque level, roll angle), SI units; lines starting
//! with `#` and blank lines are ignored; the first other line is the header, naming
//! these columns in any order:
//!
//! | column | unit | meaning |
//! |---|---|---|
//! | `flank` | — | `drive` or `coast` (coast rows optional: the drive flank is mirrored) |
//! | `torque` | N·m | pinion torque of the level (> 0); at least two levels |
//! | `roll_angle` | rad | pinion roll angle within one mesh cycle (span < 2π/z1, increasing; a closing row at first + 2π/z1 must repeat the first) |
//! | `h1_nx h1_ny h1_nz` | 1 | unit normal n in the pinion frame S1 (force of the pinion on the gear) |
//! | `h1_lx h1_ly h1_lz` | m | directional rotation radii λ(1) (eq. (1)); λy > 0 on drive rows, < 0 on coast rows |
//! | `h2_nx … h2_lz` | 1, m | the same in the gear frame S2 |
//! | `g1_vx g1_vy g1_vz` | 1 | unit sliding direction v in S1 (pinion surface relative to the gear, forward drive) |
//! | `g1_tx g1_ty g1_tz` | m | friction rotation radii τ(1) (eq. (2)) |
//! | `g2_vx … g2_tz` | 1, m | the same in S2 |
//! | `km` | N/m | mesh stiffness (> 0) |
//! | `el` | m | loaded transmission error along the line of action |
//! | `pairs` | — | tooth pairs in contact (≥ 1) |
//!
//! Every level must use the same roll angles. Errors name the file, line and column.
//! Parsing is ten lines of splitting (no quoting, numbers only), so no CSV crate.

use std::fmt::Write as _;
use std::path::Path;

use hypoid_model::mesh_table::{Flank, MeshRow, MeshTables, TableError};

/// Column names in the order this program writes them.
pub const COLUMNS: [&str; 30] = [
    "flank",
    "torque",
    "roll_angle",
    "h1_nx",
    "h1_ny",
    "h1_nz",
    "h1_lx",
    "h1_ly",
    "h1_lz",
    "h2_nx",
    "h2_ny",
    "h2_nz",
    "h2_lx",
    "h2_ly",
    "h2_lz",
    "g1_vx",
    "g1_vy",
    "g1_vz",
    "g1_tx",
    "g1_ty",
    "g1_tz",
    "g2_vx",
    "g2_vy",
    "g2_vz",
    "g2_tx",
    "g2_ty",
    "g2_tz",
    "km",
    "el",
    "pairs",
];

/// A mesh table file that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}{}{}: {message}", where_line(*line), column.as_ref().map(|c| format!(", column {c}")).unwrap_or_default())]
pub struct MeshFileError {
    pub(crate) file: String,
    /// 1-based; 0 when the problem is not on a line (the file cannot be read).
    pub line: usize,
    pub(crate) column: Option<String>,
    pub(crate) message: String,
}

fn where_line(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(": line {line}")
    }
}

fn at(file: &str, line: usize, column: Option<&str>, message: impl Into<String>) -> MeshFileError {
    MeshFileError { file: file.into(), line, column: column.map(String::from), message: message.into() }
}

/// Rows of a mesh table text (`file` names it in errors).
pub fn parse_rows(text: &str, file: &str) -> Result<Vec<MeshRow>, MeshFileError> {
    let mut lines =
        text.lines().enumerate().map(|(i, l)| (i + 1, l.trim())).filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (hline, header) = lines.next().ok_or_else(|| at(file, 0, None, "no header line (the file is empty)"))?;
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    for n in &names {
        if !COLUMNS.contains(n) {
            return Err(at(file, hline, Some(n), format!("unknown column (expected: {})", COLUMNS.join(","))));
        }
    }
    let mut index = [usize::MAX; 30];
    for (k, c) in COLUMNS.iter().enumerate() {
        let pos: Vec<usize> = names.iter().enumerate().filter(|(_, n)| *n == c).map(|(i, _)| i).collect();
        match pos.len() {
            0 => return Err(at(file, hline, Some(c), "missing column")),
            1 => index[k] = pos[0],
            _ => return Err(at(file, hline, Some(c), "column given twice")),
        }
    }
    let mut rows = Vec::new();
    for (ln, l) in lines {
        let cells: Vec<&str> = l.split(',').map(str::trim).collect();
        if cells.len() != names.len() {
            return Err(at(file, ln, None, format!("{} fields, the header has {}", cells.len(), names.len())));
        }
        let num = |k: usize| -> Result<f64, MeshFileError> {
            let s = cells[index[k]];
            let v: f64 = s.parse().map_err(|_| at(file, ln, Some(COLUMNS[k]), format!("`{s}` is not a number")))?;
            if !v.is_finite() {
                return Err(at(file, ln, Some(COLUMNS[k]), format!("`{s}` is not finite")));
            }
            Ok(v)
        };
        let six = |first: usize| -> Result<[f64; 6], MeshFileError> {
            let mut v = [0.0; 6];
            for (i, o) in v.iter_mut().enumerate() {
                *o = num(first + i)?;
            }
            Ok(v)
        };
        let flank = match cells[index[0]] {
            "drive" => Flank::Drive,
            "coast" => Flank::Coast,
            other => return Err(at(file, ln, Some("flank"), format!("`{other}` is not drive or coast"))),
        };
        let ps = cells[index[29]];
        let pairs: u32 =
            ps.parse().map_err(|_| at(file, ln, Some("pairs"), format!("`{ps}` is not a whole number")))?;
        rows.push(MeshRow {
            flank,
            torque: num(1)?,
            roll_angle: num(2)?,
            h1: six(3)?,
            h2: six(9)?,
            g1: six(15)?,
            g2: six(21)?,
            km: num(27)?,
            el: num(28)?,
            pairs,
            line: ln,
        });
    }
    if rows.is_empty() {
        return Err(at(file, hline, None, "the header is not followed by any row"));
    }
    Ok(rows)
}

fn table_error(file: &str, e: TableError) -> MeshFileError {
    MeshFileError { file: file.into(), line: e.line, column: e.column.map(String::from), message: e.message }
}

/// Validated tables from a mesh table text, for a pinion of z1 teeth.
pub fn parse_tables(text: &str, file: &str, z1: u32) -> Result<MeshTables, MeshFileError> {
    let rows = parse_rows(text, file)?;
    MeshTables::from_rows(rows, z1, 2).map_err(|e| table_error(file, e))
}

/// Reads and validates a mesh table file.
pub fn read_tables(path: &Path, z1: u32) -> Result<MeshTables, MeshFileError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| at(&file, 0, None, format!("cannot read: {e}")))?;
    parse_tables(&text, &file, z1)
}

/// The text of a mesh table file; `comment` lines are written first, prefixed with `# `.
pub fn write_rows(rows: &[MeshRow], comment: &str) -> String {
    let mut s = String::new();
    for l in comment.lines() {
        let _ = writeln!(s, "# {l}");
    }
    let _ = writeln!(s, "{}", COLUMNS.join(","));
    for r in rows {
        let _ = write!(s, "{},{},{:.17e}", r.flank.name(), r.torque, r.roll_angle);
        for v in r.h1.iter().chain(&r.h2).chain(&r.g1).chain(&r.g2) {
            let _ = write!(s, ",{v:.17e}");
        }
        let _ = writeln!(s, ",{:.17e},{:.17e},{}", r.km, r.el, r.pairs);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use hypoid_model::mesh_table::test_support::sample_rows;

    fn text() -> String {
        write_rows(&sample_rows(10, 8, &[100.0, 500.0]), "test table\nSI units")
    }

    fn error_of(t: &str) -> MeshFileError {
        parse_tables(t, "m.csv", 10).expect_err("should be refused")
    }

    /// Replace field `col` of data row `row` (0-based, after the header).
    fn with_field(row: usize, col: &str, value: &str) -> String {
        let t = text();
        let k = COLUMNS.iter().position(|c| *c == col).unwrap();
        let mut out = vec![];
        let mut data = 0;
        for l in t.lines() {
            if l.starts_with('#') || l.starts_with("flank") {
                out.push(l.to_string());
                continue;
            }
            if data == row {
                let mut f: Vec<String> = l.split(',').map(String::from).collect();
                f[k] = value.into();
                out.push(f.join(","));
            } else {
                out.push(l.to_string());
            }
            data += 1;
        }
        out.join("\n")
    }

    #[test]
    fn round_trip_is_exact() {
        let rows = sample_rows(10, 8, &[100.0, 500.0]);
        let back = parse_rows(&write_rows(&rows, "c"), "m.csv").unwrap();
        assert_eq!(back.len(), rows.len());
        for (a, b) in rows.iter().zip(&back) {
            assert_eq!((a.h1, a.h2, a.g1, a.g2, a.km, a.el, a.pairs), (b.h1, b.h2, b.g1, b.g2, b.km, b.el, b.pairs));
        }
        assert!(parse_tables(&text(), "m.csv", 10).is_ok());
    }

    #[test]
    fn each_kind_of_bad_file_names_file_line_and_column() {
        // Data rows start on line 4 (two comment lines, then the header).
        let cases: Vec<(String, usize, Option<&str>, &str)> = vec![
            (with_field(0, "km", "abc"), 4, Some("km"), "not a number"),
            (with_field(2, "el", "NaN"), 6, Some("el"), "not finite"),
            (with_field(1, "h1_nx", "0.5"), 5, Some("h1_nx..h1_nz"), "unit vector"),
            (with_field(1, "g2_vy", "2"), 5, Some("g2_vx..g2_vz"), "unit vector"),
            (with_field(3, "roll_angle", "0.0"), 7, Some("roll_angle"), "must increase"),
            (with_field(0, "flank", "left"), 4, Some("flank"), "not drive or coast"),
            (with_field(0, "pairs", "1.5"), 4, Some("pairs"), "whole number"),
            (with_field(0, "km", "-1"), 4, Some("km"), "> 0"),
            (with_field(0, "h1_ly", "-0.02"), 4, Some("h1_ly"), "sign convention"),
            (with_field(9, "roll_angle", "0.1"), 13, Some("roll_angle"), "same roll angles"),
            (with_field(0, "torque", "0"), 4, Some("torque"), "> 0"),
        ];
        for (t, line, col, what) in cases {
            let e = error_of(&t);
            assert_eq!((e.line, e.column.as_deref()), (line, col), "{e}");
            assert!(e.to_string().contains(what) && e.to_string().starts_with("m.csv: line"), "{e}");
        }
        // One torque level only.
        let one = write_rows(&sample_rows(10, 8, &[100.0]), "");
        assert!(error_of(&one).to_string().contains("at least 2 torque levels"));
        // Missing and unknown columns, short rows, empty file.
        let t = text().replace(",pairs", "");
        let e = error_of(&t);
        assert_eq!(e.column.as_deref(), Some("pairs"));
        assert!(e.message.contains("missing column"));
        let e = error_of(&text().replace("flank,", "flank,extra,"));
        assert_eq!(e.column.as_deref(), Some("extra"));
        let mut lines: Vec<String> = text().lines().map(String::from).collect();
        lines[5] = lines[5].rsplit_once(',').unwrap().0.to_string();
        assert!(error_of(&lines.join("\n")).message.contains("fields"));
        assert!(error_of("# nothing\n").message.contains("no header"));
        // A span over one mesh cycle, and a closing row that does not repeat the first.
        let p = std::f64::consts::TAU / 10.0;
        let e = error_of(&with_field(7, "roll_angle", &format!("{}", p * 1.5)));
        assert!(e.message.contains("more than one mesh cycle"), "{e}");
        let mut rows = sample_rows(10, 8, &[100.0, 500.0]);
        let mut close = rows[0].clone();
        close.roll_angle = p;
        close.km *= 1.01;
        rows.insert(8, close);
        let e = error_of(&write_rows(&rows, ""));
        assert!(e.message.contains("not periodic") && e.line == 10, "{e}");
        // A closing row that does repeat the first is accepted and dropped.
        let mut rows = sample_rows(10, 8, &[100.0, 500.0]);
        let mut close = rows[0].clone();
        close.roll_angle = p;
        rows.insert(8, close);
        let t = parse_tables(&write_rows(&rows, ""), "m.csv", 10).unwrap();
        assert_eq!(t.knots.len(), 8);
    }

    #[test]
    fn mutated_files_never_panic() {
        // Random byte edits, deletions and truncations of a valid file: every outcome is
        // Ok or a clear error, never a panic (a small deterministic LCG, no test crate).
        let base = text().into_bytes();
        let mut x: u64 = 0x9e3779b97f4a7c15;
        let mut next = || {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (x >> 33) as usize
        };
        let alphabet = b"0123456789.,-e+#\nabcNnIi ";
        for _ in 0..2000 {
            let mut b = base.clone();
            for _ in 0..1 + next() % 4 {
                if b.is_empty() {
                    break;
                }
                let i = next() % b.len();
                match next() % 3 {
                    0 => b[i] = alphabet[next() % alphabet.len()],
                    1 => {
                        b.remove(i);
                    }
                    _ => b.truncate(i.max(1)),
                }
            }
            let t = String::from_utf8_lossy(&b);
            if let Err(e) = parse_tables(&t, "m.csv", 10) {
                // Every error names the file, and the line unless the file has none.
                let at_line = e.to_string().starts_with(&format!("m.csv: line {}", e.line));
                assert!(at_line || (e.line == 0 && e.to_string().starts_with("m.csv: no header")), "{e}");
            }
        }
    }
}
