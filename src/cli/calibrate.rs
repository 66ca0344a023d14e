//! `hypoid_dynamics calibrate`: the fitted values the default params file carries.

use super::{CliError, CliResult, ParamsArg};
use hypoid_analysis::calibration::calibrate;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    params: ParamsArg,
    /// One JSON document on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> CliResult {
    let (_, p) = a.params.model()?;
    let c = calibrate(&p).ok_or_else(|| CliError::runtime("a Table 2 target is out of reach of these parameters"))?;
    if a.json {
        println!("{}", serde_json::to_string(&c).map_err(CliError::runtime)?);
    } else {
        println!("system.pinion_bending_lever: {:.6}   # m, pure x1 mode = 887.9 Hz", c.pinion_bending_lever);
        println!("system.gear_bending_lever: {:.6}     # m, pure gear mode = 427.4 Hz", c.gear_bending_lever);
        for (t, k) in &c.stiffness {
            println!("mesh.levels.t{t:.0}.stiffness: {k:.4e}   # N/m, top mode = Table 2 mode 9 at {t} N·m");
        }
    }
    Ok(())
}
