"""The closed-loop part of a HIL session's summary (``--mode closed_loop``): the loop's state, told truthfully, and
the HIL-against-offline fidelity table.

:func:`closed_loop_summary` takes what the session collects -- the last key/values of the sea model's status on
/diagnostics (``hexaglide/sea_model``, or ``sea_model: <task>`` statuses merged) and the recorded platform poses
(``platform/pose``: times [s] and rig poses (N, 6)) -- and returns the text lines and a dict (for ``--stats-json``):

* how long the loop was closed and open (model time), how often it opened and why (the sea model's ``LoopStatus``
  keys, docs/sea_model.md "Diagnostics"), whether it is closed now, the sea model's mode (a safe stop and its
  reason), the supervisor's state and reason and the largest predicted slider force against ``drives.max_force``;
* the HIL against the offline truth (:class:`hexaglide_hil.sea.loop_sim.OfflineTruth`: the same sea, seed, floater
  and rotor-thrust model in numpy, no rig) with :func:`hexaglide_hil.sea.motion_stats.compare_motion`: surge, heave and
  pitch standard deviation (within 5 %), spectral peak frequency (within 2 %), mean offset.

Also a command line over a recorded bag (no ROS needed)::

    python -m hexaglide_hil.bringup.closed_loop_summary bags/hil_<time> [--skip 60] [--set waves.hs=4] [--json out.json]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any, Mapping, Sequence

import numpy as np

#: the status names the sea model publishes (the current one and the one of the ROS 2 rework, docs/sea_model.md)
SEA_STATUS_NAMES = ("hexaglide/sea_model", "sea_model: model", "sea_model: loop", "sea_model: supervisor")


def _f(kv: Mapping[str, str], key: str, default: float = math.nan) -> float:
    try:
        return float(kv.get(key, default))
    except (TypeError, ValueError):
        return default


def loop_state_lines(diag: Mapping[str, str] | None) -> tuple[list[str], dict[str, Any]]:
    """The closed-loop account from the sea model's status key/values: (text lines, dict)."""
    kv = dict(diag or {})
    if not kv:
        return (["Closed loop: no sea model status received (was the sea_model running?) -- loop state unknown"],
                {"loop_state": "unknown"})
    closed, opened = _f(kv, "loop_closed_s", 0.0), _f(kv, "loop_open_s", 0.0)
    total = closed + opened
    frac = _f(kv, "loop_closed_fraction", closed / total if total > 0 else math.nan)
    openings = int(_f(kv, "loop_openings", 0.0))
    state = kv.get("loop_state", "unknown")
    mode, reason = kv.get("mode", "?"), kv.get("reason", "")
    out = {
        "loop_state": state, "loop_closed_s": closed, "loop_open_s": opened, "loop_closed_fraction": frac,
        "loop_openings": openings, "loop_open_reason": kv.get("loop_open_reason", ""),
        "loop_open_now": kv.get("loop_open_now", ""), "loop_first_closed_s": _f(kv, "loop_first_closed_s"),
        "mode": mode, "stop_reason": reason, "supervisor_state": kv.get("supervisor_state", "?"),
        "supervisor_reason": kv.get("supervisor_reason", ""),
        "supervisor_damping_events": kv.get("supervisor_damping_events", ""),
        "predicted_force_ratio_max": _f(kv, "predicted_force_ratio_max"),
        "model_time_s": _f(kv, "model_time"), "aero_clipped": int(_f(kv, "aero_clipped", 0.0)),
        "wrench_samples": int(_f(kv, "wrench_samples", 0.0)), "delay_compensation_s": _f(kv, "delay_compensation"),
        "loop_delay_s": _f(kv, "loop_delay_s"), "loop_delay_limit_s": _f(kv, "loop_delay_limit_s"),
    }
    if state == "waiting":
        lines = ["Closed loop: NEVER CLOSED (" + (kv.get("loop_open_now") or "no balance wrench") + ")"]
    else:
        whole = openings == 0 and state == "closed" and mode == "running"
        lines = [f"Closed loop: closed {closed:.1f} s of {total:.1f} s model time ({100 * frac:.1f} %)"
                 + (", the whole time" if whole else f", opened {openings} time(s)")]
        if openings:
            lines.append(f"  opened last because: {kv.get('loop_open_reason', '?')} (at model time "
                         f"{_f(kv, 'loop_last_change_s'):.1f} s)")
        lines.append("  now: " + ("closed" if state == "closed" else f"open ({kv.get('loop_open_now', '?')})"))
    if mode != "running":
        lines.append(f"  SEA MODEL STOPPED ({mode}): {reason}")
    sup = kv.get("supervisor_state", "?")
    lines.append(f"  supervisor: {sup}" + (f" -- {kv['supervisor_reason']}" if kv.get("supervisor_reason") else "")
                 + (f"; damping engagements per DoF {kv['supervisor_damping_events']}"
                    if kv.get("supervisor_damping_events") else ""))
    fr = out["predicted_force_ratio_max"]
    lines.append(f"  largest predicted slider force {100 * fr:.0f} % of drives.max_force" if math.isfinite(fr)
                 else "  predicted slider force: n/a")
    lines.append(f"  compensated wrench samples {out['wrench_samples']}, clipped {out['aero_clipped']}; prediction "
                 f"{1e3 * out['delay_compensation_s']:.1f} ms; measured loop delay {1e3 * out['loop_delay_s']:.1f} ms "
                 f"(analysed limit {1e3 * out['loop_delay_limit_s']:.1f} ms)")
    return lines, out


def fidelity_table(t: Sequence[float], poses: np.ndarray, *, sea_params: Mapping[str, Any] | None = None,
                   config: str = "sea_model.yaml", aero_params: Mapping[str, Any] | None = None,
                   skip: float = 60.0, offline=None, duration: float | None = None):
    """HIL against the offline truth: ``compare_motion`` of the session's platform motion (times [s] from the sea
    model's start, rig poses (N, 6)) against ``OfflineTruth`` of the same sea parameters (``sea_params`` overrides
    of ``config``, the mock's ``aero_params``), run for the session's duration unless ``offline`` (MotionStats) is
    given. Returns the ComparisonTable."""
    from hexaglide_hil.sea.loop_sim import OfflineTruth
    from hexaglide_hil.sea.motion_stats import compare_motion
    from hexaglide_hil.sea.sea_model import load_sea_config
    t = np.asarray(t, dtype=float)
    cfg = load_sea_config(config, dict(sea_params or {}))
    if offline is None:
        from hexaglide_drivers.aero_model import RotorThrustModel
        dur = float(duration if duration is not None else max(t[-1], skip + 30.0))
        offline = OfflineTruth(cfg, aero=RotorThrustModel.from_params(dict(aero_params or {}))).run(dur).stats(skip)
    # the HIL record in the sea model's time: the same skip of its ramp-ins
    keep = t >= skip
    return compare_motion(offline, t[keep], np.asarray(poses, dtype=float)[keep], cfg.mean_pose, skip=0.0)


def closed_loop_summary(diag: Mapping[str, str] | None, pose_t: Sequence[float] | None = None,
                        poses: np.ndarray | None = None, *, sea_params: Mapping[str, Any] | None = None,
                        config: str = "sea_model.yaml", aero_params: Mapping[str, Any] | None = None,
                        skip: float = 60.0, offline=None, fidelity: bool = True) -> tuple[list[str], dict[str, Any]]:
    """The closed-loop summary: (text lines, dict). ``diag``: the last key/values of the sea model's status;
    ``pose_t``: times of the platform poses in the sea model's time [s] (model time 0 = its start, see
    :func:`model_time_offset`), ``poses``: (N, 6) rig poses. The fidelity table needs more than ``skip`` + 30 s."""
    lines, out = loop_state_lines(diag)
    lines = ["== closed loop =="] + lines
    if not fidelity or pose_t is None or poses is None or len(pose_t) == 0:
        return lines, out
    t = np.asarray(pose_t, dtype=float)
    if t[-1] - max(t[0], skip) < 30.0:
        lines.append(f"HIL vs offline truth: not computed (the record ends {t[-1]:.0f} s after the sea model's start; "
                     f"needs {skip:.0f} s of ramp-in + 30 s)")
        out["fidelity"] = None
        return lines, out
    try:
        tab = fidelity_table(t, poses, sea_params=sea_params, config=config, aero_params=aero_params, skip=skip,
                             offline=offline, duration=float(t[-1]))
    except ValueError as exc:
        lines.append(f"HIL vs offline truth: not computed ({exc})")
        out["fidelity"] = None
        return lines, out
    lines += tab.lines()
    out["fidelity"] = {"rows": tab.rows(), "passed": tab.passed()}
    return lines, out


def model_time_offset(diag_stamps: Sequence[float], model_times: Sequence[float]) -> float:
    """Wall time [s] of the sea model's model time 0 from (status header stamp, ``model_time``) pairs (median)."""
    s = np.asarray(diag_stamps, dtype=float) - np.asarray(model_times, dtype=float)
    return float(np.median(s)) if s.size else math.nan


class ClosedLoopMonitor:
    """What the bring-up collects during a closed-loop session (plain values in): the sea model's statuses and the
    measured platform poses; :meth:`summary` is :func:`closed_loop_summary` on them plus the force criteria of
    issue 18 (peak slider force below ``force_fraction`` of ``drives.max_force``, the clamp never reached)."""

    def __init__(self) -> None:
        self.last: dict[str, str] = {}
        self._stamps: list[float] = []
        self._mtimes: list[float] = []
        self._pt: list[float] = []
        self._pp: list[np.ndarray] = []

    def add_status(self, stamp: float, kv: Mapping[str, str]) -> None:
        self.last.update(kv)
        try:
            mt = float(kv.get("model_time", "nan"))
        except ValueError:
            return
        if math.isfinite(mt):
            if self._mtimes and mt < self._mtimes[-1]:      # the model time restarted (sea-model reset)
                self._stamps, self._mtimes = [], []
            self._stamps.append(float(stamp))
            self._mtimes.append(mt)

    def add_pose(self, stamp: float, pose: Sequence[float]) -> None:
        self._pt.append(float(stamp))
        self._pp.append(np.asarray(pose, dtype=float))

    def poses_in_model_time(self) -> tuple[np.ndarray, np.ndarray]:
        off = model_time_offset(self._stamps, self._mtimes)
        if not self._pt or not math.isfinite(off):
            return np.zeros(0), np.zeros((0, 6))
        t = np.asarray(self._pt) - off
        keep = t >= 0
        return t[keep], np.asarray(self._pp)[keep]

    def summary(self, peak_force: Sequence[float] = (), max_force: Sequence[float] = (), force_fraction: float = 0.8,
                **kw) -> tuple[list[str], dict[str, Any]]:
        t, poses = self.poses_in_model_time()
        lines, out = closed_loop_summary(self.last or None, t, poses, **kw)
        lines[1:1] = force_lines(peak_force, max_force, force_fraction, out)
        return lines, out


def force_lines(peak_force: Sequence[float], max_force: Sequence[float], fraction: float,
                out: dict[str, Any]) -> list[str]:
    """The slider-force criteria of the closed loop: peak below ``fraction`` of the drive limit, no clamp hit (a peak
    within 0.5 % of the limit is the clamp: the mock and the drives saturate there)."""
    peak = np.asarray(peak_force, dtype=float)
    lim = np.asarray(max_force, dtype=float)
    if peak.size == 0 or lim.size != peak.size or not np.all(np.isfinite(lim)) or np.any(lim <= 0):
        out.update(peak_force_ratio=math.nan, clamp_hit=None)
        return ["  slider forces: not reported by the controller"]
    ratio = peak / lim
    worst = int(np.argmax(ratio))
    clamp = bool(np.any(ratio >= 0.995))
    out.update(peak_force_ratio=float(ratio[worst]), clamp_hit=clamp, force_ok=bool(ratio[worst] < fraction and not clamp))
    return [f"  peak slider force {100 * ratio[worst]:.1f} % of drives.max_force (slider_{worst + 1}), "
            f"{'below' if ratio[worst] < fraction else 'NOT below'} {100 * fraction:.0f} %; force clamp "
            + ("REACHED" if clamp else "not reached")]


def from_bag(bag: str) -> tuple[dict[str, str], np.ndarray, np.ndarray, dict[str, Any]]:
    """(last sea-model status key/values, pose times in model time, poses, sea model parameters) of a bag."""
    from hexaglide_hil.recording.bagread import open_bag
    from hexaglide_hil.recording.session_data import _deserializer
    from hexaglide_hil.setpoint_msgs import pose_stamped_to_pose
    reader = open_bag(bag)
    de = _deserializer(reader)
    last: dict[str, str] = {}
    stamps, mtimes, pt, pp = [], [], [], []
    for con, _t, raw in reader.messages():
        if con.topic == "/diagnostics":
            msg = de(raw, con.msgtype)
            for st in msg.status:
                if st.name in SEA_STATUS_NAMES:
                    kv = {k.key: k.value for k in st.values}
                    last.update(kv)
                    if "model_time" in kv:
                        stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
                        mtimes.append(float(kv["model_time"]))
        elif con.topic.endswith("platform/pose"):
            msg = de(raw, con.msgtype)
            pt.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
            pp.append(pose_stamped_to_pose(msg))
    # the model time restarts at a sea-model reset: the pairs after the last restart
    if mtimes:
        m = np.asarray(mtimes)
        start = int(np.nonzero(np.diff(m) < 0)[0][-1] + 1) if np.any(np.diff(m) < 0) else 0
        stamps, mtimes = stamps[start:], mtimes[start:]
    off = model_time_offset(stamps, mtimes)
    t = np.asarray(pt) - off if pt else np.zeros(0)
    keep = t >= 0
    params: dict[str, Any] = {}
    return last, t[keep], (np.asarray(pp)[keep] if pp else np.zeros((0, 6))), params


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="closed_loop_summary", description=__doc__.split("\n")[0])
    ap.add_argument("bag", help="bag directory of a closed-loop session")
    ap.add_argument("--skip", type=float, default=60.0, help="seconds of ramp-in left out of the statistics")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="sea model parameter the session ran with (as sea_state_params), e.g. waves.hs=4")
    ap.add_argument("--aero-params", default="{}", help="the mock's aero_params JSON")
    ap.add_argument("--json", default="", help="write the dict here")
    a = ap.parse_args(argv)
    import yaml
    from hexaglide_kinematics.configio import ConfigError
    try:
        sea_params = {k.strip(): yaml.safe_load(v) for k, _, v in (s.partition("=") for s in a.set)}
        diag, t, poses, _ = from_bag(a.bag)
        lines, out = closed_loop_summary(diag, t, poses, sea_params=sea_params, skip=a.skip,
                                         aero_params=json.loads(a.aero_params))
    except (ConfigError, ValueError, OSError) as exc:
        print(f"closed_loop_summary: {exc}", file=sys.stderr)
        return 2
    print("\n".join(lines))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1, default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())
