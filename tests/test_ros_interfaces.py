"""docs/ros_interfaces.md is what the code gives: the installed nodes' topics and services from the ROS graph, their
parameters from the Param specs, the frames from the robot description (hexaglide_hil.bringup.interfaces_doc).
On a difference: python -m hexaglide_hil.bringup.interfaces_doc --write docs/ros_interfaces.md (inside a network
namespace or with a free ROS_DOMAIN_ID) and review the diff."""
from __future__ import annotations

import difflib

import rosproc


def test_ros_interfaces_doc_is_current(can_bus, ros_env):
    from hexaglide_hil.bringup import interfaces_doc

    graph = interfaces_doc.snapshot(ros_env, {"interface": can_bus.interface, "channel": can_bus.channel,
                                              "port": can_bus.port}, timeout=120.0)
    text = interfaces_doc.render(graph, interfaces_doc.node_params())
    doc = (rosproc.REPO / "docs" / "ros_interfaces.md").read_text()
    diff = "\n".join(difflib.unified_diff(doc.splitlines(), text.splitlines(), "docs/ros_interfaces.md",
                                          "generated", lineterm="", n=1))
    assert doc == text, f"docs/ros_interfaces.md is not current (regenerate it, see the module docstring):\n{diff}"
    for node in ("controller", "mock_drives", "sea_state", "ik_solver", "canopen_driver", "robot_state"):
        assert f"## `{node}`" in text
    assert "`/hexaglide/canopen_driver/slider_1/sdo_read` | canopen_interfaces/srv/CORead" in text
