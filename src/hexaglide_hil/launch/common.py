"""The one description both launch files build (docs/controller.md, "Launch"): arguments, nodes, conditions.

Imported by sim.launch.py and rig.launch.py from this directory; needs launch and launch_ros (apt Jazzy). On the
PyPI install (no launch) ``hil_session`` / ``hil_session --rig`` start the same processes.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, GroupAction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node, PushRosNamespace
from launch_ros.substitutions import FindPackageShare

#: name -> (sim default, rig default, description)
ARGUMENTS = {
    "use_mock": ("true", "false", "start the mock drives (six CiA 402 slaves + the coupled plant)"),
    "can_interface": ("remote", "socketcan", "CAN interface: remote (the can_hub on 127.0.0.1) | socketcan"),
    "can_channel": ("hexaglide", "can0", "CAN channel: the hub's channel or the SocketCAN interface"),
    "hub_port": ("29536", "29536", "TCP port of the can_hub on 127.0.0.1 (can_interface remote)"),
    "record": ("true", "false", "record every topic into bags/<session> (recorder)"),
    "namespace": ("hexaglide", "hexaglide", "namespace of every node (two rigs on one DDS domain)"),
    "params_file": ("", "", "extra ros__parameters YAML for every node (keys like /**/controller:); "
                    "'' = config/launch_params.yaml"),
}
PARAMS_FILE = "launch_params.yaml"          # config/launch_params.yaml: no overrides


def description(rig: bool) -> LaunchDescription:
    """The launch description of the simulated session (rig=False) or of the real rig (rig=True)."""
    arg = {name: LaunchConfiguration(name) for name in ARGUMENTS}
    default_params = PathJoinSubstitution([FindPackageShare("hexaglide_hil"), "config", PARAMS_FILE])
    params_file = PythonExpression(["'", arg["params_file"], "' or '", default_params, "'"])
    hub_needed = PythonExpression(["'", arg["use_mock"], "'.lower() == 'true' and '", arg["can_interface"],
                                   "' == 'remote'"])
    bus = {"bus_interface": arg["can_interface"], "bus_channel": arg["can_channel"]}
    port = PythonExpression([arg["hub_port"], " if '", arg["can_interface"], "' == 'remote' else 0"])
    nodes = [
        PushRosNamespace(arg["namespace"]),
        Node(package="hexaglide_drivers", executable="can_hub", name="can_hub", output="screen",
             arguments=["--port", arg["hub_port"], "--channel", arg["can_channel"]],
             condition=IfCondition(hub_needed)),
        Node(package="hexaglide_drivers", executable="mock_drives", name="mock_drives", output="screen",
             parameters=[params_file, {"interface": arg["can_interface"], "channel": arg["can_channel"],
                                       "port": port}],
             condition=IfCondition(arg["use_mock"])),
        Node(package="hexaglide_hil", executable="controller", name="controller", output="screen",
             parameters=[params_file, dict(bus, bus_port=port,
                                           # simulation homes and arms itself; on the rig the operator does
                                           auto_home=not rig, auto_arm=not rig)]),
        Node(package="hexaglide_hil", executable="sea_state", name="sea_state", output="screen",
             # on the rig the motion waits for ~/start after home + arm
             parameters=[params_file, {"autostart": not rig}]),
        Node(package="hexaglide_hil", executable="recorder", name="recorder", output="screen",
             parameters=[params_file], condition=IfCondition(arg["record"])),
    ]
    declared = [DeclareLaunchArgument(name, default_value=v[1] if rig else v[0], description=v[2])
                for name, v in ARGUMENTS.items()]
    return LaunchDescription(declared + [GroupAction(nodes)])
