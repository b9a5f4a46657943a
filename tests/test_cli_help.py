"""Every installed executable of the three packages prints its help with --help and exits 0 (no node starts, no
bag is recorded); a bad config path is one line on stderr naming it, exit 2, never a traceback."""
from __future__ import annotations

import subprocess

import pytest

import rosproc

#: executables whose modules are being reworked by others right now (listed in docs/ros_interfaces.md)
NOT_YET: dict = {}


def _executables() -> list[tuple[str, str]]:
    out = []
    for pkg in rosproc.PACKAGES:
        out += [(pkg, exe) for exe in rosproc.console_scripts(pkg)]
    return out


def _run(pkg: str, exe: str, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    path = rosproc.installed_executable(pkg, exe)
    return subprocess.run([str(path), *args], env=rosproc.ros_env(domain_id=1), capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL)


@pytest.mark.parametrize("pkg, exe", _executables())
def test_help_prints_usage_and_exits_0(pkg, exe):
    if (pkg, exe) in NOT_YET:
        pytest.skip(NOT_YET[(pkg, exe)])
    r = _run(pkg, exe, "--help")
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.lstrip().startswith("usage:"), r.stdout[:500]
    assert "Traceback" not in r.stderr


BAD_CONFIG = [
    ("hexaglide_kinematics", "design_study", ["--config", "/nonexistent/x.yaml"]),
    ("hexaglide_kinematics", "hexaglide_urdf", ["--config", "/nonexistent/x.yaml"]),
    ("hexaglide_hil", "hil_session", ["--config", "/nonexistent/x.yaml"]),
    ("hexaglide_kinematics", "ik_solver", ["--ros-args", "-p", "robot_config:=/nonexistent/x.yaml"]),
    ("hexaglide_hil", "controller", ["--ros-args", "-p", "drive_config:=/nonexistent/x.yaml"]),
    ("hexaglide_drivers", "mock_drives", ["--ros-args", "-p", "config:=/nonexistent/x.yaml"]),
    ("hexaglide_hil", "robot_state", ["--ros-args", "-p", "robot_config:=/nonexistent/x.yaml"]),
    ("hexaglide_hil", "sea_state", ["--ros-args", "-p", "rate_hz:=100"]),          # int for a double: named
]


@pytest.mark.parametrize("pkg, exe, args", BAD_CONFIG, ids=[f"{e}" for _, e, _ in BAD_CONFIG])
def test_bad_config_is_one_line_without_traceback(pkg, exe, args):
    r = _run(pkg, exe, *args, timeout=120)
    assert r.returncode in (2, 3), (r.returncode, r.stderr[-2000:])
    assert "Traceback" not in r.stdout + r.stderr
    ours = [ln for ln in r.stderr.splitlines() if ln.startswith(f"{exe}:")]
    if exe == "sea_state":           # refuses through its ERROR status and log (exit 3), naming the parameter
        assert "rate_hz" in r.stdout + r.stderr
    else:
        assert len(ours) == 1 and "/nonexistent/x.yaml" in ours[0], r.stderr


def test_unexpected_argument_is_refused():
    r = _run("hexaglide_kinematics", "ik_solver", "bogus")
    assert r.returncode == 2 and r.stderr.startswith("ik_solver: unexpected argument 'bogus'")
