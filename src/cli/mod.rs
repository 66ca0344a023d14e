//! The command line: subcommands as clients of the physics library.
//!
//! Exit codes: 0 success, 2 bad parameters or usage, 1 a failure while running (solver
//! divergence, I/O). Machine-readable output with `--json` goes to stdout as one JSON
//! document; human text goes to stderr or stdout when no JSON is asked for.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use hypoid_config::{self as config, ConfigError, ParamMap};
use hypoid_model::params::ModelParams;

mod bags;
mod bench;
mod calibrate;
mod figures;
mod figures_nltv;
mod hbm;
pub mod limits;
mod mesh_tables;
mod modes;
mod nvh;
mod simulate;
mod tca;
mod validate;

/// A failed command: the message and the exit code.
#[derive(Debug)]
pub struct CliError {
    pub code: u8,
    pub message: String,
}

impl From<ConfigError> for CliError {
    fn from(e: ConfigError) -> Self {
        CliError { code: 2, message: e.to_string() }
    }
}

impl CliError {
    pub fn runtime(msg: impl std::fmt::Display) -> Self {
        CliError { code: 1, message: msg.to_string() }
    }
    pub fn usage(msg: impl std::fmt::Display) -> Self {
        CliError { code: 2, message: msg.to_string() }
    }
}

pub type CliResult = Result<(), CliError>;

#[derive(Parser)]
#[command(name = "hypoid_dynamics", version, about = "Nonlinear time-varying hypoid gear dynamics (Cheng & Lim 2003)")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The real-time ROS 2 node (options after --ros-args, as ROS 2 takes them).
    ///
    /// Every parameter of the params file (rates, limits.*, record.*, the model's) is a ROS
    /// parameter: `-p name:=value` sets one, `--params-file FILE` many; the README lists them.
    Node {
        /// `--ros-args -p name:=value --params-file FILE -r __ns:=/x -r __node:=name -r from:=to
        /// --log-level LEVEL` (LEVEL: debug, info, warn, error, fatal)
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<String>,
    },
    /// Linear time-invariant modal analysis per torque, beside Table 2 of the paper.
    Modes(modes::Args),
    /// Offline time simulation at an operating point (or a speed ramp), written as CSV or as an MCAP recording.
    Simulate(simulate::Args),
    /// Run the validation suite and write docs/validation-report.md.
    Validate(validate::Args),
    /// Topics, types, counts, duration and compression of a bag directory or .mcap (like `ros2 bag info`).
    Info(bags::InfoArgs),
    /// Drive the model from a recording's command topics, as fast as possible, deterministically.
    Resim(bags::ResimArgs),
    /// Publish a recording onto the ROS graph with its original timing (like `ros2 bag play`).
    Replay(bags::ReplayArgs),
    /// Copy the readable part of a damaged or cut-short recording into a complete file or bag directory.
    Recover(bags::RecoverArgs),
    /// Steady-state response against mesh frequency, state carried between steps (jumps).
    Sweep(nvh::SweepArgs),
    /// FFT of the steady-state response at a speed, against frequency and mesh order.
    Spectrum(nvh::SpectrumArgs),
    /// Speed sweep drawn as an order colour map of a chosen output.
    Waterfall(nvh::WaterfallArgs),
    /// Frequency response by harmonic balance: stable and unstable branches, folds, Floquet stability.
    Hbm(hbm::Args),
    /// Measure simulated seconds per wall second (linear and nonlinear model).
    Bench(bench::Args),
    /// Fit the inferred parameters that Table 2 determines (bending levers, km per torque).
    Calibrate(calibrate::Args),
    /// Write (or check) the time-varying mesh tables of the NLTV model; plot them.
    MeshTables(mesh_tables::Args),
    /// Tooth surfaces from Table 1's machine settings and unloaded tooth contact analysis.
    Tca(tca::Args),
}

/// `--params FILE` and `-p name:=value` shared by the subcommands.
#[derive(clap::Args, Debug, Clone)]
pub struct ParamsArg {
    /// ROS 2 params YAML (default: the built-in params/cheng_lim_2003.yaml).
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Set one parameter over the params file, as the node's `-p name:=value` (repeatable),
    /// e.g. `-p limits.max_speed:=1500`.
    #[arg(short = 'p', long = "param", value_name = "NAME:=VALUE")]
    pub set: Vec<String>,
}

impl ParamsArg {
    pub fn map(&self) -> Result<ParamMap, CliError> {
        let files: Vec<PathBuf> = self.params.iter().cloned().collect();
        let overrides = self
            .set
            .iter()
            .map(|s| match s.split_once(":=") {
                Some((k, v)) if !k.is_empty() => Ok((k.to_string(), v.to_string())),
                _ => Err(CliError::usage(format!("-p `{s}`: expected NAME:=VALUE, e.g. limits.max_speed:=1500"))),
            })
            .collect::<Result<Vec<_>, _>>()?;
        let merged = hypoid_node::node_params::merged_map(&files, &overrides, "/hypoid_dynamics")?;
        // A params file given to one offline command is that command's: a key it does not
        // have is a typo, not another node's (the node ignores those, as rclcpp does).
        if let Some((key, _)) = merged.ignored.first() {
            return Err(hypoid_config::ConfigError::Unknown { key: key.clone() }.into());
        }
        Ok(merged.map)
    }
    /// Files the parameters are read from (name, path): the params file and `mesh.tables`.
    pub fn inputs(&self, map: &ParamMap) -> Vec<(String, PathBuf)> {
        let mut v: Vec<(String, PathBuf)> = self.params.iter().map(|p| ("--params".to_string(), p.clone())).collect();
        if let Ok(t) = config::Reader::new(map).string("mesh.tables") {
            if !t.is_empty() {
                v.push(("mesh.tables".to_string(), PathBuf::from(t)));
            }
        }
        v
    }
    /// What the parameters are, for reports: the file (or the built-in default) and overrides.
    pub fn describe(&self) -> String {
        let base = self
            .params
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "built-in params/cheng_lim_2003.yaml".into());
        if self.set.is_empty() {
            base
        } else {
            format!("{base} with -p {}", self.set.join(" -p "))
        }
    }
    pub fn model(&self) -> Result<(ParamMap, ModelParams), CliError> {
        let map = self.map()?;
        let p = config::model_params(&map)?;
        Ok((map, p))
    }
}

/// `--torque`, `--from`, `--to` of the frequency-response subcommands (`sweep`, `hbm`):
/// one definition so their parsing and limits stay alike.
#[derive(clap::Args, Debug, Clone)]
pub struct BandArgs {
    /// Pinion torque(s), N·m, comma-separated (sweep: each is swept, in parallel, < 0 is
    /// coast, ≠ 0; hbm: drive, > 0).
    #[arg(long, allow_hyphen_values = true)]
    pub torque: String,
    /// Lowest mesh frequency, Hz (its pinion speed within limits.max_speed).
    #[arg(long, allow_negative_numbers = true)]
    pub from: Option<f64>,
    /// Highest mesh frequency, Hz (≥ --from; sweep: --direction says which way it is swept).
    #[arg(long, allow_negative_numbers = true)]
    pub to: Option<f64>,
}

impl BandArgs {
    /// The torques, each within the operating limits.
    pub fn torques(&self, lim: &limits::OperatingLimits) -> Result<Vec<f64>, CliError> {
        let torques = parse_torques(&self.torque).map_err(|e| CliError::usage(format!("--torque: {e}")))?;
        for &t in &torques {
            lim.torque("--torque", t, true)?;
        }
        Ok(torques)
    }

    /// (--from, --to) in Hz, both given and within the speed limit, from ≤ to.
    pub fn band(&self, lim: &limits::OperatingLimits) -> Result<(f64, f64), CliError> {
        let need = |name: &str, v: Option<f64>| v.ok_or_else(|| CliError::usage(format!("{name} HZ is required")));
        let (lo, hi) =
            (lim.mesh_hz("--from", need("--from", self.from)?)?, lim.mesh_hz("--to", need("--to", self.to)?)?);
        if lo > hi {
            return Err(CliError::usage(format!(
                "--from {lo} Hz is above --to {hi} Hz: give the band low to high (sweep --direction down sweeps it \
                 from --to down to --from)"
            )));
        }
        Ok((lo, hi))
    }
}

/// Parse a comma-separated list of pinion torques, N·m (finite; < 0 is coast).
pub fn parse_torques(s: &str) -> Result<Vec<f64>, String> {
    s.split(',')
        .map(|x| match x.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(format!("`{x}` is not a finite number")),
        })
        .collect()
}

/// Entry point of the binary.
pub fn run() -> ExitCode {
    // `ros2 run` and launch_ros start an executable as `EXE [args] --ros-args ...`: with no
    // subcommand before `--ros-args`, the executable is the node.
    if std::env::args_os().nth(1).is_some_and(|a| a == "--ros-args") {
        return finish(run_node(std::env::args_os().skip(1)));
    }
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Node { args } => run_node(args.into_iter().map(Into::into)),
        Command::Modes(a) => modes::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::MeshTables(a) => mesh_tables::run(a),
        Command::Tca(a) => tca::run(a),
        Command::Validate(a) => validate::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Info(a) => bags::info(a),
        Command::Resim(a) => bags::resim(a),
        Command::Recover(a) => bags::recover(a),
        Command::Replay(a) => bags::replay(a),
        Command::Sweep(a) => nvh::sweep_cmd(a),
        Command::Spectrum(a) => nvh::spectrum_cmd(a),
        Command::Waterfall(a) => nvh::waterfall_cmd(a),
        Command::Hbm(a) => hbm::run(a),
    };
    finish(result)
}

/// The node, with the arguments after `node` (or after the executable, from `ros2 run`).
fn run_node(args: impl Iterator<Item = std::ffi::OsString>) -> Result<(), CliError> {
    let args: Vec<String> = args
        .map(|a| {
            a.into_string().map_err(|a| CliError::usage(format!("--ros-args: `{}` is not UTF-8", a.to_string_lossy())))
        })
        .collect::<Result<_, _>>()?;
    hypoid_node::node::run(&args).map_err(|e| CliError { code: e.exit_code(), message: e.to_string() })
}

/// The exit status of a command, its error on stderr.
fn finish(result: Result<(), CliError>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hypoid_dynamics: error: {}", e.message);
            ExitCode::from(e.code)
        }
    }
}
