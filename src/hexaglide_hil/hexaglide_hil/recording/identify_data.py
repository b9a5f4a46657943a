"""The data `identify` works on, from a recorded session: slider states and forces, commands, the balance wrench and
(when recorded) the carriage-side positions, on one uniform time grid, smoothed and differentiated alike.

Read with :func:`~.session_data.load_session` (sliders/state: the carriage estimate lambda = motor side - F / k_c,
its velocity and the measured motor force ("torque actual" in N), each record the drives' state at the previous
SYNC, so put one period before its stamp; sliders/command: the motor-side command and the
commanded velocity; balance/wrench) plus ``/hexaglide/mock/joint_states`` (a carriage-side measurement: the mock's
true carriage; on the rig a linear scale on the carriage would publish it). Only the samples while the controller
tracked are used. Every signal is resampled onto the grid of the median slider-state interval and filtered with
the same zero-phase low-pass (:func:`lowpass`: flat to ``f_pass``, a cosine taper to ``f_stop``, derivatives
in the frequency domain), so the filter cancels in tau = Y pi. The excitation (1.8 Hz at most) passes; the
mechanism's 5-10 Hz vibration under the servo loops (measured in the forces and the balance alike) does not.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .bagio import BagError
from .session_data import T_CMD, T_STATE, T_WRENCH, load_session

T_CARRIAGE = "/hexaglide/mock/joint_states"
REQUIRED = (T_STATE, T_CMD, T_WRENCH)


class IdentifyError(ValueError):
    """A bag `identify` cannot use; the message is the one line the user sees."""


@dataclass
class Series:
    """Uniform grid t (N,) and the filtered signals on it."""

    t: np.ndarray
    lam: np.ndarray            # (N, 6) carriage: measured carriage side, else motor side - F / k_c [m]
    lamd: np.ndarray
    lamdd: np.ndarray
    force: np.ndarray          # (N, 6) measured motor force [N]
    motor: np.ndarray          # (N, 6) motor-side position lambda + F / k_c [m]
    wrench: np.ndarray         # (N, 6) balance, platform axes, moment about the TCP [N, N m]
    wrench_shift: float        # [s] the balance samples were read this much later than the slider grid
    sync_period: float         # [s] SYNC period of the session (controller: timing period_ms)
    raw: dict = field(default_factory=dict)    # unfiltered series for the lag and belt estimates


def _tracking_window(s) -> tuple[float, float]:
    """(start, end) [bag s]: from the first to the last sample in the controller state 'tracking' (a stall and its
    soft start in between are still the drives moving the mechanism: the model holds there too)."""
    if s.error is None or not s.error_states or not any(st == "tracking" for st in s.error_states):
        return float(s.state.t[0]), float(s.state.t[-1])
    on = np.flatnonzero([st == "tracking" for st in s.error_states])
    return float(s.error[0][on[0]]), float(s.error[0][on[-1]])


def _sync_period(s, default: float) -> float:
    for _, kv in reversed(s.timing):
        try:
            return float(kv["period_ms"]) * 1e-3
        except (KeyError, ValueError):
            continue
    return default


def read_carriage(bag: str | Path) -> tuple[np.ndarray, np.ndarray] | None:
    """(t (N,), lambda (N, 6)) of the carriage-side topic, bag-relative seconds; None when not recorded."""
    from .bagread import open_bag
    from .session_data import _deserializer, _time
    reader = open_bag(bag)
    try:
        conns = [c for c in reader.connections if c.topic == T_CARRIAGE]
        if not conns:
            return None
        deser = _deserializer(reader)
        rows = []
        for conn, log_ns, raw in reader.messages(connections=conns):
            msg = deser(raw, conn.msgtype)
            if len(msg.position) >= 6:
                rows.append([_time(msg.header, log_ns, reader.start_time), *list(msg.position)[:6]])
    finally:
        reader.close()
    if len(rows) < 10:
        return None
    a = np.asarray(rows, float)
    a = a[np.argsort(a[:, 0], kind="stable")]
    return a[:, 0], a[:, 1:7]


def lowpass(y: np.ndarray, h: float, f_pass: float = 2.5, f_stop: float = 4.0) -> tuple[np.ndarray, ...]:
    """Zero-phase low-pass of uniformly sampled columns y (N, m) with its first and second derivative: FFT of the
    mirrored signal, gain 1 below ``f_pass``, cosine taper to 0 at ``f_stop``, derivatives by (i 2 pi f)^k."""
    y = np.asarray(y, dtype=float)
    ext = np.concatenate([y[::-1], y, y[::-1]], axis=0)
    f = np.fft.rfftfreq(ext.shape[0], h)
    gain = np.clip((f_stop - f) / (f_stop - f_pass), 0.0, 1.0)
    gain = 0.5 - 0.5 * np.cos(np.pi * gain)
    spec = np.fft.rfft(ext, axis=0) * gain[:, None]
    n = y.shape[0]
    iw = (2j * np.pi * f)[:, None]
    return tuple(np.fft.irfft(spec * iw ** k, ext.shape[0], axis=0)[n:2 * n] for k in range(3))


def load(bag: str | Path, belt_stiffness: float, min_duration: float = 20.0, f_pass: float = 2.0,
         f_stop: float = 3.0, default_period: float = 0.004, trim: float = 1.5, use_carriage: bool = True) -> Series:
    """The series of ``bag`` (module docstring); ``belt_stiffness`` is the controller's k_c of the session (its
    lambda = motor side - F / k_c). Raises :class:`IdentifyError` with one line for a bag it cannot use."""
    try:
        s = load_session(bag, progress=False)
    except BagError as exc:
        raise IdentifyError(str(exc)) from None
    missing = [t for t in REQUIRED if t in s.missing or not s.topics.get(t, ("", 0))[1]]
    if missing or s.state is None or s.command is None or s.wrench is None:
        raise IdentifyError(f"{bag}: missing topics {', '.join(missing or list(REQUIRED))} (record a session with "
                            f"hil_session or the recorder running)")
    if s.wrong_type:
        raise IdentifyError(f"{bag}: {s.wrong_type[0]}")
    t0, t1 = _tracking_window(s)
    if t1 - t0 < min_duration:
        raise IdentifyError(f"{bag}: too short: {t1 - t0:.1f} s of tracking, identify needs at least "
                            f"{min_duration:.0f} s (run the identification excitation for 60 s)")
    st, cm = s.state, s.command
    keep = (st.t >= t0) & (st.t <= t1) & np.all(np.isfinite(st.position) & np.isfinite(st.effort), axis=1)
    ts_rec, lam, force = st.t[keep], st.position[keep], st.effort[keep]
    # a record's feedback (synchronous TPDOs) is the drives' state at the PREVIOUS SYNC: its physical time is one
    # period before the record's stamp. The series are put on that time, so that the motor force lines up with a
    # carriage-side position and the balance, which are stamped with their own sample times
    period = _sync_period(s, default_period)
    ts = ts_rec - period
    h = float(np.median(np.diff(ts)))
    grid = np.arange(ts[0], ts[-1], h)
    cut = slice(int(round(trim / h)), grid.size - int(round(trim / h)))    # the filter's edge transients

    def resample(t: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.stack([np.interp(grid, t, y[:, j]) for j in range(y.shape[1])], -1)

    def smooth(y: np.ndarray) -> tuple[np.ndarray, ...]:
        return tuple(a[cut] for a in lowpass(y, h, f_pass, f_stop))

    # the motor side is what the encoder measures (lambda + F / k_c undoes the controller's belt correction); the
    # measured force is noisy (the velocity loop against the belt mode), so the carriage is the smooth motor side
    # minus the smoothed force over the belt stiffness
    k = belt_stiffness if belt_stiffness > 0 else np.inf
    xm_f, xmd_f, xmdd_f = smooth(resample(ts, lam + force / k))
    force_f, forced_f, forcedd_f = smooth(resample(ts, force))
    lam_f, lamd_f, lamdd_f = xm_f - force_f / k, xmd_f - forced_f / k, xmdd_f - forcedd_f / k
    carriage = read_carriage(bag)
    if carriage is not None and use_carriage:
        # a carriage-side measurement: the mechanism (and the balance) move with the carriage, not with the
        # motor side, and the two differ by the belt's dynamics in the pass band
        tc, lc = carriage
        lam_f, lamd_f, lamdd_f = smooth(resample(tc, lc))
    tw, w = s.wrench
    w = _platform_wrench(w, s.wrench_frame, tw, ts, lam)
    shift = 0.0
    wrench_u = resample(tw, w)
    cm_keep = (cm.t >= t0 - 1.0) & (cm.t <= t1 + 1.0) & np.all(np.isfinite(cm.position), axis=1)
    # feedback gaps: deadlines the real-time cycle dropped (a stall of the machine). The controller's generator then
    # chases its target jerk-limited for ~0.5 s: a transient far above the pass band that the regressor, nonlinear
    # in the state, does not filter like the measurements; the fit leaves out the rows around each gap
    gaps = ts[1:][np.diff(ts) > 1.5 * max(period, h)]       # h: the records' own interval (decimated bags)
    raw = {"t": ts_rec, "t_state": ts, "gaps": gaps, "lam": lam, "force": force, "motor": lam + force / k,
           "cmd_t": cm.t[cm_keep], "cmd": cm.position[cm_keep], "cmd_v": cm.velocity[cm_keep],
           "wrench_t": tw, "wrench": w, "carriage": carriage, "window": (t0, t1), "grid": grid, "cut": cut, "h": h,
           "f_pass": f_pass, "f_stop": f_stop}
    motor = xm_f
    if np.ptp(lam_f, axis=0).max() < 1e-3:
        raise IdentifyError(f"{bag}: not exciting: the sliders moved {np.ptp(lam_f, axis=0).max() * 1e3:.2f} mm at "
                            f"most while tracking (run the identification excitation: sea_state source "
                            f"identification)")
    return Series(grid[cut], lam_f, lamd_f, lamdd_f, force_f, motor, smooth(wrench_u)[0], shift, period, raw)


def _platform_wrench(w: np.ndarray, frame: str, tw: np.ndarray, ts: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """The balance in platform axes about the TCP. A ``hexaglide_base`` wrench (moment about the base origin, base
    axes) needs the platform pose: the orientation and TCP are taken from the FK of the sliders at its stamps."""
    if frame != "hexaglide_base":
        return np.asarray(w, float)
    from hexaglide_kinematics import load_robot
    from hexaglide_kinematics import rotations as rot
    robot = load_robot()
    lam_w = np.stack([np.interp(tw, ts, lam[:, j]) for j in range(6)], -1)
    pose = robot.fk(lam_w)
    R = rot.rpy_to_matrix(pose[:, 3:6])
    f, m = w[:, 0:3], w[:, 3:6] - np.cross(pose[:, 0:3], w[:, 0:3])
    return np.concatenate([np.einsum("nji,nj->ni", R, f), np.einsum("nji,nj->ni", R, m)], -1)
