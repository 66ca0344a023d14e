#!/usr/bin/env python3
"""Calls the node's parameter services in one client wire format and prints ONE JSON
document on stdout (logs on stderr). Used by tests/param_services.rs.

--format cdds: rmw_cyclonedds_cpp's format. Every request and reply body starts with
  `cdds_request_header_t { uint64_t guid; int64_t seq; }` (rmw_cyclonedds_cpp
  serdata.hpp / Serialization.cpp); the client writes its own guid and a fresh seq
  and accepts only the reply that echoes both (rmw_node.cpp rmw_send_request,
  rmw_take_response_request). The guid has its top bit set and one seq is above
  2**32, so that a server that truncates or reorders either field is caught.
--format bare: the bare Request/Response structs, with neither header nor related
  sample identity (what dds_util.ParamClient and peer.py send).

Calls, in order: get_parameters [publish_rate_hz, limits.max_speed, no.such.param],
list_parameters (all), set_parameters [limits.max_speed=<--set-speed>,
publish_rate_hz=10.0 (refused: start-up only)], get_parameters [limits.max_speed].
"""

import argparse
import json
import os
import sys
import time
import traceback

from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

import dds_util as du
import ros_types as rt
from dds_util import log

GET_NAMES = ["publish_rate_hz", "limits.max_speed", "no.such.param"]


def parse_args():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--format", choices=["cdds", "bare"], required=True)
    p.add_argument("--node-fqn", default="/hypoid_dynamics")
    p.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")))
    p.add_argument("--wait-discovery", type=float, default=30.0, help="seconds to wait for the services to match")
    p.add_argument("--timeout", type=float, default=3.0, help="seconds to wait for one reply before re-sending")
    p.add_argument("--attempts", type=int, default=5)
    p.add_argument("--set-speed", type=float, default=600.0)
    return p.parse_args()


def values_dict(names, values):
    out = {n: None for n in names}
    for n, v in zip(names, values):
        out[n] = rt.parameter_value_to_python(v)
    return out


def set_request_params(speed):
    return [
        rt.Parameter(name="limits.max_speed", value=rt.ParameterValue(type=rt.PARAMETER_DOUBLE, double_value=speed)),
        rt.Parameter(name="publish_rate_hz", value=rt.ParameterValue(type=rt.PARAMETER_DOUBLE, double_value=10.0)),
    ]


class CddsClient:
    """Parameter client in rmw_cyclonedds_cpp's format."""

    SERVICES = {
        "get_parameters": (rt.CddsGetParametersRequest, rt.CddsGetParametersResponse),
        "set_parameters": (rt.CddsSetParametersRequest, rt.CddsSetParametersResponse),
        "list_parameters": (rt.CddsListParametersRequest, rt.CddsListParametersResponse),
    }

    def __init__(self, dp, fqn, args):
        self.args = args
        # rmw_cyclonedds_cpp uses the request writer's instance handle, a 64-bit
        # number; take one with the top bit set (a uint64 beyond int64's range).
        self.guid = (1 << 63) | int.from_bytes(os.urandom(8), "little") >> 1
        self.next_seq = 7
        self.undecodable = 0
        self.foreign = []  # replies that did not echo (guid, seq) of the call in flight
        self.endpoints = {}
        base = fqn.rstrip("/")
        for srv, (req_t, resp_t) in self.SERVICES.items():
            w = DataWriter(dp, Topic(dp, f"rq{base}/{srv}Request", req_t), qos=du.qos_reliable(10))
            r = DataReader(dp, Topic(dp, f"rr{base}/{srv}Reply", resp_t), qos=du.qos_reliable(0))
            self.endpoints[srv] = (w, r)

    def matched(self):
        return all(du.writer_matched(w) > 0 and du.reader_matched(r) > 0 for w, r in self.endpoints.values())

    def take(self, r):
        # One sample at a time: a reply in another client's format (e.g. a bare one to
        # an rmw_fastrtps-style client on the same topic) may not decode with the
        # header; it is dropped and counted, as rmw_cyclonedds_cpp drops it.
        out = []
        for _ in range(10):
            try:
                got = du.take_valid(r, 1)
            except Exception as e:  # noqa: BLE001
                self.undecodable += 1
                log(f"undecodable reply: {e!r}")
                continue
            if not got:
                break
            out.extend(got)
        return out

    def call(self, srv, make_request, seq=None):
        """make_request(guid, seq) -> request. Returns a dict describing the exchange."""
        w, r = self.endpoints[srv]
        for attempt in range(1, self.args.attempts + 1):
            if seq is None or attempt > 1:
                seq_now = self.next_seq
                self.next_seq += 1
            else:
                seq_now = seq
            w.write(make_request(self.guid, seq_now))
            t0 = time.monotonic()
            while time.monotonic() - t0 < self.args.timeout:
                for s in self.take(r):
                    if s.guid == self.guid and s.seq == seq_now:
                        return {"reply": s, "seq": seq_now, "attempts": attempt, "rtt": time.monotonic() - t0}
                    self.foreign.append({"srv": srv, "guid": str(s.guid), "seq": s.seq, "expected_seq": seq_now})
                time.sleep(0.002)
            log(f"{srv}: no reply to seq {seq_now} in {self.args.timeout}s")
        return None

    def run(self):
        out = {"guid": str(self.guid)}
        g = self.call("get_parameters", lambda guid, seq: rt.CddsGetParametersRequest(guid=guid, seq=seq, names=GET_NAMES))
        if g:
            out["get"] = {"values": values_dict(GET_NAMES, g["reply"].values), "seq": g["seq"], "attempts": g["attempts"]}
        # A sequence number above 2**32: both 32-bit halves must come back in place.
        lst = self.call("list_parameters", lambda guid, seq: rt.CddsListParametersRequest(guid=guid, seq=seq),
                        seq=(1 << 33) + 5)
        if lst:
            out["list"] = {"names": sorted(lst["reply"].result.names), "seq": lst["seq"], "attempts": lst["attempts"]}
        st = self.call("set_parameters", lambda guid, seq: rt.CddsSetParametersRequest(
            guid=guid, seq=seq, parameters=set_request_params(self.args.set_speed)))
        if st:
            out["set"] = {"results": [{"successful": bool(x.successful), "reason": x.reason} for x in st["reply"].results],
                          "seq": st["seq"], "attempts": st["attempts"]}
        g2 = self.call("get_parameters", lambda guid, seq: rt.CddsGetParametersRequest(
            guid=guid, seq=seq, names=["limits.max_speed"]))
        if g2:
            out["get_after_set"] = {"values": values_dict(["limits.max_speed"], g2["reply"].values), "seq": g2["seq"]}
        out["foreign_replies"] = self.foreign
        out["undecodable_replies"] = self.undecodable
        return out


def run_bare(pc, args):
    out = {}

    def retry(f):
        for _ in range(args.attempts):
            res, _rtt = f()
            if res is not None:
                return res
        return None

    vals = retry(lambda: pc.get(GET_NAMES))
    if vals is not None:
        out["get"] = {"values": vals}
    names = retry(lambda: pc.list())
    if names is not None:
        out["list"] = {"names": names}
    req = [(p.name, p.value) for p in set_request_params(args.set_speed)]
    res = retry(lambda: pc.set(req))
    if res is not None:
        out["set"] = {"results": [{"successful": x["successful"], "reason": x["reason"]} for x in res]}
    vals2 = retry(lambda: pc.get(["limits.max_speed"]))
    if vals2 is not None:
        out["get_after_set"] = {"values": vals2}
    return out


def main():
    args = parse_args()
    fqn = "/" + args.node_fqn.strip("/")
    dp = du.make_participant(args.domain)
    report = {"ok": False, "format": args.format}
    try:
        if args.format == "cdds":
            client = CddsClient(dp, fqn, args)
            matched = client.matched
        else:
            pc = du.ParamClient(dp, fqn)
            matched = lambda: all(pc.matched(s) for s in pc.SERVICES)  # noqa: E731
        deadline = time.monotonic() + args.wait_discovery
        while not matched() and time.monotonic() < deadline:
            time.sleep(0.05)
        report["matched"] = matched()
        if not report["matched"]:
            log("parameter services not matched")
        else:
            # The node's reply writers may not have matched our readers yet even
            # though ours have matched them: a call that is lost is sent again.
            if args.format == "cdds":
                report.update(client.run())
            else:
                report.update(run_bare(pc, args))
        report["ok"] = all(k in report for k in ("get", "list", "set", "get_after_set"))
    except Exception:  # report, never hang
        report["error"] = traceback.format_exc()
        log(report["error"])
    print(json.dumps(report), flush=True)
    return 0 if report["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
