"""The setup/test scripts behave as the README says: idempotent setup, pytest exit 5 counts as failure, CI = test.sh."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import rosproc

REPO = rosproc.REPO


def _run(cmd, **env):
    e = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST_")}
    e.update(env)
    return subprocess.run(cmd, cwd=REPO, env=e, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                          timeout=600)


@pytest.fixture(scope="module")
def venv_ready():
    venv = Path(sys.prefix)
    if not (venv / ".setup_stamp").is_file() or venv.resolve() != (REPO / ".venv").resolve():
        pytest.skip("tests not running from the project venv made by scripts/setup.sh")
    return venv


def test_setup_is_idempotent_and_skips_pip(venv_ready):
    out = _run(["bash", "scripts/setup.sh"], HEXAGLIDE_SKIP_BUILD="1")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "pip skipped" in out.stdout and "colcon build skipped" in out.stdout, out.stdout


def test_stamp_holds_lock_hash_and_python_version(venv_ready):
    import hashlib

    lock_hash = hashlib.sha256((REPO / "requirements.lock").read_bytes()).hexdigest()
    pyv = sys.version.split()[0]
    want = hashlib.sha256(f"{lock_hash}\npython {pyv}\n".encode()).hexdigest()
    assert (venv_ready / ".setup_stamp").read_text().strip() == want


def test_test_sh_treats_no_tests_collected_as_failure(venv_ready):
    out = _run(["bash", "scripts/test.sh", "-q", "tests/test_infra_scripts.py", "-k", "no_such_test_name_xyz"],
               HEXAGLIDE_SKIP_BUILD="1")
    assert out.returncode == 5, out.stdout[-2000:] + out.stderr[-2000:]
    assert "collected no tests" in out.stderr


def test_test_sh_propagates_pytest_failure(venv_ready, tmp_path):
    bad = tmp_path / "test_fails.py"
    bad.write_text("def test_fails():\n    assert 1 == 2\n")
    out = _run(["bash", "scripts/test.sh", "-q", "-p", "no:cacheprovider", str(bad)], HEXAGLIDE_SKIP_BUILD="1")
    assert out.returncode == 1, out.stdout[-2000:]
    assert "1 failed" in out.stdout


def test_ci_run_is_the_readme_test_command():
    text = (REPO / ".ci" / "run").read_text()
    assert "set -euo pipefail" in text and "exec bash scripts/test.sh" in text
    readme = (REPO / "README.md").read_text()
    assert "bash scripts/test.sh" in readme and "bash scripts/hil_session.sh" in readme


def test_scripts_pass_bash_syntax_check():
    for script in ["scripts/setup.sh", "scripts/test.sh", "scripts/hil_session.sh", "scripts/env.sh", ".ci/run"]:
        out = _run(["bash", "-n", script])
        assert out.returncode == 0, f"{script}: {out.stderr}"


def test_system_ros_path_fails_clearly_without_ros(tmp_path):
    out = _run(["bash", "scripts/setup.sh"], HEXAGLIDE_USE_SYSTEM_ROS="1", ROS_DISTRO_DIR=str(tmp_path / "no_ros"))
    assert out.returncode != 0
    assert "setup.bash does not exist" in out.stderr
