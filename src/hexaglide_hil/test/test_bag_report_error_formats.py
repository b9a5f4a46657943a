"""report reads the controller's tracking error in both formats: the PoseStamped (measured TCP pose in
hexaglide_platform_reference, state from controller/state) and the TwistStamped of bags before issue 13 (state in
header.frame_id); timing and tracking statuses under their "controller: <task>" names and the old name."""
from __future__ import annotations

import numpy as np
import pytest

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.serialization import serialize_message

from hexaglide_hil.recording import report, session_data
from hexaglide_hil.recording.bagio import INFINITE, BagWriter
from hexaglide_hil.recording.session_data import load_session
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from std_msgs.msg import String

T0 = 1_700_000_000_000_000_000
N = 500                     # 2 s at 250 Hz; tracking from 1 s on


def qos():
    return Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE, INFINITE, INFINITE,
               QosLiveliness.AUTOMATIC, INFINITE, False)


def _write(path, new_format: bool, timing_name: str):
    w = BagWriter(path)
    te = w.add_topic(session_data.T_ERR, 'geometry_msgs/msg/PoseStamped' if new_format else 'geometry_msgs/msg/TwistStamped',
                     [qos()])
    tdiag = w.add_topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', [qos()])
    tstate = w.add_topic('/hexaglide/controller/state', 'std_msgs/msg/String', [qos()]) if new_format else None
    if tstate is not None:
        w.write(tstate, serialize_message(String(data='soft_start: first setpoint')), T0, T0)
        w.write(tstate, serialize_message(String(data='tracking: ')), T0 + 1_000_000_000, T0 + 1_000_000_000)
    for i in range(N):
        t = T0 + i * 4_000_000 + 1000
        tracking = t >= T0 + 1_000_000_000
        dx, yaw = (0.002, 0.01) if tracking else (0.05, 0.2)      # the soft start's large errors are left out
        if new_format:
            m = PoseStamped()
            m.header.frame_id = 'hexaglide_platform_reference'
            m.pose.position.x = dx
            m.pose.orientation.z, m.pose.orientation.w = np.sin(yaw / 2), np.cos(yaw / 2)
        else:
            m = TwistStamped()
            m.header.frame_id = 'tracking' if tracking else 'soft_start'
            m.twist.linear.x, m.twist.angular.z = dx, yaw
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(t, 1_000_000_000)
        w.write(te, serialize_message(m), t, t)
        if i % 125 == 0:
            arr = DiagnosticArray()
            arr.header.stamp.sec, arr.header.stamp.nanosec = divmod(t, 1_000_000_000)
            arr.status = [
                DiagnosticStatus(name=timing_name, values=[KeyValue(key='cycles', value=str(10 * i)),
                                                           KeyValue(key='missed_deadlines', value=str(i // 100)),
                                                           KeyValue(key='missed_fraction', value='0.001')]),
                DiagnosticStatus(name='controller: tracking', values=[KeyValue(key='samples', value=str(i)),
                                                                      KeyValue(key='rms_x', value='0.002')])]
            w.write(tdiag, serialize_message(arr), t, t)
    w.close()


@pytest.mark.parametrize('new_format, timing_name', [(True, 'controller: timing'),
                                                     (False, 'hexaglide/controller/timing')])
def test_report_tracking_error_formats(tmp_path, new_format, timing_name):
    _write(tmp_path / 'bag', new_format, timing_name)
    s = load_session(tmp_path / 'bag', progress=False)
    assert s.error is not None and len(s.error[0]) == N
    assert s.error_frame == ('hexaglide_platform_reference' if new_format else '')
    assert s.error_states.count('tracking') == N // 2
    md, summ = report.make_report(tmp_path / 'bag', tmp_path / 'rep', progress=False)
    assert summ['rms']['x'] == pytest.approx(0.002, rel=1e-6)
    assert summ['rms']['rot_z'] == pytest.approx(0.01, rel=1e-6)
    assert summ['error_samples'] == f'{N // 2} samples while the controller was tracking'
    assert summ['cycles'] == 10 * 375 and summ['missed_deadlines'] == 3
    text = md.read_text()
    assert f'from `{timing_name}`' in text
    assert ('`hexaglide_platform_reference`' in text) == new_format
    assert "controller's own tracking statistics (`controller: tracking`" in text
    assert not s.wrong_type
