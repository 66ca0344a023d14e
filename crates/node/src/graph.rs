//! Another node of this node's fully qualified name in the ROS graph.
//!
//! ROS 2 does not forbid it (rcl starts such a node and `ros2 node list` only warns),
//! but two nodes of one name publish interleaved streams on the same topics, and every
//! subscriber takes them for one. The node keeps running and says so loudly: an ERROR in
//! the log (at most every 10 s) and a WARN on /diagnostics while the twin is there.
//! Refusing to start would need a fixed wait for discovery at every start-up and would
//! still miss a twin started later; watching the graph all the time catches both orders.
//!
//! The graph is read as every ROS 2 tool reads it: `ros_discovery_info`
//! (rmw_dds_common/msg/ParticipantEntitiesInfo, reliable, transient local), one sample
//! per participant listing its nodes. A participant that ends cleanly withdraws its
//! entry; one that is killed never does, so an entry counts only while its
//! participant is still discovered (rustdds drops a participant whose lease expired,
//! and its writers with it): the warning ends within a lease of the twin's death.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use log::error;
use ros2_client::builtin_topics::ros_discovery;
use rustdds::{DomainParticipant, RTPSEntity, TopicKind};
use serde::Deserialize;

/// rmw_dds_common/msg/Gid (Jazzy: 16 bytes).
#[derive(Debug, Deserialize)]
struct Gid {
    data: [u8; 16],
}

/// rmw_dds_common/msg/NodeEntitiesInfo.
#[derive(Debug, Deserialize)]
struct NodeEntitiesInfo {
    node_namespace: String,
    node_name: String,
    #[allow(dead_code)]
    reader_gid_seq: Vec<Gid>,
    #[allow(dead_code)]
    writer_gid_seq: Vec<Gid>,
}

/// rmw_dds_common/msg/ParticipantEntitiesInfo.
#[derive(Debug, Deserialize)]
struct ParticipantEntitiesInfo {
    gid: Gid,
    node_entities_info_seq: Vec<NodeEntitiesInfo>,
}

/// Why the graph watch could not start.
#[derive(Debug, thiserror::Error)]
pub enum GraphError {
    /// Its topic or reader: what failed, and rustdds' error.
    #[error("ros_discovery_info {what}: {detail}")]
    Dds {
        /// The entity that failed (`topic` or `reader`).
        what: &'static str,
        /// rustdds' error.
        detail: String,
    },
    #[error("graph-watch thread: {0}")]
    /// The watching thread could not be spawned.
    Thread(#[source] std::io::Error),
}

/// Watches the graph on its own thread; `twin` is true while another participant
/// announces a node of our namespace and name.
pub struct TwinWatch {
    /// Set while another participant announces a node with our namespace and name.
    pub twin: Arc<AtomicBool>,
    /// Whether the watching thread has ended (for the node's watchdog).
    pub life: super::watchdog::Life,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl TwinWatch {
    /// Start watching `ros_discovery_info` on `dp` for a twin of node `name` in
    /// `namespace`.
    pub fn start(dp: &DomainParticipant, namespace: &str, name: &str) -> Result<TwinWatch, GraphError> {
        let qos: rustdds::QosPolicies = ros_discovery::QOS_SUB.clone();
        let topic = dp
            .create_topic(
                ros_discovery::TOPIC_NAME.to_string(),
                ros_discovery::TYPE_NAME.to_string(),
                &qos,
                TopicKind::NoKey,
            )
            .map_err(|e| GraphError::Dds { what: "topic", detail: format!("{e:?}") })?;
        let mut reader = dp
            .create_subscriber(&qos)
            .and_then(|s| s.create_datareader_no_key_cdr::<ParticipantEntitiesInfo>(&topic, Some(qos.clone())))
            .map_err(|e| GraphError::Dds { what: "reader", detail: format!("{e:?}") })?;
        let ours = dp.guid().to_bytes();
        let dp = dp.clone();
        let (ns, nm) = (namespace.to_string(), name.to_string());
        let fqn = if ns == "/" { format!("/{nm}") } else { format!("{ns}/{nm}") };
        let twin = Arc::new(AtomicBool::new(false));
        let stop = Arc::new(AtomicBool::new(false));
        let (tw, st) = (twin.clone(), stop.clone());
        let (guard, life) = super::watchdog::life();
        let thread = std::thread::Builder::new()
            .name("graph-watch".into())
            .spawn(move || {
                let _life = guard;
                // Which participants announce a twin, by gid.
                let mut with_twin: std::collections::BTreeSet<[u8; 16]> = Default::default();
                let mut last_log: Option<Instant> = None;
                let mut last_prune = Instant::now();
                while !st.load(Ordering::Relaxed) {
                    while let Ok(Some(s)) = reader.take_next_sample() {
                        let p = s.value();
                        if p.gid.data == ours {
                            continue;
                        }
                        let has = p.node_entities_info_seq.iter().any(|n| n.node_namespace == ns && n.node_name == nm);
                        if has {
                            with_twin.insert(p.gid.data);
                        } else {
                            with_twin.remove(&p.gid.data);
                        }
                    }
                    if !with_twin.is_empty() && last_prune.elapsed() >= Duration::from_secs(1) {
                        last_prune = Instant::now();
                        let alive = discovered_participants(&dp);
                        with_twin.retain(|gid| alive.contains(&gid_prefix(gid)));
                    }
                    let now = !with_twin.is_empty();
                    tw.store(now, Ordering::Relaxed);
                    if now && last_log.is_none_or(|t| t.elapsed() >= Duration::from_secs(10)) {
                        last_log = Some(Instant::now());
                        error!(
                            "another node named {fqn} is in the graph ({} other participant(s)): subscribers get both \
                             nodes' messages interleaved on the same topics; stop one or rename it (-r __node:=...)",
                            with_twin.len()
                        );
                    }
                    std::thread::sleep(Duration::from_millis(200));
                }
            })
            .map_err(GraphError::Thread)?;
        Ok(TwinWatch { twin, life, stop, thread: Some(thread) })
    }
}

/// The GUID prefix of a participant gid (its first 12 bytes; the rest is the
/// participant's entity id).
fn gid_prefix(gid: &[u8; 16]) -> [u8; 12] {
    let mut p = [0u8; 12];
    p.copy_from_slice(&gid[..12]);
    p
}

/// GUID prefixes of the participants rustdds still knows (those with a discovered
/// writer: every ROS 2 participant has its `ros_discovery_info` writer).
fn discovered_participants(dp: &DomainParticipant) -> std::collections::BTreeSet<[u8; 12]> {
    dp.discovered_writers().iter().map(|w| gid_prefix(&w.writer_proxy.remote_writer_guid.to_bytes())).collect()
}

impl Drop for TwinWatch {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
