"""Wave excitation of the sea model's floater (no ROS): the configured sea (none, regular, JONSWAP) as wave
components, their excitation force through the floater's excitation coefficients, and the elevation, both with the
cosine ramp-in (docs/sea_model.md)."""
from __future__ import annotations

import numpy as np

from . import waves
from .floater import FloaterParams
from .sea_model_config import SeaModelConfig
from .setpoint_shapes import scalar_cosine_ramp

__all__ = ["WaveExcitation"]


class WaveExcitation:
    """F_exc(t) and eta(t) of the configured sea, full scale (time in full-scale seconds)."""

    #: the sequential phasors are recomputed exactly this often (rounding of the complex products)
    RESYNC_STEPS = 2000

    def __init__(self, cfg: SeaModelConfig, params: FloaterParams):
        self.cfg = cfg
        self._ph_t: float | None = None
        self._ph = None
        self._ph_n = 0
        depth = params.water_depth
        if cfg.wave_kind == "none":
            self.components = None
            self._exc_c = np.zeros((6, 0), dtype=complex)
            self._exc_w = np.zeros(0)
            return
        if cfg.wave_kind == "regular":
            comps = waves.regular_component(cfg.wave_height, cfg.wave_period, 0.0, depth=depth, g=params.g)
        else:
            gamma = cfg.wave_gamma or None
            comps = waves.wave_components(lambda f: waves.jonswap_spectrum(f, cfg.wave_hs, cfg.wave_tp, gamma),
                                          cfg.wave_f_min, cfg.wave_f_max, cfg.wave_components, seed=cfg.wave_seed,
                                          depth=depth, g=params.g)
        self.components = comps
        x = params.excitation_at(comps.omega)
        self._exc_c = x * (comps.amplitude * np.exp(1j * comps.phase))
        self._exc_w = comps.omega
        self._ph_rot = np.exp(1j * self._exc_w * cfg.dt_full)

    def at(self, t_full) -> np.ndarray:
        """Excitation (6,) (or (..., 6)) at full-scale time(s), with the cosine ramp."""
        if self._exc_w.size == 0:
            return np.zeros(np.shape(t_full) + (6,))
        if isinstance(t_full, float):
            f = (self._exc_c @ np.exp(1j * self._exc_w * t_full)).real
            return f * scalar_cosine_ramp(t_full, self.cfg.wave_ramp_time)
        t_full = np.asarray(t_full, dtype=float)
        e = np.exp(1j * np.multiply.outer(t_full, self._exc_w))
        f = (e @ self._exc_c.T).real
        r = waves.cosine_ramp(t_full, self.cfg.wave_ramp_time)
        return f * np.asarray(r)[..., None]

    def step(self, t_full: float) -> np.ndarray:
        """:meth:`at` for the sequential real-time steps: the phasors advance by one complex product per step
        (e^{i w (t + dt)} = e^{i w t} e^{i w dt}), recomputed exactly every RESYNC_STEPS steps or on a time jump."""
        if self._exc_w.size == 0:
            return np.zeros(6)
        dtf = self.cfg.dt_full
        if (self._ph_t is not None and abs(t_full - self._ph_t - dtf) < 1e-9 * max(1.0, t_full)
                and self._ph_n < self.RESYNC_STEPS):
            self._ph = self._ph * self._ph_rot
            self._ph_n += 1
        else:
            self._ph = np.exp(1j * self._exc_w * t_full)
            self._ph_n = 0
        self._ph_t = t_full
        return (self._exc_c @ self._ph).real * scalar_cosine_ramp(t_full, self.cfg.wave_ramp_time)

    def elevation(self, t_full: float) -> float:
        """Wave elevation at the reference point [m, full scale] (ramped like the excitation)."""
        if self.components is None:
            return 0.0
        return float(self.components.elevation(t_full) * waves.cosine_ramp(t_full, self.cfg.wave_ramp_time))
