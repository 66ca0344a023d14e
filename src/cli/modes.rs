//! `hypoid_dynamics modes`: natural frequencies, damping and dominant coordinates per
//! torque, beside Table 2.

use super::limits::OperatingLimits;
use super::{parse_torques, CliResult, ParamsArg};
use hypoid_analysis::table2::{modes_at, PAPER, TORQUES};
use hypoid_model::dynamics::GearPair;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    params: ParamsArg,
    /// Pinion torques, N·m, comma-separated (< 0: coast; the linear model's coast flank
    /// mirrors the drive flank, so its modes equal those at |T|).
    #[arg(long, default_value = "113,226,509", allow_hyphen_values = true)]
    torque: String,
    /// One JSON document on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> CliResult {
    let (map, p) = a.params.model()?;
    let lim = OperatingLimits::of(&map, &p)?;
    let torques = parse_torques(&a.torque).map_err(|e| super::CliError::usage(format!("--torque: {e}")))?;
    for &t in &torques {
        lim.torque("--torque", t, true)?;
    }
    let pair = GearPair::new(&p).map_err(super::CliError::usage)?;
    let mut doc = vec![];
    for &t in &torques {
        let ms = modes_at(&pair, t);
        let col = TORQUES.iter().position(|&x| x == t);
        if a.json {
            let modes: Vec<_> = ms
                .iter()
                .map(|m| {
                    let mut v = serde_json::json!({
                        "index": m.index,
                        "frequency_hz": m.frequency_hz,
                        "damping_ratio": m.damping_ratio,
                        "dominant": m.dominant,
                    });
                    if let Some(c) = col {
                        let paper = PAPER[m.index - 1].frequency_hz[c];
                        v["paper_frequency_hz"] = paper.into();
                        v["error_percent"] = (100.0 * (m.frequency_hz - paper) / paper).into();
                    }
                    v
                })
                .collect();
            doc.push(
                serde_json::json!({"torque_nm": t, "stiffness_n_per_m": pair.mesh.at_torque(t).km, "modes": modes}),
            );
        } else {
            println!("torque {t} N·m (km = {:.4e} N/m)", pair.mesh.at_torque(t).km);
            println!(
                "{:>4} {:>10} {:>10} {:>8} {:>8}  dominant (ours | Table 2)",
                "mode", "f [Hz]", "Table 2", "diff %", "zeta"
            );
            for m in &ms {
                let (paper, diff) = match col {
                    Some(c) => {
                        let pf = PAPER[m.index - 1].frequency_hz[c];
                        (format!("{pf:.1}"), format!("{:+.2}", 100.0 * (m.frequency_hz - pf) / pf))
                    }
                    None => ("-".into(), "-".into()),
                };
                println!(
                    "{:>4} {:>10.1} {:>10} {:>8} {:>8.4}  {} | {}",
                    m.index,
                    m.frequency_hz,
                    paper,
                    diff,
                    m.damping_ratio,
                    m.dominant.join("-"),
                    PAPER[m.index - 1].dominant.join("-")
                );
            }
            println!();
        }
    }
    if a.json {
        println!("{}", serde_json::json!({"torques": doc}));
    }
    Ok(())
}
