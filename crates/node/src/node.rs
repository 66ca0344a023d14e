//! `hypoid_dynamics node`: the real-time ROS 2 node.
//!
//! Threads and why:
//! - the real-time loop (this thread) owns the model. It sleeps to absolute deadlines
//!   t_k = t_0 + k/publish_rate on the monotonic clock, so the schedule never drifts;
//!   each tick it drains the command queue, integrates the model from tick to tick,
//!   fills waveform blocks from the fixed sample grid and hands the tick's messages, as
//!   one shared batch, to two bounded queues: the recorder's and the publisher's. It
//!   never calls into DDS: a full queue drops the batch and counts it, the loop goes on.
//!   The recording therefore holds what the model produced whatever DDS does.
//! - a publisher thread takes batches off its queue and writes them to DDS. The
//!   vendored rustdds never blocks a KEEP_LAST writer (vendor/rustdds/PATCHES.md), so
//!   one reader that stops acknowledging cannot hold up a topic, another topic,
//!   /diagnostics or the recorder; it loses reliable delivery of samples older than
//!   the history depth ([`super::recorder::HISTORY_DEPTH`]);
//! - a receiver thread turns DDS samples (commands, /clock) into queue entries;
//! - the ros2-client spinner thread (discovery, parameter services, graph).
//!
//! Hand-offs are per batch, not per message or tick: the loop wakes once every
//! `publish_batch_period` (10 ms by default, 10 ticks at 1 kHz and one waveform block;
//! 0: at each tick),
//! computes the ticks that came due, each with the commands that had arrived by its
//! own deadline ([`super::commands`]), and hands them over as one batch; the publisher
//! wakes once per batch, and the recorder drains its queue every 10 ms. Outputs leave
//! up to one batch period after their tick was due, as they did when the publisher
//! batched; the batch's messages are logged in the recording at their ticks' spacing.
//!
//! A watchdog (its own thread, once a second) checks that rustdds' event-loop and
//! discovery threads and the node's spinner, publisher and receiver threads are alive,
//! and that batches handed to the publisher leave it. If not, the loop (which reads one
//! flag) logs an ERROR, says so on /diagnostics while it can, closes the recording and
//! exits with status 1: the node never runs on as a silent zombie. A recorder or
//! graph-watch thread that dies is reported (recording failed / a warning), not fatal.
//!
//! When behind: up to `MAX_CATCH_UP` late, ticks run back to back (catch up); beyond
//! that the schedule is re-anchored at the present (skip ahead): the model's time stays
//! continuous, so no sample is lost or repeated, header stamps jump forward by the wall
//! time skipped, and /diagnostics counts the skipped ticks.
//!
//! With `use_sim_time` the loop advances the model to each /clock time received
//! (rosgraph_msgs/Clock, subscribed here: ros2-client's own /clock subscription has the
//! wrong type); model time zero is the first clock message.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, SyncSender};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use futures::StreamExt;
use log::{error, info, warn};
use ros2_client::{Context, Name, NodeName, NodeOptions, ParameterValue, QosProfile};

use super::args::{Names, RosArgs};
use super::commands::{CommandQueue, Next};
use super::engine::{Engine, Input, Out};
use super::node_params::{merged_map, short, Limits, NodeParams, LIMIT_BASIS, RUNTIME_SETTABLE};
use super::recorder::{default_dir, now_ns, topic_table, RecordItem, Recorder, RecorderConfig, RecorderStatus};
use super::stats::{RateLimit, TickTimes};
use super::wire::cdr_payload;
use hypoid_config::{ConfigError, ParamValue};
use hypoid_messages::topics::{Durability, Qos, Reliability, TopicSpec};
use hypoid_messages::{diagnostic_msgs, geometry_msgs, hypoid_msgs, rosgraph_msgs, std_msgs, tf2_msgs};
use hypoid_model::backlash::Contact;
use hypoid_model::dynamics::GearPair;
use hypoid_model::simulator::Simulator;

/// Late by more than this, the loop skips ahead instead of catching up.
pub const MAX_CATCH_UP: Duration = Duration::from_millis(100);
/// Capacity of the publisher's queue, in ticks (batches).
const OUT_QUEUE: usize = 1024;
/// Capacity of the command queue.
const CMD_QUEUE: usize = 1024;

/// Why the node could not start or run.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error("{0}")]
    /// Malformed `--ros-args`.
    Args(#[from] super::args::ArgsError),
    #[error("{0}")]
    /// Invalid parameters.
    Config(#[from] ConfigError),
    #[error("ROS_DOMAIN_ID `{0}`: must be an integer in 0..=232")]
    /// `ROS_DOMAIN_ID` is not an integer in 0..=232.
    Domain(String),
    #[error("DDS: {0}")]
    /// A DDS entity could not be created.
    Dds(String),
    #[error("DDS: graph: {0}")]
    /// The graph watch could not start.
    Graph(#[from] super::graph::GraphError),
}

impl NodeError {
    /// 2 for bad arguments or parameters, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            NodeError::Args(_) | NodeError::Config(_) | NodeError::Domain(_) => 2,
            NodeError::Dds(_) | NodeError::Graph(_) => 1,
        }
    }
}

fn dds<E: std::fmt::Debug>(what: &str) -> impl Fn(E) -> NodeError + '_ {
    move |e| NodeError::Dds(format!("{what}: {e:?}"))
}

/// Command limits shared with the parameter service (f64 bits in atomics: lock-free).
struct SharedLimits([AtomicU64; 3]);

impl SharedLimits {
    fn new(l: Limits) -> Self {
        SharedLimits([
            AtomicU64::new(l.max_speed.to_bits()),
            AtomicU64::new(l.max_torque.to_bits()),
            AtomicU64::new(l.max_acceleration.to_bits()),
        ])
    }
    fn get(&self) -> Limits {
        let r = |i: usize| f64::from_bits(self.0[i].load(Ordering::Relaxed));
        Limits { max_speed: r(0), max_torque: r(1), max_acceleration: r(2) }
    }
    fn set(&self, name: &str, v: f64) {
        if let Some(i) = RUNTIME_SETTABLE.iter().position(|n| *n == name) {
            self.0[i].store(v.to_bits(), Ordering::Relaxed);
        }
    }
}

/// The ROS value of parameter `key`. An empty YAML list has no element type; the node's
/// list of names (`sensors.names`) is a string array even when empty.
fn to_ros_value(key: &str, v: &ParamValue) -> ParameterValue {
    match v {
        ParamValue::DoubleArray(a) if a.is_empty() && key.ends_with(".names") => ParameterValue::StringArray(vec![]),
        ParamValue::Bool(b) => ParameterValue::Boolean(*b),
        ParamValue::Integer(i) => ParameterValue::Integer(*i),
        ParamValue::Double(d) => ParameterValue::Double(*d),
        ParamValue::String(s) => ParameterValue::String(s.clone()),
        ParamValue::BoolArray(a) => ParameterValue::BooleanArray(a.clone()),
        ParamValue::IntegerArray(a) => ParameterValue::IntegerArray(a.clone()),
        ParamValue::DoubleArray(a) => ParameterValue::DoubleArray(a.clone()),
        ParamValue::StringArray(a) => ParameterValue::StringArray(a.clone()),
    }
}

/// A parameter change refused at run time (the parameter service answers with its text).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
enum RuntimeParamError {
    #[error("`{0}` is read at start-up only; restart the node with `-p {0}:=...` to change it")]
    StartUpOnly(String),
    #[error("`{name}` must be a double, got {got}")]
    NotADouble { name: String, got: String },
    #[error("`{name}` must be a finite number > 0, got {value}")]
    NotPositive { name: String, value: String },
    #[error("`{name}` must be at most {bound} (the model's range: {basis}), got {value}")]
    AboveValidity { name: String, bound: String, basis: &'static str, value: String },
}

/// Validate a parameter change requested at run time: only the limits may change, each
/// to a double in (0, its bound of validity].
fn validate_runtime(name: &str, value: &ParameterValue, bounds: &Limits) -> Result<(), RuntimeParamError> {
    let Some(bound) = bounds.get(name).filter(|_| RUNTIME_SETTABLE.contains(&name)) else {
        return Err(RuntimeParamError::StartUpOnly(name.to_string()));
    };
    let v = match value {
        ParameterValue::Double(d) => *d,
        other => return Err(RuntimeParamError::NotADouble { name: name.to_string(), got: format!("{other:?}") }),
    };
    if !v.is_finite() || v <= 0.0 {
        return Err(RuntimeParamError::NotPositive { name: name.to_string(), value: short(v) });
    }
    if v > bound {
        return Err(RuntimeParamError::AboveValidity {
            name: name.to_string(),
            bound: short(bound),
            basis: LIMIT_BASIS,
            value: short(v),
        });
    }
    Ok(())
}

/// The DDS domain from `ROS_DOMAIN_ID` (0 when unset or empty).
pub fn domain_id() -> Result<u16, NodeError> {
    match std::env::var("ROS_DOMAIN_ID") {
        Err(_) => Ok(0),
        Ok(s) if s.trim().is_empty() => Ok(0),
        Ok(s) => s.trim().parse::<u16>().ok().filter(|d| *d <= 232).ok_or(NodeError::Domain(s)),
    }
}

/// ROS 2's switches for keeping discovery on this host: Jazzy's
/// `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` and the older `ROS_LOCALHOST_ONLY=1`.
pub fn localhost_only() -> bool {
    std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").is_ok_and(|v| v.eq_ignore_ascii_case("LOCALHOST"))
        || std::env::var("ROS_LOCALHOST_ONLY").is_ok_and(|v| v.trim() == "1")
}

/// Set up logging at a ROS 2 `--log-level` (`level` or `logger:=level`; FATAL maps
/// to error, UNSET or `None` to info), on stderr.
pub fn init_logging(level: Option<&str>) {
    init_node_logging(level, true)
}

/// [`init_logging`], printing to stderr only if `stdout` (`--disable-stdout-logs`
/// clears it); the node's records also go to `/rosout` once it is attached
/// ([`super::rosout`]).
fn init_node_logging(level: Option<&str>, stdout: bool) {
    // ROS 2's severities onto the log crate's: FATAL is ERROR here, UNSET the default.
    let lvl = level.map(|l| match l.rsplit(":=").next().unwrap_or(l).to_ascii_lowercase().as_str() {
        "fatal" => "error".to_string(),
        "unset" => "info".to_string(),
        other => other.to_string(),
    });
    let filter = match lvl.as_deref() {
        Some(l) => format!("{l},rustdds=error,ros2_client::service=error,rustdds::network::udp_listener=off"),
        None => std::env::var("RUST_LOG").unwrap_or_else(|_| {
            "info,rustdds=error,ros2_client=warn,ros2_client::distributions=error,ros2_client::service=error,rustdds::network::udp_listener=off".into()
        }),
    };
    super::rosout::init(&filter, stdout);
}

/// The DDS QoS of a topic-table entry: keep last `depth`, volatile or transient local,
/// reliable or best effort.
fn dds_qos(q: Qos) -> QosProfile {
    let p = QosProfile::publisher_default()
        .history(ros2_client::qos::History::KeepLast { depth: q.depth as usize })
        .durability(match q.durability {
            Durability::Volatile => ros2_client::qos::Durability::Volatile,
            Durability::TransientLocal => ros2_client::qos::Durability::TransientLocal,
        });
    match q.reliability {
        Reliability::Reliable => p,
        Reliability::BestEffort => p.reliability_best_effort(),
    }
}

/// USER_DATA `typehash=RIHS01_<hex>;` of `M`, as ROS 2 Jazzy endpoints announce it.
pub fn type_hash_user_data<M: hypoid_messages::RosMessage>() -> (String, Vec<u8>) {
    (format!("{}::msg::dds_::{}_", M::PACKAGE, M::NAME), format!("typehash={};", M::TYPE_HASH).into_bytes())
}

/// Every reader and writer of the node's own topics announces its type's REP-2016
/// hash (computed by build.rs from msg/), as rmw does since Jazzy: rmw_cyclonedds
/// warns about endpoints without one and rmw_zenoh cannot see them. Must run before
/// the endpoints are created.
fn announce_type_hashes(p: &rustdds::DomainParticipant) {
    for (ty, ud) in [
        type_hash_user_data::<std_msgs::Float64>(),
        type_hash_user_data::<rosgraph_msgs::Clock>(),
        type_hash_user_data::<hypoid_msgs::MeshForce>(),
        type_hash_user_data::<geometry_msgs::WrenchStamped>(),
        type_hash_user_data::<hypoid_msgs::TransmissionError>(),
        type_hash_user_data::<hypoid_msgs::DynamicsWaveform>(),
        type_hash_user_data::<hypoid_msgs::SensorWaveform>(),
        type_hash_user_data::<hypoid_msgs::SensorLevels>(),
        type_hash_user_data::<diagnostic_msgs::DiagnosticArray>(),
        type_hash_user_data::<tf2_msgs::TFMessage>(),
    ] {
        p.set_endpoint_user_data(&ty, ud);
    }
}

/// Switch the calling thread to SCHED_FIFO at `priority`; a warning if not permitted.
fn set_realtime(priority: i32) {
    if priority <= 0 {
        return;
    }
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: plain syscall on the calling thread with a valid, initialised parameter.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc == 0 {
        info!("tick loop runs SCHED_FIFO at priority {priority}");
    } else {
        warn!(
            "cannot set SCHED_FIFO priority {priority} ({}); running with normal scheduling",
            std::io::Error::last_os_error()
        );
    }
}

/// Run the node until SIGINT or SIGTERM. `args` are the arguments after `node`.
///
/// In this order: the arguments and parameters, the recording (both exit 2 before
/// anything runs), DDS and the node, its endpoints, the threads, the loop; then the
/// threads are ended, the recording closed and the node dropped.
pub fn run(args: &[String]) -> Result<(), NodeError> {
    let setup = Setup::from_args(args)?;
    let recorder = start_recorder(&setup)?;
    let mut ros = RosNode::open(&setup)?;
    let endpoints = Endpoints::create(&mut ros.node, &setup)?;
    let Threads { stop, commands, out, shared, receiver, dog } =
        Threads::start(&mut ros, endpoints, &setup, &recorder)?;
    log_start(&setup, recorder.as_deref());
    set_realtime(setup.params.realtime_priority);
    let counts = shared.counts.clone();
    let fqn = setup.names.fqn();
    let mut rt = RealTime::new(&setup.params, setup.pair, ros.limits.clone(), out, shared, fqn)?;
    let end = rt.run(&mut CommandQueue::new(commands), &stop, &dog);
    // Before the threads it watches end on purpose.
    drop(dog);
    rt.log_shutdown();
    let Shared { spinner, publisher, .. } = rt.into_shared();
    let _ = receiver.stop.send(());
    let _ = publisher.join();
    let _ = receiver.thread.join();
    // Every thread that recorded is gone: close the file with its summary and indexes.
    finish_recording(recorder);
    log_counts(&setup.topics, &counts);
    if let RunEnd::DdsDead(why) = end {
        // Dropping DDS objects whose threads are gone can wait on them for minutes:
        // leave them to the process exit.
        std::mem::forget(ros.node);
        std::mem::forget(ros.context);
        error!("exiting: {why}");
        return Err(NodeError::Dds(why));
    }
    drop(ros.rosout);
    drop(ros.twin_watch);
    // Dropping the node stops its spinner and tells peers the node's entities are gone.
    drop(ros.node);
    let _ = spinner.join();
    Ok(())
}

/// What the arguments and the parameters say, before anything starts.
struct Setup {
    names: Names,
    node_name: String,
    map: hypoid_config::ParamMap,
    params: NodeParams,
    pair: GearPair,
    domain: u16,
    /// The topic table, shared by the endpoints, the recorder and the message counters
    /// (/clock only with `use_sim_time`).
    topics: Vec<TopicSpec>,
    /// Where the command topics and /clock are in the table.
    cmd: CommandTopics,
    /// Log to /rosout (not `--disable-rosout-logs`).
    rosout_logs: bool,
}

#[derive(Debug, Clone, Copy)]
struct CommandTopics {
    speed: usize,
    torque: usize,
    clock: usize,
}

impl Setup {
    /// Parse the arguments, start logging, merge and check the parameters.
    fn from_args(args: &[String]) -> Result<Setup, NodeError> {
        let ros = RosArgs::parse(args)?;
        init_node_logging(ros.log_level.as_deref(), ros.stdout_logs);
        if let Some(e) = &ros.enclave {
            warn!("--enclave `{e}`: DDS security (SROS2) is not supported; the node runs without it");
        }
        let node_name = ros.node_name.clone().unwrap_or_else(|| "hypoid_dynamics".into());
        let names = Names::new(ros.namespace.as_deref().unwrap_or("/"), &node_name, &ros.remaps);
        let fqn = Names::new(ros.namespace.as_deref().unwrap_or("/"), &node_name, &[]).fqn();
        let merged = merged_map(&ros.params_files, &ros.params, &fqn)?;
        if !merged.ignored.is_empty() {
            warn!(
                "ignoring {} parameter(s) of a shared section that this node does not have: {}",
                merged.ignored.len(),
                merged.ignored.iter().map(|(k, f)| format!("{k} ({f})")).collect::<Vec<_>>().join(", ")
            );
        }
        let map = merged.map;
        let params = NodeParams::from_map(&map)?;
        let pair = GearPair::new(&params.model)
            .map_err(|e| ConfigError::Invalid { key: "gear_set".into(), problem: e.to_string() })?;
        let domain = domain_id()?;
        let sensor_names = params.sensor_names();
        let (speed, torque, clock) = super::recorder::command_topics(sensor_names.len());
        let mut topics = topic_table(|n| names.resolve(n), &sensor_names, params.scalar_qos);
        if !params.use_sim_time {
            topics.truncate(clock);
        }
        let cmd = CommandTopics { speed, torque, clock };
        Ok(Setup { names, node_name, map, params, pair, domain, topics, cmd, rosout_logs: ros.rosout_logs })
    }
}

/// The recorder, with `record.enabled`. The bag directory and its first file are
/// created here, so a path that cannot be written is a bad parameter (exit 2) before
/// anything runs; an existing path is never written into.
fn start_recorder(s: &Setup) -> Result<Option<Arc<Recorder>>, NodeError> {
    let p = &s.params;
    if !p.record_enabled {
        return Ok(None);
    }
    let (dir, unique) = if p.record_path.is_empty() {
        (default_dir(), true)
    } else {
        (std::path::PathBuf::from(&p.record_path), false)
    };
    let cfg = RecorderConfig {
        dir,
        unique,
        compression: p.record_compression,
        max_bytes: p.record_max_bytes,
        max_duration: p.record_max_duration,
        flush_interval: Duration::from_secs(1),
        queue: 16384,
        metadata: vec![(hypoid_bag::bag::PARAMS_METADATA.to_string(), super::resim::params_metadata(&s.map))],
    };
    let r = Recorder::start(cfg, s.topics.clone())
        .map_err(|e| ConfigError::Invalid { key: "record.path".into(), problem: e.to_string() })?;
    Ok(Some(Arc::new(r)))
}

/// The DDS participant's ROS 2 context, the node with its parameter services, and the
/// graph watch. (Fields drop in this order.)
struct RosNode {
    /// Stops forwarding log records before the node (and its /rosout writer) goes.
    rosout: Option<super::rosout::Rosout>,
    twin_watch: super::graph::TwinWatch,
    node: ros2_client::Node,
    /// The command limits, as the parameter service sets them.
    limits: Arc<SharedLimits>,
    context: Context,
}

impl RosNode {
    fn open(s: &Setup) -> Result<RosNode, NodeError> {
        let context = participant(s.domain)?;
        let limits = Arc::new(SharedLimits::new(s.params.limits));
        // Parameters are checked at start-up by `NodeParams`; the validator checks
        // run-time changes only.
        let starting = Arc::new(AtomicBool::new(true));
        let options = node_options(&s.map, &s.params, &limits, &starting).enable_rosout(s.rosout_logs);
        let ns = &s.names.namespace;
        let node = context
            .new_node(NodeName::new(ns, &s.node_name).map_err(dds("node name"))?, options)
            .map_err(dds("node"))?;
        starting.store(false, Ordering::SeqCst);
        let rosout = if s.rosout_logs {
            let name = super::rosout::logger_name(&s.names.fqn());
            Some(super::rosout::attach(node.logging_handle(), name).map_err(dds("rosout thread"))?)
        } else {
            None
        };
        let twin_watch = super::graph::TwinWatch::start(&context.domain_participant(), ns, &s.node_name)?;
        Ok(RosNode { rosout, twin_watch, node, limits, context })
    }
}

/// The DDS participant on `domain` (on loopback only if ROS 2's switches say so,
/// [`localhost_only`]), announcing the node's type hashes, as a ros2-client context.
fn participant(domain: u16) -> Result<Context, NodeError> {
    let mut builder = rustdds::DomainParticipantBuilder::new(domain);
    if localhost_only() {
        // No multicast sockets, discovery and data on loopback only.
        builder = builder.with_only_networks([std::net::IpAddr::from([127, 0, 0, 1])]);
    }
    let participant = builder.build().map_err(dds("participant"))?;
    announce_type_hashes(&participant);
    Context::from_domain_participant(participant).map_err(dds("context"))
}

/// /rosout, the parameter services with every parameter of `map` declared and described
/// ([`descriptions`]), run-time changes checked ([`validate_runtime`], not while
/// `starting`) and applied to `limits`.
fn node_options(
    map: &hypoid_config::ParamMap,
    params: &NodeParams,
    limits: &Arc<SharedLimits>,
    starting: &Arc<AtomicBool>,
) -> NodeOptions {
    let mut options = NodeOptions::new().enable_rosout(true).start_parameter_services(true);
    for (k, v) in map {
        options = options.declare_parameter(k, to_ros_value(k, v));
    }
    for (k, d) in descriptions(map, params) {
        options = options.describe_parameter(&k, d);
    }
    let (ls, st, bounds) = (limits.clone(), starting.clone(), params.limit_bounds);
    options
        .parameter_validator(Box::new(move |name, value| {
            if st.load(Ordering::SeqCst) {
                return Ok(());
            }
            validate_runtime(name, value, &bounds).map_err(|e| e.to_string())
        }))
        .parameter_set_action(Box::new(move |name, value| {
            if let ParameterValue::Double(v) = value {
                ls.set(name, *v);
            }
            Ok(())
        }))
}

/// What `ros2 param describe` shows of each parameter: the built-in params file's comment
/// on it, read-only unless it is one of [`RUNTIME_SETTABLE`] (`use_sim_time` included:
/// the model's clock is chosen at start-up), and the limits' ranges of validity.
fn descriptions(
    map: &hypoid_config::ParamMap,
    params: &NodeParams,
) -> Vec<(String, ros2_client::ParameterDescription)> {
    let text = hypoid_config::default_descriptions();
    map.keys()
        .map(String::as_str)
        .chain(["use_sim_time"])
        .map(|k| {
            let bound = params.limit_bounds.get(k).filter(|_| RUNTIME_SETTABLE.contains(&k));
            let d = ros2_client::ParameterDescription {
                description: text.get(k).cloned().unwrap_or_default(),
                additional_constraints: match bound {
                    Some(_) => format!("> 0; settable at run time; bounded by the model's range ({LIMIT_BASIS})"),
                    None => format!("read at start-up: restart the node with -p {k}:=VALUE to change it"),
                },
                read_only: bound.is_none(),
                floating_point_range: bound.map(|b| (0.0, b)),
                integer_range: None,
            };
            (k.to_string(), d)
        })
        .collect()
}

/// The node's endpoints: every one from the topic table, with the QoS it lists (the
/// recorder declares the same table's QoS in the bag).
struct Endpoints {
    speed: ros2_client::Subscription<std_msgs::Float64>,
    torque: ros2_client::Subscription<std_msgs::Float64>,
    /// With `use_sim_time` only.
    clock: Option<ros2_client::Subscription<rosgraph_msgs::Clock>>,
    /// In topic-table order ([`Out::topic`]): the outputs, then each sensor's waveform
    /// and levels.
    publishers: Vec<ros2_client::Publisher<InBatch>>,
}

impl Endpoints {
    fn create(node: &mut ros2_client::Node, s: &Setup) -> Result<Endpoints, NodeError> {
        let (topics, cmd) = (&s.topics, s.cmd);
        let t_speed = create_topic(node, &topics[cmd.speed])?;
        let t_torque = create_topic(node, &topics[cmd.torque])?;
        if !super::watchdog::dds_threads_alive().unwrap_or(true) {
            return Err(NodeError::Dds("rustdds' threads are not running".into()));
        }
        let speed = node.create_subscription::<std_msgs::Float64>(&t_speed, None).map_err(dds("subscription"))?;
        let torque = node.create_subscription::<std_msgs::Float64>(&t_torque, None).map_err(dds("subscription"))?;
        let clock = if s.params.use_sim_time {
            let t_clock = create_topic(node, &topics[cmd.clock])?;
            Some(node.create_subscription::<rosgraph_msgs::Clock>(&t_clock, None).map_err(dds("subscription"))?)
        } else {
            None
        };
        // Every publisher writes messages in place in the shared batch ([`InBatch`]); the
        // topic's type name (given with the topic) is what peers see.
        let mut publishers = Vec::with_capacity(cmd.speed);
        for spec in &topics[..cmd.speed] {
            let t = create_topic(node, spec)?;
            publishers.push(node.create_publisher::<InBatch>(&t, Some(dds_qos(spec.qos))).map_err(dds("publisher"))?);
        }
        Ok(Endpoints { speed, torque, clock, publishers })
    }
}

/// The topic of a topic-table entry, with its type name and QoS.
fn create_topic(node: &mut ros2_client::Node, spec: &TopicSpec) -> Result<rustdds::Topic, NodeError> {
    let n = Name::parse(&spec.topic).map_err(dds("topic name"))?;
    let (package, ty) = spec.type_parts();
    node.create_topic(&n, ros2_client::MessageTypeName::new(package, ty), &dds_qos(spec.qos)).map_err(dds("topic"))
}

/// The threads around the loop, started in this order: the ros2-client spinner, the
/// signal handlers, the receiver, the publisher, the watchdog.
struct Threads {
    /// Set by SIGINT and SIGTERM.
    stop: Arc<AtomicBool>,
    /// The receiver's commands, each with its arrival time.
    commands: mpsc::Receiver<(Instant, Input)>,
    /// The publisher's queue.
    out: SyncSender<Batch>,
    shared: Shared,
    receiver: ReceiverThread,
    dog: super::watchdog::Watchdog,
}

impl Threads {
    fn start(
        ros: &mut RosNode,
        endpoints: Endpoints,
        s: &Setup,
        recorder: &Option<Arc<Recorder>>,
    ) -> Result<Threads, NodeError> {
        let (spinner, spin_life) = spawn_spinner(&mut ros.node)?;
        let stop = Arc::new(AtomicBool::new(false));
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            signal_hook::flag::register(sig, stop.clone()).map_err(dds("signal handler"))?;
        }
        let counts: Arc<Vec<AtomicU64>> = Arc::new(s.topics.iter().map(|_| AtomicU64::new(0)).collect());
        let Endpoints { speed, torque, clock, publishers } = endpoints;
        let rx = spawn_receiver([speed, torque], clock, s.cmd, recorder.clone(), counts.clone())?;
        let tx = spawn_publisher(publishers)?;
        let dog = start_watchdog(
            [("ros2-client spinner", spin_life), ("publisher", tx.life), ("receiver", rx.life)],
            tx.progress.clone(),
            recorder.clone(),
            ros.twin_watch.life.clone(),
        )
        .map_err(dds("watchdog thread"))?;
        let shared = Shared {
            in_dropped: rx.dropped,
            malformed: rx.malformed,
            publish_errors: tx.errors,
            counts,
            twin: ros.twin_watch.twin.clone(),
            recorder: recorder.clone(),
            progress: tx.progress,
            spinner,
            publisher: tx.thread,
        };
        Ok(Threads { stop, commands: rx.commands, out: tx.out, shared, receiver: rx.thread, dog })
    }
}

/// The ros2-client spinner thread (discovery, parameter services, graph).
fn spawn_spinner(
    node: &mut ros2_client::Node,
) -> Result<(std::thread::JoinHandle<()>, super::watchdog::Life), NodeError> {
    let spinner = node.spinner().map_err(dds("spinner"))?;
    let (guard, life) = super::watchdog::life();
    let thread = std::thread::Builder::new()
        .name("ros-spinner".into())
        .spawn(move || {
            let _life = guard;
            if let Err(e) = futures::executor::block_on(spinner.spin()) {
                error!("spinner stopped: {e:?}");
            }
        })
        .map_err(dds("thread"))?;
    Ok((thread, life))
}

/// The receiver thread and what the loop takes from it.
struct CommandReceiver {
    commands: mpsc::Receiver<(Instant, Input)>,
    /// Commands the loop's queue had no room for.
    dropped: Arc<AtomicU64>,
    /// Commands whose body did not decode.
    malformed: Arc<AtomicU64>,
    life: super::watchdog::Life,
    thread: ReceiverThread,
}

/// The receiver thread, and its stop signal.
struct ReceiverThread {
    stop: futures::channel::oneshot::Sender<()>,
    thread: std::thread::JoinHandle<()>,
}

/// Receiver thread: DDS samples (the speed and torque commands, /clock) into the
/// command queue, counted, and into the recording. Each command carries its arrival
/// time: the loop applies it at the first tick due after it arrived, also when it
/// computes a batch of ticks at once.
fn spawn_receiver(
    [sub_speed, sub_torque]: [ros2_client::Subscription<std_msgs::Float64>; 2],
    sub_clock: Option<ros2_client::Subscription<rosgraph_msgs::Clock>>,
    cmd: CommandTopics,
    recorder: Option<Arc<Recorder>>,
    counts: Arc<Vec<AtomicU64>>,
) -> Result<CommandReceiver, NodeError> {
    let (in_tx, in_rx) = mpsc::sync_channel::<(Instant, Input)>(CMD_QUEUE);
    let in_dropped = Arc::new(AtomicU64::new(0));
    let malformed = Arc::new(AtomicU64::new(0));
    let (rx_stop_tx, rx_stop_rx) = futures::channel::oneshot::channel::<()>();
    let (rx_dropped, rx_malformed) = (in_dropped.clone(), malformed.clone());
    let (rx_guard, rx_life) = super::watchdog::life();
    let thread = std::thread::Builder::new()
        .name("ros-receiver".into())
        .spawn(move || {
            let _life = rx_guard;
            let push = |topic: usize, i: Input, payload: Vec<u8>| {
                counts[topic].fetch_add(1, Ordering::Relaxed);
                if let Some(r) = &recorder {
                    let now = now_ns();
                    r.record(RecordItem { topic, log_time: now, publish_time: now, data: payload });
                }
                if in_tx.try_send((Instant::now(), i)).is_err() {
                    rx_dropped.fetch_add(1, Ordering::Relaxed);
                }
            };
            let speed =
                sub_speed.async_stream().map(|r| r.map(|(m, _)| (cmd.speed, Input::Speed(m.data), cdr_payload(&m))));
            let torque =
                sub_torque.async_stream().map(|r| r.map(|(m, _)| (cmd.torque, Input::Torque(m.data), cdr_payload(&m))));
            let streams: Vec<futures::stream::BoxStream<'_, _>> = match &sub_clock {
                Some(c) => vec![
                    speed.boxed(),
                    torque.boxed(),
                    c.async_stream()
                        .map(|r| r.map(|(m, _)| (cmd.clock, Input::Clock(m.clock.as_secs()), cdr_payload(&m))))
                        .boxed(),
                ],
                None => vec![speed.boxed(), torque.boxed()],
            };
            let mut limit = RateLimit::default();
            let all = futures::stream::select_all(streams).for_each(|r| {
                match r {
                    Ok((topic, i, payload)) => push(topic, i, payload),
                    Err(e) => {
                        // A body that does not decode (wrong layout under our type
                        // name): counted in /diagnostics, logged at most once a second.
                        rx_malformed.fetch_add(1, Ordering::Relaxed);
                        if let Some(n) = limit.pass(Duration::from_secs(1)) {
                            warn!("malformed command dropped ({n} more since the last warning): {e:?}");
                        }
                    }
                }
                futures::future::ready(())
            });
            futures::executor::block_on(futures::future::select(Box::pin(all), rx_stop_rx));
        })
        .map_err(dds("thread"))?;
    Ok(CommandReceiver {
        commands: in_rx,
        dropped: in_dropped,
        malformed,
        life: rx_life,
        thread: ReceiverThread { stop: rx_stop_tx, thread },
    })
}

/// The publisher thread and what the loop and the watchdog take from it.
struct PublisherThread {
    /// Its queue of batches.
    out: SyncSender<Batch>,
    /// Writes DDS refused.
    errors: Arc<AtomicU64>,
    progress: Arc<super::watchdog::Progress>,
    life: super::watchdog::Life,
    thread: std::thread::JoinHandle<()>,
}

/// Publisher thread: one batch at a time, each message written to DDS. Recording is
/// not done here: the loop hands the same batch to the recorder.
fn spawn_publisher(publishers: Vec<ros2_client::Publisher<InBatch>>) -> Result<PublisherThread, NodeError> {
    let (out_tx, out_rx) = mpsc::sync_channel::<Batch>(OUT_QUEUE);
    let publish_errors = Arc::new(AtomicU64::new(0));
    let pe = publish_errors.clone();
    let progress = Arc::new(super::watchdog::Progress::default());
    let pub_progress = progress.clone();
    let (pub_guard, pub_life) = super::watchdog::life();
    let thread = std::thread::Builder::new()
        .name("ros-publisher".into())
        .spawn(move || {
            let _life = pub_guard;
            let mut limit = RateLimit::default();
            // The loop hands over one batch per `publish_batch_period`, so this thread
            // (and rustdds' event loop behind it) wakes once per batch, not per tick.
            while let Ok(batch) = out_rx.recv() {
                // One wake-up of rustdds' event loop for the whole batch, not one per
                // write (vendor/rustdds/PATCHES.md, deferred-wakes).
                rustdds::with_deferred_wakes(|| {
                    for (i, m) in batch.iter().enumerate() {
                        if let Err(e) = publishers[m.topic()].publish(InBatch(batch.clone(), i)) {
                            pe.fetch_add(1, Ordering::Relaxed);
                            if let Some(n) = limit.pass(Duration::from_secs(1)) {
                                warn!("publish failed ({n} more suppressed): {e:?}");
                            }
                        }
                    }
                });
                pub_progress.written.fetch_add(1, Ordering::Relaxed);
            }
        })
        .map_err(dds("thread"))?;
    Ok(PublisherThread { out: out_tx, errors: publish_errors, progress, life: pub_life, thread })
}

/// The start-up lines: the node, its rates and model, and the recording.
fn log_start(s: &Setup, recorder: Option<&Recorder>) {
    let params = &s.params;
    info!(
        "node {} on ROS_DOMAIN_ID {}: {} Hz topics, {} Hz waveform in blocks of {}, model {}{}",
        s.names.fqn(),
        s.domain,
        params.publish_rate_hz,
        params.sample_rate_hz,
        params.waveform_block,
        params.kind.name(),
        if params.use_sim_time { ", use_sim_time (waiting for /clock)" } else { "" }
    );
    match recorder {
        Some(r) => {
            let rate = super::recorder::estimated_bytes_per_s(params);
            info!(
                "recording every topic to the bag directory {}/ (metadata.yaml and {}); it grows about {:.2} MB/s \
                 ({:.1} GB an hour) of payload before {} compression{}",
                r.path.display(),
                hypoid_bag::bag_dir::split_file(&r.path, 0)
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                rate / 1e6,
                rate * 3600.0 / 1e9,
                params.record_compression.describe(),
                match (params.record_max_bytes, params.record_max_duration) {
                    (0, d) if d <= 0.0 => ", in one file (record.max_bytes 0: never split)".to_string(),
                    (0, d) => format!(", a new file every {d} s"),
                    (b, _) => format!(", a new file every {:.2} GiB", b as f64 / (1u64 << 30) as f64),
                }
            );
        }
        None => info!("recording off (record.enabled:=true records every topic to a bag directory)"),
    }
}

/// Close the recording with its summary and indexes, once every other holder of the
/// recorder is gone, and say what it holds.
fn finish_recording(recorder: Option<Arc<Recorder>>) {
    if let Some(r) = recorder.and_then(|r| Arc::try_unwrap(r).ok()) {
        let st = r.status.clone();
        r.finish();
        info!(
            "recorded {} messages ({} bytes of payload, {} dropped) in {} file(s)",
            st.written.load(Ordering::Relaxed),
            st.bytes.load(Ordering::Relaxed),
            st.dropped.load(Ordering::Relaxed),
            st.files.load(Ordering::Relaxed)
        );
    }
}

/// The messages per topic, as one line.
fn log_counts(topics: &[TopicSpec], counts: &[AtomicU64]) {
    let summary: Vec<String> =
        topics.iter().zip(counts.iter()).map(|(t, n)| format!("{}={}", t.topic, n.load(Ordering::Relaxed))).collect();
    info!("message counts: {}", summary.join(" "));
}

/// The watchdog's checks (see the module doc): fatal when DDS or one of `threads` has
/// ended or the publisher is stuck; the recorder's or the graph watch's end is reported.
fn start_watchdog<const N: usize>(
    threads: [(&'static str, super::watchdog::Life); N],
    progress: Arc<super::watchdog::Progress>,
    recorder: Option<Arc<Recorder>>,
    graph: super::watchdog::Life,
) -> std::io::Result<super::watchdog::Watchdog> {
    let mut stall = super::watchdog::StallCheck::default();
    let mut said = (false, false);
    super::watchdog::Watchdog::start(Duration::from_secs(1), move || {
        if let Some((name, _)) = threads.iter().find(|(_, l)| l.ended()) {
            return Some(format!("the {name} thread has stopped"));
        }
        if super::watchdog::dds_threads_alive() == Some(false) {
            return Some(format!(
                "rustdds' event loop or discovery thread has exited (threads now: {}); DDS is dead",
                super::watchdog::dds_thread_names().join(", ")
            ));
        }
        let (q, w) = (progress.queued.load(Ordering::Relaxed), progress.written.load(Ordering::Relaxed));
        if let Some(why) = stall.observe(q, w, Instant::now()) {
            return Some(why);
        }
        if let Some(r) = recorder.as_ref().filter(|r| !said.0 && r.thread_ended()) {
            said.0 = true;
            error!("the recorder thread has stopped: the recording is incomplete; publishing goes on");
            if let Ok(mut e) = r.status.error.lock() {
                e.get_or_insert_with(|| "the recorder thread has stopped".into());
            }
            r.status.failed.store(true, Ordering::Relaxed);
        }
        if !said.1 && graph.ended() {
            said.1 = true;
            warn!("the graph-watch thread has stopped: another node of this name would go unreported");
        }
        None
    })
}

/// Message `.1` of a shared batch, as DDS writes it: serialising it serialises the
/// message where it lies. The publisher used to clone each message (the waveform
/// arrays included) only to hand it to a writer that serialises it at once.
struct InBatch(Batch, usize);

impl serde::Serialize for InBatch {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.0.get(self.1) {
            Some(Out::Mesh(m)) => m.serialize(s),
            Some(Out::PinionBearing(m)) | Some(Out::GearBearing(m)) => m.serialize(s),
            Some(Out::Te(m)) => m.serialize(s),
            Some(Out::Wave(m)) => m.serialize(s),
            Some(Out::Diag(m)) => m.serialize(s),
            Some(Out::SensorWave(_, m)) => m.serialize(s),
            Some(Out::SensorLevels(_, m)) => m.serialize(s),
            Some(Out::TfStatic(m)) => m.serialize(s),
            None => Err(serde::ser::Error::custom("no such message in the batch")),
        }
    }
}

impl std::fmt::Debug for InBatch {
    // What a failed write reports: which message, not its contents.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "message {} of a batch of {}", self.1, self.0.len())
    }
}

/// One tick's messages, shared by the publisher and the recorder.
type Batch = Arc<Vec<Out>>;

/// Why the real-time loop ended.
#[derive(Debug, Clone, PartialEq)]
enum RunEnd {
    /// SIGINT or SIGTERM, or the command queue closed.
    Stopped,
    /// The watchdog found DDS dead.
    DdsDead(String),
}

/// What the loop shares with the other threads.
struct Shared {
    in_dropped: Arc<AtomicU64>,
    malformed: Arc<AtomicU64>,
    publish_errors: Arc<AtomicU64>,
    /// Messages per topic: outputs as the model produced them, commands as received.
    counts: Arc<Vec<AtomicU64>>,
    /// Another node of our name is in the graph ([`super::graph`]).
    twin: Arc<AtomicBool>,
    recorder: Option<Arc<Recorder>>,
    /// Batches handed to the publisher and written by it (for the watchdog).
    progress: Arc<super::watchdog::Progress>,
    spinner: std::thread::JoinHandle<()>,
    publisher: std::thread::JoinHandle<()>,
}

/// The real-time loop's state.
struct RealTime {
    engine: Engine,
    limits: Arc<SharedLimits>,
    out: Option<SyncSender<Batch>>,
    /// The tick batches, reused ([`super::batch`]); the current one is being built.
    pool: super::batch::BatchPool,
    /// The limits the running commands were last checked against.
    last_limits: Limits,
    period: f64,
    /// Ticks computed per wake-up on the wall clock: `publish_batch_period` in ticks
    /// (at least 1). They leave as one batch.
    group: u64,
    use_sim_time: bool,
    times: TickTimes,
    /// Wake-up lateness after each deadline (tick jitter).
    jitter: TickTimes,
    counters: Counters,
    shared: Shared,
    record: Option<Arc<RecorderStatus>>,
    warn_limit: RateLimit,
    fqn: String,
    window: Window,
    contact_prev: [f64; 3],
    /// Why the node is stopping, once the watchdog has said.
    fatal: Option<String>,
}

#[derive(Default)]
struct Counters {
    overruns: u64,
    skipped_ticks: u64,
    /// Messages the publisher's queue had no room for.
    dropped_out: u64,
}

/// What happened in a diagnostics window, counted since its start.
struct WindowNews {
    overruns: u64,
    failures: u64,
    rejected: u64,
    dropped: u64,
    malformed: u64,
    record_dropped: u64,
}

/// One diagnostics window.
struct Window {
    wall_start: Instant,
    sim_start: f64,
    overruns: u64,
    failures: u64,
    rejected: u64,
    dropped: u64,
    malformed: u64,
    record_dropped: u64,
}

fn kv(key: &str, value: impl std::fmt::Display) -> diagnostic_msgs::KeyValue {
    diagnostic_msgs::KeyValue { key: key.into(), value: value.to_string() }
}

/// When tick `j` is due on a schedule that had tick `anchor_k` due at `anchor`.
fn tick_due(anchor: Instant, anchor_k: u64, j: u64, period: f64) -> Instant {
    if j >= anchor_k {
        anchor + Duration::from_secs_f64((j - anchor_k) as f64 * period)
    } else {
        anchor.checked_sub(Duration::from_secs_f64((anchor_k - j) as f64 * period)).unwrap_or(anchor)
    }
}

fn now_epoch() -> f64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs_f64()).unwrap_or(0.0)
}

impl RealTime {
    #[allow(clippy::too_many_arguments)]
    fn new(
        p: &NodeParams,
        pair: GearPair,
        limits: Arc<SharedLimits>,
        out: SyncSender<Batch>,
        shared: Shared,
        fqn: String,
    ) -> Result<Self, NodeError> {
        let record = shared.recorder.as_ref().map(|r| r.status.clone());
        let mesh = hypoid_model::geometry::mean_point_mesh(&p.model.blank)
            .map_err(|e| ConfigError::Invalid { key: "gear_set".into(), problem: e.to_string() })?;
        let prefix = if p.frames_prefix.is_empty() { fqn.as_str() } else { p.frames_prefix.as_str() };
        let frames = super::frames::Frames::new(prefix, Some(p.frames_base.clone()));
        let sim = Simulator::new(pair, p.sim_config())
            .map_err(|e| ConfigError::Invalid { key: "initial_torque".into(), problem: e.to_string() })?;
        let window = (p.publish_rate_hz.ceil() as usize).clamp(16, 20_000);
        Ok(RealTime {
            engine: Engine::new(sim, p.sample_rate_hz, p.waveform_block, now_epoch())
                .with_frames(frames, &mesh)
                .with_sensors(&p.sensors)
                .map_err(|e| ConfigError::Invalid { key: "sensors".into(), problem: e.to_string() })?,
            limits,
            out: Some(out),
            pool: super::batch::BatchPool::default(),
            last_limits: p.limits,
            period: 1.0 / p.publish_rate_hz,
            group: ((p.publish_batch_period * p.publish_rate_hz).round() as u64).max(1),
            use_sim_time: p.use_sim_time,
            times: TickTimes::new(window),
            jitter: TickTimes::new(window),
            counters: Counters::default(),
            shared,
            record,
            warn_limit: RateLimit::default(),
            fqn,
            window: Window {
                wall_start: Instant::now(),
                sim_start: 0.0,
                overruns: 0,
                failures: 0,
                rejected: 0,
                dropped: 0,
                malformed: 0,
                record_dropped: 0,
            },
            contact_prev: [0.0; 3],
            fatal: None,
        })
    }

    /// The threads the loop shares, back for joining (closes the publisher's queue).
    fn into_shared(mut self) -> Shared {
        self.out = None;
        self.shared
    }

    /// Hand the tick's messages to the recorder and the publisher as one batch.
    fn flush_batch(&mut self) {
        let pending = self.pool.current();
        if pending.is_empty() {
            return;
        }
        for m in pending.iter() {
            self.shared.counts[m.topic()].fetch_add(1, Ordering::Relaxed);
        }
        let batch: Batch = self.pool.share();
        if let Some(r) = &self.shared.recorder {
            r.record_outputs(now_ns(), &batch);
        }
        let n = batch.len() as u64;
        if self.out.as_ref().is_none_or(|o| o.try_send(batch).is_err()) {
            self.counters.dropped_out += n;
        } else {
            self.shared.progress.queued.fetch_add(1, Ordering::Relaxed);
        }
        // The next tick's batch, with last round's messages given back to the engine.
        self.engine.recycle(self.pool.current());
    }

    /// One tick: integrate to model time t and queue the messages.
    fn tick(&mut self, t: f64) {
        let started = Instant::now();
        let pending = self.pool.current();
        self.engine.tick(t, |m| pending.push(m));
        self.times.record(started.elapsed().as_secs_f64());
    }

    fn diagnostics(&mut self, waiting_for_clock: bool) {
        self.engine.close_warnings();
        let now = Instant::now();
        let wall = now.duration_since(self.window.wall_start).as_secs_f64();
        let sim = &self.engine.sim;
        let sim_t = sim.time();
        let rtf = if wall > 0.0 { (sim_t - self.window.sim_start) / wall } else { 0.0 };
        let tick = self.times.take();
        let jit = self.jitter.take();
        let ct = sim.contact_time();
        let d: Vec<f64> = (0..3).map(|i| ct[i] - self.contact_prev[i]).collect();
        let total: f64 = d.iter().sum::<f64>().max(1e-12);
        let c = &self.counters;
        let e = &self.engine.counters;
        let rejected = e.rejected_speed + e.rejected_torque;
        let st = sim.stats();
        let new_failures = e.solver_failures - self.window.failures;
        let rec_failed = self.record.as_ref().is_some_and(|r| r.failed.load(Ordering::Relaxed));
        let rec_dropped = self.record.as_ref().map_or(0, |r| r.dropped.load(Ordering::Relaxed));
        let malformed = self.shared.malformed.load(Ordering::Relaxed);
        let news = WindowNews {
            overruns: c.overruns - self.window.overruns,
            failures: new_failures,
            rejected: rejected - self.window.rejected,
            dropped: c.dropped_out - self.window.dropped,
            malformed: malformed - self.window.malformed,
            record_dropped: rec_dropped - self.window.record_dropped,
        };
        let (level, message) = self.status(waiting_for_clock, rec_failed, &news);
        let mut values = vec![
            kv("real_time_factor", format!("{rtf:.4}")),
            kv("sim_time_s", format!("{sim_t:.6}")),
            kv("tick_compute_mean_us", format!("{:.2}", tick.mean_us)),
            kv("tick_compute_p99_us", format!("{:.2}", tick.p99_us)),
            kv("tick_compute_max_us", format!("{:.2}", tick.max_us)),
            kv("tick_jitter_mean_us", format!("{:.2}", jit.mean_us)),
            kv("tick_jitter_p99_us", format!("{:.2}", jit.p99_us)),
            kv("tick_jitter_max_us", format!("{:.2}", jit.max_us)),
            kv("ticks", e.ticks),
            kv("overruns", c.overruns),
            kv("skipped_ticks", c.skipped_ticks),
            kv("rejected_commands", rejected),
            kv("rejected_speed_commands", e.rejected_speed),
            kv("rejected_torque_commands", e.rejected_torque),
            kv("accepted_commands", e.accepted_commands),
            kv("dropped_commands", self.shared.in_dropped.load(Ordering::Relaxed)),
            kv("malformed_commands", malformed),
            kv("duplicate_node_name", self.shared.twin.load(Ordering::Relaxed)),
            kv("dropped_messages", c.dropped_out),
            kv("publish_errors", self.shared.publish_errors.load(Ordering::Relaxed)),
            kv("rosout_dropped", super::rosout::dropped()),
            kv("batches_allocated", self.pool.allocated),
            kv("contact_drive_fraction", format!("{:.4}", d[Contact::DriveSide as usize] / total)),
            kv("contact_separated_fraction", format!("{:.4}", d[Contact::Separated as usize] / total)),
            kv("contact_back_fraction", format!("{:.4}", d[Contact::BackSide as usize] / total)),
            kv("solver_steps", st.accepted),
            kv("solver_rejected_steps", st.rejected),
            kv("solver_contact_switches", st.events),
            kv("solver_failures", e.solver_failures),
            kv("solver_health", if new_failures > 0 { "failed" } else { "ok" }),
            kv("pinion_speed_rad_s", format!("{:.4}", sim.speed())),
            kv("pinion_torque_nm", format!("{:.4}", sim.torque())),
        ];
        if let Some(r) = &self.record {
            values.push(kv("record_messages", r.written.load(Ordering::Relaxed)));
            values.push(kv("record_bytes", r.bytes.load(Ordering::Relaxed)));
            values.push(kv("record_dropped", rec_dropped));
            values.push(kv("record_files", r.files.load(Ordering::Relaxed)));
            values.push(kv("record_status", if rec_failed { "failed" } else { "ok" }));
        } else {
            values.push(kv("record_status", "off"));
        }
        let msg = diagnostic_msgs::DiagnosticArray {
            header: std_msgs::Header { stamp: self.engine.stamp(sim_t), frame_id: String::new() },
            status: vec![diagnostic_msgs::DiagnosticStatus {
                level,
                name: format!("{}: real-time model", self.fqn.trim_start_matches('/')),
                message,
                hardware_id: "hypoid_dynamics".into(),
                values,
            }],
        };
        self.contact_prev = ct;
        self.window = Window {
            wall_start: now,
            sim_start: sim_t,
            overruns: self.counters.overruns,
            failures: self.engine.counters.solver_failures,
            rejected,
            dropped: self.counters.dropped_out,
            malformed,
            record_dropped: rec_dropped,
        };
        self.pool.current().push(Out::Diag(msg));
    }

    /// The level and message of /diagnostics: the worst of what is happening, and what
    /// happened in the window (`news`).
    fn status(&self, waiting_for_clock: bool, rec_failed: bool, news: &WindowNews) -> (u8, String) {
        let n = news;
        if let Some(why) = &self.fatal {
            (diagnostic_msgs::DiagnosticStatus::ERROR, format!("stopping: {why}"))
        } else if n.failures > 0 {
            let why = self.engine.counters.last_solver_error.clone().unwrap_or_default();
            (diagnostic_msgs::DiagnosticStatus::ERROR, format!("solver failed: {why}"))
        } else if rec_failed {
            let why =
                self.record.as_ref().and_then(|r| r.error.lock().ok().and_then(|g| g.clone())).unwrap_or_default();
            (diagnostic_msgs::DiagnosticStatus::ERROR, format!("recording failed: {why}; publishing goes on"))
        } else if self.shared.twin.load(Ordering::Relaxed) {
            (
                diagnostic_msgs::DiagnosticStatus::WARN,
                format!("another node named {} is in the graph: its messages mix with ours", self.fqn),
            )
        } else if waiting_for_clock {
            (diagnostic_msgs::DiagnosticStatus::WARN, "use_sim_time: waiting for /clock".into())
        } else if n.overruns + n.rejected + n.dropped + n.malformed + n.record_dropped > 0 {
            // Name only what happened in this window.
            let parts: Vec<String> = [
                (n.overruns, "overruns"),
                (n.rejected, "rejected commands"),
                (n.malformed, "malformed commands"),
                (n.dropped, "messages dropped before publishing"),
                (n.record_dropped, "messages dropped from the recording"),
            ]
            .iter()
            .filter(|(n, _)| *n > 0)
            .map(|(n, what)| format!("{n} {what}"))
            .collect();
            (diagnostic_msgs::DiagnosticStatus::WARN, format!("{} in the last window", parts.join(", ")))
        } else {
            (diagnostic_msgs::DiagnosticStatus::OK, "running".to_string())
        }
    }

    /// The shutdown line: model time and the loop's counters.
    fn log_shutdown(&self) {
        let (c, e) = (&self.counters, &self.engine.counters);
        info!(
            "shutting down after {:.3} s of model time: {} ticks, {} overruns, {} skipped ticks, {} rejected commands, {} dropped messages, {} solver failures",
            self.engine.sim.time(),
            e.ticks,
            c.overruns,
            c.skipped_ticks,
            e.rejected_speed + e.rejected_torque,
            c.dropped_out,
            e.solver_failures
        );
    }

    /// Apply the commands that arrived by `due` (all of them if `None`). False once
    /// the receiver is gone.
    fn drain(&mut self, rx: &mut CommandQueue, clock: &mut Option<f64>, due: Option<Instant>) -> bool {
        // A limit lowered through the parameter service applies to the running
        // commands too (three relaxed atomic loads a tick).
        let l = self.limits.get();
        if l != self.last_limits {
            self.engine.enforce_limits(&l);
            self.last_limits = l;
        }
        loop {
            match rx.next(due) {
                Next::Command(Input::Clock(c)) => *clock = Some(c),
                Next::Command(i) => {
                    let l = self.limits.get();
                    self.engine.apply(i, &l)
                }
                Next::NotYet => return true,
                Next::Closed => return false,
            }
        }
    }

    /// The checks made once a second on the wall clock, so that they also run when model
    /// time stands still: the watchdog's verdict (the loop's end, said on /diagnostics
    /// first) and, while no /clock has come (`waited` so far), the waiting notice.
    fn every_second(
        &mut self,
        dog: &super::watchdog::Watchdog,
        clock_started: bool,
        waited: &mut Duration,
    ) -> Option<RunEnd> {
        if let Some(why) = dog.verdict() {
            error!("watchdog: {why}; closing the recording and exiting");
            // Said on /diagnostics too, while anything can still carry it (the
            // recording does).
            self.fatal = Some(why.clone());
            self.diagnostics(false);
            self.flush_batch();
            return Some(RunEnd::DdsDead(why));
        }
        if self.use_sim_time && !clock_started {
            *waited += Duration::from_secs(1);
            // Said at once, then every 10 s; /diagnostics says it every second.
            if waited.as_secs() == 1 || waited.as_secs().is_multiple_of(10) {
                warn!("use_sim_time: no /clock received after {} s; waiting for /clock", waited.as_secs());
            }
            self.diagnostics(true);
            self.flush_batch();
        }
        None
    }

    /// On the wall clock: one wake-up per group of ticks, at the deadline of its last
    /// tick (the group after tick `k`, on the schedule that had tick `anchor_k` due at
    /// `anchor`). Late by more than [`MAX_CATCH_UP`], the schedule is re-anchored.
    fn wait_for_group(&mut self, anchor: &mut Instant, anchor_k: &mut u64, k: u64) {
        let deadline = tick_due(*anchor, *anchor_k, k + self.group, self.period);
        let now = Instant::now();
        if now < deadline {
            std::thread::sleep(deadline - now);
            self.jitter.record(Instant::now().saturating_duration_since(deadline).as_secs_f64());
            return;
        }
        self.jitter.record((now - deadline).as_secs_f64());
        let late = now - deadline;
        if late > Duration::from_secs_f64(self.period) {
            self.counters.overruns += 1;
        }
        if late > MAX_CATCH_UP {
            let skipped = (late.as_secs_f64() / self.period).floor() as u64;
            self.counters.skipped_ticks += skipped;
            self.engine.stamp0 += skipped as f64 * self.period;
            // Re-anchored so that this group is due now.
            *anchor = now;
            *anchor_k = k + self.group;
            if let Some(n) = self.warn_limit.pass(Duration::from_secs(1)) {
                warn!("{} ms behind the wall clock: skipping ahead ({n} more since last warning)", late.as_millis());
            }
        }
    }

    fn run(&mut self, rx: &mut CommandQueue, stop: &AtomicBool, dog: &super::watchdog::Watchdog) -> RunEnd {
        let per_diag = (1.0 / self.period).round().max(1.0) as u64;
        let mut k: u64 = 0;
        let mut clock: Option<f64> = None;
        let mut clock0: Option<f64> = None;
        let mut anchor = Instant::now();
        if !self.use_sim_time {
            // Model time 0 is stamped now, when tick 0 is due: not when the engine (and a
            // sensor bank that takes up to 0.3 s to build) was made, which stamped every
            // output that much before the command that caused it.
            self.engine.stamp0 = now_epoch();
        }
        let mut anchor_k: u64 = 0;
        self.window.wall_start = Instant::now();
        let mut next_check = Instant::now() + Duration::from_secs(1);
        let mut waited = Duration::ZERO;
        while !stop.load(Ordering::Relaxed) {
            // The watchdog and, while /clock has not started, the waiting notice run on
            // the wall clock, so they also run when model time stands still.
            if Instant::now() >= next_check {
                next_check += Duration::from_secs(1);
                if let Some(end) = self.every_second(dog, clock.is_some(), &mut waited) {
                    return end;
                }
            }
            if self.use_sim_time {
                // Wait for /clock; advance the model through the ticks it passed.
                if !self.drain(rx, &mut clock, None) {
                    break;
                }
                let Some(c) = clock else {
                    std::thread::sleep(Duration::from_millis(1));
                    continue;
                };
                let c0 = *clock0.get_or_insert_with(|| {
                    self.engine.stamp0 = c;
                    c
                });
                let target = c - c0;
                if (k + 1) as f64 * self.period > target + 1e-12 {
                    std::thread::sleep(Duration::from_micros(200));
                    continue;
                }
            } else {
                self.wait_for_group(&mut anchor, &mut anchor_k, k);
            }
            // The group's ticks, each with the commands that had arrived by its own
            // deadline, then one hand-off for all of them.
            let n = if self.use_sim_time { 1 } else { self.group };
            let mut gone = false;
            for _ in 0..n {
                if !self.use_sim_time
                    && !self.drain(rx, &mut clock, Some(tick_due(anchor, anchor_k, k + 1, self.period)))
                {
                    gone = true;
                    break;
                }
                k += 1;
                self.tick(k as f64 * self.period);
                if k.is_multiple_of(per_diag) {
                    self.diagnostics(false);
                }
            }
            self.flush_batch();
            if gone {
                break;
            }
        }
        RunEnd::Stopped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The parameter service answers a refused change with these texts, word for word.
    #[test]
    fn runtime_parameter_refusals_keep_their_texts() {
        let l = Limits { max_speed: 4000.0, max_torque: 1580.0, max_acceleration: 4e6 };
        let refusal = |name: &str, v: ParameterValue| validate_runtime(name, &v, &l).unwrap_err().to_string();
        assert_eq!(
            refusal("publish_rate_hz", ParameterValue::Double(500.0)),
            "`publish_rate_hz` is read at start-up only; restart the node with `-p publish_rate_hz:=...` to change it"
        );
        assert_eq!(
            refusal("limits.max_speed", ParameterValue::Integer(3)),
            "`limits.max_speed` must be a double, got Integer(3)"
        );
        assert_eq!(
            refusal("limits.max_torque", ParameterValue::Double(-1.5)),
            "`limits.max_torque` must be a finite number > 0, got -1.5"
        );
        assert!(validate_runtime("limits.max_acceleration", &ParameterValue::Double(2.0), &l).is_ok());
        // Above the model's range: refused, the numbers in short form (1e300 was printed
        // with all its 301 digits).
        let e = refusal("limits.max_speed", ParameterValue::Double(1e300));
        assert!(e.starts_with("`limits.max_speed` must be at most 4000 (the model's range: "), "{e}");
        assert!(e.ends_with("got 1.0000e300"), "{e}");
    }

    /// The limits' bounds of validity with the built-in parameters, and a start-up
    /// value above one is refused naming it.
    #[test]
    fn the_limits_are_bounded_by_the_models_range() {
        let p = NodeParams::from_map(&hypoid_config::default_map()).expect("defaults");
        let b = p.limit_bounds;
        // 10 pinion teeth, 25.6 kHz: mesh ≤ 6400 Hz ⇒ 2π·640 rad/s; mesh levels up to 790 N·m.
        assert!((b.max_speed - std::f64::consts::TAU * 640.0).abs() < 1e-9, "{b:?}");
        assert_eq!(b.max_torque, 1580.0);
        assert!((b.max_acceleration - b.max_speed * 1000.0).abs() < 1e-6);
        let mut m = hypoid_config::default_map();
        m.insert("limits.max_torque".into(), hypoid_config::ParamValue::Double(1e300));
        let e = NodeParams::from_map(&m).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(e.contains("limits.max_torque") && e.contains("at most 1580") && e.contains("1.0000e300"), "{e}");
    }

    /// `ros2 param describe`: the params file's comments, read-only except the limits,
    /// whose range is their bound; an empty `sensors.names` is a string array.
    #[test]
    fn parameters_are_described_as_the_params_file_says() {
        let map = hypoid_config::default_map();
        let p = NodeParams::from_map(&map).expect("defaults");
        let d: std::collections::BTreeMap<_, _> = descriptions(&map, &p).into_iter().collect();
        assert_eq!(d["publish_rate_hz"].description, "scalar topics, Hz");
        assert!(d["publish_rate_hz"].read_only && d["use_sim_time"].read_only && d["model"].read_only);
        let s = &d["limits.max_speed"];
        assert!(!s.read_only && s.floating_point_range == Some((0.0, p.limit_bounds.max_speed)), "{s:?}");
        assert_eq!(s.description, "rad/s (9549 rpm)");
        let names = map.get("sensors.names").expect("sensors.names");
        assert_eq!(to_ros_value("sensors.names", names), ParameterValue::StringArray(vec![]));
    }
}
