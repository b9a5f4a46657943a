"""The sea_model node in-process on a private domain, its callbacks driven directly (no spinning, no other
process): the identified payload overlay in the compensation, the measured timing, and the loop account and
supervisor keys on /diagnostics that the bring-up's session summary reads."""
import time

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.parameter import Parameter

from hexaglide_hil.sea.inertial_compensation import RigidPayload
from hexaglide_hil.sea.sea_model_node import SeaModelNode
from hexaglide_hil.setpoint_msgs import make_trajectory, ns_to_stamp
from hexaglide_kinematics import load_robot
from rosproc import ros_context, ros_env_fixture  # noqa: F401  (fixture)

pytestmark = pytest.mark.ros

#: the keys the bring-up / session summary reads from the hexaglide/sea_model status (docs/sea_model.md)
SUMMARY_KEYS = ("loop_state", "loop_closed_s", "loop_open_s", "loop_closed_fraction", "loop_openings",
                "loop_open_reason", "loop_open_now", "loop_first_closed_s", "mode", "reason", "supervisor_state",
                "supervisor_reason", "supervisor_loop_damping_pct", "supervisor_added_damping_pct",
                "predicted_force_ratio_max", "wrench_timing_s", "rig_lag_s", "loop_delay_s", "loop_delay_limit_s",
                "delay_compensation", "payload_source", "inertial_compensation_source")


@pytest.fixture
def ctx(ros_env):
    with ros_context() as context:
        yield context


def _node(ctx, **params):
    base = {"workspace_check": False, "supervisor.delay_margin_check": False, "diagnostics_period": 0.0,
            "waves.kind": "none", "aero.ramp_time": 0.0}
    base.update(params)
    return SeaModelNode(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in base.items()])


def _capture(node):
    got = []
    node.pub_diag.publish = lambda arr: got.append({kv.key: kv.value for kv in arr.status[0].values} |
                                                   {"_level": arr.status[0].level, "_msg": arr.status[0].message})
    return got


def test_payload_overlay_parameter_drives_the_compensation(ctx, tmp_path):
    robot = load_robot()
    p = RigidPayload.from_robot(robot)
    f = tmp_path / "identified.yaml"
    f.write_text(f"payload: {{mass: {1.1 * p.mass!r}, com: {p.com.tolist()!r}, inertia: {(1.1 * p.inertia).tolist()!r}}}\n")
    node = _node(ctx, **{"compensation.payload_overlay": str(f)})
    try:
        assert node.payload.source == "overlay identified.yaml"
        pose = np.array([0.01, 0.0, 0.99, 0.0, 0.03, 0.0])
        tw = np.array([0.1, 0, 0, 0, 0.2, 0])
        ac = np.array([0.5, 0, 0.2, 0, 1.0, 0])
        w = robot.balance_wrench(pose, tw, ac)
        assert np.allclose(node.comp.compensate(w, pose, tw, ac), -0.1 * w, atol=1e-9)
        assert node.loop_gain == pytest.approx(1.1 * 2.53, rel=0.01)
    finally:
        node.destroy_node()


def test_diagnostics_report_how_long_the_loop_was_closed_and_why_it_opened(ctx):
    node = _node(ctx)
    got = _capture(node)
    try:
        node.on_tick()
        node.publish_diagnostics()
        first = got[-1]
        for k in SUMMARY_KEYS:
            assert k in first, k
        assert first["loop_state"] == "waiting" and first["loop_open_now"] == "no balance wrench yet"
        assert first["payload_source"] == "robot config"
        # a balance and a controller command stream at the rig's rate, the rig on the sea model's setpoints (an
        # ideal controller: the command is the published point 0): the loop closes
        robot = load_robot()
        z = np.zeros(6)
        for _ in range(30):
            pose = node.sea.last_pose.copy()
            now = node.get_clock().now().nanoseconds
            node.on_command(make_trajectory(now, "hexaglide_base", [0.0], [pose], [z], [z]))
            msg = WrenchStamped()
            msg.header.stamp = ns_to_stamp(now)
            msg.header.frame_id = "hexaglide_base"
            w = robot.balance_wrench(pose, z, z) + np.array([2.4, 0, 0, 0, 4.1, 0])
            (msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z, msg.wrench.torque.x, msg.wrench.torque.y,
             msg.wrench.torque.z) = (float(v) for v in w)
            node.on_wrench(msg)
            node.on_tick()
            time.sleep(0.01)
        node.publish_diagnostics()
        closed = got[-1]
        assert closed["loop_state"] == "closed" and closed["inertial_compensation_source"] == "command"
        assert float(closed["loop_closed_s"]) > 0 and closed["loop_openings"] == "0"
        assert closed["aero_wrench_model"].split()[0].startswith("2.4")          # thrust, weight removed
        # the operator stops it: the loop opens, and says why
        node.on_safe_stop(None, type("R", (), {})())
        node.on_tick()
        node.publish_diagnostics()
        opened = got[-1]
        assert opened["loop_state"] == "open" and opened["loop_openings"] == "1"
        assert "safe stop requested by service" in opened["loop_open_reason"]
        assert opened["_level"] in (2, b"\x02") and opened["mode"] in ("safe_stop", "stopped")
    finally:
        node.destroy_node()
