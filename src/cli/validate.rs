//! `hypoid_dynamics validate`: runs the validation suite and writes docs/validation-report.md.

use std::fmt::Write as _;
use std::path::PathBuf;

use super::{CliError, CliResult, ParamsArg};
use hypoid_analysis::calibration::calibrate;
use hypoid_analysis::sweep::describe_bands;
use hypoid_analysis::table2::compare;
use hypoid_analysis::validation::*;
use hypoid_config as config;
use hypoid_model::dynamics::{GearPair, ModelKind};
use hypoid_model::integrator::StepControl;
use hypoid_model::params::ModelParams;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    params: ParamsArg,
    /// Markdown report to write; the figures go into `figures/` beside it (the report links
    /// them there).
    #[arg(long, default_value = "docs/validation-report.md")]
    out: PathBuf,
}

fn solver_err(e: hypoid_model::integrator::SolverError) -> CliError {
    CliError::runtime(format!("solver: {e}"))
}

pub fn run(a: Args) -> CliResult {
    super::limits::out_extension("--out", &a.out, &[("md", "the Markdown report")])?;
    let (map, p) = a.params.model()?;
    super::limits::not_an_input("--out", &a.out, &a.params.inputs(&map))?;
    let control = config::step_control(&map)?;
    let pair = GearPair::new(&p).map_err(CliError::usage)?;
    let mut md = String::new();
    let w = &mut md;
    let _ = writeln!(w, "# Validation of the physics core\n");
    let _ = writeln!(
        w,
        "Written by `hypoid_dynamics validate` (parameters: {}). Every number below was measured by that run; \
         `tests/validation.rs` holds the same checks to their thresholds in `cargo test --workspace --release`.\n",
        a.params.describe()
    );
    table2(w, &pair, &p);
    clearance(w)?;
    chain(w)?;
    forced(w, &pair, control)?;
    statics_section(w, &pair, control)?;
    separation(w, &pair, control)?;
    let fig_dir = a.out.parent().map(|d| d.join("figures")).unwrap_or_else(|| "figures".into());
    super::figures::figures(&pair, control, &fig_dir, &mut md)?;
    super::figures_nltv::nltv_figures(&pair, control, &fig_dir, &mut md)?;
    if let Some(dir) = a.out.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|e| CliError::runtime(format!("{}: {e}", dir.display())))?;
        }
    }
    std::fs::write(&a.out, md).map_err(|e| CliError::runtime(format!("{}: {e}", a.out.display())))?;
    eprintln!("wrote {} and its figures in {}", a.out.display(), fig_dir.display());
    Ok(())
}

/// Table 2 beside our natural frequencies, and the calibration.
fn table2(w: &mut String, pair: &GearPair, p: &ModelParams) {
    eprintln!("table 2 ...");
    let cmp = compare(pair);
    let worst = cmp.iter().map(|c| c.error_percent.abs()).fold(0.0, f64::max);
    let rms = (cmp.iter().map(|c| c.error_percent.powi(2)).sum::<f64>() / cmp.len() as f64).sqrt();
    let _ = writeln!(w, "## Table 2: natural frequencies of the LTI model\n");
    let _ = writeln!(
        w,
        "All 27 frequencies (9 modes × 3 torques). Largest |error| {worst:.2} %, RMS {rms:.2} %. \
         **Fitted, not validated:** modes 5 and 8 (the bending levers are solved so they match) and mode 9 at each torque \
         (km per torque is solved so it matches) — 9 of the 27 match by construction. The other 18 are predictions from \
         Table 1 data and the inferred blank data.\n"
    );
    let _ = writeln!(
        w,
        "| torque N·m | mode | ours Hz | Table 2 Hz | error % | dominant (ours) | primary (Table 2) | shared |"
    );
    let _ = writeln!(w, "|---:|---:|---:|---:|---:|---|---|---:|");
    for c in &cmp {
        let _ = writeln!(
            w,
            "| {} | {} | {:.1} | {:.1} | {:+.2} | {} | {} | {}/{} |",
            c.torque_nm,
            c.index,
            c.ours_hz,
            c.paper_hz,
            c.error_percent,
            c.ours_dominant.join(" "),
            c.paper_dominant.join(" "),
            c.shared_dominant,
            c.paper_dominant.len()
        );
    }
    if let Some(cal) = calibrate(p) {
        let _ = writeln!(
            w,
            "\nCalibration (`hypoid_dynamics calibrate`): pinion bending lever {:.6} m, gear bending lever {:.6} m; km {}.\n",
            cal.pinion_bending_lever,
            cal.gear_bending_lever,
            cal.stiffness.iter().map(|(t, k)| format!("{k:.4e} N/m at {t} N·m")).collect::<Vec<_>>().join(", ")
        );
    }
}

/// The solver against the closed form of a clearance oscillator.
fn clearance(w: &mut String) -> CliResult {
    eprintln!("solver: clearance oscillator ...");
    let cl = clearance_oscillator().map_err(solver_err)?;
    let _ = writeln!(w, "## Solver: 1-DOF oscillator with a clearance\n");
    let _ = writeln!(
        w,
        "ẍ = −ω²·g(x), ω = 2π·100 rad/s, clearance ±0.1 mm, amplitude 1 mm beyond it; analytic in each branch. \
         10.3 periods, {} contact switches.\n",
        cl.switches
    );
    let _ = writeln!(w, "| rtol | error / amplitude | steps |\n|---:|---:|---:|");
    for (t, e, s) in &cl.runs {
        let _ = writeln!(w, "| {t:.0e} | {e:.3e} | {s} |");
    }
    let _ = writeln!(
        w,
        "\nSteps grow as tol^(−1/p) with p = {:.2} (the pair's order 5); error ∝ tol^{:.2}. Fixed step h: error ∝ h^{:.2} \
         (h = {}). Largest error of located switch times at rtol 1e-10: {:.2e} s (required < 1e-9 s).\n",
        cl.order_from_steps,
        cl.error_vs_tol_slope,
        cl.fixed_order,
        cl.fixed.iter().map(|(h, e)| format!("{h:.2e} s → {e:.2e}")).collect::<Vec<_>>().join(", "),
        cl.max_switch_time_error
    );
    Ok(())
}

/// The solver against the exact modal solution of a linear chain.
fn chain(w: &mut String) -> CliResult {
    eprintln!("solver: linear chain ...");
    let ch = linear_chain().map_err(solver_err)?;
    let _ = writeln!(w, "## Solver: linear 3-DOF chain (exact modal solution)\n");
    let _ = writeln!(w, "| rtol | error / amplitude | steps |\n|---:|---:|---:|");
    for (t, e, s) in &ch.runs {
        let _ = writeln!(w, "| {t:.0e} | {e:.3e} | {s} |");
    }
    let _ = writeln!(
        w,
        "\nOrder from steps vs tolerance: {:.2}; error ∝ tol^{:.2}. Undamped energy drift over {:.0} periods of the lowest \
         mode at rtol 1e-13: {:.2e} relative (required < 1e-8).\n",
        ch.order_from_steps, ch.error_vs_tol_slope, ch.periods, ch.energy_drift
    );
    Ok(())
}

/// Time integration against the frequency-domain forced response.
fn forced(w: &mut String, pair: &GearPair, control: StepControl) -> CliResult {
    eprintln!("forced response ...");
    let freqs: Vec<f64> = (0..20).map(|i| 100.0 + 100.0 * i as f64).collect();
    let fr = forced_response(pair, 226.0, &freqs, control).map_err(solver_err)?;
    let worst_fr = fr.iter().map(|p| p.error_percent.abs()).fold(0.0, f64::max);
    let _ = writeln!(w, "## Linear forced response: time integration against (K − ω²M + iωC)⁻¹F\n");
    let _ = writeln!(
        w,
        "LTI model at 226 N·m, single-harmonic LTE of 0.1 µm, solver settings of the params file. Time domain: the \
         reduced 9-DOF relative-coordinate equations integrated to steady state, mesh-force amplitude from one DFT bin \
         over 20 mesh cycles. Frequency domain: the 10-DOF absolute assembly of `hypoid_model::modal`. Largest difference \
         {worst_fr:.3} % (required < 1 %).\n"
    );
    let _ = writeln!(w, "| mesh Hz | time domain N | frequency domain N | diff % |\n|---:|---:|---:|---:|");
    for p in &fr {
        let _ = writeln!(
            w,
            "| {:.0} | {:.3} | {:.3} | {:+.4} |",
            p.mesh_hz, p.time_domain, p.frequency_domain, p.error_percent
        );
    }
    Ok(())
}

/// The mean mesh force against W0.
fn statics_section(w: &mut String, pair: &GearPair, control: StepControl) -> CliResult {
    eprintln!("statics ...");
    let st = statics(pair, control).map_err(solver_err)?;
    let _ = writeln!(w, "\n## Statics: mean mesh force against W0 = T1/(λy(1) − μ·τy(1))\n");
    let _ = writeln!(w, "NLTI model at 600 Hz mesh frequency, mean over 100 mesh cycles after 0.5 s.\n");
    let _ = writeln!(w, "| torque N·m | W0 N | mean force N | diff % |\n|---:|---:|---:|---:|");
    for s in &st {
        let _ = writeln!(w, "| {} | {:.2} | {:.2} | {:+.4} |", s.torque, s.w0, s.mean_force, s.error_percent);
    }
    Ok(())
}

/// Stepped sweeps across the top mode: separation, jumps, hysteresis.
fn separation(w: &mut String, pair: &GearPair, control: StepControl) -> CliResult {
    eprintln!("separation sweeps ...");
    let _ = writeln!(w, "\n## Tooth separation across the top mode (stepped sweeps 1000–1900 Hz, 10 Hz steps)\n");
    let _ = writeln!(
        w,
        "State carried between steps; 150 mesh cycles to settle, then 50 recorded (32 samples per cycle over the \
         half-open window, separated time from the solver's contact-time counters). The branches differ where their RMS \
         mesh forces differ by more than 5 % (the hysteresis band); a branch jumps, written `from → to`, where it leaves \
         the band onto the other branch's solution (the last step where the branches differ, the first where they agree; \
         the teeth separate at one of the two), the definition `sweep` reports too. The paper sees separation and a \
         jump near 1250 Hz at 113 N·m and none at 509 N·m.\n"
    );
    for (kind, torque) in [
        (ModelKind::Nlti, 113.0),
        (ModelKind::Nltv, 113.0),
        (ModelKind::Nlti, 509.0),
        (ModelKind::Nltv, 509.0),
        (ModelKind::Nlti, 790.0),
        (ModelKind::Nltv, 790.0),
    ] {
        let r = separation_sweep(pair, kind, torque, control).map_err(solver_err)?;
        let (sep_up, sep_down) = (describe_bands(&r.separated_up), describe_bands(&r.separated_down));
        let peak = |v: &[hypoid_analysis::sweep::SweepPoint]| {
            v.iter()
                .max_by(|a, b| a.force_rms.total_cmp(&b.force_rms))
                .map(|p| (p.mesh_hz, p.force_rms))
                .unwrap_or((0.0, 0.0))
        };
        let (fu, ru) = peak(&r.up);
        let (fd, rd) = peak(&r.down);
        let _ = writeln!(
            w,
            "- {} {torque} N·m: separated in {sep_up} (up) and {sep_down} (down), largest separated fraction {:.3}, \
             back-side fraction {:.3}; {}; peak RMS mesh force {ru:.0} N at {fu:.0} Hz (up) and {rd:.0} N at {fd:.0} Hz \
             (down).",
            kind.name().to_uppercase(),
            r.max_separated,
            r.max_back,
            r.jumps
        );
    }
    Ok(())
}
