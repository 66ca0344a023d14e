"""Reads /rosout as `ros2 topic echo /rosout` or rqt_console would (rcl_interfaces/msg/Log,
reliable, transient local: the QoS rcl's rosout readers use), and, once the node's torque
command reader has matched, sends it one NaN torque command (which the node must reject
and warn about). Prints one JSON object: every Log record received, and what was sent."""
import argparse
import json
import math
import time

from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

import dds_util as du
import ros_types as rt


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--domain", type=int, required=True)
    p.add_argument("--node-fqn", default="/hypoid_dynamics")
    p.add_argument("--duration", type=float, default=4.0, help="read /rosout this long after sending, s")
    a = p.parse_args()
    dp = du.make_participant(a.domain)
    reader = DataReader(dp, Topic(dp, "rt/rosout", rt.Log), qos=du.qos_reliable(0, transient_local=True))
    base = "rt/" + a.node_fqn.strip("/")
    torque = DataWriter(dp, Topic(dp, f"{base}/cmd/input_torque", rt.Float64), qos=du.qos_reliable(10))
    logs = []

    def take() -> None:
        for s in du.take_valid(reader, 256):
            logs.append(
                {
                    "stamp": rt.time_to_float(s.stamp),
                    "level": int(s.level),
                    "name": s.name,
                    "msg": s.msg,
                    "file": s.file,
                    "function": s.function,
                    "line": int(s.line),
                    "t_wall": time.time(),
                }
            )

    t0 = time.monotonic()
    while du.writer_matched(torque) == 0:
        take()
        if time.monotonic() - t0 > 20.0:
            print(json.dumps({"ok": False, "error": "the node's command reader never matched", "logs": logs}))
            return 1
        time.sleep(0.05)
    sent_wall = time.time()
    torque.write(rt.Float64(data=math.nan))
    t1 = time.monotonic()
    while time.monotonic() - t1 < a.duration:
        take()
        time.sleep(0.05)
    print(json.dumps({"ok": True, "nan_sent_wall": sent_wall, "logs": logs}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
