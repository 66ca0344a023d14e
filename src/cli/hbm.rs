//! `hbm`: the frequency response by harmonic balance with arc-length continuation and
//! Floquet stability (crate hypoid_hbm), as CSV, JSON and PNG/SVG plots with stable
//! branches solid, unstable dashed, folds marked, and optionally a `sweep` CSV overlaid.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::limits::{self, OperatingLimits};
use super::{BandArgs, CliError, CliResult, ParamsArg};
use hypoid_analysis::sweep::SweepPoint;
use hypoid_config as config;
use hypoid_hbm::gear::{Curve, CurvePoint, CurveSettings, GearHbm, DEFAULT_HARMONICS};
use hypoid_model::dynamics::{GearPair, ModelKind};
use hypoid_plot::{line_chart, Dash, Series, DASHES, PALETTE};

/// Most harmonics accepted: the work grows as H³ (dense LU of 2(2H+1) unknowns per
/// Newton step); at 100 the 100–2000 Hz curve at 113 N·m took 14 s of a core without
/// stability, against 0.25 s at the default.
const MAX_HARMONICS: usize = 100;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    params: ParamsArg,
    #[command(flatten)]
    band: BandArgs,
    /// frequency (the response against mesh frequency, --from to --to, at each --torque)
    /// or torque (at --at-hz, from the one --torque to --torque-to: where a load change at
    /// that speed jumps, and its hysteresis in torque).
    #[arg(long, default_value = "frequency")]
    continue_in: String,
    /// With --continue-in torque: the mesh frequency, Hz.
    #[arg(long, allow_negative_numbers = true)]
    at_hz: Option<f64>,
    /// With --continue-in torque: the end torque, N·m (drive, > 0).
    #[arg(long, allow_negative_numbers = true)]
    torque_to: Option<f64>,
    /// Harmonics of the mesh frequency kept (1–100; the default from the convergence study).
    #[arg(long, default_value_t = DEFAULT_HARMONICS)]
    harmonics: usize,
    /// nlti or nltv (default: the `model` parameter).
    #[arg(long)]
    model: Option<String>,
    /// A `sweep` CSV (sweep.csv) to draw on the same axes.
    #[arg(long)]
    overlay: Option<PathBuf>,
    /// Skip the Floquet stability of each point (faster; every point is then drawn solid).
    #[arg(long)]
    no_stability: bool,
    /// Output directory (CSV, JSON, PNG, SVG).
    #[arg(long, default_value = "hbm_out")]
    out: PathBuf,
    /// One JSON document on stdout.
    #[arg(long)]
    json: bool,
}

fn write(path: &Path, text: &str) -> CliResult {
    std::fs::write(path, text).map_err(|e| CliError::runtime(format!("{}: {e}", path.display())))
}

/// A line to draw: label (empty: no legend entry), points, colour index, dash.
type Line = (String, Vec<(f64, f64)>, usize, Dash);

/// Points of a `sweep` CSV: (torque, direction) → (mesh Hz, force RMS, DTE RMS).
type Overlay = Vec<(String, Vec<(f64, f64, f64)>)>;

fn read_overlay(path: &Path) -> Result<Overlay, CliError> {
    let text =
        std::fs::read_to_string(path).map_err(|e| CliError::usage(format!("--overlay {}: {e}", path.display())))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &str| {
        header.iter().position(|h| h.trim() == name).ok_or_else(|| {
            CliError::usage(format!("--overlay {}: no column `{name}` (is it a sweep.csv?)", path.display()))
        })
    };
    let (ct, cd, cf, cr, ce) = (
        col("torque [N*m]")?,
        col("direction")?,
        col("mesh_frequency [Hz]")?,
        col("mesh_force_rms [N]")?,
        col("dte_rms [m]")?,
    );
    let mut out: Overlay = vec![];
    for (i, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        let num = |c: usize| -> Result<f64, CliError> {
            f.get(c).and_then(|v| v.trim().parse::<f64>().ok()).filter(|v| v.is_finite()).ok_or_else(|| {
                CliError::usage(format!(
                    "--overlay {} line {}: column {} is not a number",
                    path.display(),
                    i + 2,
                    c + 1
                ))
            })
        };
        let key = format!("sweep {} N·m {}", f.get(ct).unwrap_or(&"?"), f.get(cd).unwrap_or(&"?"));
        let p = (num(cf)?, num(cr)?, num(ce)?);
        match out.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(p),
            None => out.push((key, vec![p])),
        }
    }
    Ok(out)
}

/// The settings shared by both continuations.
fn settings(a: &Args) -> CurveSettings {
    CurveSettings {
        harmonics: a.harmonics,
        samples: (4 * a.harmonics + 1).next_power_of_two().max(256),
        stability: !a.no_stability,
        ..Default::default()
    }
}

/// `--continue-in torque`: the response at one mesh frequency against torque, as
/// `hbm_torque.csv` and `hbm_torque.json` (points with `torque_nm` beside sweep's field
/// names, `stable`, and the folds in torque).
fn torque_run(
    a: &Args,
    lim: &OperatingLimits,
    p: &hypoid_model::params::ModelParams,
    kind: ModelKind,
    torques: &[f64],
    inputs: &[(String, PathBuf)],
) -> CliResult {
    let (Some(hz), Some(to)) = (a.at_hz, a.torque_to) else {
        return Err(CliError::usage("--continue-in torque needs --at-hz HZ and --torque-to N·m"));
    };
    if a.band.from.is_some() || a.band.to.is_some() || a.overlay.is_some() {
        return Err(CliError::usage("--continue-in torque takes --at-hz, not --from/--to/--overlay"));
    }
    let &[from] = torques else {
        return Err(CliError::usage("--continue-in torque: give one start --torque (and --torque-to)"));
    };
    let hz = lim.mesh_hz("--at-hz", hz)?;
    lim.torque("--torque-to", to, true)?;
    if !(to > 0.0 && to != from) {
        return Err(CliError::usage(format!("--torque-to {to}: drive (> 0) and not the start torque {from}")));
    }
    for n in ["hbm_torque.csv", "hbm_torque.json"] {
        limits::not_an_input("--out", &a.out.join(n), inputs)?;
    }
    let pair = GearPair::new(p).map_err(CliError::usage)?;
    let g = GearHbm::new(&pair, kind, from).map_err(CliError::usage)?;
    let c = g
        .torque_curve(&settings(a), hz, to)
        .map_err(|e| CliError::runtime(format!("harmonic balance in torque at {hz} Hz: {e}")))?;
    std::fs::create_dir_all(&a.out).map_err(|e| CliError::runtime(format!("{}: {e}", a.out.display())))?;
    let mut csv = String::from(
        "mesh_frequency [Hz],torque [N*m],mesh_force_rms [N],dte_rms [m],separated_fraction [-],stable,max_floquet_multiplier [-],model\n",
    );
    for q in &c.points {
        let r = &q.point.response;
        let _ = writeln!(
            csv,
            "{hz},{},{},{:e},{},{},{},{}",
            q.torque_nm,
            r.force_rms,
            r.dte_rms,
            r.separated_fraction,
            q.point.stable,
            q.point.max_multiplier,
            kind.name()
        );
    }
    write(&a.out.join("hbm_torque.csv"), &csv)?;
    let doc = serde_json::json!({
        "model": kind.name(), "mesh_hz": hz, "torque_from_nm": from, "torque_to_nm": to, "harmonics": a.harmonics,
        "samples": settings(a).samples, "stability_computed": !a.no_stability, "points": c.points, "folds": c.folds,
        "stability_changes": c.stability_changes,
    });
    write(&a.out.join("hbm_torque.json"), &doc.to_string())?;
    if a.json {
        println!("{doc}");
    } else {
        let folds: Vec<String> = c.folds.iter().map(|f| format!("{:.2} N·m", f.torque_nm)).collect();
        eprintln!(
            "{} at {hz} Hz, {from} → {to} N·m: {} points, {} unstable; folds in torque {}",
            kind.name(),
            c.points.len(),
            c.points.iter().filter(|q| !q.point.stable).count(),
            if folds.is_empty() { "none".into() } else { folds.join(", ") }
        );
        eprintln!(
            "wrote {}\nwrote {}",
            a.out.join("hbm_torque.csv").display(),
            a.out.join("hbm_torque.json").display()
        );
    }
    Ok(())
}

pub fn run(a: Args) -> CliResult {
    let (map, p) = a.params.model()?;
    let inputs = a.params.inputs(&map);
    for n in ["hbm.csv", "hbm.json"] {
        limits::not_an_input("--out", &a.out.join(n), &inputs)?;
    }
    let kind = match &a.model {
        Some(m) => config::parse_model_kind("--model", m)?,
        None => config::model_kind(&map)?,
    };
    if kind == ModelKind::Lti {
        return Err(CliError::usage(
            "--model lti: harmonic balance is for the nonlinear models (nlti, nltv); lti is linear: use `sweep --model lti`",
        ));
    }
    let lim = OperatingLimits::of(&map, &p)?;
    let torques = a.band.torques(&lim)?;
    for &t in &torques {
        if t <= 0.0 {
            return Err(CliError::usage(format!(
                "--torque {t}: harmonic balance is implemented for drive torques (> 0)"
            )));
        }
    }
    limits::count("--harmonics", a.harmonics, 1, MAX_HARMONICS, "harmonics of the balance")?;
    match a.continue_in.as_str() {
        "frequency" => {}
        "torque" => return torque_run(&a, &lim, &p, kind, &torques, &inputs),
        other => {
            return Err(CliError::usage(format!("--continue-in {other}: frequency or torque")));
        }
    }
    if a.at_hz.is_some() || a.torque_to.is_some() {
        return Err(CliError::usage("--at-hz and --torque-to go with --continue-in torque"));
    }
    let (lo, hi) = a.band.band(&lim)?;
    limits::positive("--from", lo)?;
    if lo >= hi {
        return Err(CliError::usage(format!("--from {lo} Hz must be below --to {hi} Hz")));
    }
    let overlay = a.overlay.as_deref().map(read_overlay).transpose()?;
    let pair = GearPair::new(&p).map_err(CliError::usage)?;
    let curves = solve_curves(&pair, kind, &torques, &CurveSettings { from_hz: lo, to_hz: hi, ..settings(&a) })?;
    std::fs::create_dir_all(&a.out).map_err(|e| CliError::runtime(format!("{}: {e}", a.out.display())))?;
    write(&a.out.join("hbm.csv"), &curves_csv(kind, &curves))?;
    let doc = curves_json(&a, kind, &curves);
    write(&a.out.join("hbm.json"), &doc.to_string())?;
    let mut files = vec![a.out.join("hbm.csv"), a.out.join("hbm.json")];
    files.extend(curve_plots(&a.out, &curves, overlay.as_ref())?);
    if a.json {
        println!("{doc}");
    } else {
        print_curves(kind, &curves);
        for f in files {
            eprintln!("wrote {}", f.display());
        }
    }
    Ok(())
}

/// The curve at each torque, with a note on stderr where a sample grid failed.
fn solve_curves(
    pair: &GearPair,
    kind: ModelKind,
    torques: &[f64],
    settings: &CurveSettings,
) -> Result<Vec<(f64, Curve)>, CliError> {
    let mut curves: Vec<(f64, Curve)> = vec![];
    for &t in torques {
        let g = GearHbm::new(pair, kind, t).map_err(CliError::usage)?;
        let c = g.curve(settings).map_err(|e| CliError::runtime(format!("harmonic balance at {t} N·m: {e}")))?;
        for (n, why) in &c.failed_grids {
            eprintln!("hypoid_dynamics: note: at {t} N·m the {n}-sample balance stopped ({why})");
        }
        if !c.failed_grids.is_empty() {
            eprintln!("hypoid_dynamics: note: the {t} N·m curve was solved on {} samples per period", c.samples);
        }
        curves.push((t, c));
    }
    Ok(curves)
}

/// `hbm.csv`: a row per point of every curve.
fn curves_csv(kind: ModelKind, curves: &[(f64, Curve)]) -> String {
    let mut csv = String::from(
        "torque [N*m],mesh_frequency [Hz],mesh_force_mean [N],mesh_force_rms [N],mesh_force_pp [N],dte_rms [m],pinion_bearing_rms [N],gear_bearing_rms [N],separated_fraction [-],back_side_fraction [-],stable,max_floquet_multiplier [-],model\n",
    );
    for (t, c) in curves {
        for q in &c.points {
            let r = &q.response;
            let _ = writeln!(
                csv,
                "{t},{},{},{},{},{:e},{},{},{},{},{},{},{}",
                r.mesh_hz,
                r.force_mean,
                r.force_rms,
                r.force_pp,
                r.dte_rms,
                r.pinion_bearing_rms,
                r.gear_bearing_rms,
                r.separated_fraction,
                r.back_fraction,
                q.stable,
                q.max_multiplier,
                kind.name()
            );
        }
    }
    csv
}

/// `hbm.json`: the curves with their folds, stability changes and branch points.
fn curves_json(a: &Args, kind: ModelKind, curves: &[(f64, Curve)]) -> serde_json::Value {
    let docs: Vec<serde_json::Value> = curves
        .iter()
        .map(|(t, c)| {
            serde_json::json!({
                "model": kind.name(), "torque_nm": t, "harmonics": a.harmonics, "samples": c.samples,
                "stability_computed": !a.no_stability, "period_multiple": 1, "points": c.points, "folds": c.folds, "stability_changes": c.stability_changes,
                "branch_points_hz": c.branch_points_hz,
            })
        })
        .collect();
    serde_json::json!({ "curves": docs })
}

/// The mesh force and DTE plots: stable runs solid, unstable dashed, folds marked, the
/// overlaid sweep beside.
fn curve_plots(dir: &Path, curves: &[(f64, Curve)], overlay: Option<&Overlay>) -> Result<Vec<PathBuf>, CliError> {
    type Get = fn(&SweepPoint) -> f64;
    let plots: [(&str, &str, &str, Get, usize); 2] = [
        ("hbm_mesh_force_rms", "Dynamic mesh force (harmonic balance)", "RMS mesh force [N]", |r| r.force_rms, 1),
        ("hbm_dte_rms", "Dynamic transmission error (harmonic balance)", "RMS DTE [m]", |r| r.dte_rms, 2),
    ];
    let mut files = vec![];
    for (stem, title, ylab, get, ov) in plots {
        let mut data: Vec<Line> = vec![];
        for (i, (t, c)) in curves.iter().enumerate() {
            push_segments(&mut data, *t, &c.points, get, i);
            let marks: Vec<(f64, f64)> = c.folds.iter().map(|f| (f.response.mesh_hz, get(&f.response))).collect();
            for (k, m) in marks.iter().enumerate() {
                // A fold as a short vertical bar through the curve (±15 % on the log axis).
                let label = if k == 0 { format!("{t} N·m folds") } else { String::new() };
                data.push((label, vec![(m.0, m.1 / 1.15), (m.0, m.1 * 1.15)], i, Dash(0, 0)));
            }
        }
        if let Some(o) = overlay {
            for (j, (label, pts)) in o.iter().enumerate() {
                let v: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, if ov == 1 { p.1 } else { p.2 })).collect();
                data.push((label.clone(), v, curves.len() + j, DASHES[2]));
            }
        }
        let series: Vec<Series> = data
            .iter()
            .map(|(l, pts, ci, dash)| Series { label: l, points: pts, color: PALETTE[ci % PALETTE.len()], dash: *dash })
            .collect();
        files.extend(
            line_chart(&dir.join(stem), title, "mesh frequency [Hz]", ylab, &series, true)
                .map_err(CliError::runtime)?,
        );
    }
    Ok(files)
}

/// A line per curve on stderr: points, unstable points, folds, stability changes.
fn print_curves(kind: ModelKind, curves: &[(f64, Curve)]) {
    for (t, c) in curves {
        let folds: Vec<String> = c.folds.iter().map(|f| format!("{:.1} Hz", f.response.mesh_hz)).collect();
        let changes: Vec<String> = c
            .stability_changes
            .iter()
            .map(|s| format!("{} {:.1}–{:.1} Hz", s.kind.name(), s.from_hz, s.to_hz))
            .collect();
        eprintln!(
            "{} {t} N·m: {} points, {} unstable; folds {}; stability changes {}",
            kind.name(),
            c.points.len(),
            c.points.iter().filter(|p| !p.stable).count(),
            if folds.is_empty() { "none".into() } else { folds.join(", ") },
            if changes.is_empty() { "none".into() } else { changes.join(", ") }
        );
    }
}

/// The curve split where stability changes: stable runs solid, unstable dashed (each run
/// shares its end point with the next so the line is unbroken).
fn push_segments(data: &mut Vec<Line>, torque: f64, pts: &[CurvePoint], get: fn(&SweepPoint) -> f64, color: usize) {
    let mut labelled = [false, false];
    let mut i = 0;
    while i < pts.len() {
        let stable = pts[i].stable;
        let mut j = i;
        while j + 1 < pts.len() && pts[j + 1].stable == stable {
            j += 1;
        }
        let end = (j + 1).min(pts.len() - 1);
        let seg: Vec<(f64, f64)> = pts[i..=end].iter().map(|p| (p.response.mesh_hz, get(&p.response))).collect();
        let k = usize::from(!stable);
        let label = if labelled[k] {
            String::new()
        } else {
            labelled[k] = true;
            format!("{torque} N·m {}", if stable { "stable" } else { "unstable" })
        };
        data.push((label, seg, color, if stable { DASHES[0] } else { DASHES[1] }));
        i = j + 1;
    }
}
