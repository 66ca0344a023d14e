"""Decode a ROS 2 MCAP file with the independent readers PyPI `mcap` + `mcap-ros2-support`
(the schema rules Foxglove and rosbag2 use) and print one JSON summary on stdout."""
import json
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main(path):
    out = {"topics": {}, "mesh_force": [], "waveform": []}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        out["profile"] = reader.get_header().profile
        summary = reader.get_summary()
        for ch in summary.channels.values():
            out["topics"][ch.topic] = {
                "type": summary.schemas[ch.schema_id].name,
                "schema_encoding": summary.schemas[ch.schema_id].encoding,
                "encoding": ch.message_encoding,
                "qos": ch.metadata.get("offered_qos_profiles", ""),
                "type_hash": ch.metadata.get("topic_type_hash", ""),
                "count": 0,
            }
        for _schema, channel, message, ros in reader.iter_decoded_messages():
            t = out["topics"][channel.topic]
            t["count"] += 1
            if channel.topic.endswith("/mesh_force"):
                stamp = ros.header.stamp.sec * 1_000_000_000 + ros.header.stamp.nanosec
                out["mesh_force"].append([stamp, ros.force, message.publish_time, message.log_time])
            elif channel.topic.endswith("/waveform"):
                out["waveform"].append([ros.first_index, len(ros.mesh_force)])
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1])
