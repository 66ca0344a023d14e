//! The paper's figures reproduced for docs/validation-report.md: sweeps, spectra and a
//! waterfall, each with its plot and the measured numbers beside the paper's.

use std::fmt::Write as _;
use std::path::Path;

use super::CliError;
use hypoid_analysis::spectrum::{order_map, steady_spectrum, Output};
use hypoid_analysis::sweep::{
    describe_bands, jumps, mean_force_rms, peak_force, separation_bands, sweep_cases, Direction, Jump, SweepCase,
    SweepPoint, JUMP_TOLERANCE,
};
use hypoid_model::dynamics::{GearPair, ModelKind};
use hypoid_model::integrator::StepControl;
use hypoid_model::simulator::SimConfig;
use hypoid_plot::{color_map, line_chart, Series};

/// A sweep of a figure: `up` from the band's low end, else down from its top.
pub(super) fn case(
    label: &str,
    torque: f64,
    kind: ModelKind,
    harmonics: Option<usize>,
    km: Option<f64>,
    up: bool,
) -> SweepCase {
    let direction = if up { Direction::Up } else { Direction::Down };
    SweepCase { label: label.into(), model: kind, torque, lte_harmonics: harmonics, stiffness: km, direction }
}

/// [`sweep_cases`]: each case's points in frequency order.
pub(super) fn run_cases(
    pair: &GearPair,
    control: StepControl,
    cases: &[SweepCase],
    from: f64,
    to: f64,
    step: f64,
) -> Result<Vec<Vec<SweepPoint>>, CliError> {
    sweep_cases(pair, control, cases, from, to, step).map_err(CliError::runtime)
}

pub(super) fn plot(
    dir: &Path,
    stem: &str,
    title: &str,
    ylab: &str,
    cases: &[SweepCase],
    res: &[Vec<SweepPoint>],
    f: fn(&SweepPoint) -> f64,
) -> Result<String, CliError> {
    let data: Vec<Vec<(f64, f64)>> = res.iter().map(|r| r.iter().map(|p| (p.mesh_hz, f(p))).collect()).collect();
    let series: Vec<Series> =
        cases.iter().zip(&data).enumerate().map(|(i, (c, d))| Series::nth(&c.label, d, i)).collect();
    line_chart(&dir.join(stem), title, "mesh frequency [Hz]", ylab, &series, true).map_err(CliError::runtime)?;
    Ok(format!("![{title}](figures/{stem}.png)"))
}

/// Reproduce the figures into `dir` and append their sections to `w`.
pub fn figures(pair: &GearPair, control: StepControl, dir: &Path, w: &mut String) -> Result<(), CliError> {
    std::fs::create_dir_all(dir).map_err(|e| CliError::runtime(format!("{}: {e}", dir.display())))?;
    load_sweeps(pair, control, dir, w)?;
    constant_km(pair, control, dir, w)?;
    lte_harmonics(pair, control, dir, w)?;
    dte(pair, control, dir, w)?;
    dte_spectrum(pair, control, dir, w)?;
    waterfall(pair, control, dir, w)
}

/// Figs. 12–14: load-dependent km, 113 / 509 / 790 N·m; both directions at 113.
fn load_sweeps(pair: &GearPair, control: StepControl, dir: &Path, w: &mut String) -> Result<(), CliError> {
    eprintln!("figures: load sweeps ...");
    let n = ModelKind::Nlti;
    let cases = vec![
        case("113 N·m, up", 113.0, n, None, None, true),
        case("113 N·m, down", 113.0, n, None, None, false),
        case("509 N·m", 509.0, n, None, None, true),
        case("790 N·m", 790.0, n, None, None, true),
    ];
    let res = run_cases(pair, control, &cases, 100.0, 2000.0, 10.0)?;
    let _ = writeln!(w, "\n## Figs. 12–14: load-dependent mesh stiffness, 113 / 509 / 790 N·m (NLTI)\n");
    let _ = writeln!(
        w,
        "{}\n",
        plot(
            dir,
            "fig12_mesh_force",
            "Dynamic mesh force, load-dependent km (Fig. 12)",
            "RMS mesh force [N]",
            &cases,
            &res,
            |p| p.force_rms
        )?
    );
    let _ = writeln!(
        w,
        "{}\n",
        plot(
            dir,
            "fig13_pinion_bearing",
            "Pinion bearing force (Fig. 13)",
            "RMS pinion bearing force [N]",
            &cases,
            &res,
            |p| p.pinion_bearing_rms
        )?
    );
    let j = jumps(&res[0], &res[1], JUMP_TOLERANCE);
    let sep = |r: &[SweepPoint]| describe_bands(&separation_bands(r));
    let jump = |x: Option<Jump>| x.map(|x| x.to_string()).unwrap_or_else(|| "none".into());
    let back = res.iter().flatten().map(|p| p.back_fraction).fold(0.0, f64::max);
    let (peak_hz, peak_rms) = peak_force(&res[0], 1000.0..=2000.0);
    let _ = writeln!(
        w,
        "| quantity | paper | ours |\n|---|---|---|\n\
         | separation at 113 N·m | near 1250 Hz, jump | up: {}, down: {} |\n\
         | jump at 113 N·m (up / down) | ≈1250 Hz | {} / {} |\n\
         | hysteresis band at 113 N·m | upper branch on the way down | {} |\n\
         | back-side contact at 113 N·m | none | largest fraction {back:.3} |\n\
         | separation at 509 / 790 N·m | none | {} / {} |\n\
         | 113 N·m top resonance (up) | — | {peak_rms:.0} N RMS at {peak_hz:.0} Hz |\n",
        sep(&res[0]),
        sep(&res[1]),
        jump(j.up),
        jump(j.down),
        j.hysteresis_band
            .map(|(a, b)| format!("{a:.0}–{b:.0} Hz ({:.0} Hz wide)", b - a))
            .unwrap_or_else(|| "none (branches within 5 %)".into()),
        sep(&res[2]),
        sep(&res[3]),
    );
    let _ = writeln!(
        w,
        "Paper: the jump near 1250 Hz at 113 N·m, the upper branch reached on the way down (softening), no \
         back-side contact, no separation at 509 and 790 N·m. Ours (NLTI, numbers above): the down-sweep jump at {}, \
         the up-sweep jump at {}. Our mode 9 at 113 N·m is fitted to Table 2 (1450 Hz); the jump sits below it as \
         a softening system's does. The NLTV model's jumps are in the separation section above.\n",
        jump(j.down),
        jump(j.up),
    );
    Ok(())
}

/// Fig. 11: the same km for all loads.
fn constant_km(pair: &GearPair, control: StepControl, dir: &Path, w: &mut String) -> Result<(), CliError> {
    eprintln!("figures: constant km ...");
    let n = ModelKind::Nlti;
    let cases = vec![
        case("113 N·m, km 3e8", 113.0, n, None, Some(3e8), true),
        case("509 N·m, km 3e8", 509.0, n, None, Some(3e8), true),
        case("790 N·m, km 3e8", 790.0, n, None, Some(3e8), true),
    ];
    let res = run_cases(pair, control, &cases, 100.0, 2000.0, 10.0)?;
    let _ = writeln!(w, "\n## Fig. 11: the same mesh stiffness (3e8 N/m) for all loads\n");
    let _ = writeln!(
        w,
        "{}\n",
        plot(
            dir,
            "fig11_constant_km",
            "Dynamic mesh force, km = 3e8 N/m (Fig. 11)",
            "RMS mesh force [N]",
            &cases,
            &res,
            |p| p.force_rms
        )?
    );
    let _ = writeln!(
        w,
        "Band-averaged RMS mesh force: 113 N·m {:.0} N, 509 N·m {:.0} N, 790 N·m {:.0} N (paper: the lighter load, with \
         its larger LTE, responds more).\n",
        mean_force_rms(&res[0], ..),
        mean_force_rms(&res[1], ..),
        mean_force_rms(&res[2], ..)
    );
    Ok(())
}

/// Fig. 15: fundamental only against harmonics 1–3 at 509 N·m; Fig. 10's LTI beside.
fn lte_harmonics(pair: &GearPair, control: StepControl, dir: &Path, w: &mut String) -> Result<(), CliError> {
    eprintln!("figures: harmonics ...");
    let n = ModelKind::Nlti;
    let cases = vec![
        case("harmonics 1–3", 509.0, n, None, None, true),
        case("fundamental only", 509.0, n, Some(1), None, true),
        case("LTI, harmonics 1–3", 509.0, ModelKind::Lti, None, None, true),
    ];
    let res = run_cases(pair, control, &cases, 600.0, 1200.0, 5.0)?;
    let _ = writeln!(w, "\n## Figs. 10 and 15: super-harmonic near f9/2 at 509 N·m\n");
    let _ = writeln!(
        w,
        "{}\n",
        plot(
            dir,
            "fig15_harmonics",
            "Mesh force at 509 N·m: LTE harmonics (Fig. 15a)",
            "RMS mesh force [N]",
            &cases,
            &res,
            |p| p.force_rms
        )?
    );
    let (f3, a3) = peak_force(&res[0], 850.0..=950.0);
    let a1 = res[1].iter().find(|p| (p.mesh_hz - f3).abs() < 1e-6).map(|p| p.force_rms).unwrap_or(0.0);
    let _ = writeln!(
        w,
        "| quantity | paper | ours |\n|---|---|---|\n| super-harmonic peak (harmonics 1–3) | ≈900 Hz = f9/2 (f9 = 1799 Hz) | {a3:.0} N RMS at {f3:.0} Hz |\n\
         | same frequency, fundamental only | peak absent | {a1:.0} N RMS |\n\
         | NLTI against LTI | super-harmonics absent from LTI | LTI equals NLTI here: no separation at 509 N·m, so the model is linear; the super-harmonic comes from the LTE harmonics, present in both |\n"
    );
    Ok(())
}

/// Fig. 16: DTE at 113 and 226 N·m, constant km as in the paper, LTI beside.
fn dte(pair: &GearPair, control: StepControl, dir: &Path, w: &mut String) -> Result<(), CliError> {
    eprintln!("figures: DTE ...");
    let n = ModelKind::Nlti;
    let cases = vec![
        case("113 N·m", 113.0, n, None, Some(3e8), true),
        case("226 N·m", 226.0, n, None, Some(3e8), true),
        case("113 N·m LTI", 113.0, ModelKind::Lti, None, Some(3e8), true),
        case("226 N·m LTI", 226.0, ModelKind::Lti, None, Some(3e8), true),
    ];
    let res = run_cases(pair, control, &cases, 100.0, 2000.0, 10.0)?;
    let _ = writeln!(w, "\n## Fig. 16: dynamic transmission error at 113 and 226 N·m (km = 3e8 N/m)\n");
    let _ = writeln!(
        w,
        "{}\n",
        plot(dir, "fig16_dte", "Dynamic transmission error (Fig. 16)", "RMS DTE [m]", &cases, &res, |p| p.dte_rms)?
    );
    Ok(())
}

/// Fig. 17: DTE spectrum at 580 Hz, 226 N·m.
fn dte_spectrum(pair: &GearPair, control: StepControl, dir: &Path, w: &mut String) -> Result<(), CliError> {
    eprintln!("figures: spectrum ...");
    let sim = SimConfig { kind: ModelKind::Nlti, torque: 226.0, speed: 100.0, sample_rate: 1000.0, control };
    let s = steady_spectrum(pair, sim, 580.0, Output::Dte, 300.0, 64, 128)
        .map_err(|e| CliError::runtime(format!("solver: {e}")))?;
    let pts: Vec<(f64, f64)> =
        s.frequency_hz.iter().zip(&s.amplitude).skip(1).filter(|(f, _)| **f <= 5000.0).map(|(a, b)| (*a, *b)).collect();
    line_chart(
        &dir.join("fig17_dte_spectrum"),
        "DTE spectrum at 580 Hz mesh, 226 N·m (Fig. 17)",
        "frequency [Hz]",
        "amplitude [m]",
        &[Series::nth("DTE", &pts, 0)],
        true,
    )
    .map_err(CliError::runtime)?;
    let _ = writeln!(
        w,
        "\n## Fig. 17: DTE spectrum at 580 Hz, 226 N·m\n\n![DTE spectrum](figures/fig17_dte_spectrum.png)\n"
    );
    let _ = writeln!(
        w,
        "Orders 1 / 2 / 3: {:.3e} / {:.3e} / {:.3e} m; 3×/1× = {:.2} (paper: the 3× component is very high because \
         3·580 Hz falls on mode 9; our mode 9 at 226 N·m is 1704 Hz, 3·580 = 1740 Hz).\n",
        s.at_order(1.0),
        s.at_order(2.0),
        s.at_order(3.0),
        s.at_order(3.0) / s.at_order(1.0)
    );
    Ok(())
}

/// Fig. 18: waterfall of the pinion bearing force at 509 N·m.
fn waterfall(pair: &GearPair, control: StepControl, dir: &Path, w: &mut String) -> Result<(), CliError> {
    eprintln!("figures: waterfall ...");
    let rpms: Vec<f64> = (0..60).map(|i| 600.0 + 9000.0 * i as f64 / 59.0).collect();
    let z1 = pair.params.blank.pinion_teeth as f64;
    let mesh_hz: Vec<f64> = rpms.iter().map(|r| z1 * r / 60.0).collect();
    let sim = SimConfig { kind: ModelKind::Nlti, torque: 509.0, speed: 100.0, sample_rate: 1000.0, control };
    let per = 4usize;
    let orders: Vec<f64> = (1..=4 * per).map(|k| k as f64 / per as f64).collect();
    let map = order_map(pair, sim, &mesh_hz, Output::PinionBearing, 200.0, per * 8, 64, &orders)
        .map_err(|e| CliError::runtime(format!("solver: {e}")))?;
    let cols: Vec<Vec<f64>> =
        map.iter().map(|col| col.iter().map(|a| 20.0 * a.max(1e-300).log10()).collect()).collect();
    color_map(
        &dir.join("fig18_waterfall"),
        "Pinion bearing force waterfall, 509 N·m (Fig. 18a)",
        "pinion speed [rpm]",
        "mesh order [-]",
        &rpms,
        &orders,
        &cols,
        "dB re 1 N",
    )
    .map_err(CliError::runtime)?;
    let _ = writeln!(
        w,
        "\n## Fig. 18: waterfall of the pinion bearing force, 509 N·m\n\n![waterfall](figures/fig18_waterfall.png)\n"
    );
    Ok(())
}
