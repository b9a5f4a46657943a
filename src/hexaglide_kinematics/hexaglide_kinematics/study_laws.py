"""Motion laws of the Chapter-4 design study (thesis Table 4-1, eq. 4.1) as vectorized batches.

Each law moves ONE coordinate of X = [x y z alpha beta gamma] sinusoidally,
``q(t) = A0 + A sin(2 pi f t)`` (eq. 4.1), about an offset A0 that runs over the desired workspace WSd
(y-z grid) and over orientation offsets from {-15, 0, +15} deg, as Table 4-1 assigns:

=========  ==================  ==================  =========================================
law        y offset A0,y        z offset A0,z        angle offsets (alpha, beta, gamma)
=========  ==================  ==================  =========================================
1 mov. x   y grid               z grid               all three from the set (27 combinations)
2 mov. y   0                    z grid               all three (27)
3 mov. z   y grid               z_TCP,0 (home)       all three (27)
4 mov. a   y grid               z grid               alpha 0; beta, gamma from the set (9)
5 mov. b   y grid               z grid               beta 0; alpha, gamma from the set (9)
6 mov. g   y grid               z grid               gamma 0; alpha, beta from the set (9)
=========  ==================  ==================  =========================================

Reading of Table 4-1: the table writes A0,z = 0 for law 3 although z is an absolute coordinate elsewhere
(z_Wsd,- = z_TCP,0 - L_z/2); a TCP at z = 0 is out of reach, so "0" is read as "no offset from the home
height", i.e. z(t) = z_TCP,0 + A_z sin(2 pi f t). x offset is 0 for every law.

The twist and acceleration are analytic: the moving coordinate's rate is ``A w cos(w t)``, its second
derivative ``-A w^2 sin(w t)``; Euler-angle rates are converted to the base-frame angular velocity
omega = E(rpy) rpy_dot and omega_dot = E rpy_ddot + E_dot rpy_dot (App. B, eq. B.14-B.16 for the
R = Rz(gamma) Ry(beta) Rx(alpha) sequence of this project, via :mod:`rotations`).
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from . import rotations as rot

__all__ = ["MotionLaw", "LAWS", "law_by_key", "parse_laws", "StudySpec", "LawCases", "law_cases",
           "sample_times", "trajectory", "COORD_NAMES"]

COORD_NAMES = ("x", "y", "z", "alpha", "beta", "gamma")


@dataclass(frozen=True)
class MotionLaw:
    """One row of Table 4-1."""

    number: int            # 1..6, thesis numbering
    key: str               # "mov_x", ...
    label: str             # "1) mov. x"
    axis: int              # index of the moving coordinate in X
    y_on_grid: bool        # A0,y runs over the WSd grid (else 0)
    z_on_grid: bool        # A0,z runs over the WSd grid (else z_TCP,0)
    offset_angles: tuple[int, ...]   # indices (3, 4, 5) of the angles that take offsets from the set


LAWS: tuple[MotionLaw, ...] = (
    MotionLaw(1, "mov_x", "1) mov. x", 0, True, True, (3, 4, 5)),
    MotionLaw(2, "mov_y", "2) mov. y", 1, False, True, (3, 4, 5)),
    MotionLaw(3, "mov_z", "3) mov. z", 2, True, False, (3, 4, 5)),
    MotionLaw(4, "mov_alpha", "4) mov. alpha", 3, True, True, (4, 5)),
    MotionLaw(5, "mov_beta", "5) mov. beta", 4, True, True, (3, 5)),
    MotionLaw(6, "mov_gamma", "6) mov. gamma", 5, True, True, (3, 4)),
)

_ALIASES = {"x": 1, "y": 2, "z": 3, "alpha": 4, "a": 4, "roll": 4, "beta": 5, "b": 5, "pitch": 5,
            "gamma": 6, "g": 6, "yaw": 6}


def law_by_key(token: str | int) -> MotionLaw:
    """A law by number (1..6), key ("mov_alpha") or coordinate name ("alpha", "z")."""
    t = str(token).strip().lower()
    if t.isdigit() and 1 <= int(t) <= 6:
        return LAWS[int(t) - 1]
    t = t.replace("mov.", "").replace("mov_", "").replace("mov", "").strip(" ._")
    if t in _ALIASES:
        return LAWS[_ALIASES[t] - 1]
    raise ValueError(f"unknown motion law {token!r}: expected 1..6, mov_x..mov_gamma or x, y, z, alpha, beta, gamma")


def parse_laws(text: str | None) -> tuple[MotionLaw, ...]:
    """``"all"``/None -> all six; otherwise a comma list like ``"4,alpha,mov_z"`` (order kept, duplicates dropped)."""
    if text is None or str(text).strip().lower() in ("", "all"):
        return LAWS
    out: list[MotionLaw] = []
    for tok in str(text).split(","):
        if tok.strip():
            law = law_by_key(tok)
            if law not in out:
                out.append(law)
    if not out:
        raise ValueError(f"no motion law in {text!r}")
    return tuple(sorted(out, key=lambda l: l.number))


@dataclass(frozen=True)
class StudySpec:
    """Workspace, offsets, frequency, amplitudes and sampling of the study (defaults: thesis 4.1-4.2)."""

    z_home: float = 0.98                 # z_TCP,0 [m] (Table 2-2 / robot.home_pose)
    y_half: float = 0.30                 # L_Wsd,y / 2 [m]
    z_half: float = 0.25                 # L_Wsd,z / 2 [m]
    ny: int = 17
    nz: int = 17
    angle_offsets_deg: tuple[float, ...] = (-15.0, 0.0, 15.0)
    frequency: float = 0.7               # f [Hz]
    amplitudes: tuple[float, ...] = (0.5, 0.3, 0.25, math.radians(15), math.radians(15), math.radians(15))
    samples_per_period: int = 64
    periods: int = 2

    def __post_init__(self) -> None:
        if self.ny < 1 or self.nz < 1:
            raise ValueError(f"grid must be at least 1x1, got {self.ny}x{self.nz}")
        if not (self.frequency > 0 and math.isfinite(self.frequency)):
            raise ValueError(f"frequency must be a positive number [Hz], got {self.frequency}")
        if len(self.amplitudes) != 6 or not all(math.isfinite(a) for a in self.amplitudes):
            raise ValueError(f"amplitudes must be 6 finite numbers (x, y, z [m], alpha, beta, gamma [rad]), "
                             f"got {self.amplitudes}")
        if self.samples_per_period < 4:
            raise ValueError(f"samples per period must be >= 4, got {self.samples_per_period}")
        if self.periods < 1:
            raise ValueError(f"periods must be >= 1, got {self.periods}")
        if self.y_half < 0 or self.z_half < 0:
            raise ValueError("workspace half-lengths must be >= 0")

    @property
    def grid_y(self) -> np.ndarray:
        return np.linspace(-self.y_half, self.y_half, self.ny) if self.ny > 1 else np.zeros(1)

    @property
    def grid_z(self) -> np.ndarray:
        return self.z_home + (np.linspace(-self.z_half, self.z_half, self.nz) if self.nz > 1 else np.zeros(1))

    @property
    def angle_offsets(self) -> np.ndarray:
        return np.radians(np.asarray(self.angle_offsets_deg, dtype=float))


@dataclass
class LawCases:
    """All (grid point x orientation offset) cases of one law; one case = one simulation of the thesis."""

    law: MotionLaw
    offsets: np.ndarray        # (C, 6) A0 of every case [m, rad]
    iy: np.ndarray             # (C,) index into y_values
    iz: np.ndarray             # (C,) index into z_values
    iorient: np.ndarray        # (C,) index into orientations
    y_values: np.ndarray       # y offsets of this law's grid
    z_values: np.ndarray       # z offsets of this law's grid
    orientations: np.ndarray   # (K, 3) angle offsets [rad]
    amplitude: float           # amplitude of the moving coordinate [m or rad]
    meta: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return int(self.offsets.shape[0])

    @property
    def grid_shape(self) -> tuple[int, int]:
        return (len(self.y_values), len(self.z_values))


def law_cases(law: MotionLaw, spec: StudySpec) -> LawCases:
    """Enumerate the cases Table 4-1 assigns to ``law`` (order: y, z, orientation; orientation fastest)."""
    y_values = spec.grid_y if law.y_on_grid else np.zeros(1)
    z_values = spec.grid_z if law.z_on_grid else np.array([spec.z_home])
    offs = spec.angle_offsets
    per_angle = [offs if i in law.offset_angles else np.zeros(1) for i in (3, 4, 5)]
    orientations = np.array(list(itertools.product(*per_angle)), dtype=float).reshape(-1, 3)
    iy, iz, io = np.meshgrid(np.arange(len(y_values)), np.arange(len(z_values)), np.arange(len(orientations)),
                             indexing="ij")
    iy, iz, io = iy.ravel(), iz.ravel(), io.ravel()
    offsets = np.zeros((iy.size, 6))
    offsets[:, 1] = y_values[iy]
    offsets[:, 2] = z_values[iz]
    offsets[:, 3:] = orientations[io]
    return LawCases(law, offsets, iy, iz, io, y_values, z_values, orientations, spec.amplitudes[law.axis])


def sample_times(spec: StudySpec) -> np.ndarray:
    """t_k = k / (N f), k = 0 .. periods*N - 1: ``periods`` full periods, N samples per period."""
    n = spec.samples_per_period * spec.periods
    return np.arange(n) / (spec.samples_per_period * spec.frequency)


def trajectory(law: MotionLaw, offsets: np.ndarray, amplitude: float, frequency: float,
               t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose, twist (v, omega) and acceleration (a, omega_dot) of eq. 4.1, shape (C, T, 6) each.

    offsets (C, 6); t (T,). omega, omega_dot are in the base frame (App. B).
    """
    offsets = np.asarray(offsets, dtype=float)
    t = np.asarray(t, dtype=float)
    w = 2.0 * math.pi * frequency
    s, c = np.sin(w * t), np.cos(w * t)
    C, T = offsets.shape[0], t.shape[0]
    pose = np.broadcast_to(offsets[:, None, :], (C, T, 6)).copy()
    qd = np.zeros((C, T, 6))
    qdd = np.zeros((C, T, 6))
    pose[:, :, law.axis] += amplitude * s
    qd[:, :, law.axis] = amplitude * w * c
    qdd[:, :, law.axis] = -amplitude * w * w * s
    twist = np.empty((C, T, 6))
    accel = np.empty((C, T, 6))
    twist[..., :3] = qd[..., :3]
    accel[..., :3] = qdd[..., :3]
    if law.axis >= 3:
        rpy = pose[..., 3:]
        twist[..., 3:] = rot.omega_from_rpy_rates(rpy, qd[..., 3:])
        accel[..., 3:] = rot.omega_dot_from_rpy(rpy, qd[..., 3:], qdd[..., 3:])
    else:
        twist[..., 3:] = 0.0
        accel[..., 3:] = 0.0
    return pose, twist, accel
