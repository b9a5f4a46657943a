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
