//! Measured frequency response functions: the data model and its two file formats.
//!
//! **UFF dataset 58** ("Function at nodal DOF", the Universal File Format of SDRC /
//! Siemens, as described by the I-DEAS *Universal File Datasets Summary*, dataset 58,
//! and as written by PyPI `pyuff`): per dataset, records 1–5 ID lines; record 6 the
//! function type (4 = FRF), the response node and direction and the reference node
//! and direction; record 7 the ordinate data type (5 complex single, 6 complex
//! double), the number of points, even (1) or uneven (0) abscissa, its minimum and
//! increment; records 8–11 the abscissa, ordinate numerator and denominator and
//! z-axis data characteristics (ordinate numerator 12 = acceleration or 15 = pressure,
//! or 0/1 unknown/general; denominator 13 = excitation force or 0/1); record 12 the
//! values, (re, im) pairs for even spacing or (f, re, im) triples for uneven. Values are
//! read as whitespace-separated numbers (pyuff's fields always leave a space). Only
//! ASCII datasets are read; other datasets (units 164, nodes 2411, …) are skipped.
//! Units are taken as SI: H in (m/s²)/N or Pa/N, frequency in Hz.
//!
//! One sensor's FRFs are six datasets with the same response DOF and the same
//! frequency axis, one per bearing input: reference node `pinion_node` (directions
//! 1, 2, 3 = x, y, z in S1) and `gear_node` (x, y, z in S2); a negative direction
//! flips the sign.
//!
//! **CSV**: `frequency [Hz]` then re and im of the six inputs in the order of
//! [`super::INPUT_NAMES`], 13 numbers a row; a header row, blank rows and `#` comments
//! are skipped.
//!
//! Every problem is reported as `<source>:<line>: <what>`; nothing panics.

use rustfft::num_complex::Complex64;

use super::{INPUTS, INPUT_NAMES};

/// FRFs of one sensor from the six inputs, on one frequency axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Frf {
    /// Where the data came from (file name), for errors.
    pub source_name: String,
    /// Frequencies, Hz, strictly increasing, > 0.
    pub frequency_hz: Vec<f64>,
    /// H per frequency and input, (m/s²)/N or Pa/N.
    pub values: Vec<[Complex64; INPUTS]>,
    /// The source line of each value.
    pub lines: Vec<[usize; INPUTS]>,
}

/// A problem in an FRF file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{source_name}:{line}: {message}")]
pub struct FrfError {
    pub(crate) source_name: String,
    /// The line of the problem (1-based).
    pub line: usize,
    pub(crate) message: String,
}

struct Ctx<'a> {
    source: &'a str,
}

impl Ctx<'_> {
    fn err(&self, line: usize, message: impl Into<String>) -> FrfError {
        FrfError { source_name: self.source.to_string(), line, message: message.into() }
    }
}

/// The UFF reference nodes of the two bearings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UffNodes {
    /// Reference node of the pinion bearing's inputs (directions x, y, z in S1).
    pub pinion_node: i64,
    /// Reference node of the gear bearing's inputs (directions x, y, z in S2).
    pub gear_node: i64,
}

impl Default for UffNodes {
    fn default() -> Self {
        UffNodes { pinion_node: 1, gear_node: 2 }
    }
}

fn number(ctx: &Ctx, line: usize, tok: &str, what: &str) -> Result<f64, FrfError> {
    // Fortran writers may use D exponents.
    let v: f64 =
        tok.replace(['D', 'd'], "e").parse().map_err(|_| ctx.err(line, format!("{what}: `{tok}` is not a number")))?;
    if !v.is_finite() {
        return Err(ctx.err(line, format!("{what}: `{tok}` is not finite")));
    }
    Ok(v)
}

fn shown(v: Option<i64>) -> String {
    v.map_or_else(|| "missing".to_string(), |x| x.to_string())
}

fn integer(ctx: &Ctx, line: usize, tok: &str, what: &str) -> Result<i64, FrfError> {
    tok.parse().map_err(|_| ctx.err(line, format!("{what}: `{tok}` is not an integer")))
}

/// One dataset 58 as read.
struct Dataset {
    header_line: usize,
    response: (i64, i64),
    input: usize,
    sign: f64,
    f: Vec<f64>,
    h: Vec<Complex64>,
    lines: Vec<usize>,
}

/// The fields of record 6: function type, response node/dir, reference node/dir.
fn record6(ctx: &Ctx, ln: usize, text: &str) -> Result<(i64, i64, i64, i64, i64), FrfError> {
    // Fixed columns (5,10,5,10,1+10,10,4,1+10,10,4) where the line has them; else tokens.
    let col = |a: usize, b: usize| text.get(a..b.min(text.len())).map(str::trim);
    let fixed = (|| {
        Some((
            col(0, 5)?.parse().ok()?,
            col(41, 51)?.parse().ok()?,
            col(51, 55)?.parse().ok()?,
            col(66, 76)?.parse().ok()?,
            col(76, 80)?.parse().ok()?,
        ))
    })();
    if let Some(f) = fixed {
        return Ok(f);
    }
    let t: Vec<&str> = text.split_whitespace().collect();
    if t.len() < 10 {
        return Err(ctx.err(ln, format!("record 6: expected 10 fields, found {}", t.len())));
    }
    Ok((
        integer(ctx, ln, t[0], "function type")?,
        integer(ctx, ln, t[5], "response node")?,
        integer(ctx, ln, t[6], "response direction")?,
        integer(ctx, ln, t[8], "reference node")?,
        integer(ctx, ln, t[9], "reference direction")?,
    ))
}

fn dataset58(ctx: &Ctx, lines: &[(usize, &str)], header_line: usize, nodes: UffNodes) -> Result<Dataset, FrfError> {
    let need = |i: usize, what: &str| -> Result<(usize, &str), FrfError> {
        lines.get(i).copied().ok_or_else(|| ctx.err(header_line, format!("dataset 58 ends before {what}")))
    };
    let (ln6, r6) = need(5, "record 6")?;
    let (ftype, rnode, rdir, refnode, refdir) = record6(ctx, ln6, r6)?;
    if ftype != 4 {
        return Err(ctx.err(ln6, format!("function type {ftype}: expected 4 (frequency response function)")));
    }
    let input = match (refnode, refdir.abs()) {
        (n, d @ 1..=3) if n == nodes.pinion_node => (d - 1) as usize,
        (n, d @ 1..=3) if n == nodes.gear_node => (d + 2) as usize,
        _ => {
            return Err(ctx.err(
                ln6,
                format!(
                    "reference node {refnode} direction {refdir}: expected node {} (pinion bearing) or {} (gear \
                     bearing), direction ±1..3",
                    nodes.pinion_node, nodes.gear_node
                ),
            ))
        }
    };
    let (ln7, r7) = need(6, "record 7")?;
    let t: Vec<&str> = r7.split_whitespace().collect();
    if t.len() < 5 {
        return Err(ctx.err(ln7, format!("record 7: expected 6 fields, found {}", t.len())));
    }
    let odt = integer(ctx, ln7, t[0], "ordinate data type")?;
    if odt != 5 && odt != 6 {
        return Err(ctx.err(ln7, format!("ordinate data type {odt}: an FRF must be complex (5 or 6)")));
    }
    let n = integer(ctx, ln7, t[1], "number of points")?;
    if !(2..=1_000_000).contains(&n) {
        return Err(ctx.err(ln7, format!("number of points {n}: expected 2 to 1000000")));
    }
    let n = n as usize;
    let even = match integer(ctx, ln7, t[2], "abscissa spacing")? {
        0 => false,
        1 => true,
        o => return Err(ctx.err(ln7, format!("abscissa spacing {o}: expected 0 (uneven) or 1 (even)"))),
    };
    let (fmin, df) = (number(ctx, ln7, t[3], "abscissa minimum")?, number(ctx, ln7, t[4], "abscissa increment")?);
    let (ln8, r8) = need(7, "record 8")?;
    let adt = r8.split_whitespace().next().map(|x| integer(ctx, ln8, x, "abscissa data type")).transpose()?;
    if !matches!(adt, Some(0 | 1 | 18)) {
        return Err(ctx.err(ln8, format!("abscissa data type {}: expected 18 (frequency) or 0/1", shown(adt))));
    }
    let (ln9, r9) = need(8, "record 9")?;
    let num = r9.split_whitespace().next().map(|x| integer(ctx, ln9, x, "ordinate data type")).transpose()?;
    if !matches!(num, Some(0 | 1 | 12 | 15)) {
        return Err(ctx.err(
            ln9,
            format!("ordinate numerator data type {}: expected 12 (acceleration), 15 (pressure) or 0/1", shown(num)),
        ));
    }
    let (ln10, r10) = need(9, "record 10")?;
    let den = r10.split_whitespace().next().map(|x| integer(ctx, ln10, x, "denominator data type")).transpose()?;
    if !matches!(den, Some(0 | 1 | 13)) {
        return Err(ctx.err(ln10, format!("ordinate denominator data type {}: expected 13 (force) or 0/1", shown(den))));
    }
    need(10, "record 11")?;
    let per = if even { 2 } else { 3 };
    let mut vals: Vec<(usize, f64)> = Vec::with_capacity(per * n);
    for &(ln, text) in &lines[11.min(lines.len())..] {
        for tok in text.split_whitespace() {
            vals.push((ln, number(ctx, ln, tok, "value")?));
        }
    }
    if vals.len() != per * n {
        let at = lines.last().map(|l| l.0).unwrap_or(ln7);
        return Err(ctx.err(
            at,
            format!(
                "dataset has {} values, record 7 (line {ln7}) announces {n} points × {per} = {}",
                vals.len(),
                per * n
            ),
        ));
    }
    let mut ds = Dataset {
        header_line,
        response: (rnode, rdir),
        input,
        sign: refdir.signum() as f64,
        f: Vec::with_capacity(n),
        h: Vec::with_capacity(n),
        lines: Vec::with_capacity(n),
    };
    for k in 0..n {
        let c = &vals[per * k..per * (k + 1)];
        let (f, re, im) = if even { (fmin + df * k as f64, c[0].1, c[1].1) } else { (c[0].1, c[1].1, c[2].1) };
        ds.f.push(f);
        ds.h.push(Complex64::new(re, im) * ds.sign);
        ds.lines.push(c[0].0);
    }
    Ok(ds)
}

/// Frequencies strictly increasing and positive (a 0 Hz point is dropped: the
/// realisation pins the static response itself).
fn check_axis(ctx: &Ctx, f: &[f64], lines: &[usize]) -> Result<usize, FrfError> {
    let skip = usize::from(f.first() == Some(&0.0));
    for k in skip..f.len() {
        // Finite by the number reader, so not > 0 is ≤ 0.
        if f[k] <= 0.0 {
            return Err(ctx.err(lines[k], format!("frequency {} Hz must be > 0", f[k])));
        }
        if k > skip && f[k] <= f[k - 1] {
            return Err(ctx.err(
                lines[k],
                format!("frequency {} Hz does not increase (previous {} Hz, line {})", f[k], f[k - 1], lines[k - 1]),
            ));
        }
    }
    if f.len() - skip < 4 {
        return Err(ctx.err(lines.last().copied().unwrap_or(1), "fewer than 4 frequencies"));
    }
    Ok(skip)
}

/// Read the six FRFs of one sensor from UFF text.
pub fn parse_uff58(text: &str, source_name: &str, nodes: UffNodes) -> Result<Frf, FrfError> {
    let ctx = Ctx { source: source_name };
    let all: Vec<(usize, &str)> = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end())).collect();
    let mut sets: Vec<Dataset> = vec![];
    let mut i = 0;
    while i < all.len() {
        let (ln, l) = all[i];
        if l.trim().is_empty() {
            i += 1;
            continue;
        }
        if l.trim() != "-1" {
            return Err(ctx.err(ln, format!("expected `-1` opening a dataset, found `{}`", l.trim())));
        }
        let (hl, h) = *all.get(i + 1).ok_or_else(|| ctx.err(ln, "file ends after `-1`"))?;
        let id = h.split_whitespace().next().unwrap_or("");
        // The dataset runs to the next line that is `-1` alone.
        let end = all[i + 2..].iter().position(|(_, x)| x.trim() == "-1").map(|p| i + 2 + p);
        let end = end.ok_or_else(|| ctx.err(hl, format!("dataset {id} has no closing `-1`")))?;
        match id {
            "58" => sets.push(dataset58(&ctx, &all[i + 2..end], hl, nodes)?),
            "58b" => return Err(ctx.err(hl, "binary dataset 58b: write the file as ASCII")),
            x if x.parse::<u32>().is_ok() => {} // another dataset: not ours
            x => return Err(ctx.err(hl, format!("`{x}` is not a dataset number"))),
        }
        i = end + 1;
    }
    if sets.is_empty() {
        return Err(ctx.err(all.len().max(1), "no dataset 58 (function at nodal DOF) in the file"));
    }
    // Each axis on its own first, so a bad frequency is reported where it is.
    for s in &sets {
        check_axis(&ctx, &s.f, &s.lines)?;
    }
    let first = &sets[0];
    for s in &sets[1..] {
        if s.response != first.response {
            return Err(ctx.err(
                s.header_line,
                format!(
                    "response node {} direction {} differs from node {} direction {} of the dataset at line {}: one \
                     sensor's file holds one response",
                    s.response.0, s.response.1, first.response.0, first.response.1, first.header_line
                ),
            ));
        }
        if s.f.len() != first.f.len() || s.f.iter().zip(&first.f).any(|(a, b)| (a - b).abs() > 1e-9 * b.abs().max(1.0))
        {
            return Err(ctx
                .err(s.header_line, format!("frequency axis differs from the dataset at line {}", first.header_line)));
        }
    }
    let mut slot: [Option<&Dataset>; INPUTS] = [None; INPUTS];
    for s in &sets {
        if let Some(o) = slot[s.input] {
            return Err(ctx.err(
                s.header_line,
                format!("a second FRF for input {} (first at line {})", INPUT_NAMES[s.input], o.header_line),
            ));
        }
        slot[s.input] = Some(s);
    }
    let mut ordered = [first; INPUTS];
    for (k, s) in slot.iter().enumerate() {
        ordered[k] = s.ok_or_else(|| {
            ctx.err(all.len().max(1), format!("no FRF for input {} (reference node/direction)", INPUT_NAMES[k]))
        })?;
    }
    let skip = check_axis(&ctx, &first.f, &first.lines)?;
    let n = first.f.len();
    Ok(Frf {
        source_name: source_name.to_string(),
        frequency_hz: first.f[skip..].to_vec(),
        values: (skip..n).map(|k| std::array::from_fn(|j| ordered[j].h[k])).collect(),
        lines: (skip..n).map(|k| std::array::from_fn(|j| ordered[j].lines[k])).collect(),
    })
}

/// Read the six FRFs of one sensor from CSV text.
pub fn parse_csv(text: &str, source_name: &str) -> Result<Frf, FrfError> {
    let ctx = Ctx { source: source_name };
    let mut f = vec![];
    let mut values = vec![];
    let mut lines = vec![];
    let mut seen_data = false;
    for (i, raw) in text.lines().enumerate() {
        let ln = i + 1;
        let l = raw.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = l.split(',').map(str::trim).collect();
        if !seen_data && cells.first().is_some_and(|c| c.parse::<f64>().is_err()) {
            continue; // the header row
        }
        seen_data = true;
        if cells.len() != 1 + 2 * INPUTS {
            return Err(ctx.err(
                ln,
                format!(
                    "{} columns: expected 13 (frequency, then re and im of {})",
                    cells.len(),
                    INPUT_NAMES.join(", ")
                ),
            ));
        }
        let mut row = [0.0; 1 + 2 * INPUTS];
        for (k, c) in cells.iter().enumerate() {
            let what = if k == 0 { "frequency".to_string() } else { format!("column {}", k + 1) };
            row[k] = number(&ctx, ln, c, &what)?;
        }
        f.push(row[0]);
        values.push(std::array::from_fn(|j| Complex64::new(row[1 + 2 * j], row[2 + 2 * j])));
        lines.push(ln);
    }
    if f.is_empty() {
        return Err(ctx.err(text.lines().count().max(1), "no data rows"));
    }
    let skip = check_axis(&ctx, &f, &lines)?;
    Ok(Frf {
        source_name: source_name.to_string(),
        frequency_hz: f[skip..].to_vec(),
        values: values[skip..].to_vec(),
        lines: lines[skip..].iter().map(|&l| [l; INPUTS]).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn csv() -> String {
        let mut s = String::from("frequency [Hz],pinion_x re,pinion_x im,...\n");
        for k in 1..=5 {
            let row: Vec<String> = (0..12).map(|c| format!("{}", (k * c) as f64 * 0.01)).collect();
            s += &format!("{},{}\n", 100 * k, row.join(","));
        }
        s
    }

    #[test]
    fn csv_reads_and_points_at_bad_lines() {
        let f = parse_csv(&csv(), "t.csv").expect("parse");
        assert_eq!(f.frequency_hz, vec![100.0, 200.0, 300.0, 400.0, 500.0]);
        assert_eq!(f.values[1][2], Complex64::new(0.08, 0.10));
        assert_eq!(f.lines[0][0], 2);
        let bad = csv().replace("300,", "150,");
        let e = parse_csv(&bad, "t.csv").expect_err("non-monotone").to_string();
        assert!(e.starts_with("t.csv:4:") && e.contains("does not increase"), "{e}");
        let bad = csv().replace("0.12,", "0.1x2,");
        let e = parse_csv(&bad, "t.csv").expect_err("number").to_string();
        assert!(e.starts_with("t.csv:") && e.contains("not a number"), "{e}");
    }
}
