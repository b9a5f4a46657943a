"""Read a bag back with independent readers and compare it with what was published (tests, benchmark).

- :func:`read_anyreader`: rosbags' AnyReader (metadata.yaml + MCAP storage plugin of rosbags).
- :func:`read_mcap`: the `mcap` library's reader over every .mcap file of the bag (no metadata.yaml).
- :func:`canonical_sha1`: SHA-1 of the repr of the rclpy-deserialized message. Raw bytes are not comparable: the
  middleware pads CDR payloads to 4 bytes, and Fast CDR leaves alignment padding bytes uninitialized.
- :func:`doctor`: runs ``pymcap-cli doctor`` (independent MCAP validator from PyPI) on every file.
"""
from __future__ import annotations

import hashlib
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any, Iterator, NamedTuple


class BagMessage(NamedTuple):
    topic: str
    msgtype: str
    log_time: int
    publish_time: int
    data: bytes


def mcap_files(bag: str | Path) -> list[Path]:
    bag = Path(bag)
    if bag.is_file():
        return [bag]

    def key(p: Path) -> tuple[int, str]:
        m = re.search(r'_(\d+)\.mcap$', p.name)
        return (int(m.group(1)) if m else 0, p.name)
    return sorted(bag.glob('*.mcap'), key=key)


def read_anyreader(bag: str | Path) -> list[BagMessage]:
    from rosbags.highlevel import AnyReader
    out = []
    with AnyReader([Path(bag)]) as reader:
        for conn, t, raw in reader.messages():
            out.append(BagMessage(conn.topic, conn.msgtype, t, t, bytes(raw)))
    return out


def read_mcap(bag: str | Path) -> Iterator[BagMessage]:
    """Messages of every file in file order and, inside a file, in log-time order."""
    from mcap.reader import make_reader
    for path in mcap_files(bag):
        with open(path, 'rb') as f:
            reader = make_reader(f)
            for schema, channel, msg in reader.iter_messages(log_time_order=True):
                yield BagMessage(channel.topic, schema.name if schema else '', msg.log_time, msg.publish_time,
                                 bytes(msg.data))


_CLASSES: dict[str, Any] = {}


def canonical_sha1(data: bytes, msgtype: str) -> str:
    """SHA-1 of repr() of the message deserialized by rclpy (every field, floats exact)."""
    from rclpy.serialization import deserialize_message
    from .recorder import import_message
    if msgtype not in _CLASSES:
        _CLASSES[msgtype] = import_message(msgtype)
    return hashlib.sha1(repr(deserialize_message(bytes(data), _CLASSES[msgtype])).encode()).hexdigest()


def doctor(bag: str | Path) -> tuple[bool, str]:
    """(all files pass, combined output) of `pymcap-cli doctor`."""
    exe = shutil.which('pymcap-cli') or str(Path(sys.executable).with_name('pymcap-cli'))
    ok, texts = True, []
    for path in mcap_files(bag):
        res = subprocess.run([exe, 'doctor', str(path)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             text=True, timeout=300)
        ok = ok and res.returncode == 0
        texts.append(f'{path.name}: rc {res.returncode}\n{res.stdout}')
    return ok, '\n'.join(texts)


def per_topic(messages: Any) -> dict[str, list[BagMessage]]:
    out: dict[str, list[BagMessage]] = {}
    for m in messages:
        out.setdefault(m.topic, []).append(m)
    return out
