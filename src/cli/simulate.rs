//! `hypoid_dynamics simulate`: a time simulation at a fixed operating point (or a speed
//! ramp), written as CSV with a header naming quantity and unit, or as an MCAP recording
//! of what the node would publish.

use std::io::Write;
use std::path::PathBuf;

use super::limits::{self, OperatingLimits};
use super::{CliError, CliResult, ParamsArg};
use hypoid_config as config;
use hypoid_model::dynamics::GearPair;
use hypoid_model::simulator::{Sample, SimConfig, Simulator};

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    params: ParamsArg,
    /// Pinion torque, N·m (< 0: coast, the coast flank carries the load).
    #[arg(long, allow_negative_numbers = true)]
    torque: f64,
    /// Pinion speed, rad/s.
    #[arg(long, conflicts_with = "speed_rpm", required_unless_present = "speed_rpm", allow_negative_numbers = true)]
    speed: Option<f64>,
    /// Pinion speed, rpm (instead of --speed).
    #[arg(long, allow_negative_numbers = true)]
    speed_rpm: Option<f64>,
    /// Simulated time, s.
    #[arg(long, allow_negative_numbers = true)]
    duration: f64,
    /// Ramp the pinion speed linearly to this value (rad/s) over the duration (at most
    /// `limits.max_acceleration`).
    #[arg(long, conflicts_with = "ramp_to_rpm", allow_negative_numbers = true)]
    ramp_to: Option<f64>,
    /// Ramp the pinion speed linearly to this value (rpm) over the duration.
    #[arg(long, allow_negative_numbers = true)]
    ramp_to_rpm: Option<f64>,
    /// Output sample rate, Hz (default: the `sample_rate_hz` parameter).
    #[arg(long, allow_negative_numbers = true)]
    sample_rate: Option<f64>,
    /// Model: nltv, nlti or lti (default: the `model` parameter).
    #[arg(long)]
    model: Option<String>,
    /// Add a virtual sensor of the params as a CSV column `sensor_<name> [unit]`
    /// (`sensor:<name>`, repeatable; README "Virtual sensors"). Its value in a row belongs
    /// to that row's time: the sensors' fixed delay is removed.
    #[arg(long = "output", value_name = "sensor:NAME")]
    outputs: Vec<String>,
    /// Output file: .csv (the sampled outputs), or .mcap (what the node would publish,
    /// at its rates, as a ROS 2 recording); CSV on stdout when absent.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// CSV columns: name and unit, written `name [unit]` (RFC 4180: no field needs quoting).
/// `contact` is the code of MeshForce.contact: 0 drive flank, 1 separated, 2 back side.
pub const COLUMNS: [(&str, &str); 14] = [
    ("time", "s"),
    ("mesh_force", "N"),
    ("static_force", "N"),
    ("stiffness", "N/m"),
    ("dynamic_te", "m"),
    ("loaded_static_te", "m"),
    ("pinion_bearing_force_x", "N"),
    ("pinion_bearing_force_y", "N"),
    ("pinion_bearing_force_z", "N"),
    ("gear_bearing_force_x", "N"),
    ("gear_bearing_force_y", "N"),
    ("gear_bearing_force_z", "N"),
    ("contact", "-"),
    ("mesh_phase", "rad"),
];

/// The node's outputs at its rates for this operating point, as an MCAP recording with
/// model time 0 at stamp 0 (reproducible byte for byte).
fn to_mcap(
    a: &Args,
    map: &hypoid_config::ParamMap,
    kind: hypoid_model::dynamics::ModelKind,
    speed: f64,
    ramp: Option<f64>,
    accel: Option<f64>,
    sample_rate: f64,
) -> CliResult {
    use hypoid_config::ParamValue;
    use hypoid_node::engine::Input;
    use hypoid_node::resim::{run, Timed};
    // The run's parameters as the recording will carry them (resim reads them back).
    let mut m = map.clone();
    let model = match kind {
        hypoid_model::dynamics::ModelKind::Nltv => "nltv",
        hypoid_model::dynamics::ModelKind::Nlti => "nlti",
        hypoid_model::dynamics::ModelKind::Lti => "lti",
    };
    m.insert("model".into(), ParamValue::String(model.into()));
    m.insert("initial_speed".into(), ParamValue::Double(speed));
    m.insert("initial_torque".into(), ParamValue::Double(a.torque));
    m.insert("sample_rate_hz".into(), ParamValue::Double(sample_rate));
    if let Some(acc) = accel {
        m.insert("limits.max_acceleration".into(), ParamValue::Double(acc));
    }
    let p = hypoid_node::node_params::NodeParams::from_map(&m)?;
    let mut cmds = vec![Timed { t: 0.0, input: Input::Torque(a.torque) }, Timed { t: 0.0, input: Input::Speed(speed) }];
    if let Some(r) = ramp {
        // A ramp is recorded as the commands that make it, as a node would receive
        // them: at each tick the speed the ramp reaches at the next tick (followed at
        // `limits.max_acceleration`, the ramp's own rate, so the speed is linear).
        let period = 1.0 / p.publish_rate_hz;
        let ticks = hypoid_node::resim::tick_count(a.duration, period);
        for k in 0..ticks {
            let t = k as f64 * period;
            let s = speed + (r - speed) * ((k + 1) as f64 * period / a.duration).min(1.0);
            cmds.push(Timed { t, input: Input::Speed(s) });
        }
    }
    let out = a.out.as_ref().ok_or_else(|| CliError::usage("--out missing"))?;
    let r = run(&p, &m, "/hypoid_dynamics", 0, a.duration, &cmds, out).map_err(CliError::runtime)?;
    eprintln!("simulated {:.4} s: {} messages in {}", r.simulated_s, r.messages, out.display());
    Ok(())
}

/// Output formats of `--out`.
const OUT_TYPES: [(&str, &str); 2] = [("csv", "the sampled outputs as CSV"), ("mcap", "a ROS 2 recording")];

/// A progress bar in model milliseconds on a terminal (hidden otherwise).
fn progress_bar(duration: f64) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new((duration * 1000.0) as u64);
    if let Ok(s) =
        indicatif::ProgressStyle::with_template("simulate [{bar:40}] {pos}/{len} ms of model time (eta {eta})")
    {
        b.set_style(s.progress_chars("=> "));
    }
    b
}

/// The operating point of a run, checked against the limits.
struct OperatingPoint {
    /// Pinion speed at the start, rad/s.
    speed: f64,
    sample_rate: f64,
    /// The speed ramped to, rad/s, and the acceleration that takes, rad/s².
    ramp: Option<f64>,
    accel: Option<f64>,
}

fn operating_point(a: &Args, map: &config::ParamMap, lim: &OperatingLimits) -> Result<OperatingPoint, CliError> {
    lim.torque("--torque", a.torque, false)?;
    let speed = match (a.speed, a.speed_rpm) {
        (Some(s), _) => lim.speed("--speed", s)?,
        (None, Some(r)) => {
            lim.speed("--speed-rpm", limits::finite("--speed-rpm", r)? * std::f64::consts::TAU / 60.0)?
        }
        (None, None) => return Err(CliError::usage("give --speed or --speed-rpm")),
    };
    limits::positive("--duration", a.duration)?;
    limits::work("--duration", a.duration, "give a shorter --duration")?;
    let sample_rate = match a.sample_rate {
        Some(f) => limits::sample_rate("--sample-rate", f)?,
        None => limits::sample_rate("sample_rate_hz", config::Reader::new(map).positive("sample_rate_hz")?)?,
    };
    let samples = (a.duration * sample_rate).floor() + 1.0;
    if samples > limits::MAX_OUTPUT_SAMPLES {
        return Err(CliError::usage(format!(
            "--duration {} s at {sample_rate} Hz is {samples:.4e} samples, above the limit of {:e} samples per run: \
             shorten --duration or lower --sample-rate",
            a.duration,
            limits::MAX_OUTPUT_SAMPLES
        )));
    }
    let ramp = match (a.ramp_to, a.ramp_to_rpm) {
        (Some(r), _) => Some(lim.speed("--ramp-to", r)?),
        (None, Some(r)) => {
            Some(lim.speed("--ramp-to-rpm", limits::finite("--ramp-to-rpm", r)? * std::f64::consts::TAU / 60.0)?)
        }
        (None, None) => None,
    };
    let accel = match ramp {
        Some(r) => Some(lim.acceleration(
            &format!("a ramp from {speed} to {r} rad/s over --duration {} s", a.duration),
            ((r - speed) / a.duration).abs(),
        )?),
        None => None,
    }
    .map(|acc| acc.max(1e-9));
    Ok(OperatingPoint { speed, sample_rate, ramp, accel })
}

/// A sensor column: its index in the params' sensors, name and unit.
type SensorColumn = (usize, String, &'static str);

/// The sensor columns `--output sensor:<name>` adds (a model output is refused: the CSV
/// holds them all).
fn sensor_columns(outputs: &[String], specs: &[hypoid_sensors::SensorSpec]) -> Result<Vec<SensorColumn>, CliError> {
    let mut chosen = vec![];
    for o in outputs {
        match super::nvh::choose(o, specs, "sensor:<name>")? {
            super::nvh::Chosen::Sensor { index, name, unit } => chosen.push((index, name, unit)),
            super::nvh::Chosen::Model(m) => {
                return Err(CliError::usage(format!(
                    "--output {}: the CSV holds every model output already; --output adds sensor:<name>",
                    m.name()
                )))
            }
        }
    }
    Ok(chosen)
}

pub fn run(a: Args) -> CliResult {
    let (map, p) = a.params.model()?;
    let lim = OperatingLimits::of(&map, &p)?;
    let kind = match &a.model {
        Some(m) => config::parse_model_kind("--model", m)?,
        None => config::model_kind(&map)?,
    };
    if let Some(out) = &a.out {
        limits::out_extension("--out", out, &OUT_TYPES)?;
        limits::not_an_input("--out", out, &a.params.inputs(&map))?;
    }
    let op = operating_point(&a, &map, &lim)?;
    let specs = super::nvh::sensors_of(&a.params, &map)?;
    let chosen = sensor_columns(&a.outputs, &specs)?;
    if a.out.as_ref().is_some_and(|o| o.extension().is_some_and(|e| e.eq_ignore_ascii_case("mcap"))) {
        if !chosen.is_empty() {
            return Err(CliError::usage(
                "--output sensor:<name> adds CSV columns; sensor topics in recordings come with the node's sensor \
                 publishing",
            ));
        }
        return to_mcap(&a, &map, kind, op.speed, op.ramp, op.accel, op.sample_rate);
    }
    let bank = if chosen.is_empty() {
        None
    } else {
        Some(
            hypoid_sensors::SensorBank::new(&specs, op.sample_rate, p.blank.pinion_teeth)
                .map_err(|e| CliError::usage(e.to_string()))?,
        )
    };
    let control = config::step_control(&map)?;
    let pair = GearPair::new(&p).map_err(CliError::usage)?;
    let cfg = SimConfig { kind, torque: a.torque, speed: op.speed, sample_rate: op.sample_rate, control };
    let mut sim = Simulator::new(pair, cfg).map_err(CliError::usage)?;
    if let (Some(r), Some(acc)) = (op.ramp, op.accel) {
        sim.command_speed(r, acc).map_err(CliError::usage)?;
    }
    let out: Box<dyn Write> = match &a.out {
        Some(path) => Box::new(std::io::BufWriter::new(
            std::fs::File::create(path).map_err(|e| CliError::runtime(format!("{}: {e}", path.display())))?,
        )),
        None => Box::new(std::io::BufWriter::new(std::io::stdout())),
    };
    write_csv(&a, &mut sim, Rows::new(out, bank, &chosen), op.sample_rate)?;
    let st = sim.stats();
    eprintln!(
        "simulated {:.4} s: {} steps ({} rejected), {} contact switches",
        a.duration, st.accepted, st.rejected, st.events
    );
    Ok(())
}

/// Simulate the duration (and, with sensors, their delay beyond it) into the CSV.
fn write_csv(a: &Args, sim: &mut Simulator, mut rows: Rows, sample_rate: f64) -> CliResult {
    let mut header: Vec<String> = COLUMNS.iter().map(|(n, u)| format!("{n} [{u}]")).collect();
    header.extend(rows.chosen.iter().map(|(_, n, u)| format!("sensor_{n} [{u}]")));
    rows.err = writeln!(rows.out, "{}", header.join(",")).err();
    let bar = progress_bar(a.duration);
    let end = a.duration;
    // With sensors, `delay` samples past the end give the last rows their values.
    let t_end = a.duration + rows.delay as f64 / sample_rate;
    let solved = sim.advance(t_end, |s| {
        if rows.err.is_some() {
            return;
        }
        if s.t > end + 0.5 / sample_rate {
            rows.past_end(s);
            return;
        }
        rows.row(s);
        if rows.rows.is_multiple_of(4096) {
            bar.set_position((s.t * 1000.0) as u64);
        }
    });
    bar.finish_and_clear();
    if let Err(e) = solved {
        let _ = rows.out.flush();
        let partial = match &a.out {
            Some(path) => format!("; {} holds the {} rows up to t = {} s", path.display(), rows.rows, rows.last_t),
            None => String::new(),
        };
        return Err(CliError::runtime(format!("solver: {e}{partial}")));
    }
    if let Some(e) = rows.err {
        return Err(CliError::runtime(format!("writing output: {e}")));
    }
    rows.out.flush().map_err(CliError::runtime)
}

/// The CSV rows as the samples come: with sensors, each row waits `delay` samples for
/// its sensors' values (the bank's fixed delay removed).
struct Rows<'a> {
    out: Box<dyn Write>,
    bank: Option<hypoid_sensors::SensorBank>,
    chosen: &'a [SensorColumn],
    delay: usize,
    pending: std::collections::VecDeque<String>,
    sensor_out: Vec<f64>,
    /// Samples the bank has taken within the duration.
    stepped: usize,
    /// The first write error (nothing more is written after it).
    err: Option<std::io::Error>,
    /// Rows within the duration and the time of the last.
    rows: u64,
    last_t: f64,
}

impl<'a> Rows<'a> {
    fn new(out: Box<dyn Write>, bank: Option<hypoid_sensors::SensorBank>, chosen: &'a [SensorColumn]) -> Self {
        let delay = bank.as_ref().map(|b| b.delay_samples()).unwrap_or(0);
        let sensor_out = vec![0.0; bank.as_ref().map(|b| b.len()).unwrap_or(0)];
        Rows {
            out,
            bank,
            chosen,
            delay,
            pending: Default::default(),
            sensor_out,
            stepped: 0,
            err: None,
            rows: 0,
            last_t: 0.0,
        }
    }

    /// A sample within the duration: its row, written now or queued for its sensors.
    fn row(&mut self, s: &Sample) {
        self.rows += 1;
        self.last_t = s.t;
        let row = format!(
            "{:.9},{:.6},{:.6},{:.6e},{:.6e},{:.6e},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{},{:.6}",
            s.t,
            s.mesh_force,
            s.static_force,
            s.stiffness,
            s.dte,
            s.lte,
            s.pinion_bearing[0],
            s.pinion_bearing[1],
            s.pinion_bearing[2],
            s.gear_bearing[0],
            s.gear_bearing[1],
            s.gear_bearing[2],
            s.contact as u8,
            s.mesh_phase
        );
        match self.bank.as_mut() {
            None => self.err = writeln!(self.out, "{row}").err(),
            Some(b) => {
                b.step(&s.bearing_forces(), s.mesh_phase, &mut self.sensor_out);
                self.pending.push_back(row);
                self.stepped += 1;
                if self.stepped > self.delay {
                    self.release();
                }
            }
        }
    }

    /// A sample past the end: only the sensors' delay line.
    fn past_end(&mut self, s: &Sample) {
        if let Some(b) = self.bank.as_mut() {
            b.step(&s.bearing_forces(), s.mesh_phase, &mut self.sensor_out);
            self.release();
        }
    }

    /// The oldest queued row with the sensors' present values.
    fn release(&mut self) {
        if let Some(row) = self.pending.pop_front() {
            let vals: Vec<String> =
                self.chosen.iter().map(|(i, _, _)| format!("{:.6e}", self.sensor_out[*i])).collect();
            self.err = writeln!(self.out, "{row},{}", vals.join(",")).err();
        }
    }
}
