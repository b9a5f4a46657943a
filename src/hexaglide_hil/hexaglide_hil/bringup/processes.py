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


def _yaml_string(v: str) -> str:
    """``v`` as rcl's parameter parser reads it back as the same string (quoted when YAML would read a number,
    a bool, null, a mapping or a list)."""
    import yaml
    try:
        plain = yaml.safe_load(v) == v and not any(ch in v for ch in " {}:,[]#&*!|>'\"%@`")
    except yaml.YAMLError:
        plain = False
    return v if plain else '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'


def ros_params(values: dict[str, Any], namespace: str = "") -> list[str]:
    """``--ros-args [-r __ns:=NS] -p key:=value ...`` of ``values`` (strings stay strings whatever they contain)."""
    out: list[str] = ["-r", f"__ns:={namespace}"] if namespace else []
    for k, v in values.items():
        if isinstance(v, bool):
            txt = "true" if v else "false"
        elif isinstance(v, (list, tuple)):
            txt = "[" + ",".join(_yaml_string(x) if isinstance(x, str) else str(x) for x in v) + "]"
        elif isinstance(v, str):
            txt = _yaml_string(v)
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




def _stat(pid: int) -> list[str] | None:
    try:
        with open(f"/proc/{pid}/stat") as f:
            text = f.read()
    except OSError:
        return None
    return text.rsplit(")", 1)[1].split()          # fields after the command name: state, ppid, ...


def descendants(pid: int) -> list[int]:
    """Every live descendant of ``pid`` (children, grandchildren, ...)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            st = _stat(int(entry))
            if st is not None:
                children.setdefault(int(st[1]), []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU time of ``pid`` [s] (None when it is gone)."""
    st = _stat(pid)
    if st is None:
        return None
    tick = os.sysconf("SC_CLK_TCK")
    return (int(st[11]) + int(st[12])) / tick


def process_name(pid: int) -> str:
    """The executable or ``-m`` module a process runs (for CPU tables)."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            argv = [a.decode(errors="replace") for a in f.read().split(b"\0") if a]
    except OSError:
        return str(pid)
    if "-m" in argv[:3]:
        return argv[argv.index("-m") + 1].rsplit(".", 1)[-1]
    return Path(argv[1] if len(argv) > 1 and argv[0].endswith(("python", "python3", "python3.11")) else argv[0]).name


class CpuMeter:
    """CPU use per process of a process tree over a window: ``start()``, then ``stop()`` -> {name: % of a core}."""

    def __init__(self, roots: Sequence[int]):
        self.roots = list(roots)
        self._t0 = 0.0
        self._cpu0: dict[int, float] = {}

    def _pids(self) -> list[int]:
        out = []
        for r in self.roots:
            out += [r] + descendants(r)
        return out

    def start(self) -> None:
        import time
        self._t0 = time.monotonic()
        self._cpu0 = {p: c for p in self._pids() if (c := cpu_seconds(p)) is not None}

    def stop(self) -> list[tuple[str, int, float]]:
        """(name, pid, % of one core) per process alive over the whole window, busiest first."""
        import time
        wall = max(time.monotonic() - self._t0, 1e-9)
        out = []
        for p, c0 in self._cpu0.items():
            c1 = cpu_seconds(p)
            if c1 is not None:
                out.append((process_name(p), p, 100.0 * (c1 - c0) / wall))
        return sorted(out, key=lambda x: -x[2])
