"""A reader that stops acknowledging: subscribes reliably (keep-all, at most 20 samples
held) to every output of the node, never reads, and sleeps. Once its 20 samples are
held, Cyclone can take no more, so it stops acknowledging what the node sends: the
"one client starves everyone" case of issue 10. Prints "ready" once created."""
import argparse
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

import dds_util as du
import ros_types as rt


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--domain", type=int, required=True)
    p.add_argument("--node-fqn", default="/hypoid_dynamics")
    p.add_argument("--duration", type=float, default=30.0)
    a = p.parse_args()
    base = "rt/" + a.node_fqn.strip("/")
    dp = du.make_participant(a.domain)
    qos = Qos(
        Policy.Reliability.Reliable(duration(milliseconds=100)),
        Policy.Durability.Volatile,
        Policy.History.KeepAll,
        Policy.ResourceLimits(max_samples=20, max_instances=1, max_samples_per_instance=20),
    )
    readers = [
        DataReader(dp, Topic(dp, f"{base}/{name}", ty), qos=qos)
        for name, ty in [
            ("mesh_force", rt.MeshForce),
            ("pinion_bearing_force", rt.WrenchStamped),
            ("gear_bearing_force", rt.WrenchStamped),
            ("transmission_error", rt.TransmissionError),
            ("waveform", rt.DynamicsWaveform),
        ]
    ]
    readers.append(DataReader(dp, Topic(dp, "rt/diagnostics", rt.DiagnosticArray), qos=qos))
    print("ready", flush=True)
    time.sleep(a.duration)
    return 0 if readers else 1


if __name__ == "__main__":
    sys.exit(main())
