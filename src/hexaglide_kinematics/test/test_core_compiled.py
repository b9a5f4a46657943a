"""The compiled kernels: one source with the plain-Python path, no compilation after warmup(), a cache the user
cannot write, the 6x6 linear algebra, the cache stamp."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hexaglide_kinematics import kernel_status, load_robot, warmup
from hexaglide_kinematics.jit import source_stamp
from hexaglide_kinematics.kernels import linalg
from hexaglide_kinematics.precompile import exercise, kernel_dispatchers

PKG = Path(__file__).resolve().parents[1] / "hexaglide_kinematics"
REPO = PKG.parents[2]
ROBOT = load_robot()

# 1000 random poses about the workspace (a few beyond it), their rates and loads; evaluated by both paths
SCRIPT = r"""
import sys
import numpy as np
from hexaglide_kinematics import kernel_status, load_robot
robot = load_robot()
rng = np.random.default_rng(12)
span = np.array([0.5, 0.32, 0.25, 0.3, 0.3, 0.3])
P = robot.home_pose + rng.uniform(-1.0, 1.0, (1000, 6)) * span
T, A, W = rng.normal(0, 0.6, (1000, 6)), rng.normal(0, 4.0, (1000, 6)), rng.normal(0, 30.0, (1000, 6))
out = {"compiled": np.array(kernel_status()["compiled"])}
with np.errstate(all="ignore"):
    out["lam"] = robot.ik(P)
    out["lamd"] = robot.ik_velocity(P, T)
    out["lamdd"] = robot.ik_acceleration(P, T, A)
    out["tau"] = robot.inverse_dynamics(P, T, A, wrench=W)
    out["tau_merlet"] = robot.inverse_dynamics(P, T, A, model="merlet")
    out["rail_force"] = robot.inverse_dynamics_detail(P, T, A).rail_force
    out["balance"] = robot.balance_wrench(P, T, A, aero_wrench=W)
    out["energy"] = np.stack(robot.energy(P, T))
    ok = np.all(np.isfinite(out["lam"]), axis=1)
    fk = robot.fk_solve(np.where(ok[:, None], out["lam"], 0.0), P + 2e-3)
    out["fk_pose"], out["fk_converged"] = fk.pose, fk.converged
    out["twist"] = robot.twist_from_sliders(P, out["lamd"])
    for k, v in robot.limit_margins(P).items():
        out["margin_" + k] = v
    out["ok"] = robot.check(P).ok
    single = [robot.inverse_dynamics(P[i], T[i], A[i], wrench=W[i]) for i in range(0, 1000, 50)]
    out["tau_single"] = np.array(single)
    out["check_single"] = np.array([robot.check(P[i]).ok for i in range(0, 1000, 50)])
from hexaglide_kinematics.study_engine import run_study
from hexaglide_kinematics.study_laws import LAWS, StudySpec
res = run_study(robot, StudySpec(ny=1, nz=3, samples_per_period=8), LAWS[2:4])   # the design-study kernel
for lr in res.laws:
    for k, v in list(lr.red.absmax.items()) + list(lr.red.worst_margin.items()):
        out[f"study{lr.law.number}.{k}"] = v
np.savez(sys.argv[1], **out)
"""


def _run(tmp_path: Path, name: str, env: dict) -> dict:
    out = tmp_path / f"{name}.npz"
    script = tmp_path / "both_paths.py"
    script.write_text(SCRIPT)
    subprocess.run([sys.executable, str(script), str(out)], env=env, check=True, timeout=600, cwd=tmp_path)
    return dict(np.load(out))


def _env(**extra) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(PKG.parent), env.get("PYTHONPATH", "")])
    env.update(extra)
    return env


def test_plain_python_path_equals_compiled_path_on_1000_poses(tmp_path):
    """NUMBA_DISABLE_JIT=1 runs the same kernel source as plain Python: every result agrees to 1e-12 (the design
    study's kernel on a small grid as well)."""
    compiled = _run(tmp_path, "compiled", _env())
    python = _run(tmp_path, "python", _env(NUMBA_DISABLE_JIT="1"))
    assert bool(compiled.pop("compiled")) and not bool(python.pop("compiled"))
    for k, a in compiled.items():
        b = python[k]
        if a.dtype == bool:
            np.testing.assert_array_equal(a, b, err_msg=k)
            continue
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b), err_msg=k)
        fin = np.isfinite(a)
        scale = max(1.0, float(np.max(np.abs(a[fin]), initial=0.0)))
        np.testing.assert_allclose(a[fin], b[fin], rtol=1e-12, atol=1e-12 * scale, err_msg=k)
    assert 0.7 < compiled["ok"].mean() < 1.0                     # the poses exercise both verdicts


def test_nothing_compiles_after_warmup():
    """warmup() leaves nothing for the real-time path to compile: the whole API, single pose, batches of other
    shapes and broadcasting, finds every kernel specialisation it needs."""
    warmup(ROBOT)
    disp = kernel_dispatchers()
    if not disp:
        pytest.skip("plain-Python kernels (numba disabled)")
    before = {k: len(d.signatures) for k, d in disp.items()}
    exercise(ROBOT)
    home = ROBOT.home_pose
    poses = home + np.zeros((2, 3, 6))
    ROBOT.ik(list(home))
    ROBOT.inverse_dynamics(poses, np.zeros(6), np.zeros(6))
    ROBOT.inverse_dynamics(home, np.zeros(6), np.zeros(6), wrench=np.zeros(6))
    ROBOT.check(poses)
    ROBOT.fk_solve(ROBOT.ik(poses), home)
    ROBOT.slider_state(poses, np.ones(6), np.ones((2, 3, 6)))
    after = {k: len(d.signatures) for k, d in disp.items()}
    assert after == before
    from hexaglide_kinematics.kernels import entry
    public = {k: d for k, d in disp.items() if k.startswith("entry.") and not k.startswith("entry._")}
    assert len(public) > 15 and all(d.signatures for d in public.values()), [k for k, d in public.items()
                                                                              if not d.signatures]
    assert entry.tau_full.stats.cache_path            # cached on disk (a writable source tree)


def test_unwritable_cache_compiles_at_start_and_says_so_once(tmp_path):
    """A system install: no writable __pycache__, NUMBA_CACHE_DIR and user cache unusable. Everything still works
    (compiled at start) and one KernelCacheWarning says why."""
    pkg = tmp_path / "site" / "hexaglide_kinematics"
    shutil.copytree(PKG, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    for d in (pkg, pkg / "kernels"):
        (d / "__pycache__").write_text("not a directory")     # in-tree cache impossible (even for root)
    blocker = tmp_path / "blocker"
    blocker.write_text("a file, so nothing can be created below it")
    code = r"""
import warnings
import numpy as np
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    from hexaglide_kinematics import kernel_status, load_robot
    from hexaglide_kinematics.jit import KernelCacheWarning
    robot = load_robot()
    lam = robot.ik(robot.home_pose)
notes = [w for w in caught if issubclass(w.category, KernelCacheWarning)]
assert len(notes) == 1, [str(w.message) for w in caught]
st = kernel_status()
assert st["compiled"] and st["cache"] is None and "no writable numba cache" in st["note"], st
assert np.all(lam == 0.0) and robot.check(robot.home_pose).ok
print("OK", notes[0].message)
"""
    env = dict(os.environ, PYTHONPATH=str(pkg.parent), NUMBA_CACHE_DIR=str(blocker / "numba"),
               XDG_CACHE_HOME=str(blocker / "xdg"), HOME=str(blocker / "home"),
               HEXAGLIDE_CONFIG_DIR=str(REPO / "config"))
    env.pop("NUMBA_DISABLE_JIT", None)
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600,
                         cwd=tmp_path)
    assert res.returncode == 0, res.stdout + res.stderr
    assert res.stdout.startswith("OK") and "compile at every start-up" in res.stdout


def test_linear_algebra_against_numpy():
    rng = np.random.default_rng(0)
    S, d, e = np.empty((6, 6)), np.empty(6), np.empty(6)
    for _ in range(300):
        J = rng.normal(size=(6, 6)) @ np.diag(10.0 ** rng.uniform(-3, 2, 6)) @ rng.normal(size=(6, 6))
        lo, hi = linalg.gram_extreme_eigenvalues(J, S, d, e)
        ev = np.linalg.eigvalsh(J.T @ J)
        assert abs(lo - ev[0]) <= 1e-14 * ev[-1] and abs(hi - ev[-1]) <= 1e-14 * ev[-1]
        M = np.zeros((6, 13))
        M[:, :6], M[:, 6:9] = J, rng.normal(size=(6, 3))
        x = np.linalg.solve(J, M[:, 6:9])
        assert linalg.solve(M, 3)
        np.testing.assert_allclose(M[:, 6:9], x, rtol=1e-8, atol=1e-10 * np.abs(x).max())
    assert linalg.gram_extreme_eigenvalues(np.diag([1.0, 2, 3, 4, 5, 6]), S, d, e) == (1.0, 36.0)
    assert not linalg.solve(np.zeros((6, 7)), 1)


def test_cache_stamp_covers_every_kernel_source(tmp_path):
    """An edit of any kernels/*.py file (not only the kernel's own file) invalidates every cached kernel."""
    src = tmp_path / "kernels"
    shutil.copytree(PKG / "kernels", src, ignore=shutil.ignore_patterns("__pycache__"))
    stamp = source_stamp(src)
    assert stamp == source_stamp(PKG / "kernels")
    (src / "layout.py").write_text((src / "layout.py").read_text() + "\n# edited\n")
    assert source_stamp(src) != stamp
    assert kernel_status()["compiled"] in (True, False)


def test_compiled_rotations_equal_the_rotation_module():
    """kernels/geometry.py writes R = Rz Ry Rx, its inverse and Rodrigues out for one pose; they are the
    hexaglide_kinematics.rotations functions (the one rotation convention of the project)."""
    from hexaglide_kinematics import rotations as rot
    from hexaglide_kinematics.kernels import geometry as kg
    rng = np.random.default_rng(4)
    for rpy, v in zip(rng.uniform(-1.4, 1.4, (200, 3)), rng.normal(0.0, 0.3, (200, 3))):
        R = np.array(kg.rotation(*rpy)).reshape(3, 3)
        np.testing.assert_allclose(R, rot.rpy_to_matrix(rpy), atol=1e-15)
        np.testing.assert_allclose(kg.rpy_of(tuple(R.ravel())), rot.matrix_to_rpy(R), atol=1e-14)
        E = np.array(kg.rotvec_rotation(tuple(np.eye(3).ravel()), *v)).reshape(3, 3)
        np.testing.assert_allclose(E, rot.rotvec_to_matrix(v), atol=1e-15)


def test_unusual_arrays_after_warmup_are_copied_not_compiled():
    """After warmup() a read-only, a strided and an integer pose give the right answer without a compilation."""
    warmup(ROBOT)
    disp = kernel_dispatchers()
    if not disp:
        pytest.skip("plain-Python kernels (numba disabled)")
    before = {k: len(d.signatures) for k, d in disp.items()}
    pose = ROBOT.home_pose + np.array([0.05, -0.02, 0.01, 0.02, -0.01, 0.03])
    ro = pose.copy()
    ro.setflags(write=False)
    strided = np.repeat(pose, 2)[::2]
    z = np.zeros(6)
    ref = ROBOT.inverse_dynamics(pose, z, z)
    for p in (ro, strided):
        np.testing.assert_array_equal(ROBOT.ik(p), ROBOT.ik(pose))
        np.testing.assert_array_equal(ROBOT.inverse_dynamics(p, z, z), ref)
        assert ROBOT.check(p).ok
        assert bool(ROBOT.fk_solve(ROBOT.ik(pose), p).converged)
    np.testing.assert_array_equal(ROBOT.ik(np.array([0, 0, 1, 0, 0, 0])), ROBOT.ik(np.array([0.0, 0, 1, 0, 0, 0])))
    assert {k: len(d.signatures) for k, d in disp.items()} == before
