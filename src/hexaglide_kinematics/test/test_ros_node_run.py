"""run_node (hexaglide_kinematics.ros_node), the one main() of every node, in a process of its own."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

pytest.importorskip("rclpy")

PROBE = textwrap.dedent("""
    import gc, sys
    from rclpy.node import Node
    from hexaglide_kinematics.ros_node import run_node

    class Probe(Node):
        def __init__(self):
            super().__init__("freeze_probe")
            self.create_timer(0.01, self.tick)

        def tick(self):
            print("frozen", gc.get_freeze_count(), flush=True)
            raise SystemExit(0)

    sys.exit(run_node(Probe, [], "freeze_probe"))
""")


@pytest.mark.timeout(120)
def test_the_spin_starts_with_the_startup_objects_frozen_out_of_the_garbage_collector():
    """A full collection over rclpy's, numpy's and numba's objects took 61-199 ms in the controller adapter
    (docs/controller.md, "Garbage collection"): by the first callback they are frozen."""
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=90)
    assert out.returncode == 0, out.stderr
    frozen = int(out.stdout.split()[-1])
    assert frozen > 10_000, out.stdout


NICE_PROBE = textwrap.dedent("""
    import os, sys
    from rclpy.node import Node
    from hexaglide_kinematics.ros_node import run_node

    def nice_of_every_thread():
        # field 19 of /proc/<pid>/task/<tid>/stat (after the parenthesised command name)
        return sorted({int(open(f"/proc/self/task/{t}/stat").read().rsplit(")", 1)[1].split()[16])
                       for t in os.listdir("/proc/self/task")})

    class Probe(Node):
        def __init__(self):
            super().__init__("nice_probe")
            self.declare_parameter("process_nice", int(sys.argv[1]))
            self.create_timer(0.01, self.tick)

        def tick(self):
            print("threads", len(os.listdir("/proc/self/task")), "nice", *nice_of_every_thread(), flush=True)
            raise SystemExit(0)

    sys.exit(run_node(Probe, [], "nice_probe"))
""")


@pytest.mark.timeout(120)
def test_a_node_that_declares_process_nice_runs_every_thread_of_its_process_at_it():
    """The setpoint path (controller adapter, sea_state, sea_model) declares ``process_nice``; run_node applies it
    to every thread, the middleware's included (Linux keeps a nice value per thread). A higher value needs no
    privilege, so the test raises it."""
    out = subprocess.run([sys.executable, "-c", NICE_PROBE, "7"], capture_output=True, text=True, timeout=90)
    assert out.returncode == 0, out.stderr
    words = out.stdout.split()
    threads, nice = int(words[words.index("threads") + 1]), words[words.index("nice") + 1:]
    assert threads > 1 and nice == ["7"], out.stdout


def test_process_nice_not_permitted_warns_once_and_changes_nothing(monkeypatch):
    import errno
    import os

    from hexaglide_kinematics import ros_node

    def refuse(*_):
        raise PermissionError(errno.EACCES, "Permission denied")
    monkeypatch.setattr(os, "setpriority", refuse)
    warned, told = [], []
    assert not ros_node.set_process_nice(-5, warned.append, told.append)
    assert len(warned) == 1 and "process_nice -5 not applied (Permission denied" in warned[0] and not told


def test_process_nice_skips_a_thread_that_ended_and_sets_the_others(monkeypatch):
    import os

    from hexaglide_kinematics import ros_node
    done = []

    def setpriority(_which, tid, nice):
        if tid == 2:
            raise ProcessLookupError(3, "No such process")
        done.append((tid, nice))
    monkeypatch.setattr(os, "listdir", lambda path: ["1", "2", "3"] if path == "/proc/self/task" else [])
    monkeypatch.setattr(os, "setpriority", setpriority)
    warned, told = [], []
    assert ros_node.set_process_nice(-5, warned.append, told.append)
    assert done == [(1, -5), (3, -5)] and not warned and told == ["process_nice -5: 3 threads"]
