"""``warmup()`` and ``python -m hexaglide_kinematics.precompile``: compile (or load from the cache) every
physics-core kernel before a real-time loop.

numba compiles a kernel at its first call; on the real-time path that first call would cost seconds. ``warmup``
runs every public Robot method once, single pose and batch, so every kernel specialisation the API uses exists
before the loop starts, and then switches compiling off for those kernels: an unusual input array is copied to
a standard one by the API instead (test_core_compiled.py checks that nothing compiles afterwards).

    python -m hexaglide_kinematics.precompile      # also fills the on-disk cache, e.g. after an install
"""
from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np

from .jit import dispatchers, kernel_status

_DONE: dict[str, Any] = {}


def kernel_dispatchers() -> dict[str, Any]:
    """name -> numba dispatcher of every physics-core kernel (empty in plain-Python mode)."""
    from .kernels import bodies, dynamics, entry, fk, geometry, limits, linalg
    return dispatchers(bodies, dynamics, entry, fk, geometry, limits, linalg)


def api_dispatchers() -> dict[str, Any]:
    """The kernels the Python API calls directly (kernels called only by other kernels stay compilable, so a
    kernel compiled later, e.g. the design study's, can still specialise them)."""
    from .kernels import dynamics, entry, fk, limits
    direct = {"dynamics.tau_full", "dynamics.tau_merlet", "dynamics.twist_from_sliders",
              "dynamics.accel_from_sliders", "dynamics.balance_wrench", "fk.fk_pose", "limits.limit_margins"}
    return {k: d for k, d in dispatchers(dynamics, entry, fk, limits).items()
            if k in direct or (k.startswith("entry.") and not k.startswith("entry._"))}


def exercise(robot) -> None:
    """Call every public Robot method once on a single pose and on a batch (what warmup compiles)."""
    from .kinematics import chain_state
    home = np.asarray(robot.home_pose, dtype=float)
    z = np.zeros(6)
    batch = np.stack([home, home + 0.01])
    for p, t in ((home, z), (batch, np.zeros((2, 6)))):
        lam = robot.ik(p)
        chain_state(robot, robot.data, p)
        robot.jacobian_inv(p)
        robot.ik_velocity(p, t)
        robot.ik_acceleration(p, t, t)
        robot.slider_state(p, t, t)
        robot.twist_from_sliders(p, t)
        robot.accel_from_sliders(p, t, t)
        robot.fk_solve(lam, p)
        robot.fk_solve(lam)
        robot.passive_joint_angles(p)
        robot.leg_distances(p)
        robot.jacobian_condition(p)
        robot.limit_margins(p)
        robot.check(p)
        robot.check(p + 10.0)                      # the violation report
        for kind in ("full", "merlet"):
            robot.inverse_dynamics(p, t, t, model=kind)
            robot.inverse_dynamics(p, t, t, model=kind, wrench=t)
        robot.inverse_dynamics_detail(p, t, t, wrench=t)
        robot.forward_dynamics_detail(lam, t, robot.inverse_dynamics(p, t, t), guess=p)
        robot.mass_matrix_platform(p, t)
        robot.energy(p, t)
        robot.balance_wrench(p, t, t)
        robot.balance_wrench(p, t, t, aero_wrench=t, frame="platform")
    lam = robot.ik(home)
    for _ in range(20):              # the single-pose cycle a few times: its code and branches warm, not only compiled
        robot.ik(home)
        robot.ik_velocity(home, z)
        robot.ik_acceleration(home, z, z)
        robot.fk_solve(lam, home)
        robot.inverse_dynamics(home, z, z)
        robot.twist_from_sliders(home, z)
        robot.accel_from_sliders(home, z, z)
        robot.check(home)
        robot.balance_wrench(home, z, z)


def warmup(robot=None) -> dict[str, Any]:
    """Compile or load every kernel (once per process); returns seconds, compiled (bool), cache dir, note."""
    if not _DONE:
        t0 = time.perf_counter()
        if robot is None:
            from .robot import load_robot
            robot = load_robot()
        exercise(robot)
        for d in api_dispatchers().values():       # compiled for what the API passes: nothing more, ever
            d.disable_compile()
        _DONE.update(kernel_status(), seconds=time.perf_counter() - t0, kernels=len(kernel_dispatchers()))
    return dict(_DONE)


def main(argv: list[str] | None = None) -> int:
    info = warmup()
    how = "compiled kernels" if info["compiled"] else "plain-Python kernels"
    print(f"hexaglide_kinematics.precompile: {info['kernels']} {how} ready in {info['seconds']:.2f} s; "
          f"cache {info['cache'] or 'none'}" + (f" ({info['note']})" if info["note"] else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
