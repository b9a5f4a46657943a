#!/usr/bin/env python3
"""Benchmark: timing of the installed `replay --clock` against the bag's log times.

    python bench/bench_replay.py [--duration 30] [--rate-hz 250] [--topics 3] [--clock 100] [--rate 1]
    python bench/bench_replay.py --bag bags/sample_hil_session            # a recorded session instead

Writes a synthetic bag (``--topics`` PoseStamped topics at ``--rate-hz`` with 0-2 ms of log-time jitter, the
message index in pose.position.x), or takes ``--bag`` (its reliable topics, matched in per-topic order), plays it
with the installed ``replay --clock HZ``, and receives everything in this process (rclpy, its own ROS domain).
Prints, over all messages:

- publish timing: (source time - first source time) - (logTime - first logTime) / rate, median removed;
- the /clock at each message's publish instant against that message's logTime: "last tick" (the bag time of the
  newest /clock sample published before it) and "interpolated" (that tick advanced by rate x elapsed time);

p50 / p90 / max of the absolute values in ms, the replay's CPU share, and the 1-minute load before and after.
Run it through ``/work/shared/tools/quiet-run`` and discard figures taken under load.
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'tests'))
sys.path.insert(0, str(REPO / 'src' / 'hexaglide_hil'))

T0 = 1_700_000_000_000_000_000


def cpu_seconds(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def synthetic_bag(path: Path, duration: float, rate_hz: float, topics: int) -> dict[str, list[int]]:
    """A bag of `topics` pose topics at rate_hz with 0-2 ms log-time jitter; returns topic -> log times."""
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import serialize_message
    from hexaglide_hil.recording.bagio import BagWriter
    rng = np.random.default_rng(7)
    w = BagWriter(path)
    names = [f'/bench/pose_{k}' for k in range(topics)]
    handles = [w.add_topic(n, 'geometry_msgs/msg/PoseStamped') for n in names]
    log: dict[str, list[int]] = {n: [] for n in names}
    n = int(duration * rate_hz)
    msg = PoseStamped()
    msg.header.frame_id = 'hexaglide_base'
    msg.pose.orientation.w = 1.0
    for i in range(n):
        base = T0 + int(i * 1e9 / rate_hz)
        for name, h in zip(names, handles):
            t = base + int(rng.uniform(0, 2e6))
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t, 1_000_000_000)
            msg.pose.position.x = float(i)
            w.write(h, serialize_message(msg), t, t)
            log[name].append(t)
    w.close()
    for name in log:
        log[name].sort()
    return log


def recorded_bag(path: Path) -> tuple[dict[str, list[int]], dict[str, str]]:
    """Log times of the reliable topics of a recorded bag (topic -> sorted log times) and their types."""
    from hexaglide_hil.recording.bagread import open_bag, recorded_qos
    reader = open_bag(path)
    try:
        keep = {}
        for c in reader.connections:
            q = recorded_qos([c])
            if c.msgtype.endswith(('PoseStamped', 'JointState', 'TwistStamped', 'MultiDOFJointTrajectory')) and \
                    q and all(p.reliability.name == 'RELIABLE' for p in q):
                keep[c.topic] = c
        log: dict[str, list[int]] = {t: [] for t in keep}
        for conn, t, _ in reader.messages(connections=list(keep.values())):
            log[conn.topic].append(t)
        return log, {t: c.msgtype for t, c in keep.items()}
    finally:
        reader.close()


class Receiver:
    """Subscriptions to the played topics and /clock; keeps the source timestamp [ns] per message and (source
    timestamp, bag time) per clock tick, moved onto the steady clock with the wall-to-steady offset read in the
    callback (this machine's wall clock is slewed and can step; replay schedules on the steady clock)."""

    def __init__(self, node, types: dict[str, str]):
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from hexaglide_hil.recording.recorder import import_message
        self.lock = threading.Lock()
        self.msgs: dict[str, list[int]] = {t: [] for t in types}
        self.clock: list[tuple[int, int]] = []
        self.subs = [node.create_subscription(import_message(ty), t, self._cb(t), 5000) for t, ty in types.items()]
        self.subs.append(node.create_subscription(Clock, '/clock', self._on_clock,
                                                  QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)))

    def _cb(self, topic):
        def cb(msg, info):
            off = time.monotonic_ns() - time.time_ns()
            with self.lock:
                self.msgs[topic].append(int(info['source_timestamp']) + off)
        return cb

    def _on_clock(self, msg, info):
        off = time.monotonic_ns() - time.time_ns()
        with self.lock:
            self.clock.append((int(info['source_timestamp']) + off, msg.clock.sec * 1_000_000_000 + msg.clock.nanosec))


def stats(x_ms: np.ndarray) -> str:
    a = np.abs(x_ms)
    return f'p50 {np.percentile(a, 50):7.3f} ms   p90 {np.percentile(a, 90):7.3f} ms   max {a.max():7.3f} ms'


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=30.0, help='s of synthetic bag')
    ap.add_argument('--rate-hz', type=float, default=250.0, help='message rate per synthetic topic')
    ap.add_argument('--topics', type=int, default=3, help='synthetic topics')
    ap.add_argument('--bag', help='replay this recorded bag instead (its reliable state topics)')
    ap.add_argument('--clock', type=float, default=100.0, help='/clock rate [Hz]')
    ap.add_argument('--rate', type=float, default=1.0, help='playback rate')
    args = ap.parse_args()

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rosproc import allocate_domain, installed_executable, release_domain, ros_env
    domain = allocate_domain()
    work = Path(tempfile.mkdtemp(prefix='bench_replay_'))
    if args.bag:
        bag = Path(args.bag)
        log, types = recorded_bag(bag)
    else:
        bag = work / 'synthetic'
        log = synthetic_bag(bag, args.duration, args.rate_hz, args.topics)
        types = {t: 'geometry_msgs/msg/PoseStamped' for t in log}
    total = sum(len(v) for v in log.values())
    span = (max(max(v) for v in log.values()) - min(min(v) for v in log.values())) / 1e9
    print(f'bag {bag}: {total} messages on {len(log)} topics, {span:.1f} s; '
          f'replay --clock {args.clock:g} --rate {args.rate:g}')
    load0 = os.getloadavg()
    os.environ.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                      RMW_IMPLEMENTATION='rmw_fastrtps_cpp')
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node('bench_replay_rx', context=ctx)
    rx = Receiver(node, types)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    done = threading.Event()

    def spin_loop() -> None:
        while ctx.ok() and not done.is_set():
            ex.spin_once(timeout_sec=0.05)
    spin = threading.Thread(target=spin_loop, daemon=True)
    spin.start()
    logf = open(work / 'replay.log', 'wb')
    cmd = [str(installed_executable('hexaglide_hil', 'replay')), str(bag), '--clock', str(args.clock), '--rate',
           str(args.rate), '--wait-subscribers', '30', '--delay', '1.0', '--qos-depth', '5000',
           '--disable-keyboard-controls', '--topics', *log]
    proc = subprocess.Popen(cmd, env=ros_env(domain), stdout=logf, stderr=subprocess.STDOUT, start_new_session=True)
    cpu = 0.0
    t_start = time.monotonic()
    try:
        while proc.poll() is None:
            try:
                cpu = cpu_seconds(proc.pid)
            except OSError:
                pass
            time.sleep(0.2)
        wall = time.monotonic() - t_start
        time.sleep(0.5)
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(10)
        done.set()
        spin.join(2.0)
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        release_domain(domain)
    load1 = os.getloadavg()
    print((work / 'replay.log').read_text().strip().splitlines()[-1])
    shutil.rmtree(work, ignore_errors=True)
    with rx.lock:
        msgs, clock = dict(rx.msgs), list(rx.clock)
    pub_err, last_tick, interp = [], [], []
    src_all = np.concatenate([np.asarray(v, dtype=np.int64) for v in msgs.values() if v])
    log_all = np.concatenate([np.asarray(log[t][:len(v)], dtype=np.int64) for t, v in msgs.items() if v])
    lost = total - len(src_all)
    order = np.argsort(log_all)
    src_all, log_all = src_all[order], log_all[order]
    e = (src_all - src_all[0]) - (log_all - log_all[0]) / args.rate
    pub_err = (e - np.median(e)) / 1e6
    cs = np.array([c[0] for c in clock], dtype=np.int64)
    cv = np.array([c[1] for c in clock], dtype=np.int64)
    co = np.argsort(cs)
    cs, cv = cs[co], cv[co]
    k = np.searchsorted(cs, src_all, side='right') - 1
    ok = k >= 0
    last_tick = (cv[k[ok]] - log_all[ok]) / 1e6
    interp = (cv[k[ok]] + (src_all[ok] - cs[k[ok]]) * args.rate - log_all[ok]) / 1e6
    ticks = np.diff(cs) / 1e6
    print(f'received {len(src_all)} of {total} messages ({lost} lost), {len(cs)} /clock ticks '
          f'(interval p50 {np.percentile(ticks, 50):.2f} ms, max {ticks.max():.2f} ms)')
    print(f'publish timing vs logTime/rate        {stats(pub_err)}')
    print(f'/clock (last tick) - logTime          {stats(last_tick)}   (mean {np.mean(last_tick):+.3f} ms)')
    print(f'/clock (interpolated) - logTime       {stats(interp)}   (mean {np.mean(interp):+.3f} ms)')
    print(f'replay CPU {100 * cpu / wall:.1f} % of one core over {wall:.1f} s; load 1-min before {load0[0]:.2f}, '
          f'after {load1[0]:.2f} ({os.cpu_count()} cores)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
