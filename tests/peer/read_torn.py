"""Reads a bag directory whose recording stopped on a full disk, as a user's tools would:
each MCAP file linearly with PyPI `mcap` (a file without a summary is still readable
that way), and metadata.yaml with ruamel.yaml. argv[1]: the bag directory. Prints one
JSON object: per file its message count, whether it ends with the MCAP magic, and the
counts metadata.yaml gives; leftover temporaries in the directory."""
import json
import sys
from pathlib import Path

from mcap.reader import NonSeekingReader
from ruamel.yaml import YAML

MAGIC = b"\x89MCAP0\r\n"


def main(d: Path) -> None:
    meta = YAML(typ="safe").load((d / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    files = {}
    for f in sorted(d.glob("*.mcap")):
        data = f.read_bytes()
        n = 0
        with open(f, "rb") as fh:
            for _ in NonSeekingReader(fh, validate_crcs=True).iter_messages():
                n += 1
        files[f.name] = {"messages": n, "closed": data.endswith(MAGIC) and data.startswith(MAGIC), "bytes": len(data)}
    print(json.dumps({
        "files": files,
        "metadata_files": {x["path"]: x["message_count"] for x in meta["files"]},
        "metadata_total": meta["message_count"],
        "leftovers": sorted(p.name for p in d.iterdir() if p.name.endswith(".tmp")),
    }))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
