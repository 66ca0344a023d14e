//! Plots as PNG and SVG through plotters, with an embedded DejaVu Sans so they render
//! the same on any machine (no system fonts needed).
//!
//! Axes carry engineering ticks chosen here, not plotters' defaults: on a log axis
//! 1, 2, 5 × 10ⁿ (every decade when there are many, 1…9 × 10ⁿ when the data span less
//! than a decade), labelled with an SI prefix and the unit (`500 N`, `2 kN`, `5 µm`); on a
//! linear axis steps of 1, 2 or 5 × 10ⁿ printed with just the decimals the step needs.
//! Every series has its own colour and dash pattern, and the legend sits beside the plot
//! area, never over the data.
//!
//! [`line_chart`] (series against x, linear or log y), [`color_map`] (waterfalls,
//! order maps) and [`shape_chart`] (drawings on equal scales: a projected tooth with its
//! contact path) each write `<stem>.png` and `<stem>.svg` and return their paths. The
//! crate knows nothing of the model: callers pass numbers.
//!
//! ```
//! use hypoid_plot::{line_chart, Series};
//!
//! let dir = std::env::temp_dir().join(format!("hypoid_plot_doc_{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! // |H| of a 400 Hz single-degree-of-freedom resonance, 2 % damping.
//! let h = |f: f64| {
//!     let r = f / 400.0;
//!     1.0 / ((1.0 - r * r).powi(2) + (0.04 * r).powi(2)).sqrt()
//! };
//! let pts: Vec<(f64, f64)> = (1..=200).map(|i| (5.0 * i as f64, h(5.0 * i as f64))).collect();
//! let files = line_chart(
//!     &dir.join("resonance"),
//!     "A resonance",
//!     "frequency [Hz]",
//!     "amplification [-]",
//!     &[Series::nth("|H|", &pts, 0)],
//!     true, // log y: 1, 2, 5 × 10ⁿ ticks
//! )?;
//! for f in &files {
//!     println!("{} ({} bytes)", f.display(), std::fs::metadata(f)?.len());
//! }
//! assert_eq!(files.len(), 2);
//! let labels: Vec<String> = hypoid_plot::linear_ticks(0.0, 1000.0, 5).into_iter().map(|t| t.label).collect();
//! assert_eq!(labels, ["0", "200", "400", "600", "800", "1000"]);
//! std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::ranged1d::{AsRangedCoord, DefaultFormatting, KeyPointHint, Ranged};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::FontStyle;

/// A figure that could not be drawn or written; the message starts with the file's path.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// plotters failed on the file (its backend: the file could not be written or
    /// encoded, or a drawing operation failed).
    #[error("{}: {source}", path.display())]
    Draw {
        /// The file being drawn (`<stem>.png` or `<stem>.svg`).
        path: PathBuf,
        /// plotters' error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A colour map without a finite value, or without x or y values.
    #[error("{}: no finite value to draw", path.display())]
    NoFiniteValue {
        /// The file being drawn (`<stem>.png` or `<stem>.svg`).
        path: PathBuf,
    },
}

/// A failure while drawing one file, before its path is attached ([`Failure::at`]).
#[derive(Debug)]
enum Failure {
    Draw(Box<dyn std::error::Error + Send + Sync>),
    NoFiniteValue,
}

impl<E: std::error::Error + Send + Sync + 'static> From<DrawingAreaErrorKind<E>> for Failure {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        Failure::Draw(Box::new(e))
    }
}

impl Failure {
    fn at(self, path: &Path) -> PlotError {
        let path = path.to_path_buf();
        match self {
            Failure::Draw(source) => PlotError::Draw { path, source },
            Failure::NoFiniteValue => PlotError::NoFiniteValue { path },
        }
    }
}

static FONT: Once = Once::new();

fn fonts() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Dash pattern of a line: (dash, gap) in pixels; (0, 0) is solid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dash(pub u32, pub u32);

/// Solid, dashed, dotted, long-dashed, short-dashed, sparsely dotted.
pub const DASHES: [Dash; 6] = [Dash(0, 0), Dash(14, 7), Dash(3, 5), Dash(32, 8), Dash(7, 4), Dash(2, 11)];

/// Distinct, colour-blind-friendly line colours (Okabe & Ito, without the yellow).
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(230, 159, 0),
    RGBColor(0, 0, 0),
];

/// One line of a chart.
pub struct Series<'a> {
    /// Legend entry.
    pub label: &'a str,
    /// The (x, y) points, in the units of the axes' labels, drawn in this order.
    pub points: &'a [(f64, f64)],
    /// Line colour.
    pub color: RGBColor,
    /// Dash pattern.
    pub dash: Dash,
}

impl<'a> Series<'a> {
    /// The i-th series of a chart: its own colour and dash pattern (both differ from
    /// the neighbours', and the pair repeats only after 42 series).
    pub fn nth(label: &'a str, points: &'a [(f64, f64)], i: usize) -> Series<'a> {
        let (color, dash) = style(i);
        Series { label, points, color, dash }
    }
}

/// Colour and dash of the i-th series.
pub fn style(i: usize) -> (RGBColor, Dash) {
    (PALETTE[i % PALETTE.len()], DASHES[i % DASHES.len()])
}

/// An axis (linear or log) with the ticks chosen here: `bold` labelled, `light` the
/// minor grid.
struct Ticked<R: Ranged<ValueType = f64>> {
    inner: R,
    bold: Vec<f64>,
    light: Vec<f64>,
}

impl<R: Ranged<ValueType = f64>> Ranged for Ticked<R> {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;
    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(v, limit)
    }
    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.light.clone()
        } else {
            self.bold.clone()
        }
    }
    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }
    fn axis_pixel_range(&self, limit: (i32, i32)) -> std::ops::Range<i32> {
        self.inner.axis_pixel_range(limit)
    }
}

fn ticked<C: AsRangedCoord<Value = f64>>(c: C, ticks: &[Tick], light: Vec<f64>) -> Ticked<C::CoordDescType>
where
    C::CoordDescType: Ranged<ValueType = f64>,
{
    Ticked { inner: c.into(), bold: ticks.iter().map(|t| t.at).collect(), light }
}

/// A tick: position and label.
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    /// Position on the axis, in the data's units (the value itself, not its logarithm,
    /// on a log axis).
    pub at: f64,
    /// Text printed at the tick (on a log axis with the SI prefix and unit).
    pub label: String,
}

/// 1, 2 or 5 × 10ⁿ closest above `raw`: (mantissa, exponent).
fn nice_step(raw: f64) -> (u32, i32) {
    let e = raw.log10().floor() as i32;
    let m = raw / 10f64.powi(e);
    match [1u32, 2, 5, 10].into_iter().find(|&c| c as f64 >= m * (1.0 - 1e-9)) {
        Some(10) | None => (1, e + 1),
        Some(c) => (c, e),
    }
}

/// `k × step` printed with the decimals a step of `m × 10^e` needs (no float leftovers).
fn linear_label(k: i64, m: u32, e: i32) -> String {
    let v = k as f64 * m as f64 * 10f64.powi(e);
    let decimals = (-e).max(0) as usize;
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// Ticks of a linear axis over [lo, hi], about `target` of them.
pub fn linear_ticks(lo: f64, hi: f64, target: usize) -> Vec<Tick> {
    if !(lo.is_finite() && hi.is_finite() && hi > lo) {
        return vec![];
    }
    let (m, e) = nice_step((hi - lo) / target.max(1) as f64);
    let step = m as f64 * 10f64.powi(e);
    let (k0, k1) = ((lo / step - 1e-9).ceil() as i64, (hi / step + 1e-9).floor() as i64);
    (k0..=k1).map(|k| Tick { at: k as f64 * step, label: linear_label(k, m, e) }).collect()
}

/// Units that take an SI prefix in tick labels.
const PREFIXED_UNITS: [&str; 8] = ["N", "m", "N/m", "Hz", "s", "Pa", "N·m", "rad"];

/// `m × 10^e` as an engineering label: SI prefix and unit when the unit takes one,
/// else `m×10ⁿ`.
fn log_label(m: u32, e: i32, unit: &str) -> String {
    if PREFIXED_UNITS.contains(&unit) {
        let e3 = e.div_euclid(3) * 3;
        let prefix = match e3 {
            -18 => "a",
            -15 => "f",
            -12 => "p",
            -9 => "n",
            -6 => "µ",
            -3 => "m",
            0 => "",
            3 => "k",
            6 => "M",
            9 => "G",
            12 => "T",
            _ => return sci(m, e),
        };
        let v = m as u64 * 10u64.pow((e - e3) as u32);
        format!("{v} {prefix}{unit}")
    } else if (-2..=3).contains(&e) {
        linear_label(1, m, e)
    } else {
        sci(m, e)
    }
}

fn sci(m: u32, e: i32) -> String {
    const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let digits: String = e.unsigned_abs().to_string().chars().map(|c| SUP[c as usize - '0' as usize]).collect();
    let exp = format!("10{}{digits}", if e < 0 { "⁻" } else { "" });
    if m == 1 {
        exp
    } else {
        format!("{m}×{exp}")
    }
}

/// Ticks of a log axis over [lo, hi] (> 0): 1, 2, 5 × 10ⁿ; every decade (or every
/// few) when those would be more than 10; 1…9 × 10ⁿ when they would be fewer than 3; a
/// linear step when even those are fewer than 2.
pub fn log_ticks(lo: f64, hi: f64, unit: &str) -> Vec<Tick> {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return vec![];
    }
    let (e0, e1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let with = |ms: &[u32], every: i32| -> Vec<Tick> {
        (e0..=e1)
            .filter(|e| (e - e0) % every == 0)
            .flat_map(|e| ms.iter().map(move |&m| (m, e)))
            .map(|(m, e)| (m as f64 * 10f64.powi(e), m, e))
            .filter(|(v, _, _)| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9))
            .map(|(v, m, e)| Tick { at: v, label: log_label(m, e, unit) })
            .collect()
    };
    let t = with(&[1, 2, 5], 1);
    if t.len() > 10 {
        let decades = with(&[1], 1);
        let every = (decades.len() as f64 / 10.0).ceil().max(1.0) as i32;
        return if every == 1 { decades } else { with(&[1], every) };
    }
    if t.len() >= 3 {
        return t;
    }
    let t = with(&[1, 2, 3, 4, 5, 6, 7, 8, 9], 1);
    if t.len() >= 2 {
        return t;
    }
    linear_ticks(lo, hi, 4)
        .into_iter()
        .filter(|t| t.at > 0.0)
        .map(|t| {
            let (m, e) = mantissa(t.at);
            let label = if m.fract() == 0.0 {
                log_label(m as u32, e, unit)
            } else if PREFIXED_UNITS.contains(&unit) {
                format!("{} {unit}", t.label)
            } else {
                t.label
            };
            Tick { at: t.at, label }
        })
        .collect()
}

/// (m, e) with v = m × 10^e, 1 ≤ m < 10 (m rounded to 9 digits).
fn mantissa(v: f64) -> (f64, i32) {
    let e = v.log10().floor() as i32;
    ((v / 10f64.powi(e) * 1e9).round() / 1e9, e)
}

/// Minor grid of a log axis: 1…9 × 10ⁿ inside [lo, hi].
fn log_minor(lo: f64, hi: f64) -> Vec<f64> {
    let (e0, e1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    (e0..=e1).flat_map(|e| (1..10).map(move |m| m as f64 * 10f64.powi(e))).filter(|v| *v >= lo && *v <= hi).collect()
}

/// The unit inside the last `[...]` of an axis label (`RMS mesh force [N]` → `N`).
fn unit_of(label: &str) -> &str {
    match (label.rfind('['), label.rfind(']')) {
        (Some(a), Some(b)) if b > a => &label[a + 1..b],
        _ => "",
    }
}

/// Range of the values (finite, and > 0 on a log axis), padded by `pad` of the span (a
/// factor on a log axis).
fn range(vals: impl Iterator<Item = f64>, log: bool, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { (1e-3, 1.0) } else { (0.0, 1.0) };
    }
    if log {
        let (lo, hi) = if hi / lo < 1.0 + 1e-9 { (lo / 2.0, hi * 2.0) } else { (lo, hi) };
        (lo / (1.0 + pad), hi * (1.0 + pad))
    } else {
        let span = if hi > lo { hi - lo } else { hi.abs().max(1.0) };
        (lo - pad * span, hi + pad * span)
    }
}

/// Pixels a label of `s` takes at the tick font (about 0.6 em per character).
fn text_width(s: &str, px: u32) -> u32 {
    (s.chars().count() as f64 * px as f64 * 0.62).ceil() as u32
}

const TICK_PX: u32 = 15;

/// Draws a line with its dash pattern (in backend pixels through the chart's mapping).
macro_rules! dashed {
    ($chart:expr, $pts:expr, $style:expr, $dash:expr) => {{
        let Dash(d, g) = $dash;
        if d == 0 {
            $chart.draw_series(LineSeries::new($pts, $style))?;
        } else {
            $chart.draw_series(DashedLineSeries::new($pts, d, g, $style))?;
        }
    }};
}

/// Length of a legend's line sample, px (two periods of the longest dash pattern).
const LEGEND_LINE: i32 = 80;

/// The legend beside the plot: a line sample of each series and its label.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    series: &[Series],
) -> Result<(), Failure>
where
    DB::ErrorType: 'static,
{
    let font = ("sans-serif", TICK_PX).into_font().color(&BLACK);
    // A series without a label (a further segment of a labelled curve) has no entry.
    for (i, s) in series.iter().filter(|s| !s.label.is_empty()).enumerate() {
        let y = 72 + 24 * i as i32;
        let style = s.color.stroke_width(3);
        let Dash(d, g) = s.dash;
        let line = [(6, y), (6 + LEGEND_LINE, y)];
        if d == 0 {
            area.draw(&PathElement::new(line, style))?;
        } else {
            area.draw(&DashedPathElement::new(line, d, g, style))?;
        }
        area.draw(&Text::new(s.label.to_string(), (14 + LEGEND_LINE, y - 9), font.clone()))?;
    }
    Ok(())
}

fn draw_lines<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    log_y: bool,
) -> Result<(), Failure>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (x0, x1) = range(series.iter().flat_map(|s| s.points.iter().map(|p| p.0)), false, 0.01);
    let (y0, y1) =
        range(series.iter().flat_map(|s| s.points.iter().map(|p| p.1)), log_y, if log_y { 0.15 } else { 0.05 });
    let xt = linear_ticks(x0, x1, 10);
    let yt = if log_y { log_ticks(y0, y1, unit_of(y_label)) } else { linear_ticks(y0, y1, 8) };
    // Counts (pairs in contact): whole-number ticks only.
    let counts = series.iter().flat_map(|s| s.points.iter()).all(|p| p.1.fract() == 0.0);
    let whole: Vec<Tick> = yt.iter().filter(|t| t.at.fract() == 0.0).cloned().collect();
    let yt = if !log_y && counts && whole.len() >= 2 { whole } else { yt };
    let y_area = 44 + yt.iter().map(|t| text_width(&t.label, TICK_PX)).max().unwrap_or(20);
    let (w, _) = root.dim_in_pixel();
    let legend_w = if series.len() > 1 {
        (24 + LEGEND_LINE as u32 + series.iter().map(|s| text_width(s.label, TICK_PX)).max().unwrap_or(0))
            .clamp(150, w / 3)
    } else {
        0
    };
    let (plot, legend) = root.split_horizontally(w - legend_w);
    if legend_w > 0 {
        draw_legend(&legend, series)?;
    }
    let mut b = ChartBuilder::on(&plot);
    b.caption(title, ("sans-serif", 24)).margin(16).x_label_area_size(48).y_label_area_size(y_area);
    let labels = |ticks: &[Tick]| -> std::collections::HashMap<u64, String> {
        ticks.iter().map(|t| (t.at.to_bits(), t.label.clone())).collect()
    };
    let (xl, yl) = (labels(&xt), labels(&yt));
    let x_fmt = |v: &f64| xl.get(&v.to_bits()).cloned().unwrap_or_default();
    let y_fmt = |v: &f64| yl.get(&v.to_bits()).cloned().unwrap_or_default();
    let x_range = ticked(x0..x1, &xt, vec![]);
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(y_label)
                .x_label_formatter(&x_fmt)
                .y_label_formatter(&y_fmt)
                .label_style(("sans-serif", TICK_PX))
                .axis_desc_style(("sans-serif", 17))
                .light_line_style(RGBColor(235, 235, 235))
                .bold_line_style(RGBColor(200, 200, 200))
                .draw()?;
            for s in series {
                let pts: Vec<(f64, f64)> =
                    s.points.iter().copied().filter(|p| p.1.is_finite() && (!log_y || p.1 > 0.0)).collect();
                dashed!(chart, pts, s.color.stroke_width(2), s.dash);
            }
        }};
    }
    if log_y {
        let y_range = (y0..y1)
            .log_scale()
            .with_key_points(yt.iter().map(|t| t.at).collect())
            .with_light_points(log_minor(y0, y1));
        body!(b.build_cartesian_2d(x_range, y_range)?);
    } else {
        let y_range = ticked(y0..y1, &yt, vec![]);
        body!(b.build_cartesian_2d(x_range, y_range)?);
    }
    Ok(root.present()?)
}

/// A line chart written as `<stem>.png` and `<stem>.svg`; returns the two paths. The
/// y label's `[unit]` labels the ticks of a log axis.
pub fn line_chart(
    stem: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    log_y: bool,
) -> Result<Vec<PathBuf>, PlotError> {
    fonts();
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    draw_lines(BitMapBackend::new(&png, (1200, 700)).into_drawing_area(), title, x_label, y_label, series, log_y)
        .map_err(|e| e.at(&png))?;
    draw_lines(SVGBackend::new(&svg, (1200, 700)).into_drawing_area(), title, x_label, y_label, series, log_y)
        .map_err(|e| e.at(&svg))?;
    Ok(vec![png, svg])
}

/// Cell edges of points `v` (sorted): each cell centred on its point, halfway to the
/// neighbours (the outer cells as wide as their neighbour's half).
fn edges(v: &[f64]) -> Vec<f64> {
    match v.len() {
        0 => vec![0.0, 1.0],
        1 => vec![v[0] - 0.5, v[0] + 0.5],
        n => {
            let mut e = Vec::with_capacity(n + 1);
            e.push(v[0] - 0.5 * (v[1] - v[0]));
            e.extend(v.windows(2).map(|w| 0.5 * (w[0] + w[1])));
            e.push(v[n - 1] + 0.5 * (v[n - 1] - v[n - 2]));
            e
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn draw_map<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    x: &[f64],
    y: &[f64],
    z: &[Vec<f64>],
    z_label: &str,
) -> Result<(), Failure>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (main, bar) = root.split_horizontally(1060);
    let zmax = z.iter().flatten().copied().filter(|v| v.is_finite()).fold(f64::NEG_INFINITY, f64::max);
    if !zmax.is_finite() || x.is_empty() || y.is_empty() {
        return Err(Failure::NoFiniteValue);
    }
    let zmin = (zmax - 60.0).max(z.iter().flatten().copied().filter(|v| v.is_finite()).fold(f64::INFINITY, f64::min));
    let (zmin, zmax) = if zmax > zmin { (zmin, zmax) } else { (zmax - 1.0, zmax + 1.0) };
    let (xe, ye) = (edges(x), edges(y));
    let (xlo, xhi) = (xe[0], xe[xe.len() - 1]);
    let (ylo, yhi) = (ye[0], ye[ye.len() - 1]);
    let xt = linear_ticks(xlo, xhi, 10);
    let yt = linear_ticks(ylo, yhi, 8);
    let labels = |ticks: &[Tick]| -> std::collections::HashMap<u64, String> {
        ticks.iter().map(|t| (t.at.to_bits(), t.label.clone())).collect()
    };
    let (xl, yl) = (labels(&xt), labels(&yt));
    let x_fmt = |v: &f64| xl.get(&v.to_bits()).cloned().unwrap_or_default();
    let y_fmt = |v: &f64| yl.get(&v.to_bits()).cloned().unwrap_or_default();
    let mut chart = ChartBuilder::on(&main)
        .caption(title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(ticked(xlo..xhi, &xt, vec![]), ticked(ylo..yhi, &yt, vec![]))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(("sans-serif", TICK_PX))
        .axis_desc_style(("sans-serif", 17))
        .draw()?;
    let color = |v: f64| {
        let t = ((v - zmin) / (zmax - zmin)).clamp(0.0, 1.0);
        let t = if t.is_nan() { 0.0 } else { t };
        ViridisRGB::get_color(t)
    };
    let (xe, ye) = (&xe, &ye);
    chart.draw_series(z.iter().enumerate().flat_map(|(i, col)| {
        col.iter()
            .enumerate()
            .map(move |(j, v)| Rectangle::new([(xe[i], ye[j]), (xe[i + 1], ye[j + 1])], color(*v).filled()))
    }))?;
    let zt = linear_ticks(zmin, zmax, 8);
    let zl = labels(&zt);
    let z_fmt = |v: &f64| zl.get(&v.to_bits()).cloned().unwrap_or_default();
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(56)
        .margin_bottom(64)
        .margin_right(8)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, ticked(zmin..zmax, &zt, vec![]))?;
    cb.configure_mesh()
        .disable_x_axis()
        .disable_mesh()
        .y_desc(z_label)
        .y_label_formatter(&z_fmt)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .draw()?;
    let steps = 100;
    cb.draw_series((0..steps).map(|k| {
        let a = zmin + (zmax - zmin) * k as f64 / steps as f64;
        let b = zmin + (zmax - zmin) * (k + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], color(a).filled())
    }))?;
    Ok(root.present()?)
}

/// A colour map `z[i][j]` over `x[i]`, `y[j]` (sorted), each cell centred on its (x, y), as
/// `<stem>.png` and `<stem>.svg` (60 dB range).
#[allow(clippy::too_many_arguments)]
pub fn color_map(
    stem: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    x: &[f64],
    y: &[f64],
    z: &[Vec<f64>],
    z_label: &str,
) -> Result<Vec<PathBuf>, PlotError> {
    fonts();
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    draw_map(BitMapBackend::new(&png, (1200, 700)).into_drawing_area(), title, x_label, y_label, x, y, z, z_label)
        .map_err(|e| e.at(&png))?;
    draw_map(SVGBackend::new(&svg, (1200, 700)).into_drawing_area(), title, x_label, y_label, x, y, z, z_label)
        .map_err(|e| e.at(&svg))?;
    Ok(vec![png, svg])
}

/// A group of polylines drawn in one colour with one legend entry.
pub struct Shapes<'a> {
    /// Legend entry of the group.
    pub label: &'a str,
    /// The polylines, each a sequence of (x, y) points in the units of the axes' labels.
    pub lines: &'a [Vec<(f64, f64)>],
    /// Colour of every line of the group.
    pub color: RGBColor,
    /// Line width in pixels.
    pub width: u32,
}

/// Polylines on equal x and y scales (a drawing: a projected tooth, a contact path with
/// its ellipses), written as `<stem>.png` and `<stem>.svg`.
pub fn shape_chart(
    stem: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    groups: &[Shapes],
) -> Result<Vec<PathBuf>, PlotError> {
    fonts();
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    draw_shapes(BitMapBackend::new(&png, (1200, 900)).into_drawing_area(), title, x_label, y_label, groups)
        .map_err(|e| e.at(&png))?;
    draw_shapes(SVGBackend::new(&svg, (1200, 900)).into_drawing_area(), title, x_label, y_label, groups)
        .map_err(|e| e.at(&svg))?;
    Ok(vec![png, svg])
}

fn draw_shapes<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    groups: &[Shapes],
) -> Result<(), Failure>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let pts = || groups.iter().flat_map(|g| g.lines.iter().flatten()).filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = pts().fold((f64::MAX, f64::MIN, f64::MAX, f64::MIN), |(a, b, c, d), p| {
        (a.min(p.0), b.max(p.0), c.min(p.1), d.max(p.1))
    });
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    // Equal scales: the plot area is about 1000 × 760 px; widen the short side.
    let (w, h) = (1000.0, 760.0);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let scale = ((x1 - x0) / w).max((y1 - y0) / h) * 1.08;
    let (x0, x1, y0, y1) = (cx - 0.5 * w * scale, cx + 0.5 * w * scale, cy - 0.5 * h * scale, cy + 0.5 * h * scale);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", TICK_PX))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    for g in groups {
        let style = g.color.stroke_width(g.width);
        let mut first = true;
        for line in g.lines {
            let s = chart.draw_series(std::iter::once(PathElement::new(line.clone(), style)))?;
            if first && !g.label.is_empty() {
                let c = g.color;
                s.label(g.label).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3)));
                first = false;
            }
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", TICK_PX))
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    Ok(root.present()?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(t: &[Tick]) -> Vec<&str> {
        t.iter().map(|t| t.label.as_str()).collect()
    }

    /// The message names the file; nothing to draw is an error of its own.
    #[test]
    fn errors_name_the_file() {
        let dir = std::env::temp_dir().join(format!("hypoid_plot_err_{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let stem = dir.join("map");
        let e = color_map(&stem, "t", "x", "y", &[], &[], &[], "z").unwrap_err();
        assert!(matches!(&e, PlotError::NoFiniteValue { path } if *path == stem.with_extension("png")), "{e:?}");
        assert_eq!(e.to_string(), format!("{}: no finite value to draw", stem.with_extension("png").display()));
        // A directory that does not exist: the backend's error, after the path.
        let stem = dir.join("missing").join("lines");
        let e = line_chart(&stem, "t", "x", "y", &[Series::nth("a", &[(0.0, 1.0), (1.0, 2.0)], 0)], false).unwrap_err();
        assert!(matches!(&e, PlotError::Draw { .. }), "{e:?}");
        assert!(e.to_string().starts_with(&format!("{}: ", stem.with_extension("png").display())), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn log_ticks_are_engineering_numbers() {
        // Several decades of DTE: 1, 2, 5 × 10ⁿ with SI prefixes, no float leftovers.
        assert_eq!(labels(&log_ticks(3e-7, 6e-6, "m")), ["500 nm", "1 µm", "2 µm", "5 µm"]);
        // Less than a decade (mesh force from 457 N): still labelled.
        assert_eq!(labels(&log_ticks(457.0, 3000.0, "N")), ["500 N", "1 kN", "2 kN"]);
        let narrow = log_ticks(457.0, 900.0, "N");
        assert!(narrow.len() >= 2 && labels(&narrow).iter().all(|l| l.ends_with(" N")), "{:?}", labels(&narrow));
        let tiny = log_ticks(460.0, 470.0, "N");
        assert!(tiny.len() >= 2, "{tiny:?}");
        // Many decades: every decade, no label twice.
        let wide = log_ticks(1e-12, 1e3, "N");
        assert!(wide.len() <= 10 && wide.len() >= 5, "{:?}", labels(&wide));
        for t in [log_ticks(3e-7, 6e-6, "m"), wide, log_ticks(5000.0, 20000.0, "")] {
            let mut l = labels(&t);
            l.dedup();
            assert_eq!(l.len(), t.len(), "{:?}", labels(&t));
            assert!(l.iter().all(|s| !s.contains("0000000") && !s.contains('e')), "{l:?}");
        }
        assert_eq!(labels(&log_ticks(0.02, 0.3, "-")), ["0.02", "0.05", "0.1", "0.2"]);
        assert_eq!(labels(&log_ticks(2e4, 6e4, "")), ["2×10⁴", "3×10⁴", "4×10⁴", "5×10⁴", "6×10⁴"]);
    }

    #[test]
    fn linear_ticks_print_only_the_decimals_the_step_needs() {
        assert_eq!(
            labels(&linear_ticks(81.0, 2019.0, 10)),
            ["200", "400", "600", "800", "1000", "1200", "1400", "1600", "1800", "2000"]
        );
        assert_eq!(labels(&linear_ticks(-0.02, 0.43, 8)), ["0", "0.1", "0.2", "0.3", "0.4"]);
        assert_eq!(
            labels(&linear_ticks(-0.02, 0.43, 16)),
            ["0", "0.05", "0.1", "0.15", "0.2", "0.25", "0.3", "0.35", "0.4"]
        );
        assert_eq!(labels(&linear_ticks(0.0625, 4.0625, 8)), ["0.5", "1", "1.5", "2", "2.5", "3", "3.5", "4"]);
        assert!(linear_ticks(1.0, 1.0, 5).is_empty());
    }

    #[test]
    fn series_differ_in_colour_and_dash() {
        for i in 0..12 {
            let (c, d) = style(i);
            let (c2, d2) = style(i + 1);
            assert!(c != c2 && d != d2, "{i}");
        }
        let all: Vec<_> = (0..12).map(style).collect();
        for i in 0..12 {
            for j in 0..i {
                assert!(all[i] != all[j], "{i} and {j} look the same");
            }
        }
    }

    #[test]
    fn map_cells_are_centred_on_their_points() {
        // Order 1 of bins at 1/8 orders spans 0.9375–1.0625.
        let orders: Vec<f64> = (1..=32).map(|k| k as f64 / 8.0).collect();
        let e = edges(&orders);
        assert_eq!((e[7], e[8]), (0.9375, 1.0625));
        assert_eq!(e.len(), orders.len() + 1);
    }

    #[test]
    fn unit_from_the_axis_label() {
        assert_eq!(unit_of("RMS mesh force [N]"), "N");
        assert_eq!(unit_of("km [1e8 N/m]"), "1e8 N/m");
        assert_eq!(unit_of("amplitude"), "");
    }
}
