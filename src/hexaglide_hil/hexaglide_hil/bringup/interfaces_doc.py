"""docs/ros_interfaces.md from the code: every node's topics and services as the running nodes create them (the ROS
graph), its parameters from its Param specs (description, default, range, read-only), and the TF frames from the
robot description.

    python -m hexaglide_hil.bringup.interfaces_doc --write docs/ros_interfaces.md     # regenerate
    python -m hexaglide_hil.bringup.interfaces_doc --check docs/ros_interfaces.md     # what the test does

It starts mock_drives, controller, sea_state, ik_solver, canopen_driver (not configured), robot_state and recorder
as installed executables on a bus of their own (``--bus-interface/--bus-channel/--bus-port``), reads each node's
endpoints from the graph once they are stable, and stops them by pid.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Sequence

from hexaglide_kinematics import description, names
from hexaglide_kinematics.ros_node import Param, params_table

from .processes import Proc, find_executable, ros_params

#: (package, executable, node name, namespace, extra parameters): what the table covers
NODES = [
    ("hexaglide_drivers", "mock_drives", "mock_drives", "/hexaglide", {}),
    ("hexaglide_hil", "controller", "controller", "/hexaglide", {"drive_overrides":
                                                                  "{cycle: {period: 0.01}}"}),
    ("hexaglide_hil", "sea_state", "sea_state", "/hexaglide", {"autostart": False, "duration": 30.0}),
    ("hexaglide_kinematics", "ik_solver", "ik_solver", "/hexaglide", {}),
    ("hexaglide_drivers", "canopen_driver", "canopen_driver", "/hexaglide", {"autostart": False}),
    ("hexaglide_hil", "robot_state", "robot_state", "/hexaglide", {}),
    ("hexaglide_hil", "recorder", "recorder", "/", {}),
]
#: endpoints every rclpy node has (left out of the tables, named once in the header)
STANDARD_TOPICS = {"/rosout", "/parameter_events"}
STANDARD_SERVICES = ("/describe_parameters", "/get_parameter_types", "/get_parameters", "/list_parameters",
                     "/set_parameters", "/set_parameters_atomically", "/get_type_description")


def node_params() -> dict[str, list[Param]]:
    """The Param specs of every node, from its module."""
    from hexaglide_drivers import driver_node, mock_node
    from hexaglide_kinematics import ik_node

    from ..control import robot_state
    from ..control.controller_params import CONTROLLER_PARAMS, NODE_PARAMS
    from ..recording import recorder_node
    from ..sea import sea_state_node

    return {"mock_drives": list(mock_node.PARAMS), "controller": list(CONTROLLER_PARAMS + NODE_PARAMS),
            "sea_state": list(sea_state_node.PARAMS), "ik_solver": list(ik_node.PARAMS),
            "canopen_driver": list(driver_node.PARAMS), "robot_state": list(robot_state.PARAMS), "recorder": list(recorder_node.PARAMS)}


def _graph(node: Any, name: str, ns: str) -> dict[str, list[tuple[str, str]]]:
    def rows(pairs):
        return sorted((n, ", ".join(t)) for n, t in pairs)
    pubs = [(n, t) for n, t in node.get_publisher_names_and_types_by_node(name, ns) if n not in STANDARD_TOPICS]
    subs = [(n, t) for n, t in node.get_subscriber_names_and_types_by_node(name, ns) if n not in STANDARD_TOPICS]
    srvs = [(n, t) for n, t in node.get_service_names_and_types_by_node(name, ns)
            if not n.endswith(STANDARD_SERVICES)]
    return {"publishes": rows(pubs), "subscribes": rows(subs), "services": rows(srvs)}


def snapshot(env: dict[str, str], bus: dict[str, Any], timeout: float = 120.0) -> dict[str, dict]:
    """Start the nodes, wait until each one's endpoints have been stable for 3 s, return them."""
    import rclpy

    log_dir = Path(tempfile.mkdtemp(prefix="interfaces_doc_"))
    bag_dir = Path(tempfile.mkdtemp(prefix="interfaces_doc_bag_"))
    procs: list[Proc] = []
    try:
        for pkg, exe, _, _, extra in NODES:
            p = dict(extra)
            if exe == "mock_drives":
                p.update(interface=bus["interface"], channel=bus["channel"], port=bus["port"])
            elif exe in ("controller",):
                p.update(bus_interface=bus["interface"], bus_channel=bus["channel"], bus_port=bus["port"])
            elif exe == "canopen_driver":
                p.update(interface=bus["interface"], channel=bus["channel"], port=bus["port"])
            elif exe == "recorder":
                p.update(bag_dir=str(bag_dir), session="interfaces")
            path = find_executable(pkg, exe)
            if path is None:
                raise RuntimeError(f"{pkg}/{exe} is not installed: run bash scripts/setup.sh")
            procs.append(Proc(exe, [path, *ros_params(p)], env, log_dir))
        rclpy.init(domain_id=int(env.get("ROS_DOMAIN_ID", "0")))
        probe = rclpy.create_node("interfaces_doc_probe")
        try:
            last: dict[str, dict] = {}
            stable_since = time.monotonic()
            t_end = time.monotonic() + timeout
            while time.monotonic() < t_end:
                rclpy.spin_once(probe, timeout_sec=0.2)
                for p in procs:
                    if not p.alive():
                        raise RuntimeError(f"{p.name} exited with {p.popen.returncode}:\n{p.tail(30)}")
                present = set(probe.get_node_names_and_namespaces())
                now = {name: _graph(probe, name, ns) for _, _, name, ns, _ in NODES if (name, ns) in present}
                if now != last:
                    last, stable_since = now, time.monotonic()
                elif len(now) == len(NODES) and time.monotonic() - stable_since > 3.0 and all(
                        v["publishes"] for v in now.values()):
                    return now
            raise TimeoutError(f"the graph did not settle within {timeout} s; nodes seen: {sorted(last)}")
        finally:
            probe.destroy_node()
            rclpy.try_shutdown()
    finally:
        for p in reversed(procs):
            p.stop(grace=20.0 if p.name == "controller" else 8.0)


def _frames_table() -> list[str]:
    from hexaglide_kinematics import load_robot

    robot = load_robot()
    rows = [(t.parent, t.child, "/tf_static (fixed joint)") for t in description.static_transforms(robot)]
    rows += [(t.parent, t.child, "/tf (measured state)")
             for t in description.moving_transforms(robot, robot.ik(robot.home_pose), robot.home_pose)]
    rows.append((names.BASE_FRAME, names.PLATFORM_REFERENCE_FRAME, "/tf (delay-aligned commanded TCP pose)"))
    return ["| parent | child | published on |", "|---|---|---|"] + [f"| `{p}` | `{c}` | {w} |" for p, c, w in rows]


def render(graph: dict[str, dict], params: dict[str, list[Param]]) -> str:
    L = ["# ROS interfaces", "",
         "Generated by `python -m hexaglide_hil.bringup.interfaces_doc --write docs/ros_interfaces.md` from the code:",
         "topics and services as the running nodes create them (ROS graph), parameters from each node's `Param`",
         "specs, frames from the robot description; `tests/test_ros_interfaces.py` checks it is current. Every node",
         "also has `/rosout`, `/parameter_events` and the standard parameter services (left out). Names are relative",
         f"to the node's namespace (default `/{names.DEFAULT_NAMESPACE}`, `--ros-args -r __ns:=/rig2`); `/tf`,",
         "`/tf_static` and `/diagnostics` stay absolute. Diagnostics are named `<node>: <task>`",
         "(config/diagnostic_aggregator.yaml groups them).", ""]
    for pkg, exe, name, ns, _ in NODES:
        g = dict(graph.get(name, {"publishes": [], "subscribes": [], "services": []}))
        L += [f"## `{name}` ({pkg}/{exe}, namespace `{ns}`)", ""]
        if name == "recorder":           # it subscribes every topic of the graph as it appears
            g["subscribes"] = []
            L += ["subscribes every topic of the graph (docs/recording.md)", ""]
        for kind in ("publishes", "subscribes", "services"):
            if g[kind]:
                L += [f"**{kind}**", "", "| name | type |", "|---|---|"]
                L += [f"| `{n}` | {t} |" for n, t in g[kind]] + [""]
        rows = params_table(params.get(name, []))
        if rows:
            L += ["**parameters**", "", "| name | default | range | changes | description |", "|---|---|---|---|---|"]
            L += [f"| `{r[0]}` | `{r[1]}` | {r[2] or '-'} | {r[3]} | {r[4].replace('|', '/')} |" for r in rows] + [""]
    L += ["## Frames", "",
          "The closed chain as open chains (hexaglide_kinematics/description.py): the controller publishes every",
          "moving joint of the URDF on `/tf` from the measured sliders and their FK, so RViz / Foxglove place every",
          "link (`robot_description`, std_msgs/String, latched). Foxglove's 3D panel: add a URDF layer with source",
          "*Topic* `/hexaglide/robot_description` (or remap it to `/robot_description`, which Foxglove lists by",
          "itself), fixed frame `hexaglide_base`; it needs tf2_msgs/msg/TFMessage on `/tf` and `/tf_static` and",
          "std_msgs/msg/String for the description (joint states are not used for the links). Message headers:",
          "setpoints, platform/pose, joint states in `hexaglide_base`; `tracking_error` in",
          "`hexaglide_platform_reference`; `balance/wrench` in `hexaglide_platform` (moment about the TCP).", ""]
    L += _frames_table()
    return "\n".join(L) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="interfaces_doc", description=__doc__.split("\n\n")[0])
    ap.add_argument("--write", default="", help="write the markdown here")
    ap.add_argument("--check", default="", help="exit 1 when this file differs from what the code gives")
    ap.add_argument("--bus-interface", default="udp_multicast")
    ap.add_argument("--bus-channel", default="239.74.163.2")
    ap.add_argument("--bus-port", type=int, default=47001)
    a = ap.parse_args(argv)
    text = render(snapshot(dict(os.environ), {"interface": a.bus_interface, "channel": a.bus_channel,
                                              "port": a.bus_port}), node_params())
    if a.write:
        Path(a.write).write_text(text, encoding="utf-8")
    if a.check and Path(a.check).read_text(encoding="utf-8") != text:
        print(f"interfaces_doc: {a.check} is not current: regenerate with --write", file=sys.stderr)
        return 1
    if not (a.write or a.check):
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
