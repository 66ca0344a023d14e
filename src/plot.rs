//! Plots as PNG and SVG through plotters, with an embedded DejaVu Sans so they render
//! the same on any machine (no system fonts needed).

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::prelude::*;
use plotters::style::FontStyle;

static FONT: Once = Once::new();

fn fonts() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// One line of a chart.
pub struct Series<'a> {
    pub label: &'a str,
    pub points: &'a [(f64, f64)],
    pub color: RGBColor,
}

/// Distinct, colour-blind-friendly line colours.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(230, 159, 0),
];

/// Axis range of the values; `headroom` leaves space above the data for the legend.
fn range(vals: impl Iterator<Item = f64>, log: bool, headroom: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (if log { 1e-3 } else { 0.0 }, 1.0);
    }
    let top = if headroom { 3.0 } else { 1.0 };
    if log {
        (lo / 1.5, hi * 1.5 * top)
    } else {
        let pad = ((hi - lo) * 0.05).max(1e-12 * hi.abs().max(1.0));
        (lo - pad, hi + top * pad)
    }
}

/// Legend corner over the lower of the two upper corners of the data, so it hides less.
fn legend_corner(series: &[Series], x0: f64, x1: f64) -> SeriesLabelPosition {
    let top = |a: f64, b: f64| {
        series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| p.0 >= a && p.0 <= b && p.1.is_finite())
            .map(|p| p.1)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let w = x1 - x0;
    if top(x1 - 0.3 * w, x1) > top(x0, x0 + 0.3 * w) {
        SeriesLabelPosition::UpperLeft
    } else {
        SeriesLabelPosition::UpperRight
    }
}

fn draw_lines<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    log_y: bool,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (x0, x1) = range(series.iter().flat_map(|s| s.points.iter().map(|p| p.0)), false, false);
    let (y0, y1) = range(series.iter().flat_map(|s| s.points.iter().map(|p| p.1)), log_y, true);
    let corner = legend_corner(series, x0, x1);
    let mut b = ChartBuilder::on(&root);
    b.caption(title, ("sans-serif", 24)).margin(16).x_label_area_size(48).y_label_area_size(84);
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(y_label)
                .label_style(("sans-serif", 15))
                .axis_desc_style(("sans-serif", 17))
                .draw()
                .map_err(|e| e.to_string())?;
            for s in series {
                let c = s.color;
                chart
                    .draw_series(LineSeries::new(
                        s.points.iter().copied().filter(|p| !log_y || p.1 > 0.0),
                        c.stroke_width(2),
                    ))
                    .map_err(|e| e.to_string())?
                    .label(s.label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3)));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 15))
                .position(corner.clone())
                .draw()
                .map_err(|e| e.to_string())?;
        }};
    }
    if log_y {
        body!(b.build_cartesian_2d(x0..x1, (y0..y1).log_scale()).map_err(|e| e.to_string())?);
    } else {
        body!(b.build_cartesian_2d(x0..x1, y0..y1).map_err(|e| e.to_string())?);
    }
    root.present().map_err(|e| e.to_string())
}

/// A line chart written as `<stem>.png` and `<stem>.svg`; returns the two paths.
pub fn line_chart(
    stem: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    log_y: bool,
) -> Result<Vec<PathBuf>, String> {
    fonts();
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    draw_lines(BitMapBackend::new(&png, (1200, 700)).into_drawing_area(), title, x_label, y_label, series, log_y)
        .map_err(|e| format!("{}: {e}", png.display()))?;
    draw_lines(SVGBackend::new(&svg, (1200, 700)).into_drawing_area(), title, x_label, y_label, series, log_y)
        .map_err(|e| format!("{}: {e}", svg.display()))?;
    Ok(vec![png, svg])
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
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (main, bar) = root.split_horizontally(1060);
    let zmax = z.iter().flatten().copied().filter(|v| v.is_finite()).fold(f64::NEG_INFINITY, f64::max);
    let zmin = (zmax - 60.0).max(z.iter().flatten().copied().filter(|v| v.is_finite()).fold(f64::INFINITY, f64::min));
    let (xlo, xhi) = (x.first().copied().unwrap_or(0.0), x.last().copied().unwrap_or(1.0));
    let (ylo, yhi) = (y.first().copied().unwrap_or(0.0), y.last().copied().unwrap_or(1.0));
    let mut chart = ChartBuilder::on(&main)
        .caption(title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(xlo..xhi, ylo..yhi)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(|e| e.to_string())?;
    let color = |v: f64| {
        let t = ((v - zmin) / (zmax - zmin).max(1e-12)).clamp(0.0, 1.0);
        ViridisRGB::get_color(t)
    };
    let dx = |i: usize| {
        if i + 1 < x.len() {
            x[i + 1] - x[i]
        } else if i > 0 {
            x[i] - x[i - 1]
        } else {
            1.0
        }
    };
    let dy = |j: usize| {
        if j + 1 < y.len() {
            y[j + 1] - y[j]
        } else if j > 0 {
            y[j] - y[j - 1]
        } else {
            1.0
        }
    };
    chart
        .draw_series(z.iter().enumerate().flat_map(|(i, col)| {
            col.iter()
                .enumerate()
                .map(move |(j, v)| Rectangle::new([(x[i], y[j]), (x[i] + dx(i), y[j] + dy(j))], color(*v).filled()))
        }))
        .map_err(|e| e.to_string())?;
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(56)
        .margin_bottom(64)
        .margin_right(8)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, zmin..zmax)
        .map_err(|e| e.to_string())?;
    cb.configure_mesh()
        .disable_x_axis()
        .disable_mesh()
        .y_desc(z_label)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .draw()
        .map_err(|e| e.to_string())?;
    let steps = 100;
    cb.draw_series((0..steps).map(|k| {
        let a = zmin + (zmax - zmin) * k as f64 / steps as f64;
        let b = zmin + (zmax - zmin) * (k + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], color(a).filled())
    }))
    .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

/// A colour map z[i][j] over x[i], y[j], as `<stem>.png` and `<stem>.svg` (60 dB range).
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
) -> Result<Vec<PathBuf>, String> {
    fonts();
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    draw_map(BitMapBackend::new(&png, (1200, 700)).into_drawing_area(), title, x_label, y_label, x, y, z, z_label)
        .map_err(|e| format!("{}: {e}", png.display()))?;
    draw_map(SVGBackend::new(&svg, (1200, 700)).into_drawing_area(), title, x_label, y_label, x, y, z, z_label)
        .map_err(|e| format!("{}: {e}", svg.display()))?;
    Ok(vec![png, svg])
}
