"""Setpoint sources from a sea-state spec (plain numpy, no ROS): :func:`build_source`, and the motion-law source.

Every source is a :class:`~.source_base.SetpointSource`: ``sample(t)`` for model-scale times ``t`` [s since start]
(any shape) returns ``(pose, twist, accel)``, (..., 6) each, in ``hexaglide_base``, about
``base_pose = robot.home_pose + offset`` with cosine ramps in and out. Sources:

* :class:`MotionLawSource` — the thesis' sinusoidal laws (:mod:`hexaglide_hil.sea.motion_laws`).
* :class:`~.wave_source.WaveMotionSource` — regular waves or irregular JONSWAP sea states at full scale through an
  :class:`~.wave_source.RAOTable`, Froude scaled to model scale (``wave_source.py``).
* :class:`~.csv_source.CsvSource` — time-series playback (``csv_source.py``).
* the ``identification`` excitation (``identification_source.py``).

The whole motion is checked against the limits before it starts (:func:`~.feasibility.check_feasibility`,
``feasibility.py``).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from hexaglide_kinematics.configio import ConfigError, Section, find_config

from .csv_source import CsvSource
from .motion_laws import SinusoidalMotion, thesis_law
from .source_base import POSE_NAMES, SetpointSource
from .wave_source import RAOTable, jonswap_source, regular_wave_source

SOURCES = ("motion_law", "regular", "jonswap", "csv", "identification")

__all__ = ["MotionLawSource", "build_source", "SOURCES"]


class MotionLawSource(SetpointSource):
    """A thesis motion law (or any :class:`SinusoidalMotion`); endless unless a duration is given."""

    kind = "motion_law"

    def __init__(self, law: SinusoidalMotion, duration: float | None = None, ramp_in: float = 0.0,
                 ramp_out: float | None = None):
        super().__init__(law.center, duration, ramp_in, ramp_out, name=f"motion law {law.name}")
        self.law = law

    def _raw(self, t):
        q, qd, qdd = self.law.euler(t)
        return q - self.law.center, qd, qdd

    def _period(self) -> float:
        p = self.law.period
        return 1.0 if not math.isfinite(p) else p

    def describe(self) -> str:
        moving = [f"{POSE_NAMES[j]} {self.law.amplitude[j]:.4g}" for j in range(6) if self.law.amplitude[j] != 0]
        f = self.law.frequency[self.law.amplitude != 0]
        return (f"{self.name}: amplitude {', '.join(moving) or 'none'} at "
                f"{f[0] if f.size else 0:.3g} Hz about {np.round(self.base_pose, 4).tolist()}")


# ================================================================================================ from config
def _opt_positive(sec, key: str, default: float = 0.0) -> float | None:
    """A number where 0 (or negative) means "not set / automatic"."""
    v = sec.number(key, default)
    return v if v > 0 else None


def build_source(spec: Mapping[str, Any], robot, where: str = "sea_state") -> SetpointSource:
    """A source from a sea-state spec (the ``sea_state`` node parameters or a config/sea_states/*.yaml preset).

    Keys: ``source`` (motion_law | regular | jonswap | csv), ``duration`` [s model scale, <= 0: endless, motion laws
    only], ``ramp_time``, ``ramp_out_time`` (< 0: = ramp_time), ``offset`` (6) about robot.home_pose, ``scale``
    (Froude 1:n), ``rao`` (file under config/raos), ``reference_point_offset`` (3, full scale), and a section per
    source: ``motion_law`` {name, frequency, amplitude (<= 0: thesis value)}, ``regular`` {height, period, phase,
    depth (<= 0: deep)}, ``jonswap`` {hs, tp, gamma (<= 0: IEC default rule), seed, depth, f_min, f_max,
    n_components (<= 0: automatic)}, ``csv`` {file, angle_unit, smoothing_window, scale}.
    """
    sec = Section(spec, where)
    kind = sec.string("source", "jonswap", choices=SOURCES)
    duration = sec.number("duration", 0.0)
    duration = duration if duration > 0 else None
    ramp = sec.number("ramp_time", 0.0, min=0.0)
    ramp_out = sec.number("ramp_out_time", -1.0)
    ramp_out = None if ramp_out < 0 else ramp_out
    offset = np.array(sec.vector("offset", 6, default=[0.0] * 6))
    base = np.asarray(robot.home_pose, dtype=float) + offset
    if kind == "motion_law":
        m = sec.section("motion_law", {})
        amp = m.number("amplitude", 0.0)
        try:
            law = thesis_law(m.string("name", "law1"), robot.home_pose, offset=offset,
                             amplitude=amp if amp > 0 else None, frequency=m.number("frequency", 0.7, min=0.0))
        except ValueError as exc:
            raise ConfigError(f"{where}: motion_law.name: {exc}") from None
        return MotionLawSource(law, duration, ramp, ramp_out)
    if kind == "identification":        # the excitation for identification (identification_source.py)
        from .identification_source import identification_source
        return identification_source(sec, robot, base, duration, ramp, ramp_out, where)
    if kind == "csv":
        c = sec.section("csv", {})
        fname = c.string("file")
        try:
            path = find_config(fname)
        except ConfigError:
            path = Path(fname)
            if not path.is_file():
                raise ConfigError(f"{where}: csv.file: expected an existing CSV file, got {fname!r}") from None
        return CsvSource(path, base, ramp, ramp_out, scale=c.number("scale", 1.0, min=1.0),
                         angle_unit=c.string("angle_unit", "rad", choices=("rad", "deg")),
                         smoothing_window=c.number("smoothing_window", 0.05, min=0.0, min_exclusive=True))
    # waves
    if duration is None:
        raise ConfigError(f"{where}: duration: expected a finite duration > 0 s for the {kind} source "
                          f"(the whole motion is checked before it starts), got {sec.raw('duration', 0.0)!r}")
    scale = sec.number("scale", 75.0, min=1.0)
    rao_name = sec.string("rao", "raos/spar_oc3_illustrative.yaml")
    rao = RAOTable.unit() if rao_name == "unit_heave" else RAOTable.load(rao_name)
    lever = np.array(sec.vector("reference_point_offset", 3, default=[0.0, 0.0, 0.0]))
    if kind == "regular":
        r = sec.section("regular", {})
        return regular_wave_source(r.number("height", min=0.0), r.number("period", min=0.0, min_exclusive=True),
                                   rao, scale, base, duration, ramp, ramp_out, phase=r.number("phase", 0.0),
                                   depth=_opt_positive(r, "depth"), lever_arm_full=lever)
    j = sec.section("jonswap", {})
    hs = j.number("hs", min=0.0, min_exclusive=True)
    tp = j.number("tp", min=0.0, min_exclusive=True)
    gamma = _opt_positive(j, "gamma")
    if gamma is not None and not (1.0 <= gamma <= 20.0):
        raise ConfigError(f"{where}: jonswap.gamma: expected a number in [1, 20] (or 0 for the IEC default), got {gamma}")
    n = j.integer("n_components", 0)
    f_min, f_max = _opt_positive(j, "f_min"), _opt_positive(j, "f_max")
    if f_min is not None and f_max is not None and f_min >= f_max:
        raise ConfigError(f"{where}: jonswap.f_min/f_max: expected f_min < f_max, got {f_min}, {f_max}")
    return jonswap_source(hs, tp, rao, scale, base, duration, gamma=gamma, seed=j.integer("seed", 0, min=0),
                          depth=_opt_positive(j, "depth"), f_min=f_min, f_max=f_max,
                          n_components=n if n > 0 else None, ramp_in=ramp, ramp_out=ramp_out, lever_arm_full=lever)
