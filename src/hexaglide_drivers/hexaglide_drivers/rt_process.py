"""A real-time child process beside its ROS adapter: start, attach, watch each other, stop.

The adapter (an rclpy node) creates the shared region (:mod:`hexaglide_drivers.shm`) and starts the child with
the same interpreter (``python -m <module> --shm <path> ...``). The child attaches, ticks its ``child_beat`` and
from then on never waits on the adapter. Each side watches the other's beat; the child also notices when its
parent process is gone (its parent pid changes). Log records of the child go through a ring to the adapter, which
logs them to ``/rosout``.
"""
from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Sequence

from .blas_threads import with_single_threaded_blas
from .shm import LEVELS, Layout, SharedRegion, ShmError, pop_texts, push_text

PR_SET_PDEATHSIG = 1
EXIT_PEER_LOST = 4          # the child's exit code when its adapter stopped beating

def _die_with_parent() -> None:  # pragma: no cover - runs in the forked child before exec
    try:
        import ctypes
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):
        pass


class RtChild:
    """Adapter side: the child process and the region shared with it."""

    def __init__(self, module: str, args: Sequence[str], layout: Layout, name: str,
                 die_with_parent: bool = False, log_path: Path | None = None, env: dict | None = None):
        self.name = name
        self.region = SharedRegion.create(layout, prefix=f"hexaglide_{name}")
        cmd = [sys.executable, "-m", module, "--shm", str(self.region.path), *args]
        out = open(log_path, "ab") if log_path is not None else None
        try:
            self.popen = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=out, stderr=out,
                                          preexec_fn=_die_with_parent if die_with_parent else None,
                                          env=with_single_threaded_blas(env))
        except OSError:
            self.region.unlink()
            raise
        finally:
            if out is not None:
                out.close()
        self.pid = self.popen.pid
        self.attached = False

    def wait_attached(self, timeout: float) -> bool:
        """True once the child ticked its beat (the region's file name is then removed)."""
        beat = self.region["child_beat"]
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            if beat.count > 0:
                self.attached = True
                self.region.unlink()
                return True
            if self.popen.poll() is not None:
                break
            time.sleep(0.01)
        self.region.unlink()
        return False

    def alive(self) -> bool:
        return self.popen.poll() is None

    @property
    def returncode(self) -> int | None:
        return self.popen.poll()

    def forward_logs(self, logger) -> None:
        """Log every line the child queued through ``logger`` (an rclpy or logging logger)."""
        for level, text in pop_texts(self.region["log"]):
            line = f"[{self.name}] {text}"
            # one call site per severity: rclpy's logger ties a call site to one severity
            if level >= 40:
                logger.error(line)
            elif level >= 30:
                logger.warning(line)
            elif level >= 20:
                logger.info(line)
            else:
                logger.debug(line)

    def stop(self, timeout: float = 5.0) -> int | None:
        """SIGTERM, then SIGKILL after ``timeout``; returns the exit code."""
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGTERM)
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait(3.0)
        self.region.unlink()
        return self.popen.returncode


class RingLogHandler(logging.Handler):
    """Child side: log records into the shared ``log`` ring (dropped, never blocking, when it is full)."""

    def __init__(self, ring, level: int = logging.INFO):
        super().__init__(level)
        self.ring = ring

    def emit(self, record: logging.LogRecord) -> None:
        try:
            push_text(self.ring, record.levelno, f"{record.name}: {record.getMessage()}")
        except Exception:  # noqa: BLE001 - logging must never raise into the cycle
            pass


class ParentWatch:
    """Child side: is the adapter still there? (parent pid unchanged and its beat younger than ``timeout``)."""

    def __init__(self, beat, timeout: float):
        self.beat = beat
        self.timeout = timeout
        self.ppid = os.getppid()

    def lost(self) -> str:
        """'' while the adapter lives, else why it is considered gone."""
        if os.getppid() != self.ppid:
            return "adapter process exited"
        age = self.beat.age()
        if self.beat.count > 0 and age > self.timeout:
            return f"adapter silent for {age:.2f} s (> {self.timeout:.2f} s)"
        return ""


def attach_child(path: str, layout: Layout, log_level: int = logging.INFO) -> SharedRegion:
    """Child side: map the region, send log records through it, tick the child beat once (attached)."""
    try:
        region = SharedRegion.attach(path, layout)
    except ShmError as e:
        print(f"{Path(sys.argv[0]).name}: {e}", file=sys.stderr)
        raise SystemExit(2)
    root = logging.getLogger()
    root.addHandler(RingLogHandler(region["log"], log_level))
    root.setLevel(log_level)
    logging.getLogger("canopen").setLevel(logging.WARNING)    # its INFO lines describe every SDO transfer
    region["child_beat"].tick()
    return region


__all__ = ["RtChild", "RingLogHandler", "ParentWatch", "attach_child", "EXIT_PEER_LOST", "LEVELS"]
