//! `hypoid_dynamics replay BAG`: publish a recording onto the ROS graph with its original
//! timing, like `ros2 bag play`.
//!
//! Every channel is written with its recorded DDS type name and its recorded CDR bytes,
//! so what peers receive is what was recorded. Messages of the types this package knows
//! (its own and the standard ones it uses) are decoded first, and a payload that does not
//! decode is skipped and counted rather than sent; other types are forwarded as raw CDR.
//! The writers belong to a ros2-client node (`hypoid_dynamics_replay` by default), so the
//! replayer is listed in `ros_discovery_info`.

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use log::{info, warn};
use ros2_client::{Context, NodeName, NodeOptions, QosProfile};

use super::wire::cdr_payload;
use hypoid_bag::bag::{decode, BagMessage};
use hypoid_messages::{diagnostic_msgs, geometry_msgs, hypoid_msgs, rosgraph_msgs, std_msgs, RosMessage};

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

/// History depth of the replay's writers of waveform blocks (DynamicsWaveform,
/// SensorWaveform: up to a few hundred KB each): 1 s of the node's 100 Hz blocks.
pub const REPLAY_DEPTH: usize = 100;

/// History depth of every other writer: the node's own depth (1 s of the 1 kHz
/// scalars), so a subscriber that falls behind or needs a repair after a lost datagram
/// under load keeps what it would have kept from the node.
pub const REPLAY_DEPTH_SMALL: usize = 1000;

/// The depth of a topic of type `ty` (`pkg/msg/Type`).
pub fn replay_depth(ty: &str) -> usize {
    if ty.ends_with("Waveform") {
        REPLAY_DEPTH
    } else {
        REPLAY_DEPTH_SMALL
    }
}

/// Why a replay could not start or go on.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// A bag that cannot be read (listing, summaries or messages).
    #[error(transparent)]
    Bag(#[from] hypoid_bag::bag::BagError),
    #[error("{}: no messages to replay", .0.display())]
    /// The bag holds no messages to replay.
    Empty(std::path::PathBuf),
    /// A DDS entity that could not be created: which one, and the error.
    #[error("{what}: {detail}")]
    Dds {
        /// The entity that failed.
        what: String,
        /// rustdds' error.
        detail: String,
    },
}

/// A payload that does not decode as the type its channel names.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
struct Undecodable(hypoid_bag::bag::DecodeError);

fn dds<E: std::fmt::Debug>(what: impl Into<String>) -> impl FnOnce(E) -> ReplayError {
    move |e| ReplayError::Dds { what: what.into(), detail: format!("{e:?}") }
}

/// Replay settings.
#[derive(Debug, Clone)]
pub struct ReplayConfig {
    /// Playback speed factor (1: as recorded, 2: twice as fast).
    pub rate: f64,
    /// Start over at the end, until stopped.
    pub repeat: bool,
    /// Only these topics (all when empty).
    pub topics: Vec<String>,
    /// Publish /clock (rosgraph_msgs/Clock) from the recording's time, at ≥ 100 Hz.
    pub clock: bool,
    /// Name of the replaying node.
    pub node_name: String,
    /// Seconds between creating the publishers and the first message.
    pub delay: f64,
    /// DDS domain id.
    pub domain: u16,
    /// Keep discovery on this host.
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
fn check_known(schema: &str, data: &[u8]) -> Option<Result<(), Undecodable>> {
    macro_rules! try_types {
        ($($t:ty),*) => {
            $(if schema == known::<$t>() { return Some(decode::<$t>(data).map(|_| ()).map_err(Undecodable)); })*
        };
    }
    try_types!(
        std_msgs::Float64,
        hypoid_msgs::MeshForce,
        hypoid_msgs::TransmissionError,
        hypoid_msgs::DynamicsWaveform,
        hypoid_msgs::SensorWaveform,
        hypoid_msgs::SensorLevels,
        geometry_msgs::WrenchStamped,
        diagnostic_msgs::DiagnosticArray,
        rosgraph_msgs::Clock
    );
    None
}

/// Replay until done (or forever with `repeat`), stopping early when `stop` is set.
/// `path` is a bag directory (its files in split order) or one file. The messages
/// stream from the files as they are published: memory stays bounded by a chunk.
pub fn run(path: &std::path::Path, cfg: &ReplayConfig, stop: &Arc<AtomicBool>) -> Result<u64, ReplayError> {
    let bag = hypoid_bag::bag_dir::files(path)?;
    // Topics and types up front, from each file's summary: the writers must exist (and
    // peers match them) before the first message. A damaged file fails here, before DDS.
    let mut types: std::collections::BTreeMap<String, String> = std::collections::BTreeMap::new();
    let mut total = 0usize;
    for f in &bag.files {
        let i = hypoid_bag::bag_info::file_info(f)?;
        for (t, ty, n, _) in i.topics {
            if n > 0 && (cfg.topics.is_empty() || cfg.topics.contains(&t)) {
                types.entry(t).or_insert(ty);
                total += n;
            }
        }
    }
    if total == 0 {
        return Err(ReplayError::Empty(path.to_path_buf()));
    }
    let mut builder = rustdds::DomainParticipantBuilder::new(cfg.domain);
    if cfg.localhost_only {
        builder = builder.with_only_networks([std::net::IpAddr::from([127, 0, 0, 1])]);
    }
    let participant = builder.build().map_err(dds("DDS participant"))?;
    let context = Context::from_domain_participant(participant.clone()).map_err(dds("DDS"))?;
    let mut node = context
        .new_node(
            NodeName::new("/", &cfg.node_name).map_err(dds("node name"))?,
            NodeOptions::new().enable_rosout(false),
        )
        .map_err(dds("node"))?;
    let spinner = node.spinner().map_err(dds("spinner"))?;
    let spin = std::thread::spawn(move || {
        let _ = futures::executor::block_on(spinner.spin());
    });
    // With keep-last writers that never block, a reader further behind than the depth
    // loses samples: 10 (0.01 s of 1 kHz scalars) was little on a loaded machine, and
    // 100 for every topic lost a quarter of a run-up's mesh_force to a Cyclone peer once
    // in 18 runs under load. The writers hold `depth` samples whatever their size, and
    // 1000 waveform blocks of 200 KB would make replay hold 220 MB: so the node's 1000
    // for the small messages, 100 for the waveform blocks ([`replay_depth`]).
    let qos_of = |depth: usize| -> rustdds::QosPolicies {
        (&QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: depth as _ })).into()
    };
    let publisher = participant.create_publisher(&qos_of(REPLAY_DEPTH)).map_err(dds("publisher"))?;
    let mut writers = std::collections::BTreeMap::new();
    if cfg.clock && !types.contains_key("/clock") {
        types.insert("/clock".into(), known::<rosgraph_msgs::Clock>());
    }
    for (t, ty) in &types {
        let qos = qos_of(replay_depth(ty));
        let topic = participant
            .create_topic(format!("rt{t}"), dds_type_name(ty), &qos, rustdds::TopicKind::NoKey)
            .map_err(dds(format!("topic {t}")))?;
        let w = publisher
            .create_datawriter_no_key::<Raw, RawAdapter>(&topic, Some(qos))
            .map_err(dds(format!("writer {t}")))?;
        writers.insert(t.clone(), w);
    }
    // Give peers a moment to match before the first message (`--delay`).
    std::thread::sleep(Duration::from_secs_f64(cfg.delay));
    let mut sent = 0u64;
    let mut skipped = 0u64;
    let r = (|| -> Result<(), ReplayError> {
        loop {
            let start = Instant::now();
            let mut t0: Option<u64> = None;
            let mut last_clock: Option<u64> = None;
            for f in &bag.files {
                let opts = hypoid_bag::bag_stream::ScanOptions { strict: true, messages: true };
                hypoid_bag::bag_stream::scan_file(f, opts, |ev| {
                    if stop.load(Ordering::Relaxed) {
                        return ControlFlow::Break(());
                    }
                    let hypoid_bag::bag_stream::Event::Message { msg: m, .. } = ev else {
                        return ControlFlow::Continue(());
                    };
                    if !cfg.topics.is_empty() && !cfg.topics.contains(&m.topic) {
                        return ControlFlow::Continue(());
                    }
                    let t0 = *t0.get_or_insert(m.log_time);
                    let due = Duration::from_secs_f64(m.log_time.saturating_sub(t0) as f64 * 1e-9 / cfg.rate);
                    let now = start.elapsed();
                    if due > now {
                        std::thread::sleep(due - now);
                    }
                    if cfg.clock && last_clock.is_none_or(|c| m.log_time >= c + 10_000_000) {
                        last_clock = Some(m.log_time);
                        let c = rosgraph_msgs::Clock {
                            clock: hypoid_messages::builtin_interfaces::Time::from_secs(m.log_time as f64 * 1e-9),
                        };
                        if let Some(w) = writers.get("/clock") {
                            let _ = w.write(Raw(cdr_payload(&c)[4..].to_vec()), None);
                        }
                    }
                    if publish(&m, &writers, &mut skipped) {
                        sent += 1;
                    }
                    ControlFlow::Continue(())
                })?;
                if stop.load(Ordering::Relaxed) {
                    return Ok(());
                }
            }
            if !cfg.repeat {
                return Ok(());
            }
        }
    })();
    info!("replayed {sent} messages ({skipped} skipped as undecodable)");
    drop(writers);
    drop(node);
    let _ = spin.join();
    r.map(|()| sent)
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
