//! `hypoid_dynamics bench`: simulated seconds per wall second, repeated runs.

use super::limits;
use super::{CliError, CliResult, ParamsArg};
use hypoid_analysis::bench::{run_case, time_sweep, CASES, SWEEP};
use hypoid_analysis::sweep::SweepError;
use hypoid_config as config;
use hypoid_model::dynamics::{GearPair, ModelKind};
use hypoid_model::integrator::StepControl;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    params: ParamsArg,
    /// Simulated seconds per timed run.
    #[arg(long, default_value_t = 2.0, allow_negative_numbers = true)]
    seconds: f64,
    /// Timed runs per case.
    #[arg(long, default_value_t = 5)]
    repeat: usize,
    /// Output sample rate, Hz.
    #[arg(long, default_value_t = 25600.0, allow_negative_numbers = true)]
    sample_rate: f64,
    /// Also time a stepped sweep: 100–2000 Hz in 5 Hz steps, up and down, 113 N·m (the
    /// two branches in parallel, as `sweep` runs them), per model (NLTV and NLTI), and the
    /// same band by harmonic balance (NLTI and NLTV, every branch with stability, one thread).
    #[arg(long)]
    sweep: bool,
    /// One JSON document on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> CliResult {
    let (map, p) = a.params.model()?;
    let control = config::step_control(&map)?;
    limits::positive("--seconds", a.seconds)?;
    limits::count("--repeat", a.repeat, 1, limits::MAX_BENCH_REPEAT, "timed runs per case")?;
    limits::sample_rate("--sample-rate", a.sample_rate)?;
    let samples = a.seconds * a.sample_rate;
    if samples > limits::MAX_OUTPUT_SAMPLES {
        return Err(CliError::usage(format!(
            "--seconds {} at --sample-rate {} Hz is {samples:.4e} samples per run, above the limit of {:e}",
            a.seconds,
            a.sample_rate,
            limits::MAX_OUTPUT_SAMPLES
        )));
    }
    // Two models, two branches each.
    let sweep_s = if a.sweep { 4.0 * SWEEP.branch_model_seconds() } else { 0.0 };
    limits::work(
        "this bench",
        a.repeat as f64 * (CASES.len() as f64 * a.seconds + sweep_s),
        "give fewer --seconds or --repeat",
    )?;
    let pair = GearPair::new(&p).map_err(CliError::usage)?;
    let doc = time_cases(&a, &pair, control)?;
    let (sweeps, hbm) =
        if a.sweep { (time_sweeps(&a, &pair, control)?, time_hbm(&a, &pair)?) } else { (vec![], vec![]) };
    if a.json {
        println!(
            "{}",
            serde_json::json!({ "sample_rate_hz": a.sample_rate, "cases": doc, "sweeps": sweeps, "hbm": hbm })
        );
    }
    Ok(())
}

/// The timed cases, each `--repeat` times; a line of each on stdout without --json.
fn time_cases(a: &Args, pair: &GearPair, control: StepControl) -> Result<Vec<serde_json::Value>, CliError> {
    let mut doc = vec![];
    for case in &CASES {
        let mut runs = vec![];
        for _ in 0..a.repeat {
            runs.push(
                run_case(pair, case, control, a.sample_rate, a.seconds)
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
    Ok(doc)
}

/// The timed stepped sweep of each nonlinear model.
fn time_sweeps(a: &Args, pair: &GearPair, control: StepControl) -> Result<Vec<serde_json::Value>, CliError> {
    let mut sweeps = vec![];
    for kind in [ModelKind::Nltv, ModelKind::Nlti] {
        let mut w: Vec<f64> = (0..a.repeat)
            .map(|_| {
                time_sweep(pair, &SWEEP, kind, control).map_err(|e| match e {
                    SweepError::Solver { source, .. } => CliError::runtime(format!("solver: {source}")),
                    e => CliError::runtime(e),
                })
            })
            .collect::<Result<_, _>>()?;
        w.sort_by(f64::total_cmp);
        if !a.json {
            println!(
                "sweep_{}_113Nm_100-2000Hz_5Hz_up+down  median {:.2} s wall (min {:.2} s, max {:.2} s, {} runs)",
                kind.name(),
                w[w.len() / 2],
                w[0],
                w[w.len() - 1],
                a.repeat
            );
        }
        sweeps.push(serde_json::json!({"model": kind.name(), "wall_s": w}));
    }
    Ok(sweeps)
}

/// The same band and torque by harmonic balance, both nonlinear models: both branches
/// and the unstable one between them, with Floquet stability at every point, on one
/// thread.
fn time_hbm(a: &Args, pair: &GearPair) -> Result<Vec<serde_json::Value>, CliError> {
    use hypoid_hbm::gear::{CurveSettings, GearHbm};
    let mut hbm = vec![];
    for kind in [ModelKind::Nlti, ModelKind::Nltv] {
        let g = GearHbm::new(pair, kind, SWEEP.torque).map_err(CliError::runtime)?;
        let s = CurveSettings { from_hz: SWEEP.from_hz, to_hz: SWEEP.to_hz, ..Default::default() };
        let mut w = vec![];
        let mut cpu = vec![];
        let mut last = None;
        for _ in 0..a.repeat {
            let (start, c0) = (std::time::Instant::now(), thread_cpu_seconds());
            let c = g.curve(&s).map_err(|e| CliError::runtime(format!("harmonic balance: {e}")))?;
            w.push(start.elapsed().as_secs_f64());
            cpu.push(thread_cpu_seconds() - c0);
            last = Some(c);
        }
        w.sort_by(f64::total_cmp);
        cpu.sort_by(f64::total_cmp);
        let (n, unstable, folds) = last.map_or((0, 0, vec![]), |c| {
            let u = c.points.iter().filter(|p| !p.stable).count();
            (c.points.len(), u, c.folds.iter().map(|f| f.response.mesh_hz).collect::<Vec<_>>())
        });
        if !a.json {
            println!(
                "hbm_{}_113Nm_100-2000Hz_H{}_stability  median {:.2} s wall (min {:.2} s, max {:.2} s, {} runs), median {:.2} s CPU of its one thread (min {:.2}, max {:.2}); {n} points, {unstable} unstable, folds at {:.1?} Hz",
                kind.name(),
                s.harmonics,
                w[w.len() / 2],
                w[0],
                w[w.len() - 1],
                a.repeat,
                cpu[cpu.len() / 2],
                cpu[0],
                cpu[cpu.len() - 1],
                folds
            );
        }
        hbm.push(serde_json::json!({"model": kind.name(), "torque_nm": SWEEP.torque, "harmonics": s.harmonics,
            "wall_s": w, "cpu_s": cpu, "points": n, "unstable_points": unstable, "folds_hz": folds}));
    }
    Ok(hbm)
}

/// CPU time of the calling thread, s (wall time on a shared machine also counts the
/// other jobs' share of the core).
fn thread_cpu_seconds() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}
