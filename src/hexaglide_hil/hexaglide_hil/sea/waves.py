"""Wave library: JONSWAP spectrum, random-phase components, dispersion, cosine ramp, Froude scaling.

Plain numpy, no ROS (docs/CONTRACTS.md, "Wave library"); used by the ``sea_state`` setpoint sources and the HIL
sea model. Conventions (docs/sea_states.md, "Waves"):

* JONSWAP as coded in OpenFAST (modules/seastate/src/Waves.f90, IEC 61400-3 form)::

      S(f) = C 0.3125 Hs^2 fp^4 f^-5 exp(-1.25 (fp/f)^4) gamma^alpha,   C = 1 - 0.287 ln(gamma),
      alpha = exp(-0.5 ((f Tp - 1) / sigma)^2),  sigma = 0.07 (f <= fp) or 0.09 (f > fp),

  in m^2/Hz; S(omega) = S(f) / (2 pi). Default gamma from Tp/sqrt(Hs) (IEC 61400-3): <= 3.6 -> 5, >= 5 -> 1,
  otherwise exp(5.75 - 1.15 Tp/sqrt(Hs)).
* Irregular elevation ``eta(t, x) = sum_i a_i cos(omega_i t - k_i x + phi_i)`` with ``a_i = sqrt(2 S(f_i) df)``
  (= H_i / 2), phases uniform on [0, 2 pi) from a seeded generator, k from ``k tanh(k h) = omega^2 / g``.
* Cosine ramp ``r(t) = (1 - cos(pi t / T_ramp)) / 2`` on [0, T_ramp] (WEC-Sim), 1 afterwards.
* Froude scaling at length scale 1:n (``scale = n``, e.g. 75): model = full * n^-e, e per quantity below.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

G = 9.80665  # standard gravity [m/s^2]

__all__ = ["G", "jonswap_spectrum", "default_gamma", "WaveComponents", "wave_components", "wavenumber",
           "cosine_ramp", "cosine_ramp_derivs", "froude_scale", "FROUDE_EXPONENTS", "spectral_moment",
           "hs_from_components", "regular_component"]


# ------------------------------------------------------------------------------------------------- spectrum
def default_gamma(hs: float, tp: float) -> float:
    """IEC 61400-3 / OpenFAST default peak-shape parameter from Tp / sqrt(Hs) (s / sqrt(m))."""
    if not (hs > 0 and tp > 0):
        raise ValueError(f"default_gamma: expected hs > 0 and tp > 0, got hs={hs}, tp={tp}")
    r = tp / math.sqrt(hs)
    if r <= 3.6:
        return 5.0
    if r >= 5.0:
        return 1.0
    return math.exp(5.75 - 1.15 * r)


def jonswap_spectrum(f, hs: float, tp: float, gamma: float | None = None) -> np.ndarray:
    """JONSWAP one-sided variance density S(f) [m^2/Hz] (OpenFAST form, see module doc). f in Hz (>= 0)."""
    if not (hs > 0 and math.isfinite(hs)):
        raise ValueError(f"jonswap_spectrum: hs: expected a finite number > 0 m, got {hs}")
    if not (tp > 0 and math.isfinite(tp)):
        raise ValueError(f"jonswap_spectrum: tp: expected a finite number > 0 s, got {tp}")
    if gamma is None:
        gamma = default_gamma(hs, tp)
    if not (1.0 <= gamma <= 20.0):
        raise ValueError(f"jonswap_spectrum: gamma: expected a number in [1, 20], got {gamma}")
    f = np.asarray(f, dtype=float)
    fp = 1.0 / tp
    out = np.zeros_like(f)
    pos = f > 0
    fx = f[pos]
    sigma = np.where(fx <= fp, 0.07, 0.09)
    alpha = np.exp(-0.5 * ((fx * tp - 1.0) / sigma) ** 2)
    c = 1.0 - 0.287 * math.log(gamma)
    out[pos] = c * 0.3125 * hs ** 2 * fp ** 4 * fx ** -5 * np.exp(-1.25 * (fp / fx) ** 4) * gamma ** alpha
    return out


def spectral_moment(f, s, order: int = 0) -> float:
    """m_n = integral f^n S(f) df by the trapezoidal rule (f in Hz, S in m^2/Hz)."""
    f = np.asarray(f, dtype=float)
    s = np.asarray(s, dtype=float)
    y = f ** order * s
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(f)))


# ------------------------------------------------------------------------------------------------- dispersion
def wavenumber(omega, depth: float | None = None, g: float = G) -> np.ndarray:
    """Wavenumber k [rad/m] solving k tanh(k h) = omega^2 / g (Newton, ~1e-12 relative).

    ``depth`` None or inf -> deep water, k = omega^2 / g.
    """
    w = np.abs(np.asarray(omega, dtype=float))
    k_deep = w * w / g
    if depth is None or not math.isfinite(depth):
        return k_deep
    if depth <= 0:
        raise ValueError(f"wavenumber: depth: expected > 0 m (or None/inf for deep water), got {depth}")
    h = float(depth)
    # Eckart's approximation as the starting point; Newton converges in a few iterations from it
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(w > 0, k_deep / np.sqrt(np.tanh(k_deep * h)), 0.0)
        for _ in range(50):
            kh = k * h
            th = np.tanh(kh)
            fval = k * th - k_deep
            dfdk = th + kh * (1.0 - th * th)
            step = np.where(w > 0, fval / np.where(dfdk > 0, dfdk, 1.0), 0.0)
            k = k - step
            if np.all(np.abs(step) <= 1e-13 * np.maximum(k, 1e-300)):
                break
    return np.where(w > 0, k, 0.0)


# ------------------------------------------------------------------------------------------------- components
@dataclass(frozen=True)
class WaveComponents:
    """Discrete wave components: eta(t, x) = sum a_i cos(omega_i t - k_i x + phase_i)."""

    freq_hz: np.ndarray    # (n,) [Hz]
    omega: np.ndarray      # (n,) [rad/s]
    amplitude: np.ndarray  # (n,) a_i = H_i / 2 [m]
    phase: np.ndarray      # (n,) [rad]
    k: np.ndarray          # (n,) [rad/m]
    df: np.ndarray         # (n,) bin width [Hz] (0 for a regular wave)

    @property
    def n(self) -> int:
        return int(self.freq_hz.size)

    def elevation(self, t, x: float = 0.0, deriv: int = 0) -> np.ndarray:
        """eta (deriv 0), d eta/dt (1) or d2 eta/dt2 (2) at times t (any shape) and position x [m]."""
        t = np.asarray(t, dtype=float)
        arg = np.multiply.outer(t, self.omega) - self.k * x + self.phase
        if deriv == 0:
            terms = self.amplitude * np.cos(arg)
        elif deriv == 1:
            terms = -self.amplitude * self.omega * np.sin(arg)
        elif deriv == 2:
            terms = -self.amplitude * self.omega ** 2 * np.cos(arg)
        else:
            raise ValueError(f"elevation: deriv: expected 0, 1 or 2, got {deriv}")
        return terms.sum(axis=-1)

    def scaled(self, scale: float) -> "WaveComponents":
        """The same sea at model scale 1:scale (Froude): lengths / n, frequencies * sqrt(n), k * n."""
        return WaveComponents(freq_hz=froude_scale(self.freq_hz, "frequency", scale),
                              omega=froude_scale(self.omega, "frequency", scale),
                              amplitude=froude_scale(self.amplitude, "length", scale),
                              phase=self.phase.copy(),
                              k=froude_scale(self.k, "wavenumber", scale),
                              df=froude_scale(self.df, "frequency", scale))


def wave_components(spectrum: Callable[[np.ndarray], np.ndarray], f_min: float, f_max: float, n: int,
                    seed: int | None = 0, depth: float | None = None, g: float = G) -> WaveComponents:
    """Random-phase components of a one-sided spectrum S(f) [m^2/Hz] on n equal bins of [f_min, f_max] Hz.

    Component i sits at the bin centre f_i = f_min + (i + 1/2) df with amplitude sqrt(2 S(f_i) df) and a phase
    uniform on [0, 2 pi) from ``numpy.random.default_rng(seed)``. Component frequencies differ by multiples of df,
    so the record's statistics (envelope) repeat after 1/df seconds: choose n so 1/df exceeds the run duration.
    """
    if not (0 < f_min < f_max) or not math.isfinite(f_max):
        raise ValueError(f"wave_components: expected 0 < f_min < f_max (finite), got f_min={f_min}, f_max={f_max}")
    if int(n) != n or n < 1:
        raise ValueError(f"wave_components: n: expected an integer >= 1, got {n}")
    n = int(n)
    df = (f_max - f_min) / n
    f = f_min + (np.arange(n) + 0.5) * df
    s = np.asarray(spectrum(f), dtype=float)
    if s.shape != f.shape or not np.all(np.isfinite(s)) or np.any(s < 0):
        raise ValueError("wave_components: spectrum(f) must return finite values >= 0, one per frequency")
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.0, 2.0 * math.pi, n)
    omega = 2.0 * math.pi * f
    return WaveComponents(freq_hz=f, omega=omega, amplitude=np.sqrt(2.0 * s * df), phase=phase,
                          k=wavenumber(omega, depth, g), df=np.full(n, df))


def regular_component(height: float, period: float, phase: float = 0.0, depth: float | None = None,
                      g: float = G) -> WaveComponents:
    """A single regular (Airy) wave of height H (crest to trough) [m] and period T [s]."""
    if not (height >= 0 and period > 0):
        raise ValueError(f"regular_component: expected height >= 0 m and period > 0 s, got {height}, {period}")
    f = np.array([1.0 / period])
    omega = 2.0 * math.pi * f
    return WaveComponents(freq_hz=f, omega=omega, amplitude=np.array([0.5 * height]), phase=np.array([phase]),
                          k=wavenumber(omega, depth, g), df=np.zeros(1))


def hs_from_components(c: WaveComponents) -> float:
    """Significant wave height 4 sqrt(m0) of the discretised sea, m0 = sum a_i^2 / 2."""
    return 4.0 * math.sqrt(0.5 * float(np.sum(c.amplitude ** 2)))


# ------------------------------------------------------------------------------------------------- ramp
def cosine_ramp(t, t_ramp: float) -> np.ndarray:
    """(1 - cos(pi t / T)) / 2 on [0, T], 0 before, 1 after (T <= 0: a step at t = 0)."""
    return cosine_ramp_derivs(t, t_ramp)[0]


def cosine_ramp_derivs(t, t_ramp: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ramp value and its first and second time derivatives at t."""
    t = np.asarray(t, dtype=float)
    if t_ramp <= 0:
        r = (t >= 0).astype(float)
        return r, np.zeros_like(t), np.zeros_like(t)
    inside = (t > 0) & (t < t_ramp)
    w = math.pi / t_ramp
    r = np.where(t >= t_ramp, 1.0, np.where(inside, 0.5 * (1.0 - np.cos(w * t)), 0.0))
    rd = np.where(inside, 0.5 * w * np.sin(w * t), 0.0)
    rdd = np.where(inside, 0.5 * w * w * np.cos(w * t), 0.0)
    return r, rd, rdd


# ------------------------------------------------------------------------------------------------- Froude
#: model = full * scale ** -exponent at length scale 1:scale (same gravity and fluid density).
FROUDE_EXPONENTS: dict[str, float] = {
    "length": 1.0, "time": 0.5, "frequency": -0.5, "velocity": 0.5, "acceleration": 0.0,
    "mass": 3.0, "force": 3.0, "moment": 4.0, "inertia": 5.0, "angle": 0.0,
    "angular_velocity": -0.5, "angular_acceleration": -1.0, "power": 3.5, "pressure": 1.0,
    "wavenumber": -1.0, "spectral_density": 2.5,            # S(f) [m^2/Hz] = length^2 * time
    "linear_stiffness": 2.0, "rotational_stiffness": 4.0,   # N/m, N m/rad
    "linear_damping": 2.5, "rotational_damping": 4.5,       # N s/m, N m s/rad
    "rao_translation": 0.0, "rao_rotation": -1.0,           # m/m, rad/m
}


def froude_scale(value, quantity: str, scale: float, inverse: bool = False):
    """Full scale -> model scale at length scale 1:``scale`` (``inverse=True``: model -> full scale).

    ``quantity`` is one of :data:`FROUDE_EXPONENTS` (length, time, frequency, velocity, acceleration, mass, force,
    moment, inertia, angle, ...). Example: a 10 s sea period at 1:75 -> 10 / sqrt(75) = 1.155 s.
    """
    if quantity not in FROUDE_EXPONENTS:
        raise ValueError(f"froude_scale: quantity: expected one of {sorted(FROUDE_EXPONENTS)}, got {quantity!r}")
    if not (scale > 0 and math.isfinite(scale)):
        raise ValueError(f"froude_scale: scale: expected a finite number > 0 (1:scale), got {scale}")
    e = FROUDE_EXPONENTS[quantity]
    factor = scale ** (e if inverse else -e)
    if isinstance(value, (int, float)):
        return float(value) * factor
    return np.asarray(value, dtype=float) * factor
