"""A recorded HIL session as numpy series, read straight from the bag with rosbags (no ROS needed): setpoint,
measured pose, tracking error, slider state / command / feedforward, balance wrench, controller timing, drive
states and faults from /diagnostics, the sea's own clock, and the campaign metadata. Topics and fields read:
docs/recording.md ("Topics and fields report reads").
"""
from __future__ import annotations

import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from hexaglide_kinematics.rotations import matrix_to_rotvec, matrix_to_rpy, quat_to_matrix, rpy_to_matrix

T_POSE = '/hexaglide/platform/pose'
T_SP_TRAJ = '/hexaglide/setpoint/trajectory'
T_SP_POSE = '/hexaglide/setpoint/pose'
T_STATE = '/hexaglide/sliders/state'
T_CMD = '/hexaglide/sliders/command'
T_FF = '/hexaglide/sliders/feedforward'
T_ERR = '/hexaglide/tracking_error'
T_DIAG = '/diagnostics'
T_WRENCH = '/hexaglide/balance/wrench'
T_CTL_STATE = '/hexaglide/controller/state'       # std_msgs/String "<state>: <reason>", latched (optional)
TIMING_STATUS = 'controller: timing'
#: the controller's timing status, named "<node>: <task>" (diagnostic_updater), or as bags before issue 13 named it
TIMING_STATUS_NAMES = (TIMING_STATUS, 'hexaglide/controller/timing')
TRACKING_STATUS = 'controller: tracking'          # the controller's own RMS / max per DoF and peak forces
STATE_STATUS_NAMES = ('controller: state', 'hexaglide/controller')   # key 'state': the controller state
#: tracking_error: PoseStamped (the measured TCP pose in ERROR_FRAME, the delay-aligned commanded TCP pose) or, in
#: bags before issue 13, TwistStamped (linear = position error, angular = rotation vector, header.frame_id = state)
ERROR_TYPES = ('geometry_msgs/msg/PoseStamped', 'geometry_msgs/msg/TwistStamped')
ERROR_FRAME = 'hexaglide_platform_reference'
#: /diagnostics keys holding the sea's own time [s] (sea_state: t_motion_s; sea_model: model_time) and the key and
#: value that say the sea is running
SEA_TIME_KEYS = ('t_motion_s', 'model_time')
SEA_RUNNING = (('state', 'running'), ('mode', 'running'))
EXPECTED = {
    T_POSE: 'geometry_msgs/msg/PoseStamped',
    T_SP_TRAJ: 'trajectory_msgs/msg/MultiDOFJointTrajectory',
    T_SP_POSE: 'geometry_msgs/msg/PoseStamped',
    T_STATE: 'sensor_msgs/msg/JointState',
    T_CMD: 'sensor_msgs/msg/JointState',
    T_FF: 'sensor_msgs/msg/JointState',
    T_ERR: ERROR_TYPES,
    T_DIAG: 'diagnostic_msgs/msg/DiagnosticArray',
    T_WRENCH: 'geometry_msgs/msg/WrenchStamped',
}
SLIDERS = [f'slider_{i}' for i in range(1, 7)]
DOF = ['x', 'y', 'z', 'roll', 'pitch', 'yaw']
ERR_DOF = ['x', 'y', 'z', 'rot_x', 'rot_y', 'rot_z']
WRENCH_DOF = ['Fx', 'Fy', 'Fz', 'Mx', 'My', 'Mz']
STATE_ORDER = ['NOT READY TO SWITCH ON', 'SWITCH ON DISABLED', 'READY TO SWITCH ON', 'SWITCHED ON',
               'OPERATION ENABLED', 'QUICK STOP ACTIVE', 'FAULT REACTION ACTIVE', 'FAULT']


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
    error_states: list[str] = field(default_factory=list)          # the controller state at each error sample
    error_frame: str = ''                                           # PoseStamped error: its frame ('' = old bag)
    controller_tracking: dict[str, str] = field(default_factory=dict)   # last 'controller: tracking' values
    timing_status: str = ''                                         # name of the timing status found
    state: Optional[Joint] = None
    command: Optional[Joint] = None
    feedforward: Optional[Joint] = None
    timing: list[tuple[float, dict[str, str]]] = field(default_factory=list)
    drive_states: dict[str, list[tuple[float, str]]] = field(default_factory=dict)
    faults: list[tuple[float, str, str]] = field(default_factory=list)   # t, status name, message
    wrench: Optional[tuple[np.ndarray, np.ndarray]] = None         # t, (N,6) force [N], moment [N m]
    wrench_frame: str = ''
    sea_clock: list[tuple[float, float]] = field(default_factory=list)  # (bag t, sea t) while the sea runs
    sea_description: str = ''                                       # the sea-state node's 'source' text
    campaign: dict[str, str] = field(default_factory=dict)          # custom_data / campaign record
    label: str = ''                                                  # name in a comparison (default: bag name)


def _stamp_ns(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


STAMP_ON_BAG_CLOCK_NS = 60_000_000_000      # a header stamp this close to the receive time is on the bag's clock


def _time(header: Any, log_ns: int, t0: int) -> float:
    """Header stamp when it is on the bag's clock (within 60 s of the receive time), else the receive time."""
    st = _stamp_ns(header)
    use = st if st and abs(st - log_ns) < STAMP_ON_BAG_CLOCK_NS else log_ns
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
    """Read the report topics of a bag (directory, its metadata.yaml, or an .mcap) into numpy series."""
    from tqdm import tqdm
    from .bagread import bag_path, open_bag
    from .campaign import read_campaign
    bag = bag_path(bag)
    reader = open_bag(bag)
    try:
        conns = {c.topic: c for c in reader.connections}
        topics = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        s = Session(bag=str(bag), t0_ns=reader.start_time, duration=(reader.end_time - reader.start_time) / 1e9,
                    topics=topics, campaign=read_campaign(bag), label=bag.stem if bag.is_file() else bag.name)
        wanted = []
        for topic, mtype in EXPECTED.items():
            types = (mtype,) if isinstance(mtype, str) else mtype
            if topic not in conns:
                s.missing.append(topic)
            elif conns[topic].msgtype not in types:
                s.wrong_type.append(f'{topic} is {conns[topic].msgtype}, expected {" or ".join(types)}')
            else:
                wanted.append(conns[topic])
        if T_CTL_STATE in conns and conns[T_CTL_STATE].msgtype == 'std_msgs/msg/String':
            wanted.append(conns[T_CTL_STATE])
        wanted_all = [c for c in reader.connections if c.topic in {w.topic for w in wanted}]
        total = sum(c.msgcount for c in wanted_all)
        t0 = reader.start_time
        pose, sp_pose, sp_traj, err, wrench = [], [], [], [], []
        states: list[tuple[float, str]] = []          # (t, controller state) from controller/state or diagnostics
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
            elif topic == T_ERR and conn.msgtype == ERROR_TYPES[0]:
                p, q = msg.pose.position, msg.pose.orientation
                rv = matrix_to_rotvec(quat_to_matrix(np.array([q.x, q.y, q.z, q.w])))
                err.append([_time(msg.header, log_ns, t0), p.x, p.y, p.z, *rv])
                s.error_states.append('')
                s.error_frame = s.error_frame or msg.header.frame_id
            elif topic == T_ERR:
                tw = msg.twist
                err.append([_time(msg.header, log_ns, t0), tw.linear.x, tw.linear.y, tw.linear.z,
                            tw.angular.x, tw.angular.y, tw.angular.z])
                s.error_states.append(msg.header.frame_id)
            elif topic == T_CTL_STATE:
                states.append(((log_ns - t0) / 1e9, msg.data.split(':', 1)[0].strip()))
            elif topic in js:
                js[topic].append((_time(msg.header, log_ns, t0), list(msg.name), msg.position, msg.velocity,
                                  msg.effort))
            elif topic == T_WRENCH:
                f, m = msg.wrench.force, msg.wrench.torque
                wrench.append([_time(msg.header, log_ns, t0), f.x, f.y, f.z, m.x, m.y, m.z])
                s.wrench_frame = s.wrench_frame or msg.header.frame_id
            elif topic == T_DIAG:
                t = (log_ns - t0) / 1e9
                t_stamp = _time(msg.header, log_ns, t0)
                for st in msg.status:
                    kv = {v.key: v.value for v in st.values}
                    _sea_clock(s, t_stamp, kv)
                    if st.name in TIMING_STATUS_NAMES or st.name.endswith('/' + TIMING_STATUS_NAMES[1]):
                        s.timing.append((t, kv))
                        s.timing_status = s.timing_status or st.name
                    elif st.name == TRACKING_STATUS:
                        s.controller_tracking = kv
                    if st.name in STATE_STATUS_NAMES and kv.get('state'):
                        states.append((t, kv['state']))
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
        if s.error_frame:                      # PoseStamped error: the state from controller/state (or diagnostics)
            s.error_states = states_at(s.error[0], states)
    elif s.pose is not None and s.setpoint is not None:
        s.error, s.error_source = computed_error(s.setpoint, s.pose), f'computed: {T_POSE} - {s.setpoint_source}'
    s.state, s.command, s.feedforward = _joint(js[T_STATE]), _joint(js[T_CMD]), _joint(js[T_FF])
    s.wrench = arr(wrench)
    return s


def states_at(t: np.ndarray, states: list[tuple[float, str]]) -> list[str]:
    """The controller state in force at each time of ``t`` ('' before the first known state)."""
    if not states:
        return [''] * len(t)
    states = sorted(states, key=lambda x: x[0])
    ts = np.array([x[0] for x in states])
    idx = np.searchsorted(ts, np.asarray(t, float), side='right') - 1
    return [states[i][1] if i >= 0 else '' for i in idx]


def _sea_clock(s: Session, t: float, kv: dict[str, str]) -> None:
    """Collect (bag time, sea time) from a sea-state / sea-model status while the sea runs."""
    if not s.sea_description and kv.get('source') and any(k in kv for k in SEA_TIME_KEYS):
        s.sea_description = kv['source']
    if not any(kv.get(k) == v for k, v in SEA_RUNNING):
        return
    for key in SEA_TIME_KEYS:
        try:
            t_sea = float(kv[key])
        except (KeyError, ValueError):
            continue
        if math.isfinite(t_sea):
            s.sea_clock.append((t, t_sea))
        return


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
    rot = matrix_to_rotvec(rpy_to_matrix(pm[:, 3:]) @ np.swapaxes(rpy_to_matrix(sp[:, 3:]), -1, -2))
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
        lim.source = robot.source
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


