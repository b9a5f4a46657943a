"""A recorded bag carries what RViz / Foxglove need to show the robot: robot_description, /tf_static, /tf in one
tree rooted at hexaglide_base, joint_states; bag_view renders it. The bag is recorded here by the installed
recorder from RobotStatePublisher (the class the controller sends TF with); bags/sample_hil_session (a real
simulated session) is checked the same way."""
from __future__ import annotations

import time

import numpy as np

import rosproc
from rosproc import RosTestNode, params

SAMPLE = rosproc.REPO / "bags" / "sample_hil_session"


def _check(bag):
    from hexaglide_hil.recording import bag_view
    from hexaglide_kinematics import description, load_robot, names

    tf = bag_view.read_bag_tf(bag)
    assert tf.description, "no robot_description in the bag"
    parents = bag_view.tf_tree(tf)
    assert bag_view.unconnected(parents) == []
    assert set(description.frames(load_robot())) | {names.PLATFORM_REFERENCE_FRAME} <= set(parents) | {
        names.BASE_FRAME}
    assert tf.joint_states > 0
    return tf


def test_recorded_bag_has_a_connected_tf_tree_description_and_joint_states(proc_manager, tmp_path):
    import rclpy
    from sensor_msgs.msg import JointState

    from hexaglide_hil.control.robot_state import RobotStatePublisher
    from hexaglide_hil.recording import bag_view
    from hexaglide_kinematics import load_robot, names

    rec = proc_manager.start("hexaglide_hil", "recorder",
                             ros_args=params(bag_dir=str(tmp_path), session="tf_session", discovery_period=0.2))
    rec.wait_for_log(r"recording to", timeout=60)
    robot = load_robot()
    with RosTestNode() as rt:
        node = rclpy.create_node("controller", namespace=names.DEFAULT_NAMESPACE, context=rt.context)
        rt.executor.add_node(node)
        state = RobotStatePublisher(node, robot)
        pub = node.create_publisher(JointState, names.JOINT_STATES, 10)
        rosproc.wait_for(lambda: pub.get_subscription_count() >= 1 and state.pub_tf.get_subscription_count() >= 1,
                         60, message="the recorder did not subscribe to joint_states and /tf")
        for k in range(100):
            t = k * 0.02
            pose = robot.home_pose + np.array([0.15 * np.sin(2 * np.pi * 0.5 * t), 0, 0.03 * np.sin(np.pi * t),
                                               0, 0.05 * np.sin(np.pi * t), 0])
            lam = robot.ik(pose)
            stamp = node.get_clock().now().to_msg()
            pub.publish(JointState(header=JointState().header.__class__(stamp=stamp),
                                   name=list(names.SLIDER_NAMES), position=[float(v) for v in lam]))
            state.publish(stamp, lam, pose, pose)
            time.sleep(0.02)
        time.sleep(1.0)
        node.destroy_node()
    rec.stop(timeout=20)
    bag = tmp_path / "tf_session"
    tf = _check(bag)
    assert tf.description_topic == "/hexaglide/robot_description"
    assert len(tf.timed["hexaglide_platform"]) >= 50
    png = bag_view.render(tf, (tf.t0_ns + tf.t1_ns) // 2, tmp_path / "robot.png")
    assert png.stat().st_size > 20_000
    assert bag_view.main([str(bag), "--out", str(tmp_path / "cli.png")]) == 0


def test_sample_bag_has_a_connected_tf_tree():
    """The shipped sample (a real simulated session, hil_session --duration 15) carries /tf, /tf_static,
    /robot_description and the joint states: a viewer opening it sees the robot move."""
    _check(SAMPLE)
