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


# Every test has a timeout (pytest-timeout; on expiry it prints the stack of every thread): 60 s for unit tests
# (pytest.ini), 180 s for the multi-process tests under tests/. Nothing is rerun: a test that fails once has a
# defect, in the code or in the test.
MULTI_PROCESS_TIMEOUT = 180


def pytest_collection_modifyitems(config, items):
    root = str(config.rootpath / "tests") + "/"
    for item in items:
        if str(item.fspath).startswith(root) and item.get_closest_marker("timeout") is None:
            item.add_marker(pytest.mark.timeout(MULTI_PROCESS_TIMEOUT))
