"""Publishes commands a node must not take: `--mode malformed` sends bodies that do not
decode under the right type name (a 1-byte struct named std_msgs/Float64), `--mode
wrongtype` sends geometry_msgs/Vector3 on the Float64 torque topic (Cyclone itself
refuses to match that, so this mode checks nothing of the node; tests/resilience.rs
uses a rustdds writer, which does not check types, for that case). Meanwhile it reads
/diagnostics and prints the last status values of the node as JSON."""
import argparse
import json
import sys
import time
from dataclasses import dataclass

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import uint8
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

import dds_util as du
import ros_types as rt


@dataclass
class NotAFloat64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    data: uint8 = 0


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--domain", type=int, required=True)
    p.add_argument("--node-fqn", default="/hypoid_dynamics")
    p.add_argument("--mode", choices=["malformed", "wrongtype"], required=True)
    p.add_argument("--count", type=int, default=2000)
    p.add_argument("--duration", type=float, default=4.0)
    a = p.parse_args()
    base = "rt/" + a.node_fqn.strip("/")
    dp = du.make_participant(a.domain)
    if a.mode == "malformed":
        w = DataWriter(dp, Topic(dp, f"{base}/cmd/input_torque", NotAFloat64), qos=du.qos_reliable(10))
        make = lambda i: NotAFloat64(data=i % 256)  # noqa: E731
    else:
        w = DataWriter(dp, Topic(dp, f"{base}/cmd/input_torque", rt.Vector3), qos=du.qos_reliable(10))
        make = lambda i: rt.Vector3(x=123.456, y=0.0, z=0.0)  # noqa: E731
    diag = DataReader(dp, Topic(dp, "rt/diagnostics", rt.DiagnosticArray), qos=du.qos_reliable(0))
    # Send only once the node's command reader has matched: unmatched samples of a
    # volatile writer are simply lost, and the test would pass for nothing.
    t0 = time.monotonic()
    while a.mode == "malformed" and du.writer_matched(w) == 0:
        if time.monotonic() - t0 > 20.0:
            print(json.dumps({"ok": False, "error": "the node's command reader never matched"}))
            return 1
        time.sleep(0.05)
    last = None
    t0 = time.monotonic()
    sent = 0
    while time.monotonic() - t0 < a.duration or last is None:
        if time.monotonic() - t0 > a.duration + 20.0:
            break
        if sent < a.count:
            for _ in range(100):
                w.write(make(sent))
                sent += 1
        for m in du.take_valid(diag):
            for s in m.status:
                if "real-time model" in s.name:
                    last = {kv.key: kv.value for kv in s.values}
        time.sleep(0.01)
    print(json.dumps({"ok": True, "sent": sent, "diagnostics": last}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
