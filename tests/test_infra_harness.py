"""Tests of the shared multi-process harness (tests/rosproc.py) itself: domains, env, stop escalation, CAN hub, rclpy."""
import os
import signal
import sys
import textwrap
import time

import pytest

import rosproc
from rosproc import RosTestNode, free_port, port_open, wait_for


def test_ros_env_is_localhost_with_test_domain(ros_env):
    dom = int(ros_env["ROS_DOMAIN_ID"])
    assert rosproc.DOMAIN_MIN <= dom <= rosproc.DOMAIN_MAX
    assert os.environ["ROS_DOMAIN_ID"] == str(dom)  # in-test rclpy uses the children's domain
    assert ros_env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert ros_env["RMW_IMPLEMENTATION"] == "rmw_fastrtps_cpp"
    assert ros_env["PYTHONUNBUFFERED"] == "1"
    # the environment of ros2_ws/install/setup.bash: every package prefix is on AMENT_PREFIX_PATH
    prefixes = ros_env["AMENT_PREFIX_PATH"].split(os.pathsep)
    for pkg in rosproc.PACKAGES:
        assert str(rosproc.INSTALL / pkg) in prefixes
    assert rosproc.current_domain() == dom


def test_domains_are_unique_while_held():
    held = [rosproc.allocate_domain() for _ in range(5)]
    try:
        assert len(set(held)) == 5
        assert all(rosproc.DOMAIN_MIN <= d <= rosproc.DOMAIN_MAX for d in held)
    finally:
        for d in held:
            rosproc.release_domain(d)


def test_installed_executable_names_setup_when_missing():
    with pytest.raises(FileNotFoundError, match="scripts/setup.sh"):
        rosproc.installed_executable("hexaglide_kinematics", "no_such_exe")
    assert rosproc.entry_module("hexaglide_kinematics", "ik_solver") == "hexaglide_kinematics.ik_node"
    assert rosproc.params(a=1, b=2.5, c=True, d="x", e=[1, 2]) == [
        "-p", "a:=1", "-p", "b:=2.5", "-p", "c:=true", "-p", "d:=x", "-p", "e:=[1,2]"]


def test_stop_escalates_to_sigterm_and_reaps_the_group(proc_manager):
    # a process that ignores SIGINT and leaves a grandchild in its group
    code = textwrap.dedent("""
        import signal, subprocess, sys, time
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(300)'])
        print('grandchild', child.pid, flush=True)
        time.sleep(300)
    """)
    p = proc_manager.start_cmd([sys.executable, "-c", code], name="stubborn")
    m = p.wait_for_log(r"grandchild (\d+)", timeout=20)
    grandchild = int(m.group(1))
    rc = p.stop(timeout=1.0)
    assert p.stopped_by == "SIGTERM" and rc == -signal.SIGTERM
    assert not p.clean_exit()
    # the grandchild was in the same process group and is gone too
    wait_for(lambda: not _pid_alive(grandchild), 5.0, message=f"grandchild {grandchild} survived stop()")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie awaiting its (dead) parent's reaper counts as gone
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def test_can_hub_accepts_a_remote_bus_and_relays_frames(can_hub):
    import can

    assert port_open(can_hub.port)
    with can.Bus(interface="remote", channel=can_hub.url) as a, can.Bus(interface="remote", channel=can_hub.url) as b:
        a.send(can.Message(arbitration_id=0x181, data=bytes(range(8)), is_extended_id=False))
        msg = b.recv(timeout=10.0)
    assert msg is not None and msg.arbitration_id == 0x181 and bytes(msg.data) == bytes(range(8))
    assert can_hub.stop() is not None


def test_free_port_is_bindable():
    import socket

    port = free_port()
    with socket.socket() as s:
        s.bind(("127.0.0.1", port))


@pytest.mark.ros
def test_rclpy_child_and_test_node_share_the_domain(proc_manager):
    from std_msgs.msg import String

    talker = textwrap.dedent("""
        import os, rclpy
        from std_msgs.msg import String
        rclpy.init()
        node = rclpy.create_node('harness_talker')
        pub = node.create_publisher(String, '/hexaglide/test/chatter', 10)
        k = [0]
        def tick():
            k[0] += 1
            pub.publish(String(data=f"{os.environ['ROS_DOMAIN_ID']} {k[0]}"))
        node.create_timer(0.05, tick)
        try:
            rclpy.spin(node)
        except KeyboardInterrupt:
            pass
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
    """)
    p = proc_manager.start_cmd([sys.executable, "-c", talker], name="talker")
    with RosTestNode() as rt:
        got = rt.subscribe_collect("/hexaglide/test/chatter", String)
        msgs = rt.wait_for_messages("/hexaglide/test/chatter", 3, timeout=30)
        assert msgs[0].data.split()[0] == os.environ["ROS_DOMAIN_ID"] == str(rt.domain_id)
        assert got is rt._collected["/hexaglide/test/chatter"]
    rc = p.stop(timeout=10)
    assert p.clean_exit(), (rc, p.stopped_by, p.log_tail())


def test_failed_test_report_would_carry_logs(proc_manager):
    p = proc_manager.start_cmd([sys.executable, "-c", "print('hello from child')"], name="echo")
    p.wait(20)
    (title, text), = proc_manager.logs()
    assert "echo" in title and "hello from child" in text
    assert p.stop() == 0 and p.stopped_by == "exited"


def test_stop_ends_descendants_that_left_the_group(proc_manager):
    """A grandchild in its own session (as a bring-up might start it) is still ended by pid at stop()."""
    code = textwrap.dedent("""
        import subprocess, sys, time
        child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(300)'], start_new_session=True)
        print('grandchild', child.pid, flush=True)
        try:
            time.sleep(300)
        except KeyboardInterrupt:
            pass
    """)
    p = proc_manager.start_cmd([sys.executable, "-c", code], name="spawner")
    grandchild = int(p.wait_for_log(r"grandchild (\d+)", timeout=20).group(1))
    assert os.getpgid(grandchild) != p.pgid
    p.stop(timeout=10, group=False)
    assert p.stopped_by == "SIGINT" and p.clean_exit()
    wait_for(lambda: not _pid_alive(grandchild), 5.0, message=f"grandchild {grandchild} survived stop()")
