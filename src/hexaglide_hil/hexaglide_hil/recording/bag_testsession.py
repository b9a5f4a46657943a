"""HIL-like traffic generator for recorder tests, the benchmark and the fallback sample bag.

    python -m hexaglide_hil.recording.bag_testsession --duration 10 --rate 250 --log published.json
    python -m hexaglide_hil.recording.bag_testsession --duration 6 --rest 1.5 --delay-cycles 4   # a "session B"

Publishes every topic the controller of a HIL session publishes, at the session's rates, with a physically
consistent content: a wave-like platform setpoint, the "measured" pose (the setpoint delayed by 2 cycles plus
0.1 mm noise), slider positions / velocities from the robot's inverse kinematics and forces from its inverse
dynamics (hexaglide_kinematics, config/hexaglide.yaml), tracking error, balance wrench (a function of the sea's own
time and the platform acceleration), controller timing, six CiA 402 drive states and a sea-state status with the
sea's clock (``t_motion_s``) on /diagnostics, and a transient-local session-info message published once before
anyone subscribes. It is NOT the controller: it replays a precomputed motion so the recorder can be checked
message by message (header stamps are the cycles' nominal times). With --log it writes, per topic, the canonical
SHA-1 (bag_check.canonical_sha1) of every message and its publish time, so a test compares a bag with exactly what
was published.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from typing import Any, Optional

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, WrenchStamped
from builtin_interfaces.msg import Time
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import MultiDOFJointTrajectory

from .session_data import SLIDERS

CYCLE_TOPICS = {
    '/hexaglide/setpoint/trajectory': MultiDOFJointTrajectory,
    '/hexaglide/setpoint/pose': PoseStamped,
    '/hexaglide/platform/pose': PoseStamped,
    '/hexaglide/sliders/state': JointState,
    '/hexaglide/sliders/command': JointState,
    '/hexaglide/sliders/feedforward': JointState,
    '/hexaglide/tracking_error': PoseStamped,
    '/hexaglide/balance/wrench': WrenchStamped,
}
BEST_EFFORT = {'/hexaglide/balance/wrench'}
LATCHED = '/hexaglide/session/info'


SEA_SOURCE = 'bag_testsession: six sines 0.25-0.5 Hz, 2 s ramp (not a sea state)'


def motion(n: int, rate: float, seed: int = 1, rest: float = 0.0, delay: int = 2) -> dict[str, np.ndarray]:
    """Precomputed setpoint / measured pose, twist, accel and slider quantities for n cycles: `rest` s at the home
    pose, then the motion (the sea's own time starts there); measured = setpoint `delay` cycles late + noise."""
    t = np.arange(n) / rate - rest          # the sea's own time
    w = 2 * np.pi * np.array([0.5, 0.35, 0.3, 0.45, 0.4, 0.25])
    amp = np.array([0.05, 0.02, 0.03, math.radians(1.5), math.radians(2.0), math.radians(1.0)])
    home = np.array([0.0, 0.0, 0.98, 0.0, 0.0, 0.0])
    ramp = np.clip(t / 2.0, 0, 1)[:, None]       # (0 while resting: t < 0)
    sp = home + ramp * amp * np.sin(w * t[:, None])
    spd = ramp * amp * w * np.cos(w * t[:, None])
    spdd = -ramp * amp * w ** 2 * np.sin(w * t[:, None])
    rng = np.random.default_rng(seed)
    late = np.concatenate([np.repeat(sp[:1], delay, 0), sp[:-delay]]) if delay > 0 else sp.copy()
    meas = late + rng.normal(0, 1e-4, sp.shape) * [1, 1, 1, 0.01, 0.01, 0.01]
    out = {'t': t, 'sp': sp, 'spd': spd, 'spdd': spdd, 'meas': meas}
    # balance wrench: a slow sine of the sea's time plus the platform's inertial reaction (model mass 10 kg)
    out['wrench'] = np.zeros((n, 6))
    out['wrench'][:, 0] = 2.0 + 0.2 * np.sin(t) - 10.0 * spdd[:, 0]
    out['wrench'][:, 2] = -98.0 - 10.0 * spdd[:, 2]
    out['wrench'][:, 4] = -1.5 * spdd[:, 4]
    try:
        from hexaglide_kinematics import load_robot
        from hexaglide_kinematics import rotations as rot
        robot = load_robot()
        # twist = linear velocity and omega (base frame) from the rpy rates (App. C)
        tw = np.concatenate([spd[:, :3], rot.omega_from_rpy_rates(sp[:, 3:], spd[:, 3:])], -1)
        acc = np.concatenate([spdd[:, :3], rot.omega_dot_from_rpy(sp[:, 3:], spd[:, 3:], spdd[:, 3:])], -1)
        out['lam_cmd'] = robot.ik(sp)
        out['lam'] = robot.ik(meas)
        out['tau_ff'] = robot.inverse_dynamics(sp, tw, acc)
        out['q_cmd'] = np.asarray(rot.rpy_to_quat(sp[:, 3:]))
        out['q_meas'] = np.asarray(rot.rpy_to_quat(meas[:, 3:]))
        out['twist'], out['accel'] = tw, acc
    except Exception as exc:  # noqa: BLE001 - still useful without the physics core
        print(f'bag_testsession: robot model unavailable ({exc}); using a linear slider map', file=sys.stderr)
        out['lam_cmd'] = (sp - home) @ np.ones((6, 6)) * 0.5
        out['lam'] = (meas - home) @ np.ones((6, 6)) * 0.5
        out['tau_ff'] = 100 * spdd @ np.ones((6, 6))
        out['twist'], out['accel'] = spd, spdd

        def q(rpy: np.ndarray) -> np.ndarray:
            r, p, y = rpy[:, 0] / 2, rpy[:, 1] / 2, rpy[:, 2] / 2
            return np.stack([np.sin(r) * np.cos(p) * np.cos(y) - np.cos(r) * np.sin(p) * np.sin(y),
                             np.cos(r) * np.sin(p) * np.cos(y) + np.sin(r) * np.cos(p) * np.sin(y),
                             np.cos(r) * np.cos(p) * np.sin(y) - np.sin(r) * np.sin(p) * np.cos(y),
                             np.cos(r) * np.cos(p) * np.cos(y) + np.sin(r) * np.sin(p) * np.sin(y)], -1)
        out['q_cmd'], out['q_meas'] = q(sp[:, 3:]), q(meas[:, 3:])
    out['lamd'] = np.gradient(out['lam'], 1 / rate, axis=0)
    out['lamd_cmd'] = np.gradient(out['lam_cmd'], 1 / rate, axis=0)
    out['force'] = out['tau_ff'] + rng.normal(0, 2.0, out['tau_ff'].shape)
    return out



def _relative(p_ref, q_ref, p_meas, q_meas):
    """(position, quaternion x y z w) of the measured pose in the reference frame: R_ref^T (p_m - p_r), q_ref^-1 q_m."""
    def qmul(a, b):
        ax, ay, az, aw = a
        bx, by, bz, bw = b
        return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                         aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])
    qi = np.array([-q_ref[0], -q_ref[1], -q_ref[2], q_ref[3]]) / float(np.dot(q_ref, q_ref))
    d = np.asarray(p_meas, float) - np.asarray(p_ref, float)
    v = qmul(qmul(qi, np.array([d[0], d[1], d[2], 0.0])), np.asarray(q_ref, float))
    return v[:3], qmul(qi, np.asarray(q_meas, float))

class SessionPublisher:
    """Publishes precomputed cycles on a node; catches up when the timer is late so counts are exact."""

    def __init__(self, node: Any, rate: float, duration: float, log: bool, seed: int = 1, depth: int = 500,
                 rest: float = 0.0, delay: int = 2):
        self.node, self.rate, self.log = node, rate, log
        self.n = int(round(duration * rate))
        self.m = motion(self.n, rate, seed, rest, delay)
        rel = QoSProfile(depth=depth)
        be = QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.pubs = {t: node.create_publisher(c, t, be if t in BEST_EFFORT else rel) for t, c in CYCLE_TOPICS.items()}
        self.pubs['/diagnostics'] = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.latched = node.create_publisher(String, LATCHED, QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.published: dict[str, list] = {t: [] for t in list(self.pubs) + [LATCHED]}
        self.counts: dict[str, int] = {t: 0 for t in self.published}
        self.k = 0
        self.t_start = 0.0
        self.t_wall0_ns = 0                 # wall clock of cycle 0: stamps are the cycles' nominal times
        self.missed = 0

    def _send(self, topic: str, msg: Any, pub: Any = None) -> None:
        data = serialize_message(msg)
        (pub or self.pubs[topic]).publish(data)
        self.counts[topic] += 1
        if self.log:     # hashed after the run (canonical_sha1 is too slow for the 250 Hz loop)
            self.published[topic].append([data, time.time_ns(), type(msg)])

    def published_log(self) -> dict[str, list]:
        """{topic: [[canonical sha1, publish time ns], ...]}."""
        from .bag_check import canonical_sha1
        out = {}
        for topic, entries in self.published.items():
            out[topic] = [[canonical_sha1(d, c.__module__.split('.')[0] + '/msg/' + c.__name__), t]
                          for d, t, c in entries]
        return out

    def publish_latched(self) -> None:
        self._send(LATCHED, String(data=json.dumps({'session': 'bag_testsession', 'rate': self.rate})),
                   self.latched)

    def wait_for_subscribers(self, n: int, timeout: float, per_topic: Optional[dict[str, int]] = None) -> bool:
        """Wait until every cycle topic has `n` subscribers and each topic in `per_topic` its own count."""
        need = {topic: max(n, (per_topic or {}).get(topic, 0)) for topic in self.pubs}
        unknown = set(per_topic or {}) - set(self.pubs)
        if unknown:
            raise ValueError(f'not a cycle topic: {", ".join(sorted(unknown))}')
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if all(p.get_subscription_count() >= need[t] for t, p in self.pubs.items()):
                return True
            rclpy.spin_once(self.node, timeout_sec=0.05)
        return False

    def _cycle(self, k: int) -> None:
        m = self.m
        # (nominal, not publish time: a cycle sent late while catching up keeps its place in the motion, as the
        # sea_state node stamps the setpoint with the time it is computed for)
        now = Time()
        now.sec, now.nanosec = divmod(self.t_wall0_ns + round(k * 1e9 / self.rate), 1_000_000_000)
        sp, meas = m['sp'][k], m['meas'][k]
        qc, qm = m['q_cmd'][k], m['q_meas'][k]
        try:
            from ..setpoint_msgs import make_trajectory
            h = 3
            idx = [min(k + i, self.n - 1) for i in range(h)]
            traj = make_trajectory(now.sec * 1_000_000_000 + now.nanosec, 'hexaglide_base',
                                   [i / self.rate for i in range(h)], m['sp'][idx], m['twist'][idx], m['accel'][idx])
        except ImportError:
            traj = MultiDOFJointTrajectory()
            traj.header.stamp = now
        self._send('/hexaglide/setpoint/trajectory', traj)
        for topic, p, q in (('/hexaglide/setpoint/pose', sp, qc), ('/hexaglide/platform/pose', meas, qm)):
            ps = PoseStamped()
            ps.header.stamp, ps.header.frame_id = now, 'hexaglide_base'
            ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = (float(v) for v in p[:3])
            ps.pose.orientation.x, ps.pose.orientation.y, ps.pose.orientation.z, ps.pose.orientation.w = (
                float(v) for v in q)
            self._send(topic, ps)
        for topic, pos, vel, eff in (
                ('/hexaglide/sliders/state', m['lam'][k], m['lamd'][k], m['force'][k]),
                ('/hexaglide/sliders/command', m['lam_cmd'][k], m['lamd_cmd'][k], []),
                ('/hexaglide/sliders/feedforward', [], [], m['tau_ff'][k])):
            js = JointState(name=SLIDERS, position=[float(v) for v in pos], velocity=[float(v) for v in vel],
                            effort=[float(v) for v in eff])
            js.header.stamp = now
            self._send(topic, js)
        te = PoseStamped()              # the measured TCP pose in the commanded TCP frame, as the controller sends it
        te.header.stamp, te.header.frame_id = now, 'hexaglide_platform_reference'
        pos, quat = _relative(sp[:3], qc, meas[:3], qm)
        te.pose.position.x, te.pose.position.y, te.pose.position.z = (float(v) for v in pos)
        te.pose.orientation.x, te.pose.orientation.y, te.pose.orientation.z, te.pose.orientation.w = (
            float(v) for v in quat)
        self._send('/hexaglide/tracking_error', te)
        wr = WrenchStamped()
        wr.header.stamp, wr.header.frame_id = now, 'hexaglide_platform'
        w = m['wrench'][k]
        wr.wrench.force.x, wr.wrench.force.y, wr.wrench.force.z = (float(v) for v in w[:3])
        wr.wrench.torque.x, wr.wrench.torque.y, wr.wrench.torque.z = (float(v) for v in w[3:])
        self._send('/hexaglide/balance/wrench', wr)
        if k % int(self.rate) == 0:
            self._diagnostics(k, now)

    def _diagnostics(self, k: int, now: Any) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = now
        timing = DiagnosticStatus(level=DiagnosticStatus.OK, name='controller: timing',
                                  message='cycle timing', hardware_id='bag_testsession')
        timing.values = [KeyValue(key='cycles', value=str(k)), KeyValue(key='missed_deadlines', value=str(self.missed)),
                         KeyValue(key='period_p50_ms', value=f'{1e3 / self.rate:.3f}'),
                         KeyValue(key='period_p99_ms', value=f'{1.2e3 / self.rate:.3f}'),
                         KeyValue(key='compute_mean_ms', value='0.35')]
        arr.status.append(timing)
        for i, nm in enumerate(SLIDERS):
            st = DiagnosticStatus(level=DiagnosticStatus.OK, name=f'hexaglide/drives/{nm}',
                                  message='OPERATION ENABLED', hardware_id=f'node_{i + 1}')
            st.values = [KeyValue(key='state', value='OPERATION ENABLED' if k > 0 else 'SWITCHED ON'),
                         KeyValue(key='statusword', value='0x0237')]
            arr.status.append(st)
        t_sea = float(self.m['t'][k])
        sea = DiagnosticStatus(level=DiagnosticStatus.OK, name='sea_state: setpoints', hardware_id='bag_testsession',
                               message='running' if t_sea >= 0 else 'waiting')
        sea.values = [KeyValue(key='state', value='running' if t_sea >= 0 else 'waiting'),
                      KeyValue(key='source', value=SEA_SOURCE),
                      KeyValue(key='t_motion_s', value=f'{max(t_sea, 0):.3f}')]
        arr.status.append(sea)
        self._send('/diagnostics', arr)

    def run(self) -> None:
        """Publish all n cycles on a wall-clock schedule (catching up after late wake-ups)."""
        self.t_start = time.monotonic()
        self.t_wall0_ns = time.time_ns()
        period = 1.0 / self.rate
        while self.k < self.n and rclpy.ok():
            due = int((time.monotonic() - self.t_start) / period) + 1
            if due - self.k > 1:
                self.missed += due - self.k - 1
            while self.k < min(due, self.n):
                self._cycle(self.k)
                self.k += 1
            next_t = self.t_start + self.k * period
            rclpy.spin_once(self.node, timeout_sec=0.0)
            dt = next_t - time.monotonic()
            if dt > 0:
                time.sleep(dt)


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog='bag_testsession', description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=10.0, help='s of cycles to publish')
    ap.add_argument('--rate', type=float, default=250.0, help='cycle rate [Hz]')
    ap.add_argument('--log', help='write per-topic SHA-1 + publish time of every message to this JSON file')
    ap.add_argument('--counts', help='write per-topic message counts to this JSON file')
    ap.add_argument('--wait-subscribers', type=int, default=0,
                    help='wait until every cycle topic has this many subscribers before publishing')
    ap.add_argument('--wait-topic', action='append', default=[], metavar='TOPIC=N',
                    help='also wait until this cycle topic has N subscribers (repeatable)')
    ap.add_argument('--wait-timeout', type=float, default=60.0)
    ap.add_argument('--linger', type=float, default=1.0, help='s to stay alive after the last message')
    ap.add_argument('--depth', type=int, default=500, help='keep_last depth of the publishers')
    ap.add_argument('--rest', type=float, default=0.0, help='s at the home pose before the motion (sea time 0)')
    ap.add_argument('--delay-cycles', type=int, default=2, help='measured pose = setpoint this many cycles late')
    ap.add_argument('--seed', type=int, default=1, help='seed of the measurement noise')
    args = ap.parse_args(argv)
    per_topic = {}
    for item in args.wait_topic:
        topic, sep, count = item.rpartition('=')
        if not sep or not topic or not count.isdigit():
            ap.error(f'--wait-topic wants TOPIC=N, got {item!r}')
        per_topic[topic] = int(count)
    rclpy.init()
    node = rclpy.create_node('bag_testsession')
    try:
        sp = SessionPublisher(node, args.rate, args.duration, log=bool(args.log), depth=args.depth, seed=args.seed,
                              rest=args.rest, delay=args.delay_cycles)
        sp.publish_latched()
        if (args.wait_subscribers or per_topic) and not sp.wait_for_subscribers(args.wait_subscribers,
                                                                                 args.wait_timeout, per_topic):
            print('bag_testsession: subscribers did not appear', file=sys.stderr)
            return 3
        print('bag_testsession: publishing', flush=True)
        t0 = time.monotonic()
        sp.run()
        print(f'bag_testsession: published {sum(sp.counts.values())} messages in {time.monotonic() - t0:.2f} s, '
              f'late cycles {sp.missed}', flush=True)
        end = time.monotonic() + args.linger
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        if args.log:
            with open(args.log, 'w') as f:
                json.dump(sp.published_log(), f)
        if args.counts:
            with open(args.counts, 'w') as f:
                json.dump(sp.counts, f)
        print('bag_testsession: done', flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
