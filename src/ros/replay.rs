//! `hypoid_dynamics replay BAG`: publish a recording onto the ROS graph with its original
//! timing, like `ros2 bag play`.
//!
//! Every channel is written with its recorded DDS type name and its recorded CDR bytes,
//! so what peers receive is what was recorded. Messages of the types this package knows
//! (its own and the standard ones it uses) are decoded first, and a payload that does not
//! decode is skipped and counted rather than sent; other types are forwarded as raw CDR.
//! The writers belong to a ros2-client node (`hypoid_dynamics_replay` by default), so the
//! replayer is listed in `ros_discovery_info`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use log::{info, warn};
use ros2_client::{Context, NodeName, NodeOptions, QosProfile};

use super::bag::{self, decode, BagMessage};
use super::msgs::{diagnostic_msgs, geometry_msgs, hypoid_msgs, rosgraph_msgs, std_msgs, RosMessage};
use super::recorder::cdr_payload;

/// Raw CDR body (after the 4-byte encapsulation header).
struct Raw(Vec<u8>);

struct RawAdapter;

impl rustdds::no_key::SerializerAdapter<Raw> for RawAdapter {
    type Error = std::io::Error;
    fn output_encoding() -> rustdds::RepresentationIdentifier {
        rustdds::RepresentationIdentifier::CDR_LE
    }
    fn to_bytes(value: &Raw) -> Result<bytes::Bytes, Self::Error> {
        Ok(bytes::Bytes::copy_from_slice(&value.0))
    }
}

/// Replay settings.
#[derive(Debug, Clone)]
pub struct ReplayConfig {
    pub rate: f64,
    pub repeat: bool,
    /// Only these topics (all when empty).
    pub topics: Vec<String>,
    /// Publish /clock (rosgraph_msgs/Clock) from the recording's time, at ≥ 100 Hz.
    pub clock: bool,
    pub node_name: String,
    pub domain: u16,
    pub localhost_only: bool,
}

/// `pkg/msg/Type` → the DDS type name ROS 2 uses, `pkg::msg::dds_::Type_`.
pub fn dds_type_name(schema: &str) -> String {
    let parts: Vec<&str> = schema.split('/').collect();
    match parts.as_slice() {
        [pkg, "msg", ty] => format!("{pkg}::msg::dds_::{ty}_"),
        [pkg, ty] => format!("{pkg}::msg::dds_::{ty}_"),
        _ => schema.to_string(),
    }
}

fn known<M: RosMessage>() -> String {
    format!("{}/msg/{}", M::PACKAGE, M::NAME)
}

/// Some(check) for the types this package knows.
fn check_known(schema: &str, data: &[u8]) -> Option<Result<(), String>> {
    macro_rules! try_types {
        ($($t:ty),*) => {
            $(if schema == known::<$t>() { return Some(decode::<$t>(data).map(|_| ())); })*
        };
    }
    try_types!(
        std_msgs::Float64,
        hypoid_msgs::MeshForce,
        hypoid_msgs::TransmissionError,
        hypoid_msgs::DynamicsWaveform,
        geometry_msgs::WrenchStamped,
        diagnostic_msgs::DiagnosticArray,
        rosgraph_msgs::Clock
    );
    None
}

/// Replay until done (or forever with `repeat`), stopping early when `stop` is set.
pub fn run(path: &std::path::Path, cfg: &ReplayConfig, stop: &Arc<AtomicBool>) -> Result<u64, String> {
    let (mut msgs, channels, _) = bag::read(path, true).map_err(|e| e.to_string())?;
    if !cfg.topics.is_empty() {
        msgs.retain(|m| cfg.topics.contains(&m.topic));
    }
    msgs.sort_by_key(|m| m.log_time);
    if msgs.is_empty() {
        return Err(format!("{}: no messages to replay", path.display()));
    }
    let mut builder = rustdds::DomainParticipantBuilder::new(cfg.domain);
    if cfg.localhost_only {
        builder = builder.with_only_networks([std::net::IpAddr::from([127, 0, 0, 1])]);
    }
    let participant = builder.build().map_err(|e| format!("DDS participant: {e:?}"))?;
    let context = Context::from_domain_participant(participant.clone()).map_err(|e| format!("DDS: {e:?}"))?;
    let mut node = context
        .new_node(
            NodeName::new("/", &cfg.node_name).map_err(|e| format!("node name: {e:?}"))?,
            NodeOptions::new().enable_rosout(false),
        )
        .map_err(|e| format!("node: {e:?}"))?;
    let spinner = node.spinner().map_err(|e| format!("spinner: {e:?}"))?;
    let spin = std::thread::spawn(move || {
        let _ = futures::executor::block_on(spinner.spin());
    });
    let qos: rustdds::QosPolicies =
        (&QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 10 })).into();
    let publisher = participant.create_publisher(&qos).map_err(|e| format!("publisher: {e:?}"))?;
    let mut writers = std::collections::BTreeMap::new();
    let mut topics: Vec<String> =
        channels.by_topic.keys().filter(|t| msgs.iter().any(|m| &m.topic == *t)).cloned().collect();
    if cfg.clock && !topics.iter().any(|t| t == "/clock") {
        topics.push("/clock".into());
    }
    for t in &topics {
        let ty = if t == "/clock" && !channels.by_topic.contains_key(t) {
            dds_type_name(&known::<rosgraph_msgs::Clock>())
        } else {
            dds_type_name(&channels.by_topic[t].0)
        };
        let topic = participant
            .create_topic(format!("rt{t}"), ty, &qos, rustdds::TopicKind::NoKey)
            .map_err(|e| format!("topic {t}: {e:?}"))?;
        let w = publisher
            .create_datawriter_no_key::<Raw, RawAdapter>(&topic, None)
            .map_err(|e| format!("writer {t}: {e:?}"))?;
        writers.insert(t.clone(), w);
    }
    // Give peers a moment to match before the first message.
    std::thread::sleep(Duration::from_millis(500));
    let t0 = msgs[0].log_time;
    let mut sent = 0u64;
    let mut skipped = 0u64;
    let mut last_clock: Option<u64> = None;
    loop {
        let start = Instant::now();
        for m in &msgs {
            if stop.load(Ordering::Relaxed) {
                break;
            }
            let due = Duration::from_secs_f64((m.log_time - t0) as f64 * 1e-9 / cfg.rate);
            let now = start.elapsed();
            if due > now {
                std::thread::sleep(due - now);
            }
            if cfg.clock && last_clock.is_none_or(|c| m.log_time >= c + 10_000_000) {
                last_clock = Some(m.log_time);
                let c = rosgraph_msgs::Clock {
                    clock: super::msgs::builtin_interfaces::Time::from_secs(m.log_time as f64 * 1e-9),
                };
                if let Some(w) = writers.get("/clock") {
                    let _ = w.write(Raw(cdr_payload(&c)[4..].to_vec()), None);
                }
            }
            if !publish(m, &writers, &mut skipped) {
                continue;
            }
            sent += 1;
        }
        if !cfg.repeat || stop.load(Ordering::Relaxed) {
            break;
        }
    }
    info!("replayed {sent} messages ({skipped} skipped as undecodable)");
    drop(writers);
    drop(node);
    let _ = spin.join();
    Ok(sent)
}

fn publish(
    m: &BagMessage,
    writers: &std::collections::BTreeMap<String, rustdds::no_key::DataWriter<Raw, RawAdapter>>,
    skipped: &mut u64,
) -> bool {
    if m.data.len() < 4 || m.data[1] != 1 {
        *skipped += 1;
        warn!("{}: skipping a message that is not little-endian CDR", m.topic);
        return false;
    }
    if let Some(Err(e)) = check_known(&m.schema_name, &m.data) {
        *skipped += 1;
        warn!("{}: skipping an undecodable {} message: {e}", m.topic, m.schema_name);
        return false;
    }
    match writers.get(&m.topic) {
        Some(w) => w.write(Raw(m.data[4..].to_vec()), None).is_ok(),
        None => false,
    }
}
