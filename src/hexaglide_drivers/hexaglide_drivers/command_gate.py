"""What of the user's cycle command reaches the RPDOs: the master keeps the last valid command (a cycle function
returning None holds it), clips it to the drive limits, refuses a position step larger than the drives can follow
in one cycle (the last backstop before the bus) and, whenever there is no motion, holds: an enabled drive keeps its
last target (never chase a possibly glitched measurement), a drive that is not enabled tracks its actual position
so that enabling starts there; no feed-forward while holding.
"""
from __future__ import annotations

import numpy as np

from . import cia402 as ds
from .config import DriveConfig
from .cycle import CycleCommand
from .process_image import ProcessImage
from .units import AxisScaling


class CommandGate:
    """The last valid command of ``cfg.n`` drives [m, m/s, N] and its way into the process image."""

    def __init__(self, cfg: DriveConfig, names: list[str]) -> None:
        self.cfg = cfg
        self.names = names
        z = np.zeros(cfg.n)
        self.position = z.copy()
        self.velocity = z.copy()
        self.force = z.copy()
        self.have_command = False             # a valid command arrived since the master started

    def take(self, cmd: CycleCommand) -> str | None:
        """Keep ``cmd`` when it is valid; else the reason (the last valid command stays)."""
        n = self.cfg.n
        try:
            pos = np.asarray(cmd.position, dtype=float).reshape(n)
            vel = np.zeros(n) if cmd.velocity is None else np.asarray(cmd.velocity, dtype=float).reshape(n)
            frc = np.zeros(n) if cmd.force is None else np.asarray(cmd.force, dtype=float).reshape(n)
            if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel)) and np.all(np.isfinite(frc))):
                raise ValueError("non-finite value")
        except (ValueError, TypeError) as e:
            return str(e)
        self.position, self.velocity, self.force = pos, vel, frc
        self.have_command = True
        return None

    def write(self, img: ProcessImage, sc: AxisScaling, motion: bool) -> str | None:
        """Targets and feed-forward of the next RPDOs: the command when ``motion``, else hold. Returns the fault
        text when the step backstop refused the command (and held instead)."""
        cfg = self.cfg
        refused = None
        if motion:
            pos = np.clip(self.position, cfg.position_min, cfg.position_max)
            tgt = sc.position_to_inc(pos)
            step = np.abs(tgt - img.sent) / np.abs(sc.inc_per_m)
            lim = cfg.max_command_step_factor * cfg.max_velocity * cfg.cycle_period
            if np.any(step > lim):
                k = int(np.argmax(step - lim))
                refused = (f"{self.names[k]}: command step {step[k] * 1e3:.2f} mm > "
                           f"{lim[k] * 1e3:.2f} mm per cycle (start from the feedback position)")
                motion = False
        if motion:
            img.tgt[:] = tgt
            img.vel_off[:] = sc.velocity_to_inc(np.clip(self.velocity, -cfg.max_velocity, cfg.max_velocity))
            img.trq_off[:] = sc.force_to_permille(np.clip(self.force, -cfg.max_force, cfg.max_force))
        else:
            oe = np.array([s == ds.OPERATION_ENABLED for s in img.state])
            img.tgt[:] = np.where(oe, img.sent, img.pos)
            img.vel_off[:] = 0
            img.trq_off[:] = 0
        return refused
