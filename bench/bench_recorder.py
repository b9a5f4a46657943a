#!/usr/bin/env python3
"""Benchmark: record every topic of a 250 Hz HIL-like session with the installed `recorder`.

    python bench/bench_recorder.py [--duration 300] [--rate 250] [--keep DIR]

Starts the installed recorder and a HIL-like publisher process (hexaglide_hil.recording.bag_testsession: setpoint
trajectory + pose, measured pose, slider state / command / feedforward, tracking error, balance wrench at the
cycle rate, /diagnostics at 1 Hz, one latched topic) as separate processes on a private ROS domain, then prints
per topic: messages published vs recorded, the recorder's CPU share (of one core, from /proc) and the bag's
bytes per second. Needs `cd ros2_ws && colcon build` first. Figures depend on the machine's load: say so.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'tests'))
sys.path.insert(0, str(REPO / 'src' / 'hexaglide_hil'))


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process [s] from /proc/<pid>/stat."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=300.0, help='s of session (>= 300 for the issue figure)')
    ap.add_argument('--rate', type=float, default=250.0)
    ap.add_argument('--keep', help='directory to keep the bag in (default: a temp dir, deleted)')
    ap.add_argument('--pub-depth', type=int, default=500, help='keep_last depth of the publishers (2 s at 250 Hz)')
    args = ap.parse_args()

    from rosproc import installed_executable, ros_env
    from hexaglide_hil.recording.bag_check import read_mcap
    domain = random.randint(150, 200)
    env = ros_env(domain)
    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix='bench_recorder_'))
    work.mkdir(parents=True, exist_ok=True)
    bag = work / 'bench'
    counts_file = work / 'published.json'
    rec_log = open(work / 'recorder.log', 'wb')
    rec = subprocess.Popen([str(installed_executable('hexaglide_hil', 'recorder')), '--ros-args',
                            '-p', f'bag_dir:={work}', '-p', 'session:=bench', '-p', 'diagnostics_period:=0.0'],
                           env=env, stdout=rec_log, stderr=subprocess.STDOUT, start_new_session=True)
    pub = None
    try:
        time.sleep(2.0)
        pub = subprocess.Popen([sys.executable, '-m', 'hexaglide_hil.recording.bag_testsession', '--duration',
                                str(args.duration), '--rate', str(args.rate), '--wait-subscribers', '1',
                                '--counts', str(counts_file), '--linger', '2.0', '--depth', str(args.pub_depth)],
                               env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
        line = b''
        while b'publishing' not in line:
            line = pub.stdout.readline()
            if not line and pub.poll() is not None:
                raise RuntimeError('publisher exited before publishing')
        cpu0, t0 = cpu_seconds(rec.pid), time.monotonic()
        out = pub.communicate(timeout=args.duration * 3 + 120)[0].decode()
        cpu1, t1 = cpu_seconds(rec.pid), time.monotonic()
        time.sleep(1.0)
    finally:
        os.killpg(rec.pid, signal.SIGINT)
        rec.wait(30)
        if pub is not None and pub.poll() is None:
            os.killpg(pub.pid, signal.SIGINT)
            pub.wait(30)
    published = json.loads(counts_file.read_text())
    recorded: dict[str, int] = {}
    for m in read_mcap(bag):
        recorded[m.topic] = recorded.get(m.topic, 0) + 1
    size = sum(f.stat().st_size for f in bag.glob('*.mcap'))
    wall = t1 - t0
    print(f'# bench_recorder: {args.duration:.0f} s session at {args.rate:.0f} Hz, machine load '
          f'{os.getloadavg()[0]:.1f} (1-min avg, {os.cpu_count()} cores)')
    print(out.strip().splitlines()[-2] if out.strip() else '')
    print(f'{"topic":40s} {"published":>10s} {"recorded":>10s} {"lost":>6s}')
    tot_p = tot_r = 0
    for topic in sorted(published):
        p, r = published[topic], recorded.get(topic, 0)
        tot_p, tot_r = tot_p + p, tot_r + r
        print(f'{topic:40s} {p:10d} {r:10d} {p - r:6d}')
    print(f'{"total":40s} {tot_p:10d} {tot_r:10d} {tot_p - tot_r:6d}')
    print(f'recorder CPU: {100 * (cpu1 - cpu0) / wall:.1f} % of one core over {wall:.1f} s '
          f'({tot_r / wall:.0f} msg/s)')
    print(f'bag: {size / 1e6:.2f} MB, {size / wall / 1e3:.1f} kB/s ({size / max(tot_r, 1):.0f} B/msg, zstd chunks)')
    lags = []
    for m in read_mcap(bag):
        if m.topic in published:
            lags.append((m.log_time - m.publish_time) / 1e9)
    if lags:
        import numpy as np
        la = np.asarray(lags) * 1e3
        print(f'receive - source time (middleware delivery incl. reliable repairs): p50 {np.percentile(la, 50):.1f} ms, '
              f'p99 {np.percentile(la, 99):.1f} ms, max {la.max():.0f} ms; publisher depth {args.pub_depth}')
    if not args.keep:
        import shutil
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
