//! The node's parameter services (ros2-client's, `ServiceMapping::Auto`, vendored patch
//! "service-formats") answer each client in its own wire format:
//! * rmw_cyclonedds_cpp: a 16-byte `cdds_request_header_t { uint64 guid; int64 seq }`
//!   before the request and reply bodies; the reply echoes it (a Cyclone DDS client in
//!   tests/peer/param_services.py, `--format cdds`);
//! * rmw_fastrtps_cpp: bare bodies; the request carries a related sample identity
//!   (the client's reply-reader GUID, sequence number unknown), the reply one that
//!   names that reader and the request's sequence number (a rustdds client here, as
//!   Cyclone's Python API cannot read or write inline QoS);
//! * bare bodies with no related sample identity at all, as ros2-client's own
//!   Enhanced client and the earlier tests' Cyclone peer send them (`--format bare`).
//!
//! Each test starts the node on its own ROS_DOMAIN_ID, discovery on loopback.

mod common;

use std::time::{Duration, Instant};

use rustdds::no_key::{DataReader, DataWriter};
use rustdds::policy::{Durability, History, Reliability};
use rustdds::rpc::SampleIdentity;
use rustdds::{
    DomainParticipant, DomainParticipantBuilder, QosPolicies, QosPolicyBuilder, RTPSEntity, SequenceNumber, TopicKind,
    WriteOptionsBuilder,
};
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// The node with recording off, on `domain`.
fn start_node(domain: u32) -> common::NodeProcess {
    common::NodeProcess::spawn(domain, &["node", "--ros-args", "-p", "record.enabled:=false"])
}

fn python_client(domain: u32, format: &str) -> common::PeerProcess {
    let mut cmd = common::python_command("param_services.py", domain);
    cmd.args(["--format", format, "--node-fqn", "/hypoid_dynamics", "--wait-discovery", "40"]);
    common::PeerProcess::spawn(cmd)
}

/// What both Python formats must have got back (see param_services.py for the calls).
fn check_python_report(r: &Value, node_log: &str) {
    let ctx = format!("report {r}\nnode log:\n{node_log}");
    let get = &r["get"]["values"];
    let rate = get["publish_rate_hz"].as_f64().unwrap_or_else(|| panic!("publish_rate_hz; {ctx}"));
    assert!(rate > 0.0, "{ctx}");
    assert!(get["limits.max_speed"].as_f64().is_some(), "{ctx}");
    assert!(get["no.such.param"].is_null(), "an undeclared name is NOT_SET; {ctx}");
    let names: Vec<&str> = r["list"]["names"].as_array().expect("names").iter().filter_map(Value::as_str).collect();
    for n in ["publish_rate_hz", "limits.max_speed", "use_sim_time"] {
        assert!(names.contains(&n), "list_parameters lacks {n}; {ctx}");
    }
    let results = r["set"]["results"].as_array().expect("results");
    assert_eq!(results.len(), 2, "{ctx}");
    assert_eq!(results[0]["successful"], true, "limits.max_speed is settable; {ctx}");
    assert_eq!(results[1]["successful"], false, "publish_rate_hz is start-up only; {ctx}");
    assert_eq!(r["get_after_set"]["values"]["limits.max_speed"].as_f64(), Some(600.0), "{ctx}");
}

#[test]
fn answers_rmw_cyclonedds_requests_with_their_header_echoed() {
    let domain = common::free_domain();
    let node = start_node(domain);
    let r = python_client(domain, "cdds").wait_json(Duration::from_secs(120));
    let (code, log) = node.stop();
    assert_eq!(code, Some(0), "node exit; log:\n{log}");
    check_python_report(&r, &log);
    // The client accepted only replies echoing its guid (top bit set) and each call's
    // seq (one of them above 2^32): every call got its own reply.
    assert_eq!(r["list"]["seq"].as_i64(), Some((1i64 << 33) + 5), "{r}");
    for call in ["get", "list", "set", "get_after_set"] {
        assert!(r[call]["seq"].as_i64().is_some(), "{call}: {r}");
    }
    // Late replies to a re-sent call still echo this client's guid.
    for f in r["foreign_replies"].as_array().expect("foreign_replies") {
        assert_eq!(f["guid"], r["guid"], "a reply with another guid: {r}");
    }
    assert!(!log.contains("Deserialization"), "node log:\n{log}");
}

#[test]
fn bare_requests_without_related_identity_are_still_answered() {
    let domain = common::free_domain();
    let node = start_node(domain);
    let r = python_client(domain, "bare").wait_json(Duration::from_secs(120));
    let (code, log) = node.stop();
    assert_eq!(code, Some(0), "node exit; log:\n{log}");
    check_python_report(&r, &log);
}

// ------------------------------------------------------------ rmw_fastrtps_cpp's format

/// rcl_interfaces/srv/GetParameters, fields in .srv order (independent of
/// ros2-client's own definitions).
#[derive(Serialize, Deserialize, Clone, Debug)]
struct GetParametersRequest {
    names: Vec<String>,
}

#[derive(Serialize, Deserialize, Clone, Debug)]
struct ParameterValue {
    ptype: u8,
    bool_value: bool,
    integer_value: i64,
    double_value: f64,
    string_value: String,
    byte_array_value: Vec<u8>,
    bool_array_value: Vec<bool>,
    integer_array_value: Vec<i64>,
    double_array_value: Vec<f64>,
    string_array_value: Vec<String>,
}

#[derive(Serialize, Deserialize, Clone, Debug)]
struct GetParametersResponse {
    values: Vec<ParameterValue>,
}

const PARAMETER_DOUBLE: u8 = 3;
const PARAMETER_NOT_SET: u8 = 0;

fn participant(domain: u32) -> DomainParticipant {
    DomainParticipantBuilder::new(domain as u16)
        .with_only_networks([std::net::IpAddr::from([127, 0, 0, 1])])
        .build()
        .expect("participant")
}

/// rmw_qos_profile_services_default: reliable, volatile, keep last 10.
fn services_qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::Reliable { max_blocking_time: rustdds::Duration::from_millis(100) })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
        .build()
}

struct FastRtpsClient {
    writer: DataWriter<GetParametersRequest>,
    reader: DataReader<GetParametersResponse>,
}

impl FastRtpsClient {
    fn new(dp: &DomainParticipant) -> FastRtpsClient {
        let q = services_qos();
        let rq = dp
            .create_topic(
                "rq/hypoid_dynamics/get_parametersRequest".into(),
                "rcl_interfaces::srv::dds_::GetParameters_Request_".into(),
                &q,
                TopicKind::NoKey,
            )
            .expect("request topic");
        let rr = dp
            .create_topic(
                "rr/hypoid_dynamics/get_parametersReply".into(),
                "rcl_interfaces::srv::dds_::GetParameters_Response_".into(),
                &q,
                TopicKind::NoKey,
            )
            .expect("reply topic");
        let writer =
            dp.create_publisher(&q).expect("publisher").create_datawriter_no_key_cdr(&rq, None).expect("writer");
        let reader =
            dp.create_subscriber(&q).expect("subscriber").create_datareader_no_key_cdr(&rr, None).expect("reader");
        FastRtpsClient { writer, reader }
    }

    /// Call get_parameters until a reply comes back whose related sample identity is
    /// `expected(request identity)`, re-sending every second (the node's reply writer
    /// may match our reader after our writer matched its reader). `related` is the
    /// related sample identity put on the request, if any. Returns the reply and every
    /// (related identity, body) received, for the caller to check.
    #[allow(clippy::type_complexity)]
    fn call(
        &mut self,
        names: &[&str],
        related: Option<SampleIdentity>,
        expected: impl Fn(SampleIdentity) -> SampleIdentity,
        limit: Duration,
    ) -> CallResult {
        let request = GetParametersRequest { names: names.iter().map(|s| s.to_string()).collect() };
        let t0 = Instant::now();
        let mut sent = Vec::new();
        let mut got = Vec::new();
        while t0.elapsed() < limit {
            let opts = WriteOptionsBuilder::new().related_sample_identity_opt(related).build();
            let id = self.writer.write_with_options(request.clone(), opts).expect("write request");
            sent.push(id);
            let t1 = Instant::now();
            while t1.elapsed() < Duration::from_secs(1) {
                while let Ok(Some(s)) = self.reader.take_next_sample() {
                    let rsi = s.sample_info().related_sample_identity();
                    let body = s.into_value();
                    got.push((rsi, body.clone()));
                    if rsi.is_some() && sent.iter().any(|&id| rsi == Some(expected(id))) {
                        return (Some(body), sent, got);
                    }
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        (None, sent, got)
    }
}

fn check_values(values: &[ParameterValue], ctx: &str) {
    assert_eq!(values.len(), 3, "{ctx}");
    assert_eq!(values[0].ptype, PARAMETER_DOUBLE, "publish_rate_hz; {ctx}");
    assert!(values[0].double_value > 0.0, "{ctx}");
    assert_eq!(values[1].ptype, PARAMETER_DOUBLE, "limits.max_speed; {ctx}");
    assert_eq!(values[2].ptype, PARAMETER_NOT_SET, "no.such.param; {ctx}");
}

const NAMES: [&str; 3] = ["publish_rate_hz", "limits.max_speed", "no.such.param"];

/// The reply that matched, the identities of the requests sent, and every reply seen
/// with its related sample identity.
type CallResult =
    (Option<GetParametersResponse>, Vec<SampleIdentity>, Vec<(Option<SampleIdentity>, GetParametersResponse)>);

/// A call as rmw_fastrtps_cpp's __rmw_send_request makes it: related sample identity =
/// the client's reply reader GUID with SEQUENCENUMBER_UNKNOWN. Its __rmw_take_response
/// accepts a reply whose related identity names that reader (or the request writer) and
/// takes the sequence number from it: the server must send (reader GUID, the request's
/// own sequence number).
fn fastrtps_call(client: &mut FastRtpsClient, timeout: Duration) -> CallResult {
    let reader_guid = client.reader.guid();
    let related = SampleIdentity { writer_guid: reader_guid, sequence_number: SequenceNumber::UNKNOWN };
    client.call(
        &NAMES,
        Some(related),
        |id| SampleIdentity { writer_guid: reader_guid, sequence_number: id.sequence_number },
        timeout,
    )
}

#[test]
fn answers_rmw_fastrtps_requests_by_related_sample_identity() {
    let domain = common::free_domain();
    let node = start_node(domain);
    let dp = participant(domain);
    let mut client = FastRtpsClient::new(&dp);
    let reader_guid = client.reader.guid();
    let (reply, sent, got) = fastrtps_call(&mut client, Duration::from_secs(40));
    let ctx = format!("sent {sent:?}\nreplies {got:?}");
    let reply = reply.unwrap_or_else(|| panic!("no reply naming our reader and a request's seq; {ctx}"));
    check_values(&reply.values, &ctx);
    // Every reply (also to re-sent requests) names our reader and one of our requests.
    for (rsi, body) in &got {
        let rsi = rsi.unwrap_or_else(|| panic!("a reply without related sample identity; {ctx}"));
        assert_eq!(rsi.writer_guid, reader_guid, "{ctx}");
        assert!(sent.iter().any(|id| id.sequence_number == rsi.sequence_number), "{ctx}");
        check_values(&body.values, &ctx);
    }

    // A bare request with no related identity at all (ros2-client's Enhanced client):
    // the reply names the request itself (writer GUID, sequence number).
    let (reply, sent, got) = client.call(&NAMES, None, |id| id, Duration::from_secs(20));
    let ctx = format!("sent {sent:?}\nreplies {got:?}");
    check_values(&reply.unwrap_or_else(|| panic!("no reply naming the request; {ctx}")).values, &ctx);

    drop(client);
    let (code, log) = node.stop();
    assert_eq!(code, Some(0), "node exit; log:\n{log}");
    assert!(!log.contains("Deserialization"), "node log:\n{log}");
}

/// rmw_cyclonedds_cpp's and rmw_fastrtps_cpp's formats at once against one node: each
/// client gets its replies in its own format. (Both see all replies on the shared
/// reply topics, as in ROS; each keeps only its own. The bare Python client is left
/// out: it takes whichever reply comes first, so it needs the node to itself.)
#[test]
fn answers_both_rmw_formats_at_once_on_one_node() {
    let domain = common::free_domain();
    let node = start_node(domain);
    let cdds = python_client(domain, "cdds");
    let dp = participant(domain);
    let mut client = FastRtpsClient::new(&dp);
    let (reply, sent, got) = fastrtps_call(&mut client, Duration::from_secs(60));
    let r_cdds = cdds.wait_json(Duration::from_secs(120));
    drop(client);
    let (code, log) = node.stop();
    assert_eq!(code, Some(0), "node exit; log:\n{log}");
    let ctx = format!("sent {sent:?}\nreplies {got:?}");
    check_values(&reply.unwrap_or_else(|| panic!("no Fast DDS-style reply; {ctx}")).values, &ctx);
    check_python_report(&r_cdds, &log);
}
