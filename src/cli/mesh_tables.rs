//! `hypoid_dynamics mesh-tables`: write the default time-varying mesh tables of a gear
//! set (built from its blank data, `hypoid_model::contact_path`), or check a user's table
//! file; summarise either per flank and torque, and plot the mesh vectors, km and the
//! number of pairs in contact against roll angle (the paper's Figs. 5–7).

use std::path::PathBuf;

use super::{CliError, CliResult, ParamsArg};
use hypoid_config::mesh_file;
use hypoid_model::dynamics::GearPair;
use hypoid_model::mesh_table::{Flank, MeshRow, MeshTables};
use hypoid_plot::{line_chart, Series};

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    params: ParamsArg,
    /// Write the tables the model uses (the params' `mesh.tables`, or the default built
    /// from the blank data) to this CSV file.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Validate this mesh table file instead (errors name file, line and column).
    #[arg(long, value_name = "FILE", conflicts_with = "out")]
    check: Option<PathBuf>,
    /// Plot λy(1), λy(2), km and the pairs in contact against roll angle into DIR (PNG + SVG).
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    /// One JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// Per flank and torque: ranges of the quantities the reduced model uses.
#[derive(Debug, serde::Serialize)]
pub struct LevelSummary {
    pub flank: Flank,
    /// N·m.
    pub torque: f64,
    pub nodes: usize,
    /// λy(1) min, mean, max, m.
    pub lambda1: [f64; 3],
    /// λy(2) min, mean, max, m.
    pub lambda2: [f64; 3],
    /// km min, mean, max, N/m.
    pub km: [f64; 3],
    /// eL peak-to-peak, m.
    pub el_peak_to_peak: f64,
    /// Fraction of the cycle with 1, 2, 3+ pairs in contact.
    pub pairs_fraction: [f64; 3],
}

fn range(v: impl Iterator<Item = f64> + Clone) -> [f64; 3] {
    let n = v.clone().count().max(1) as f64;
    let (lo, hi) = v.clone().fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
    [lo, v.sum::<f64>() / n, hi]
}

pub fn summary(t: &MeshTables) -> Vec<LevelSummary> {
    let mut out = vec![];
    for flank in [Flank::Drive, Flank::Coast] {
        for &torque in &t.flank(flank).torques {
            let rows: Vec<&MeshRow> = t.rows.iter().filter(|r| r.flank == flank && r.torque == torque).collect();
            let rows = if rows.is_empty() && flank == Flank::Coast && t.coast_mirrored {
                continue;
            } else {
                rows
            };
            let n = rows.len();
            let el = range(rows.iter().map(|r| r.el));
            let mut pf = [0.0; 3];
            for r in &rows {
                pf[(r.pairs as usize).clamp(1, 3) - 1] += 1.0 / n as f64;
            }
            out.push(LevelSummary {
                flank,
                torque,
                nodes: n,
                lambda1: range(rows.iter().map(|r| r.h1[4])),
                lambda2: range(rows.iter().map(|r| r.h2[4])),
                km: range(rows.iter().map(|r| r.km)),
                el_peak_to_peak: el[2] - el[0],
                pairs_fraction: pf,
            });
        }
    }
    out
}

pub(super) fn plots(t: &MeshTables, dir: &std::path::Path) -> Result<Vec<PathBuf>, CliError> {
    std::fs::create_dir_all(dir).map_err(|e| CliError::runtime(format!("{}: {e}", dir.display())))?;
    type Quantity = (&'static str, &'static str, &'static str, fn(&MeshRow) -> f64);
    let quantities: [Quantity; 4] = [
        ("lambda1", "pinion directional rotation radius λy(1)", "λy(1) [mm]", |r| r.h1[4] * 1e3),
        ("lambda2", "gear directional rotation radius λy(2)", "λy(2) [mm]", |r| r.h2[4] * 1e3),
        ("km", "mesh stiffness km", "km [1e8 N/m]", |r| r.km / 1e8),
        ("pairs", "tooth pairs in contact", "pairs [-]", |r| r.pairs as f64),
    ];
    let mut files = vec![];
    for flank in [Flank::Drive, Flank::Coast] {
        if flank == Flank::Coast && t.coast_mirrored {
            continue;
        }
        for (stem, title, ylab, f) in quantities {
            let data: Vec<(String, Vec<(f64, f64)>)> = t
                .flank(flank)
                .torques
                .iter()
                .map(|&tq| {
                    let pts = t
                        .rows
                        .iter()
                        .filter(|r| r.flank == flank && r.torque == tq)
                        .map(|r| (r.roll_angle.to_degrees(), f(r)))
                        .collect();
                    (format!("{tq} N·m"), pts)
                })
                .collect();
            let series: Vec<Series> = data.iter().enumerate().map(|(i, (l, p))| Series::nth(l, p, i)).collect();
            let name = format!("mesh_{}_{stem}", flank.name());
            files.extend(
                line_chart(
                    &dir.join(name),
                    &format!("{title}, {} flank, over one mesh cycle", flank.name()),
                    "pinion roll angle [deg]",
                    ylab,
                    &series,
                    false,
                )
                .map_err(CliError::runtime)?,
            );
        }
    }
    Ok(files)
}

pub fn run(a: Args) -> CliResult {
    if let Some(out) = &a.out {
        super::limits::out_extension("--out", out, &[("csv", "a mesh table CSV file")])?;
    }
    let (map, p) = a.params.model()?;
    if let Some(out) = &a.out {
        super::limits::not_an_input("--out", out, &a.params.inputs(&map))?;
    }
    let tables = match &a.check {
        Some(path) => std::sync::Arc::new(
            mesh_file::read_tables(path, p.blank.pinion_teeth)
                .map_err(|e| CliError { code: 1, message: e.to_string() })?,
        ),
        None => GearPair::new(&p).map_err(CliError::runtime)?.tables,
    };
    if let Some(out) = &a.out {
        let what = if p.mesh.tables.is_some() { "the params' mesh.tables" } else { "default tables" };
        let comment = format!(
            "hypoid_dynamics mesh tables ({what}), written by `hypoid_dynamics mesh-tables --out`.\n\
             SI units: torque N·m, roll_angle rad (pinion, one mesh cycle = 2π/z1, z1 = {}), λ and τ m, km N/m, el m.\n\
             Built from the blank data by hypoid_model::contact_path: see its documentation for every modelling choice.",
            p.blank.pinion_teeth
        );
        std::fs::write(out, mesh_file::write_rows(&tables.rows, &comment))
            .map_err(|e| CliError::runtime(format!("{}: {e}", out.display())))?;
        eprintln!("wrote {} rows to {}", tables.rows.len(), out.display());
    }
    let files = match &a.plot {
        Some(dir) => plots(&tables, dir)?,
        None => vec![],
    };
    let s = summary(&tables);
    if a.json {
        let doc = serde_json::json!({
            "nodes": tables.knots.len(),
            "coast_mirrored": tables.coast_mirrored,
            "levels": s,
            "plots": files,
            "checked": a.check.as_ref().map(|p| serde_json::json!({"file": p, "valid": true})),
        });
        println!("{}", serde_json::to_string_pretty(&doc).map_err(CliError::runtime)?);
    } else {
        println!(
            "{} roll-angle nodes per mesh cycle; coast flank {}",
            tables.knots.len(),
            if tables.coast_mirrored { "mirrored from the drive flank" } else { "tabulated" }
        );
        println!("flank  torque[N·m]  λy(1) min/mean/max [mm]   λy(2) mean [mm]  km min/mean/max [1e8 N/m]  eL p-p [µm]  1/2 pairs [%]");
        for l in &s {
            println!(
                "{:<6} {:>10.1}  {:>6.2} {:>6.2} {:>6.2}       {:>8.2}       {:>5.3} {:>5.3} {:>5.3}       {:>6.3}      {:>3.0}/{:>3.0}",
                l.flank.name(),
                l.torque,
                l.lambda1[0] * 1e3,
                l.lambda1[1] * 1e3,
                l.lambda1[2] * 1e3,
                l.lambda2[1] * 1e3,
                l.km[0] / 1e8,
                l.km[1] / 1e8,
                l.km[2] / 1e8,
                l.el_peak_to_peak * 1e6,
                l.pairs_fraction[0] * 100.0,
                l.pairs_fraction[1] * 100.0
            );
        }
        for f in files {
            eprintln!("wrote {}", f.display());
        }
        if let Some(path) = &a.check {
            println!(
                "{}: OK, a valid mesh table file ({} rows, {} flank and torque levels)",
                path.display(),
                tables.rows.len(),
                s.len()
            );
        }
    }
    Ok(())
}
