"""A subscriber that stays for a long run and keeps nothing: it reads mesh_force and
waveform (reliable, as a logging tool would) for --duration seconds and prints the
counts. For tests/soak.rs."""
import argparse
import json
import time

from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

import dds_util as du
import ros_types as rt


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--domain", type=int, required=True)
    p.add_argument("--node-fqn", default="/hypoid_dynamics")
    p.add_argument("--duration", type=float, required=True)
    a = p.parse_args()
    dp = du.make_participant(a.domain)
    base = "rt/" + a.node_fqn.strip("/")
    readers = {
        "mesh_force": DataReader(dp, Topic(dp, f"{base}/mesh_force", rt.MeshForce), qos=du.qos_reliable(0)),
        "waveform": DataReader(dp, Topic(dp, f"{base}/waveform", rt.DynamicsWaveform), qos=du.qos_reliable(0)),
    }
    counts = {k: 0 for k in readers}
    t0 = time.monotonic()
    while time.monotonic() - t0 < a.duration:
        for k, r in readers.items():
            counts[k] += len(du.take_valid(r, 512))
        time.sleep(0.01)
    print(json.dumps({"ok": all(v > 0 for v in counts.values()), "counts": counts}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
