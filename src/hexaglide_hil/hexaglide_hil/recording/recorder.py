"""Recording engine: discovers topics on a node's graph, subscribes raw with rosbag2's QoS adaptation and
writes every message into a :class:`~hexaglide_hil.recording.bagio.BagWriter` (logTime = receive time,
publishTime = source time).

Taking messages: rclpy's Python executor costs ~150-200 us per message here (wait-set rebuild per
callback), which at a 250 Hz session (~2000 msg/s) is a third of a core and lets a backlog build on a loaded
machine. By default the subscriptions therefore live on a second node that is never spun, and a drain
thread takes them directly (``Subscription.handle.take_message``, what the executor itself calls) every
`poll_period`; the timestamps come from the middleware (receive / source time), so polling adds no timing
error. ``poll_period = 0`` uses ordinary executor callbacks instead.
"""
from __future__ import annotations

import importlib
import re
import threading
import time
from dataclasses import dataclass
from typing import Any, Optional

from rclpy.exceptions import InvalidHandle
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

from .bagio import BagError, BagWriter, INFINITE, Topic, adapt_qos

_NS_INF = 9223372036854775807


def import_message(msgtype: str) -> Any:
    """Python class of 'pkg/msg/Type' (rosidl generated module)."""
    pkg, kind, name = msgtype.split('/')
    module = importlib.import_module(f'{pkg}.{kind}')
    return getattr(module, name)


def _qtime(duration: Any) -> QosTime:
    ns = int(getattr(duration, 'nanoseconds', 0))
    if ns <= 0 or ns >= _NS_INF:
        return INFINITE if ns >= _NS_INF else QosTime(0, 0)
    return QosTime(*divmod(ns, 1_000_000_000))


def qos_from_rclpy(p: QoSProfile) -> Qos:
    """rclpy QoSProfile (e.g. of a discovered publisher) -> rosbags Qos (rosbag2 metadata form)."""
    def enum(cls: Any, value: Any) -> Any:
        try:
            return cls[value.name]
        except KeyError:
            return cls['UNKNOWN']
    return Qos(enum(QosHistory, p.history), int(p.depth), enum(QosReliability, p.reliability),
               enum(QosDurability, p.durability), _qtime(p.deadline), _qtime(p.lifespan),
               enum(QosLiveliness, p.liveliness), _qtime(p.liveliness_lease_duration),
               bool(p.avoid_ros_namespace_conventions))


def qos_to_rclpy(q: Qos) -> QoSProfile:
    """rosbags Qos -> rclpy QoSProfile (history, depth, reliability, durability, liveliness; deadline and
    lifespan are left at their defaults, as ros2 bag play does)."""
    def enum(cls: Any, value: Any, default: Any) -> Any:
        try:
            return cls[value.name]
        except KeyError:
            return default
    hist = enum(HistoryPolicy, q.history, HistoryPolicy.KEEP_LAST)
    if hist not in (HistoryPolicy.KEEP_LAST, HistoryPolicy.KEEP_ALL):
        hist = HistoryPolicy.KEEP_LAST
    rel = enum(ReliabilityPolicy, q.reliability, ReliabilityPolicy.RELIABLE)
    if rel not in (ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT):
        rel = ReliabilityPolicy.RELIABLE
    dur = enum(DurabilityPolicy, q.durability, DurabilityPolicy.VOLATILE)
    if dur not in (DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL):
        dur = DurabilityPolicy.VOLATILE
    return QoSProfile(history=hist, depth=max(1, int(q.depth) or 10), reliability=rel, durability=dur,
                      liveliness=LivelinessPolicy.AUTOMATIC)


@dataclass
class RecorderOptions:
    include: tuple[str, ...] = ()           # regexes (re.search on the topic name); empty = every topic
    exclude: tuple[str, ...] = ()
    include_hidden: bool = False            # topics with a path component starting with '_'
    qos_depth: int = 1000                   # keep_last depth of the recording subscriptions (4 s at 250 Hz)
    discovery_period: float = 1.0           # s
    poll_period: float = 0.002              # s between drain passes; 0 = executor callbacks


class Recorder:
    """Subscribes to every matching topic of `node`'s graph and writes messages into `writer`."""

    def __init__(self, node: Node, writer: BagWriter, options: Optional[RecorderOptions] = None):
        self.node = node
        self.writer = writer
        self.options = options or RecorderOptions()
        try:
            self._inc = [re.compile(p) for p in self.options.include if p]
            self._exc = [re.compile(p) for p in self.options.exclude if p]
        except re.error as exc:
            raise ValueError(f'recorder include/exclude: invalid regular expression ({exc})') from exc
        self._subs: dict[str, Any] = {}
        self._topics: dict[str, Topic] = {}
        self._requested: dict[str, Qos] = {}
        self._warned: set[str] = set()
        self._lock = threading.Lock()
        self.received = 0
        self.closed = False
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self.sub_node: Node = node
        if self.options.poll_period > 0:
            from rclpy import create_node
            self.sub_node = create_node(node.get_name() + '_subscriptions', namespace=node.get_namespace(),
                                        context=node.context, start_parameter_services=False,
                                        enable_rosout=False)
            self._thread = threading.Thread(target=self._drain_loop, name='recorder-drain', daemon=True)
            self._thread.start()

    def wanted(self, topic: str) -> bool:
        if not self.options.include_hidden and any(p.startswith('_') for p in topic.split('/') if p):
            return False
        if self._inc and not any(p.search(topic) for p in self._inc):
            return False
        return not any(p.search(topic) for p in self._exc)

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.node.get_logger().warning(text)

    def discover(self) -> int:
        """One discovery pass; returns the number of topics newly subscribed."""
        if self.closed:
            return 0
        new = 0
        for topic, types in self.node.get_topic_names_and_types():
            if not self.wanted(topic):
                continue
            if len(types) != 1 and topic not in self._subs:
                self._warn_once(topic + '#types', f'topic {topic} has several types {types}; recording {types[0]}')
            msgtype = types[0]
            pubs = [p for p in self.node.get_publishers_info_by_topic(topic)
                    if p.topic_type == msgtype]
            if not pubs:
                continue            # like rosbag2: only topics that have a publisher
            offered = [qos_from_rclpy(p.qos_profile) for p in pubs]
            request = adapt_qos(offered, self.options.qos_depth)
            if topic in self._subs:
                old = self._requested[topic]
                if (old.reliability, old.durability) != (request.reliability, request.durability) and \
                        request.reliability == QosReliability.BEST_EFFORT and \
                        old.reliability == QosReliability.RELIABLE:
                    # a best-effort publisher joined: a reliable subscription would not hear it
                    self.node.get_logger().warning(
                        f'{topic}: publishers now offer best_effort; re-subscribing best_effort')
                    with self._lock:
                        self.sub_node.destroy_subscription(self._subs.pop(topic))
                else:
                    continue
            try:
                cls = import_message(msgtype)
                hash_ = str(getattr(pubs[0], 'topic_type_hash', '') or '')
                rec_topic = self.writer.add_topic(topic, msgtype, offered,
                                                  type_hash_=hash_ if hash_.startswith('RIHS01_') else '')
            except (ImportError, AttributeError, ValueError, BagError) as exc:
                self._warn_once(topic, f'not recording {topic} [{msgtype}]: {exc}')
                continue
            with self._lock:
                self._subs[topic] = self.sub_node.create_subscription(
                    cls, topic, self._callback(rec_topic), qos_to_rclpy(request), raw=True)
                self._topics[topic] = rec_topic
            self._requested[topic] = request
            new += 1
            self.node.get_logger().info(
                f'recording {topic} [{msgtype}] {request.reliability.name.lower()}/'
                f'{request.durability.name.lower()} depth {request.depth}')
        return new

    def _callback(self, topic: Topic) -> Any:
        def on_message(data: bytes, info: Any) -> None:   # executor mode (poll_period = 0)
            if not self.closed:
                self._write(topic, data, info)
        return on_message

    def drain_once(self, max_per_topic: int = 2000) -> int:
        """Take and write every message waiting in the subscriptions; returns how many."""
        n = 0
        with self._lock:
            for topic, sub in self._subs.items():
                rec_topic = self._topics[topic]
                for _ in range(max_per_topic):
                    try:
                        with sub.handle:
                            got = sub.handle.take_message(sub.msg_type, True)
                    except InvalidHandle:
                        break
                    if got is None:
                        break
                    self._write(rec_topic, got[0], got[1])
                    n += 1
        return n

    def _drain_loop(self) -> None:
        while not self._stop.is_set():
            try:
                n = self.drain_once()
            except Exception as exc:  # noqa: BLE001 - keep recording; report once
                self._warn_once('drain', f'recorder drain error: {exc!r}')
                n = 0
            if n == 0:
                self._stop.wait(self.options.poll_period)

    def _write(self, topic: Topic, data: bytes, info: Any) -> None:
        recv = int(info.get('received_timestamp') or 0) or time.time_ns()
        src = int(info.get('source_timestamp') or 0) or recv
        self.writer.write(topic, data, recv, src)
        self.received += 1

    @property
    def topics(self) -> list[str]:
        return sorted(self._subs)

    def close(self) -> None:
        """Stop recording and finish the bag."""
        if self.closed:
            return
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
            try:
                self.drain_once()            # what arrived until now
            except Exception:  # noqa: BLE001 - context may be shut down already
                pass
        self.closed = True
        with self._lock:
            for sub in self._subs.values():
                try:
                    self.sub_node.destroy_subscription(sub)
                except Exception:  # noqa: BLE001 - node may already be destroyed at shutdown
                    pass
            self._subs.clear()
        if self.sub_node is not self.node:
            try:
                self.sub_node.destroy_node()
            except Exception:  # noqa: BLE001
                pass
        self.writer.close()
