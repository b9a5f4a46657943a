"""The re-drive's re-stamping (recording/redrive.py, Restamper): a setpoint is re-stamped by rewriting only its
Header at the front of the CDR data, and the result is the message the full deserialize-shift-serialize gives."""
import struct

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from geometry_msgs.msg import PoseStamped, Transform, Twist
from std_msgs.msg import String
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from hexaglide_hil.recording.redrive import RedriveRefused, Restamper

TRAJ, POSE, TEXT = "/hexaglide/setpoint/trajectory", "/hexaglide/setpoint/pose", "/hexaglide/setpoint/text"
CLASSES = {TRAJ: MultiDOFJointTrajectory, POSE: PoseStamped, TEXT: String}


def _trajectory(frame="hexaglide_base", sec=1_798_169_179, nanosec=277_158_912, points=21):
    msg = MultiDOFJointTrajectory()
    msg.header.frame_id, msg.header.stamp.sec, msg.header.stamp.nanosec = frame, sec, nanosec
    msg.joint_names = ["hexaglide_platform"]
    for k in range(points):
        p = MultiDOFJointTrajectoryPoint()
        tf = Transform()
        tf.translation.x, tf.translation.z, tf.rotation.w = 0.001 * k, 0.5 + 1e-4 * k, 1.0
        tw = Twist()
        tw.linear.x = 0.1 * k
        p.transforms, p.velocities, p.accelerations = [tf], [tw], [Twist()]
        p.time_from_start.nanosec = 10_000_000 * k
        msg.points.append(p)
    return msg


class CountingRestamper(Restamper):
    """Records the classes it deserializes."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.deserialized = []
        inner = self._deser

        def deser(raw, cls):
            self.deserialized.append(cls)
            return inner(raw, cls)
        self._deser = deser


@pytest.mark.parametrize("shift_ns", [3_500_000_123, -250_000_000, 722_841_088])
def test_redrive_restamp_rewrites_only_the_header_and_equals_the_full_path(shift_ns):
    r = CountingRestamper(CLASSES)
    pose = PoseStamped()
    pose.header.frame_id, pose.header.stamp.sec, pose.header.stamp.nanosec = "hexaglide_base", 12, 999_999_999
    pose.pose.position.z, pose.pose.orientation.w = 0.6, 1.0
    for topic, msg in ((TRAJ, _trajectory()), (POSE, pose)):
        r.deserialized.clear()
        out = r(topic, serialize_message(msg), shift_ns)
        assert CLASSES[topic] not in r.deserialized, r.deserialized     # only the Header was read
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec + shift_ns
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        assert deserialize_message(out, CLASSES[topic]) == msg          # everything else unchanged


def test_redrive_restamp_refuses_a_foreign_frame_and_passes_headerless_messages():
    r = Restamper(CLASSES)
    with pytest.raises(RedriveRefused, match="frame 'world'"):
        r(TRAJ, serialize_message(_trajectory(frame="world")), 0)
    raw = serialize_message(String(data="no header"))
    assert r(TEXT, raw, 10**9) == raw
    # a shift before the epoch clamps at 0 instead of a negative stamp
    out = deserialize_message(r(TRAJ, serialize_message(_trajectory(sec=1, nanosec=0)), -5 * 10**9),
                              MultiDOFJointTrajectory)
    assert (out.header.stamp.sec, out.header.stamp.nanosec) == (0, 0)


def test_redrive_restamp_takes_the_full_path_when_the_front_is_not_the_header():
    """A big-endian CDR message (a bag from a big-endian machine): the serialized Header (little-endian here)
    differs from its front bytes, so the whole message is re-serialized."""
    frame = b"hexaglide_base\x00"
    body = struct.pack(">iII", 12, 5, len(frame)) + frame
    body += b"\x00" * (-len(body) % 8) + struct.pack(">7d", 0.1, 0.2, 0.6, 0.0, 0.0, 0.0, 1.0)
    raw = b"\x00\x00\x00\x00" + body                  # encapsulation CDR_BE
    r = CountingRestamper(CLASSES)
    out = deserialize_message(r(POSE, raw, 2_000_000_000), PoseStamped)
    assert PoseStamped in r.deserialized
    assert (out.header.stamp.sec, out.header.stamp.nanosec, out.pose.position.z) == (14, 5, 0.6)
