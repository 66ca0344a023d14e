"""Reads /tf_static as tf2_ros' StaticTransformListener does (tf2_msgs/msg/TFMessage,
reliable, transient local, keep last 1) after joining late, and the frame_id of a few
output messages. Prints one JSON object: the transforms and the frame ids."""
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
    p.add_argument("--timeout", type=float, default=20.0)
    a = p.parse_args()
    dp = du.make_participant(a.domain)
    tf = DataReader(dp, Topic(dp, "rt/tf_static", rt.TFMessage), qos=du.qos_reliable(1, transient_local=True))
    base = "rt/" + a.node_fqn.strip("/")
    readers = {
        "mesh_force": DataReader(dp, Topic(dp, f"{base}/mesh_force", rt.MeshForce), qos=du.qos_reliable(0)),
        "transmission_error": DataReader(
            dp, Topic(dp, f"{base}/transmission_error", rt.TransmissionError), qos=du.qos_reliable(0)
        ),
        "pinion_bearing_force": DataReader(
            dp, Topic(dp, f"{base}/pinion_bearing_force", rt.WrenchStamped), qos=du.qos_reliable(0)
        ),
        "gear_bearing_force": DataReader(
            dp, Topic(dp, f"{base}/gear_bearing_force", rt.WrenchStamped), qos=du.qos_reliable(0)
        ),
        "waveform": DataReader(dp, Topic(dp, f"{base}/waveform", rt.DynamicsWaveform), qos=du.qos_reliable(0)),
    }
    transforms = None
    frames = {}
    t0 = time.monotonic()
    while time.monotonic() - t0 < a.timeout and (transforms is None or len(frames) < len(readers)):
        for s in du.take_valid(tf, 8):
            transforms = [
                {
                    "parent": t.header.frame_id,
                    "child": t.child_frame_id,
                    "xyz": [t.transform.translation.x, t.transform.translation.y, t.transform.translation.z],
                    "xyzw": [t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
                             t.transform.rotation.w],
                }
                for t in s.transforms
            ]
        for name, r in readers.items():
            for s in du.take_valid(r, 64):
                frames[name] = s.header.frame_id
        time.sleep(0.02)
    ok = transforms is not None and len(frames) == len(readers)
    print(json.dumps({"ok": ok, "transforms": transforms, "frames": frames}))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
