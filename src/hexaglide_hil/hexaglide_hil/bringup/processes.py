"""Child processes of a bring-up: found where ``ros2 run`` looks, each in its own process group, stopped by pid."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
from pathlib import Path
from typing import Any, Sequence


def find_executable(pkg: str, exe: str) -> str | None:
    """``<prefix>/lib/<pkg>/<exe>`` from AMENT_PREFIX_PATH (where ``ros2 run`` looks)."""
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            cand = Path(prefix) / "lib" / pkg / exe
            if cand.is_file() and os.access(cand, os.X_OK):
                return str(cand)
    here = Path(__file__).resolve()
    for parent in here.parents:   # running from a source checkout: the colcon install next to it
        cand = parent / "ros2_ws" / "install" / pkg / "lib" / pkg / exe
        if cand.is_file():
            return str(cand)
    return None


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def port_open(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.settimeout(0.2)
        return s.connect_ex(("127.0.0.1", port)) == 0


def ros_params(values: dict[str, Any]) -> list[str]:
    out: list[str] = []
    for k, v in values.items():
        if isinstance(v, bool):
            txt = "true" if v else "false"
        elif isinstance(v, (list, tuple)):
            txt = "[" + ",".join(str(x) for x in v) + "]"
        elif isinstance(v, str) and (not v or any(ch in v for ch in " {}:,[]")):
            txt = '"' + v.replace('"', '\\"') + '"'     # a YAML string for rcl's parameter parser
        else:
            txt = str(v)
        out += ["-p", f"{k}:={txt}"]
    return ["--ros-args", *out] if out else []


class Proc:
    """A child process in its own process group, stopped by its pid/pgid only."""

    def __init__(self, name: str, cmd: Sequence[str], env: dict, log_dir: Path):
        self.name = name
        self.log_path = log_dir / f"{name}.log"
        self._log = open(self.log_path, "wb")
        self.popen = subprocess.Popen(list(cmd), env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, start_new_session=True)
        self.pid = self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def tail(self, n: int = 15) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-n:])
        except OSError:
            return ""

    def _signal(self, sig: int) -> None:
        try:
            os.killpg(self.pid, sig)         # the group whose leader is our child (start_new_session)
        except (ProcessLookupError, PermissionError):
            try:
                os.kill(self.pid, sig)
            except ProcessLookupError:
                pass

    def stop(self, grace: float = 10.0) -> int | None:
        if self.alive():
            self._signal(signal.SIGINT)
            try:
                self.popen.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                self._signal(signal.SIGTERM)
                try:
                    self.popen.wait(timeout=3.0)
                except subprocess.TimeoutExpired:
                    self._signal(signal.SIGKILL)
                    self.popen.wait(timeout=3.0)
        self._signal(signal.SIGKILL)          # stragglers left in the group
        self._log.close()
        return self.popen.returncode


