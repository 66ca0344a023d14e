//! Driving the node's engine from a list of timed commands as fast as possible, writing
//! what the node would publish to an MCAP file: `resim` (commands from a recording) and
//! `simulate --out x.mcap` (commands from the command line).
//!
//! Deterministic by construction: no wall clock is read. Model time 0 is the start of
//! the input (its first log time); a command logged at t is applied at the first tick
//! boundary at or after t, as the real-time node applies commands at the tick after they
//! arrive; output log times equal their header stamps.

use std::path::Path;

use super::engine::{Engine, Input};
use super::node_params::NodeParams;
use super::recorder::{stamp_ns, TopicSpec};
use super::wire::cdr_payload;
use hypoid_bag::bag::{decode, BagError, BagMessage, BagWriter};
use hypoid_messages::std_msgs;
use hypoid_messages::topics::Qos;
use hypoid_model::dynamics::GearPair;
use hypoid_model::simulator::Simulator;

/// A command at a time (s from the start).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timed {
    /// Time of the command, s from the start of the recording.
    pub t: f64,
    /// The command.
    pub input: Input,
}

/// A recording whose parameters or commands cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum ResimError {
    #[error(transparent)]
    /// The bag cannot be read.
    Bag(#[from] BagError),
    /// The recorded parameters do not parse.
    #[error(transparent)]
    Config(#[from] hypoid_config::ConfigError),
    /// A command message that does not decode as `std_msgs/Float64`.
    #[error("{topic}: bad Float64 payload: {detail}")]
    BadCommand {
        /// The command topic.
        topic: String,
        /// The decoder's error.
        detail: String,
    },
    #[error("the recording holds no messages")]
    /// The bag has no messages at all.
    NoMessages,
    #[error("the recording has no cmd/input_speed or cmd/input_torque topic")]
    /// No command topic found.
    NoCommandTopic,
}

/// What a run produced.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct RunReport {
    /// Model time simulated, s.
    pub simulated_s: f64,
    /// Ticks computed.
    pub ticks: u64,
    /// Output messages written.
    pub messages: u64,
    /// Commands accepted.
    pub commands_applied: u64,
    /// Commands rejected (out of limits or refused by the model).
    pub commands_rejected: u64,
    /// Ticks whose solver step failed.
    pub solver_failures: u64,
}

/// The topic table of a node named `fqn` (no remaps) with these sensors and the QoS of
/// its scalar topics.
pub fn topics(fqn: &str, sensors: &[String], scalar_qos: Qos) -> Vec<TopicSpec> {
    super::recorder::topic_table(
        |rel| match rel.strip_prefix("~/") {
            Some(r) => format!("{fqn}/{r}"),
            None => rel.to_string(),
        },
        sensors,
        scalar_qos,
    )
}

/// Whole ticks of `period` in `duration` (s). The quotient of two decimal fractions
/// lands a hair below a whole number as often as not (0.7/0.001 = 699.9999…): a
/// tolerance of 1e-9 tick keeps the last tick, which a bare floor would drop.
pub fn tick_count(duration: f64, period: f64) -> u64 {
    (duration / period + 1e-9).floor().max(0.0) as u64
}

/// The [`hypoid_bag::bag::PARAMS_METADATA`] record of a run with `map`.
pub fn params_metadata(map: &hypoid_config::ParamMap) -> std::collections::BTreeMap<String, String> {
    let mut m = std::collections::BTreeMap::new();
    m.insert("params".to_string(), hypoid_config::map_to_json(map));
    m.insert("version".to_string(), env!("CARGO_PKG_VERSION").to_string());
    m
}

/// The parameters a recording (a bag directory or a file) was made with, if it carries
/// them: the record in its first file, which the recorder writes before any message.
pub fn recorded_params(bag: &Path) -> Result<Option<hypoid_config::ParamMap>, ResimError> {
    let files = hypoid_bag::bag_dir::files(bag)?;
    let Some(first) = files.files.first() else { return Ok(None) };
    let meta = hypoid_bag::bag::find_metadata(first, hypoid_bag::bag::PARAMS_METADATA)?;
    match meta.as_ref().and_then(|m| m.get("params")) {
        None => Ok(None),
        Some(text) => {
            Ok(Some(hypoid_config::map_from_json(text, &format!("{} (recorded parameters)", bag.display()))?))
        }
    }
}

/// The commands of a recording, gathered message by message as it streams past: the
/// node is named by the prefix of its `cmd/input_speed` or `cmd/input_torque` topic.
#[derive(Debug, Default)]
pub struct Commands {
    fqn: Option<String>,
    span: Option<(u64, u64)>,
    /// (log time, is speed, value)
    raw: Vec<(u64, bool, f64)>,
}

impl Commands {
    /// Take one recorded message: commands (`cmd/input_speed`, `cmd/input_torque`) are
    /// kept, and every message widens the recording's time span.
    pub fn add(&mut self, m: &BagMessage) -> Result<(), ResimError> {
        self.span = Some(self.span.map_or((m.log_time, m.log_time), |(a, b)| (a.min(m.log_time), b.max(m.log_time))));
        let (prefix, speed) = if let Some(p) = m.topic.strip_suffix("/cmd/input_speed") {
            (p, true)
        } else if let Some(p) = m.topic.strip_suffix("/cmd/input_torque") {
            (p, false)
        } else {
            return Ok(());
        };
        self.fqn.get_or_insert_with(|| prefix.to_string());
        let v: std_msgs::Float64 =
            decode(&m.data).map_err(|e| ResimError::BadCommand { topic: m.topic.clone(), detail: e.to_string() })?;
        self.raw.push((m.log_time, speed, v.data));
        Ok(())
    }

    /// `(node fqn, start ns, end ns, commands)`, times from the first message.
    pub fn finish(self) -> Result<(String, u64, u64, Vec<Timed>), ResimError> {
        let (start, end) = self.span.ok_or(ResimError::NoMessages)?;
        let fqn = self.fqn.ok_or(ResimError::NoCommandTopic)?;
        let mut cmds: Vec<Timed> = self
            .raw
            .into_iter()
            .map(|(t, speed, v)| Timed {
                t: (t - start) as f64 * 1e-9,
                input: if speed { Input::Speed(v) } else { Input::Torque(v) },
            })
            .collect();
        cmds.sort_by(|a, b| a.t.total_cmp(&b.t));
        Ok((fqn, start, end, cmds))
    }
}

/// Commands of recorded messages (see [`Commands`]).
pub fn commands_of(msgs: &[BagMessage]) -> Result<(String, u64, u64, Vec<Timed>), ResimError> {
    let mut c = Commands::default();
    for m in msgs {
        c.add(m)?;
    }
    c.finish()
}

/// Run the engine through `duration` seconds applying `cmds`, writing outputs (and the
/// commands) to `out`. `stamp0_ns` is the stamp of model time 0.
/// `map` (the parameters `p` came from) is written into the output as its
/// [`hypoid_bag::bag::PARAMS_METADATA`] record.
#[allow(clippy::too_many_arguments)]
pub fn run(
    p: &NodeParams,
    map: &hypoid_config::ParamMap,
    fqn: &str,
    stamp0_ns: u64,
    duration: f64,
    cmds: &[Timed],
    out: &Path,
) -> Result<RunReport, BagError> {
    let pair = GearPair::new(&p.model).map_err(|e| BagError::Write { path: out.into(), detail: e.to_string() })?;
    let sim = Simulator::new(pair, p.sim_config())
        .map_err(|e| BagError::Write { path: out.into(), detail: e.to_string() })?;
    let mesh = hypoid_model::geometry::mean_point_mesh(&p.model.blank)
        .map_err(|e| BagError::Write { path: out.into(), detail: e.to_string() })?;
    let prefix = if p.frames_prefix.is_empty() { fqn } else { p.frames_prefix.as_str() };
    let frames = super::frames::Frames::new(prefix, Some(p.frames_base.clone()));
    let mut engine = Engine::new(sim, p.sample_rate_hz, p.waveform_block, stamp0_ns as f64 * 1e-9)
        .with_frames(frames, &mesh)
        .with_sensors(&p.sensors)
        .map_err(|e| BagError::Write { path: out.into(), detail: e.to_string() })?;
    let table = topics(fqn, &p.sensor_names(), p.scalar_qos);
    let (topic_speed, topic_torque, _) = super::recorder::command_topics(p.sensors.len());
    let mut w = BagWriter::create(out, p.record_compression, &table)?;
    w.write_metadata(hypoid_bag::bag::PARAMS_METADATA, params_metadata(map))?;
    let mut seq = vec![0u32; table.len()];
    let period = 1.0 / p.publish_rate_hz;
    let mut next_cmd = 0;
    let mut k: u64 = 0;
    let mut messages = 0u64;
    let mut err: Option<BagError> = None;
    let ticks = tick_count(duration, period);
    while k < ticks {
        // Commands up to this tick's start, recorded as received.
        let t_start = k as f64 * period;
        while next_cmd < cmds.len() && cmds[next_cmd].t <= t_start + 1e-12 {
            let c = cmds[next_cmd];
            let (topic, data) = match c.input {
                Input::Speed(v) => (topic_speed, cdr_payload(&std_msgs::Float64 { data: v })),
                Input::Torque(v) => (topic_torque, cdr_payload(&std_msgs::Float64 { data: v })),
                Input::Clock(_) => (usize::MAX, vec![]),
            };
            if topic != usize::MAX {
                let ns = stamp0_ns + (c.t * 1e9).round() as u64;
                seq[topic] = seq[topic].wrapping_add(1);
                w.write(topic, seq[topic], ns, ns, &data)?;
                messages += 1;
            }
            engine.apply(c.input, &p.limits);
            next_cmd += 1;
        }
        k += 1;
        engine.tick(k as f64 * period, |m| {
            if err.is_some() {
                return;
            }
            let (topic, stamp, data) = m.record_parts();
            let ns = stamp_ns(stamp);
            seq[topic] = seq[topic].wrapping_add(1);
            match w.write(topic, seq[topic], ns, ns, &data) {
                Ok(()) => messages += 1,
                Err(e) => err = Some(e),
            }
        });
        if let Some(e) = err.take() {
            return Err(e);
        }
    }
    w.finish()?;
    let c = &engine.counters;
    Ok(RunReport {
        simulated_s: engine.sim.time(),
        ticks: c.ticks,
        messages,
        commands_applied: c.accepted_commands,
        commands_rejected: c.rejected_speed + c.rejected_torque,
        solver_failures: c.solver_failures,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `resim` prints these texts after the bag's name.
    #[test]
    fn a_recording_without_commands_says_why() {
        assert_eq!(commands_of(&[]).unwrap_err().to_string(), "the recording holds no messages");
        let m = BagMessage {
            topic: "/diagnostics".into(),
            schema_name: "diagnostic_msgs/msg/DiagnosticArray".into(),
            log_time: 5,
            publish_time: 5,
            data: vec![],
        };
        assert_eq!(
            commands_of(&[m]).unwrap_err().to_string(),
            "the recording has no cmd/input_speed or cmd/input_torque topic"
        );
    }
}
