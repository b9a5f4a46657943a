"""Excitation for identification: a periodic Fourier-series platform trajectory, optimised for the regressor.

Each pose coordinate j (x, y, z [m], roll, pitch, yaw [rad], Euler coordinates about a base pose) is a finite
Fourier series of the base frequency w_f = 2 pi / period (the periodic excitation of robot identification):

    d_j(t) = sum_m  a_jm sin(h_jm w_f t) + b_jm cos(h_jm w_f t) - b_jm          (d_j(0) = 0)

with the harmonics interleaved between the coordinates, h_jm = j + 1 + 6 m (m = 0 .. per_dof - 1), so the six
coordinates are orthogonal over a period. The design (``design``) draws coefficient shapes from a seed, scales each
to the largest amplitude inside every limit (stroke with margin, reach, passive joints, leg clearance,
conditioning: ``robot.limit_margins``; slider velocity, acceleration and jerk; slider force of the full model with
the configured payload) and keeps the one whose stacked regressor (slider forces and balance wrench,
:mod:`.regressor`) has the smallest condition number, then refines it by seeded random steps. Same seed, same
trajectory. The condition number is that of the weighted regressor with every column scaled to unit norm (the
parameters have different units; scaling the columns removes that choice from the figure).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import rotations as rot
from .regressor import Regressor

DESIGN_WEIGHTS = (2.0, 1.0, 0.5)     # nominal noise [N] of a slider force, balance force [N], moment [N m]


@dataclass(frozen=True)
class FourierTrajectory:
    """d(t) (module docstring): coefficients a, b (6, per_dof) [m, rad], harmonics (6, per_dof)."""

    period: float
    a: np.ndarray
    b: np.ndarray
    harmonics: np.ndarray

    @staticmethod
    def interleaved(per_dof: int) -> np.ndarray:
        return np.array([[j + 1 + 6 * m for m in range(per_dof)] for j in range(6)], dtype=float)

    def scaled(self, s: float) -> "FourierTrajectory":
        return FourierTrajectory(self.period, self.a * s, self.b * s, self.harmonics)

    def euler(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Displacement d, d-dot, d-ddot (N, 6) at times t (N,) [s]."""
        t = np.asarray(t, dtype=float).reshape(-1)
        w = 2.0 * math.pi / self.period * self.harmonics                  # (6, M)
        ph = w[None] * t[:, None, None]                                   # (N, 6, M)
        s, c = np.sin(ph), np.cos(ph)
        a, b = self.a[None], self.b[None]
        d = (a * s + b * c).sum(-1) - self.b.sum(-1)
        dd = (w * (a * c - b * s)).sum(-1)
        ddd = (-w * w * (a * s + b * c)).sum(-1)
        return d, dd, ddd

    def to_dict(self) -> dict:
        return {"period": float(self.period), "a": self.a.tolist(), "b": self.b.tolist(),
                "harmonics": self.harmonics.astype(int).tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "FourierTrajectory":
        return cls(float(d["period"]), np.asarray(d["a"], float), np.asarray(d["b"], float),
                   np.asarray(d["harmonics"], float))


def platform_state(base_pose: np.ndarray, traj: FourierTrajectory, t: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pose, twist, accel) (N, 6) of ``base_pose + d(t)`` (omega from the Euler rates, App. B)."""
    d, dd, ddd = traj.euler(t)
    pose = np.asarray(base_pose, float) + d
    twist = np.concatenate([dd[:, :3], rot.omega_from_rpy_rates(pose[:, 3:], dd[:, 3:])], -1)
    accel = np.concatenate([ddd[:, :3], rot.omega_dot_from_rpy(pose[:, 3:], dd[:, 3:], ddd[:, 3:])], -1)
    return pose, twist, accel


@dataclass
class Design:
    """An optimised excitation and its figures."""

    trajectory: FourierTrajectory
    base_pose: np.ndarray
    condition: float                  # scaled condition number of the stacked weighted regressor
    limit_ratio: dict = field(default_factory=dict)   # peak / limit of each limited quantity over a period
    seed: int = 0
    candidates: int = 0


class ExcitationDesigner:
    """Scores and scales Fourier trajectories for one robot model (module docstring)."""

    def __init__(self, robot, base_pose: np.ndarray | None = None, period: float = 10.0, per_dof: int = 3,
                 samples: int = 200, fraction: float = 0.8, force_limit: float = 1000.0,
                 force_fraction: float = 0.7, velocity: np.ndarray | None = None,
                 acceleration: np.ndarray | None = None):
        self.robot = robot
        self.reg = Regressor(robot)
        self.base = np.asarray(robot.home_pose if base_pose is None else base_pose, dtype=float)
        self.period, self.per_dof = float(period), int(per_dof)
        self.t = np.arange(samples) * (self.period / samples)
        self.h = self.t[1] - self.t[0]
        self.v = np.broadcast_to(np.asarray(robot.v_max if velocity is None else velocity, float), (6,)) * fraction
        self.a = np.broadcast_to(np.asarray(robot.a_max if acceleration is None else acceleration, float),
                                 (6,)) * fraction
        self.j = np.broadcast_to(np.asarray(robot.j_max, float), (6,)) * fraction
        self.f = force_limit * force_fraction

    # ------------------------------------------------------------------ limits
    def limit_ratio(self, traj: FourierTrajectory) -> dict[str, float]:
        """Peak / limit over one period (> 1: violated; workspace: 0 inside every geometric limit, else inf)."""
        pose, twist, accel = platform_state(self.base, traj, self.t)
        with np.errstate(all="ignore"):
            _, lamd, lamdd = self.robot.slider_state(pose, twist, accel)
            jerk = (np.roll(lamdd, -1, 0) - np.roll(lamdd, 1, 0)) / (2 * self.h)
            tau = self.robot.inverse_dynamics(pose, twist, accel)
            margins = self.robot.limit_margins(pose)
        worst = min(float(np.nanmin(m)) if np.all(np.isfinite(m)) else -np.inf for m in margins.values())
        out = {"velocity": float(np.max(np.abs(lamd) / self.v)), "acceleration": float(np.max(np.abs(lamdd) / self.a)),
               "jerk": float(np.max(np.abs(jerk) / self.j)), "force": float(np.max(np.abs(tau)) / self.f),
               "workspace": 0.0 if worst >= 0 else math.inf}
        return {k: (v if math.isfinite(v) else math.inf) for k, v in out.items()}

    def fit_to_limits(self, traj: FourierTrajectory, iters: int = 14) -> FourierTrajectory | None:
        """The largest scaling of ``traj`` inside every limit (bisection on the scale), None if none."""
        lo, hi = 0.0, 1.0
        while max(self.limit_ratio(traj.scaled(hi)).values()) <= 1.0 and hi < 64.0:
            lo, hi = hi, hi * 2.0
        for _ in range(iters):
            mid = 0.5 * (lo + hi)
            if max(self.limit_ratio(traj.scaled(mid)).values()) <= 1.0:
                lo = mid
            else:
                hi = mid
        return traj.scaled(lo) if lo > 0 else None

    # ------------------------------------------------------------------ conditioning
    def stacked(self, traj: FourierTrajectory) -> np.ndarray:
        """The weighted regressor of one period: six slider-force rows and six balance rows per sample."""
        pose, twist, accel = platform_state(self.base, traj, self.t)
        _, yf = self.reg.forces(pose, twist, accel)
        yb = self.reg.balance(pose, twist, accel, "platform")
        sf, sbf, sbm = DESIGN_WEIGHTS
        w = np.array([1 / sbf] * 3 + [1 / sbm] * 3)
        return np.concatenate([yf.reshape(-1, yf.shape[-1]) / sf, (yb * w[:, None]).reshape(-1, yb.shape[-1])])

    def condition(self, traj: FourierTrajectory) -> float:
        return scaled_condition(self.stacked(traj))

    # ------------------------------------------------------------------ search
    def random_shape(self, rng: np.random.Generator) -> FourierTrajectory:
        """Random coefficients, translations in metres and rotations in radians of comparable weight, the higher
        harmonics smaller (1 / h) so no single harmonic takes the whole acceleration budget."""
        harm = FourierTrajectory.interleaved(self.per_dof)
        amp = np.array([0.2, 0.2, 0.1, 0.2, 0.2, 0.2])[:, None] / harm * harm[:, :1]
        ph = rng.uniform(0, 2 * math.pi, harm.shape)
        r = amp * rng.uniform(0.3, 1.0, harm.shape)
        return FourierTrajectory(self.period, r * np.cos(ph), r * np.sin(ph), harm)

    def design(self, seed: int = 1, candidates: int = 12, refinements: int = 24, step: float = 0.25) -> Design:
        """Seeded search (module docstring): ``candidates`` random shapes, then ``refinements`` random steps of
        relative size ``step`` on the best one; every trajectory scaled to the limits before it is scored."""
        rng = np.random.default_rng(seed)
        best, best_c = None, math.inf
        for _ in range(candidates):
            traj = self.fit_to_limits(self.random_shape(rng))
            if traj is None:
                continue
            c = self.condition(traj)
            if c < best_c:
                best, best_c = traj, c
        if best is None:
            raise ValueError("excitation design: no random shape fits inside the limits")
        for _ in range(refinements):
            sa, sb = (1.0 + step * rng.standard_normal(best.a.shape) for _ in range(2))
            traj = self.fit_to_limits(FourierTrajectory(self.period, best.a * sa, best.b * sb, best.harmonics))
            if traj is None:
                continue
            c = self.condition(traj)
            if c < best_c:
                best, best_c = traj, c
        return Design(best, self.base.copy(), best_c, self.limit_ratio(best), seed, candidates + refinements)


def scaled_condition(Y: np.ndarray) -> float:
    """2-norm condition number of Y with every nonzero column scaled to unit norm (inf when rank deficient)."""
    norms = np.linalg.norm(Y, axis=0)
    if np.any(norms == 0):
        return math.inf
    s = np.linalg.svd(Y / norms, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else math.inf


# ---------------------------------------------------------------------- design file
def design_to_dict(design: Design) -> dict:
    """The YAML form of a design (config/identification/excitation.yaml)."""
    return {"excitation": {"seed": int(design.seed), "base_pose": np.asarray(design.base_pose).tolist(),
                           "condition": float(design.condition),
                           "limit_ratio": {k: float(v) for k, v in design.limit_ratio.items()},
                           "trajectory": design.trajectory.to_dict()}}


def design_from_dict(data: dict, where: str = "excitation") -> Design:
    """Inverse of :func:`design_to_dict`; a missing key is a ValueError that names it."""
    try:
        ex = data["excitation"]
        return Design(FourierTrajectory.from_dict(ex["trajectory"]), np.asarray(ex["base_pose"], float),
                      float(ex["condition"]), dict(ex.get("limit_ratio", {})), int(ex["seed"]))
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{where}: excitation.{exc.args[0] if exc.args else '?'}: missing or malformed key") from None


def main(argv: list[str] | None = None) -> int:
    """Design an excitation for the robot config and write it (``python -m
    hexaglide_kinematics.identification.excitation --seed 1 --out config/identification/excitation.yaml``)."""
    import argparse
    import time

    import yaml

    from .. import load_robot
    ap = argparse.ArgumentParser(prog="excitation", description=main.__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--robot-config", default="")
    ap.add_argument("--period", type=float, default=10.0)
    ap.add_argument("--per-dof", type=int, default=3)
    ap.add_argument("--force-limit", type=float, default=1000.0, help="[N] drives.yaml drives.max_force")
    ap.add_argument("--out", default="", help="YAML file to write ('' = print)")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    robot = load_robot(a.robot_config or None)
    d = ExcitationDesigner(robot, period=a.period, per_dof=a.per_dof, force_limit=a.force_limit).design(a.seed)
    text = yaml.safe_dump(design_to_dict(d), sort_keys=False, default_flow_style=None, width=118)
    head = (f"# Identification excitation (hexaglide_kinematics.identification.excitation, seed {a.seed}, "
            f"{time.perf_counter() - t0:.1f} s): scaled condition number {d.condition:.3f}\n")
    if a.out:
        with open(a.out, "w") as f:
            f.write(head + text)
    else:
        print(head + text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
