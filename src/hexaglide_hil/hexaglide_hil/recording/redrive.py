"""Re-drive: play a recorded session's setpoint stream into a live controller (``replay --redrive``).

What `replay` guarantees before and while it re-drives (the controller's soft start, limits and safety
supervisor stay in charge of the motion; arm it first):

- only the setpoint topics (:data:`SETPOINT_PATTERN`) are played;
- rate 1, no loop, no ``--clock``: the trajectory's velocities, accelerations and preview times are in the
  recorded sea's time, a live rig runs on the wall clock, and a loop would jump from the last setpoint to the first;
- the bag was recorded with the robot config the rig runs now (``robot_config_hash`` of the bag's campaign
  metadata equals the local one; a bag without a hash is refused unless explicitly allowed);
- every setpoint is in the frame the controller expects (``header.frame_id``; checked on the first message of each
  topic before anything is published, and on every message while playing);
- header stamps are moved by one constant shift per playback anchor (scheduled publish time - log time), so the
  stream is fresh and keeps its recorded spacing even when a message goes out late;
- the recorded sea clock (the sea-state / sea-model status on /diagnostics that carries the sea's own time) is
  re-published with the same shift under the replay's status name (:class:`SeaClockRelay`), so the re-driven
  session's bag places the sea's t = 0 exactly where its setpoints put it and ``report A B`` compares the two
  sessions sample for sample.
"""
from __future__ import annotations

import re
from typing import Any, Callable, Iterable, Mapping, Optional

from hexaglide_kinematics.names import BASE_FRAME

from .bagio import BagError
from .campaign import robot_config_hash

SETPOINT_PATTERN = r'^/hexaglide/setpoint/'


class RedriveRefused(BagError):
    """The bag or the options are not safe to re-drive; the message says why."""


def check_options(rate: float, clock: bool, loop: bool, include: Iterable[str]) -> None:
    bad = [p for p in include if not p.startswith('^/hexaglide/setpoint')]
    if bad:
        raise RedriveRefused(f'--redrive plays only the setpoint topics ({SETPOINT_PATTERN}); --include {bad} '
                             'not allowed')
    if rate != 1.0:
        raise RedriveRefused(f'--redrive needs --rate 1 (got {rate:g}): the recorded velocities, accelerations '
                             'and preview times are in the sea\'s own time')
    if clock:
        raise RedriveRefused('--redrive with --clock: a live controller runs on the wall clock, not the bag\'s')
    if loop:
        raise RedriveRefused('--redrive with --loop: the setpoint would jump from the last to the first pose')


def check_config(custom_data: Mapping[str, str], robot_config: Optional[str] = None,
                 allow_unknown: bool = False) -> str:
    """Compare the bag's robot_config_hash with the local robot config; returns a line for the log."""
    path, local = robot_config_hash(robot_config or None)
    recorded = str(custom_data.get('robot_config_hash', ''))
    if not recorded.startswith('sha256:'):
        if allow_unknown:
            return (f'robot config of the bag unknown ({recorded or "no campaign metadata"}); re-driving on '
                    f'{path} ({local[:19]}...) because --allow-unknown-config was given')
        raise RedriveRefused(f'the bag records no robot config hash ({recorded or "no campaign metadata"}): '
                             'cannot prove it was recorded on this robot config; pass --allow-unknown-config to '
                             're-drive anyway')
    if recorded != local:
        raise RedriveRefused(f"the bag was recorded with another robot config ({custom_data.get('robot_config', '?')}"
                             f' {recorded[:19]}...) than this rig runs ({path} {local[:19]}...)')
    return f'robot config matches the bag ({path} {local[:19]}...)'


def frame_of(msg: Any) -> Optional[str]:
    header = getattr(msg, 'header', None)
    return None if header is None else str(header.frame_id)


def check_frames(first_messages: Mapping[str, Any], frame: str = BASE_FRAME) -> None:
    """`first_messages`: topic -> first deserialized message; every header.frame_id must be `frame`."""
    for topic, msg in first_messages.items():
        got = frame_of(msg)
        if got is not None and got != frame:
            raise RedriveRefused(f'{topic}: setpoints are in frame {got!r}, the controller expects {frame!r}')


class Restamper:
    """Checks a setpoint's frame and moves header.stamp by ``shift_ns``.

    A message whose first field is its ``std_msgs/Header`` (every stamped message) is re-stamped without
    deserializing the rest: its Header is read from the front of the CDR data, moved, serialized again and put in
    place of the same bytes. The stamp has a fixed size and frame_id is unchanged, so every later field keeps its
    offset and alignment. A full deserialize + serialize of a 21-point MultiDOFJointTrajectory took most of the
    replay's CPU, and a replay starved of CPU fell 0.57 s behind its schedule and the controller refused the stale
    setpoints (docs/recording.md, "Re-drive"). Any other message, or one whose front bytes are not its Header's
    CDR, goes the full way."""

    def __init__(self, classes: Mapping[str, Any], frame: Optional[str] = BASE_FRAME):
        from rclpy.serialization import deserialize_message, serialize_message
        from std_msgs.msg import Header
        self.classes = classes
        self.frame = frame
        self._deser: Callable[[bytes, Any], Any] = deserialize_message
        self._ser: Callable[[Any], bytes] = serialize_message
        self._header_cls = Header
        self._header_first = {topic for topic, cls in classes.items()
                              if next(iter(cls.get_fields_and_field_types().items()), None)
                              == ('header', 'std_msgs/Header')}

    def __call__(self, topic: str, raw: bytes, shift_ns: int) -> bytes:
        if topic in self._header_first:
            header = self._deser(raw, self._header_cls)       # the Header at the front of the message
            front = self._ser(header)
            if raw[:len(front)] == front:
                self._move(topic, header, shift_ns)
                return self._ser(header) + raw[len(front):]
        msg = self._deser(raw, self.classes[topic])
        header = getattr(msg, 'header', None)
        if header is None:
            return raw
        self._move(topic, header, shift_ns)
        return self._ser(msg)

    def _move(self, topic: str, header: Any, shift_ns: int) -> None:
        if self.frame is not None and header.frame_id != self.frame:
            raise RedriveRefused(f'{topic}: a setpoint in frame {header.frame_id!r} (expected {self.frame!r}); '
                                 're-drive stopped')
        ns = header.stamp.sec * 1_000_000_000 + header.stamp.nanosec + shift_ns
        header.stamp.sec, header.stamp.nanosec = divmod(max(0, ns), 1_000_000_000)


DIAGNOSTICS_TOPIC = '/diagnostics'


class SeaClockRelay:
    """Recorded /diagnostics -> the sea-clock statuses only, renamed to ``status_name``, stamped with the recorded
    stamp (the log time when the stamp is not on the bag's clock, as the report reads it) moved by ``shift_ns``;
    None when the array carries no sea clock."""

    def __init__(self, status_name: str, bag_name: str):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.serialization import deserialize_message
        from .session_data import SEA_TIME_KEYS, STAMP_ON_BAG_CLOCK_NS
        self.cls = DiagnosticArray
        self.status_name = status_name
        self.bag_name = bag_name
        self.keys = set(SEA_TIME_KEYS)
        self._deser = deserialize_message
        self._on_bag_clock_ns = STAMP_ON_BAG_CLOCK_NS

    def __call__(self, raw: bytes, log_ns: int, shift_ns: int) -> Optional[Any]:
        msg = self._deser(raw, self.cls)
        kept = [st for st in msg.status if any(v.key in self.keys for v in st.values)]
        if not kept:
            return None
        for st in kept:
            st.message = f're-drive of {self.bag_name} ({st.name}: {st.message})'
            st.name = self.status_name
            for v in st.values:
                if v.key == 'source':
                    v.value = f're-drive of {self.bag_name}: {v.value}'
        msg.status = kept
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if not ns or abs(ns - log_ns) >= self._on_bag_clock_ns:
            ns = log_ns
        ns += shift_ns
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(max(0, ns), 1_000_000_000)
        return msg


def is_setpoint(topic: str) -> bool:
    return re.search(SETPOINT_PATTERN, topic) is not None
