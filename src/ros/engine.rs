//! The model as the node runs it, tick by tick, independent of how time passes: the
//! real-time loop (wall clock or /clock) and `resim` (as fast as possible, from a
//! recording) both drive an `Engine`. Commands are validated here; each tick integrates
//! to the tick's model time, fills waveform blocks from the fixed sample grid and emits
//! the output messages.

use std::time::Duration;

use log::{error, warn};

use super::msgs::{builtin_interfaces, geometry_msgs, hypoid_msgs, std_msgs};
use super::node_params::Limits;
use super::stats::RateLimit;
use crate::physics::simulator::{Sample, Simulator};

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
    Mesh(hypoid_msgs::MeshForce),
    PinionBearing(geometry_msgs::WrenchStamped),
    GearBearing(geometry_msgs::WrenchStamped),
    Te(hypoid_msgs::TransmissionError),
    Wave(hypoid_msgs::DynamicsWaveform),
    Diag(super::msgs::diagnostic_msgs::DiagnosticArray),
}

impl Out {
    /// Index in the topic table ([`super::recorder::topic_table`]).
    pub fn topic(&self) -> usize {
        match self {
            Out::Mesh(_) => 0,
            Out::PinionBearing(_) => 1,
            Out::GearBearing(_) => 2,
            Out::Te(_) => 3,
            Out::Wave(_) => 4,
            Out::Diag(_) => 5,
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
        }
    }

    /// [`Out::record_parts`]' payload into `buf` (reusing its storage); the topic index.
    pub fn record_into(&self, buf: &mut Vec<u8>) -> usize {
        use super::recorder::cdr_payload_into;
        match self {
            Out::Mesh(x) => cdr_payload_into(x, buf),
            Out::PinionBearing(x) | Out::GearBearing(x) => cdr_payload_into(x, buf),
            Out::Te(x) => cdr_payload_into(x, buf),
            Out::Wave(x) => cdr_payload_into(x, buf),
            Out::Diag(x) => cdr_payload_into(x, buf),
        }
        self.topic()
    }

    /// Index in the topic table ([`super::recorder::topic_table`]), header stamp and
    /// CDR payload: what recording needs.
    pub fn record_parts(&self) -> (usize, &builtin_interfaces::Time, Vec<u8>) {
        use super::recorder::cdr_payload;
        match self {
            Out::Mesh(x) => (0, &x.header.stamp, cdr_payload(x)),
            Out::PinionBearing(x) => (1, &x.header.stamp, cdr_payload(x)),
            Out::GearBearing(x) => (2, &x.header.stamp, cdr_payload(x)),
            Out::Te(x) => (3, &x.header.stamp, cdr_payload(x)),
            Out::Wave(x) => (4, &x.header.stamp, cdr_payload(x)),
            Out::Diag(x) => (5, &x.header.stamp, cdr_payload(x)),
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
    pub ticks: u64,
    pub rejected_speed: u64,
    pub rejected_torque: u64,
    pub accepted_commands: u64,
    pub solver_failures: u64,
    pub last_solver_error: Option<String>,
}

/// The model, its waveform block and the message stamps.
pub struct Engine {
    pub sim: Simulator,
    sample_rate: f64,
    block: WaveBlock,
    /// Finished blocks of the current tick, in order (capacity kept across ticks).
    done: std::collections::VecDeque<hypoid_msgs::DynamicsWaveform>,
    next_index: u64,
    /// Stamp of model time 0, s since the epoch.
    pub stamp0: f64,
    pub counters: EngineCounters,
    warn_limit: [RateLimit; 2],
    /// Storage of sent messages, given back by [`Engine::recycle`] for reuse.
    spare: Spare,
}

/// Sent messages kept for their storage (bounded: what does not fit is dropped).
struct Spare {
    waves: Vec<hypoid_msgs::DynamicsWaveform>,
    wrenches: Vec<geometry_msgs::WrenchStamped>,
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
            spare: Spare { waves: Vec::with_capacity(SPARE), wrenches: Vec::with_capacity(SPARE) },
        }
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
                            "rejected speed command {v} rad/s (limit ±{} rad/s; {n} more rejected since last warning)",
                            l.max_speed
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
                            "rejected torque command {v} N·m (limit ±{} N·m, negative = coast; {n} more rejected since last warning)",
                            l.max_torque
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
        let stamp0 = self.stamp0;
        let rate = self.sample_rate;
        let block = &mut self.block;
        let done = &mut self.done;
        let next_index = &mut self.next_index;
        let spare = &mut self.spare.waves;
        let result = self.sim.advance(t, |s| {
            if block.len() == 0 {
                block.msg.first_index = *next_index;
                block.msg.header.stamp = builtin_interfaces::Time::from_secs(stamp0 + *next_index as f64 / rate);
            }
            block.push(s);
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
                self.scalars(&mut emit);
            }
            Err(e) => {
                self.counters.solver_failures += 1;
                self.counters.last_solver_error = Some(e.to_string());
                error!("solver failed ({e}); model reset to static equilibrium, samples of this tick discarded");
                self.block = WaveBlock::new(self.block.capacity, rate);
                self.done.clear();
                self.sim.reset_to_equilibrium();
            }
        }
    }

    fn scalars<F: FnMut(Out)>(&mut self, emit: &mut F) {
        let s = self.sim.sample_now();
        let stamp = self.stamp(s.t);
        let header = std_msgs::Header { stamp: stamp.clone(), frame_id: String::new() };
        emit(Out::Mesh(hypoid_msgs::MeshForce {
            header: header.clone(),
            force: s.mesh_force,
            static_force: s.static_force,
            stiffness: s.stiffness,
            contact: s.contact as u8,
            mesh_frequency: self.sim.ode().mesh_frequency(s.t),
            pinion_speed: s.speed,
            pinion_torque: s.torque,
        }));
        emit(Out::PinionBearing(wrench(self.spare.wrenches.pop(), stamp.clone(), "pinion_bearing", s.pinion_bearing)));
        emit(Out::GearBearing(wrench(self.spare.wrenches.pop(), stamp, "gear_bearing", s.gear_bearing)));
        emit(Out::Te(hypoid_msgs::TransmissionError {
            header,
            dynamic: s.dte,
            loaded_static: s.lte,
            relative: s.dte - s.lte,
        }));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::dynamics::GearPair;

    fn engine() -> (Engine, Limits) {
        let map = crate::config::default_map();
        let p = super::super::node_params::NodeParams::from_map(&map).expect("defaults");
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
}
