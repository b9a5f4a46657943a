#!/usr/bin/env python3
"""Regenerate the reference results the physics-core tests compare against (public API only).

``reference_core.npz`` (200 poses) and ``reference_study.npz`` (a 3x3 study per case, the default study's maxima)
were written by this script with the numpy implementation of the
physics core (commit a59ed9d, before the compiled kernels); the tests check that the current core reproduces them
(test_core_reference.py). Rerun it only when a model change is intended to change the results:

    .venv/bin/python src/hexaglide_kinematics/test/data/make_reference.py
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from hexaglide_kinematics import load_robot  # noqa: E402
from hexaglide_kinematics.study_aggregate import law_maxima, overall_table, status_counts  # noqa: E402
from hexaglide_kinematics.study_engine import ABS_QUANTITIES, run_study  # noqa: E402
from hexaglide_kinematics.study_laws import LAWS, StudySpec  # noqa: E402

N_POSES = 200
# 120 poses about the workspace, 80 beyond it (limit violations of every kind, a few legs out of reach)
SPANS = ((120, np.array([0.45, 0.28, 0.22, 0.26, 0.26, 0.26])), (80, np.array([0.9, 0.5, 0.45, 0.8, 0.8, 0.8])))


def core_inputs(robot) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(20261215)
    pose = np.concatenate([robot.home_pose + rng.uniform(-1.0, 1.0, (n, 6)) * span for n, span in SPANS])
    twist = rng.normal(0.0, 0.6, (N_POSES, 6))
    accel = rng.normal(0.0, 4.0, (N_POSES, 6))
    wrench = rng.normal(0.0, 30.0, (N_POSES, 6))
    return {"pose": pose, "twist": twist, "accel": accel, "wrench": wrench}


def core_reference(robot) -> dict[str, np.ndarray]:
    x = core_inputs(robot)
    P, T, A, W = x["pose"], x["twist"], x["accel"], x["wrench"]
    out = dict(x)
    with np.errstate(all="ignore"):
        out["lam"] = robot.ik(P)
        out["jinv"] = robot.jacobian_inv(P)
        out["lamd"] = robot.ik_velocity(P, T)
        out["lamdd"] = robot.ik_acceleration(P, T, A)
        out["tau_full"] = robot.inverse_dynamics(P, T, A, wrench=W)
        out["tau_merlet"] = robot.inverse_dynamics(P, T, A, model="merlet", wrench=W)
        det = robot.inverse_dynamics_detail(P, T, A, wrench=W)
        for k in ("tau", "rail_force", "rail_torque", "ujoint_force", "ujoint_force_norm", "platform_joint_force",
                  "platform_joint_force_norm", "leg_axial_force"):
            out["detail_" + k] = getattr(det, k)
        out["balance_base"] = robot.balance_wrench(P, T, A, aero_wrench=W)
        out["balance_platform"] = robot.balance_wrench(P, T, A, frame="platform")
        out["kinetic"], out["potential"] = robot.energy(P, T)
        out["twist_from_sliders"] = robot.twist_from_sliders(P, out["lamd"])
        out["accel_from_sliders"] = robot.accel_from_sliders(P, T, out["lamdd"])
        out["mass_A"], out["mass_b"] = robot.mass_matrix_platform(P, T)
        uj, pj = robot.passive_joint_angles(P)
        out["ujoint_angle"], out["platform_angle"] = uj, pj
        out["leg_distances"] = robot.leg_distances(P)
        for k, v in robot.limit_margins(P).items():
            out["margin_" + k] = v
        out["check_ok"] = np.asarray(robot.check(P).ok)
        reach = np.all(np.isfinite(out["lam"]), axis=1)
        out["reach"] = reach
        fk = robot.fk_solve(np.where(reach[:, None], out["lam"], 0.0))
        out["fk_pose"], out["fk_converged"] = fk.pose, fk.converged
        ok = out["check_ok"]
        fd = robot.forward_dynamics_detail(out["lam"][ok], out["lamd"][ok], out["tau_full"][ok], wrench=W[ok],
                                           guess=P[ok])
        out["fd_index"] = np.nonzero(ok)[0]
        out["fd_lamdd"], out["fd_accel"] = fd.lamdd, fd.accel
    return out


def study_reference(robot) -> dict[str, np.ndarray]:
    spec = StudySpec(ny=3, nz=3, samples_per_period=16)
    res = run_study(robot, spec, LAWS, chunk_poses=700)
    out: dict[str, np.ndarray] = {}
    for lr in res.laws:
        r, p = lr.red, f"law{lr.law.number}."
        for k in ABS_QUANTITIES:
            out[p + "absmax." + k] = r.absmax[k]
            out[p + "absarg." + k] = r.absarg[k].astype(np.int16)
        out[p + "lam_min"], out[p + "lam_max"] = r.lam_min, r.lam_max
        for k in r.ang_max:
            out[p + "ang_min." + k], out[p + "ang_max." + k] = r.ang_min[k], r.ang_max[k]
        out[p + "dist_min"], out[p + "status"] = r.dist_min, r.status.astype(np.int8)
        for k in r.worst_margin:
            out[p + "worst_margin." + k] = r.worst_margin[k]
    # the default Table 4-1 study (17x17 grid, 64 samples): every per-law maximum, Table 4-6 and the case counts
    res = run_study(robot, StudySpec(z_home=float(robot.home_pose[2])), LAWS)
    per_law = {lr.law.number: law_maxima(lr, False) for lr in res.laws}
    for num, tab in per_law.items():
        for key, rows in tab.items():
            out[f"default.law{num}.{key}"] = np.array([e["value"] for e in rows])
    for key, rows in overall_table(res, per_law).items():
        out[f"default.table_4_6.{key}"] = np.array([e["value"] for e in rows])
    for lr in res.laws:
        out[f"default.law{lr.law.number}.counts"] = np.array(list(status_counts(lr).values()))
    return out


def main() -> int:
    robot = load_robot()
    np.savez_compressed(HERE / "reference_core.npz", **core_reference(robot))
    np.savez_compressed(HERE / "reference_study.npz", **study_reference(robot))
    print(f"wrote {HERE / 'reference_core.npz'} and {HERE / 'reference_study.npz'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
