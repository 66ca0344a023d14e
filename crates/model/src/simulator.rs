//! The model as its clients use it: state in, commands, a time span, sampled outputs out.
//!
//! A [`Simulator`] owns the integrator state and the operating point (pinion speed and
//! torque). `advance(t_end, on_sample)` integrates to `t_end` and calls `on_sample` for
//! every point of a fixed sample grid t_k = t_start + k/fs passed on the way, read from
//! the solver's dense output: no sample is lost or repeated between calls, whatever the
//! step sizes. Speed commands ramp at a bounded acceleration with the mesh phase
//! integrating speed; torque commands update W0, km and eL at once. Nothing here
//! allocates after construction.

use nalgebra::Vector3;

use super::backlash::Contact;
use super::dynamics::{GearPair, GearPairOde, ModelKind, PhaseSegment, State};
use super::integrator::{Integrator, SolverError, Stats, StepControl};
use super::lte::Lte;

/// One output sample (SI).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Sample {
    /// Simulation time, s.
    pub t: f64,
    /// Dynamic mesh force along the line of action, N.
    pub mesh_force: f64,
    /// Static load of the loaded flank at this instant, N, signed along the drive line of
    /// action: T1/Λ1 in drive, −T1/Λc1 (< 0) in coast driving.
    pub static_force: f64,
    /// Instantaneous km of the drive flank, N/m.
    pub stiffness: f64,
    /// Dynamic transmission error, m: δd from the drive flank's mean unloaded contact; in
    /// coast driving the coast flank's approach δc/κ (drive sign, same origin).
    pub dte: f64,
    /// Loaded static transmission error of the loaded flank (its value of `dte` at rest), m.
    pub lte: f64,
    /// Pinion support force in S1 (x, y, z), N.
    pub pinion_bearing: [f64; 3],
    /// Gear support force in S2 (x, y, z), N.
    pub gear_bearing: [f64; 3],
    /// Contact state.
    pub contact: Contact,
    /// Mesh phase, rad (2π per mesh cycle, unwrapped).
    pub mesh_phase: f64,
    /// Pinion speed, rad/s.
    pub speed: f64,
    /// Pinion torque, N·m.
    pub torque: f64,
}

impl Sample {
    /// The six bearing force components, N: pinion x, y, z (S1) then gear x, y, z (S2),
    /// the inputs of the virtual sensors (`hypoid_sensors::SensorBank::step`).
    pub fn bearing_forces(&self) -> [f64; 6] {
        let (p, g) = (self.pinion_bearing, self.gear_bearing);
        [p[0], p[1], p[2], g[0], g[1], g[2]]
    }
}

/// A command the model cannot take.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CommandError {
    /// A value that is NaN or infinite.
    #[error("{what} must be finite, got {value}")]
    NotFinite {
        /// Which command or setting.
        what: &'static str,
        /// The value given (SI).
        value: f64,
    },
    /// A finite value outside its range.
    #[error("{what} {value} is out of range ({range})")]
    OutOfRange {
        /// Which command or setting.
        what: &'static str,
        /// The value given (SI).
        value: f64,
        /// The accepted range, with its unit.
        range: &'static str,
    },
}

/// Limits beyond which the state is taken as diverged (a solver or model failure, not
/// a vibration): 10 mm of translation or mesh approach, 1 rad of shaft twist.
const MAX_DISPLACEMENT: f64 = 1e-2;
const MAX_TWIST: f64 = 1.0;

/// Construction settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Which physics.
    pub kind: ModelKind,
    /// Initial pinion torque, N·m (> 0: drive).
    pub torque: f64,
    /// Initial pinion speed, rad/s.
    pub speed: f64,
    /// Output sample rate, Hz.
    pub sample_rate: f64,
    /// Integrator step control.
    pub control: StepControl,
}

/// The running model.
#[derive(Debug, Clone)]
pub struct Simulator {
    pair: GearPair,
    ode: GearPairOde,
    integ: Integrator<18, Contact>,
    sample_dt: f64,
    sample_t0: f64,
    next_sample: u64,
    target_speed: f64,
    max_accel: f64,
    lte_override: Option<Lte>,
    km_override: Option<f64>,
    contact_time: [f64; 3],
}

fn check_torque(torque: f64) -> Result<(), CommandError> {
    if !torque.is_finite() {
        return Err(CommandError::NotFinite { what: "torque", value: torque });
    }
    Ok(())
}

fn check_speed(speed: f64) -> Result<(), CommandError> {
    if !speed.is_finite() {
        return Err(CommandError::NotFinite { what: "speed", value: speed });
    }
    Ok(())
}

impl Simulator {
    /// Starts at t = 0 in static equilibrium at the given torque and speed.
    pub fn new(pair: GearPair, cfg: SimConfig) -> Result<Simulator, CommandError> {
        check_torque(cfg.torque)?;
        check_speed(cfg.speed)?;
        if !(cfg.sample_rate > 0.0 && cfg.sample_rate.is_finite()) {
            return Err(CommandError::OutOfRange { what: "sample rate", value: cfg.sample_rate, range: "> 0 Hz" });
        }
        let mesh = pair.mesh.at_torque(cfg.torque);
        let ode = pair.ode(cfg.kind, mesh, PhaseSegment::constant(0.0, 0.0, cfg.speed));
        let y = ode.equilibrium(0.0);
        let integ = Integrator::new(0.0, y, initial_mode(&ode, 0.0, &y), cfg.control);
        Ok(Simulator {
            pair,
            ode,
            integ,
            sample_dt: 1.0 / cfg.sample_rate,
            sample_t0: 0.0,
            next_sample: 0,
            target_speed: cfg.speed,
            max_accel: f64::INFINITY,
            lte_override: None,
            km_override: None,
            contact_time: [0.0; 3],
        })
    }

    /// The right-hand side at the current operating point.
    pub fn ode(&self) -> &GearPairOde {
        &self.ode
    }
    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.integ.t
    }
    /// The state at `time()` (SI: m, rad and their rates).
    pub fn state(&self) -> &State {
        &self.integ.y
    }
    /// The contact state at `time()`.
    pub fn contact(&self) -> Contact {
        self.integ.mode
    }
    /// Integration counters since the start.
    pub fn stats(&self) -> Stats {
        self.integ.stats
    }
    /// Nominal pinion speed at `time()`, rad/s.
    pub fn speed(&self) -> f64 {
        self.ode.phase.speed(self.integ.t)
    }
    /// Pinion (driver) torque T1, N·m.
    pub fn torque(&self) -> f64 {
        self.ode.t1
    }
    /// The speed the pinion is ramping to (the last speed command), rad/s.
    pub fn target_speed(&self) -> f64 {
        self.target_speed
    }
    /// The acceleration of the ramp under way (0 at constant speed), rad/s².
    pub fn ramp_acceleration(&self) -> f64 {
        self.ode.phase.alpha
    }
    /// Seconds spent in each contact state (drive, separated, back) since the start.
    pub fn contact_time(&self) -> [f64; 3] {
        self.contact_time
    }

    /// Replace the state (e.g. carried over from another run) and restart the solver.
    pub fn set_state(&mut self, y: State) {
        let mode = {
            use super::integrator::HybridOde;
            self.ode.classify(self.integ.t, &y)
        };
        self.integ.reset_state(y, mode);
    }

    /// Change the output sample rate (Hz); the new grid starts at the current time.
    pub fn set_sample_rate(&mut self, rate: f64) -> Result<(), CommandError> {
        if rate.is_nan() || rate <= 0.0 || rate.is_infinite() {
            return Err(CommandError::OutOfRange { what: "sample rate", value: rate, range: "> 0 Hz" });
        }
        self.sample_dt = 1.0 / rate;
        self.sample_t0 = self.integ.t;
        self.next_sample = 0;
        Ok(())
    }

    /// Put the state back to static equilibrium at the current time.
    pub fn reset_to_equilibrium(&mut self) {
        let y = self.ode.equilibrium(self.integ.t);
        let mode = initial_mode(&self.ode, self.integ.t, &y);
        self.integ.reset_state(y, mode);
    }

    /// Use this LTE instead of the torque levels' (validation runs); None to go back.
    pub fn override_lte(&mut self, lte: Option<Lte>) {
        self.lte_override = lte;
        self.rebuild(self.ode.t1);
    }

    /// Use this km (N/m) instead of the torque levels' (e.g. Fig. 11); None to go back.
    pub fn override_stiffness(&mut self, km: Option<f64>) {
        self.km_override = km;
        self.rebuild(self.ode.t1);
    }

    /// New pinion torque, N·m: W0, km, eL follow at once.
    pub fn set_torque(&mut self, torque: f64) -> Result<(), CommandError> {
        check_torque(torque)?;
        self.rebuild(torque);
        Ok(())
    }

    fn rebuild(&mut self, torque: f64) {
        let base = self.pair.mesh.at_torque(torque);
        let mesh =
            self.pair.mesh.with(torque, self.km_override.unwrap_or(base.km), self.lte_override.unwrap_or(base.lte));
        let t = self.integ.t;
        let seg = PhaseSegment {
            t0: t,
            theta0: self.ode.phase.angle(t),
            omega0: self.ode.phase.speed(t),
            alpha: self.ode.phase.alpha,
        };
        self.ode.set_phase(&self.pair, seg);
        self.ode.set_mesh(&self.pair, mesh, self.lte_override.is_some(), self.km_override);
        self.integ.invalidate();
    }

    /// Jump to a new pinion speed (rad/s), keeping the phase continuous.
    pub fn set_speed(&mut self, speed: f64) -> Result<(), CommandError> {
        check_speed(speed)?;
        self.target_speed = speed;
        self.start_segment(speed, 0.0);
        Ok(())
    }

    /// Ramp towards `speed` (rad/s) at no more than `max_accel` (rad/s², > 0).
    pub fn command_speed(&mut self, speed: f64, max_accel: f64) -> Result<(), CommandError> {
        check_speed(speed)?;
        if max_accel.is_nan() || max_accel <= 0.0 {
            return Err(CommandError::OutOfRange { what: "max acceleration", value: max_accel, range: "> 0 rad/s²" });
        }
        self.target_speed = speed;
        self.max_accel = max_accel;
        let now = self.speed();
        let alpha = if speed > now {
            max_accel
        } else if speed < now {
            -max_accel
        } else {
            0.0
        };
        self.start_segment(now, alpha);
        Ok(())
    }

    fn start_segment(&mut self, omega0: f64, alpha: f64) {
        let t = self.integ.t;
        let theta0 = self.ode.phase.angle(t);
        self.ode.set_phase(&self.pair, PhaseSegment { t0: t, theta0, omega0, alpha });
        self.integ.invalidate();
    }

    /// Integrate to `t_end` (s), emitting every sample of the grid on the way.
    pub fn advance<F: FnMut(&Sample)>(&mut self, t_end: f64, mut on_sample: F) -> Result<(), SolverError> {
        while self.integ.t < t_end {
            // End of a speed ramp splits the span: the phase law changes there.
            let mut stop = t_end;
            let alpha = self.ode.phase.alpha;
            if alpha != 0.0 {
                let t_reach = self.ode.phase.t0 + (self.target_speed - self.ode.phase.omega0) / alpha;
                if t_reach <= self.integ.t {
                    self.start_segment(self.target_speed, 0.0);
                    continue;
                }
                stop = stop.min(t_reach);
            }
            self.emit_pending(&mut on_sample);
            let Simulator { ode, integ, sample_dt, sample_t0, next_sample: next, contact_time: ct, .. } = self;
            let (dt, t0s, ode) = (*sample_dt, *sample_t0, &*ode);
            integ.advance(ode, stop, |dense, a, b, mode| {
                ct[mode as usize] += b - a;
                loop {
                    let ts = t0s + *next as f64 * dt;
                    if ts > b {
                        break;
                    }
                    if ts > a {
                        on_sample(&sample_of(ode, ts, &dense.eval(ts), mode));
                    }
                    *next += 1;
                }
            })?;
            self.check_range()?;
            if alpha != 0.0 && self.integ.t >= stop && stop < t_end {
                self.start_segment(self.target_speed, 0.0);
            }
        }
        Ok(())
    }

    /// A sample at exactly the current time, if it is on the grid and not yet emitted.
    fn emit_pending<F: FnMut(&Sample)>(&mut self, on_sample: &mut F) {
        let ts = self.sample_t0 + self.next_sample as f64 * self.sample_dt;
        if ts <= self.integ.t {
            on_sample(&sample_of(&self.ode, self.integ.t, &self.integ.y, self.integ.mode));
            self.next_sample += 1;
        }
    }

    fn check_range(&self) -> Result<(), SolverError> {
        let y = &self.integ.y;
        let t = self.integ.t;
        for i in [0usize, 1, 2, 3, 4, 5, 7] {
            if y[i].abs() > MAX_DISPLACEMENT {
                return Err(SolverError::OutOfRange { t, what: format!("displacement {i} = {:e} m", y[i]) });
            }
        }
        for i in [6usize, 8] {
            if y[i].abs() > MAX_TWIST {
                return Err(SolverError::OutOfRange { t, what: format!("shaft twist {i} = {:e} rad", y[i]) });
            }
        }
        Ok(())
    }

    /// The current outputs, from the current state.
    pub fn sample_now(&self) -> Sample {
        sample_of(&self.ode, self.integ.t, &self.integ.y, self.integ.mode)
    }
}

/// The contact state of a static equilibrium: the loaded flank (classification right at
/// the equilibrium would be ambiguous only at zero load).
fn initial_mode(ode: &GearPairOde, t: f64, y: &State) -> Contact {
    use super::integrator::HybridOde;
    match ode.kind {
        ModelKind::Lti => ode.effective(Contact::DriveSide),
        _ => match ode.classify(t, y) {
            Contact::Separated if ode.t1 < 0.0 => Contact::BackSide,
            Contact::Separated if ode.t1 > 0.0 => Contact::DriveSide,
            c => c,
        },
    }
}

/// Outputs of a state.
#[inline]
pub fn sample_of(ode: &GearPairOde, t: f64, y: &State, mode: super::backlash::Contact) -> Sample {
    let (k, f, static_force) = ode.outputs(t, y, mode);
    let (pb, gb): (Vector3<f64>, Vector3<f64>) = ode.bearing_forces(y);
    let contact = ode.effective(mode);
    Sample {
        t,
        mesh_force: f,
        static_force,
        stiffness: k.m.km,
        dte: k.dte,
        lte: k.el,
        pinion_bearing: [pb.x, pb.y, pb.z],
        gear_bearing: [gb.x, gb.y, gb.z],
        contact,
        mesh_phase: ode.mesh_phase(t),
        speed: ode.phase.speed(t),
        torque: ode.t1,
    }
}
