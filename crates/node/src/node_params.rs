//! The node's own parameters (rates, limits, recording, start-up operating point), read
//! from the same flat map as the model's, and the merge of defaults, params files and
//! `-p` overrides that ROS 2 does at start-up.

pub use hypoid_bag::Compression;
use hypoid_config::{self as config, ConfigError, ParamMap, Reader};
use hypoid_model::dynamics::ModelKind;
use hypoid_model::integrator::StepControl;
use hypoid_model::params::ModelParams;

/// Command limits (may change at run time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// |pinion speed| limit, rad/s.
    pub max_speed: f64,
    /// Pinion torque limit, N·m (commands must be in [−max_torque, max_torque]; < 0 is coast).
    pub max_torque: f64,
    /// Pinion acceleration limit, rad/s².
    pub max_acceleration: f64,
}

/// Everything the node needs, validated.
#[derive(Debug, Clone)]
pub struct NodeParams {
    /// Rate of ticks and scalar messages, Hz.
    pub publish_rate_hz: f64,
    /// Waveform sample rate of the model, Hz.
    pub sample_rate_hz: f64,
    /// Take time from `/clock` rather than the system clock.
    pub use_sim_time: bool,
    /// Which physics the model runs (`model`: LTI, NLTI or NLTV).
    pub kind: ModelKind,
    /// Initial pinion speed, rad/s.
    pub initial_speed: f64,
    /// Initial pinion torque, N·m.
    pub initial_torque: f64,
    /// Limits on speed and torque commands.
    pub limits: Limits,
    /// The highest limits the model is valid for ([`Limits::validity`]).
    pub limit_bounds: Limits,
    /// Record to a bag from the start (`record.enabled`).
    pub record_enabled: bool,
    /// Bag directory for recordings (`record.path`).
    pub record_path: String,
    /// Chunk compression of recordings (`record.compression`, `record.compression_level`).
    pub record_compression: Compression,
    /// Split recordings at this many bytes (0: never).
    pub record_max_bytes: u64,
    /// Split recordings after this many seconds (0: never).
    pub record_max_duration: f64,
    /// Waveform samples per published block (`waveform_block_size`).
    pub waveform_block: usize,
    /// SCHED_FIFO priority of the tick loop, 0 for normal scheduling.
    pub realtime_priority: i32,
    /// The QoS of the four scalar output topics (`scalar_qos`: reliable, or best effort
    /// as rclcpp's sensor-data QoS).
    pub scalar_qos: hypoid_messages::topics::Qos,
    /// How often the publisher thread wakes to write what the loop queued, s (0: at
    /// every tick).
    pub publish_batch_period: f64,
    /// The solver's step control.
    pub control: StepControl,
    /// The gear pair's model parameters.
    pub model: ModelParams,
    /// Frame-id prefix (`frames.prefix`; "" = the node's full name).
    pub frames_prefix: String,
    /// Parent frame of the gear set with its origin (m) and roll-pitch-yaw (rad) in it
    /// (`frames.base`, `frames.base_xyz`, `frames.base_rpy`; "" = none).
    pub frames_base: (String, [f64; 3], [f64; 3]),
    /// Virtual sensors (`sensors.*`; FRF files relative to the working directory, as
    /// `mesh.tables`), none by default.
    pub sensors: Vec<hypoid_sensors::SensorSpec>,
}

impl Limits {
    /// The highest command limits the model is valid for, with these rates and gear set
    /// (what `describe_parameters` reports as each limit's range):
    /// - speed: the mesh fundamental (pinion teeth × speed / 2π) at most a quarter of
    ///   `sample_rate_hz`, so the waveform holds at least 4 samples a mesh cycle and its
    ///   second harmonic stays below Nyquist;
    /// - torque: twice the highest tabulated mesh level (km and the LTE are extrapolated
    ///   beyond the table; further than that they are a guess);
    /// - acceleration: the whole speed range within one tick, no faster.
    pub fn validity(sample_rate_hz: f64, publish_rate_hz: f64, model: &ModelParams) -> Limits {
        let teeth = model.blank.pinion_teeth.max(1) as f64;
        let max_speed = std::f64::consts::TAU * sample_rate_hz / 4.0 / teeth;
        let top = model.mesh.levels.iter().map(|l| l.torque.abs()).fold(0.0, f64::max);
        Limits { max_speed, max_torque: 2.0 * top, max_acceleration: max_speed * publish_rate_hz }
    }

    /// The limit `name` (`limits.max_speed`, ...) of these limits.
    pub fn get(&self, name: &str) -> Option<f64> {
        match name {
            "limits.max_speed" => Some(self.max_speed),
            "limits.max_torque" => Some(self.max_torque),
            "limits.max_acceleration" => Some(self.max_acceleration),
            _ => None,
        }
    }
}

/// Parameters that may change while the node runs; the others need a restart.
pub const RUNTIME_SETTABLE: [&str; 3] = ["limits.max_speed", "limits.max_torque", "limits.max_acceleration"];

/// Where the limits' bounds come from, in words ([`Limits::validity`]).
pub const LIMIT_BASIS: &str = "speed: mesh frequency ≤ sample_rate_hz/4; torque: ≤ 2 × the highest mesh level; \
                               acceleration: the speed range in one tick";

/// A number for a message: as written when ordinary, in short scientific form when huge
/// or tiny (1e300 would otherwise print as 301 digits).
pub fn short(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-3..1e7).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:.4e}")
    }
}

fn invalid(key: &str, problem: String) -> ConfigError {
    ConfigError::Invalid { key: key.into(), problem }
}

impl NodeParams {
    /// Read and validate the node's parameters from a parameter map.
    pub fn from_map(map: &ParamMap) -> Result<NodeParams, ConfigError> {
        let r = Reader::new(map);
        let publish_rate_hz = r.positive("publish_rate_hz")?;
        let sample_rate_hz = r.positive("sample_rate_hz")?;
        if publish_rate_hz > 10_000.0 {
            return Err(invalid("publish_rate_hz", format!("at most 10000 Hz, got {publish_rate_hz}")));
        }
        if sample_rate_hz > 1.0e6 {
            return Err(invalid("sample_rate_hz", format!("at most 1e6 Hz, got {sample_rate_hz}")));
        }
        let limits = Limits {
            max_speed: r.positive("limits.max_speed")?,
            max_torque: r.positive("limits.max_torque")?,
            max_acceleration: r.positive("limits.max_acceleration")?,
        };
        let model = config::model_params(map)?;
        let limit_bounds = Limits::validity(sample_rate_hz, publish_rate_hz, &model);
        for name in RUNTIME_SETTABLE {
            let (v, bound) = (limits.get(name).unwrap_or(0.0), limit_bounds.get(name).unwrap_or(0.0));
            if v > bound {
                return Err(invalid(
                    name,
                    format!("at most {} (the model's range: {}), got {}", short(bound), LIMIT_BASIS, short(v)),
                ));
            }
        }
        let initial_speed = r.f64("initial_speed")?;
        if initial_speed.abs() > limits.max_speed {
            return Err(invalid(
                "initial_speed",
                format!("|{initial_speed}| exceeds limits.max_speed {}", limits.max_speed),
            ));
        }
        let initial_torque = r.f64("initial_torque")?;
        if !initial_torque.is_finite() || initial_torque.abs() > limits.max_torque {
            return Err(invalid(
                "initial_torque",
                format!("|{initial_torque}| exceeds limits.max_torque {}", limits.max_torque),
            ));
        }
        let record_compression = match r.string("record.compression")? {
            "zstd" => Compression::Zstd(r.int_in("record.compression_level", -7..=19)? as i32),
            "lz4" => Compression::Lz4(r.int_in("record.compression_level", -7..=12)?.max(0) as u32),
            "none" => Compression::None,
            other => return Err(invalid("record.compression", format!("must be zstd, lz4 or none, got `{other}`"))),
        };
        let waveform_block = r.int_in("waveform_block_size", 1..=65536)? as usize;
        let realtime_priority = r.int_in("realtime_priority", 0..=99)? as i32;
        let scalar_qos = match r.string("scalar_qos")? {
            "reliable" => hypoid_messages::topics::Qos::RELIABLE,
            "best_effort" => hypoid_messages::topics::Qos::BEST_EFFORT,
            other => return Err(invalid("scalar_qos", format!("must be reliable or best_effort, got `{other}`"))),
        };
        let publish_batch_period = r.non_negative("publish_batch_period")?;
        if publish_batch_period > 0.1 {
            return Err(invalid(
                "publish_batch_period",
                format!("at most 0.1 s (it delays every message by up to that), got {publish_batch_period}"),
            ));
        }
        let three = |key: &str| -> Result<[f64; 3], ConfigError> {
            let v = r.f64_array(key)?;
            <[f64; 3]>::try_from(v.as_slice())
                .map_err(|_| invalid(key, format!("must be 3 numbers [x, y, z], got {}", v.len())))
        };
        let frames_base = (r.string("frames.base")?.to_string(), three("frames.base_xyz")?, three("frames.base_rpy")?);
        Ok(NodeParams {
            frames_prefix: r.string("frames.prefix")?.to_string(),
            frames_base,
            publish_batch_period,
            realtime_priority,
            scalar_qos,
            publish_rate_hz,
            sample_rate_hz,
            use_sim_time: r.bool("use_sim_time")?,
            kind: config::model_kind(map)?,
            initial_speed,
            initial_torque,
            limits,
            record_enabled: r.bool("record.enabled")?,
            record_path: r.string("record.path")?.to_string(),
            record_compression,
            record_max_bytes: r.int_in("record.max_bytes", 0..=i64::MAX)? as u64,
            record_max_duration: r.non_negative("record.max_duration")?,
            waveform_block,
            control: config::step_control(map)?,
            model,
            limit_bounds,
            sensors: config::sensor_specs(map, None)?,
        })
    }
}

impl NodeParams {
    /// Names of the sensors, in order (their topics follow the outputs in the topic
    /// table).
    pub fn sensor_names(&self) -> Vec<String> {
        self.sensors.iter().map(|s| s.name.clone()).collect()
    }

    /// The model's start: initial operating point, sample rate and solver settings.
    pub fn sim_config(&self) -> hypoid_model::simulator::SimConfig {
        hypoid_model::simulator::SimConfig {
            kind: self.kind,
            torque: self.initial_torque,
            speed: self.initial_speed,
            sample_rate: self.sample_rate_hz,
            control: self.control,
        }
    }
}

/// The parameters after the merge, and what a shared section gave that the node does not
/// have.
#[derive(Debug, Clone)]
pub struct MergedParams {
    /// Defaults, params files, overrides.
    pub map: ParamMap,
    /// (key, file) for each key of a wildcard section (`/**`, `/*`, ...) that is not a
    /// parameter of the node: ignored, as rclcpp ignores overrides of undeclared
    /// parameters, so one params file can serve several nodes.
    pub ignored: Vec<(String, String)>,
}

/// Defaults, then each params file (its sections that apply to the node `fqn`, wildcard
/// ones first: [`config::params_sections`]), then `-p` overrides. Unknown keys are an
/// error in the node's own sections and in `-p`, and ignored in wildcard sections.
pub fn merged_map(
    files: &[std::path::PathBuf],
    overrides: &[(String, String)],
    fqn: &str,
) -> Result<MergedParams, ConfigError> {
    let mut map = config::default_map();
    let mut ignored = vec![];
    for f in files {
        let name = f.display().to_string();
        let text = std::fs::read_to_string(f)
            .map_err(|e| ConfigError::Layout { source_name: name.clone(), message: format!("cannot read: {e}") })?;
        let mut sections = config::params_sections(&text, &name, fqn)?;
        let unknown = config::take_unknown(&map, &mut sections.wildcard);
        ignored.extend(unknown.into_iter().map(|k| (k, name.clone())));
        config::merge_into(&mut map, sections.wildcard)?;
        config::merge_into(&mut map, sections.named)?;
    }
    for (k, v) in overrides {
        if !map.contains_key(k) {
            return Err(ConfigError::Unknown { key: k.clone() });
        }
        let value = config::parse_override_value(k, v)?;
        map.insert(k.clone(), value);
    }
    Ok(MergedParams { map, ignored })
}

#[cfg(test)]
mod tests {
    use super::*;
    use hypoid_config::ParamValue;

    fn file(name: &str, text: &str) -> std::path::PathBuf {
        let p = std::env::temp_dir().join(format!("hypoid_node_params_{}_{name}", std::process::id()));
        std::fs::write(&p, text).expect("write tmp params file");
        p
    }

    /// One params file for a whole launch: `/**` keys of other nodes are ignored and
    /// listed; the node's own section stays strict; rcl's wildcards match by token.
    #[test]
    fn a_shared_params_file_serves_several_nodes() {
        let shared = file(
            "shared.yaml",
            "/**:\n  ros__parameters:\n    camera_fps: 30\n    publish_rate_hz: 500.0\n\
             /*/hypoid_dynamics:\n  ros__parameters:\n    sample_rate_hz: 12800.0\n\
             /other/*:\n  ros__parameters:\n    publish_rate_hz: 1.0\n",
        );
        let m = merged_map(std::slice::from_ref(&shared), &[], "/bench/hypoid_dynamics").expect("merges");
        assert_eq!(m.map.get("publish_rate_hz"), Some(&ParamValue::Double(500.0)));
        assert_eq!(m.map.get("sample_rate_hz"), Some(&ParamValue::Double(12800.0)), "/*/name matches /bench/name");
        assert_eq!(m.ignored, vec![("camera_fps".to_string(), shared.display().to_string())]);
        // `/*/hypoid_dynamics` needs one namespace token: not the root-namespace node.
        let root = merged_map(std::slice::from_ref(&shared), &[], "/hypoid_dynamics").expect("merges");
        assert_eq!(root.map.get("sample_rate_hz"), Some(&ParamValue::Double(25600.0)));
        let own = file("own.yaml", "/bench/hypoid_dynamics:\n  ros__parameters:\n    camera_fps: 30\n");
        let e = merged_map(&[own], &[], "/bench/hypoid_dynamics").err().map(|e| e.to_string());
        assert!(e.as_deref().is_some_and(|e| e.contains("camera_fps")), "the node's own section is strict: {e:?}");
        // A known key of the wrong type is an error wherever it is.
        let typed = file("typed.yaml", "/**:\n  ros__parameters:\n    publish_rate_hz: [1, 2]\n");
        let m = merged_map(&[typed], &[], "/hypoid_dynamics").expect("merges");
        assert!(NodeParams::from_map(&m.map).is_err());
    }

    fn with(key: &str, v: ParamValue) -> Result<NodeParams, ConfigError> {
        let mut m = config::default_map();
        m.insert(key.into(), v);
        NodeParams::from_map(&m)
    }

    #[test]
    fn the_publish_batch_period_is_bounded_and_named_when_wrong() {
        assert_eq!(NodeParams::from_map(&config::default_map()).map(|p| p.publish_batch_period).ok(), Some(0.010));
        assert!(with("publish_batch_period", ParamValue::Double(0.0)).is_ok());
        for bad in [-0.001, 0.2, f64::NAN, f64::INFINITY] {
            let e = with("publish_batch_period", ParamValue::Double(bad)).err().map(|e| e.to_string());
            assert!(e.as_deref().is_some_and(|e| e.contains("publish_batch_period")), "{bad}: {e:?}");
        }
    }
}
