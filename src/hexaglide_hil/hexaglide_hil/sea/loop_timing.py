"""Delays of the closed HIL loop for its linear analysis (:mod:`.loop_analysis`; docs/sea_model.md derives each
default), from the stand-in rig's timing (:class:`.loop_sim.RigTiming`) or the config files."""
from __future__ import annotations

from dataclasses import dataclass, replace

from .sea_model_config import SeaModelConfig

__all__ = ["LoopTiming", "default_timing"]


@dataclass
class LoopTiming:
    """Delays of the loop, model-scale seconds (docs/sea_model.md derives each default)."""

    info_delay: float = 0.008       # age of the model state in the executed command: publish period / 2 + DDS
                                    # transport + SYNC period / 2
    servo_lag: float = 0.0045       # rig's physical state behind the command stamp: one SYNC (drive interpolation)
                                    # + the servo's residual lag
    balance_delay: float = 0.002    # balance sample older than its header stamp (signal conditioning)
    wrench_delay: float = 0.010     # balance stamp -> model input: DDS + wrench period / 2 + wait for the command
    comp_shift: float | None = None   # command shift of the compensation; None = servo_lag + balance_delay (measured)
    prediction: float | None = None   # prediction horizon D; None = ideal (measured): the rig leads the model by
                                      # what the aero signal needs to come back (servo - lead + balance + wrench +
                                      # filter delay)
    command_lead: float = 0.0035    # controller samples the setpoint this far ahead (config/controller.yaml)
    command_period: float = 0.02    # the compensation interpolates the controller's command stream sampled this
                                    # often (controller publish_rate 50 Hz); 0 = exact
    prediction_offset: float = 0.0  # added to the measured prediction (sea model prediction.delay_offset)

    @property
    def loop_delay(self) -> float:
        """True delay model state -> rig -> balance -> model input (without the filter) [s]."""
        return self.info_delay + self.servo_lag + self.balance_delay + self.wrench_delay

    def resolved(self, filter_delay: float) -> "LoopTiming":
        """The same timing with ``comp_shift`` and ``prediction`` filled in as measured."""
        cs = self.servo_lag + self.balance_delay if self.comp_shift is None else self.comp_shift
        d = (self.servo_lag - self.command_lead + self.balance_delay + self.wrench_delay + filter_delay
             + self.prediction_offset if self.prediction is None else self.prediction)
        return replace(self, comp_shift=cs, prediction=max(d, 0.0))

    def scaled(self, factor: float, filter_delay: float, frozen: bool) -> "LoopTiming":
        """True delays x ``factor``; the compensation's shift and the prediction stay at their nominal values
        (``frozen``: an unmeasured delay) or follow (measured)."""
        nominal = self.resolved(filter_delay)
        out = replace(self, info_delay=self.info_delay * factor, servo_lag=self.servo_lag * factor,
                      balance_delay=self.balance_delay * factor, wrench_delay=self.wrench_delay * factor)
        if frozen:
            return replace(out, comp_shift=nominal.comp_shift, prediction=nominal.prediction)
        return out.resolved(filter_delay)

    @classmethod
    def from_rig(cls, rig) -> "LoopTiming":
        """The analysis' delays of a stand-in rig's timing (loop_sim.RigTiming): the setpoint's age at the executed
        command = half a publish period + DDS + half a SYNC; the balance sample reaches the model after DDS, half a
        wrench period (hold) and the wait for the 50 Hz command that covers it."""
        wait = max(0.0, 0.5 / rig.command_rate - (rig.servo_lag + rig.balance_delay)) + rig.command_transport
        return cls(info_delay=0.5 / rig.publish_rate + rig.sp_transport + 0.5 * rig.sync_period,
                   servo_lag=rig.servo_lag, balance_delay=rig.balance_delay,
                   wrench_delay=rig.wrench_transport + 0.5 / rig.wrench_rate + wait, command_lead=rig.command_lead,
                   command_period=1.0 / rig.command_rate)


def default_timing(profile: str = "rig", sea_cfg: SeaModelConfig | None = None, publish_rate: float = 100.0
                   ) -> LoopTiming:
    """The loop delays of a configuration, derived from the config files (loop_sim.RigTiming.from_config;
    docs/sea_model.md, timing table). ``profile``: ``rig`` (the rig's SYNC, a real balance) or ``session`` (the
    simulated session: session.yaml's drive overrides, the mock balance, a loaded machine's DDS); the prediction
    offset from ``sea_cfg`` (default: config/sea_model.yaml)."""
    from .loop_sim import RigTiming
    from .sea_model_config import load_sea_config
    cfg = sea_cfg if sea_cfg is not None else load_sea_config()
    return replace(LoopTiming.from_rig(RigTiming.from_config(profile, publish_rate=publish_rate)),
                   prediction_offset=cfg.delay_offset)
