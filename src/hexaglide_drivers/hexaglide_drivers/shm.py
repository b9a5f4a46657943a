"""Lock-free single-writer channels in shared memory between a real-time process and its ROS adapter.

In the spirit of ros2_control's realtime_tools (RealtimeBuffer / RealtimePublisher): the real-time side writes
without ever blocking, waiting or taking a lock, and the other side picks the data up when it gets to it.

- :class:`LatestSlot` - the latest value of something (a setpoint, a status), a seqlock: the writer bumps a
  sequence counter to odd, writes, bumps it to even; a reader copies and retries (a bounded number of times) when
  the counter moved meanwhile. Readers never disturb the writer.
- :class:`Ring` - a single-producer single-consumer queue of fixed-width rows (per-cycle records, commands, log
  lines). A full ring drops the new row and counts it; the producer never waits.
- :class:`Beat` - a liveness counter with a monotonic time stamp, so each side can tell the other is alive.

A :class:`Layout` names the channels and their sizes; both processes build the same layout from the same code and
map one file in ``/dev/shm`` (:class:`SharedRegion`), which the creator unlinks as soon as the peer has attached,
so nothing is left behind when either process dies. Ordering relies on the store order of x86-64 (TSO) and on
aligned 8-byte loads and stores being atomic there; the rig PCs are x86-64.
"""
from __future__ import annotations

import hashlib
import mmap
import os
import secrets
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

MAGIC = 0x48455841474C4945        # "HEXAGLIE"
HEADER_BYTES = 64
ALIGN = 64                          # every channel starts on its own cache line
SHM_DIR = Path("/dev/shm")


class ShmError(RuntimeError):
    """The shared region is missing, of another layout, or a channel is used beyond its capacity."""


@dataclass(frozen=True)
class _Spec:
    name: str
    kind: str          # slot | ring | beat
    width: int         # slot: capacity in float64; ring: row width in elements
    rows: int          # ring capacity (rows); 1 otherwise
    dtype: str

    def nbytes(self) -> int:
        item = np.dtype(self.dtype).itemsize
        if self.kind == "slot":
            return 16 + self.width * item
        if self.kind == "ring":
            return 32 + self.rows * self.width * item
        return 16


def _align(n: int) -> int:
    return (n + ALIGN - 1) // ALIGN * ALIGN


class Layout:
    """The named channels of a shared region, in order; identical on both sides (checked by a hash)."""

    def __init__(self) -> None:
        self.specs: list[_Spec] = []

    def slot(self, name: str, capacity: int) -> "Layout":
        """A :class:`LatestSlot` of up to ``capacity`` float64 values."""
        self.specs.append(_Spec(name, "slot", int(capacity), 1, "f8"))
        return self

    def ring(self, name: str, rows: int, width: int, dtype: str = "f8") -> "Layout":
        """A :class:`Ring` of ``rows`` rows of ``width`` elements of ``dtype``."""
        self.specs.append(_Spec(name, "ring", int(width), int(rows), dtype))
        return self

    def beat(self, name: str) -> "Layout":
        """A :class:`Beat` (liveness counter + monotonic time)."""
        self.specs.append(_Spec(name, "beat", 2, 1, "i8"))
        return self

    def offsets(self) -> list[tuple[_Spec, int]]:
        out, off = [], HEADER_BYTES
        for s in self.specs:
            out.append((s, off))
            off = _align(off + s.nbytes())
        return out

    @property
    def size(self) -> int:
        offs = self.offsets()
        return _align(offs[-1][1] + offs[-1][0].nbytes()) if offs else HEADER_BYTES

    def digest(self) -> int:
        text = ";".join(f"{s.name}:{s.kind}:{s.width}:{s.rows}:{s.dtype}" for s in self.specs)
        return int.from_bytes(hashlib.sha1(text.encode()).digest()[:8], "little") & 0x7FFFFFFFFFFFFFFF


class SharedRegion:
    """One shared-memory file carved into the channels of a :class:`Layout`."""

    def __init__(self, path: Path, layout: Layout, fd: int, created: bool):
        self.path = Path(path)
        self.layout = layout
        self.created = created
        self._mm = mmap.mmap(fd, layout.size)
        os.close(fd)
        self._buf = np.frombuffer(self._mm, dtype=np.uint8)
        self.header = self._buf[:HEADER_BYTES].view(np.int64)
        self.channels: dict[str, LatestSlot | Ring | Beat] = {}
        for spec, off in layout.offsets():
            raw = self._buf[off:off + spec.nbytes()]
            cls = {"slot": LatestSlot, "ring": Ring, "beat": Beat}[spec.kind]
            self.channels[spec.name] = cls(spec, raw)

    @classmethod
    def create(cls, layout: Layout, prefix: str = "hexaglide", directory: Path = SHM_DIR) -> "SharedRegion":
        """A new zeroed region with a random name; give :attr:`path` to the peer, then :meth:`unlink` it."""
        directory = Path(directory)
        path = directory / f"{prefix}_{os.getpid()}_{secrets.token_hex(4)}"
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o600)
        try:
            os.ftruncate(fd, layout.size)
        except OSError:
            os.close(fd)
            path.unlink(missing_ok=True)
            raise
        region = cls(path, layout, fd, True)
        region.header[1] = layout.digest()
        region.header[2] = layout.size
        region.header[0] = MAGIC
        return region

    @classmethod
    def attach(cls, path: str | os.PathLike, layout: Layout) -> "SharedRegion":
        """Map an existing region created by the peer with the same layout."""
        try:
            fd = os.open(path, os.O_RDWR)
        except OSError as e:
            raise ShmError(f"shared region {path}: {e.strerror}") from e
        size = os.fstat(fd).st_size
        if size < layout.size:
            os.close(fd)
            raise ShmError(f"shared region {path}: {size} bytes, the layout needs {layout.size}")
        region = cls(Path(path), layout, fd, False)
        if int(region.header[0]) != MAGIC or int(region.header[1]) != layout.digest():
            region.close()
            raise ShmError(f"shared region {path}: another layout (a different software version on each side?)")
        return region

    def __getitem__(self, name: str):
        return self.channels[name]

    def unlink(self) -> None:
        """Remove the file name; the mappings stay valid until both sides close."""
        try:
            self.path.unlink()
        except FileNotFoundError:
            pass

    def close(self) -> None:
        self.channels.clear()
        self.header = None
        self._buf = None
        try:
            self._mm.close()
        except BufferError:      # a numpy view still alive somewhere: the mapping goes with the process
            pass


class LatestSlot:
    """Seqlock holding the latest float64 vector of up to ``capacity`` values (one writer, any readers)."""

    def __init__(self, spec: _Spec, raw: np.ndarray):
        self.capacity = spec.width
        self._hdr = raw[:16].view(np.int64)            # [sequence, length]
        self._data = raw[16:16 + 8 * spec.width].view(np.float64)

    @property
    def sequence(self) -> int:
        """Even: stable; bumped by 2 per write. 0 = never written."""
        return int(self._hdr[0])

    def write(self, values: np.ndarray) -> None:
        """Publish ``values`` (1-D, at most ``capacity``); never blocks."""
        n = values.shape[0]
        if n > self.capacity:
            raise ShmError(f"slot write of {n} values > capacity {self.capacity}")
        hdr = self._hdr
        hdr[0] += 1
        self._data[:n] = values
        hdr[1] = n
        hdr[0] += 1

    def read(self, out: np.ndarray, tries: int = 16) -> tuple[int, int]:
        """Copy the latest value into ``out``; returns (length, sequence), length -1 when no consistent copy
        was possible in ``tries`` attempts (the writer kept writing) and 0 when never written."""
        hdr = self._hdr
        for _ in range(tries):
            s1 = int(hdr[0])
            if s1 & 1:
                continue
            n = int(hdr[1])
            if n > out.shape[0] or n > self.capacity:
                return -1, s1
            out[:n] = self._data[:n]
            if int(hdr[0]) == s1:
                return n, s1
        return -1, int(hdr[0])


class Ring:
    """Single-producer single-consumer ring of fixed-width rows; a full ring drops (and counts) new rows."""

    def __init__(self, spec: _Spec, raw: np.ndarray):
        self.rows_capacity = spec.rows
        self.width = spec.width
        self._hdr = raw[:32].view(np.int64)            # [head (producer), tail (consumer), dropped, -]
        self._rows = raw[32:32 + spec.rows * spec.width * np.dtype(spec.dtype).itemsize].view(
            np.dtype(spec.dtype)).reshape(spec.rows, spec.width)

    @property
    def dropped(self) -> int:
        return int(self._hdr[2])

    def __len__(self) -> int:
        return int(self._hdr[0]) - int(self._hdr[1])

    def push(self, row: np.ndarray) -> bool:
        """Append one row (producer side); False when the ring was full and the row was dropped."""
        hdr = self._hdr
        head = int(hdr[0])
        if head - int(hdr[1]) >= self.rows_capacity:
            hdr[2] += 1
            return False
        r = self._rows[head % self.rows_capacity]
        n = row.shape[0]
        r[:n] = row
        if n < self.width:
            r[n:] = 0
        hdr[0] = head + 1
        return True

    def pop(self, max_rows: int | None = None) -> np.ndarray:
        """Remove and return (a copy of) up to ``max_rows`` of the oldest rows (consumer side)."""
        hdr = self._hdr
        tail, head = int(hdr[1]), int(hdr[0])
        n = head - tail
        if max_rows is not None:
            n = min(n, max_rows)
        if n <= 0:
            return self._rows[:0].copy()
        idx = (tail + np.arange(n)) % self.rows_capacity
        out = self._rows[idx].copy()
        hdr[1] = tail + n
        return out


class Beat:
    """A liveness counter: the owner :meth:`tick` s it; the peer reads its age."""

    def __init__(self, spec: _Spec, raw: np.ndarray):
        self._v = raw[:16].view(np.int64)              # [monotonic ns of the last tick, count]

    def tick(self, now_ns: int | None = None) -> None:
        self._v[0] = time.monotonic_ns() if now_ns is None else now_ns
        self._v[1] += 1

    @property
    def count(self) -> int:
        return int(self._v[1])

    def age(self, now_ns: int | None = None) -> float:
        """Seconds since the last tick (inf when never ticked)."""
        t = int(self._v[0])
        if t == 0:
            return float("inf")
        return ((time.monotonic_ns() if now_ns is None else now_ns) - t) * 1e-9


# ----------------------------------------------------------------------------------------------- text rows
TEXT_WIDTH = 512
LEVELS = {"DEBUG": 10, "INFO": 20, "WARNING": 30, "ERROR": 40, "CRITICAL": 50}


def push_text(ring: Ring, level: int, text: str) -> bool:
    """A log line as a uint8 row: [level, len lo, len hi, utf-8 text ...] (truncated to the row)."""
    data = text.encode("utf-8", "replace")[:ring.width - 3].decode("utf-8", "ignore").encode()   # whole characters
    row = np.frombuffer(bytes([level & 0xFF, len(data) & 0xFF, len(data) >> 8]) + data, dtype=np.uint8)
    return ring.push(row)


def pop_texts(ring: Ring, max_rows: int | None = None) -> Iterator[tuple[int, str]]:
    """(level, text) of every queued log line."""
    for row in ring.pop(max_rows):
        n = int(row[1]) | (int(row[2]) << 8)
        yield int(row[0]), bytes(row[3:3 + n]).decode("utf-8", "replace")
