"""diagnostic_updater conventions (issue 13): every status the nodes publish is named "<node>: <task>", its
hardware_id is stable (no port, pid or time in it), and config/diagnostic_aggregator.yaml groups every one of them
into exactly one analyzer (no process started: the names come from the node modules)."""
from __future__ import annotations

import re

import pytest
import yaml

import rosproc

REPO = rosproc.REPO
#: node modules whose statuses follow the convention (sea_model_node.py: being reworked, see docs/ros_interfaces.md)
MODULES = ["src/hexaglide_kinematics/hexaglide_kinematics/ik_node.py",
           "src/hexaglide_drivers/hexaglide_drivers/driver_node.py",
           "src/hexaglide_drivers/hexaglide_drivers/mock_node.py",
           "src/hexaglide_hil/hexaglide_hil/control/controller_diagnostics.py",
           "src/hexaglide_hil/hexaglide_hil/sea/sea_state_node.py",
           "src/hexaglide_hil/hexaglide_hil/recording/recorder_node.py"]
SLIDERS = [f"slider_{i}" for i in range(1, 7)]


def published_names() -> list[str]:
    from hexaglide_kinematics import ik_node

    names = [ik_node.DIAG_NAME, "sea_state: setpoints", "recorder: bag", "mock_drives: plant",
             "canopen_driver: bus", "controller: bus"]
    names += [f"controller: {t}" for t in ("state", "timing", "setpoints", "tracking")]
    for s in SLIDERS:
        names += [f"mock_drives: {s}", f"canopen_driver: {s}", f"controller: {s}"]
    return names


def _matches(rule: dict, name: str) -> bool:
    """diagnostic_aggregator GenericAnalyzer matching: startswith / contains / name / expected / regex."""
    as_list = lambda v: [v] if isinstance(v, str) else list(v or [])  # noqa: E731
    return (any(name.startswith(p) for p in as_list(rule.get("startswith")))
            or any(p in name for p in as_list(rule.get("contains")))
            or name in as_list(rule.get("name")) or name in as_list(rule.get("expected"))
            or any(re.search(p, name) for p in as_list(rule.get("regex"))))


def test_every_status_falls_into_exactly_one_analyzer():
    cfg = yaml.safe_load((REPO / "config" / "diagnostic_aggregator.yaml").read_text())
    params = cfg["analyzers"]["ros__parameters"]
    analyzers = {k: v for k, v in params.items() if isinstance(v, dict)}
    assert all(v["type"] == "diagnostic_aggregator/GenericAnalyzer" and v.get("path") for v in analyzers.values())
    for name in published_names():
        groups = [k for k, v in analyzers.items() if _matches(v, name)]
        assert len(groups) == 1, f"{name!r} matches {groups}"
    assert _matches(analyzers["setpoints"], "sea_model: model")        # the sea model's status, once renamed


@pytest.mark.parametrize("module", MODULES)
def test_status_names_are_node_colon_task_and_hardware_ids_are_stable(module):
    text = (REPO / module).read_text()
    names = re.findall(r"(?:name=|DIAG_NAME = )(f?)(['\"])(.*?)\2", text)
    statuses = [(f, n) for f, _, n in names if ":" in n]
    assert statuses, f"{module}: no DiagnosticStatus name found"
    for is_f, n in statuses:
        assert re.fullmatch(r"(\{NODE\}|\{self\.get_name\(\)\}|[a-z_]+): \S.*", n), f"{module}: {n!r}"
    for hw in re.findall(r"hardware_id=(f?['\"][^'\"]*['\"])", text):
        assert not re.search(r"port|pid|time|\{self\.p\[", hw), f"{module}: unstable hardware_id {hw}"


def test_master_hardware_ids_carry_no_port():
    """The bus status of the drive master (shared by controller and canopen_driver) names interface and channel."""
    text = (REPO / "src/hexaglide_drivers/hexaglide_drivers/diagnostics.py").read_text()
    ids = re.findall(r'"hardware_id": (f"[^"]*")', text)
    assert ids and all("port" not in i and "url" not in i.lower() for i in ids), ids
