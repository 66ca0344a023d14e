//! `sweep`, `spectrum`, `waterfall`: the paper's frequency-domain results from the
//! command line, as CSV, JSON and PNG/SVG plots.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use super::limits::{self, OperatingLimits};
use super::{CliError, CliResult, ParamsArg};
use hypoid_analysis::spectrum::{sensor_spectrum, steady_spectrum, Output};
use hypoid_analysis::sweep::{
    describe_bands, run_sweep, BranchKey, Direction, SweepError, SweepPlan, SweepPoint, SweepProgress, SweepReport,
    SweepSensors,
};
use hypoid_config as config;
use hypoid_model::dynamics::{GearPair, ModelKind};
use hypoid_model::integrator::StepControl;
use hypoid_model::lte::MAX_HARMONICS;
use hypoid_model::params::ModelParams;
use hypoid_model::simulator::SimConfig;
use hypoid_plot::{color_map, line_chart, Series, DASHES, PALETTE};

fn progress(quiet: bool) -> MultiProgress {
    let target = if quiet || !std::io::stderr().is_terminal() {
        ProgressDrawTarget::hidden()
    } else {
        ProgressDrawTarget::stderr()
    };
    MultiProgress::with_draw_target(target)
}

fn bar(m: &MultiProgress, len: usize, what: String) -> ProgressBar {
    let b = m.add(ProgressBar::new(len as u64));
    if let Ok(s) = ProgressStyle::with_template("{msg:>28} [{bar:40}] {pos}/{len} {elapsed_precise} (eta {eta})") {
        b.set_style(s.progress_chars("=> "));
    }
    b.set_message(what);
    b
}

fn out_dir(dir: &Path) -> Result<(), CliError> {
    std::fs::create_dir_all(dir).map_err(|e| CliError::runtime(format!("{}: {e}", dir.display())))
}

/// Refuse an output directory whose files (`names`) would overwrite an input.
fn outputs_not_inputs(params: &ParamsArg, map: &config::ParamMap, dir: &Path, names: &[&str]) -> CliResult {
    let inputs = params.inputs(map);
    names.iter().try_for_each(|n| limits::not_an_input("--out", &dir.join(n), &inputs))
}

fn write(path: &Path, text: &str) -> CliResult {
    std::fs::write(path, text).map_err(|e| CliError::runtime(format!("{}: {e}", path.display())))
}

fn sim_config(map: &config::ParamMap, model: &Option<String>, torque: f64) -> Result<SimConfig, CliError> {
    let kind = match model {
        Some(m) => config::parse_model_kind("--model", m)?,
        None => config::model_kind(map)?,
    };
    Ok(SimConfig { kind, torque, speed: 100.0, sample_rate: 1000.0, control: config::step_control(map)? })
}

/// What `--output` names: a model output, or a virtual sensor of the params
/// (`sensor:<name>`).
#[derive(Debug, Clone)]
pub(crate) enum Chosen {
    Model(Output),
    Sensor { index: usize, name: String, unit: &'static str },
}

impl Chosen {
    pub(crate) fn name(&self) -> String {
        match self {
            Chosen::Model(o) => o.name().to_string(),
            Chosen::Sensor { name, .. } => format!("sensor:{name}"),
        }
    }
    pub(crate) fn unit(&self) -> &'static str {
        match self {
            Chosen::Model(o) => o.unit(),
            Chosen::Sensor { unit, .. } => unit,
        }
    }
}

/// The sensors of the params (FRF files relative to the params file).
pub(crate) fn sensors_of(
    params: &ParamsArg,
    map: &config::ParamMap,
) -> Result<Vec<hypoid_sensors::SensorSpec>, CliError> {
    let base = params.params.as_ref().and_then(|p| p.parent().map(Path::to_path_buf));
    Ok(config::sensor_specs(map, base.as_deref())?)
}

/// Parse `--output`: mesh_force, dte, pinion_bearing, gear_bearing or sensor:<name>.
pub(crate) fn choose(s: &str, specs: &[hypoid_sensors::SensorSpec], allowed: &str) -> Result<Chosen, CliError> {
    if let Some(name) = s.strip_prefix("sensor:") {
        let index = specs.iter().position(|x| x.name == name).ok_or_else(|| {
            let known: Vec<&str> = specs.iter().map(|x| x.name.as_str()).collect();
            CliError::usage(format!(
                "--output `{s}`: no sensor `{name}` in the params (sensors.names: [{}])",
                known.join(", ")
            ))
        })?;
        return Ok(Chosen::Sensor { index, name: name.to_string(), unit: specs[index].kind.unit() });
    }
    Output::parse(s)
        .map(Chosen::Model)
        .ok_or_else(|| CliError::usage(format!("--output `{s}` unknown: expected {allowed} or sensor:<name>")))
}

/// A sensor swept beside the model: its index in the params' sensors, name and unit.
type SweptSensor = (usize, String, &'static str);
/// (file stem, title, y label, value, log scale) of one sweep plot.
type PlotSpec = (&'static str, &'static str, &'static str, fn(&SweepPoint) -> f64, bool);

#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    #[command(flatten)]
    params: ParamsArg,
    #[command(flatten)]
    band: super::BandArgs,
    /// Step, Hz (at most 10000 steps per branch).
    #[arg(long, allow_negative_numbers = true)]
    step: f64,
    /// up (--from to --to), down (--to to --from) or both.
    #[arg(long, default_value = "both")]
    direction: String,
    /// nltv, nlti or lti, or a comma-separated list of them swept side by side (Fig. 10:
    /// `nltv,nlti,lti`; default: the `model` parameter).
    #[arg(long)]
    model: Option<String>,
    /// Mesh cycles to settle at each step.
    #[arg(long, default_value_t = 150.0, allow_negative_numbers = true)]
    settle_cycles: f64,
    /// Keep only the first N LTE harmonics (Fig. 15: 1 = the fundamental only).
    #[arg(long)]
    harmonics: Option<usize>,
    /// Constant mesh stiffness km, N/m, for every torque (Fig. 11; default: load-dependent).
    #[arg(long, allow_negative_numbers = true)]
    km: Option<f64>,
    /// Mesh cycles recorded at each step (≥ 1).
    #[arg(long, default_value_t = 50.0, allow_negative_numbers = true)]
    record_cycles: f64,
    /// Also sweep a virtual sensor of the params, `sensor:<name>` (repeatable): its RMS
    /// per step is added to the CSV, the JSON and a plot; the model is then sampled at
    /// `sample_rate_hz` throughout.
    #[arg(long = "output", value_name = "sensor:NAME")]
    outputs: Vec<String>,
    /// Output directory (CSV, JSON, PNG, SVG).
    #[arg(long, default_value = "sweep_out")]
    out: PathBuf,
    /// One JSON document on stdout.
    #[arg(long)]
    json: bool,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
}

pub fn sweep_cmd(a: SweepArgs) -> CliResult {
    let (map, p) = a.params.model()?;
    outputs_not_inputs(&a.params, &map, &a.out, &["sweep.csv", "sweep.json"])?;
    let mut plan = sweep_plan(&a, &map, &p)?;
    let specs = sensors_of(&a.params, &map)?;
    let chosen = swept_sensors(&a.outputs, &specs)?;
    let rate = config::Reader::new(&map).positive("sample_rate_hz")?;
    let pair = GearPair::new(&p).map_err(CliError::usage)?;
    // The solver settings are read last (and the `model` parameter with them, even under
    // --model), as each branch read them before.
    plan.control = sim_config(&map, &None, 0.0)?.control;
    if !chosen.is_empty() {
        plan.sensors = Some(SweepSensors { specs, sample_rate: rate });
    }
    let report = run_with_bars(&pair, &plan, a.quiet || a.json)?;
    out_dir(&a.out)?;
    write(&a.out.join("sweep.csv"), &sweep_csv(&report, &chosen))?;
    let doc = serde_json::json!({ "sweeps": summaries(&report, &chosen, !a.json) });
    write(&a.out.join("sweep.json"), &doc.to_string())?;
    let mut files = vec![a.out.join("sweep.csv"), a.out.join("sweep.json")];
    files.extend(model_plots(&a.out, &plan, &report)?);
    files.extend(sensor_plots(&a.out, &plan, &report, &chosen)?);
    if a.json {
        println!("{doc}");
    } else {
        for f in files {
            eprintln!("wrote {}", f.display());
        }
    }
    Ok(())
}

/// The study the arguments ask for, every number checked against the limits (the solver
/// settings still the defaults, no sensors yet).
fn sweep_plan(a: &SweepArgs, map: &config::ParamMap, p: &ModelParams) -> Result<SweepPlan, CliError> {
    let models: Vec<ModelKind> = match &a.model {
        Some(list) => {
            list.split(',').map(|m| config::parse_model_kind("--model", m.trim())).collect::<Result<_, _>>()?
        }
        None => vec![config::model_kind(map)?],
    };
    let lim = OperatingLimits::of(map, p)?;
    let torques = a.band.torques(&lim)?;
    let (lo, hi) = a.band.band(&lim)?;
    limits::positive("--step", a.step)?;
    let points = ((hi - lo) / a.step + 1e-9).floor() + 1.0;
    if points > limits::MAX_SWEEP_POINTS as f64 {
        return Err(CliError::usage(format!(
            "--step {} Hz gives {points:.4e} steps from --from {lo} to --to {hi} Hz, above the limit of {} steps per \
             branch: give a larger --step or a narrower band",
            a.step,
            limits::MAX_SWEEP_POINTS
        )));
    }
    limits::non_negative("--settle-cycles", a.settle_cycles)?;
    if !(a.record_cycles.is_finite() && a.record_cycles >= 1.0) {
        return Err(CliError::usage(format!("--record-cycles must be a finite number ≥ 1, got {}", a.record_cycles)));
    }
    if let Some(k) = a.km {
        lim.km("--km", k)?;
    }
    if let Some(h) = a.harmonics {
        limits::count("--harmonics", h, 1, MAX_HARMONICS, "the LTE series hold at most that many harmonics")?;
    }
    let directions = match a.direction.as_str() {
        "up" => vec![Direction::Up],
        "down" => vec![Direction::Down],
        "both" => vec![Direction::Up, Direction::Down],
        o => return Err(CliError::usage(format!("--direction must be up, down or both, got `{o}`"))),
    };
    let plan = SweepPlan {
        models,
        torques,
        directions,
        from_hz: lo,
        to_hz: hi,
        step_hz: a.step,
        settle_cycles: a.settle_cycles,
        record_cycles: a.record_cycles,
        samples_per_cycle: 32.0,
        lte_harmonics: a.harmonics,
        stiffness: a.km,
        control: StepControl::default(),
        sensors: None,
    };
    limits::work(
        &format!("this sweep ({} branches of {points} steps)", plan.branches().len()),
        plan.model_seconds(),
        "raise --from, give a larger --step, fewer --settle-cycles or --record-cycles, or fewer torques or models",
    )?;
    Ok(plan)
}

/// The sensors `--output sensor:<name>` adds (a model output is refused: a sweep
/// reports them all).
fn swept_sensors(outputs: &[String], specs: &[hypoid_sensors::SensorSpec]) -> Result<Vec<SweptSensor>, CliError> {
    let mut chosen = vec![];
    for o in outputs {
        match choose(o, specs, "sensor:<name>")? {
            Chosen::Sensor { index, name, unit } => chosen.push((index, name, unit)),
            Chosen::Model(m) => {
                return Err(CliError::usage(format!(
                    "--output {}: a sweep reports every model output already; --output adds sensor:<name>",
                    m.name()
                )))
            }
        }
    }
    Ok(chosen)
}

/// [`run_sweep`] with a progress bar per branch (hidden when `quiet` or off a terminal).
fn run_with_bars(pair: &GearPair, plan: &SweepPlan, quiet: bool) -> Result<SweepReport, CliError> {
    let mp = progress(quiet);
    let bars: Vec<OnceLock<ProgressBar>> = plan.branches().iter().map(|_| OnceLock::new()).collect();
    let on = |branch: usize, f: &dyn Fn(&ProgressBar)| {
        if let Some(b) = bars.get(branch).and_then(OnceLock::get) {
            f(b);
        }
    };
    run_sweep(pair, plan, |e| match e {
        SweepProgress::Started { branch, key, steps } => {
            let what = format!("{} {} N·m {}", key.model.name(), key.torque, key.direction);
            if let Some(slot) = bars.get(branch) {
                let _ = slot.set(bar(&mp, steps, what));
            }
        }
        SweepProgress::Stepped { branch } => on(branch, &|b| b.inc(1)),
        SweepProgress::Finished { branch } => on(branch, &|b| b.finish()),
    })
    .map_err(|e| match e {
        SweepError::Sensors(e) => CliError::usage(e.to_string()),
        e @ SweepError::Solver { .. } => CliError::runtime(e.to_string()),
    })
}

/// `sweep.csv`: a row per step of every branch, the chosen sensors' RMS last.
fn sweep_csv(report: &SweepReport, chosen: &[SweptSensor]) -> String {
    let mut csv = String::from(
        "torque [N*m],direction,mesh_frequency [Hz],mesh_force_mean [N],mesh_force_rms [N],mesh_force_pp [N],dte_rms [m],pinion_bearing_rms [N],gear_bearing_rms [N],separated_fraction [-],back_side_fraction [-],model",
    );
    for (_, name, unit) in chosen {
        let _ = write!(csv, ",sensor_{name}_rms [{unit}]");
    }
    csv.push('\n');
    for b in &report.branches {
        let (t, d) = (b.key.torque, b.key.direction);
        for (i, p) in b.points.iter().enumerate() {
            let _ = write!(
                csv,
                "{t},{d},{},{},{},{},{:e},{},{},{},{},{}",
                p.mesh_hz,
                p.force_mean,
                p.force_rms,
                p.force_pp,
                p.dte_rms,
                p.pinion_bearing_rms,
                p.gear_bearing_rms,
                p.separated_fraction,
                p.back_fraction,
                b.key.model.name()
            );
            for (idx, _, _) in chosen {
                let _ = write!(csv, ",{:e}", b.sensor_rms[*idx][i]);
            }
            csv.push('\n');
        }
    }
    csv
}

/// The `sweeps` of `sweep.json`, one per model and torque; with `tell`, a line of each
/// on stderr (separation, jumps, hysteresis).
fn summaries(report: &SweepReport, chosen: &[SweptSensor], tell: bool) -> Vec<serde_json::Value> {
    let sensors_json = |branch: Option<usize>| -> serde_json::Value {
        let Some(b) = branch.and_then(|i| report.branches.get(i)) else {
            return serde_json::json!({});
        };
        chosen
            .iter()
            .map(|(idx, name, _)| (name.clone(), serde_json::json!(b.sensor_rms[*idx])))
            .collect::<serde_json::Map<_, _>>()
            .into()
    };
    let mut per_torque = vec![];
    for s in &report.summaries {
        let (up, down) = (report.points(s.up), report.points(s.down));
        per_torque.push(serde_json::json!({
            "model": s.model.name(), "torque_nm": s.torque, "up": up, "down": down, "jumps": s.jumps,
            "sensor_rms": { "up": sensors_json(s.up), "down": sensors_json(s.down),
                "units": chosen.iter().map(|(_, n, u)| (n.clone(), serde_json::json!(u))).collect::<serde_json::Map<_, _>>() },
            "separated_bands_hz": { "up": s.separated_up, "down": s.separated_down },
            "max_back_side_fraction": s.max_back_fraction,
        }));
        if tell {
            let sep =
                |name: &str, b: &[(f64, f64)], given: bool| given.then(|| format!("{name} {}", describe_bands(b)));
            let seps: Vec<String> =
                [sep("up", &s.separated_up, !up.is_empty()), sep("down", &s.separated_down, !down.is_empty())]
                    .into_iter()
                    .flatten()
                    .collect();
            let jumps = if up.is_empty() || down.is_empty() {
                "jumps and hysteresis need both branches (--direction both)".to_string()
            } else {
                s.jumps.to_string()
            };
            eprintln!("{} {} N·m: separation {}; {jumps}", s.model.name(), s.torque, seps.join(", "));
        }
    }
    per_torque
}

/// A branch's legend entry (the model named when several are swept).
fn branch_label(plan: &SweepPlan, key: &BranchKey) -> String {
    let (t, d) = (key.torque, key.direction);
    if plan.models.len() > 1 {
        format!("{} {t} N·m, sweep {d}", key.model.name().to_uppercase())
    } else {
        format!("{t} N·m, sweep {d}")
    }
}

/// The models swept, for plot titles.
fn model_names(plan: &SweepPlan) -> String {
    plan.models.iter().map(|k| k.name()).collect::<Vec<_>>().join(", ")
}

/// A plot of each model output against mesh frequency, every branch on it.
fn model_plots(dir: &Path, plan: &SweepPlan, report: &SweepReport) -> Result<Vec<PathBuf>, CliError> {
    let plots: [PlotSpec; 5] = [
        ("mesh_force_rms", "Dynamic mesh force", "RMS mesh force [N]", |p| p.force_rms, true),
        ("dte_rms", "Dynamic transmission error", "RMS DTE [m]", |p| p.dte_rms, true),
        ("pinion_bearing_rms", "Pinion bearing force", "RMS pinion bearing force [N]", |p| p.pinion_bearing_rms, true),
        ("gear_bearing_rms", "Gear bearing force", "RMS gear bearing force [N]", |p| p.gear_bearing_rms, true),
        ("separated_fraction", "Tooth separation", "time separated [fraction]", |p| p.separated_fraction, false),
    ];
    let groups: Vec<(ModelKind, f64)> =
        plan.models.iter().flat_map(|&k| plan.torques.iter().map(move |&t| (k, t))).collect();
    let mut files = vec![];
    for (stem, title, ylab, f, log) in plots {
        let data: Vec<(String, Vec<(f64, f64)>)> = report
            .branches
            .iter()
            .map(|b| (branch_label(plan, &b.key), b.points.iter().map(|p| (p.mesh_hz, f(p))).collect()))
            .collect();
        // A colour per model and torque, a dash per model and direction: curves that
        // coincide (the two branches away from a jump, NLTI and LTI without separation)
        // show through each other's gaps.
        let series: Vec<Series> = data
            .iter()
            .zip(&report.branches)
            .map(|((l, pts), b)| {
                let BranchKey { model: k, torque: t, direction: d } = b.key;
                let g = groups.iter().position(|x| x == &(k, t)).unwrap_or(0);
                let m = plan.models.iter().position(|x| x == &k).unwrap_or(0);
                let di = usize::from(d == Direction::Down);
                let dash = DASHES[(plan.directions.len() * (m + g / PALETTE.len()) + di) % DASHES.len()];
                Series { label: l, points: pts, color: PALETTE[g % PALETTE.len()], dash }
            })
            .collect();
        let title = format!("{title} vs mesh frequency ({})", model_names(plan));
        files.extend(
            line_chart(&dir.join(stem), &title, "mesh frequency [Hz]", ylab, &series, log)
                .map_err(CliError::runtime)?,
        );
    }
    Ok(files)
}

/// A plot of each chosen sensor's RMS against mesh frequency, every branch on it.
fn sensor_plots(
    dir: &Path,
    plan: &SweepPlan,
    report: &SweepReport,
    chosen: &[SweptSensor],
) -> Result<Vec<PathBuf>, CliError> {
    let mut files = vec![];
    for (idx, name, unit) in chosen {
        let data: Vec<(String, Vec<(f64, f64)>)> = report
            .branches
            .iter()
            .map(|b| {
                let pts = b.points.iter().zip(&b.sensor_rms[*idx]).map(|(p, v)| (p.mesh_hz, *v)).collect();
                (branch_label(plan, &b.key), pts)
            })
            .collect();
        let series: Vec<Series> = data.iter().enumerate().map(|(i, (l, pts))| Series::nth(l, pts, i)).collect();
        files.extend(
            line_chart(
                &dir.join(format!("sensor_{name}_rms")),
                &format!("Sensor {name} vs mesh frequency ({})", model_names(plan)),
                "mesh frequency [Hz]",
                &format!("RMS {name} [{unit}]"),
                &series,
                true,
            )
            .map_err(CliError::runtime)?,
        );
    }
    Ok(files)
}

#[derive(clap::Args, Debug)]
pub struct SpectrumArgs {
    #[command(flatten)]
    params: ParamsArg,
    /// Pinion torque, N·m (< 0: coast; ≠ 0).
    #[arg(long, allow_negative_numbers = true)]
    torque: f64,
    /// Mesh frequency, Hz (or give --speed / --speed-rpm).
    #[arg(long, allow_negative_numbers = true)]
    mesh_hz: Option<f64>,
    /// Pinion speed, rad/s.
    #[arg(long, allow_negative_numbers = true)]
    speed: Option<f64>,
    /// Pinion speed, rpm.
    #[arg(long, allow_negative_numbers = true)]
    speed_rpm: Option<f64>,
    /// mesh_force, dte, pinion_bearing, gear_bearing, or sensor:<name> (a virtual sensor of
    /// the params, README "Virtual sensors").
    #[arg(long, default_value = "mesh_force")]
    output: String,
    /// nltv, nlti or lti.
    #[arg(long)]
    model: Option<String>,
    /// Mesh cycles analysed (4–4096).
    #[arg(long, default_value_t = 64)]
    cycles: usize,
    /// Mesh cycles to settle first.
    #[arg(long, default_value_t = 300.0, allow_negative_numbers = true)]
    settle_cycles: f64,
    /// Output directory.
    #[arg(long, default_value = "spectrum_out")]
    out: PathBuf,
    /// One JSON document on stdout.
    #[arg(long)]
    json: bool,
}

/// The mesh frequency of exactly one of --mesh-hz, --speed, --speed-rpm, within the limits.
fn mesh_hz_of(lim: &OperatingLimits, mesh: Option<f64>, speed: Option<f64>, rpm: Option<f64>) -> Result<f64, CliError> {
    match (mesh, speed, rpm) {
        (Some(f), None, None) => lim.mesh_hz("--mesh-hz", f),
        (None, Some(s), None) => Ok(lim.mesh_hz_of(limits::positive("--speed", lim.speed("--speed", s)?)?)),
        (None, None, Some(r)) => Ok(lim.mesh_hz_of(lim.rpm("--speed-rpm", r)? * std::f64::consts::TAU / 60.0)),
        _ => Err(CliError::usage("give exactly one of --mesh-hz, --speed, --speed-rpm")),
    }
}

pub fn spectrum_cmd(a: SpectrumArgs) -> CliResult {
    let (map, p) = a.params.model()?;
    outputs_not_inputs(&a.params, &map, &a.out, &["spectrum.csv", "spectrum.json"])?;
    let lim = OperatingLimits::of(&map, &p)?;
    lim.torque("--torque", a.torque, true)?;
    let f = mesh_hz_of(&lim, a.mesh_hz, a.speed, a.speed_rpm)?;
    let specs = sensors_of(&a.params, &map)?;
    let output = choose(&a.output, &specs, "mesh_force, dte, pinion_bearing, gear_bearing")?;
    limits::count("--cycles", a.cycles, 4, limits::MAX_SPECTRUM_CYCLES, "mesh cycles one spectrum records")?;
    limits::non_negative("--settle-cycles", a.settle_cycles)?;
    limits::work(
        &format!("this spectrum ({} cycles at {f} Hz)", a.cycles),
        (a.settle_cycles.ceil() + a.cycles as f64) / f,
        "give fewer --cycles or --settle-cycles, or a higher mesh frequency",
    )?;
    let pair = GearPair::new(&p).map_err(CliError::usage)?;
    let sim = sim_config(&map, &a.model, a.torque)?;
    let s = match &output {
        Chosen::Model(o) => steady_spectrum(&pair, sim, f, *o, a.settle_cycles, a.cycles, 128)
            .map_err(|e| CliError::runtime(format!("solver: {e}")))?,
        Chosen::Sensor { index, .. } => {
            let rate = config::Reader::new(&map).positive("sample_rate_hz")?;
            sensor_spectrum(&pair, sim, f, &specs, *index, a.settle_cycles, a.cycles, rate)
                .map_err(CliError::runtime)?
        }
    };
    out_dir(&a.out)?;
    let mut csv = format!("frequency [Hz],mesh_order [-],amplitude [{}]\n", output.unit());
    for (fr, am) in s.frequency_hz.iter().zip(&s.amplitude) {
        let _ = writeln!(csv, "{fr},{},{am:e}", fr / f);
    }
    write(&a.out.join("spectrum.csv"), &csv)?;
    let orders: Vec<(f64, f64)> = (1..=8).map(|k| (k as f64, s.at_order(k as f64))).collect();
    let fmax = (8.5 * f).min(*s.frequency_hz.last().unwrap_or(&f));
    let pts: Vec<(f64, f64)> =
        s.frequency_hz.iter().zip(&s.amplitude).skip(1).filter(|(fr, _)| **fr <= fmax).map(|(a, b)| (*a, *b)).collect();
    let ord: Vec<(f64, f64)> = pts.iter().map(|(fr, am)| (fr / f, *am)).collect();
    let unit = output.unit();
    let oname = output.name();
    let title = format!("{oname} spectrum at {} Hz mesh, {} N·m", limits::g(f), a.torque);
    let mut files = vec![a.out.join("spectrum.csv")];
    let series = [Series::nth(&oname, &pts, 0)];
    files.extend(
        line_chart(
            &a.out.join("spectrum_frequency"),
            &title,
            "frequency [Hz]",
            &format!("amplitude [{unit}]"),
            &series,
            true,
        )
        .map_err(CliError::runtime)?,
    );
    let series = [Series::nth(&oname, &ord, 0)];
    files.extend(
        line_chart(
            &a.out.join("spectrum_order"),
            &title,
            "mesh order [-]",
            &format!("amplitude [{unit}]"),
            &series,
            true,
        )
        .map_err(CliError::runtime)?,
    );
    let doc = serde_json::json!({
        "mesh_hz": f, "torque_nm": a.torque, "output": oname, "unit": unit,
        "mean": s.amplitude.first(), "orders": orders.iter().map(|(k, v)| serde_json::json!({"order": k, "amplitude": v})).collect::<Vec<_>>(),
    });
    write(&a.out.join("spectrum.json"), &doc.to_string())?;
    if a.json {
        println!("{doc}");
    } else {
        for (k, v) in &orders {
            eprintln!("order {k}: {v:.4e} {unit}");
        }
        for f in files {
            eprintln!("wrote {}", f.display());
        }
    }
    Ok(())
}

#[derive(clap::Args, Debug)]
pub struct WaterfallArgs {
    #[command(flatten)]
    params: ParamsArg,
    /// Pinion torque, N·m (< 0: coast; ≠ 0).
    #[arg(long, allow_negative_numbers = true)]
    torque: f64,
    /// Lowest pinion speed, rpm.
    #[arg(long, allow_negative_numbers = true)]
    from_rpm: f64,
    /// Highest pinion speed, rpm (> --from-rpm, within limits.max_speed).
    #[arg(long, allow_negative_numbers = true)]
    to_rpm: f64,
    /// Number of speeds (2–1000).
    #[arg(long, default_value_t = 60)]
    steps: usize,
    /// mesh_force, dte, pinion_bearing, gear_bearing, or sensor:<name> (a virtual sensor of
    /// the params: an accelerometer run-up waterfall, README "Virtual sensors").
    #[arg(long, default_value = "pinion_bearing")]
    output: String,
    /// nltv, nlti or lti.
    #[arg(long)]
    model: Option<String>,
    /// Highest mesh order drawn (1–32: the spectra hold 64 samples per mesh cycle).
    #[arg(long, default_value_t = 4.0, allow_negative_numbers = true)]
    max_order: f64,
    /// Output directory.
    #[arg(long, default_value = "waterfall_out")]
    out: PathBuf,
    /// One JSON document on stdout.
    #[arg(long)]
    json: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// Samples per mesh cycle of each waterfall spectrum (orders up to half of it).
const WATERFALL_PER_CYCLE: usize = 64;
/// Mesh cycles settled before each waterfall spectrum.
const WATERFALL_SETTLE: f64 = 200.0;
/// Bins per mesh order: 8 mesh cycles analysed per bin width.
const WATERFALL_PER_ORDER: usize = 8;

pub fn waterfall_cmd(a: WaterfallArgs) -> CliResult {
    let (map, p) = a.params.model()?;
    outputs_not_inputs(&a.params, &map, &a.out, &["waterfall.csv", "waterfall.json"])?;
    let lim = OperatingLimits::of(&map, &p)?;
    lim.torque("--torque", a.torque, true)?;
    let (from, to) = (lim.rpm("--from-rpm", a.from_rpm)?, lim.rpm("--to-rpm", a.to_rpm)?);
    if from >= to {
        return Err(CliError::usage(format!("--from-rpm {from} must be below --to-rpm {to}")));
    }
    limits::count("--steps", a.steps, 2, limits::MAX_WATERFALL_STEPS, "speeds of one waterfall")?;
    let nyquist = (WATERFALL_PER_CYCLE / 2) as f64;
    if !(a.max_order.is_finite() && a.max_order >= 1.0 && a.max_order <= nyquist) {
        return Err(CliError::usage(format!(
            "--max-order must be in 1–{nyquist} (the spectra hold {WATERFALL_PER_CYCLE} samples per mesh cycle), got {}",
            limits::g(a.max_order)
        )));
    }
    let specs = sensors_of(&a.params, &map)?;
    let output = choose(&a.output, &specs, "mesh_force, dte, pinion_bearing, gear_bearing")?;
    let rate = config::Reader::new(&map).positive("sample_rate_hz")?;
    let rpms: Vec<f64> = (0..a.steps).map(|i| from + (to - from) * i as f64 / (a.steps - 1) as f64).collect();
    let cycles = (WATERFALL_PER_ORDER * 8) as f64 + WATERFALL_SETTLE;
    limits::work(
        &format!("this waterfall ({} speeds)", a.steps),
        rpms.iter().map(|r| cycles / lim.mesh_hz_of(r * std::f64::consts::TAU / 60.0)).sum(),
        "raise --from-rpm or give fewer --steps",
    )?;
    let pair = GearPair::new(&p).map_err(CliError::usage)?;
    let z1 = p.blank.pinion_teeth as f64;
    let sim = sim_config(&map, &a.model, a.torque)?;
    let mp = progress(a.quiet || a.json);
    let b = bar(&mp, rpms.len(), format!("{} N·m waterfall", a.torque));
    let per_order = WATERFALL_PER_ORDER;
    let spectra: Vec<Result<Vec<f64>, CliError>> = rpms
        .par_iter()
        .map(|rpm| {
            let f = z1 * rpm / 60.0;
            let s = match &output {
                Chosen::Model(o) => {
                    steady_spectrum(&pair, sim, f, *o, WATERFALL_SETTLE, per_order * 8, WATERFALL_PER_CYCLE)
                        .map_err(|e| CliError::runtime(format!("solver at {rpm} rpm: {e}")))?
                }
                Chosen::Sensor { index, .. } => {
                    sensor_spectrum(&pair, sim, f, &specs, *index, WATERFALL_SETTLE, per_order * 8, rate)
                        .map_err(|e| CliError::runtime(format!("at {rpm} rpm: {e}")))?
                }
            };
            b.inc(1);
            let n = (a.max_order * per_order as f64 * 8.0 / 8.0).round() as usize;
            Ok((0..=n).map(|k| s.at_order(k as f64 / per_order as f64)).collect())
        })
        .collect();
    b.finish();
    let spectra: Vec<Vec<f64>> = spectra.into_iter().collect::<Result<_, _>>()?;
    out_dir(&a.out)?;
    let orders: Vec<f64> = (0..spectra[0].len()).map(|k| k as f64 / per_order as f64).collect();
    let mut csv =
        format!("speed [rpm],mesh_frequency [Hz],mesh_order [-],frequency [Hz],amplitude [{}]\n", output.unit());
    for (rpm, sp) in rpms.iter().zip(&spectra) {
        let f = z1 * rpm / 60.0;
        for (o, v) in orders.iter().zip(sp) {
            let _ = writeln!(csv, "{rpm},{f},{o},{},{v:e}", o * f);
        }
    }
    write(&a.out.join("waterfall.csv"), &csv)?;
    let db: Vec<Vec<f64>> =
        spectra.iter().map(|sp| sp.iter().map(|v| 20.0 * v.max(1e-300).log10()).collect()).collect();
    // Skip order 0 (the mean) in the map: it would set the colour scale.
    let z: Vec<Vec<f64>> = db.iter().map(|c| c[1..].to_vec()).collect();
    let title = format!("{} waterfall, {} N·m", output.name(), a.torque);
    let zl = format!("dB re 1 {}", output.unit());
    let files = color_map(
        &a.out.join("waterfall_order"),
        &title,
        "pinion speed [rpm]",
        "mesh order [-]",
        &rpms,
        &orders[1..],
        &z,
        &zl,
    )
    .map_err(CliError::runtime)?;
    let doc = serde_json::json!({
        "torque_nm": a.torque, "output": output.name(), "unit": output.unit(), "speeds_rpm": rpms, "orders": orders,
        "amplitude": spectra,
    });
    write(&a.out.join("waterfall.json"), &doc.to_string())?;
    if a.json {
        println!("{doc}");
    } else {
        for f in files.iter().chain([a.out.join("waterfall.csv"), a.out.join("waterfall.json")].iter()) {
            eprintln!("wrote {}", f.display());
        }
    }
    Ok(())
}
