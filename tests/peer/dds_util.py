"""Cyclone DDS plumbing shared by the peer and its self-test stand-in: the
loopback-only configuration, the ROS-style QoS profiles, and a parameter-service
client that speaks what ros2-client's built-in parameter servers expect."""

import os
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.internal import InvalidSample
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

import ros_types as rt


def log(*args):
    # stdout carries exactly one JSON document; everything human goes to stderr.
    print("[peer]", *args, file=sys.stderr, flush=True)


def loopback_config() -> str:
    """Cyclone XML that keeps every packet on 127.0.0.1.

    Multicast is off, so discovery is unicast SPDP to the well-known ports of
    participant indices 0..MaxAutoParticipantIndex on 127.0.0.1; rustdds listens on
    exactly those ports (and itself sends SPDP to 127.0.0.1). The receive buffer is
    raised because rustdds bursts reliable fragments faster than a default 208 KiB
    buffer drains when Python is busy. The same text is built by tests/common/mod.rs
    (cyclone_env); this copy is the fallback for running the peer by hand, so that a
    forgotten CYCLONEDDS_URI never sends traffic off the machine.
    """
    return (
        '<CycloneDDS xmlns="https://cdds.io/config"><Domain Id="any">'
        "<General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
        "<AllowMulticast>false</AllowMulticast></General>"
        "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
        "<MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>"
        "<SPDPInterval>1s</SPDPInterval>"
        '<Peers><Peer address="127.0.0.1"/></Peers></Discovery>'
        '<Internal><SocketReceiveBufferSize min="default" max="4MB"/></Internal>'
        "</Domain></CycloneDDS>"
    )


def make_participant(domain: int) -> DomainParticipant:
    if not os.environ.get("CYCLONEDDS_URI"):
        os.environ["CYCLONEDDS_URI"] = loopback_config()
    return DomainParticipant(domain)


def qos_reliable(depth: int = 10, transient_local: bool = False) -> Qos:
    """ROS-style reliable QoS. depth 0 means KEEP_ALL (used on our readers so that a
    slow Python loop does not drop samples the node did deliver: history depth is not
    part of QoS matching, so this still matches a KEEP_LAST 10 writer)."""
    history = Policy.History.KeepAll if depth <= 0 else Policy.History.KeepLast(depth)
    durability = Policy.Durability.TransientLocal if transient_local else Policy.Durability.Volatile
    return Qos(
        Policy.Reliability.Reliable(duration(milliseconds=100)),
        durability,
        history,
    )


def qos_best_effort(depth: int = 10) -> Qos:
    """Sensor-data style QoS: matches a best-effort writer (the node's `scalar_qos:=best_effort`)."""
    history = Policy.History.KeepAll if depth <= 0 else Policy.History.KeepLast(depth)
    return Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile, history)


def take_valid(reader: DataReader, n: int = 256):
    """Take up to n samples, dropping the data-less ones Cyclone delivers for
    instance state changes (e.g. the remote writer going away)."""
    return [s for s in reader.take(N=n) if s is not None and getattr(s.sample_info, "valid_data", True)
            and not isinstance(s, InvalidSample)]


def writer_matched(w: DataWriter) -> int:
    return w.get_publication_matched_status().current_count


def reader_matched(r: DataReader) -> int:
    return r.get_subscription_matched_status().current_count


class ParamClient:
    """Client for the rcl_interfaces parameter services of one node.

    ros2-client 0.12.1 serves them with ServiceMapping::Enhanced (node.rs, spinner()):
    the request and reply payloads are the bare Request/Response structs, with no
    rmw_cyclonedds-style (client guid, sequence number) header in front. The server
    correlates through the RTPS inline-QoS related_sample_identity and, when a request
    lacks it (Cyclone never sends it), falls back to the request's own writer GUID and
    sequence number and logs a warning. It sends replies with related_sample_identity
    set, which Cyclone accepts and ignores. Because the Python API does not expose that
    identity, this client keeps one request outstanding at a time and takes the next
    reply; that is sound as long as no other client talks to the same node at once.

    Topics: rq/<fqn>/<service>Request and rr/<fqn>/<service>Reply, types
    rcl_interfaces::srv::dds_::<Service>_Request_/_Response_, QoS reliable, volatile,
    keep-last 1 on the server side.
    """

    SERVICES = {
        "get_parameters": (rt.GetParametersRequest, rt.GetParametersResponse),
        "set_parameters": (rt.SetParametersRequest, rt.SetParametersResponse),
        "list_parameters": (rt.ListParametersRequest, rt.ListParametersResponse),
    }

    def __init__(self, dp: DomainParticipant, node_fqn: str):
        self.endpoints = {}
        base = node_fqn.rstrip("/")
        for srv, (req_t, resp_t) in self.SERVICES.items():
            rq = Topic(dp, f"rq{base}/{srv}Request", req_t)
            rr = Topic(dp, f"rr{base}/{srv}Reply", resp_t)
            w = DataWriter(dp, rq, qos=qos_reliable(10))
            r = DataReader(dp, rr, qos=qos_reliable(0))
            self.endpoints[srv] = (w, r)

    def matched(self, srv: str = "get_parameters") -> bool:
        w, r = self.endpoints[srv]
        return writer_matched(w) > 0 and reader_matched(r) > 0

    def wait_matched(self, srvs, deadline: float) -> bool:
        while time.monotonic() < deadline:
            if all(self.matched(s) for s in srvs):
                return True
            time.sleep(0.01)
        return all(self.matched(s) for s in srvs)

    def call(self, srv: str, request, timeout: float = 3.0):
        """Send one request and return (response, round_trip_s), or (None, None)."""
        w, r = self.endpoints[srv]
        take_valid(r, 1000)  # stale replies (e.g. meant for an earlier, timed-out call)
        if not self.wait_matched([srv], time.monotonic() + timeout):
            log(f"service {srv}: not matched")
            return None, None
        t0 = time.monotonic()
        w.write(request)
        while time.monotonic() - t0 < timeout:
            got = take_valid(r, 10)
            if got:
                return got[0], time.monotonic() - t0
            time.sleep(0.002)
        log(f"service {srv}: no reply in {timeout}s")
        return None, None

    def get(self, names):
        resp, rtt = self.call("get_parameters", rt.GetParametersRequest(names=list(names)))
        if resp is None:
            return None, None
        if len(resp.values) != len(names):
            log(f"get_parameters: {len(names)} names but {len(resp.values)} values")
        # An undeclared name comes back NOT_SET (or is missing): report it as None.
        out = {n: None for n in names}
        for n, v in zip(names, resp.values):
            out[n] = rt.parameter_value_to_python(v)
        return out, rtt

    def set(self, params):
        """params: list of (name, ParameterValue); returns [{name, successful, reason}] in order."""
        req = rt.SetParametersRequest(parameters=[rt.Parameter(name=n, value=v) for n, v in params])
        resp, rtt = self.call("set_parameters", req)
        if resp is None:
            return None, None
        return [{"name": n, "successful": bool(res.successful), "reason": res.reason}
                for (n, _), res in zip(params, resp.results)], rtt

    def list(self, prefixes=(), depth=0):
        resp, rtt = self.call("list_parameters", rt.ListParametersRequest(prefixes=list(prefixes), depth=depth))
        if resp is None:
            return None, None
        return sorted(resp.result.names), rtt
