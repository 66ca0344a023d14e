"""A Cyclone subscriber that watches the node across an outage longer than the DDS
participant lease (issue 29 item 10), for tests/lease.rs.

Runs inside a private network namespace (`unshare -rn`), where it brings loopback up,
starts the node (the command after `--`), matches a reliable reader on mesh_force and
receives for --before seconds. Then, by --mode:
  stop-node: SIGSTOP the node for --pause seconds, then SIGCONT;
  blackout:  take loopback down for --pause seconds (no datagram passes either way),
             then up again.
This peer announces a lease of --lease seconds, so an outage of --pause > lease + 2 s
(rustdds checks leases every 2 s) makes the node drop it. The peer keeps receiving for
--after seconds after the outage and prints one JSON report on stdout:
  first_after:     seconds from the end of the outage to its first sample (null: none);
  recovered_after: seconds from the end of the outage to the start of the sample flow
                   that lasts to the end of the watch (no gap > 1 s, the last sample
                   within 1 s of the end); null when samples had stopped by then.
The node is stopped with SIGINT at the end; its stderr goes to --node-log."""
import argparse
import json
import os
import signal
import subprocess
import sys
import time

from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

import dds_util as du
import ros_types as rt

GAP = 1.0


def lo(state: str) -> None:
    subprocess.run(["ip", "link", "set", "lo", state], check=True)


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--domain", type=int, required=True)
    p.add_argument("--mode", choices=["stop-node", "blackout"], required=True)
    p.add_argument("--pause", type=float, default=7.0)
    p.add_argument("--before", type=float, default=1.0)
    p.add_argument("--after", type=float, default=7.0)
    p.add_argument("--lease", type=float, default=3.0)
    p.add_argument("--match-timeout", type=float, default=20.0)
    p.add_argument("--node-log", required=True)
    p.add_argument("node", nargs=argparse.REMAINDER)
    a = p.parse_args()
    node_cmd = a.node[1:] if a.node[:1] == ["--"] else a.node

    lo("up")
    uri = os.environ.get("CYCLONEDDS_URI") or du.loopback_config()
    os.environ["CYCLONEDDS_URI"] = uri.replace(
        "<Discovery>", f"<Discovery><LeaseDuration>{a.lease}s</LeaseDuration>", 1)

    report = {"mode": a.mode, "pause": a.pause, "lease": a.lease}
    with open(a.node_log, "w") as log:
        node = subprocess.Popen(node_cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=log)
    try:
        dp = du.make_participant(a.domain)
        reader = DataReader(dp, Topic(dp, "rt/hypoid_dynamics/mesh_force", rt.MeshForce), qos=du.qos_reliable(0))
        t0 = time.monotonic()
        got = []
        while not got and time.monotonic() - t0 < a.match_timeout:
            got = du.take_valid(reader)
            time.sleep(0.005)
        if not got:
            report["error"] = f"no mesh_force sample within {a.match_timeout} s"
            return finish(report, node)
        report["first_sample_s"] = round(time.monotonic() - t0, 3)

        def receive(seconds):
            """Receive times (monotonic) of the samples taken during `seconds`."""
            times = []
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                n = len(du.take_valid(reader, 1000))
                if n:
                    times.append(time.monotonic())
                time.sleep(0.005)
            return times

        report["before_batches"] = len(receive(a.before))
        if a.mode == "stop-node":
            os.kill(node.pid, signal.SIGSTOP)
            receive(a.pause)
            os.kill(node.pid, signal.SIGCONT)
        else:
            lo("down")
            receive(a.pause)
            lo("up")
        t_resume = time.monotonic()
        times = receive(a.after)
        t_end = time.monotonic()
        report["after_batches"] = len(times)
        report["first_after"] = round(times[0] - t_resume, 3) if times else None
        recovered = None
        if times and t_end - times[-1] <= GAP:
            start = times[-1]
            for prev, cur in zip(reversed(times[:-1]), reversed(times)):
                if cur - prev > GAP:
                    break
                start = prev
            recovered = round(max(0.0, start - t_resume), 3)
        report["recovered_after"] = recovered
        return finish(report, node)
    except BaseException:
        node.kill()
        raise


def finish(report, node) -> int:
    if node.poll() is None:
        node.send_signal(signal.SIGINT)
        try:
            node.wait(10)
        except subprocess.TimeoutExpired:
            node.kill()
            node.wait()
    report["node_exit"] = node.returncode
    report["ok"] = "error" not in report
    print(json.dumps(report), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
