"""`reindex`: recover a bag whose recorder died (SIGKILL, power loss) so every tool opens it again.

For each MCAP file of the bag without a valid footer/summary, every complete record is streamed out of
the file (the torn tail, at most the last unflushed chunk, is dropped) and the file is rewritten with a
full summary (schemas, channels, statistics, chunk and message indexes) and the rosbag2 metadata record.
Then ``metadata.yaml`` (version 9) is rebuilt from the summaries of all files.

    reindex bags/<session> [--force] [--keep-original]
"""
from __future__ import annotations

import argparse
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, IndexType, Writer as McapWriter

from .bagio import (BagError, CUSTOM_DATA_RECORD, ROS_DISTRO, build_metadata, qos_from_yaml,
                    write_metadata_yaml)


@dataclass
class FileReport:
    """Outcome for one MCAP file."""

    path: str
    rebuilt: bool = False
    messages: int = 0
    dropped_tail_bytes: int = 0
    error: str = ''
    start: int = 0
    end: int = 0
    topics: dict[str, dict[str, Any]] = field(default_factory=dict)   # name -> {type, qos, hash, count}
    custom_data: dict[str, str] = field(default_factory=dict)          # last campaign record of the file


def has_valid_summary(path: Path) -> bool:
    """True if the file ends with MCAP magic and a footer whose summary has statistics."""
    try:
        with open(path, 'rb') as f:
            summary = make_reader(f).get_summary()
        return summary is not None and summary.statistics is not None
    except (McapError, OSError, ValueError, EOFError, IndexError, KeyError, AssertionError) as _:
        return False
    except Exception:  # noqa: BLE001 - any parse failure of a torn file means "not valid"
        return False


def _summary_report(path: Path) -> FileReport:
    rep = FileReport(path=path.name)
    with open(path, 'rb') as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    st = summary.statistics
    rep.messages = st.message_count
    rep.start, rep.end = st.message_start_time, st.message_end_time
    for cid, ch in summary.channels.items():
        schema = summary.schemas.get(ch.schema_id)
        _add_topic(rep, ch, schema.name if schema else '', st.channel_message_counts.get(cid, 0))
    with open(path, 'rb') as f:
        for md in make_reader(f).iter_metadata():
            if md.name == CUSTOM_DATA_RECORD:
                rep.custom_data = dict(md.metadata)
    return rep


def _add_topic(rep: FileReport, ch: Channel, msgtype: str, count: int) -> None:
    t = rep.topics.setdefault(ch.topic, {'type': msgtype, 'qos': qos_from_yaml(
        ch.metadata.get('offered_qos_profiles', '')), 'hash': ch.metadata.get('topic_type_hash', ''),
        'count': 0})
    t['count'] += count


def rebuild_file(src: Path, dst: Path, compression: CompressionType = CompressionType.ZSTD) -> FileReport:
    """Stream every complete record of `src` (possibly torn) into a new, fully indexed MCAP `dst`."""
    rep = FileReport(path=src.name, rebuilt=True)
    size = src.stat().st_size
    schema_map: dict[int, int] = {}
    channel_map: dict[int, int] = {}
    channels: dict[int, Channel] = {}
    schemas: dict[int, Schema] = {}
    counts: dict[int, int] = {}
    profile, others = 'ros2', []
    start, end = 2**63 - 1, 0
    with open(src, 'rb') as fin, open(dst, 'wb') as fout:
        writer = McapWriter(fout, compression=compression,
                            index_types=IndexType.CHUNK | IndexType.MESSAGE | IndexType.METADATA)
        started = False
        good_offset = 0
        reader = StreamReader(fin, skip_magic=False, emit_chunks=False)
        try:
            for rec in reader.records:
                if isinstance(rec, Header):
                    profile = rec.profile or 'ros2'
                    writer.start(profile=profile, library=(rec.library or '') + ' +reindex')
                    started = True
                    continue
                if not started:
                    writer.start(profile='ros2', library='hexaglide_hil reindex')
                    started = True
                if isinstance(rec, Schema):
                    if rec.id not in schema_map:
                        schemas[rec.id] = rec
                        schema_map[rec.id] = writer.register_schema(rec.name, rec.encoding, rec.data)
                elif isinstance(rec, Channel):
                    if rec.id not in channel_map:
                        channels[rec.id] = rec
                        channel_map[rec.id] = writer.register_channel(
                            rec.topic, rec.message_encoding, schema_map.get(rec.schema_id, 0),
                            dict(rec.metadata))
                elif isinstance(rec, Message):
                    if rec.channel_id not in channel_map:
                        continue       # message of a channel whose record was lost: cannot be decoded
                    writer.add_message(channel_map[rec.channel_id], rec.log_time, rec.data, rec.publish_time,
                                       rec.sequence)
                    counts[rec.channel_id] = counts.get(rec.channel_id, 0) + 1
                    start, end = min(start, rec.log_time), max(end, rec.log_time)
                    rep.messages += 1
                elif isinstance(rec, Metadata) and rec.name != 'rosbag2':
                    others.append(rec)
                    if rec.name == CUSTOM_DATA_RECORD:
                        rep.custom_data = dict(rec.metadata)
                good_offset = fin.tell()
        except Exception as exc:  # noqa: BLE001 - torn tail: EndOfFile, struct.error, zstd errors ...
            rep.error = f'{type(exc).__name__}: {exc}'.strip()
        if not started:
            raise BagError(f'{src}: not an MCAP file (no header could be read)')
        rep.dropped_tail_bytes = max(0, size - good_offset) if rep.error else 0
        rep.start, rep.end = (start, end) if rep.messages else (0, 0)
        for cid, ch in channels.items():
            schema = schemas.get(ch.schema_id)
            _add_topic(rep, ch, schema.name if schema else '', counts.get(cid, 0))
        for md in others:
            writer.add_metadata(md.name, dict(md.metadata))
        if profile == 'ros2':
            info = build_metadata([(dst.name, rep.start, rep.end, rep.messages)],
                                  [(n, t['type'], t['qos'], t['hash'], t['count']) for n, t in rep.topics.items()],
                                  rep.custom_data or None)
            writer.add_metadata('rosbag2', {'serialized_metadata': yaml.safe_dump(
                info['rosbag2_bagfile_information'], sort_keys=False), 'ROS_DISTRO': ROS_DISTRO})
        writer.finish()
        fout.flush()
        os.fsync(fout.fileno())
    return rep


def _split_index(p: Path) -> tuple[int, str]:
    m = re.search(r'_(\d+)\.mcap$', p.name)
    return (int(m.group(1)) if m else 0, p.name)


def reindex(bag: str | os.PathLike, force: bool = False, keep_original: bool = False) -> list[FileReport]:
    """Repair every MCAP file of bag directory `bag` (or one .mcap file) and rewrite metadata.yaml."""
    bag = Path(bag)
    if bag.name == 'metadata.yaml' and bag.parent.is_dir():
        bag = bag.parent
    if bag.is_file():
        if bag.suffix != '.mcap':
            raise BagError(f'{bag}: not an MCAP file or bag directory')
        files, bag_dir = [bag], None
    elif bag.is_dir():
        files, bag_dir = sorted(bag.glob('*.mcap'), key=_split_index), bag
    else:
        raise BagError(f'{bag}: no such bag directory or MCAP file')
    if not files:
        raise BagError(f'{bag}: no .mcap files to reindex')
    reports: list[FileReport] = []
    for path in files:
        if not force and has_valid_summary(path):
            reports.append(_summary_report(path))
            continue
        tmp = path.with_name(path.name + '.reindex.tmp')
        rep = rebuild_file(path, tmp)
        rep.path = path.name
        if keep_original:
            path.replace(path.with_name(path.name + '.orig'))
        tmp.replace(path)
        reports.append(rep)
    if bag_dir is not None:
        topics: dict[str, dict[str, Any]] = {}
        for rep in reports:
            for name, t in rep.topics.items():
                cur = topics.setdefault(name, {'type': t['type'], 'qos': t['qos'], 'hash': t['hash'], 'count': 0})
                cur['count'] += t['count']
        custom = None
        old = bag_dir / 'metadata.yaml'
        if old.is_file():
            try:
                custom = (yaml.safe_load(old.read_text()) or {}).get('rosbag2_bagfile_information', {}).get(
                    'custom_data')
            except yaml.YAMLError:
                custom = None
        if not custom:      # metadata.yaml lost with the recorder: the campaign records of the files
            for rep in reports:
                custom = {**(custom or {}), **rep.custom_data} if rep.custom_data else custom
        meta = build_metadata([(r.path, r.start, r.end, r.messages) for r in reports],
                              [(n, t['type'], t['qos'], t['hash'], t['count']) for n, t in topics.items()],
                              custom)
        write_metadata_yaml(bag_dir, meta)
    return reports


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog='reindex', description=__doc__.split('\n\n')[0])
    ap.add_argument('bag', help='bag directory (or a single .mcap file)')
    ap.add_argument('--force', action='store_true', help='rewrite files even if their summary is valid')
    ap.add_argument('--keep-original', action='store_true', help='keep torn files as <file>.mcap.orig')
    args = ap.parse_args(argv)
    try:
        reports = reindex(args.bag, force=args.force, keep_original=args.keep_original)
    except BagError as exc:
        print(f'reindex: {exc}', file=sys.stderr)
        return 1
    except OSError as exc:         # unreadable / unwritable bag directory
        print(f'reindex: {args.bag}: {exc.strerror or exc}', file=sys.stderr)
        return 1
    for r in reports:
        state = 'rebuilt' if r.rebuilt else 'ok'
        tail = f', dropped torn tail of {r.dropped_tail_bytes} B ({r.error})' if r.dropped_tail_bytes else ''
        print(f'{r.path}: {state}, {r.messages} messages, {len(r.topics)} topics{tail}')
    bag_dir = Path(args.bag).parent if Path(args.bag).name == 'metadata.yaml' else Path(args.bag)
    if bag_dir.is_dir():
        print(f'wrote {bag_dir / "metadata.yaml"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
