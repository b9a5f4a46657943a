"""`replay`: republish a rosbag2 bag (any rosbag2/MCAP writer) with its original timing, like ``ros2 bag play``.

    replay BAG [--rate R] [--start-offset S] [--playback-duration S] [--loop [--max-loops N]]
               [--topics T ...] [--regex RE] [--exclude-regex RE] [--exclude-topics T ...] [--remap FROM:=TO]
               [--clock [HZ]] [--start-paused] [--qos-profile-overrides-path FILE] [--delay S] [--nice N]
               [--redrive [--robot-config FILE] [--frame F] [--allow-unknown-config]] [--restamp]

Timing follows logTime (receive time), as ``ros2 bag play`` does: message k is due at
``start + (t_k - t_first - start_offset) / rate``, re-anchored on every pause, resume, step or rate change.
Every topic is published with the QoS its publishers offered when recorded (reliable / transient_local only if all
of them did; bags without recorded QoS get reliable/volatile depth 100), unless the override file names it.

Control while playing (node ``replay``, std_srvs/Trigger services named like rosbag2's player):
``~/pause``, ``~/resume``, ``~/toggle_paused``, ``~/is_paused`` (success = paused), ``~/play_next`` (publish the
next message while paused); on a terminal also the keys SPACE (pause/resume), RIGHT (play next), UP/DOWN (rate
+/-10 %). ``--clock`` publishes rosgraph_msgs/Clock on /clock (best effort, depth 1, as rosbag2) at HZ (default 40)
with the bag time of the playback position (frozen while paused).

``--redrive`` replays only the setpoint topics into a live controller (checks: hexaglide_hil/recording/redrive.py).
"""
from __future__ import annotations

import argparse
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Optional

from .bagio import BagError, playback_qos
from .bagread import open_bag, recorded_qos, select_connections
from .player import PlaybackClock, Player, PlayerStats
from . import redrive as redrive_checks

# (names kept for callers of the former single-module replay)
SETPOINT_PATTERN = redrive_checks.SETPOINT_PATTERN
ReplayStats = PlayerStats
DEFAULT_CLOCK_HZ = 40.0


@dataclass
class ReplayOptions:
    rate: float = 1.0
    start_offset: float = 0.0               # s into the bag
    duration: float = 0.0                   # s of bag time to play (--playback-duration), 0 = to the end
    loop: bool = False
    include: tuple[str, ...] = ()           # regexes (--regex / --include)
    exclude: tuple[str, ...] = ()           # regexes (--exclude-regex / --exclude)
    topics: tuple[str, ...] = ()            # exact names (--topics)
    exclude_topics: tuple[str, ...] = ()
    remap: dict[str, str] = field(default_factory=dict)
    delay: float = 1.0                      # s between creating publishers and the first message (discovery)
    restamp: bool = False                   # shift header.stamp by (scheduled publish wall time - logTime)
    qos_depth: int = 100
    max_loops: int = 0                      # with loop: stop after this many passes (0 = until stopped)
    wait_subscribers: float = 0.0           # s: before playing, wait (up to this) until every topic is subscribed
    clock_hz: float = 0.0                   # publish /clock at this rate (0 = off)
    start_paused: bool = False
    qos_overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    redrive: bool = False
    frame: str = redrive_checks.BASE_FRAME  # re-drive: expected header.frame_id of the setpoints
    robot_config: str = ''                  # re-drive: the rig's robot config ('' = hexaglide.yaml)
    allow_unknown_config: bool = False


def parse_remap(items: Iterable[str]) -> dict[str, str]:
    """['/a:=/b', ...] -> {'/a': '/b'}."""
    out = {}
    for item in items:
        if ':=' not in item:
            raise ValueError(f'--remap {item!r}: expected FROM:=TO')
        a, b = item.split(':=', 1)
        if not a.startswith('/') or not b.startswith('/'):
            raise ValueError(f'--remap {item!r}: topic names must be absolute (start with /)')
        out[a] = b
    return out


class ClockPublisher:
    """Publishes the playback's bag time on /clock at a fixed rate from its own thread."""

    def __init__(self, node: Any, clock: PlaybackClock, hz: float):
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        if not hz > 0:
            raise ValueError(f'--clock: expected a rate > 0 Hz, got {hz}')
        self._msg = Clock
        self.pub = node.create_publisher(Clock, '/clock',
                                         QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.clock, self.period = clock, 1.0 / hz
        self.published = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name='replay-clock', daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _loop(self) -> None:
        t_next = time.monotonic()
        while not self._stop.is_set():
            msg = self._msg()
            msg.clock.sec, msg.clock.nanosec = divmod(max(0, self.clock.now()), 1_000_000_000)
            try:
                self.pub.publish(msg)
            except Exception:  # noqa: BLE001 - context shut down under us: stop quietly
                return
            self.published += 1
            t_next += self.period
            delay = t_next - time.monotonic()
            if delay < -self.period:             # starved: do not burst to catch up
                t_next = time.monotonic()
            self._stop.wait(max(0.0, delay))

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(1.0)


class Replayer:
    """Publishes the selected messages of a bag on `node` with the bag's timing; pause/resume/step services."""

    def __init__(self, node: Any, bag: str | Path, options: Optional[ReplayOptions] = None):
        from . import qos_overrides
        from .campaign import read_campaign
        from .recorder import import_message, qos_to_rclpy
        self.node = node
        self.options = o = options or ReplayOptions()
        if o.rate <= 0:
            raise ValueError(f'rate: expected > 0, got {o.rate}')
        if o.start_offset < 0:
            raise ValueError(f'start_offset: expected >= 0 s, got {o.start_offset}')
        if o.duration < 0:
            raise ValueError(f'playback_duration: expected >= 0 s, got {o.duration}')
        include = o.include
        if o.redrive:
            include = include or (redrive_checks.SETPOINT_PATTERN,)
            redrive_checks.check_options(o.rate, o.clock_hz > 0, o.loop, include)
        self.reader = open_bag(bag)
        self.log: list[str] = []
        if o.redrive:
            self.log.append(redrive_checks.check_config(read_campaign(bag), o.robot_config or None,
                                                        o.allow_unknown_config))
        self.connections = select_connections(self.reader, include, o.exclude, o.topics, o.exclude_topics)
        if not self.connections:
            topics = sorted({c.topic for c in self.reader.connections})
            raise BagError(f'{bag}: no topic matches include={list(include) + list(o.topics)} '
                           f'exclude={list(o.exclude) + list(o.exclude_topics)}; bag topics: {topics}')
        by_topic: dict[str, list[Any]] = {}
        for c in self.connections:
            by_topic.setdefault(c.topic, []).append(c)
        self.publishers: dict[str, Any] = {}
        self.classes: dict[str, Any] = {}
        unused = set(o.qos_overrides)
        for topic, conns in by_topic.items():
            cls = import_message(conns[0].msgtype)
            out = o.remap.get(topic, topic)
            qos = qos_to_rclpy(playback_qos(recorded_qos(conns), o.qos_depth))
            for key in (topic, out):
                if key in o.qos_overrides:
                    qos = qos_overrides.apply(qos, o.qos_overrides[key])
                    unused.discard(key)
                    self.log.append(f'QoS override for {key}: {qos_overrides.describe(qos)}')
            self.publishers[topic] = node.create_publisher(cls, out, qos)
            self.classes[topic] = cls
        if unused:
            self.log.append(f'QoS overrides for topics that are not played: {sorted(unused)}')
        self.start_ns = self.reader.start_time + int(o.start_offset * 1e9)
        self.stop_ns = self.start_ns + int(o.duration * 1e9) if o.duration > 0 else None
        self.end_ns = min(self.stop_ns, self.reader.end_time) if self.stop_ns else self.reader.end_time
        if self.start_ns > self.reader.end_time:
            raise ValueError(f'start_offset {o.start_offset:g} s is beyond the end of the bag '
                             f'({(self.reader.end_time - self.reader.start_time) / 1e9:.3f} s)')
        self.restamp: Optional[redrive_checks.Restamper] = None
        if o.restamp or o.redrive:
            self.restamp = redrive_checks.Restamper(self.classes, o.frame if o.redrive else None)
        self.sea_clock: Optional[redrive_checks.SeaClockRelay] = None
        self._sea_clock_conns: list[Any] = []
        if o.redrive:
            redrive_checks.check_frames(self._first_messages(), o.frame)
            self._sea_clock_conns = [c for c in self.reader.connections
                                     if c.topic == redrive_checks.DIAGNOSTICS_TOPIC
                                     and c.msgtype == 'diagnostic_msgs/msg/DiagnosticArray']
            if self._sea_clock_conns:
                from diagnostic_msgs.msg import DiagnosticArray
                self.sea_clock = redrive_checks.SeaClockRelay(node.get_fully_qualified_name().lstrip('/'),
                                                              Path(bag).name)
                self._sea_clock_pub = node.create_publisher(DiagnosticArray, redrive_checks.DIAGNOSTICS_TOPIC, 10)
            else:
                self.log.append('the bag records no /diagnostics: no sea clock to re-publish (a report aligns the '
                                're-driven session on its first setpoint motion)')
        self.clock = PlaybackClock(self.start_ns, o.rate, paused=o.start_paused)
        self.player = Player(self._messages, self._publish, self.clock, self.start_ns, self.end_ns, o.loop,
                             o.max_loops, topic_name=lambda conn: conn.topic)
        self.clock_pub = ClockPublisher(node, self.clock, o.clock_hz) if o.clock_hz > 0 else None
        self._wall_offset_ns = time.time_ns() - time.monotonic_ns()     # steady -> wall clock, for re-stamping
        self._services(node)

    # -- bag access -----------------------------------------------------------------------------------------------
    def _messages(self) -> Iterable[tuple[Any, int, Any]]:
        return self.reader.messages(connections=self.connections + self._sea_clock_conns, start=self.start_ns,
                                    stop=self.stop_ns)

    def _first_messages(self) -> dict[str, Any]:
        from rclpy.serialization import deserialize_message
        first: dict[str, Any] = {}
        for topic in self.publishers:
            conns = [c for c in self.connections if c.topic == topic]
            for _, _, raw in self.reader.messages(connections=conns, start=self.start_ns, stop=self.stop_ns):
                first[topic] = deserialize_message(bytes(raw), self.classes[topic])
                break
        return first

    def _publish(self, conn: Any, t_ns: int, raw: Any) -> None:
        data = bytes(raw)
        shift_ns = self.clock.due_ns(t_ns) + self._wall_offset_ns - t_ns
        if conn.topic not in self.publishers:            # re-drive: the recorded sea clock
            msg = self.sea_clock(data, t_ns, shift_ns)
            if msg is not None:
                self._sea_clock_pub.publish(msg)
            return
        if self.restamp is not None:
            data = self.restamp(conn.topic, data, shift_ns)
        self.publishers[conn.topic].publish(data)

    # -- control --------------------------------------------------------------------------------------------------
    def _services(self, node: Any) -> None:
        from std_srvs.srv import Trigger

        def srv(name: str, fn: Callable[[], tuple[bool, str]]) -> Any:
            def cb(_req: Any, resp: Any) -> Any:
                resp.success, resp.message = fn()
                return resp
            return node.create_service(Trigger, f'~/{name}', cb)
        self.services = [
            srv('pause', lambda: (self.clock.set_paused(True) or True, 'paused')),
            srv('resume', lambda: (self.clock.set_paused(False) or True, 'playing')),
            srv('toggle_paused', lambda: (True, 'paused' if self.clock.toggle() else 'playing')),
            srv('is_paused', lambda: (self.clock.paused, 'paused' if self.clock.paused else 'playing')),
            srv('play_next', self._play_next),
        ]

    def _play_next(self) -> tuple[bool, str]:
        if not self.clock.paused:
            return False, 'not paused: play_next works only while paused'
        ok = self.player.play_next()
        return ok, ('played the next message' if ok else 'no message played (end of the bag)')

    def key_action(self, action: str) -> None:
        """Keyboard: toggle_paused, play_next, faster, slower."""
        if action == 'toggle_paused':
            print(f'replay: {"paused" if self.clock.toggle() else "playing"}', flush=True)
        elif action == 'play_next':
            if self.clock.paused:
                self.player.play_next()
        elif action in ('faster', 'slower'):
            self.clock.set_rate(self.clock.rate * (1.1 if action == 'faster' else 1 / 1.1))
            print(f'replay: rate {self.clock.rate:.3g}', flush=True)

    @property
    def stats(self) -> PlayerStats:
        return self.player.stats

    # -- run ------------------------------------------------------------------------------------------------------
    def run(self, should_stop: Callable[[], bool] = lambda: False) -> PlayerStats:
        """Play (and loop) until the end of the bag or `should_stop()` is true."""
        o = self.options
        if self.clock_pub is not None:
            self.clock_pub.start()
        if o.wait_subscribers > 0:
            end = time.monotonic() + o.wait_subscribers
            while time.monotonic() < end and not should_stop():
                if all(p.get_subscription_count() > 0 for p in self.publishers.values()):
                    break
                time.sleep(0.02)
        self.clock.start(self.start_ns, time.monotonic() + o.delay)
        return self.player.run(should_stop)

    def close(self) -> None:
        if self.clock_pub is not None:
            self.clock_pub.stop()
        self.reader.close()


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='replay', description=__doc__.split('\n\n')[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument('bag', help='bag directory, its metadata.yaml, or an .mcap file')
    t = ap.add_argument_group('timing')
    t.add_argument('--rate', '-r', type=float, default=1.0, help='playback rate factor (default 1)')
    t.add_argument('--start-offset', type=float, default=0.0, metavar='S', help='start S seconds into the bag')
    t.add_argument('--playback-duration', '--duration', dest='duration', type=float, default=0.0, metavar='S',
                   help='play S seconds of bag time (0 = to the end)')
    t.add_argument('--loop', '-l', action='store_true', help='play again from the start offset when done')
    t.add_argument('--max-loops', type=int, default=0, help='with --loop: stop after this many passes')
    t.add_argument('--delay', '-d', type=float, default=1.0, metavar='S', help='s to wait for discovery before playing')
    t.add_argument('--wait-subscribers', type=float, default=0.0, metavar='S',
                   help='wait up to S seconds until every played topic has a subscriber, then --delay')
    t.add_argument('--start-paused', action='store_true', help='start paused (resume / play_next / keyboard)')
    t.add_argument('--clock', nargs='?', type=float, const=DEFAULT_CLOCK_HZ, default=0.0, metavar='HZ',
                   help=f'publish /clock (rosgraph_msgs/Clock) at HZ (default {DEFAULT_CLOCK_HZ:g}) with the bag time')
    t.add_argument('--disable-keyboard-controls', action='store_true', help='no keyboard control on a terminal')
    t.add_argument('--nice', type=int, default=0, metavar='N',
                   help='nice value of the replay process (e.g. -5 when it drives a live controller; needs '
                        'CAP_SYS_NICE, else a warning)')
    s = ap.add_argument_group('topics and QoS')
    s.add_argument('--topics', nargs='+', default=[], metavar='TOPIC', help='play these topics (exact names)')
    s.add_argument('--regex', '-e', '--include', dest='include', action='append', default=[], metavar='RE',
                   help='play topics matching RE (repeatable)')
    s.add_argument('--exclude-regex', '-x', '--exclude', dest='exclude', action='append', default=[], metavar='RE',
                   help='do not play topics matching RE (repeatable)')
    s.add_argument('--exclude-topics', nargs='+', default=[], metavar='TOPIC', help='do not play these topics')
    s.add_argument('--remap', '-m', action='append', default=[], help='FROM:=TO topic remapping (repeatable)')
    s.add_argument('--qos-profile-overrides-path', metavar='FILE', help='YAML of per-topic QoS (rosbag2 format)')
    s.add_argument('--qos-depth', type=int, default=100, help='history depth when the bag recorded none')
    r = ap.add_argument_group('re-drive into a live controller')
    r.add_argument('--redrive', action='store_true',
                   help='play only /hexaglide/setpoint/* topics, re-stamped, into a live controller')
    r.add_argument('--robot-config', default='',
                   help='the rig\'s robot config for the hash check (default hexaglide.yaml)')
    r.add_argument('--frame', default=redrive_checks.BASE_FRAME, help='frame_id the setpoints must carry')
    r.add_argument('--allow-unknown-config', action='store_true',
                   help='re-drive a bag that records no robot config hash')
    r.add_argument('--restamp', action='store_true', help='shift header stamps to the replay time')
    return ap


def options_from_args(args: argparse.Namespace) -> ReplayOptions:
    from .qos_overrides import load_overrides
    return ReplayOptions(
        rate=args.rate, start_offset=args.start_offset, duration=args.duration, loop=args.loop,
        include=tuple(args.include), exclude=tuple(args.exclude), topics=tuple(args.topics),
        exclude_topics=tuple(args.exclude_topics), remap=parse_remap(args.remap), delay=args.delay,
        restamp=args.restamp, qos_depth=args.qos_depth, max_loops=args.max_loops,
        wait_subscribers=args.wait_subscribers, clock_hz=args.clock or 0.0, start_paused=args.start_paused,
        qos_overrides=load_overrides(args.qos_profile_overrides_path) if args.qos_profile_overrides_path else {},
        redrive=args.redrive, frame=args.frame, robot_config=args.robot_config,
        allow_unknown_config=args.allow_unknown_config)


def main(argv: Optional[list[str]] = None) -> int:
    args_all = sys.argv if argv is None else ['replay'] + list(argv)
    # not rclpy's remove_ros_args: it also strips our 'FROM:=TO' --remap values
    ros_at = args_all.index('--ros-args') if '--ros-args' in args_all else len(args_all)
    args = build_parser().parse_args(args_all[1:ros_at])
    try:
        opts = options_from_args(args)
    except ValueError as exc:
        print(f'replay: {exc}', file=sys.stderr)
        return 2
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    rclpy.init(args=[args_all[0], *args_all[ros_at:]])
    node = rclpy.create_node('replay')
    if args.nice:
        from hexaglide_kinematics.ros_node import set_process_nice
        set_process_nice(args.nice, node.get_logger().warning, node.get_logger().info)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinning = threading.Event()
    spinning.set()

    def spin_services() -> None:
        while spinning.is_set() and rclpy.ok():
            try:
                executor.spin_once(timeout_sec=0.1)
            except Exception:  # noqa: BLE001 - shutdown race at exit
                return
    spin = threading.Thread(target=spin_services, name='replay-services', daemon=True)
    player: Optional[Replayer] = None
    keys = None
    rc = 0
    try:
        player = Replayer(node, args.bag, opts)
        for line in player.log:
            node.get_logger().info(line)
        spin.start()
        from .keyboard import HELP, KeyboardControl
        if not args.disable_keyboard_controls and KeyboardControl.available(sys.stdin.fileno()):
            keys = KeyboardControl(sys.stdin.fileno(), player.key_action)
            keys.start()
            print(f'replay: {HELP}', flush=True)
        node.get_logger().info(
            f'playing {args.bag}: {sorted(player.publishers)} at rate {opts.rate}'
            f'{" (re-drive)" if opts.redrive else ""}{" (paused)" if opts.start_paused else ""}'
            f'{f", /clock at {opts.clock_hz:g} Hz" if opts.clock_hz else ""}')
        stats = player.run(should_stop=lambda: not rclpy.ok())
        time.sleep(0.5)       # let the middleware deliver the last (reliable) messages before exiting
        print(stats.summary(), flush=True)
    except (BagError, ValueError, ImportError) as exc:     # BagError includes redrive.RedriveRefused
        print(f'replay: {exc}', file=sys.stderr)
        rc = 1
    except KeyboardInterrupt:
        if player is not None:
            print(player.stats.summary(), flush=True)
    finally:
        if keys is not None:
            keys.stop()
        if player is not None:
            player.close()
        spinning.clear()
        if spin.is_alive():
            spin.join(2.0)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return rc


if __name__ == '__main__':
    sys.exit(main())
