//! The time-varying mesh (NLTV) results of the paper for docs/validation-report.md: the mesh
//! tables (Figs. 5–7), the mesh load over one cycle at the 340 Hz resonance and its
//! spectrum (Figs. 8–9), and the NLTV / NLTI / LTI frequency responses at 509 N·m
//! (Fig. 10), with measured numbers beside the paper's statements.

use std::fmt::Write as _;
use std::path::Path;

use super::figures::{case, plot, run_cases};
use super::mesh_tables::{plots, summary};
use super::CliError;
use hypoid_analysis::spectrum::{steady_mesh_load, MeshLoad};
use hypoid_analysis::sweep::{mean_force_rms, peak_force, SweepCase, SweepPoint};
use hypoid_model::dynamics::{GearPair, ModelKind};
use hypoid_model::integrator::StepControl;
use hypoid_model::simulator::SimConfig;
use hypoid_plot::{line_chart, Series};

const PER_CYCLE: usize = 128;
const CYCLES: usize = 64;

/// The steady mesh load at a torque and mesh frequency, 300 cycles settled.
fn steady(
    pair: &GearPair,
    kind: ModelKind,
    control: StepControl,
    torque: f64,
    mesh_hz: f64,
) -> Result<MeshLoad, CliError> {
    let sim = SimConfig { kind, torque, speed: 100.0, sample_rate: 1000.0, control };
    steady_mesh_load(pair, sim, mesh_hz, 300.0, CYCLES, PER_CYCLE)
        .map_err(|e| CliError::runtime(format!("solver ({}): {e}", kind.name())))
}

/// Reproduce Figs. 5–10 into `dir` and append their sections to `w`.
pub fn nltv_figures(pair: &GearPair, control: StepControl, dir: &Path, w: &mut String) -> Result<(), CliError> {
    mesh_tables(pair, dir, w)?;
    mesh_load(pair, control, dir, w)?;
    responses(pair, control, dir, w)
}

/// Figs. 5–7: the mesh tables.
fn mesh_tables(pair: &GearPair, dir: &Path, w: &mut String) -> Result<(), CliError> {
    eprintln!("figures: NLTV mesh tables ...");
    let tables = &pair.tables;
    let files = plots(tables, dir)?;
    let _ = writeln!(w, "\n## Figs. 5–7: time-varying mesh characteristics (default tables from the blank data)\n");
    let _ = writeln!(
        w,
        "The paper takes these from its loaded tooth contact analysis (CAPP); we build them from the blank data by \
         the travel of each pair's contact point and the 1 ↔ 2 pair alternation (`hypoid_model::contact_path`, every choice \
         documented there; inputs under `mesh.contact` in the params file, all inferred except the cutter radius). \
         `hypoid_dynamics mesh-tables --out FILE` writes them; users with their own LTCA load theirs with \
         `mesh.tables`. {} roll-angle nodes per mesh cycle.\n",
        tables.knots.len()
    );
    let _ = writeln!(
        w,
        "| flank | torque [N·m] | λy(1) min / mean / max [mm] | km min / mean / max [1e8 N/m] | eL p-p [µm] | time with 1 / 2 pairs |\n|---|---|---|---|---|---|"
    );
    for l in summary(tables) {
        let _ = writeln!(
            w,
            "| {} | {:.0} | {:.2} / {:.2} / {:.2} | {:.3} / {:.3} / {:.3} | {:.2} | {:.0} % / {:.0} % |",
            l.flank.name(),
            l.torque,
            l.lambda1[0] * 1e3,
            l.lambda1[1] * 1e3,
            l.lambda1[2] * 1e3,
            l.km[0] / 1e8,
            l.km[1] / 1e8,
            l.km[2] / 1e8,
            l.el_peak_to_peak * 1e6,
            l.pairs_fraction[0] * 100.0,
            l.pairs_fraction[1] * 100.0
        );
    }
    let _ = writeln!(
        w,
        "\nPaper: the variation is larger at light load (Fig. 6), the number of pairs alternates between 1 and 2 \
         (Fig. 7), km rises with load and levels off above about 500 N·m (Fig. 5). The cycle-mean km per level is the \
         Table 2 calibration. The paper's Fig. 6 magnitudes are not printed in its text, so the size of our variation \
         (set mostly by `mesh.contact.lengthwise_travel`) is not validated against it.\n"
    );
    for stem in ["mesh_drive_lambda1", "mesh_drive_km", "mesh_drive_pairs"] {
        if files.iter().any(|f| f.file_stem().is_some_and(|s| s == stem)) {
            let _ = writeln!(w, "![{stem}](figures/{stem}.png)\n");
        }
    }
    Ok(())
}

/// Figs. 8–9: the mesh load over a cycle and its spectrum at the 340 Hz resonance.
fn mesh_load(pair: &GearPair, control: StepControl, dir: &Path, w: &mut String) -> Result<(), CliError> {
    eprintln!("figures: Figs. 8–9 (509 N·m, 340 Hz) ...");
    let (torque, hz) = (509.0, 340.0);
    let tv = steady(pair, ModelKind::Nltv, control, torque, hz)?;
    let ti = steady(pair, ModelKind::Nlti, control, torque, hz)?;
    let mut p6 = pair.params.clone();
    p6.mesh.contact.lengthwise_travel *= 0.5;
    let pair6 = GearPair::new(&p6).map_err(CliError::runtime)?;
    let tv6 = steady(&pair6, ModelKind::Nltv, control, torque, hz)?;
    mesh_load_plots(pair, dir, &tv, &ti)?;
    let _ = writeln!(w, "\n## Figs. 8–9: mesh load at the 340 Hz resonance, 509 N·m, μ = 0\n");
    let _ = writeln!(
        w,
        "![Fig. 8](figures/fig08_mesh_load_cycle.png)\n\n![Fig. 9](figures/fig09_mesh_load_spectrum.png)\n"
    );
    let _ = writeln!(
        w,
        "| quantity | NLTV | NLTI | NLTV / NLTI |\n|---|---|---|---|\n\
         | mean mesh force [N] | {:.0} | {:.0} | {:.4} |\n\
         | RMS of the dynamic part [N] | {:.1} | {:.1} | {:.1} |\n\
         | peak-to-peak [N] | {:.1} | {:.1} | {:.1} |",
        tv.mean,
        ti.mean,
        tv.mean / ti.mean,
        tv.rms,
        ti.rms,
        tv.rms / ti.rms,
        tv.peak_to_peak,
        ti.peak_to_peak,
        tv.peak_to_peak / ti.peak_to_peak
    );
    for k in 0..6 {
        // Below 0.01 N the time-invariant amplitude is round-off: no ratio.
        let ratio = if ti.orders[k] > 0.01 { format!("{:.1}", tv.orders[k] / ti.orders[k]) } else { "—".into() };
        let _ = writeln!(w, "| order {} amplitude [N] | {:.1} | {:.2} | {ratio} |", k + 1, tv.orders[k], ti.orders[k]);
    }
    let _ = writeln!(
        w,
        "\nPaper: the time-varying mesh gives a somewhat larger mesh load than the time-invariant one, and its \
         spectrum carries the mesh harmonics. Ours: larger by {:.1}× in RMS, with orders 4–8 present \
         ({:.0} N at order 5) where the time-invariant response has only the three LTE harmonics. The excess \
         grows with how much λy(1) varies over the cycle (W0 = T1/λy(1) follows it; km varies too), and so with \
         the inferred contact travel: with half the lengthwise travel (`mesh.contact.lengthwise_travel` {:.3} m) the NLTV RMS is \
         {:.1} N, {:.1}× NLTI. The paper's \"slightly higher\" suggests a smaller variation of its CAPP vectors \
         than our default tables have.\n",
        tv.rms / ti.rms,
        tv.orders[4],
        p6.mesh.contact.lengthwise_travel,
        tv6.rms,
        tv6.rms / ti.rms
    );
    Ok(())
}

/// Figs. 8 and 9 drawn: the last recorded mesh cycle, and the order spectrum.
fn mesh_load_plots(pair: &GearPair, dir: &Path, tv: &MeshLoad, ti: &MeshLoad) -> Result<(), CliError> {
    let z1 = pair.params.blank.pinion_teeth as f64;
    let last = |s: &MeshLoad| -> Vec<(f64, f64)> {
        s.samples[(CYCLES - 1) * PER_CYCLE..]
            .iter()
            .enumerate()
            .map(|(i, x)| ((std::f64::consts::TAU * i as f64 / PER_CYCLE as f64 / z1).to_degrees(), x.mesh_force))
            .collect()
    };
    let (a, b) = (last(tv), last(ti));
    line_chart(
        &dir.join("fig08_mesh_load_cycle"),
        "Mesh load over one mesh cycle, 509 N·m, 340 Hz (Fig. 8)",
        "pinion roll angle within the cycle [deg]",
        "mesh force [N]",
        &[Series::nth("time-varying mesh (NLTV)", &a, 0), Series::nth("time-invariant mesh (NLTI)", &b, 1)],
        false,
    )
    .map_err(CliError::runtime)?;
    let spec =
        |s: &MeshLoad| -> Vec<(f64, f64)> { s.orders.iter().enumerate().map(|(k, a)| ((k + 1) as f64, *a)).collect() };
    let (sa, sb) = (spec(tv), spec(ti));
    line_chart(
        &dir.join("fig09_mesh_load_spectrum"),
        "Mesh load spectrum, 509 N·m, 340 Hz (Fig. 9)",
        "mesh order [-]",
        "amplitude [N]",
        &[Series::nth("NLTV", &sa, 0), Series::nth("NLTI", &sb, 1)],
        true,
    )
    .map_err(CliError::runtime)?;
    Ok(())
}

/// Fig. 10: the NLTV, NLTI and LTI frequency responses at 509 N·m.
fn responses(pair: &GearPair, control: StepControl, dir: &Path, w: &mut String) -> Result<(), CliError> {
    eprintln!("figures: Fig. 10 (NLTV / NLTI / LTI at 509 N·m) ...");
    let torque = 509.0;
    let cases: Vec<SweepCase> = vec![
        case("NLTV", torque, ModelKind::Nltv, None, None, true),
        case("NLTI", torque, ModelKind::Nlti, None, None, true),
        case("LTI", torque, ModelKind::Lti, None, None, true),
    ];
    let res = run_cases(pair, control, &cases, 100.0, 2000.0, 10.0)?;
    let _ = writeln!(w, "\n## Fig. 10: NLTV, NLTI and LTI frequency responses at 509 N·m, μ = 0\n");
    let _ = writeln!(
        w,
        "{}\n",
        plot(
            dir,
            "fig10_nltv_mesh_force",
            "Dynamic mesh force, 509 N·m (Fig. 10)",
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
            "fig10_nltv_pinion_bearing",
            "Pinion bearing force, 509 N·m (Fig. 10)",
            "RMS pinion bearing force [N]",
            &cases,
            &res,
            |p| p.pinion_bearing_rms
        )?
    );
    let sep = res.iter().flatten().map(|p| p.separated_fraction).fold(0.0, f64::max);
    let _ = writeln!(w, "| quantity | paper | NLTV | NLTI | LTI |\n|---|---|---|---|---|");
    for (name, lo, hi) in [
        ("r = 1/2 peak (180–260 Hz)", 180.0, 260.0),
        ("r = 3 peak (300–400 Hz)", 300.0, 400.0),
        ("r = 7 peak (700–850 Hz)", 700.0, 850.0),
        ("super-harmonic f9/2 (850–950 Hz)", 850.0, 950.0),
    ] {
        let cell = |r: &[SweepPoint]| {
            let (f, a) = peak_force(r, lo..=hi);
            format!("{a:.0} N at {f:.0} Hz")
        };
        let paper = if name.starts_with("super") { "present in NLTV and NLTI, absent in LTI" } else { "resonance" };
        let _ = writeln!(w, "| {name} | {paper} | {} | {} | {} |", cell(&res[0]), cell(&res[1]), cell(&res[2]));
    }
    let _ = writeln!(
        w,
        "| band-mean RMS ≤ 400 Hz | NLTV slightly above NLTI | {:.0} N | {:.0} N | {:.0} N |\n\
         | band-mean RMS 400–2000 Hz | — | {:.0} N | {:.0} N | {:.0} N |\n\
         | largest separated fraction | no separation | {sep:.3} (all three) | | |\n",
        mean_force_rms(&res[0], 100.0..=400.0),
        mean_force_rms(&res[1], 100.0..=400.0),
        mean_force_rms(&res[2], 100.0..=400.0),
        mean_force_rms(&res[0], 400.0..=2000.0),
        mean_force_rms(&res[1], 400.0..=2000.0),
        mean_force_rms(&res[2], 400.0..=2000.0),
    );
    Ok(())
}
