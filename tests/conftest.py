"""Fixtures for multi-process tests (see rosproc.py): ros_env, proc_manager, can_hub.

Unit tests under src/<pkg>/test get the same fixtures with
``from rosproc import ros_env_fixture, proc_manager_fixture, can_hub_fixture  # noqa: F401``.
"""
import pytest

from rosproc import can_hub_fixture, proc_manager_fixture, ros_env_fixture  # noqa: F401  (fixtures)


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
