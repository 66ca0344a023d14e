#!/usr/bin/env python3
"""Third-party DDS peer for the hypoid_dynamics integration tests.

An independent implementation (Eclipse Cyclone DDS, not rustdds) plays the part of
a ROS 2 application: it commands the node (speed, torque, optional /clock), calls
its parameter services, records everything the node publishes, and prints ONE JSON
document on stdout when the scenario ends. Logs go to stderr.

Times: every `t` in the output is seconds on this process's monotonic clock relative
to the scenario start (after the discovery wait), so values before the start are
negative. `t0_wall` is the wall-clock time of that start, which lets a test relate
message stamps (ROS time; wall time unless use_sim_time) to receive times.

Floats that are not finite (NaN, inf) are written as null, since JSON has no NaN;
each topic's `nonfinite` counts them, so a test can still assert on them.
"""

import argparse
import json
import math
import os
import sys
import time
import traceback

from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

import dds_util as du
import ros_types as rt
from dds_util import log

ANY_STATE = SampleState.Any | ViewState.Any | InstanceState.Any


def finite(x):
    x = float(x)
    return x if math.isfinite(x) else None


def parse_time_value(text: str):
    t, sep, v = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"expected T=VALUE, got {text!r}")
    return float(t), float(v)


def parse_set(text: str):
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return name, value


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--domain", type=int, default=None, help="DDS domain (default: $ROS_DOMAIN_ID or 0)")
    p.add_argument("--node-fqn", default="/hypoid_dynamics", help="fully qualified node name; topics are private to it")
    p.add_argument("--duration", type=float, default=2.0, help="scenario length in seconds after discovery")
    p.add_argument("--wait-discovery", type=float, default=10.0, help="max seconds to wait for endpoint matching")
    p.add_argument("--linger", type=float, default=0.3, help="seconds to keep receiving after the scenario")
    # Commands
    p.add_argument("--speed", type=float, default=None, help="pinion speed command, rad/s")
    p.add_argument("--torque", type=float, default=None, help="pinion torque command, N*m")
    p.add_argument("--cmd-period", type=float, default=0.05, help="seconds between repeated command publishes")
    p.add_argument("--speed-at", type=parse_time_value, action="append", default=[], metavar="T=V",
                   help="from time T on, command speed V (repeatable)")
    p.add_argument("--torque-at", type=parse_time_value, action="append", default=[], metavar="T=V",
                   help="from time T on, command torque V (repeatable)")
    p.add_argument("--nan-at", type=float, default=None, help="publish one NaN command at this time")
    p.add_argument("--nan-topic", choices=["speed", "torque"], default="speed")
    p.add_argument("--torque-step-at", type=float, default=None, help="first torque step time (latency probe)")
    p.add_argument("--torque-step-to", type=float, default=None, help="torque of the odd-numbered steps")
    p.add_argument("--torque-step-count", type=int, default=1,
                   help="number of steps; they alternate between --torque-step-to and --torque")
    p.add_argument("--torque-step-period", type=float, default=0.5, help="seconds between steps")
    p.add_argument("--latency-rtol", type=float, default=1e-9, help="relative tolerance matching pinion_torque")
    # Simulated time
    p.add_argument("--clock-hz", type=float, default=None, help="publish /clock at this rate")
    p.add_argument("--clock-start", type=float, default=1000.0, help="sim time at scenario start, s")
    p.add_argument("--clock-scale", type=float, default=1.0, help="sim seconds per wall second")
    p.add_argument(
        "--clock-qos",
        choices=["best_effort", "reliable"],
        default="best_effort",
        help="QoS of the /clock writer: best_effort keep last 1 is rclcpp's ClockQoS and what "
        "`ros2 bag play --clock` offers",
    )
    # Parameters
    p.add_argument("--get-param", action="append", default=[], metavar="NAME")
    p.add_argument("--set-param", type=parse_set, action="append", default=[], metavar="NAME=VALUE",
                   help="double by default; prefixes int:, bool:, str:, doubles: select another type")
    p.add_argument("--list-params", action="store_true")
    p.add_argument("--param-at", type=float, default=0.0, help="scenario time of the parameter calls")
    # Outputs
    p.add_argument("--no-outputs", action="store_true", help="do not subscribe to the node's outputs")
    p.add_argument("--best-effort-scalars", action="store_true",
                   help="best-effort readers for the scalar topics (node run with scalar_qos:=best_effort)")
    p.add_argument("--reader-depth", type=int, default=0, help="history depth of our readers; 0 = keep all")
    p.add_argument("--ready-file", default=None, metavar="PATH",
                   help="create PATH once every reader and writer exists (a test starts a finite "
                        "publisher such as replay only then: Python's start-up under load can take "
                        "longer than any fixed sleep)")
    p.add_argument("--waveform-all", action="store_true", help="also record every waveform array, not just mesh_force")
    p.add_argument("--sensor", action="append", default=[], metavar="NAME",
                   help="also subscribe to sensors/NAME/waveform and sensors/NAME/levels")
    return p


class Recorder:
    """Receives one output topic and keeps its key fields column-wise (compact JSON)."""

    def __init__(self, dp, name, dds_name, msg_type, depth, extract, best_effort=False):
        self.name = name
        self.topic = Topic(dp, dds_name, msg_type)
        qos = du.qos_best_effort(depth) if best_effort else du.qos_reliable(depth)
        self.reader = DataReader(dp, self.topic, qos=qos)
        self.extract = extract
        self.count = 0
        self.nonfinite = 0
        self.first_t = None
        self.last_t = None
        self.cols = {}

    def add(self, t, msg):
        self.count += 1
        if self.first_t is None:
            self.first_t = t
        self.last_t = t
        row = self.extract(msg)
        row["t"] = t
        for k, v in row.items():
            if isinstance(v, float) and not math.isfinite(v):
                self.nonfinite += 1
                v = None
            self.cols.setdefault(k, []).append(v)

    def result(self):
        out = {"count": self.count, "nonfinite": self.nonfinite, "first_t": self.first_t, "last_t": self.last_t}
        out.update(self.cols)
        return out


def stamp_of(msg):
    return rt.time_to_float(msg.header.stamp)


def mesh_row(m):
    return {
        "stamp": stamp_of(m), "force": m.force, "static_force": m.static_force, "stiffness": m.stiffness,
        "contact": int(m.contact), "mesh_frequency": m.mesh_frequency,
        "pinion_speed": m.pinion_speed, "pinion_torque": m.pinion_torque,
    }


def wrench_row(m):
    f, q = m.wrench.force, m.wrench.torque
    return {"stamp": stamp_of(m), "frame_id": m.header.frame_id,
            "fx": f.x, "fy": f.y, "fz": f.z, "tx": q.x, "ty": q.y, "tz": q.z}


def te_row(m):
    return {"stamp": stamp_of(m), "dynamic": m.dynamic, "loaded_static": m.loaded_static, "relative": m.relative}


class WaveformRecorder(Recorder):
    """Blocks are kept whole (not column-wise) so a test can check contiguity
    (first_index[k] == first_index[k-1] + length[k-1]) and FFT the concatenation."""

    ARRAYS = ("mesh_force", "dynamic_te", "pinion_bearing_force_x", "pinion_bearing_force_y",
              "pinion_bearing_force_z", "gear_bearing_force_x", "gear_bearing_force_y",
              "gear_bearing_force_z", "contact")

    def __init__(self, dp, dds_name, depth, all_arrays):
        super().__init__(dp, "waveform", dds_name, rt.DynamicsWaveform, depth, None)
        self.all_arrays = all_arrays
        self.blocks = []
        self.lengths_consistent = True

    def add(self, t, m):
        self.count += 1
        if self.first_t is None:
            self.first_t = t
        self.last_t = t
        n = len(m.mesh_force)
        if any(len(getattr(m, a)) != n for a in self.ARRAYS):
            self.lengths_consistent = False
        mf = []
        for x in m.mesh_force:
            if not math.isfinite(x):
                self.nonfinite += 1
            mf.append(finite(x))
        block = {"t": t, "stamp": finite(stamp_of(m)), "sample_rate": finite(m.sample_rate),
                 "first_index": int(m.first_index), "length": n, "mesh_force": mf}
        if self.all_arrays:
            for a in self.ARRAYS[1:]:
                block[a] = [finite(x) if a != "contact" else int(x) for x in getattr(m, a)]
        self.blocks.append(block)

    def result(self):
        return {"count": self.count, "nonfinite": self.nonfinite, "first_t": self.first_t, "last_t": self.last_t,
                "lengths_consistent": self.lengths_consistent, "blocks": self.blocks}


class SensorWaveformRecorder(Recorder):
    """One virtual sensor's waveform blocks, kept whole (contiguity, FFT)."""

    def __init__(self, dp, dds_name, depth):
        super().__init__(dp, "sensor_waveform", dds_name, rt.SensorWaveform, depth, None)
        self.blocks = []

    def add(self, t, m):
        self.count += 1
        if self.first_t is None:
            self.first_t = t
        self.last_t = t
        xs = []
        for x in m.samples:
            if not math.isfinite(x):
                self.nonfinite += 1
            xs.append(finite(x))
        self.blocks.append({"t": t, "stamp": finite(stamp_of(m)), "name": m.name, "unit": m.unit,
                            "sample_rate": finite(m.sample_rate), "first_index": int(m.first_index),
                            "length": len(xs), "samples": xs})

    def result(self):
        return {"count": self.count, "nonfinite": self.nonfinite, "first_t": self.first_t, "last_t": self.last_t,
                "blocks": self.blocks}


def levels_row(m):
    return {"stamp": stamp_of(m), "name": m.name, "unit": m.unit, "rms": m.rms,
            "a_weighted_rms": m.a_weighted_rms, "level_db": m.level_db, "window_duration": m.window_duration,
            "window_samples": int(m.window_samples), "shaft_order": list(m.shaft_order),
            "order_frequency": list(m.order_frequency), "order_rms": list(m.order_rms)}


class DiagnosticsRecorder(Recorder):
    def __init__(self, dp, depth):
        super().__init__(dp, "diagnostics", "rt/diagnostics", rt.DiagnosticArray, depth, None)
        self.t = []
        self.max_level = []
        self.levels_seen = {}
        self.messages_seen = {}
        self.last = None

    def add(self, t, m):
        self.count += 1
        if self.first_t is None:
            self.first_t = t
        self.last_t = t
        self.t.append(t)
        # One number per array lets a test see e.g. a WARN appear after a NaN command.
        self.max_level.append(max((int(s.level) for s in m.status), default=0))
        for s in m.status:
            lv = self.levels_seen.setdefault(s.name, [])
            if int(s.level) not in lv:
                lv.append(int(s.level))
            ms = self.messages_seen.setdefault(s.name, [])
            if s.message not in ms and len(ms) < 20:
                ms.append(s.message)
        self.last = {
            "stamp": finite(stamp_of(m)),
            "status": [{"level": int(s.level), "name": s.name, "message": s.message, "hardware_id": s.hardware_id,
                        "values": {kv.key: kv.value for kv in s.values}} for s in m.status],
        }

    def result(self):
        return {"count": self.count, "first_t": self.first_t, "last_t": self.last_t, "t": self.t,
                "max_level": self.max_level, "levels_seen": self.levels_seen,
                "messages_seen": self.messages_seen, "last": self.last}


class DiscoveryInfo:
    """ros_discovery_info: which ROS nodes each DDS participant says it hosts.
    Reliable + transient-local, so a late joiner still gets each writer's last sample."""

    def __init__(self, dp):
        self.topic = Topic(dp, "ros_discovery_info", rt.ParticipantEntitiesInfo)
        self.reader = DataReader(dp, self.topic, qos=du.qos_reliable(0, transient_local=True))
        self.latest = {}  # participant gid hex -> [fqn]
        self.ever = set()
        self.samples = 0

    def add(self, t, m):
        self.samples += 1
        names = []
        for n in m.node_entities_info_seq:
            ns = n.node_namespace.rstrip("/")
            names.append(f"{ns}/{n.node_name}")
        self.latest[bytes(m.gid.data).hex()] = names
        self.ever.update(names)
        return names

    def nodes(self):
        return sorted({n for names in self.latest.values() for n in names})


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    domain = args.domain if args.domain is not None else int(os.environ.get("ROS_DOMAIN_ID", "0"))
    fqn = "/" + args.node_fqn.strip("/")
    base = "rt" + fqn  # private topics: rt/<ns>/<node>/...
    dp = du.make_participant(domain)
    log(f"domain {domain}, node {fqn}, CYCLONEDDS_URI set: {bool(os.environ.get('CYCLONEDDS_URI'))}")

    # ---------------------------------------------------------------- command schedule
    speed_changes = sorted(args.speed_at)
    torque_changes = sorted(args.torque_at)
    steps = []  # latency probes: (time, torque)
    if args.torque_step_at is not None:
        if args.torque_step_to is None or args.torque is None:
            raise SystemExit("--torque-step-at needs --torque and --torque-step-to")
        for i in range(max(1, args.torque_step_count)):
            steps.append((args.torque_step_at + i * args.torque_step_period,
                          args.torque_step_to if i % 2 == 0 else args.torque))
    pub_speed = args.speed is not None or speed_changes or (args.nan_at is not None and args.nan_topic == "speed")
    pub_torque = args.torque is not None or torque_changes or steps or \
        (args.nan_at is not None and args.nan_topic == "torque")

    writers = {}
    if pub_speed:
        writers["speed"] = DataWriter(dp, Topic(dp, f"{base}/cmd/input_speed", rt.Float64), qos=du.qos_reliable(10))
    if pub_torque:
        writers["torque"] = DataWriter(dp, Topic(dp, f"{base}/cmd/input_torque", rt.Float64), qos=du.qos_reliable(10))
    if args.clock_hz:
        clock_qos = du.qos_best_effort(1) if args.clock_qos == "best_effort" else du.qos_reliable(10)
        writers["clock"] = DataWriter(dp, Topic(dp, "rt/clock", rt.Clock), qos=clock_qos)

    # ---------------------------------------------------------------- outputs
    recorders = {}
    if not args.no_outputs:
        d = args.reader_depth
        be = args.best_effort_scalars
        recorders["mesh_force"] = Recorder(dp, "mesh_force", f"{base}/mesh_force", rt.MeshForce, d, mesh_row, be)
        recorders["pinion_bearing_force"] = Recorder(dp, "pinion_bearing_force", f"{base}/pinion_bearing_force",
                                                     rt.WrenchStamped, d, wrench_row, be)
        recorders["gear_bearing_force"] = Recorder(dp, "gear_bearing_force", f"{base}/gear_bearing_force",
                                                   rt.WrenchStamped, d, wrench_row, be)
        recorders["transmission_error"] = Recorder(dp, "transmission_error", f"{base}/transmission_error",
                                                   rt.TransmissionError, d, te_row, be)
        recorders["waveform"] = WaveformRecorder(dp, f"{base}/waveform", d, args.waveform_all)
        recorders["diagnostics"] = DiagnosticsRecorder(dp, d)
        for name in args.sensor:
            recorders[f"sensors/{name}/waveform"] = SensorWaveformRecorder(dp, f"{base}/sensors/{name}/waveform", d)
            recorders[f"sensors/{name}/levels"] = Recorder(dp, f"sensors/{name}/levels",
                                                           f"{base}/sensors/{name}/levels", rt.SensorLevels, d,
                                                           levels_row)
    disc = DiscoveryInfo(dp)

    want_params = bool(args.get_param or args.set_param or args.list_params)
    params = du.ParamClient(dp, fqn) if want_params else None
    param_services = []
    if args.get_param:
        param_services.append("get_parameters")
    if args.set_param:
        param_services.append("set_parameters")
    if args.list_params:
        param_services.append("list_parameters")

    # A waitset wakes us as soon as any reader has data, so receive times (and with
    # them the latency figures) are not quantised by a polling period.
    ws = WaitSet(dp)
    conds = []
    for r in [rec.reader for rec in recorders.values()] + [disc.reader]:
        c = ReadCondition(r, ANY_STATE)
        ws.attach(c)
        conds.append(c)

    if args.ready_file:
        with open(args.ready_file + ".tmp", "w") as f:
            f.write("ready\n")
        os.replace(args.ready_file + ".tmp", args.ready_file)

    clock = time.monotonic
    t_start = [None]  # scenario origin; None during discovery (times then relative to launch)
    t_launch = clock()
    pending_latency = []  # events whose first matching mesh_force has not yet arrived
    latency_events = []
    node_listed_t = [None]

    def now():
        return clock() - (t_start[0] if t_start[0] is not None else t_launch)

    def drain():
        t = now()
        for rec in recorders.values():
            for s in du.take_valid(rec.reader, 256):
                rec.add(t, s)
                if rec.name == "mesh_force" and pending_latency:
                    for ev in list(pending_latency):
                        tgt = ev["torque"]
                        if t >= ev["cmd_t"] and abs(s.pinion_torque - tgt) <= args.latency_rtol * max(1.0, abs(tgt)):
                            ev["recv_t"] = t
                            ev["stamp"] = finite(stamp_of(s))
                            ev["latency_s"] = t - ev["cmd_t"]
                            pending_latency.remove(ev)
        for s in du.take_valid(disc.reader, 64):
            names = disc.add(t, s)
            if fqn in names and node_listed_t[0] is None:
                node_listed_t[0] = t

    def endpoints_matched():
        ok = all(du.writer_matched(w) > 0 for k, w in writers.items() if k != "clock")
        if "mesh_force" in recorders:
            ok = ok and du.reader_matched(recorders["mesh_force"].reader) > 0
        if params:
            ok = ok and all(params.matched(s) for s in param_services)
        return ok

    # ---------------------------------------------------------------- discovery
    deadline = t_launch + args.wait_discovery
    matched = endpoints_matched()
    while not matched and clock() < deadline:
        ws.wait(10_000_000)
        drain()
        matched = endpoints_matched()
    discovery = {
        "complete": matched,
        "waited_s": clock() - t_launch,
        "writers_matched": {k: du.writer_matched(w) for k, w in writers.items()},
        "readers_matched": {k: du.reader_matched(r.reader) for k, r in recorders.items()},
        "params_matched": {s: params.matched(s) for s in param_services} if params else {},
    }
    log(f"discovery complete={matched} after {discovery['waited_s']:.2f}s")
    if writers and matched:
        # Cyclone reports a match as soon as it has seen the remote endpoint; give the
        # reliable handshake (heartbeat/acknack) a moment so the first commands are
        # not sent into a half-set-up session.
        time.sleep(0.05)

    # ---------------------------------------------------------------- scenario
    t_start[0] = clock()
    t0_wall = time.time()
    # Re-base what was recorded during discovery onto the scenario origin.
    shift = t_start[0] - t_launch
    for rec in recorders.values():
        if isinstance(rec, WaveformRecorder):
            for b in rec.blocks:
                b["t"] -= shift
        elif isinstance(rec, DiagnosticsRecorder):
            rec.t = [x - shift for x in rec.t]
        elif "t" in rec.cols:
            rec.cols["t"] = [x - shift for x in rec.cols["t"]]
        if rec.first_t is not None:
            rec.first_t -= shift
            rec.last_t -= shift
    if node_listed_t[0] is not None:
        node_listed_t[0] -= shift

    speed = args.speed
    torque = args.torque
    cmd_stats = {k: {"count": 0, "first_t": None, "last_t": None} for k in ("speed", "torque")}
    nan_t = None
    clock_count = 0
    params_out = {}
    params_done = not want_params
    step_idx = 0

    def publish(kind, value):
        t = now()
        writers[kind].write(rt.Float64(data=value))
        st = cmd_stats[kind]
        st["count"] += 1
        if st["first_t"] is None:
            st["first_t"] = t
        st["last_t"] = t
        return t

    next_cmd = 0.0
    next_clock = 0.0
    end = args.duration
    while True:
        t = now()
        if t >= end:
            break
        # Parameter calls block the loop for a round trip; keep that short and explicit.
        if not params_done and t >= args.param_at:
            params_done = True
            params_out["at"] = t
            rtts = []
            if args.list_params:
                names, rtt = params.list()
                params_out["list"] = names
                rtts.append(rtt)
            if args.set_param:
                if args.get_param:
                    got, rtt = params.get(args.get_param)
                    params_out["get_before"] = got
                    rtts.append(rtt)
                sets = [(n, rt.parse_parameter_value(v)) for n, v in args.set_param]
                res, rtt = params.set(sets)
                # By name for easy lookup (a repeated name keeps its last result) and in
                # request order for tests that set one name twice.
                params_out["set"] = None if res is None else {r["name"]: {k: r[k] for k in ("successful", "reason")}
                                                              for r in res}
                params_out["set_list"] = res
                rtts.append(rtt)
            if args.get_param:
                got, rtt = params.get(args.get_param)
                params_out["get"] = got
                rtts.append(rtt)
            params_out["rtt_s"] = rtts
            t = now()

        while speed_changes and t >= speed_changes[0][0]:
            speed = speed_changes.pop(0)[1]
            next_cmd = t
        while torque_changes and t >= torque_changes[0][0]:
            torque = torque_changes.pop(0)[1]
            next_cmd = t
        if step_idx < len(steps) and t >= steps[step_idx][0]:
            torque = steps[step_idx][1]
            step_idx += 1
            for ev in pending_latency:  # superseded before the node echoed it
                ev["superseded"] = True
            pending_latency.clear()
            # Publish at once (not on the next tick) so cmd_t is the true command time.
            ev = {"torque": torque, "cmd_t": None, "recv_t": None, "stamp": None, "latency_s": None}
            ev["cmd_t"] = publish("torque", torque)
            latency_events.append(ev)
            pending_latency.append(ev)

        if t >= next_cmd:
            nan_now = args.nan_at is not None and nan_t is None and t >= args.nan_at
            if "speed" in writers and (speed is not None or (nan_now and args.nan_topic == "speed")):
                if nan_now and args.nan_topic == "speed":
                    nan_t = publish("speed", float("nan"))
                else:
                    publish("speed", speed)
            if "torque" in writers and (torque is not None or (nan_now and args.nan_topic == "torque")):
                if nan_now and args.nan_topic == "torque":
                    nan_t = publish("torque", float("nan"))
                else:
                    publish("torque", torque)
            next_cmd += args.cmd_period
            if next_cmd < t:  # we fell behind (e.g. a parameter call): do not burst
                next_cmd = t + args.cmd_period

        if args.clock_hz and t >= next_clock:
            sim = args.clock_start + t * args.clock_scale
            writers["clock"].write(rt.Clock(clock=rt.float_to_time(sim)))
            clock_count += 1
            next_clock += 1.0 / args.clock_hz

        # Sleep until the next due action or data arrival, whichever comes first.
        due = [end, next_cmd]
        if args.clock_hz:
            due.append(next_clock)
        if step_idx < len(steps):
            due.append(steps[step_idx][0])
        if not params_done:
            due.append(args.param_at)
        if speed_changes:
            due.append(speed_changes[0][0])
        if torque_changes:
            due.append(torque_changes[0][0])
        wait_s = max(0.0, min(due) - now())
        if wait_s > 0:
            ws.wait(int(min(wait_s, 0.05) * 1e9))
        drain()

    # Collect what is still in flight.
    linger_end = now() + args.linger
    while now() < linger_end:
        ws.wait(int(max(0.0, min(0.05, linger_end - now())) * 1e9))
        drain()

    lat = [ev["latency_s"] for ev in latency_events if ev["latency_s"] is not None]
    out = {
        "ok": True,
        "domain": domain,
        "node_fqn": fqn,
        "t0_wall": t0_wall,
        "duration": args.duration,
        "discovery": discovery,
        "nodes_seen": disc.nodes(),
        "nodes_ever": sorted(disc.ever),
        "node_listed_t": node_listed_t[0],
        "commands": {
            "speed": cmd_stats["speed"], "torque": cmd_stats["torque"], "nan_t": nan_t,
            "nan_topic": args.nan_topic if args.nan_at is not None else None,
            "period": args.cmd_period, "clock_count": clock_count,
        },
        "topics": {k: r.result() for k, r in recorders.items()},
        "params": params_out,
        "latency": {
            "events": latency_events,
            "resolved": len(lat),
            "samples_s": lat,
        },
    }
    sys.stdout.write(json.dumps(out, allow_nan=False, separators=(",", ":")))
    sys.stdout.write("\n")
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except SystemExit:
        raise
    except Exception as e:  # a JSON error document still lets the Rust side show what happened
        traceback.print_exc()
        sys.stdout.write(json.dumps({"ok": False, "error": f"{type(e).__name__}: {e}"}) + "\n")
        sys.exit(1)
