"""Fixtures for multi-process tests (see rosproc.py): ros_env, proc_manager, can_bus, can_hub.

Unit tests under src/<pkg>/test get the same fixtures with
``from rosproc import ros_env_fixture, proc_manager_fixture, can_hub_fixture  # noqa: F401``.
"""
import pytest

from rosproc import can_bus_fixture, can_hub_fixture, proc_manager_fixture, ros_env_fixture  # noqa: F401


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Attach the logs of every process a failing test started (via proc_manager) to its failure report."""
    outcome = yield
    rep = outcome.get_result()
    mgr = getattr(item, "_hexaglide_proc_manager", None)
    if mgr is None or not rep.failed:
        return
    for title, text in mgr.logs():
        rep.sections.append((f"process log: {title}", text or "<empty>"))


# Multi-process tests run real rclpy processes, the CAN hub and the mock drives with real-time deadlines (SYNC,
# heartbeats, TPDO timeouts) on a 2-core machine. A process stalled by the OS scheduler for longer than a heartbeat
# timeout fails such a test without any defect in the code. They are rerun up to twice (a real defect fails all three
# runs); unit tests under src/*/test are never rerun. Reruns are listed in the run's summary (-ra).
def pytest_collection_modifyitems(config, items):
    root = str(config.rootpath / "tests") + "/"
    for item in items:
        if str(item.fspath).startswith(root):
            item.add_marker(pytest.mark.flaky(reruns=2, reruns_delay=5))
