"""`replay`: republish a rosbag2 bag (any rosbag2/MCAP writer) with its original timing.

    replay BAG [--rate R] [--start-offset S] [--loop] [--include RE] [--exclude RE] [--remap FROM:=TO]
               [--delay S] [--redrive] [--restamp] [--duration S]

Timing follows logTime (receive time), as ``ros2 bag play`` does: message k is published at
``start + (t_k - t_first - start_offset) / rate``. Every topic is published with the QoS its publishers
offered when recorded (reliable / transient_local only if all of them did); bags without recorded QoS
(e.g. mcap-ros2-support) get reliable/volatile depth 100.

``--redrive`` replays only the setpoint topics (``^/hexaglide/setpoint/``) into a live controller and
re-stamps their headers to the replay time (keeping each stamp's offset to its logTime), so a recorded sea
session is re-run on the rig; the controller's own limits and safety supervisor stay in charge.
"""
from __future__ import annotations

import argparse
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Optional

from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection, ConnectionExtRosbag2

from .bagio import BagError, playback_qos

SETPOINT_PATTERN = r'^/hexaglide/setpoint/'


@dataclass
class ReplayOptions:
    rate: float = 1.0
    start_offset: float = 0.0               # s into the bag
    duration: float = 0.0                   # s of bag time to play, 0 = to the end
    loop: bool = False
    include: tuple[str, ...] = ()
    exclude: tuple[str, ...] = ()
    remap: dict[str, str] = field(default_factory=dict)
    delay: float = 1.0                      # s between creating publishers and the first message (discovery)
    restamp: bool = False                   # shift header.stamp by (publish wall time - logTime)
    qos_depth: int = 100
    max_loops: int = 0                      # with loop: stop after this many passes (0 = until stopped)
    wait_subscribers: float = 0.0           # s: before playing, wait (up to this) until every topic is subscribed


@dataclass
class ReplayStats:
    published: int = 0
    loops: int = 0
    lateness: list[float] = field(default_factory=list)    # s, actual - scheduled publish time
    per_topic: dict[str, int] = field(default_factory=dict)

    def summary(self) -> str:
        import numpy as np
        if not self.lateness:
            return 'replay: no messages published'
        lat = np.asarray(self.lateness) * 1e3
        return (f'replay: {self.published} messages on {len(self.per_topic)} topics, {self.loops} pass(es); '
                f'lateness p50 {np.percentile(lat, 50):.2f} ms, p99 {np.percentile(lat, 99):.2f} ms, '
                f'max {lat.max():.2f} ms')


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


def open_bag(path: str | Path) -> AnyReader:
    """AnyReader over a bag directory or a single .mcap file, with a clear error for torn bags."""
    path = Path(path)
    if path.is_dir() and not (path / 'metadata.yaml').is_file():
        raise BagError(f'{path}: no metadata.yaml (recorder killed?): run `reindex {path}` first')
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    reader = AnyReader([path])
    try:
        reader.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises several reader error types
        raise BagError(f'{path}: cannot open bag ({exc}); if the recorder died, run `reindex {path}`') from exc
    return reader


def select_connections(reader: AnyReader, include: Iterable[str], exclude: Iterable[str]) -> list[Connection]:
    inc = [re.compile(p) for p in include if p]
    exc = [re.compile(p) for p in exclude if p]
    return [c for c in reader.connections
            if (not inc or any(p.search(c.topic) for p in inc)) and not any(p.search(c.topic) for p in exc)]


def recorded_qos(connections: list[Connection]) -> list[Any]:
    out: list[Any] = []
    for c in connections:
        if isinstance(c.ext, ConnectionExtRosbag2):
            out.extend(c.ext.offered_qos_profiles)
    return out


class Replayer:
    """Publishes the selected messages of a bag on `node` with the bag's timing."""

    def __init__(self, node: Any, bag: str | Path, options: Optional[ReplayOptions] = None):
        from .recorder import import_message, qos_to_rclpy
        self.node = node
        self.options = o = options or ReplayOptions()
        if o.rate <= 0:
            raise ValueError(f'rate: expected > 0, got {o.rate}')
        if o.start_offset < 0:
            raise ValueError(f'start_offset: expected >= 0 s, got {o.start_offset}')
        self.reader = open_bag(bag)
        self.connections = select_connections(self.reader, o.include, o.exclude)
        if not self.connections:
            topics = sorted({c.topic for c in self.reader.connections})
            raise BagError(f'{bag}: no topic matches include={list(o.include)} exclude={list(o.exclude)}; '
                           f'bag topics: {topics}')
        self.publishers: dict[str, Any] = {}
        self.classes: dict[str, Any] = {}
        by_topic: dict[str, list[Connection]] = {}
        for c in self.connections:
            by_topic.setdefault(c.topic, []).append(c)
        for topic, conns in by_topic.items():
            cls = import_message(conns[0].msgtype)
            out = o.remap.get(topic, topic)
            qos = qos_to_rclpy(playback_qos(recorded_qos(conns), o.qos_depth))
            self.publishers[topic] = node.create_publisher(cls, out, qos)
            self.classes[topic] = cls
        self.stats = ReplayStats()
        self.start_ns = self.reader.start_time + int(o.start_offset * 1e9)
        self.stop_ns = self.start_ns + int(o.duration * 1e9) if o.duration > 0 else None

    def _restamp(self, topic: str, raw: bytes, shift_ns: int) -> bytes:
        from rclpy.serialization import deserialize_message, serialize_message
        msg = deserialize_message(raw, self.classes[topic])
        header = getattr(msg, 'header', None)
        if header is None:
            return raw
        ns = header.stamp.sec * 1_000_000_000 + header.stamp.nanosec + shift_ns
        header.stamp.sec, header.stamp.nanosec = divmod(max(0, ns), 1_000_000_000)
        return serialize_message(msg)

    def run(self, should_stop: Any = lambda: False) -> ReplayStats:
        """Play (and loop) until the end of the bag or `should_stop()` is true."""
        o = self.options
        if o.wait_subscribers > 0:
            end = time.monotonic() + o.wait_subscribers
            while time.monotonic() < end and not should_stop():
                if all(p.get_subscription_count() > 0 for p in self.publishers.values()):
                    break
                time.sleep(0.02)
        t_wall0 = time.monotonic() + o.delay
        while True:
            for conn, t_ns, raw in self.reader.messages(connections=self.connections, start=self.start_ns,
                                                         stop=self.stop_ns):
                target = t_wall0 + (t_ns - self.start_ns) / 1e9 / o.rate
                while True:
                    now = time.monotonic()
                    if now >= target or should_stop():
                        break
                    time.sleep(min(target - now, 0.05))
                if should_stop():
                    return self.stats
                data = bytes(raw)
                if o.restamp:
                    data = self._restamp(conn.topic, data, time.time_ns() - t_ns)
                self.publishers[conn.topic].publish(data)
                self.stats.lateness.append(time.monotonic() - target)
                self.stats.published += 1
                self.stats.per_topic[conn.topic] = self.stats.per_topic.get(conn.topic, 0) + 1
            self.stats.loops += 1
            if not o.loop or (o.max_loops and self.stats.loops >= o.max_loops) or should_stop():
                return self.stats
            end_ns = self.stop_ns or self.reader.end_time
            t_wall0 += (end_ns - self.start_ns) / 1e9 / o.rate

    def close(self) -> None:
        self.reader.close()


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='replay', description=__doc__.split('\n\n')[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument('bag', help='bag directory or .mcap file')
    ap.add_argument('--rate', type=float, default=1.0, help='playback rate factor (default 1)')
    ap.add_argument('--start-offset', type=float, default=0.0, help='start this many seconds into the bag')
    ap.add_argument('--duration', type=float, default=0.0, help='play this many seconds of bag time (0 = all)')
    ap.add_argument('--loop', action='store_true', help='play again from the start offset when done')
    ap.add_argument('--include', action='append', default=[], help='regex of topics to play (repeatable)')
    ap.add_argument('--exclude', action='append', default=[], help='regex of topics not to play (repeatable)')
    ap.add_argument('--remap', action='append', default=[], help='FROM:=TO topic remapping (repeatable)')
    ap.add_argument('--delay', type=float, default=1.0, help='s to wait for discovery before playing')
    ap.add_argument('--redrive', action='store_true',
                    help='play only /hexaglide/setpoint/* topics, re-stamped, into a live controller')
    ap.add_argument('--restamp', action='store_true', help='shift header stamps to the replay time')
    ap.add_argument('--qos-depth', type=int, default=100)
    ap.add_argument('--wait-subscribers', type=float, default=0.0, metavar='S',
                    help='wait up to S seconds until every played topic has a subscriber, then --delay')
    ap.add_argument('--max-loops', type=int, default=0, help='with --loop: stop after this many passes')
    return ap


def main(argv: Optional[list[str]] = None) -> int:
    import rclpy
    args_all = sys.argv if argv is None else ['replay'] + list(argv)
    # not rclpy's remove_ros_args: it also strips our 'FROM:=TO' --remap values
    own = args_all[1:args_all.index('--ros-args')] if '--ros-args' in args_all else args_all[1:]
    args = build_parser().parse_args(own)
    include = list(args.include)
    if args.redrive:
        include = [SETPOINT_PATTERN] if not include else include
        bad = [p for p in include if not p.startswith('^/hexaglide/setpoint')]
        if bad:
            print(f'replay: --redrive plays only setpoint topics; --include {bad} not allowed', file=sys.stderr)
            return 2
    try:
        opts = ReplayOptions(rate=args.rate, start_offset=args.start_offset, duration=args.duration,
                             loop=args.loop, include=tuple(include), exclude=tuple(args.exclude),
                             remap=parse_remap(args.remap), delay=args.delay,
                             restamp=args.restamp or args.redrive, qos_depth=args.qos_depth,
                             wait_subscribers=args.wait_subscribers, max_loops=args.max_loops)
    except ValueError as exc:
        print(f'replay: {exc}', file=sys.stderr)
        return 2
    rclpy.init(args=[args_all[0]] + (args_all[args_all.index('--ros-args'):] if '--ros-args' in args_all else []))
    node = rclpy.create_node('replay')
    player = None
    try:
        player = Replayer(node, args.bag, opts)
        node.get_logger().info(
            f'playing {args.bag}: {sorted(player.publishers)} at rate {opts.rate}'
            f'{" (re-drive)" if args.redrive else ""}')
        stats = player.run(should_stop=lambda: not rclpy.ok())
        time.sleep(0.5)       # let the middleware deliver the last (reliable) messages before exiting
        print(stats.summary())
    except (BagError, ValueError, ImportError) as exc:
        print(f'replay: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        if player is not None:
            print(player.stats.summary())
    finally:
        if player is not None:
            player.close()
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
