"""Decode a ROS 2 MCAP file with the independent readers PyPI `mcap` + `mcap-ros2-support`
(the schema rules Foxglove and rosbag2 use) and print one JSON summary on stdout."""
import json
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main(path):
    out = {"topics": {}, "mesh_force": [], "waveform": [], "sensors": {}}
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
            elif "/sensors/" in channel.topic:
                # Virtual sensors: waveform blocks as [first_index, length, stamp ns, name,
                # unit, sample_rate], levels as [stamp ns, rms, level_db, window_duration].
                stamp = ros.header.stamp.sec * 1_000_000_000 + ros.header.stamp.nanosec
                rows = out["sensors"].setdefault(channel.topic, [])
                if channel.topic.endswith("/waveform"):
                    rows.append([ros.first_index, len(ros.samples), stamp, ros.name, ros.unit, ros.sample_rate])
                else:
                    rows.append([stamp, ros.rms, ros.level_db, ros.window_duration])
            elif channel.topic.endswith("/waveform"):
                out["waveform"].append([ros.first_index, len(ros.mesh_force), ros.header.stamp.sec * 1_000_000_000 + ros.header.stamp.nanosec])
        out["metadata"] = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1])
