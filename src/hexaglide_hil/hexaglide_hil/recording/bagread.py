"""Opening recorded bags for `replay` and `report` (rosbags' AnyReader; no ROS needed): a bag directory, its
``metadata.yaml`` or a single ``.mcap``, with one-line errors that say what to do (e.g. run ``reindex``)."""
from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Iterable

from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection, ConnectionExtRosbag2

from .bagio import BagError


def bag_path(path: str | Path) -> Path:
    """The bag a user meant: a directory, or the directory of a given metadata.yaml, or an .mcap/.db3 file."""
    path = Path(path)
    if path.name == 'metadata.yaml' and path.is_file():
        return path.parent
    if not path.exists():
        raise BagError(f'{path}: no such bag (expected a bag directory, its metadata.yaml or an .mcap file)')
    if path.is_dir():
        if not (path / 'metadata.yaml').is_file():
            if any(path.glob('*.mcap')):
                raise BagError(f'{path}: no metadata.yaml (recorder killed?): run `reindex {path}` first')
            raise BagError(f'{path}: not a bag directory (no metadata.yaml, no .mcap files)')
        return path
    if path.suffix not in ('.mcap', '.db3'):
        raise BagError(f'{path}: not a bag (expected a bag directory, its metadata.yaml or an .mcap file)')
    return path


def open_bag(path: str | Path) -> AnyReader:
    """AnyReader over a bag directory, its metadata.yaml or a single .mcap file, opened."""
    path = bag_path(path)
    reader = AnyReader([path])
    try:
        reader.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises several reader error types
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise BagError(f'{path}: cannot open bag ({text}); if the recorder died, run `reindex {path}`') from None
    return reader


def select_connections(reader: AnyReader, include: Iterable[str] = (), exclude: Iterable[str] = (),
                       topics: Iterable[str] = (), exclude_topics: Iterable[str] = ()) -> list[Connection]:
    """Connections whose topic is in `topics` or matches an `include` regex (all when both are empty), minus
    the `exclude` regexes and `exclude_topics` (rosbag2's --topics / --regex / --exclude-regex / --exclude-topics)."""
    try:
        inc = [re.compile(p) for p in include if p]
        exc = [re.compile(p) for p in exclude if p]
    except re.error as err:
        raise ValueError(f'topic regex {err.pattern!r}: {err}') from None
    names, skip = set(topics), set(exclude_topics)

    def wanted(topic: str) -> bool:
        chosen = (not inc and not names) or topic in names or any(p.search(topic) for p in inc)
        return chosen and topic not in skip and not any(p.search(topic) for p in exc)
    return [c for c in reader.connections if wanted(c.topic)]


def recorded_qos(connections: Iterable[Connection]) -> list[Any]:
    """The offered QoS profiles recorded for these connections (rosbag2 bags), [] for bags without."""
    out: list[Any] = []
    for c in connections:
        if isinstance(c.ext, ConnectionExtRosbag2):
            out.extend(c.ext.offered_qos_profiles)
    return out
