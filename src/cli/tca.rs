//! `hypoid_dynamics tca`: tooth surfaces from the machine settings of Table 1 and the
//! unloaded tooth contact analysis (crate `hypoid_tca`): the contact path on both members'
//! projected teeth with the contact ellipses, the unloaded TE over the sampled mesh
//! cycles, and the mean-point quantities beside today's blank-based ones
//! (`hypoid_model::geometry`).

use std::path::PathBuf;

use super::{CliError, CliResult, ParamsArg};
use hypoid_config as config;
use hypoid_model::geometry::mean_point_mesh;
use hypoid_plot::{line_chart, shape_chart, Series, Shapes, PALETTE};
use hypoid_tca::{self as tca, report::MeanPoint, report::TcaResult, report::ARCSEC_PER_RAD, GearSet};

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    params: ParamsArg,
    /// One JSON document on stdout.
    #[arg(long)]
    json: bool,
    /// Draw the TE and the contact paths on the projected teeth into DIR (PNG + SVG).
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    /// Write the contact at every roll position as CSV.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
}

fn deg(x: f64) -> f64 {
    x.to_degrees()
}

fn csv_text(set: &GearSet, r: &TcaResult) -> String {
    let mut s = String::from(
        "# hypoid_dynamics tca: unloaded contact per pinion roll position (SI: rad, m; TE also in arcsec)\n\
         phi1,pair,phi2,te,te_arcsec,x,y,z,nx,ny,nz,gear_l,gear_rho,xi,eta,s1,s2,pinion_x,pinion_rho,semi_major,semi_minor,pairs_inside,edge_contact\n",
    );
    for c in &r.cycle {
        let Some(p) = c.contact else {
            s.push_str(&format!("{},,,,,,,,,,,,,,,,,,,,,0,\n", c.phi1));
            continue;
        };
        let (px, pr) = set.pinion_section(&p, &p.point.into());
        let (a, b) = c.ellipse.map(|e| (e.semi_axes[0], e.semi_axes[1])).unwrap_or((f64::NAN, f64::NAN));
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            c.phi1,
            p.pair,
            p.phi2,
            p.te,
            p.te * ARCSEC_PER_RAD,
            p.point[0],
            p.point[1],
            p.point[2],
            p.normal[0],
            p.normal[1],
            p.normal[2],
            p.l,
            p.rho,
            p.xi,
            p.eta,
            p.s1,
            p.s2,
            px,
            pr,
            a,
            b,
            c.pairs_inside,
            c.edge_contact.map(|e| format!("{e:?}").to_lowercase()).unwrap_or_default()
        ));
    }
    s
}

fn plots(set: &GearSet, r: &TcaResult, dir: &std::path::Path) -> Result<Vec<PathBuf>, CliError> {
    std::fs::create_dir_all(dir).map_err(|e| CliError::runtime(format!("{}: {e}", dir.display())))?;
    let mut files = vec![];
    // TE: every pair's own TE (inside the blank) and the envelope, less the envelope's
    // largest value (the absolute level is the pinion's phase, tens of thousands of arcsec).
    let top = r.cycle.iter().filter_map(|c| c.te).fold(f64::NEG_INFINITY, f64::max);
    let top = if top.is_finite() { top } else { 0.0 };
    // Each pair is drawn where it is within three envelope depths of the top, so the
    // envelope's few arcsec are not squashed by the pairs' far branches.
    let band = 3.0 * r.unloaded_te_pp_arcsec.max(1e-6) / ARCSEC_PER_RAD;
    let mut per_pair: std::collections::BTreeMap<i32, Vec<(f64, f64)>> = Default::default();
    for c in &r.cycle {
        for &(k, te, edge) in &c.candidates {
            if edge.is_none() && (te - top).abs() <= band {
                per_pair.entry(k).or_default().push((deg(c.phi1), (te - top) * ARCSEC_PER_RAD));
            }
        }
    }
    let env: Vec<(f64, f64)> =
        r.cycle.iter().filter_map(|c| c.te.map(|t| (deg(c.phi1), (t - top) * ARCSEC_PER_RAD))).collect();
    let labels: Vec<String> = per_pair.keys().map(|k| format!("pair {k}")).collect();
    let mut series: Vec<Series> = vec![Series::nth("unloaded TE (envelope)", &env, 0)];
    for (i, (pts, l)) in per_pair.values().zip(&labels).enumerate() {
        series.push(Series::nth(l, pts, i + 1));
    }
    files.extend(
        line_chart(
            &dir.join("tca_te"),
            &format!("unloaded transmission error, {:?} pinion, {:?} flank", set.variant, set.flank),
            "pinion roll angle [deg]",
            "gear angle error less its largest value [arcsec]",
            &series,
            false,
        )
        .map_err(CliError::runtime)?,
    );
    // Projected gear tooth: working-flank outline, pinion tip line, path, ellipses.
    let mm = |v: Vec<(f64, f64)>| v.into_iter().map(|(a, b)| (a * 1e3, b * 1e3)).collect::<Vec<_>>();
    let outline = vec![mm(set.blank.outline())];
    let tip = vec![mm(set.blank.tip_line())];
    // One polyline per run of one pair (a polyline that doubles back draws mitre spikes).
    let runs = |f: &dyn Fn(&tca::report::PathPoint) -> (f64, f64)| -> Vec<Vec<(f64, f64)>> {
        let mut out: Vec<Vec<(f64, f64)>> = vec![];
        let mut last = None;
        for p in r.cycle.iter().filter_map(|c| c.contact) {
            if last != Some(p.pair) {
                out.push(vec![]);
                last = Some(p.pair);
            }
            if let Some(v) = out.last_mut() {
                let (a, b) = f(&p);
                v.push((a * 1e3, b * 1e3));
            }
        }
        out
    };
    let path = runs(&|p| (p.l, p.rho));
    let clip = 0.5 * set.blank.face_width;
    let ells = |f: &dyn Fn(&tca::report::PathPoint, &tca::machine::V3) -> (f64, f64)| -> Vec<Vec<(f64, f64)>> {
        r.cycle
            .iter()
            .step_by((r.cycle.len() / 30).max(1))
            .filter_map(|c| Some((c.contact?, c.ellipse?)))
            .map(|(p, e)| {
                set.ellipse_outline(&p, &e, clip).iter().map(|q| f(&p, q)).map(|(a, b)| (a * 1e3, b * 1e3)).collect()
            })
            .collect()
    };
    let gear_ells = ells(&|p, q| set.gear_section(p, q));
    files.extend(
        shape_chart(
            &dir.join("tca_gear_tooth"),
            "contact path on the projected gear tooth (axial section), ellipses for 6.35 µm approach",
            "L along the gear axis from the crossing point [mm]",
            "ρ from the gear axis [mm]",
            &[
                Shapes {
                    label: "gear working flank (face, root, toe, heel)",
                    lines: &outline,
                    color: PALETTE[6],
                    width: 2,
                },
                Shapes { label: "pinion tip (clearance line)", lines: &tip, color: PALETTE[2], width: 1 },
                Shapes { label: "path of contact", lines: &path, color: PALETTE[1], width: 3 },
                Shapes { label: "contact ellipses", lines: &gear_ells, color: PALETTE[0], width: 1 },
            ],
        )
        .map_err(CliError::runtime)?,
    );
    let ppath = runs(&|p| set.pinion_section(p, &p.point.into()));
    let pinion_ells = ells(&|p, q| set.pinion_section(p, q));
    files.extend(
        shape_chart(
            &dir.join("tca_pinion_tooth"),
            "contact path on the projected pinion tooth (axial section)",
            "x along the pinion axis from the crossing point [mm]",
            "ρ from the pinion axis [mm]",
            &[
                Shapes { label: "path of contact", lines: &ppath, color: PALETTE[1], width: 3 },
                Shapes { label: "contact ellipses", lines: &pinion_ells, color: PALETTE[0], width: 1 },
            ],
        )
        .map_err(CliError::runtime)?,
    );
    Ok(files)
}

pub fn run(a: Args) -> CliResult {
    if let Some(out) = &a.csv {
        super::limits::out_extension("--csv", out, &[("csv", "a CSV file")])?;
    }
    let map = a.params.map()?;
    if let Some(out) = &a.csv {
        super::limits::not_an_input("--csv", out, &a.params.inputs(&map))?;
    }
    let tp = config::tca_params(&map)?;
    let model = config::model_params(&map)?;
    let today = mean_point_mesh(&model.blank).map_err(CliError::runtime)?;
    let set = tca::build(&tp).map_err(CliError::runtime)?;
    let r = set.run(tp.roll_positions, tp.mesh_cycles, Some(&today), true).map_err(CliError::runtime)?;
    if let Some(out) = &a.csv {
        std::fs::write(out, csv_text(&set, &r)).map_err(|e| CliError::runtime(format!("{}: {e}", out.display())))?;
    }
    let files = match &a.plot {
        Some(dir) => plots(&set, &r, dir)?,
        None => vec![],
    };
    if a.json {
        let doc = json_doc(&set, &r, &files, a.csv.as_ref());
        println!("{}", serde_json::to_string_pretty(&doc).map_err(CliError::runtime)?);
        return Ok(());
    }
    print_report(&set, &r, tp.mesh_cycles);
    if let Some(m) = r.mean.as_ref() {
        print_mean_point(m);
    }
    for f in files {
        eprintln!("wrote {}", f.display());
    }
    if let Some(out) = &a.csv {
        eprintln!("wrote {}", out.display());
    }
    Ok(())
}

/// The `--json` document.
fn json_doc(set: &GearSet, r: &TcaResult, files: &[PathBuf], csv: Option<&PathBuf>) -> serde_json::Value {
    let m = r.mean.as_ref();
    let e = r.ellipse_at_mean.as_ref();
    serde_json::json!({
        "pinion_variant": set.variant,
        "flank": set.flank,
        "synthesis": set.synthesis.as_deref().map(|y| serde_json::json!({
            "derived": y.derived,
            "settings": y.settings,
            "table1_start": y.start,
            "targets": y.targets,
            "te2_target_rad_per_rad2": y.te2_target,
            "local_mesh": y.local,
            "scaled_residual": y.residual,
            "iterations": y.iterations,
        })),
        "transmission_ratio": r.transmission_ratio,
        "unloaded_te_pp_arcsec": r.unloaded_te_pp_arcsec,
        "spiral_angle_deg": m.map(|m| deg(m.pinion_spiral_angle)),
        "gear_spiral_angle_deg": m.map(|m| deg(m.gear_spiral_angle)),
        "pressure_angle_deg": m.map(|m| deg(m.pressure_angle)),
        "mean_point_m": m.map(|m| m.point),
        "normal": m.map(|m| m.normal),
        "lambda1_m": m.map(|m| m.lambda1),
        "lambda2_m": m.map(|m| m.lambda2),
        "pinion_hand": m.map(|m| m.pinion_hand),
        "analysed_flank_is_forward_drive": m.map(|m| m.analysed_flank_is_forward_drive),
        "today": m.map(|m| serde_json::json!({
            "spiral_angle_deg": deg(m.today_pinion_spiral_angle),
            "gear_spiral_angle_deg": deg(m.today_gear_spiral_angle),
            "pressure_angle_deg": deg(m.today_pressure_angle),
            "mean_point_m": m.today_point,
            "normal": m.today_normal,
            "lambda1_m": m.today_lambda1,
            "lambda2_m": m.today_lambda2,
        })),
        "ellipse_at_mean_m": e.map(|e| serde_json::json!({"semi_major": e.semi_axes[0], "semi_minor": e.semi_axes[1], "relative_curvatures_per_m": e.curvatures})),
        "path_length_m": r.path_length,
        "working_path_length_m": r.working_path_length,
        "working_extent_xi_eta_m": r.working_extent,
        "path_angle_deg": r.path_angle_deg,
        "transitions_rad": r.transitions,
        "edge_contact_positions": r.edge_contacts.len(),
        "roll_positions": r.cycle.len(),
        "iterations_max": r.iterations_max,
        "iterations_mean": r.iterations_mean,
        "failures_inside": r.failures_inside,
        "max_meshing_residual": r.max_meshing_residual,
        "max_normal_error": r.max_normal_error,
        "plots": files,
        "csv": csv,
    })
}

/// The text report on stdout, but for the mean point.
fn print_report(set: &GearSet, r: &TcaResult, mesh_cycles: usize) {
    println!(
        "tca: {:?} pinion, {:?} flank, {} roll positions over {} mesh cycle(s)",
        set.variant,
        set.flank,
        r.cycle.len() - 1,
        mesh_cycles
    );
    if let Some(y) = set.synthesis.as_deref() {
        println!(
            "  local synthesis at the mean point: TE {:.2} arcsec over a cycle (TE″ {:.4e} rad/rad²), path {:.1}° on the \
             projected gear tooth, ellipse 2a {:.2} mm; scaled residual {:.1e} after {} iterations",
            y.targets.te_amplitude * ARCSEC_PER_RAD,
            y.te2_target,
            deg(y.targets.path_angle),
            y.targets.ellipse_major * 1e3,
            y.residual,
            y.iterations
        );
        println!("  derived setting             start (Table 1, fitted tilt)   synthesized");
        for d in &y.derived {
            println!("  {:<26}  {:>+16.7}          {:>+16.7}", d.name(), d.get(&y.start), d.get(&y.settings));
        }
        println!("  (the other pinion settings are the start's; SI: rad, m)");
    }
    if r.cycle.iter().all(|c| c.contact.is_none()) {
        println!(
            "  no contact inside the working flank at any roll position: this pinion does not mesh with the gear \
             (the generated point nearest the gear's mean point is {:.3} away, scaled: mm and 1/10 of normal components)",
            set.seed_mismatch
        );
    }
    println!("  cycle-mean transmission ratio {:.12} (z2/z1 = {:.12})", r.transmission_ratio, set.ratio());
    println!("  unloaded TE peak-to-peak      {:.4} arcsec", r.unloaded_te_pp_arcsec);
    println!(
        "  path of contact (one pair, all of it inside the blank) {:.2} mm, {:.1}° from the root line (toe → heel)",
        r.path_length * 1e3,
        r.path_angle_deg
    );
    println!(
        "  working path (one cycle)      {:.2} mm, ξ {:.1}..{:.1} mm of {:.1}..{:.1} (toe..heel), η {:.1}..{:.1} mm above the root",
        r.working_path_length * 1e3,
        r.working_extent[0] * 1e3,
        r.working_extent[1] * 1e3,
        (set.blank.mean_cone_distance - 0.5 * set.blank.face_width) * 1e3,
        (set.blank.mean_cone_distance + 0.5 * set.blank.face_width) * 1e3,
        r.working_extent[2] * 1e3,
        r.working_extent[3] * 1e3
    );
    println!(
        "  pair transitions at roll      {:?} rad",
        r.transitions.iter().map(|x| (x * 1e4).round() / 1e4).collect::<Vec<_>>()
    );
    println!("  roll positions with edge contact {}", r.edge_contacts.len());
    println!(
        "  solver: ≤ {} iterations (mean {:.2}), {} failures inside the blank; |f̂| ≤ {:.1e}, |‖n‖−1| ≤ {:.1e}",
        r.iterations_max, r.iterations_mean, r.failures_inside, r.max_meshing_residual, r.max_normal_error
    );
    if let Some(e) = r.ellipse_at_mean.as_ref() {
        println!(
            "  contact ellipse at the mean point: {:.2} × {:.3} mm (axes)",
            2e3 * e.semi_axes[0],
            2e3 * e.semi_axes[1]
        );
    }
}

/// The mean-point quantities from the surfaces beside today's blank-based ones.
fn print_mean_point(m: &MeanPoint) {
    println!("  mean point                  surfaces          today (blank-based, geometry.rs)");
    println!(
        "  pinion spiral angle [deg]   {:>10.3}        {:>10.3}",
        deg(m.pinion_spiral_angle),
        deg(m.today_pinion_spiral_angle)
    );
    println!(
        "  gear spiral angle [deg]     {:>10.3}        {:>10.3}",
        deg(m.gear_spiral_angle),
        deg(m.today_gear_spiral_angle)
    );
    println!(
        "  pressure angle [deg]        {:>10.3}        {:>10.3}",
        deg(m.pressure_angle),
        deg(m.today_pressure_angle)
    );
    println!("  λ1 [mm]                     {:>10.3}        {:>10.3}", m.lambda1 * 1e3, m.today_lambda1 * 1e3);
    println!("  λ2 [mm]                     {:>10.3}        {:>10.3}", m.lambda2 * 1e3, m.today_lambda2 * 1e3);
    println!(
        "  P [mm]        ({:.2}, {:.2}, {:.2})   ({:.2}, {:.2}, {:.2})",
        m.point[0] * 1e3,
        m.point[1] * 1e3,
        m.point[2] * 1e3,
        m.today_point[0] * 1e3,
        m.today_point[1] * 1e3,
        m.today_point[2] * 1e3
    );
    println!(
        "  n             ({:.4}, {:.4}, {:.4})   ({:.4}, {:.4}, {:.4})",
        m.normal[0], m.normal[1], m.normal[2], m.today_normal[0], m.today_normal[1], m.today_normal[2]
    );
    println!(
        "  pinion hand {}; analysed flank is the forward-drive flank: {}",
        m.pinion_hand, m.analysed_flank_is_forward_drive
    );
}
