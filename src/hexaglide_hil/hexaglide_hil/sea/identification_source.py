"""The ``identification`` setpoint source: the periodic Fourier-series excitation for identifying the payload and the
drives (hexaglide_kinematics.identification.excitation; docs/identification.md).

The trajectory is either read from a design file (``identification.design``, e.g. config/identification/
excitation.yaml written by ``python -m hexaglide_kinematics.identification.excitation``) or designed at start-up
from ``identification.seed`` (a few seconds). Like every source it starts and ends at rest through the cosine
ramps (soft start) and the whole motion is checked against the limits before it starts (feasibility.py).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from hexaglide_kinematics.configio import ConfigError, load_yaml
from hexaglide_kinematics.identification.excitation import Design, ExcitationDesigner, design_from_dict

from .source_base import SetpointSource


class IdentificationSource(SetpointSource):
    """base_pose + e(t) d(t) with d the designed Fourier series (periodic, d(0) = 0)."""

    kind = "identification"

    def __init__(self, design: Design, duration: float | None, ramp_in: float = 0.0, ramp_out: float | None = None,
                 origin: str = ""):
        super().__init__(design.base_pose, duration, ramp_in, ramp_out, name="identification excitation")
        self.design = design
        self.origin = origin

    def _raw(self, t):
        return self.design.trajectory.euler(t)

    def _period(self) -> float:
        return float(self.design.trajectory.period)

    def describe(self) -> str:
        tr = self.design.trajectory
        return (f"{self.name}: Fourier series, period {tr.period:g} s, harmonics {int(tr.harmonics.min())}.."
                f"{int(tr.harmonics.max())}, seed {self.design.seed}, scaled condition number "
                f"{self.design.condition:.3g} ({self.origin})")


def identification_source(sec: Any, robot, base: np.ndarray, duration: float | None, ramp: float,
                          ramp_out: float | None, where: str = "sea_state") -> IdentificationSource:
    """The source from the ``identification`` section {design, seed, period, per_dof, force_limit} of a spec."""
    if duration is None:
        raise ConfigError(f"{where}: duration: expected a finite duration > 0 s for the identification source")
    s = sec.section("identification", {})
    name = s.string("design", "")
    if name:
        data, path = load_yaml(name)
        try:
            design = design_from_dict(data, path.name)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        if not np.allclose(design.base_pose, base, atol=1e-9):
            raise ConfigError(f"{where}: identification.design: {path.name} was designed about the pose "
                              f"{design.base_pose.tolist()}, the source's base pose is {np.asarray(base).tolist()}")
        return IdentificationSource(design, duration, ramp, ramp_out, f"design {path.name}")
    designer = ExcitationDesigner(robot, base, period=s.number("period", 10.0, min=1.0),
                                  per_dof=s.integer("per_dof", 3, min=1, max=10),
                                  force_limit=s.number("force_limit", 1000.0, min=1.0))
    seed = s.integer("seed", 1, min=0)
    return IdentificationSource(designer.design(seed), duration, ramp, ramp_out, f"designed at start-up, seed {seed}")
