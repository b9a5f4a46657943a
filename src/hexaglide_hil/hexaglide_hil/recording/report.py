"""`report`: plots and a Markdown summary of a recorded HIL session, straight from the bag.

    report BAG [--out DIR] [--config hexaglide.yaml] [--force-limit N] [--progress/--no-progress]

Writes into DIR (default out/<bag name>_report/): pose.png (setpoint vs measured, 6 DoF), tracking_error.png,
sliders.png (position / velocity / force of the six sliders against their limits, commands dashed),
drive_states.png, cycle_timing.png and summary.md (RMS / max tracking error per DoF, peak forces, limit
usage, missed deadlines, faults, which topics were found or missing). Topics and fields read:
docs/recording.md. Reads with rosbags only (no ROS needed), so it also runs on a laptop.
"""
from __future__ import annotations

import argparse
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from .bagio import BagError

T_POSE = '/hexaglide/platform/pose'
T_SP_TRAJ = '/hexaglide/setpoint/trajectory'
T_SP_POSE = '/hexaglide/setpoint/pose'
T_STATE = '/hexaglide/sliders/state'
T_CMD = '/hexaglide/sliders/command'
T_FF = '/hexaglide/sliders/feedforward'
T_ERR = '/hexaglide/tracking_error'
T_DIAG = '/diagnostics'
TIMING_STATUS = 'hexaglide/controller/timing'
EXPECTED = {
    T_POSE: 'geometry_msgs/msg/PoseStamped',
    T_SP_TRAJ: 'trajectory_msgs/msg/MultiDOFJointTrajectory',
    T_SP_POSE: 'geometry_msgs/msg/PoseStamped',
    T_STATE: 'sensor_msgs/msg/JointState',
    T_CMD: 'sensor_msgs/msg/JointState',
    T_FF: 'sensor_msgs/msg/JointState',
    T_ERR: 'geometry_msgs/msg/TwistStamped',
    T_DIAG: 'diagnostic_msgs/msg/DiagnosticArray',
}
SLIDERS = [f'slider_{i}' for i in range(1, 7)]
DOF = ['x', 'y', 'z', 'roll', 'pitch', 'yaw']
ERR_DOF = ['x', 'y', 'z', 'rot_x', 'rot_y', 'rot_z']
STATE_ORDER = ['NOT READY TO SWITCH ON', 'SWITCH ON DISABLED', 'READY TO SWITCH ON', 'SWITCHED ON',
               'OPERATION ENABLED', 'QUICK STOP ACTIVE', 'FAULT REACTION ACTIVE', 'FAULT']


# ---------------------------------------------------------------------------------------------------------
# rotations (same convention as hexaglide_kinematics.rotations: R = Rz(yaw) Ry(pitch) Rx(roll), q = x,y,z,w)
# ---------------------------------------------------------------------------------------------------------

def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, float)
    q = q / np.maximum(np.linalg.norm(q, axis=-1, keepdims=True), 1e-300)
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)


def matrix_to_rpy(R: np.ndarray) -> np.ndarray:
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    pitch = np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return np.stack([roll, pitch, yaw], -1)


def matrix_to_rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle) of R, vectorized (angle < pi)."""
    cos = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    ang = np.arccos(cos)
    v = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    s = np.sin(ang)
    scale = np.where(s > 1e-9, ang / np.where(s > 1e-9, 2 * s, 1.0), 0.5)
    return v * scale[..., None]


# ---------------------------------------------------------------------------------------------------------
# loading
# ---------------------------------------------------------------------------------------------------------

@dataclass
class Joint:
    """JointState series ordered slider_1..slider_6 (NaN where a slider is absent)."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


@dataclass
class Session:
    bag: str
    t0_ns: int
    duration: float
    topics: dict[str, tuple[str, int]]             # topic -> (type, count)
    missing: list[str] = field(default_factory=list)
    wrong_type: list[str] = field(default_factory=list)
    pose: Optional[tuple[np.ndarray, np.ndarray]] = None          # t (N,), pose (N,6)
    setpoint: Optional[tuple[np.ndarray, np.ndarray]] = None
    setpoint_source: str = ''
    error: Optional[tuple[np.ndarray, np.ndarray]] = None          # t, (N,6) lin [m], rotvec [rad]
    error_source: str = ''
    error_states: list[str] = field(default_factory=list)          # header.frame_id = controller state
    state: Optional[Joint] = None
    command: Optional[Joint] = None
    feedforward: Optional[Joint] = None
    timing: list[tuple[float, dict[str, str]]] = field(default_factory=list)
    drive_states: dict[str, list[tuple[float, str]]] = field(default_factory=dict)
    faults: list[tuple[float, str, str]] = field(default_factory=list)   # t, status name, message


def _stamp_ns(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def _time(header: Any, log_ns: int, t0: int) -> float:
    """Header stamp when it is on the bag's clock (within 60 s of the receive time), else the receive time."""
    st = _stamp_ns(header)
    use = st if st and abs(st - log_ns) < 60_000_000_000 else log_ns
    return (use - t0) / 1e9


def _pose6(p: Any) -> list[float]:
    q = np.array([p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w])
    rpy = matrix_to_rpy(quat_to_matrix(q))
    return [p.position.x, p.position.y, p.position.z, *rpy]


def _joint(rows: list[tuple[float, list[str], Any, Any, Any]]) -> Optional[Joint]:
    if not rows:
        return None
    n = len(rows)
    t = np.empty(n)
    arr = {k: np.full((n, 6), np.nan) for k in ('p', 'v', 'e')}
    for k, (ti, names, pos, vel, eff) in enumerate(rows):
        t[k] = ti
        idx = [SLIDERS.index(nm) if nm in SLIDERS else -1 for nm in names] if names else list(range(6))
        for key, vals in (('p', pos), ('v', vel), ('e', eff)):
            for j, val in zip(idx, list(vals)[:len(idx)] if names else list(vals)[:6]):
                if 0 <= j < 6:
                    arr[key][k, j] = val
    return Joint(t, arr['p'], arr['v'], arr['e'])


def _level(v: Any) -> int:
    return v[0] if isinstance(v, (bytes, bytearray)) else int(v)


def _deserializer(reader: Any) -> Any:
    """rclpy's C deserializer when ROS is installed (the reference CDR implementation, and faster), else
    rosbags' (pure Python; stricter about padding after empty float64 arrays written by Fast CDR)."""
    try:
        from rclpy.serialization import deserialize_message
        from .recorder import import_message
    except ImportError:
        return reader.deserialize
    classes: dict[str, Any] = {}

    def deser(raw: bytes, msgtype: str) -> Any:
        if msgtype not in classes:
            try:
                classes[msgtype] = import_message(msgtype)
            except (ImportError, AttributeError):
                classes[msgtype] = None
        cls = classes[msgtype]
        return deserialize_message(bytes(raw), cls) if cls is not None else reader.deserialize(raw, msgtype)
    return deser


def load_session(bag: str | Path, progress: Optional[bool] = None) -> Session:
    """Read the report topics of a bag (directory or .mcap) into numpy series."""
    from tqdm import tqdm
    from .bagread import open_bag
    reader = open_bag(bag)
    try:
        conns = {c.topic: c for c in reader.connections}
        topics = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        s = Session(bag=str(bag), t0_ns=reader.start_time, duration=(reader.end_time - reader.start_time) / 1e9,
                    topics=topics)
        wanted = []
        for topic, mtype in EXPECTED.items():
            if topic not in conns:
                s.missing.append(topic)
            elif conns[topic].msgtype != mtype:
                s.wrong_type.append(f'{topic} is {conns[topic].msgtype}, expected {mtype}')
            else:
                wanted.append(conns[topic])
        wanted_all = [c for c in reader.connections if c.topic in {w.topic for w in wanted}]
        total = sum(c.msgcount for c in wanted_all)
        t0 = reader.start_time
        pose, sp_pose, sp_traj, err = [], [], [], []
        js: dict[str, list] = {T_STATE: [], T_CMD: [], T_FF: []}
        bar = tqdm(total=total, unit='msg', desc='report', disable=(not progress) if progress is not None else None,
                   file=sys.stderr, mininterval=0.5)
        deser = _deserializer(reader)
        for conn, log_ns, raw in reader.messages(connections=wanted_all):
            bar.update(1)
            msg = deser(raw, conn.msgtype)
            topic = conn.topic
            if topic in (T_POSE, T_SP_POSE):
                (pose if topic == T_POSE else sp_pose).append([_time(msg.header, log_ns, t0), *_pose6(msg.pose)])
            elif topic == T_SP_TRAJ:
                if not msg.points or not msg.points[0].transforms:
                    continue
                pt = msg.points[0]
                tr = pt.transforms[0]
                tfs = pt.time_from_start.sec + pt.time_from_start.nanosec * 1e-9
                p = type('P', (), {})()
                p.position, p.orientation = tr.translation, tr.rotation
                sp_traj.append([_time(msg.header, log_ns, t0) + tfs, *_pose6(p)])
            elif topic == T_ERR:
                tw = msg.twist
                err.append([_time(msg.header, log_ns, t0), tw.linear.x, tw.linear.y, tw.linear.z,
                            tw.angular.x, tw.angular.y, tw.angular.z])
                s.error_states.append(msg.header.frame_id)
            elif topic in js:
                js[topic].append((_time(msg.header, log_ns, t0), list(msg.name), msg.position, msg.velocity,
                                  msg.effort))
            elif topic == T_DIAG:
                t = (log_ns - t0) / 1e9
                for st in msg.status:
                    kv = {v.key: v.value for v in st.values}
                    if st.name == TIMING_STATUS or st.name.endswith('/' + TIMING_STATUS):
                        s.timing.append((t, kv))
                    m = re.search(r'slider_([1-6])', st.name)
                    state = kv.get('state') or kv.get('cia402_state')
                    if m and state:
                        s.drive_states.setdefault(f'slider_{m.group(1)}', []).append((t, state.upper()))
                    if _level(st.level) == 2 or kv.get('faults', '').strip().lower() not in ('', '[]', 'none', 'false', '0'):
                        s.faults.append((t, st.name, st.message or kv.get('faults', '')))
        bar.close()
    finally:
        reader.close()

    def arr(rows: list) -> Optional[tuple[np.ndarray, np.ndarray]]:
        if not rows:
            return None
        a = np.asarray(rows, float)
        a = a[np.argsort(a[:, 0], kind='stable')]
        return a[:, 0], a[:, 1:]

    s.pose = arr(pose)
    if sp_traj:
        s.setpoint, s.setpoint_source = arr(sp_traj), T_SP_TRAJ
    elif sp_pose:
        s.setpoint, s.setpoint_source = arr(sp_pose), T_SP_POSE
    if err:
        order = np.argsort(np.asarray(err)[:, 0], kind='stable')
        s.error_states = [s.error_states[i] for i in order]
        s.error, s.error_source = arr(err), T_ERR
    elif s.pose is not None and s.setpoint is not None:
        s.error, s.error_source = computed_error(s.setpoint, s.pose), f'computed: {T_POSE} - {s.setpoint_source}'
    s.state, s.command, s.feedforward = _joint(js[T_STATE]), _joint(js[T_CMD]), _joint(js[T_FF])
    return s


def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    r, p, y = rpy[:, 0], rpy[:, 1], rpy[:, 2]
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.stack([np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1),
                     np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1),
                     np.stack([-sp, cp * sr, cp * cr], -1)], -2)


def computed_error(setpoint: tuple[np.ndarray, np.ndarray], pose: tuple[np.ndarray, np.ndarray]
                   ) -> Optional[tuple[np.ndarray, np.ndarray]]:
    """Measured minus setpoint (interpolated to the measurement times), as the controller defines
    /hexaglide/tracking_error: position [m] and the rotation vector of R_meas R_set^T [rad]."""
    ts, ps = setpoint
    tm, pm = pose
    keep = (tm >= ts[0]) & (tm <= ts[-1])
    if keep.sum() < 2 or len(ts) < 2:
        return None
    tm, pm = tm[keep], pm[keep]
    sp = np.stack([np.interp(tm, ts, np.unwrap(ps[:, k]) if k >= 3 else ps[:, k]) for k in range(6)], -1)
    lin = pm[:, :3] - sp[:, :3]
    rot = matrix_to_rotvec(_rpy_matrix(pm[:, 3:]) @ np.swapaxes(_rpy_matrix(sp[:, 3:]), -1, -2))
    return tm, np.concatenate([lin, rot], -1)


# ---------------------------------------------------------------------------------------------------------
# limits and summary
# ---------------------------------------------------------------------------------------------------------

@dataclass
class Limits:
    lam_min: Optional[np.ndarray] = None
    lam_max: Optional[np.ndarray] = None
    v_max: Optional[np.ndarray] = None
    f_max: Optional[np.ndarray] = None
    source: str = 'none'


def load_limits(config: Optional[str] = None, force_limit: Optional[float] = None) -> Limits:
    """Slider stroke and velocity limits from the robot model (config/hexaglide.yaml); force limit from
    --force-limit or the drives config (drives.yaml: any 'max_force'/'force_max' number), when available."""
    lim = Limits()
    try:
        from hexaglide_kinematics import load_robot
        robot = load_robot(config) if config else load_robot()
        lim.lam_min, lim.lam_max = np.asarray(robot.lam_min), np.asarray(robot.lam_max)
        lim.v_max = np.asarray(robot.v_max)
        lim.source = str(getattr(robot, 'source', config or 'hexaglide.yaml'))
    except Exception as exc:  # noqa: BLE001 - report still runs without a model, and says so
        lim.source = f'robot model not loaded ({exc})'
    if force_limit:
        lim.f_max = np.full(6, float(force_limit))
    else:
        try:
            from hexaglide_kinematics.configio import load_yaml
            data, _ = load_yaml('drives.yaml')
            found = _find_force_limit(data)
            if found:
                lim.f_max = np.full(6, found)
        except Exception:  # noqa: BLE001 - optional
            pass
    return lim


def _find_force_limit(data: Any) -> Optional[float]:
    if isinstance(data, dict):
        for k, v in data.items():
            if isinstance(v, (int, float)) and re.fullmatch(r'(max_force|force_max|max_feed_force)', str(k)):
                return float(v)
            got = _find_force_limit(v)
            if got:
                return got
    elif isinstance(data, list):
        for v in data:
            got = _find_force_limit(v)
            if got:
                return got
    return None


def summarize(s: Session, lim: Limits) -> dict[str, Any]:
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)    # all-NaN columns (slider absent) -> NaN
        return _summarize(s, lim)


def _summarize(s: Session, lim: Limits) -> dict[str, Any]:
    out: dict[str, Any] = {'duration_s': s.duration, 'missing': list(s.missing), 'wrong_type': list(s.wrong_type)}
    if s.error is not None:
        e = s.error[1]
        # the controller stamps its state into header.frame_id: judge tracking only while 'tracking'
        if s.error_source == T_ERR and 'tracking' in s.error_states:
            e = e[np.array([st == 'tracking' for st in s.error_states])]
            out['error_samples'] = f'{len(e)} samples while the controller was tracking'
        else:
            out['error_samples'] = f'{len(e)} samples'
        out['rms'] = dict(zip(ERR_DOF, np.sqrt(np.nanmean(e ** 2, axis=0)).tolist()))
        out['max'] = dict(zip(ERR_DOF, np.nanmax(np.abs(e), axis=0).tolist()))
    for name, j in (('state', s.state), ('feedforward', s.feedforward), ('command', s.command)):
        if j is None:
            continue
        with np.errstate(all='ignore'):
            out[f'{name}_peak_force'] = np.nanmax(np.abs(j.effort), axis=0).tolist() if np.isfinite(j.effort).any() else None
            out[f'{name}_peak_velocity'] = np.nanmax(np.abs(j.velocity), axis=0).tolist() if np.isfinite(j.velocity).any() else None
            out[f'{name}_position_range'] = ([np.nanmin(j.position, axis=0).tolist(), np.nanmax(j.position, axis=0).tolist()]
                                             if np.isfinite(j.position).any() else None)
    if s.state is not None and lim.lam_max is not None:
        with np.errstate(all='ignore'):
            use = np.maximum(np.nanmax(s.state.position, 0) / lim.lam_max, np.nanmin(s.state.position, 0) / lim.lam_min)
        out['stroke_usage'] = use.tolist()
    if s.state is not None and lim.v_max is not None and np.isfinite(s.state.velocity).any():
        out['velocity_usage'] = (np.nanmax(np.abs(s.state.velocity), 0) / lim.v_max).tolist()
    missed = _timing_counter(s, 'missed')
    out['missed_deadlines'] = missed
    out['cycles'] = _timing_counter(s, 'cycles')
    faults: dict[str, dict[str, Any]] = {}
    for t, name, msg in s.faults:
        f = faults.setdefault(name, {'status': name, 'message': msg, 'first_s': t, 'last_s': t, 'count': 0,
                                     'messages': set()})
        f['last_s'], f['count'] = t, f['count'] + 1
        f['messages'].add(msg)
    out['faults'] = [{**{k: v for k, v in f.items() if k != 'messages'}, 'distinct': len(f['messages'])}
                     for f in faults.values()]
    return out


def _num(v: str) -> Optional[float]:
    try:
        x = float(v)
        return x if math.isfinite(x) else None
    except (TypeError, ValueError):
        return None


def _timing_counter(s: Session, word: str) -> Optional[int]:
    """Last value of the first numeric timing key containing `word` (the controller's cumulative counter)."""
    last = None
    for _, kv in s.timing:
        for k, v in kv.items():
            if word in k.lower() and _num(v) is not None and not re.search(r'(rate|ratio|percent|frac)', k.lower()):
                last = _num(v)
                break
    return None if last is None else int(last)


def write_markdown(s: Session, summ: dict[str, Any], lim: Limits, out: Path, plots: list[str]) -> Path:
    L: list[str] = [f'# HIL session report: `{Path(s.bag).name}`', '',
                    f'- bag: `{s.bag}`, duration {s.duration:.1f} s, {sum(c for _, c in s.topics.values())} messages '
                    f'on {len(s.topics)} topics',
                    f'- setpoint from `{s.setpoint_source or "none"}`, tracking error '
                    f'{"from `" + s.error_source + "`" if s.error_source == T_ERR else (s.error_source or "not available")}',
                    f'- limits: {lim.source}' + ('' if lim.f_max is not None else '; no force limit known '
                                                 '(pass --force-limit)'), '']
    if s.missing or s.wrong_type:
        L += ['## Missing topics', '']
        L += [f'- `{t}` ({EXPECTED[t]}) not in the bag' for t in s.missing]
        L += [f'- {w}' for w in s.wrong_type]
        L.append('')
    L += ['## Tracking error', '']
    if 'rms' in summ:
        L += [f'{summ["error_samples"]}, measured - setpoint', '', '| DoF | RMS | max |', '|---|---|---|']
        for k in ERR_DOF:
            f, unit = (1e3, 'mm') if k in ('x', 'y', 'z') else (180 / math.pi, 'deg')
            L.append(f'| {k} | {summ["rms"][k] * f:.3f} {unit} | {summ["max"][k] * f:.3f} {unit} |')
    else:
        L.append('not available (needs /hexaglide/tracking_error, or setpoint and measured pose)')
    L += ['', '## Sliders', '']
    if s.state is not None:
        pf = summ.get('state_peak_force')
        ff = summ.get('feedforward_peak_force')
        pv = summ.get('state_peak_velocity')
        rng = summ.get('state_position_range')
        L += ['| slider | min pos [m] | max pos [m] | stroke used | peak vel [m/s] | vel used | peak force [N] '
              '| peak feedforward [N] |', '|---|---|---|---|---|---|---|---|']
        for i, nm in enumerate(SLIDERS):
            def g(a: Any, k: int = i, fmt: str = '{:.3f}') -> str:
                return fmt.format(a[k]) if a is not None and a[k] is not None and math.isfinite(a[k]) else '-'
            L.append(f'| {nm} | {g(rng[0]) if rng else "-"} | {g(rng[1]) if rng else "-"} | '
                     f'{g(summ.get("stroke_usage"), fmt="{:.0%}")} | {g(pv)} | '
                     f'{g(summ.get("velocity_usage"), fmt="{:.0%}")} | {g(pf, fmt="{:.1f}")} | {g(ff, fmt="{:.1f}")} |')
    else:
        L.append(f'no slider state (`{T_STATE}`)')
    L += ['', '## Real-time loop', '']
    L.append(f'- cycles: {summ["cycles"] if summ["cycles"] is not None else "unknown"}; missed deadlines: '
             f'{summ["missed_deadlines"] if summ["missed_deadlines"] is not None else "unknown"} '
             f'(from `{TIMING_STATUS}` on /diagnostics, {len(s.timing)} samples)')
    if s.timing:
        last = s.timing[-1][1]
        L.append('- last timing values: ' + ', '.join(f'{k}={v}' for k, v in last.items()))
    L += ['', '## Faults', '']
    if summ['faults']:
        L += ['| status | first message | first [s] | last [s] | reports | distinct messages |',
              '|---|---|---|---|---|---|']
        L += [f'| {f["status"]} | {f["message"][:200].replace("|", "/")} | {f["first_s"]:.2f} | {f["last_s"]:.2f} | '
              f'{f["count"]} | {f["distinct"]} |' for f in summ['faults']]
    else:
        L.append('none reported on /diagnostics')
    L += ['', '## Plots', ''] + [f'![{p}]({p})' for p in plots]
    L += ['', '## Topics', '', '| topic | type | messages |', '|---|---|---|']
    L += [f'| `{t}` | {ty} | {n} |' for t, (ty, n) in sorted(s.topics.items())]
    path = out / 'summary.md'
    path.write_text('\n'.join(L) + '\n', encoding='utf-8')
    return path


# ---------------------------------------------------------------------------------------------------------
# plots
# ---------------------------------------------------------------------------------------------------------

def _note(ax: Any, text: str) -> None:
    ax.text(0.5, 0.5, text, ha='center', va='center', transform=ax.transAxes, fontsize=9, color='0.4')


def make_plots(s: Session, lim: Limits, out: Path) -> list[str]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    files = []

    # pose: setpoint vs measured
    fig, axes = plt.subplots(3, 2, figsize=(12, 8), sharex=True)
    for k, ax in enumerate(axes.T.flat):
        f, unit = (1.0, 'm') if k < 3 else (180 / math.pi, 'deg')
        if s.setpoint is not None:
            v = s.setpoint[1][:, k]
            ax.plot(s.setpoint[0], (np.unwrap(v) if k >= 3 else v) * f, lw=1.0, label='setpoint')
        if s.pose is not None:
            v = s.pose[1][:, k]
            ax.plot(s.pose[0], (np.unwrap(v) if k >= 3 else v) * f, lw=0.8, ls='--', label='measured')
        if s.setpoint is None and s.pose is None:
            _note(ax, 'no pose topics')
        ax.set_ylabel(f'{DOF[k]} [{unit}]')
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc='upper right', fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel('t [s]')
    fig.suptitle('Platform pose: setpoint vs measured')
    fig.tight_layout()
    fig.savefig(out / 'pose.png', dpi=90)
    plt.close(fig)
    files.append('pose.png')

    # tracking error
    fig, axes = plt.subplots(3, 2, figsize=(12, 8), sharex=True)
    for k, ax in enumerate(axes.T.flat):
        f, unit = (1e3, 'mm') if k < 3 else (180 / math.pi, 'deg')
        if s.error is not None:
            ax.plot(s.error[0], s.error[1][:, k] * f, lw=0.8)
        else:
            _note(ax, 'no tracking error')
        ax.set_ylabel(f'e_{ERR_DOF[k]} [{unit}]')
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel('t [s]')
    fig.suptitle(f'Tracking error ({s.error_source or "n/a"})')
    fig.tight_layout()
    fig.savefig(out / 'tracking_error.png', dpi=90)
    plt.close(fig)
    files.append('tracking_error.png')

    # sliders
    fig, axes = plt.subplots(3, 1, figsize=(12, 10), sharex=True)
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']
    rows = [('position', 'λ [m]', lim.lam_min, lim.lam_max), ('velocity', 'λ̇ [m/s]', None, lim.v_max),
            ('effort', 'force [N]', None, lim.f_max)]
    for ax, (attr, label, lo, hi) in zip(axes, rows):
        drawn = False
        for i in range(6):
            c = colors[i % len(colors)]
            if s.state is not None and np.isfinite(getattr(s.state, attr)[:, i]).any():
                ax.plot(s.state.t, getattr(s.state, attr)[:, i], lw=0.8, color=c, label=SLIDERS[i])
                drawn = True
            if attr == 'position' and s.command is not None and np.isfinite(s.command.position[:, i]).any():
                ax.plot(s.command.t, s.command.position[:, i], lw=0.6, ls='--', color=c)
            if attr == 'effort' and s.feedforward is not None and np.isfinite(s.feedforward.effort[:, i]).any():
                ax.plot(s.feedforward.t, s.feedforward.effort[:, i], lw=0.6, ls=':', color=c)
                drawn = True
        if hi is not None:
            ax.axhline(float(np.min(hi)), color='r', lw=1.0, ls='-.', label='limit')
            ax.axhline(float(np.max(lo)) if lo is not None else -float(np.min(hi)), color='r', lw=1.0, ls='-.')
        if not drawn:
            _note(ax, f'no {attr} data')
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc='upper right', fontsize=7, ncol=7)
    axes[0].set_title('Sliders: measured (solid), command (dashed), feedforward (dotted), limits (red)')
    axes[-1].set_xlabel('t [s]')
    fig.tight_layout()
    fig.savefig(out / 'sliders.png', dpi=90)
    plt.close(fig)
    files.append('sliders.png')

    # drive states
    fig, ax = plt.subplots(figsize=(12, 4))
    names = sorted({st for v in s.drive_states.values() for _, st in v},
                   key=lambda x: STATE_ORDER.index(x) if x in STATE_ORDER else 99)
    for i, nm in enumerate(SLIDERS):
        seq = s.drive_states.get(nm)
        if seq:
            ax.step([t for t, _ in seq], [names.index(st) + 0.06 * (i - 2.5) for _, st in seq], where='post',
                    lw=1.2, label=nm)
    if names:
        ax.set_yticks(range(len(names)), names, fontsize=8)
        ax.legend(loc='upper right', fontsize=7, ncol=6)
    else:
        _note(ax, 'no drive states on /diagnostics')
    ax.set_xlabel('t [s]')
    ax.set_title('CiA 402 drive states')
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / 'drive_states.png', dpi=90)
    plt.close(fig)
    files.append('drive_states.png')

    # cycle timing
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4))
    src = s.state if s.state is not None else None
    if src is not None and len(src.t) > 2:
        dt = np.diff(src.t) * 1e3
        dt = dt[np.isfinite(dt)]
        a1.hist(dt, bins=80 if np.ptp(dt) > 1e-9 else 1, log=True)
        a1.set_xlabel(f'interval of {T_STATE} stamps [ms]')
        a1.set_ylabel('count')
        a1.set_title(f'p50 {np.percentile(dt, 50):.2f} ms, p99 {np.percentile(dt, 99):.2f} ms, max {dt.max():.2f} ms',
                     fontsize=9)
    else:
        _note(a1, 'no slider state stamps')
    plotted = False
    if s.timing:
        keys = [k for k in s.timing[-1][1] if _num(s.timing[-1][1][k]) is not None and
                re.search(r'(period|jitter|compute|latency|cycle_time)', k)]
        for k in keys[:8]:
            pts = [(t, _num(kv.get(k))) for t, kv in s.timing if _num(kv.get(k)) is not None]
            if pts:
                a2.plot([p[0] for p in pts], [p[1] for p in pts], lw=0.8, label=k)
                plotted = True
    if plotted:
        a2.legend(fontsize=7)
        a2.set_xlabel('t [s]')
        a2.set_title(f'{TIMING_STATUS} (/diagnostics)', fontsize=9)
    else:
        _note(a2, f'no {TIMING_STATUS} values')
    a1.grid(alpha=0.3)
    a2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / 'cycle_timing.png', dpi=90)
    plt.close(fig)
    files.append('cycle_timing.png')
    return files


def make_report(bag: str | Path, out: Optional[str | Path] = None, config: Optional[str] = None,
                force_limit: Optional[float] = None, progress: Optional[bool] = None) -> tuple[Path, dict[str, Any]]:
    """Load, summarize, plot; returns (summary.md path, summary dict)."""
    bag = Path(bag)
    out = Path(out) if out else Path('out') / f'{bag.stem if bag.is_file() else bag.name}_report'
    out.mkdir(parents=True, exist_ok=True)
    s = load_session(bag, progress)
    lim = load_limits(config, force_limit)
    summ = summarize(s, lim)
    plots = make_plots(s, lim, out)
    return write_markdown(s, summ, lim, out, plots), summ


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog='report', description=__doc__.split('\n\n')[0])
    ap.add_argument('bag', help='bag directory or .mcap file')
    ap.add_argument('--out', help='output directory (default out/<bag>_report)')
    ap.add_argument('--config', help='robot model YAML for the slider limits (default config/hexaglide.yaml)')
    ap.add_argument('--force-limit', type=float, help='slider force limit [N] drawn and reported')
    g = ap.add_mutually_exclusive_group()
    g.add_argument('--progress', dest='progress', action='store_true', default=None)
    g.add_argument('--no-progress', dest='progress', action='store_false')
    args = ap.parse_args(argv)
    try:
        md, summ = make_report(args.bag, args.out, args.config, args.force_limit, args.progress)
    except BagError as exc:
        print(f'report: {exc}', file=sys.stderr)
        return 1
    print(md.read_text())
    if summ['missing']:
        print(f'report: missing topics: {", ".join(summ["missing"])}', file=sys.stderr)
    print(f'report written to {md.parent}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
