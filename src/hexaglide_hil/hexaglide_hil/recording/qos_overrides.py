"""QoS overrides for `replay` from a YAML file in rosbag2's format (``ros2 bag play --qos-profile-overrides-path``)::

    /hexaglide/platform/pose:
      reliability: best_effort      # reliable | best_effort | system_default
      durability: volatile          # volatile | transient_local | system_default
      history: keep_last            # keep_last | keep_all | system_default
      depth: 10
      deadline: {sec: 0, nsec: 20000000}
      lifespan: {sec: 1, nsec: 0}
      liveliness: automatic         # automatic | manual_by_topic | system_default
      liveliness_lease_duration: {sec: 2, nsec: 0}
      avoid_ros_namespace_conventions: false

Keys are topic names as recorded (or after ``--remap``); a profile names only what it overrides, the rest stays
as the bag recorded it. Errors name the file, the topic and the key.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping

import yaml

POLICIES = {
    'history': {'keep_last': 'KEEP_LAST', 'keep_all': 'KEEP_ALL', 'system_default': 'SYSTEM_DEFAULT'},
    'reliability': {'reliable': 'RELIABLE', 'best_effort': 'BEST_EFFORT', 'system_default': 'SYSTEM_DEFAULT'},
    'durability': {'volatile': 'VOLATILE', 'transient_local': 'TRANSIENT_LOCAL', 'system_default': 'SYSTEM_DEFAULT'},
    'liveliness': {'automatic': 'AUTOMATIC', 'manual_by_topic': 'MANUAL_BY_TOPIC', 'system_default': 'SYSTEM_DEFAULT'},
}
DURATIONS = ('deadline', 'lifespan', 'liveliness_lease_duration')
KEYS = (*POLICIES, 'depth', *DURATIONS, 'avoid_ros_namespace_conventions')


class QosOverrideError(ValueError):
    """The override file cannot be used; the message names the file, topic and key."""


def load_overrides(path: str | os.PathLike) -> dict[str, dict[str, Any]]:
    """{topic: {key: value}} validated (policy names lower-case, durations as (sec, nsec))."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text(encoding='utf-8'))
    except OSError as exc:
        raise QosOverrideError(f'{p}: cannot read QoS override file ({exc.strerror or exc})') from None
    except yaml.YAMLError as exc:
        raise QosOverrideError(f'{p}: not YAML ({str(exc).splitlines()[0]})') from None
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise QosOverrideError(f'{p}: expected a mapping of topic name -> QoS profile, got {type(data).__name__}')
    out: dict[str, dict[str, Any]] = {}
    for topic, prof in data.items():
        where = f'{p.name}: {topic}'
        if not isinstance(topic, str) or not topic.startswith('/'):
            raise QosOverrideError(f'{where}: topic names must be absolute (start with /)')
        if not isinstance(prof, Mapping):
            raise QosOverrideError(f'{where}: expected a mapping of QoS keys, got {type(prof).__name__}')
        out[topic] = {k: _value(where, k, v) for k, v in prof.items()}
    return out


def _value(where: str, key: Any, value: Any) -> Any:
    if key in POLICIES:
        name = str(value).lower()
        if name not in POLICIES[key]:
            raise QosOverrideError(f'{where}: {key}: expected one of {sorted(POLICIES[key])}, got {value!r}')
        return name
    if key == 'depth':
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise QosOverrideError(f'{where}: depth: expected an integer >= 0, got {value!r}')
        return value
    if key in DURATIONS:
        if not isinstance(value, Mapping) or set(value) - {'sec', 'nsec'}:
            raise QosOverrideError(f'{where}: {key}: expected {{sec: S, nsec: N}}, got {value!r}')
        sec, nsec = value.get('sec', 0), value.get('nsec', 0)
        if not all(isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in (sec, nsec)):
            raise QosOverrideError(f'{where}: {key}: sec and nsec must be integers >= 0, got {value!r}')
        return (sec, nsec)
    if key == 'avoid_ros_namespace_conventions':
        if not isinstance(value, bool):
            raise QosOverrideError(f'{where}: {key}: expected true or false, got {value!r}')
        return value
    raise QosOverrideError(f'{where}: unknown QoS key {key!r}; expected some of {list(KEYS)}')


def apply(profile: Any, override: Mapping[str, Any]) -> Any:
    """A copy of rclpy QoSProfile `profile` with `override` (from :func:`load_overrides`) applied."""
    from rclpy.duration import Duration
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                           ReliabilityPolicy)
    enums = {'history': HistoryPolicy, 'reliability': ReliabilityPolicy, 'durability': DurabilityPolicy,
             'liveliness': LivelinessPolicy}
    kw = {k: getattr(profile, k) for k in ('history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
                                           'liveliness', 'liveliness_lease_duration',
                                           'avoid_ros_namespace_conventions')}
    for key, value in override.items():
        if key in enums:
            kw[key] = enums[key][POLICIES[key][value]]
        elif key in DURATIONS:
            kw[key] = Duration(seconds=value[0], nanoseconds=value[1])
        else:
            kw[key] = value
    if kw['history'] == HistoryPolicy.KEEP_LAST and not kw['depth']:
        kw['depth'] = 1
    return QoSProfile(**kw)


def describe(profile: Any) -> str:
    """Short text of an rclpy QoSProfile for the log."""
    return (f'{profile.reliability.name.lower()}/{profile.durability.name.lower()}/'
            f'{profile.history.name.lower()} depth {profile.depth}')
