//! The model as the node runs it, tick by tick, independent of how time passes: the
//! real-time loop (wall clock or /clock) and `resim` (as fast as possible, from a
//! recording) both drive an `Engine`. Commands are validated here; each tick integrates
//! to the tick's model time, fills waveform blocks from the fixed sample grid and emits
//! the output messages.

use std::time::Duration;

use log::{error, warn};

use super::frames::Frames;
use super::node_params::{short, Limits};
use super::stats::RateLimit;
use hypoid_messages::{builtin_interfaces, geometry_msgs, hypoid_msgs, std_msgs};
use hypoid_model::simulator::{Sample, Simulator};
use hypoid_sensors::{SensorBank, SensorKind, SensorSpec, BLOCK};

/// An incoming command or clock tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Input {
    /// Pinion speed, rad/s.
    Speed(f64),
    /// Pinion torque, N·m.
    Torque(f64),
    /// /clock time, s.
    Clock(f64),
}

/// An output message.
#[derive(Debug, Clone, PartialEq)]
pub enum Out {
    /// Mesh force (`mesh_force`).
    Mesh(hypoid_msgs::MeshForce),
    /// Pinion bearing force.
    PinionBearing(geometry_msgs::WrenchStamped),
    /// Gear bearing force.
    GearBearing(geometry_msgs::WrenchStamped),
    /// Transmission error.
    Te(hypoid_msgs::TransmissionError),
    /// A finished waveform block.
    Wave(hypoid_msgs::DynamicsWaveform),
    /// The `/diagnostics` array.
    Diag(hypoid_messages::diagnostic_msgs::DiagnosticArray),
    /// Sensor i's waveform block.
    SensorWave(usize, hypoid_msgs::SensorWaveform),
    /// Sensor i's levels.
    SensorLevels(usize, hypoid_msgs::SensorLevels),
    /// The static transforms of the node's frames (`/tf_static`, once, at the first tick).
    TfStatic(hypoid_messages::tf2_msgs::TFMessage),
}

/// The stamp of a message without a header of its own.
const NO_STAMP: builtin_interfaces::Time = builtin_interfaces::Time { sec: 0, nanosec: 0 };

pub use hypoid_messages::topics::sensor_topic;

impl Out {
    /// Index in the topic table ([`hypoid_messages::topics::topic_table`]).
    pub fn topic(&self) -> usize {
        match self {
            Out::Mesh(_) => 0,
            Out::PinionBearing(_) => 1,
            Out::GearBearing(_) => 2,
            Out::Te(_) => 3,
            Out::Wave(_) => 4,
            Out::Diag(_) => 5,
            Out::TfStatic(_) => 6,
            Out::SensorWave(i, _) => sensor_topic(*i),
            Out::SensorLevels(i, _) => sensor_topic(*i) + 1,
        }
    }

    /// The header stamp.
    pub fn stamp(&self) -> &builtin_interfaces::Time {
        match self {
            Out::Mesh(x) => &x.header.stamp,
            Out::PinionBearing(x) => &x.header.stamp,
            Out::GearBearing(x) => &x.header.stamp,
            Out::Te(x) => &x.header.stamp,
            Out::Wave(x) => &x.header.stamp,
            Out::Diag(x) => &x.header.stamp,
            Out::SensorWave(_, x) => &x.header.stamp,
            Out::SensorLevels(_, x) => &x.header.stamp,
            Out::TfStatic(x) => x.transforms.first().map(|t| &t.header.stamp).unwrap_or(&NO_STAMP),
        }
    }

    /// [`Out::record_parts`]' payload into `buf` (reusing its storage); the topic index.
    pub fn record_into(&self, buf: &mut Vec<u8>) -> usize {
        use super::wire::cdr_payload_into;
        match self {
            Out::Mesh(x) => cdr_payload_into(x, buf),
            Out::PinionBearing(x) | Out::GearBearing(x) => cdr_payload_into(x, buf),
            Out::Te(x) => cdr_payload_into(x, buf),
            Out::Wave(x) => cdr_payload_into(x, buf),
            Out::Diag(x) => cdr_payload_into(x, buf),
            Out::SensorWave(_, x) => cdr_payload_into(x, buf),
            Out::SensorLevels(_, x) => cdr_payload_into(x, buf),
            Out::TfStatic(x) => cdr_payload_into(x, buf),
        }
        self.topic()
    }

    /// Index in the topic table ([`hypoid_messages::topics::topic_table`]), header stamp and
    /// CDR payload: what recording needs.
    pub fn record_parts(&self) -> (usize, &builtin_interfaces::Time, Vec<u8>) {
        use super::wire::cdr_payload;
        match self {
            Out::Mesh(x) => (0, &x.header.stamp, cdr_payload(x)),
            Out::PinionBearing(x) => (1, &x.header.stamp, cdr_payload(x)),
            Out::GearBearing(x) => (2, &x.header.stamp, cdr_payload(x)),
            Out::Te(x) => (3, &x.header.stamp, cdr_payload(x)),
            Out::Wave(x) => (4, &x.header.stamp, cdr_payload(x)),
            Out::Diag(x) => (5, &x.header.stamp, cdr_payload(x)),
            Out::SensorWave(_, x) => (self.topic(), &x.header.stamp, cdr_payload(x)),
            Out::SensorLevels(_, x) => (self.topic(), &x.header.stamp, cdr_payload(x)),
            Out::TfStatic(x) => (6, self.stamp(), cdr_payload(x)),
        }
    }
}

/// The unit of a sensor's messages (ASCII, as the .msg files say).
pub fn wire_unit(k: SensorKind) -> &'static str {
    match k {
        SensorKind::Accelerometer => "m/s^2",
        SensorKind::Microphone => "Pa",
    }
}

/// `dst` holding `src`, reusing its storage (no allocation when it is large enough).
fn set_string(dst: &mut String, src: &str) {
    if dst != src {
        dst.clear();
        dst.push_str(src);
    }
}

/// The virtual sensors ([`hypoid_sensors`]) as the engine runs them: fed every waveform
/// sample, they fill blocks of their own on DynamicsWaveform's sample grid, and emit
/// their levels on the tick in which a window completes.
struct Sensors {
    bank: SensorBank,
    /// Window length per sensor, pinion revolutions (for the order frequencies).
    revolutions: Vec<f64>,
    /// Samples not yet stepped (at most [`BLOCK`]): the bank steps them together, on
    /// the tick's end or when full (see [`SensorBank::step_block`] for why).
    pending_forces: Vec<[f64; 6]>,
    pending_phases: Vec<f64>,
    /// The readings of the pending samples, sensor by sensor.
    readings: Vec<f64>,
    blocks: Vec<hypoid_msgs::SensorWaveform>,
    /// Finished blocks of the current tick, in order.
    done: std::collections::VecDeque<(usize, hypoid_msgs::SensorWaveform)>,
    /// Samples stepped since the bank started, and the grid index of the first.
    stepped: u64,
    start_index: u64,
    /// Windows of each sensor already emitted.
    emitted: Vec<u64>,
    spare_waves: Vec<hypoid_msgs::SensorWaveform>,
    spare_levels: Vec<hypoid_msgs::SensorLevels>,
}

impl Sensors {
    fn new(bank: SensorBank, specs: &[SensorSpec], block: usize, rate: f64) -> Sensors {
        let n = bank.len();
        let blocks = (0..n).map(|i| Sensors::empty_block(&bank, i, block, rate)).collect();
        Sensors {
            revolutions: specs.iter().map(|s| s.orders.window_revolutions as f64).collect(),
            pending_forces: Vec::with_capacity(BLOCK),
            pending_phases: Vec::with_capacity(BLOCK),
            readings: vec![0.0; n * BLOCK],
            blocks,
            done: std::collections::VecDeque::with_capacity(64 * n.max(1)),
            stepped: 0,
            start_index: 0,
            emitted: vec![0; n],
            spare_waves: Vec::with_capacity(SPARE * n.max(1)),
            spare_levels: Vec::with_capacity(SPARE * n.max(1)),
            bank,
        }
    }

    fn empty_block(bank: &SensorBank, i: usize, block: usize, rate: f64) -> hypoid_msgs::SensorWaveform {
        hypoid_msgs::SensorWaveform {
            header: std_msgs::Header::default(),
            name: bank.name(i).to_string(),
            unit: wire_unit(bank.kind(i)).to_string(),
            sample_rate: rate,
            first_index: 0,
            samples: Vec::with_capacity(block),
        }
    }

    /// Feed grid sample `index` (stamped `stamp0 + index / rate`); stepped with the
    /// samples after it when [`BLOCK`] are pending or at [`Sensors::flush`].
    fn push(&mut self, s: &Sample, index: u64, stamp0: f64, rate: f64, capacity: usize) {
        if self.stepped == 0 && self.pending_forces.is_empty() {
            self.start_index = index;
        }
        self.pending_forces.push(s.bearing_forces());
        self.pending_phases.push(s.mesh_phase);
        if self.pending_forces.len() >= BLOCK {
            self.flush(stamp0, rate, capacity);
        }
    }

    /// Step the pending samples. The readings that come out are the inputs' of
    /// `delay_samples()` samples before, so the first ones after a (re)start, which
    /// belong to no input, are not emitted.
    fn flush(&mut self, stamp0: f64, rate: f64, capacity: usize) {
        let len = self.pending_forces.len();
        let n = self.blocks.len();
        self.bank.step_block(&self.pending_forces, &self.pending_phases, &mut self.readings[..n * len]);
        self.pending_forces.clear();
        self.pending_phases.clear();
        let delay = self.bank.delay_samples() as u64;
        // Sample k of this flush belongs to the input of grid index start + stepped + k −
        // delay; the first `skip` belong to none.
        let skip = delay.saturating_sub(self.stepped).min(len as u64) as usize;
        let first_at = (self.start_index + self.stepped + skip as u64).saturating_sub(delay);
        self.stepped += len as u64;
        // Sensor by sensor, a run of readings at a time (they are contiguous per sensor),
        // not one push per reading and sensor.
        for i in 0..n {
            let (mut k, mut at) = (skip, first_at);
            while k < len {
                let b = &mut self.blocks[i];
                if b.samples.is_empty() {
                    b.first_index = at;
                    b.header.stamp = builtin_interfaces::Time::from_secs(stamp0 + at as f64 / rate);
                }
                let take = capacity.saturating_sub(b.samples.len()).clamp(1, len - k);
                b.samples.extend_from_slice(&self.readings[i * len + k..i * len + k + take]);
                k += take;
                at += take as u64;
                if b.samples.len() >= capacity {
                    let fresh = match self.spare_waves.pop() {
                        Some(mut m) => {
                            m.samples.clear();
                            set_string(&mut m.name, &b.name);
                            set_string(&mut m.unit, &b.unit);
                            m.sample_rate = rate;
                            m
                        }
                        None => Sensors::empty_block(&self.bank, i, capacity, rate),
                    };
                    self.done.push_back((i, std::mem::replace(b, fresh)));
                }
            }
        }
    }

    /// The levels of each sensor whose window completed since the last call.
    fn levels<F: FnMut(Out)>(&mut self, stamp0: f64, rate: f64, emit: &mut F) {
        let delay = self.bank.delay_samples() as u64;
        for i in 0..self.bank.len() {
            let l = self.bank.levels(i);
            if l.windows == self.emitted[i] {
                continue;
            }
            self.emitted[i] = l.windows;
            let last = (self.start_index + l.window_first_sample + l.window_samples).saturating_sub(1 + delay);
            let duration = l.window_samples as f64 / rate;
            let mut m = self.spare_levels.pop().unwrap_or_default();
            set_string(&mut m.name, self.bank.name(i));
            set_string(&mut m.unit, wire_unit(self.bank.kind(i)));
            m.header.stamp = builtin_interfaces::Time::from_secs(stamp0 + last as f64 / rate);
            m.rms = l.rms;
            m.a_weighted_rms = l.a_weighted_rms;
            m.level_db = l.level_db;
            m.window_duration = duration;
            m.window_samples = l.window_samples;
            m.clipped_samples = l.clipped_samples;
            for v in
                [&mut m.shaft_order, &mut m.mesh_order, &mut m.order_frequency, &mut m.order_rms, &mut m.order_phase]
            {
                v.clear();
            }
            let shaft_hz = if duration > 0.0 { self.revolutions[i] / duration } else { 0.0 };
            for o in &l.orders[..l.order_count] {
                m.shaft_order.push(o.shaft_order);
                m.mesh_order.push(o.mesh_order);
                m.order_frequency.push(o.shaft_order * shaft_hz);
                m.order_rms.push(o.rms);
                m.order_phase.push(o.phase);
            }
            emit(Out::SensorLevels(i, m));
        }
    }

    /// After a solver failure: the samples of the span are gone, the filters start
    /// again from the next sample.
    fn restart(&mut self) {
        self.bank.reset();
        self.pending_forces.clear();
        self.pending_phases.clear();
        self.stepped = 0;
        self.emitted.iter_mut().for_each(|w| *w = 0);
        self.done.clear();
        for b in &mut self.blocks {
            b.samples.clear();
        }
    }
}

/// A waveform block being filled.
struct WaveBlock {
    msg: hypoid_msgs::DynamicsWaveform,
    capacity: usize,
}

impl WaveBlock {
    fn new(capacity: usize, rate: f64) -> Self {
        let v = || Vec::with_capacity(capacity);
        WaveBlock {
            msg: hypoid_msgs::DynamicsWaveform {
                header: std_msgs::Header::default(),
                sample_rate: rate,
                first_index: 0,
                mesh_force: v(),
                dynamic_te: v(),
                pinion_bearing_force_x: v(),
                pinion_bearing_force_y: v(),
                pinion_bearing_force_z: v(),
                gear_bearing_force_x: v(),
                gear_bearing_force_y: v(),
                gear_bearing_force_z: v(),
                contact: Vec::with_capacity(capacity),
            },
            capacity,
        }
    }
    fn len(&self) -> usize {
        self.msg.mesh_force.len()
    }
    /// A block reusing `m`'s arrays (emptied, capacity kept).
    fn reuse(mut m: hypoid_msgs::DynamicsWaveform, capacity: usize) -> Self {
        for v in [
            &mut m.mesh_force,
            &mut m.dynamic_te,
            &mut m.pinion_bearing_force_x,
            &mut m.pinion_bearing_force_y,
            &mut m.pinion_bearing_force_z,
            &mut m.gear_bearing_force_x,
            &mut m.gear_bearing_force_y,
            &mut m.gear_bearing_force_z,
        ] {
            v.clear();
        }
        m.contact.clear();
        WaveBlock { msg: m, capacity }
    }
    fn push(&mut self, s: &Sample) {
        let m = &mut self.msg;
        m.mesh_force.push(s.mesh_force);
        m.dynamic_te.push(s.dte);
        m.pinion_bearing_force_x.push(s.pinion_bearing[0]);
        m.pinion_bearing_force_y.push(s.pinion_bearing[1]);
        m.pinion_bearing_force_z.push(s.pinion_bearing[2]);
        m.gear_bearing_force_x.push(s.gear_bearing[0]);
        m.gear_bearing_force_y.push(s.gear_bearing[1]);
        m.gear_bearing_force_z.push(s.gear_bearing[2]);
        m.contact.push(s.contact as u8);
    }
}

/// Counters of commands and failures.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EngineCounters {
    /// Ticks computed.
    pub ticks: u64,
    /// Speed commands rejected (non-finite, beyond the limit, or refused by the model).
    pub rejected_speed: u64,
    /// Torque commands rejected (non-finite, beyond the limit, or refused by the model).
    pub rejected_torque: u64,
    /// Speed and torque commands accepted.
    pub accepted_commands: u64,
    /// Ticks whose solver step failed (the model was reset).
    pub solver_failures: u64,
    /// The last solver failure's message.
    pub last_solver_error: Option<String>,
}

/// The model, its waveform block and the message stamps.
pub struct Engine {
    /// The simulator the engine steps.
    pub sim: Simulator,
    sample_rate: f64,
    block: WaveBlock,
    /// Finished blocks of the current tick, in order (capacity kept across ticks).
    done: std::collections::VecDeque<hypoid_msgs::DynamicsWaveform>,
    next_index: u64,
    /// Stamp of model time 0, s since the epoch.
    pub stamp0: f64,
    /// Counters of commands and failures.
    pub counters: EngineCounters,
    /// Rate limits of the repeated lines: rejected speed, rejected torque, solver failure.
    warn_limit: [RateLimit; 3],
    /// Storage of sent messages, given back by [`Engine::recycle`] for reuse.
    spare: Spare,
    /// The virtual sensors, if any are configured.
    sensors: Option<Sensors>,
    /// Frame ids of the outputs.
    frames: Frames,
    /// The static transforms, sent at the next tick.
    tf_static: Option<hypoid_messages::tf2_msgs::TFMessage>,
}

/// Sent messages kept for their storage (bounded: what does not fit is dropped).
struct Spare {
    waves: Vec<hypoid_msgs::DynamicsWaveform>,
    wrenches: Vec<geometry_msgs::WrenchStamped>,
    /// Frame-id strings of sent mesh-force and TE messages.
    frame_ids: Vec<String>,
}

const SPARE: usize = 8;

/// A wrench message, in `spare`'s storage when there is one (its frame id string is
/// reused: no allocation when it already holds `frame`).
fn wrench(
    spare: Option<geometry_msgs::WrenchStamped>,
    stamp: builtin_interfaces::Time,
    frame: &str,
    f: [f64; 3],
) -> geometry_msgs::WrenchStamped {
    let mut frame_id = spare.map(|w| w.header.frame_id).unwrap_or_default();
    if frame_id != frame {
        frame_id.clear();
        frame_id.push_str(frame);
    }
    geometry_msgs::WrenchStamped {
        header: std_msgs::Header { stamp, frame_id },
        wrench: geometry_msgs::Wrench {
            force: geometry_msgs::Vector3 { x: f[0], y: f[1], z: f[2] },
            torque: geometry_msgs::Vector3::default(),
        },
    }
}

impl Engine {
    /// An engine on `sim`, sampling waveforms at `sample_rate` Hz in blocks of `block`
    /// samples, stamping messages from `stamp0` (s since the epoch) at model time 0.
    pub fn new(sim: Simulator, sample_rate: f64, block: usize, stamp0: f64) -> Engine {
        Engine {
            sim,
            sample_rate,
            block: WaveBlock::new(block, sample_rate),
            done: std::collections::VecDeque::with_capacity(64),
            next_index: 0,
            stamp0,
            counters: EngineCounters::default(),
            warn_limit: Default::default(),
            spare: Spare {
                waves: Vec::with_capacity(SPARE),
                wrenches: Vec::with_capacity(SPARE),
                frame_ids: Vec::with_capacity(2 * SPARE),
            },
            sensors: None,
            frames: Frames::new("hypoid_dynamics", None),
            tf_static: None,
        }
    }

    /// Stamp outputs with these frame ids and send their static transforms (placed by
    /// the model's mean-point geometry) on `/tf_static` at the first tick.
    pub fn with_frames(mut self, frames: Frames, mesh: &hypoid_model::geometry::MeanPointMesh) -> Engine {
        self.tf_static = Some(frames.tf_static(mesh, builtin_interfaces::Time::from_secs(self.stamp0)));
        self.frames = frames;
        self
    }

    /// Run these sensors on the waveform samples from now on (none: `specs` empty).
    pub fn with_sensors(mut self, specs: &[SensorSpec]) -> Result<Engine, hypoid_sensors::SensorError> {
        self.sensors = if specs.is_empty() {
            None
        } else {
            let teeth = self.sim.ode().z1.round() as u32;
            let bank = SensorBank::new(specs, self.sample_rate, teeth)?;
            Some(Sensors::new(bank, specs, self.block.capacity, self.sample_rate))
        };
        Ok(self)
    }

    /// The sensor bank, if sensors are configured.
    pub fn sensor_bank(&self) -> Option<&SensorBank> {
        self.sensors.as_ref().map(|s| &s.bank)
    }

    /// Take back the messages of a batch that was sent (emptying it), keeping their
    /// storage for the messages to come: with it the tick path allocates nothing (the
    /// real-time loop, [`super::batch`]).
    pub fn recycle(&mut self, sent: &mut Vec<Out>) {
        for m in sent.drain(..) {
            match m {
                Out::Wave(w) if self.spare.waves.len() < SPARE => self.spare.waves.push(w),
                Out::PinionBearing(w) | Out::GearBearing(w) if self.spare.wrenches.len() < SPARE => {
                    self.spare.wrenches.push(w)
                }
                Out::Mesh(m) if self.spare.frame_ids.len() < 2 * SPARE => self.spare.frame_ids.push(m.header.frame_id),
                Out::Te(m) if self.spare.frame_ids.len() < 2 * SPARE => self.spare.frame_ids.push(m.header.frame_id),
                Out::SensorWave(_, w) => {
                    if let Some(s) = &mut self.sensors {
                        if s.spare_waves.len() < s.spare_waves.capacity() {
                            s.spare_waves.push(w);
                        }
                    }
                }
                Out::SensorLevels(_, l) => {
                    if let Some(s) = &mut self.sensors {
                        if s.spare_levels.len() < s.spare_levels.capacity() {
                            s.spare_levels.push(l);
                        }
                    }
                }
                _ => {}
            }
        }
    }

    /// Header stamp of model time t.
    pub fn stamp(&self, t: f64) -> builtin_interfaces::Time {
        builtin_interfaces::Time::from_secs(self.stamp0 + t)
    }

    /// Apply a command within the limits; NaN, ±Inf or out-of-range values are rejected,
    /// counted and logged (rate-limited), and the previous command stays.
    pub fn apply(&mut self, i: Input, l: &Limits) {
        match i {
            Input::Speed(v) => {
                if v.is_finite() && v.abs() <= l.max_speed && self.sim.command_speed(v, l.max_acceleration).is_ok() {
                    self.counters.accepted_commands += 1;
                } else {
                    self.counters.rejected_speed += 1;
                    if let Some(n) = self.warn_limit[0].pass(Duration::from_secs(1)) {
                        warn!(
                            "rejected speed command {} rad/s (limit ±{} rad/s; {n} more rejected since last warning)",
                            short(v),
                            short(l.max_speed)
                        );
                    }
                }
            }
            Input::Torque(v) => {
                if v.is_finite() && v.abs() <= l.max_torque && self.sim.set_torque(v).is_ok() {
                    self.counters.accepted_commands += 1;
                } else {
                    self.counters.rejected_torque += 1;
                    if let Some(n) = self.warn_limit[1].pass(Duration::from_secs(1)) {
                        warn!(
                            "rejected torque command {} N·m (limit ±{} N·m, negative = coast; {n} more rejected since last warning)",
                            short(v),
                            short(l.max_torque)
                        );
                    }
                }
            }
            Input::Clock(_) => {}
        }
    }

    /// Tell the count of rejections whose warnings were held back, once their window has
    /// closed (called about once a second).
    pub fn close_warnings(&mut self) {
        for (i, what) in ["speed", "torque"].iter().enumerate() {
            if let Some(n) = self.warn_limit[i].close(Duration::from_secs(1)) {
                warn!("{n} more {what} commands rejected since the last warning");
            }
        }
        if let Some(n) = self.warn_limit[2].close(Duration::from_secs(1)) {
            error!("{n} more solver failures since the last error");
        }
    }

    /// Bring the running commands within `l` after a limit was lowered at run time:
    /// a torque or speed command beyond the new limit is clamped to it, with a warning.
    pub fn enforce_limits(&mut self, l: &Limits) {
        let t = self.sim.torque();
        if t.abs() > l.max_torque {
            let c = l.max_torque.copysign(t);
            if self.sim.set_torque(c).is_ok() {
                warn!(
                    "limits.max_torque is now {} N·m: the torque command {t} N·m is clamped to {c} N·m",
                    l.max_torque
                );
            }
        }
        let s = self.sim.target_speed();
        if s.abs() > l.max_speed {
            let c = l.max_speed.copysign(s);
            if self.sim.command_speed(c, l.max_acceleration).is_ok() {
                warn!(
                    "limits.max_speed is now {} rad/s: the speed command {s} rad/s is clamped to {c} rad/s",
                    l.max_speed
                );
            }
        }
        // A ramp under way goes on at the lowered acceleration, from where it is.
        let a = self.sim.ramp_acceleration();
        if a.abs() > l.max_acceleration && self.sim.command_speed(self.sim.target_speed(), l.max_acceleration).is_ok() {
            warn!(
                "limits.max_acceleration is now {} rad/s²: the speed ramp under way ({} rad/s²) goes on at it",
                l.max_acceleration,
                a.abs()
            );
        }
    }

    /// Integrate to model time `t` and emit the tick's messages (finished waveform
    /// blocks, then the scalar topics). On a solver failure nothing of the span is
    /// emitted: the block being filled is dropped and the model restarts from static
    /// equilibrium.
    pub fn tick<F: FnMut(Out)>(&mut self, t: f64, mut emit: F) {
        if let Some(mut tf) = self.tf_static.take() {
            // Stamped at model time 0 (the node sets stamp0 when its loop starts).
            for x in &mut tf.transforms {
                x.header.stamp = builtin_interfaces::Time::from_secs(self.stamp0);
            }
            emit(Out::TfStatic(tf));
        }
        let stamp0 = self.stamp0;
        let rate = self.sample_rate;
        let block = &mut self.block;
        let done = &mut self.done;
        let next_index = &mut self.next_index;
        let spare = &mut self.spare.waves;
        let mut sensors = self.sensors.as_mut();
        let capacity = block.capacity;
        let frame = self.frames.mesh.as_str();
        let result = self.sim.advance(t, |s| {
            if block.len() == 0 {
                block.msg.first_index = *next_index;
                set_string(&mut block.msg.header.frame_id, frame);
                block.msg.header.stamp = builtin_interfaces::Time::from_secs(stamp0 + *next_index as f64 / rate);
            }
            block.push(s);
            if let Some(z) = sensors.as_deref_mut() {
                z.push(s, *next_index, stamp0, rate, capacity);
            }
            *next_index += 1;
            if block.len() >= block.capacity {
                let fresh = match spare.pop() {
                    Some(m) => WaveBlock::reuse(m, block.capacity),
                    None => WaveBlock::new(block.capacity, rate),
                };
                done.push_back(std::mem::replace(block, fresh).msg);
            }
        });
        self.counters.ticks += 1;
        match result {
            Ok(()) => {
                while let Some(m) = self.done.pop_front() {
                    emit(Out::Wave(m));
                }
                if let Some(z) = &mut self.sensors {
                    z.flush(stamp0, rate, capacity);
                    while let Some((i, m)) = z.done.pop_front() {
                        emit(Out::SensorWave(i, m));
                    }
                    z.levels(stamp0, rate, &mut emit);
                }
                self.scalars(&mut emit);
            }
            Err(e) => {
                self.counters.solver_failures += 1;
                self.counters.last_solver_error = Some(e.to_string());
                if let Some(n) = self.warn_limit[2].pass(Duration::from_secs(1)) {
                    error!(
                        "solver failed ({e}); model reset to static equilibrium, samples of this tick discarded \
                         ({n} more since the last error)"
                    );
                }
                self.block = WaveBlock::new(self.block.capacity, rate);
                self.done.clear();
                if let Some(z) = &mut self.sensors {
                    z.restart();
                }
                self.sim.reset_to_equilibrium();
                // The scalar topics keep their rate: the state they carry is the
                // equilibrium the model was reset to (what it will go on from).
                self.scalars(&mut emit);
            }
        }
    }

    fn scalars<F: FnMut(Out)>(&mut self, emit: &mut F) {
        let s = self.sim.sample_now();
        let stamp = self.stamp(s.t);
        // Frame-id strings from sent messages: the tick path allocates nothing.
        let mut frame_id = || {
            let mut id = self.spare.frame_ids.pop().unwrap_or_default();
            set_string(&mut id, &self.frames.mesh);
            id
        };
        let (mesh_frame, te_frame) = (frame_id(), frame_id());
        emit(Out::Mesh(hypoid_msgs::MeshForce {
            header: std_msgs::Header { stamp: stamp.clone(), frame_id: mesh_frame },
            force: s.mesh_force,
            static_force: s.static_force,
            stiffness: s.stiffness,
            contact: s.contact as u8,
            mesh_frequency: self.sim.ode().mesh_frequency(s.t),
            pinion_speed: s.speed,
            pinion_torque: s.torque,
        }));
        let f = &self.frames;
        emit(Out::PinionBearing(wrench(self.spare.wrenches.pop(), stamp.clone(), &f.pinion_bearing, s.pinion_bearing)));
        emit(Out::GearBearing(wrench(self.spare.wrenches.pop(), stamp.clone(), &f.gear_bearing, s.gear_bearing)));
        emit(Out::Te(hypoid_msgs::TransmissionError {
            header: std_msgs::Header { stamp, frame_id: te_frame },
            dynamic: s.dte,
            loaded_static: s.lte,
            relative: s.dte - s.lte,
        }));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hypoid_model::dynamics::GearPair;

    fn engine() -> (Engine, Limits) {
        let map = hypoid_config::default_map();
        let p = crate::node_params::NodeParams::from_map(&map).expect("defaults");
        let sim = Simulator::new(GearPair::new(&p.model).expect("pair"), p.sim_config()).expect("sim");
        (Engine::new(sim, p.sample_rate_hz, p.waveform_block, 0.0), p.limits)
    }

    #[test]
    fn a_lowered_acceleration_limit_slows_the_ramp_under_way() {
        let (mut e, l) = engine();
        let w0 = e.sim.speed();
        e.apply(Input::Speed(w0 + 100.0), &l);
        assert_eq!(e.sim.ramp_acceleration(), l.max_acceleration);
        e.tick(0.01, |_| {});
        let w1 = e.sim.speed();
        let slow = Limits { max_acceleration: l.max_acceleration / 10.0, ..l };
        e.enforce_limits(&slow);
        assert_eq!(e.sim.ramp_acceleration(), slow.max_acceleration);
        // The ramp goes on from where it was, at the new rate, to the same target.
        assert!((e.sim.speed() - w1).abs() < 1e-9, "speed jumped: {} -> {}", w1, e.sim.speed());
        assert_eq!(e.sim.target_speed(), w0 + 100.0);
        e.tick(0.02, |_| {});
        let rate = (e.sim.speed() - w1) / 0.01;
        assert!((rate - slow.max_acceleration).abs() < 1e-6 * slow.max_acceleration, "rate {rate}");
        // A limit raised again does not speed the ramp up by itself (commands do).
        e.enforce_limits(&l);
        assert_eq!(e.sim.ramp_acceleration(), slow.max_acceleration);
    }

    /// The sensor waveforms come out contiguous and with the same samples whatever the
    /// block size, also when a block is shorter than a tick's samples (several blocks of
    /// one sensor finish in one flush).
    #[test]
    fn sensor_blocks_are_contiguous_and_equal_at_any_block_size() {
        let file = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../params/axle_housing_sensors.yaml");
        let map = hypoid_config::load_map(Some(&file), "hypoid_dynamics").expect("params");
        let specs = hypoid_config::sensor_specs(&map, file.parent()).expect("specs");
        let mut runs = vec![];
        for block in [7, 256, 1000] {
            let (e, _) = engine();
            let mut e = Engine::new(e.sim, e.sample_rate, block, 0.0).with_sensors(&specs).expect("sensors");
            let mut signals = vec![vec![]; specs.len()];
            let mut next = vec![0u64; specs.len()];
            for k in 1..=40 {
                e.tick(k as f64 * 1e-3, |o| {
                    if let Out::SensorWave(i, w) = o {
                        assert_eq!(w.first_index, next[i], "block {block}: sensor {i} not contiguous");
                        assert!(w.samples.len() == block, "block {block}: {} samples", w.samples.len());
                        next[i] += w.samples.len() as u64;
                        signals[i].extend_from_slice(&w.samples);
                    }
                });
            }
            let n = signals[0].len().min(signals[2].len());
            assert!(n >= 700, "block {block}: {n} samples");
            runs.push(signals);
        }
        for signals in &runs[1..] {
            for (a, b) in signals.iter().zip(&runs[0]) {
                let n = a.len().min(b.len());
                assert_eq!(a[..n], b[..n]);
            }
        }
    }
}
