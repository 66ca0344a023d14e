//! The node's topic table: every topic the node publishes or subscribes to, with its
//! type and the QoS it is offered with. It is the one source of these facts: the node
//! creates its DDS endpoints from it, the recorder and `resim` declare their MCAP
//! channels from it, and `metadata.yaml`'s `offered_qos_profiles` are written from it.

use crate::RosMessage;

/// History depth of every topic the node offers. With the patched rustdds a KEEP_LAST
/// writer keeps this many samples for repair and never blocks, so a reader that stops
/// acknowledging loses reliable delivery of whatever is older than this: 1 s of the
/// 1 kHz scalar topics, 10 s of the 100 Hz waveform at the defaults. 100 (0.1 s of
/// scalars) was too little: a Python subscriber on a loaded 2-core machine fell that far
/// behind now and then and lost 0.3–1 s of scalars. Cost: the writers hold up to this
/// many serialised samples, ~17 MB for the waveform blocks.
pub const HISTORY_DEPTH: u32 = 1000;

/// DDS reliability of a topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    /// RELIABLE: lost samples are repaired from the writer's history.
    Reliable,
    /// BEST_EFFORT: lost samples stay lost (rclcpp's `SensorDataQoS`).
    BestEffort,
}

/// DDS durability of a topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    /// VOLATILE: a reader gets what is written after it matched.
    Volatile,
    /// TRANSIENT_LOCAL: a reader that matches late also gets the writer's history
    /// (`/tf_static`, latched topics).
    TransientLocal,
}

/// The QoS a topic is offered with: keep last `depth`, automatic liveliness, no deadline
/// or lifespan (rclcpp's defaults but for the reliability, durability and depth).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Reliable or best effort.
    pub reliability: Reliability,
    /// KEEP_LAST history depth, samples.
    pub depth: u32,
    /// Volatile (all the node's topics but `/tf_static`) or transient local.
    pub durability: Durability,
}

impl Qos {
    /// Reliable, keep last [`HISTORY_DEPTH`]: the node's default.
    pub const RELIABLE: Qos =
        Qos { reliability: Reliability::Reliable, depth: HISTORY_DEPTH, durability: Durability::Volatile };
    /// Best effort, keep last [`HISTORY_DEPTH`] (`scalar_qos: best_effort`).
    pub const BEST_EFFORT: Qos =
        Qos { reliability: Reliability::BestEffort, depth: HISTORY_DEPTH, durability: Durability::Volatile };
    /// rclcpp's `ClockQoS` (best effort, keep last 1), which `/clock` is subscribed with:
    /// a best-effort reader matches both the best-effort `/clock` of `ros2 bag play
    /// --clock` and a reliable one (DDS: a reader may ask less than a writer offers).
    pub const CLOCK: Qos = Qos { reliability: Reliability::BestEffort, depth: 1, durability: Durability::Volatile };
    /// tf2_ros' static-transform QoS (`StaticBroadcasterQoS`): reliable, transient
    /// local, keep last 1 — one message holds every static transform of a publisher.
    pub const TF_STATIC: Qos =
        Qos { reliability: Reliability::Reliable, depth: 1, durability: Durability::TransientLocal };

    /// rosbag2's `offered_qos_profiles` YAML for this QoS in the version-9 form Jazzy's
    /// recorder writes into MCAP channel metadata (enums by name: `keep_last`,
    /// `reliable`/`best_effort`, `volatile`/`transient_local`, `automatic`; durations as
    /// sec/nsec; rosbag2_storage `qos.cpp`). The file's `rosbag2` metadata record says
    /// version 9, so rosbag2 parses the names.
    pub fn offered_qos_profiles(&self) -> String {
        let reliability = match self.reliability {
            Reliability::Reliable => "reliable",
            Reliability::BestEffort => "best_effort",
        };
        let durability = match self.durability {
            Durability::TransientLocal => "transient_local",
            Durability::Volatile => "volatile",
        };
        format!(
            "- history: keep_last\n  depth: {}\n  reliability: {reliability}\n  durability: {durability}\n  deadline:\n    sec: 0\n    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: automatic\n  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n  avoid_ros_namespace_conventions: false\n",
            self.depth
        )
    }

    /// The QoS of the first profile of an `offered_qos_profiles` text, with its enums by
    /// name (version 9, [`Self::offered_qos_profiles`]) or as integers (older rosbag2
    /// and earlier recordings of this node), or None if it names no reliability and depth.
    pub fn from_offered_qos_profiles(text: &str) -> Option<Qos> {
        let field = |key: &str| {
            text.lines()
                .map(|l| l.trim_start_matches(['-', ' ']))
                .find_map(|l| l.strip_prefix(key).map(|v| v.trim().to_string()))
        };
        let reliability = match field("reliability:")?.as_str() {
            "1" | "reliable" => Reliability::Reliable,
            "2" | "best_effort" => Reliability::BestEffort,
            _ => return None,
        };
        let durability = match field("durability:").as_deref() {
            Some("1" | "transient_local") => Durability::TransientLocal,
            _ => Durability::Volatile,
        };
        Some(Qos { reliability, depth: field("depth:")?.parse().ok()?, durability })
    }
}

/// One topic of the table, as recorded.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicSpec {
    /// ROS topic name, e.g. `/hypoid_dynamics/mesh_force`.
    pub topic: String,
    /// `pkg/msg/Type`.
    pub schema_name: String,
    /// `ros2msg` schema text.
    pub schema: String,
    /// REP-2016 `RIHS01_…` hash of the type ("" if unknown), recorded as the channel's
    /// `topic_type_hash` metadata as rosbag2 (Jazzy) does.
    pub type_hash: String,
    /// The QoS the node offers (or subscribes with).
    pub qos: Qos,
}

impl TopicSpec {
    /// The topic `topic` of message type `M`, offered reliable.
    pub fn of<M: RosMessage>(topic: &str) -> TopicSpec {
        TopicSpec {
            topic: topic.into(),
            schema_name: format!("{}/msg/{}", M::PACKAGE, M::NAME),
            schema: M::SCHEMA.into(),
            type_hash: M::TYPE_HASH.into(),
            qos: Qos::RELIABLE,
        }
    }

    /// The same topic offered with `qos`.
    pub fn with_qos(self, qos: Qos) -> TopicSpec {
        TopicSpec { qos, ..self }
    }

    /// The ROS package and type name of the topic's type (`hypoid_msgs`, `MeshForce`).
    pub fn type_parts(&self) -> (&str, &str) {
        let mut it = self.schema_name.split('/');
        let package = it.next().unwrap_or("");
        let name = it.next_back().unwrap_or("");
        (package, name)
    }
}

/// The node's topic table, in the engine's output order: the seven outputs (mesh force,
/// pinion and gear bearing forces, transmission error, waveform, /diagnostics,
/// /tf_static), then
/// each sensor's waveform and levels, then the command topics and /clock
/// ([`command_topics`]). `resolve` turns `~/x` and `/x` names into the recorded ones;
/// `scalar_qos` is the QoS of the four 1 kHz scalar topics.
pub fn topic_table(resolve: impl Fn(&str) -> String, sensors: &[String], scalar_qos: Qos) -> Vec<TopicSpec> {
    use crate::{diagnostic_msgs, geometry_msgs, hypoid_msgs, rosgraph_msgs, std_msgs, tf2_msgs};
    let scalar = |t: TopicSpec| t.with_qos(scalar_qos);
    let mut t = vec![
        scalar(TopicSpec::of::<hypoid_msgs::MeshForce>(&resolve("~/mesh_force"))),
        scalar(TopicSpec::of::<geometry_msgs::WrenchStamped>(&resolve("~/pinion_bearing_force"))),
        scalar(TopicSpec::of::<geometry_msgs::WrenchStamped>(&resolve("~/gear_bearing_force"))),
        scalar(TopicSpec::of::<hypoid_msgs::TransmissionError>(&resolve("~/transmission_error"))),
        TopicSpec::of::<hypoid_msgs::DynamicsWaveform>(&resolve("~/waveform")),
        TopicSpec::of::<diagnostic_msgs::DiagnosticArray>(&resolve("/diagnostics")),
        TopicSpec::of::<tf2_msgs::TFMessage>(&resolve("/tf_static")).with_qos(Qos::TF_STATIC),
    ];
    for name in sensors {
        t.push(TopicSpec::of::<hypoid_msgs::SensorWaveform>(&resolve(&format!("~/sensors/{name}/waveform"))));
        t.push(TopicSpec::of::<hypoid_msgs::SensorLevels>(&resolve(&format!("~/sensors/{name}/levels"))));
    }
    t.push(TopicSpec::of::<std_msgs::Float64>(&resolve("~/cmd/input_speed")));
    t.push(TopicSpec::of::<std_msgs::Float64>(&resolve("~/cmd/input_torque")));
    t.push(TopicSpec::of::<rosgraph_msgs::Clock>(&resolve("/clock")).with_qos(Qos::CLOCK));
    t
}

/// Number of output topics before the sensors' in [`topic_table`].
pub const MODEL_OUTPUTS: usize = 7;

/// Topic-table index of sensor `i`'s waveform; its levels follow it.
pub const fn sensor_topic(i: usize) -> usize {
    MODEL_OUTPUTS + 2 * i
}

/// Indices in [`topic_table`] of `cmd/input_speed`, `cmd/input_torque` and `/clock`
/// with `sensors` sensors.
pub const fn command_topics(sensors: usize) -> (usize, usize, usize) {
    let base = sensor_topic(sensors);
    (base, base + 1, base + 2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_topics_carry_the_asked_qos_and_the_rest_their_own() {
        let t = topic_table(|n| n.replace("~/", "/n/"), &["acc".into()], Qos::BEST_EFFORT);
        assert_eq!(t.len(), MODEL_OUTPUTS + 2 + 3);
        assert!(t[..4].iter().all(|s| s.qos == Qos::BEST_EFFORT));
        let own = |s: &TopicSpec| match s.topic.as_str() {
            "/clock" => Qos::CLOCK,
            "/tf_static" => Qos::TF_STATIC,
            _ => Qos::RELIABLE,
        };
        assert!(t[4..].iter().all(|s| s.qos == own(s)));
        assert!(Qos::TF_STATIC.offered_qos_profiles().contains("durability: transient_local\n"));
        let old = "- history: 1\n  depth: 100\n  reliability: 2\n  durability: 2\n";
        assert_eq!(Qos::from_offered_qos_profiles(old), Some(Qos { depth: 100, ..Qos::BEST_EFFORT }));
        assert_eq!(t[sensor_topic(0)].topic, "/n/sensors/acc/waveform");
        assert_eq!(t[command_topics(1).2].topic, "/clock");
        assert_eq!(t[0].type_parts(), ("hypoid_msgs", "MeshForce"));
        assert!(Qos::BEST_EFFORT.offered_qos_profiles().contains("reliability: best_effort\n"));
        assert!(Qos::RELIABLE.offered_qos_profiles().contains("  depth: 1000\n"));
        for q in [Qos::RELIABLE, Qos::BEST_EFFORT, Qos::TF_STATIC, Qos { depth: 7, ..Qos::CLOCK }] {
            assert_eq!(Qos::from_offered_qos_profiles(&q.offered_qos_profiles()), Some(q));
        }
        assert_eq!(Qos::from_offered_qos_profiles("- history: keep_last\n  reliability: reliable\n"), None);
    }
}
