"""rosbag2 (Jazzy, metadata version 9) bag directories with MCAP storage, written with the `mcap` library.

Layout written by :class:`BagWriter` (same as ``ros2 bag record -s mcap``)::

    <bag>/metadata.yaml        rosbag2_bagfile_information, version 9
    <bag>/<bag>_0.mcap         profile ros2, ros2msg schemas (full text), cdr channels with
    <bag>/<bag>_1.mcap ...     offered_qos_profiles + topic_type_hash, Metadata record 'rosbag2',
                               zstd chunks, summary with statistics / chunk + message indexes

Why not ``rosbags.rosbag2.Writer``: it writes publishTime = logTime, flushes chunks only at 1 MiB (no time
bound, so a SIGKILL could lose minutes at low rates), does not split and writes no ``topic_type_hash``.

This module imports no ROS: message definitions and type hashes are read from the installed
``share/<pkg>/msg/<Type>.msg`` / ``.json`` files, QoS is handled as :class:`rosbags.interfaces.Qos`.
"""
from __future__ import annotations

import io
import json
import os
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Optional

import yaml
from mcap.writer import CompressionType, IndexType, Writer as McapWriter
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos

ROS_DISTRO = 'jazzy'
METADATA_VERSION = 9
DELIMITER = '=' * 80 + '\n'
PRIMITIVES = {
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32', 'uint32',
    'int64', 'uint64', 'string', 'wstring', 'time', 'duration',
}
INFINITE = QosTime(9223372036, 854775807)
#: MCAP Metadata record holding the bag's custom_data (campaign metadata), written when a file opens and on every
#: change, so a torn file keeps it (the rosbag2 record is written only when a file is finished)
CUSTOM_DATA_RECORD = 'hexaglide_campaign'
DEFAULT_QOS = Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE, INFINITE,
                  INFINITE, QosLiveliness.AUTOMATIC, INFINITE, False)


class BagError(RuntimeError):
    """A bag cannot be written, read or repaired; the message names the file and the reason."""


# ---------------------------------------------------------------------------------------------------------
# Message definitions and type hashes from the installed interface packages
# ---------------------------------------------------------------------------------------------------------

def _share_roots() -> list[Path]:
    roots = [Path(p) / 'share' for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    roots.append(Path(sys.prefix) / 'share')
    return [r for r in roots if r.is_dir()]


def split_type(msgtype: str) -> tuple[str, str]:
    """'pkg/msg/Type' or 'pkg/Type' -> ('pkg', 'Type')."""
    parts = msgtype.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise BagError(f'message type {msgtype!r}: expected "pkg/msg/Type"')


def find_interface_file(msgtype: str, suffix: str) -> Path:
    """Path of share/<pkg>/msg/<Type><suffix> in AMENT_PREFIX_PATH or the interpreter prefix."""
    pkg, name = split_type(msgtype)
    for root in _share_roots():
        cand = root / pkg / 'msg' / f'{name}{suffix}'
        if cand.is_file():
            return cand
    raise BagError(f'message type {msgtype}: {pkg}/msg/{name}{suffix} not found under '
                   f'{[str(r) for r in _share_roots()]} (is the interface package installed?)')


def _msg_dependencies(pkg: str, text: str) -> list[str]:
    """Non-primitive field types of a .msg text, as 'pkg/Type', in field order."""
    deps: list[str] = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        if len(tokens) < 2:
            continue
        ftype = tokens[0].split('[', 1)[0]     # arrays: T[], T[N], T[<=N]
        ftype = ftype.split('<=', 1)[0]        # bounded strings: string<=N
        if ftype in PRIMITIVES:
            continue
        if '/' in ftype:
            dpkg, dname = split_type(ftype)
        else:
            dpkg, dname = pkg, ftype
        dep = f'{dpkg}/{dname}'
        if dep not in deps:
            deps.append(dep)
    return deps


_DEF_CACHE: dict[str, tuple[str, str]] = {}


def message_definition(msgtype: str) -> str:
    """Full ros2msg definition as rosbag2 Jazzy writes it: the type's .msg text, then depth-first for every
    dependency a line of 80 '=', 'MSG: pkg/Type' and its .msg text."""
    seen: set[str] = set()

    def text_of(t: str) -> str:
        return find_interface_file(t, '.msg').read_text(encoding='utf-8')

    def rec(t: str) -> str:
        pkg, _ = split_type(t)
        out = text_of(t)
        for dep in _msg_dependencies(pkg, out):
            if dep not in seen:
                seen.add(dep)
                out += '\n' + DELIMITER + f'MSG: {dep}\n' + rec(dep)
        return out

    return rec(msgtype)


def type_hash(msgtype: str) -> str:
    """RIHS01 type description hash from the installed share/<pkg>/msg/<Type>.json."""
    data = json.loads(find_interface_file(msgtype, '.json').read_text(encoding='utf-8'))
    pkg, name = split_type(msgtype)
    for entry in data.get('type_hashes', []):
        if entry.get('type_name') == f'{pkg}/msg/{name}':
            return entry['hash_string']
    raise BagError(f'message type {msgtype}: no type hash in {find_interface_file(msgtype, ".json")}')


def type_info(msgtype: str) -> tuple[str, str]:
    """(full definition, RIHS01 hash) of 'pkg/msg/Type', cached."""
    if msgtype not in _DEF_CACHE:
        _DEF_CACHE[msgtype] = (message_definition(msgtype), type_hash(msgtype))
    return _DEF_CACHE[msgtype]


# ---------------------------------------------------------------------------------------------------------
# QoS: rosbag2 v9 serialization and rosbag2's request adaptation
# ---------------------------------------------------------------------------------------------------------

def qos_yaml(profiles: Iterable[Qos]) -> str:
    """offered_qos_profiles as rosbag2 v9 stores it in MCAP channel metadata (YAML text)."""
    return yaml.safe_dump(dump_qos_v9(list(profiles)), default_flow_style=False, sort_keys=False).strip()


def qos_from_yaml(text: str | list | None) -> list[Qos]:
    """Parse offered_qos_profiles (YAML text or list, v8 or v9 style); [] when absent or empty."""
    if not text:
        return []
    data = yaml.safe_load(text) if isinstance(text, str) else text
    if not data:
        return []
    return parse_qos(data)


def adapt_qos(offered: list[Qos], depth: int = 100) -> Qos:
    """QoS request for recording a topic, as rosbag2 adapts it: reliable / transient_local only if *every*
    publisher offers it (so a best-effort publisher is still heard and latched topics are caught)."""
    rel = QosReliability.RELIABLE
    dur = QosDurability.VOLATILE
    if offered:
        rel = (QosReliability.RELIABLE if all(q.reliability == QosReliability.RELIABLE for q in offered)
               else QosReliability.BEST_EFFORT)
        dur = (QosDurability.TRANSIENT_LOCAL
               if all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offered)
               else QosDurability.VOLATILE)
        if dur == QosDurability.TRANSIENT_LOCAL:
            depth = max(depth, max(q.depth for q in offered))
    return Qos(QosHistory.KEEP_LAST, depth, rel, dur, INFINITE, INFINITE, QosLiveliness.AUTOMATIC,
               INFINITE, False)


def playback_qos(offered: list[Qos], depth: int = 100) -> Qos:
    """QoS a replaying publisher should offer: the recorded one (first profile; reliable/transient_local when
    every recorded publisher offered it), DEFAULT_QOS when the bag recorded none."""
    if not offered:
        return DEFAULT_QOS._replace(depth=depth)
    q = adapt_qos(offered, depth)
    return q._replace(depth=max(depth, offered[0].depth))


# ---------------------------------------------------------------------------------------------------------
# Writer
# ---------------------------------------------------------------------------------------------------------

@dataclass
class Topic:
    """A recorded topic (one MCAP channel per file)."""

    name: str
    msgtype: str
    msgdef: str
    type_hash: str
    qos: list[Qos]
    count: int = 0
    channel_id: int = 0          # channel id in the current file
    schema_id: int = 0


@dataclass
class _FileInfo:
    path: str
    start: int = 2**63 - 1
    end: int = 0
    count: int = 0


@dataclass
class BagWriterOptions:
    """Storage options (rosbag2 names in brackets)."""

    chunk_size: int = 1024 * 1024            # bytes of uncompressed chunk before it is written
    compression: str = 'zstd'                # zstd | lz4 | none (MCAP chunk compression)
    flush_period: float = 0.5                # s: a chunk is closed and written at least this often
    max_bag_size: int = 0                    # bytes per file, 0 = no split [max_bagfile_size]
    max_bag_duration: float = 0.0            # s per file, 0 = no split [max_bagfile_duration]
    fsync: bool = False                      # fsync after every flush (survives power loss, slower)
    custom_data: dict[str, str] = field(default_factory=dict)


def _compression(name: str) -> CompressionType:
    try:
        return {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE, '': CompressionType.NONE}[name]
    except KeyError:
        raise BagError(f'compression {name!r}: expected one of zstd, lz4, none') from None


class BagWriter:
    """Thread-safe writer of a rosbag2 MCAP bag directory (splits by size and duration, time-bounded flush)."""

    def __init__(self, path: str | os.PathLike, options: Optional[BagWriterOptions] = None):
        self.path = Path(path)
        self.options = options or BagWriterOptions()
        self._ctype = _compression(self.options.compression)
        try:
            if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
                raise BagError(f'bag directory {self.path} exists and is not empty (or not a directory); not overwriting')
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BagError(f'bag directory {self.path}: cannot create it ({exc.strerror or exc})') from None
        self.topics: dict[str, Topic] = {}
        self.files: list[_FileInfo] = []
        self._lock = threading.RLock()
        self._writer: Optional[McapWriter] = None
        self._stream: Optional[io.BufferedWriter] = None
        self._schemas: dict[str, int] = {}
        self._last_flush = time.monotonic()
        self._dirty = False
        self._closed = False
        self._open_file()

    # -- file handling ------------------------------------------------------------------------------------
    def _open_file(self) -> None:
        name = f'{self.path.name}_{len(self.files)}.mcap'
        self._stream = open(self.path / name, 'xb')
        # no attachment index: mcap-python would write a SummaryOffset to an empty group (doctor: error)
        self._writer = McapWriter(self._stream, chunk_size=self.options.chunk_size, compression=self._ctype,
                                  index_types=IndexType.CHUNK | IndexType.MESSAGE | IndexType.METADATA)
        self._writer.start(profile='ros2', library='hexaglide_hil recorder (mcap-python)')
        self.files.append(_FileInfo(path=name))
        self._schemas = {}
        for topic in self.topics.values():
            self._register(topic)
        if self.options.custom_data:
            self._writer.add_metadata(CUSTOM_DATA_RECORD, dict(self.options.custom_data))
        self._flush_locked()

    def _register(self, topic: Topic) -> None:
        assert self._writer is not None
        if topic.msgtype not in self._schemas:
            self._schemas[topic.msgtype] = self._writer.register_schema(
                name=topic.msgtype, encoding='ros2msg', data=topic.msgdef.encode())
        topic.schema_id = self._schemas[topic.msgtype]
        topic.channel_id = self._writer.register_channel(
            topic=topic.name, message_encoding='cdr', schema_id=topic.schema_id,
            metadata={'offered_qos_profiles': qos_yaml(topic.qos), 'topic_type_hash': topic.type_hash})

    def _finish_file(self) -> None:
        assert self._writer is not None and self._stream is not None
        self._writer.add_metadata('rosbag2', {'serialized_metadata': yaml.safe_dump(
            self.metadata()['rosbag2_bagfile_information'], sort_keys=False), 'ROS_DISTRO': ROS_DISTRO})
        self._writer.finish()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._stream.close()
        self._writer = None
        self._stream = None

    def _maybe_split(self, log_time: int) -> None:
        cur = self.files[-1]
        if cur.count == 0:
            return
        o = self.options
        too_big = o.max_bag_size > 0 and self._stream is not None and self._stream.tell() >= o.max_bag_size
        too_long = o.max_bag_duration > 0 and (log_time - cur.start) >= o.max_bag_duration * 1e9
        if too_big or too_long:
            self._finish_file()
            self.write_metadata_yaml()
            self._open_file()

    def _flush_locked(self) -> None:
        assert self._writer is not None and self._stream is not None
        self._writer.flush()
        if self.options.fsync:
            os.fsync(self._stream.fileno())
        self._last_flush = time.monotonic()
        self._dirty = False

    # -- public API -----------------------------------------------------------------------------------------
    def add_topic(self, name: str, msgtype: str, qos: Iterable[Qos] = (), type_hash_: str = '',
                  msgdef: str = '') -> Topic:
        """Register a topic (idempotent for the same name and type). Definition and hash default to the
        installed interface files."""
        with self._lock:
            if name in self.topics:
                t = self.topics[name]
                if t.msgtype != msgtype:
                    raise BagError(f'topic {name}: already recorded as {t.msgtype}, not {msgtype}')
                return t
            if not msgdef or not type_hash_:
                d, h = type_info(msgtype)
                msgdef, type_hash_ = msgdef or d, type_hash_ or h
            topic = Topic(name, msgtype, msgdef, type_hash_, list(qos))
            self.topics[name] = topic
            self._register(topic)
            self._dirty = True
            return topic

    def write(self, topic: Topic, data: bytes, log_time: int, publish_time: Optional[int] = None) -> None:
        """Write one CDR-serialized message; log_time = receive time [ns], publish_time = source time [ns]."""
        with self._lock:
            if self._closed:
                raise BagError(f'bag {self.path} is closed')
            self._maybe_split(log_time)
            assert self._writer is not None
            self._writer.add_message(channel_id=topic.channel_id, log_time=log_time, data=data,
                                     publish_time=log_time if publish_time is None else publish_time,
                                     sequence=topic.count & 0xFFFFFFFF)
            topic.count += 1
            f = self.files[-1]
            f.count += 1
            f.start = min(f.start, log_time)
            f.end = max(f.end, log_time)
            self._dirty = True
            if time.monotonic() - self._last_flush >= self.options.flush_period:
                self._flush_locked()

    def update_custom_data(self, values: dict[str, str]) -> None:
        """Merge string key/values into custom_data (metadata.yaml, rosbag2 record) and write the current set as
        a campaign Metadata record into the open file now."""
        with self._lock:
            if self._closed:
                raise BagError(f'bag {self.path} is closed')
            self.options.custom_data.update({str(k): str(v) for k, v in values.items()})
            assert self._writer is not None
            self._writer.add_metadata(CUSTOM_DATA_RECORD, dict(self.options.custom_data))
            self._dirty = True

    def flush(self, if_older_than: float = 0.0) -> bool:
        """Write the open chunk to the file if it is older than `if_older_than` seconds; True if flushed."""
        with self._lock:
            if self._closed or not self._dirty:
                return False
            if time.monotonic() - self._last_flush < if_older_than:
                return False
            self._flush_locked()
            return True

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    def metadata(self) -> dict[str, Any]:
        """metadata.yaml content (rosbag2 Jazzy, version 9)."""
        files = [f for f in self.files if f.count or f is self.files[0] or not self._closed]
        return build_metadata(
            [(f.path, f.start, f.end, f.count) for f in files],
            [(t.name, t.msgtype, t.qos, t.type_hash, t.count) for t in self.topics.values()],
            self.options.custom_data)

    def write_metadata_yaml(self) -> None:
        write_metadata_yaml(self.path, self.metadata())

    def close(self) -> None:
        """Finish the current file (summary, statistics, rosbag2 record) and write metadata.yaml."""
        with self._lock:
            if self._closed:
                return
            self._finish_file()
            self._closed = True
            self.write_metadata_yaml()

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def build_metadata(files: list[tuple[str, int, int, int]],
                   topics: list[tuple[str, str, list[Qos], str, int]],
                   custom_data: Optional[dict[str, str]] = None) -> dict[str, Any]:
    """rosbag2_bagfile_information v9 from per-file (path, start_ns, end_ns, count) and per-topic
    (name, type, qos, type hash, count)."""
    counted = [f for f in files if f[3] > 0]
    start = min((f[1] for f in counted), default=0)
    end = max((f[2] for f in counted), default=0)
    return {'rosbag2_bagfile_information': {
        'version': METADATA_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': max(0, end - start)},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(f[3] for f in files),
        'topics_with_message_count': [
            {'topic_metadata': {'name': name, 'type': mtype, 'serialization_format': 'cdr',
                                'offered_qos_profiles': dump_qos_v9(qos), 'type_description_hash': h},
             'message_count': n}
            for name, mtype, qos, h, n in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f[0] for f in files],
        'files': [{'path': p, 'starting_time': {'nanoseconds_since_epoch': s if n else 0},
                   'duration': {'nanoseconds': max(0, e - s) if n else 0}, 'message_count': n}
                  for p, s, e, n in files],
        'custom_data': dict(custom_data) if custom_data else None,
        'ros_distro': ROS_DISTRO,
    }}


def write_metadata_yaml(bag: str | os.PathLike, metadata: dict[str, Any]) -> Path:
    """Atomically write <bag>/metadata.yaml."""
    path = Path(bag) / 'metadata.yaml'
    tmp = path.with_suffix('.yaml.tmp')
    tmp.write_text(yaml.safe_dump(metadata, sort_keys=False, default_flow_style=False), encoding='utf-8')
    tmp.replace(path)
    return path
