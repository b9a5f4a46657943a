"""sim.launch.py and rig.launch.py (src/hexaglide_hil/launch): installed to share/, the five arguments declared, and
every executable and parameter file they name exists. Where launch / launch_ros are importable (apt Jazzy) the
descriptions are also built by launch itself and the simulated one is run briefly; on the PyPI install they are not
importable and only the static checks run."""
from __future__ import annotations

import ast
import importlib.util
import re
from pathlib import Path

import pytest

import rosproc

LAUNCH_DIR = rosproc.REPO / "src" / "hexaglide_hil" / "launch"
FILES = ("sim.launch.py", "rig.launch.py")
REQUIRED_ARGS = {"use_mock", "can_interface", "record", "namespace", "params_file"}


def _common() -> ast.Module:
    return ast.parse((LAUNCH_DIR / "common.py").read_text())


def _nodes(tree: ast.Module) -> list[dict]:
    out = []
    for call in ast.walk(tree):
        if isinstance(call, ast.Call) and getattr(call.func, "id", "") == "Node":
            kw = {k.arg: k.value for k in call.keywords}
            out.append({k: v.value for k, v in kw.items() if isinstance(v, ast.Constant)})
    return out


def _arguments(tree: ast.Module) -> dict:
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "ARGUMENTS":
            return ast.literal_eval(node.value)
    raise AssertionError("common.py defines no ARGUMENTS")


@pytest.mark.parametrize("name", FILES)
def test_launch_file_is_installed_and_builds_on_the_common_description(name):
    text = (LAUNCH_DIR / name).read_text()
    assert "def generate_launch_description" in text
    assert re.search(rf"description\(rig={'True' if name.startswith('rig') else 'False'}\)", text)
    for f in (name, "common.py"):
        inst = rosproc.INSTALL / "hexaglide_hil" / "share" / "hexaglide_hil" / "launch" / f
        assert inst.is_file(), f"{inst} missing: run bash scripts/setup.sh"


def test_arguments_executables_and_parameter_files_exist():
    tree = _common()
    args = _arguments(tree)
    assert REQUIRED_ARGS <= set(args)
    assert args["can_interface"][1] == "socketcan" and args["can_channel"][1] == "can0"   # the rig: can0
    assert args["use_mock"][1] == "false"                                                 # ... no mock
    nodes = _nodes(tree)
    assert {(n["package"], n["executable"]) for n in nodes} == {
        ("hexaglide_drivers", "can_hub"), ("hexaglide_drivers", "mock_drives"), ("hexaglide_hil", "controller"),
        ("hexaglide_hil", "sea_state"), ("hexaglide_hil", "recorder")}
    for n in nodes:
        rosproc.installed_executable(n["package"], n["executable"])       # raises with a hint when absent
        rosproc.entry_module(n["package"], n["executable"])
    yaml_names = {c.value for c in ast.walk(tree) if isinstance(c, ast.Constant) and isinstance(c.value, str)
                  and re.fullmatch(r"[\w./-]+\.yaml", c.value)}
    assert yaml_names, "no parameter file named"
    for y in yaml_names:
        assert (rosproc.REPO / "config" / y).is_file(), y
        assert (rosproc.INSTALL / "hexaglide_hil" / "share" / "hexaglide_hil" / "config" / y).is_file(), y
    # the hub only with the mock on the remote interface: the rig (socketcan, no mock) starts none
    src = (LAUNCH_DIR / "common.py").read_text()
    assert "hub_needed" in src and "condition=IfCondition(hub_needed)" in src


def test_launch_parameter_file_is_valid_ros_parameters():
    import yaml

    data = yaml.safe_load((rosproc.REPO / "config" / "launch_params.yaml").read_text())
    assert all("ros__parameters" in v for v in data.values())


@pytest.mark.skipif(importlib.util.find_spec("launch") is None or importlib.util.find_spec("launch_ros") is None,
                    reason="launch / launch_ros are not installable from PyPI (apt Jazzy has them)")
@pytest.mark.parametrize("name", FILES)
def test_launch_description_with_launch(name):
    from launch.actions import DeclareLaunchArgument
    from launch.launch_description_sources import PythonLaunchDescriptionSource

    src = PythonLaunchDescriptionSource(str(LAUNCH_DIR / name))
    ld = src.get_launch_description(None)
    declared = {e.name for e in ld.entities if isinstance(e, DeclareLaunchArgument)}
    assert REQUIRED_ARGS <= declared


@pytest.mark.skipif(importlib.util.find_spec("launch") is None or importlib.util.find_spec("launch_ros") is None,
                    reason="launch / launch_ros are not installable from PyPI (apt Jazzy has them)")
def test_sim_launch_brings_up_joint_states(proc_manager):
    import shutil

    from sensor_msgs.msg import JointState

    ros2 = shutil.which("ros2")
    if ros2 is None:
        pytest.skip("ros2 CLI not on PATH")
    proc_manager.start_cmd([ros2, "launch", "hexaglide_hil", "sim.launch.py", "record:=false",
                            f"hub_port:={rosproc.free_port()}"], name="sim_launch")
    with rosproc.RosTestNode() as rt:
        rt.subscribe_collect("/hexaglide/joint_states", JointState)
        rt.wait_for_messages("/hexaglide/joint_states", 3, timeout=120)
