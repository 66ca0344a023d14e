//! `hypoid_dynamics bench`: simulated seconds per wall second, repeated runs.

use super::{CliError, CliResult, ParamsArg};
use crate::analysis::bench::{run_case, CASES};
use crate::config;
use crate::physics::dynamics::GearPair;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    params: ParamsArg,
    /// Simulated seconds per timed run.
    #[arg(long, default_value_t = 2.0)]
    seconds: f64,
    /// Timed runs per case.
    #[arg(long, default_value_t = 5)]
    repeat: usize,
    /// Output sample rate, Hz.
    #[arg(long, default_value_t = 25600.0)]
    sample_rate: f64,
    /// One JSON document on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> CliResult {
    let (map, p) = a.params.model()?;
    let control = config::step_control(&map)?;
    let pair = GearPair::new(&p).map_err(CliError::usage)?;
    if a.repeat == 0 || a.seconds.is_nan() || a.seconds <= 0.0 {
        return Err(CliError::usage("--repeat must be ≥ 1 and --seconds > 0"));
    }
    let mut doc = vec![];
    for case in &CASES {
        let mut runs = vec![];
        for _ in 0..a.repeat {
            runs.push(
                run_case(&pair, case, control, a.sample_rate, a.seconds)
                    .map_err(|e| CliError::runtime(format!("solver: {e}")))?,
            );
        }
        let mut f: Vec<f64> = runs.iter().map(|r| r.realtime_factor).collect();
        f.sort_by(f64::total_cmp);
        let median = f[f.len() / 2];
        let r0 = runs[0];
        if !a.json {
            println!(
                "{:<32} median {:>7.0}× real time (min {:.0}×, max {:.0}×, {} runs of {} s); {} steps/s, {} contact switches/s, {} samples/s",
                case.name,
                median,
                f[0],
                f[f.len() - 1],
                a.repeat,
                a.seconds,
                (r0.steps as f64 / a.seconds).round(),
                (r0.contact_switches as f64 / a.seconds).round(),
                (r0.samples as f64 / a.seconds).round()
            );
        }
        doc.push(serde_json::json!({"case": case, "median_realtime_factor": median, "runs": runs}));
    }
    if a.json {
        println!("{}", serde_json::json!({ "sample_rate_hz": a.sample_rate, "cases": doc }));
    }
    Ok(())
}
