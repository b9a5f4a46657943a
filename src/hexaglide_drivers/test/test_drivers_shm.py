"""Shared-memory channels (hexaglide_drivers.shm) and the real-time child process helpers (rt_process)."""
from __future__ import annotations

import multiprocessing as mp
import os

import numpy as np
import pytest

from hexaglide_drivers.blas_threads import with_single_threaded_blas
from hexaglide_drivers.rt_process import ParentWatch, RtChild
from hexaglide_drivers.shm import Layout, SharedRegion, ShmError, pop_texts, push_text
from hexaglide_drivers.transport import TransportError, check_multicast_group, only_loopback, open_bus



def _layout() -> Layout:
    return Layout().beat("child_beat").beat("parent_beat").slot("slot", 64).ring("ring", 8, 3).ring("log", 4, 64, "u1")


def test_slot_ring_and_beat_in_one_process(tmp_path):
    region = SharedRegion.create(_layout(), directory=tmp_path)
    try:
        slot, ring = region["slot"], region["ring"]
        out = np.zeros(64)
        assert slot.read(out) == (0, 0)                       # never written
        slot.write(np.arange(5.0))
        n, seq = slot.read(out)
        assert n == 5 and seq == 2 and np.array_equal(out[:5], np.arange(5.0))
        with pytest.raises(ShmError):
            slot.write(np.zeros(65))
        for k in range(10):                                   # 8 rows fit; the last two are dropped and counted
            ring.push(np.array([k, k, k], dtype=float))
        assert len(ring) == 8 and ring.dropped == 2
        rows = ring.pop(3)
        assert rows[:, 0].tolist() == [0, 1, 2] and len(ring) == 5
        assert ring.push(np.array([10.0]))                    # short rows are zero-padded
        assert ring.pop()[:, 0].tolist() == [3, 4, 5, 6, 7, 10]
        assert region["child_beat"].age() == float("inf")
        region["child_beat"].tick()
        assert region["child_beat"].count == 1 and region["child_beat"].age() < 60.0
        assert push_text(region["log"], 30, "é" * 40)         # truncated to the row, never an error
        [(level, text)] = list(pop_texts(region["log"]))
        assert level == 30 and text == "é" * 30              # cut at a character boundary: 60 of 61 bytes
    finally:
        region.unlink()
        region.close()


def _writer(path: str, n: int) -> None:
    region = SharedRegion.attach(path, _layout())
    slot = region["slot"]
    for k in range(n):
        slot.write(np.full(64, float(k)))                     # every value of one write is the same number


def test_seqlock_reader_never_sees_a_torn_value(tmp_path):
    """A writer process rewrites the slot as fast as it can; every consistent read holds one write, whole."""
    region = SharedRegion.create(_layout(), directory=tmp_path)
    try:
        proc = mp.get_context("spawn").Process(target=_writer, args=(str(region.path), 20000))
        proc.start()
        out = np.zeros(64)
        reads = 0
        while proc.is_alive() or reads == 0:
            n, _ = region["slot"].read(out)
            if n == 64:
                assert np.all(out == out[0]), "torn read"
                reads += 1
        proc.join(30)
        assert proc.exitcode == 0 and reads > 0
    finally:
        region.unlink()
        region.close()


def test_attach_refuses_another_layout(tmp_path):
    region = SharedRegion.create(_layout(), directory=tmp_path)
    try:
        with pytest.raises(ShmError, match="another layout"):
            SharedRegion.attach(region.path, Layout().slot("slot", 64))
        with pytest.raises(ShmError, match="No such file"):
            SharedRegion.attach(tmp_path / "missing", _layout())
    finally:
        region.unlink()
        region.close()


def test_child_process_attaches_forwards_its_log_and_leaves_nothing_in_dev_shm(monkeypatch):
    """The mock drives' firmware process with a config that does not exist: it starts with single-threaded BLAS,
    attaches, says why on its log ring, and exits with the configuration error code."""
    import subprocess

    from hexaglide_drivers.mock_core import mock_layout
    spawned = []
    real_popen = subprocess.Popen

    def recording_popen(*args, **kwargs):
        spawned.append(kwargs.get("env"))
        return real_popen(*args, **kwargs)
    # (the environment handed to the real Popen: /proc/PID/environ reads empty once the short-lived child exited)
    monkeypatch.setattr(subprocess, "Popen", recording_popen)
    child = RtChild("hexaglide_drivers.mock_core", ["--config", "/nonexistent/drives.yaml"], mock_layout(), "mock")
    try:
        assert len(spawned) == 1 and spawned[0] is not None
        assert spawned[0].get("OPENBLAS_NUM_THREADS") == os.environ.get("OPENBLAS_NUM_THREADS", "1")
        assert child.wait_attached(30.0)
        assert not child.region.path.exists()                 # the name is gone once the child has attached
        assert child.popen.wait(30) == 2
        lines = []

        class Log:
            def info(self, text):
                lines.append(text)
            warning = error = debug = info
        child.forward_logs(Log())
        assert any("configuration error" in t and "drives.yaml" in t for t in lines), lines
    finally:
        child.stop()


def test_child_env_keeps_what_is_set_and_adds_single_threaded_blas():
    env = with_single_threaded_blas({"PATH": "/bin", "OMP_NUM_THREADS": "2"})
    assert env == {"PATH": "/bin", "OMP_NUM_THREADS": "2", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def test_parent_watch_sees_a_silent_parent(tmp_path):
    region = SharedRegion.create(_layout(), directory=tmp_path)
    try:
        watch = ParentWatch(region["parent_beat"], timeout=0.05)
        assert watch.lost() == ""                             # never beat yet: not lost (start-up)
        region["parent_beat"].tick(1)                         # a beat long ago
        assert "silent" in watch.lost()
        region["parent_beat"].tick()
        assert watch.lost() == ""
    finally:
        region.unlink()
        region.close()


def test_udp_multicast_only_inside_a_loopback_only_namespace(monkeypatch):
    from hexaglide_drivers.config import load_drive_config
    with pytest.raises(TransportError, match="239.0.0.0/8"):
        check_multicast_group("224.0.0.1")
    with pytest.raises(TransportError, match="multicast group"):
        check_multicast_group("not-an-address")
    cfg = load_drive_config(overrides={"bus": {"interface": "udp_multicast", "channel": "239.74.163.2"}})
    import hexaglide_drivers.transport as tr
    monkeypatch.setattr(tr, "only_loopback", lambda: False)
    monkeypatch.setattr(tr, "routed_to_loopback", lambda group: False)
    with pytest.raises(TransportError, match="could leave the machine"):
        open_bus(cfg.bus)
    monkeypatch.undo()
    if only_loopback():                                       # the test run's private namespace (conftest.py)
        bus = open_bus(cfg.bus)
        bus.shutdown()
