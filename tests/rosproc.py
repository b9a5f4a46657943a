"""Shared harness for multi-process tests: start the INSTALLED executables as real processes and clean up by pid.

Typical use (pytest fixtures from tests/conftest.py; unit tests under src/<pkg>/test can ``from rosproc import ...``
the same fixtures)::

    def test_ik_node(proc_manager):
        proc = proc_manager.start('hexaglide_kinematics', 'ik_solver', ros_args=params(frame_id='hexaglide_base'))
        with RosTestNode() as rt:
            got = rt.subscribe_collect('/hexaglide/ik/joint_states', JointState)
            pub = rt.publisher('/hexaglide/setpoint/pose', PoseStamped)
            rt.wait_for_subscribers(pub)
            pub.publish(msg)
            rt.wait_for_messages('/hexaglide/ik/joint_states', 1, timeout=20)
        assert proc.stop() is not None and proc.stopped_by == 'SIGINT'

Rules it enforces: DDS discovery limited to localhost (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``), a
``ROS_DOMAIN_ID`` per test (1..101, reserved across concurrent test runs on this machine with a lock file), the
environment of ``ros2_ws/install/setup.bash``, every child in its own process group, stopped with SIGINT, then
SIGTERM, then SIGKILL of that pid/pgid only, logs in a file per process.
"""
from __future__ import annotations

import atexit
import contextlib
import fcntl
import os
import random
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import pytest

REPO = Path(__file__).resolve().parents[1]
WS = REPO / "ros2_ws"
INSTALL = WS / "install"
PACKAGES = ("hexaglide_kinematics", "hexaglide_drivers", "hexaglide_hil")
DOMAIN_MIN, DOMAIN_MAX = 1, 101
_LOCK_DIR = Path(tempfile.gettempdir()) / "hexaglide_ros_domains"
SETUP_HINT = "run `bash scripts/setup.sh` (venv + `cd ros2_ws && colcon build`) first"

# ----------------------------------------------------------------------------------------------------------------
# environment
# ----------------------------------------------------------------------------------------------------------------
_install_env_cache: dict[str, str] | None = None
_install_env_lock = threading.Lock()


def install_env() -> dict[str, str]:
    """os.environ extended by ``source ros2_ws/install/setup.bash`` (computed once per process, cached)."""
    global _install_env_cache
    with _install_env_lock:
        if _install_env_cache is None:
            setup = INSTALL / "setup.bash"
            if not setup.is_file():
                raise FileNotFoundError(f"{setup} does not exist: {SETUP_HINT}")
            out = subprocess.run(
                ["bash", "-c", 'set +u; source "$1" >/dev/null 2>&1 || exit 97; env -0', "bash", str(setup)],
                env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.PIPE, check=False, timeout=60)
            if out.returncode != 0:
                raise RuntimeError(f"sourcing {setup} failed (rc {out.returncode}): {out.stderr.decode(errors='replace')}"
                                   f"; {SETUP_HINT}")
            env: dict[str, str] = {}
            for item in out.stdout.split(b"\0"):
                if b"=" in item:
                    k, _, v = item.partition(b"=")
                    env[k.decode()] = v.decode(errors="replace")
            for k in ("_", "SHLVL", "OLDPWD", "PWD"):
                env.pop(k, None)
            _install_env_cache = env
        return dict(_install_env_cache)


class _DomainReservation:
    """ROS_DOMAIN_IDs held by this process (flock on /tmp/hexaglide_ros_domains/<id>.lock; freed on exit)."""

    def __init__(self) -> None:
        self.held: dict[int, int] = {}  # domain -> fd
        self.lock = threading.Lock()

    def acquire(self) -> int:
        _LOCK_DIR.mkdir(parents=True, exist_ok=True)
        ids = list(range(DOMAIN_MIN, DOMAIN_MAX + 1))
        rng = random.Random(os.getpid() ^ time.monotonic_ns())
        start = rng.randrange(len(ids))
        with self.lock:
            for k in range(len(ids)):
                dom = ids[(start + k) % len(ids)]
                if dom in self.held:
                    continue
                path = _LOCK_DIR / f"{dom}.lock"
                fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:
                    os.close(fd)
                    continue
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                self.held[dom] = fd
                return dom
        raise RuntimeError(f"all ROS domain ids {DOMAIN_MIN}..{DOMAIN_MAX} are reserved by other test runs")

    def release(self, dom: int) -> None:
        with self.lock:
            fd = self.held.pop(dom, None)
        if fd is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_UN)
            finally:
                os.close(fd)


_domains = _DomainReservation()
_run_domain: int | None = None
_active_domain: int | None = None


def allocate_domain() -> int:
    """A ROS_DOMAIN_ID in 1..101 not used by any other test process on this machine (until release_domain)."""
    return _domains.acquire()


def release_domain(domain_id: int) -> None:
    _domains.release(domain_id)


def run_domain() -> int:
    """The domain of this test run when no test-scoped domain is active (reserved once per process)."""
    global _run_domain
    if _run_domain is None:
        _run_domain = allocate_domain()
    return _run_domain


def current_domain() -> int:
    """The active test's domain (set by the ``ros_env`` fixture / :func:`use_domain`), else the run's domain."""
    return _active_domain if _active_domain is not None else run_domain()


def ros_env(domain_id: int | None = None, **overrides: str) -> dict[str, str]:
    """Environment for a child process: install/setup.bash env + localhost-only DDS + the given/current domain."""
    env = install_env()
    if sys.prefix != getattr(sys, "base_prefix", sys.prefix):  # running from a venv: its bin first on PATH
        env["PATH"] = os.path.join(sys.prefix, "bin") + os.pathsep + env.get("PATH", "")
        env["VIRTUAL_ENV"] = sys.prefix
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy; conflicts are warned about
    env.pop("ROS_STATIC_PEERS", None)
    env["ROS_DOMAIN_ID"] = str(current_domain() if domain_id is None else int(domain_id))
    env["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
    env["PYTHONUNBUFFERED"] = "1"
    env["RCUTILS_COLORIZED_OUTPUT"] = "0"
    env.update({k: str(v) for k, v in overrides.items()})
    return env


_ROS_KEYS = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "RMW_IMPLEMENTATION", "ROS_LOCALHOST_ONLY")


class use_domain:
    """Context manager: make ``domain_id`` the active domain for children AND this process's rclpy (os.environ)."""

    def __init__(self, domain_id: int):
        self.domain_id = int(domain_id)
        self._saved: dict[str, str | None] = {}
        self._prev_active: int | None = None

    def __enter__(self) -> int:
        global _active_domain
        self._saved = {k: os.environ.get(k) for k in _ROS_KEYS}
        self._prev_active = _active_domain
        os.environ["ROS_DOMAIN_ID"] = str(self.domain_id)
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        os.environ["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
        os.environ.pop("ROS_LOCALHOST_ONLY", None)
        _active_domain = self.domain_id
        return self.domain_id

    def __exit__(self, *exc: Any) -> None:
        global _active_domain
        for k, v in self._saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        _active_domain = self._prev_active


@contextlib.contextmanager
def ros_context(domain_id: int | None = None):
    """A private rclpy context (no signal handlers) on ``domain_id`` (default: the active ROS_DOMAIN_ID of
    this process, set by the ``ros_env`` fixture), shut down on exit."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ["ROS_DOMAIN_ID"]) if domain_id is None else int(domain_id),
               signal_handler_options=SignalHandlerOptions.NO)
    try:
        yield context
    finally:
        rclpy.shutdown(context=context)


# ----------------------------------------------------------------------------------------------------------------
# executables
# ----------------------------------------------------------------------------------------------------------------
def installed_executable(pkg: str, exe: str) -> Path:
    """ros2_ws/install/<pkg>/lib/<pkg>/<exe> (where `ros2 run` looks); clear failure when it is not built."""
    path = INSTALL / pkg / "lib" / pkg / exe
    if not path.is_file() or not os.access(path, os.X_OK):
        raise FileNotFoundError(f"installed executable {path} not found: {SETUP_HINT} "
                                f"(and check the console_scripts entry '{exe}' in src/{pkg}/setup.cfg)")
    return path


def console_scripts(pkg: str) -> dict[str, tuple[str, str]]:
    """exe -> (module, function) of the console_scripts src/<pkg>/setup.cfg declares."""
    import configparser
    cfg = configparser.ConfigParser()
    cfg.read(REPO / "src" / pkg / "setup.cfg", encoding="utf-8")
    out = {}
    for line in cfg.get("options.entry_points", "console_scripts", fallback="").splitlines():
        m = re.fullmatch(r"\s*(\w+)\s*=\s*([\w.]+)\s*:\s*(\w+)\s*", line)
        if m:
            out[m.group(1)] = (m.group(2), m.group(3))
    return out


def entry_module(pkg: str, exe: str) -> str:
    """The module named by the console_scripts entry ``exe`` in src/<pkg>/setup.cfg (e.g. 'hexaglide_hil.bringup.hil_session')."""
    try:
        return console_scripts(pkg)[exe][0]
    except KeyError:
        raise KeyError(f"src/{pkg}/setup.cfg declares no console_scripts entry '{exe}'") from None


def module_source(module: str) -> Path:
    """Source file of a project module, e.g. 'hexaglide_hil.bringup.hil_session' -> src/hexaglide_hil/hexaglide_hil/bringup/hil_session.py."""
    pkg = module.split(".")[0]
    return REPO / "src" / pkg / (module.replace(".", "/") + ".py")


def missing_entry_reason(pkg: str, exe: str) -> str | None:
    """None when the entry module of ``exe`` exists in the source tree, else a skip reason naming the file."""
    src = module_source(entry_module(pkg, exe))
    if src.is_file():
        return None
    return f"{pkg}/{exe}: entry module {src.relative_to(REPO)} does not exist yet"


def _check_entry_installed(pkg: str, exe: str) -> None:
    """Fail clearly when the executable's entry module is not in the install (stale build) instead of a traceback."""
    try:
        module = entry_module(pkg, exe)
    except (KeyError, OSError):
        return
    rel = module.replace(".", "/")
    roots = list((INSTALL / pkg / "lib").glob("python3*/site-packages"))
    if roots and not any((r / f"{rel}.py").is_file() or (r / rel / "__init__.py").is_file() for r in roots):
        raise FileNotFoundError(f"{module} (entry of {pkg}/{exe}) is not installed under {INSTALL / pkg}: "
                                f"the build is stale or the module does not exist; {SETUP_HINT}")


def params(**values: Any) -> list[str]:
    """``--ros-args`` parameter list: params(rate=50.0, frame_id='x', on=True) -> ['-p', 'rate:=50.0', ...]."""
    out: list[str] = []
    for k, v in values.items():
        out += ["-p", f"{k}:={_param_text(v)}"]
    return out


def _param_text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ",".join(_param_text(x) for x in v) + "]"
    if isinstance(v, str):
        return v if v else "''"
    return repr(v) if isinstance(v, float) else str(v)


class ManagedProcess:
    """A child process in its own process group, logging to one file (stdout + stderr)."""

    def __init__(self, name: str, cmd: Sequence[str], popen: subprocess.Popen, log_path: Path):
        self.name = name
        self.cmd = list(cmd)
        self.popen = popen
        self.pid = popen.pid
        self.pgid = popen.pid  # start_new_session=True: the child leads its own group
        self.log_path = Path(log_path)
        self.stopped_by: str | None = None  # 'exited' | 'SIGINT' | 'SIGTERM' | 'SIGKILL' after stop()
        self.port: int | None = None
        self.url: str | None = None
        self.channel: str | None = None

    def __repr__(self) -> str:
        return f"<ManagedProcess {self.name} pid={self.pid} rc={self.popen.poll()}>"

    @property
    def returncode(self) -> int | None:
        return self.popen.poll()

    def alive(self) -> bool:
        return self.popen.poll() is None

    def log_text(self) -> str:
        try:
            return self.log_path.read_text(encoding="utf-8", errors="replace")
        except FileNotFoundError:
            return ""

    def log_tail(self, lines: int = 60) -> str:
        return "\n".join(self.log_text().splitlines()[-lines:])

    def wait_for_log(self, pattern: str, timeout: float = 20.0) -> re.Match:
        """Wait until the log matches the regex ``pattern``; fails early (with the log) if the process exits."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        while True:
            m = rx.search(self.log_text())
            if m:
                return m
            if not self.alive():
                raise RuntimeError(f"{self.name} exited (rc {self.returncode}) before its log matched {pattern!r}:\n"
                                   f"{self.log_tail()}")
            if time.monotonic() > deadline:
                raise TimeoutError(f"{self.name}: log did not match {pattern!r} within {timeout} s:\n{self.log_tail()}")
            time.sleep(0.05)

    def wait(self, timeout: float | None = None) -> int:
        return self.popen.wait(timeout)

    def _signal_group(self, sig: int) -> bool:
        try:
            os.killpg(self.pgid, sig)
            return True
        except ProcessLookupError:
            return False
        except PermissionError:
            return False

    def stop(self, timeout: float = 10.0, group: bool = True) -> int:
        """SIGINT, then SIGTERM, then SIGKILL (each to this pid's process group; ``group=False``: SIGINT to the pid
        only, so a bring-up can shut its children down in order); returns the exit code."""
        descendants = _descendants(self.pid)  # before the leader dies and its children get reparented
        if self.popen.poll() is not None:
            self.stopped_by = self.stopped_by or "exited"
        else:
            for sig, name, wait_s in ((signal.SIGINT, "SIGINT", timeout), (signal.SIGTERM, "SIGTERM", 5.0),
                                      (signal.SIGKILL, "SIGKILL", 5.0)):
                if sig == signal.SIGINT and not group:
                    try:
                        self.popen.send_signal(sig)
                    except ProcessLookupError:
                        pass
                elif not self._signal_group(sig):
                    try:
                        self.popen.send_signal(sig)
                    except ProcessLookupError:
                        pass
                try:
                    self.popen.wait(wait_s)
                    self.stopped_by = name
                    break
                except subprocess.TimeoutExpired:
                    continue
        # reap anything the child left in its group (grandchildren) so no process outlives the test
        if self._signal_group(0):
            self._signal_group(signal.SIGTERM)
            t_end = time.monotonic() + 3.0
            while self._signal_group(0) and time.monotonic() < t_end:
                time.sleep(0.05)
            self._signal_group(signal.SIGKILL)
        # descendants that left the group (own session/group) are ended by pid too
        _end_pids(descendants)
        _unregister(self)
        return self.popen.wait(5.0)

    def clean_exit(self) -> bool:
        """True when stop() ended it with SIGINT (or it had exited) and the exit code says "interrupted/ok"."""
        rc = self.popen.poll()
        return self.stopped_by in ("SIGINT", "exited") and rc in (0, -signal.SIGINT, 128 + signal.SIGINT)

    def __enter__(self) -> "ManagedProcess":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.stop()


def _start_time(pid: int) -> str | None:
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            fields = fh.read().rsplit(b")", 1)[1].split()
        return None if fields[0] == b"Z" else fields[19].decode()
    except (OSError, IndexError):
        return None


def _descendants(pid: int) -> dict[int, str]:
    """All live descendants of ``pid`` (from /proc/<pid>/task/*/children) -> their start time (pid-reuse guard)."""
    out: dict[int, str] = {}
    todo = [pid]
    while todo:
        p = todo.pop()
        for task in Path(f"/proc/{p}/task").glob("*"):
            try:
                kids = [int(x) for x in (task / "children").read_text().split()]
            except OSError:
                continue
            for k in kids:
                st = _start_time(k)
                if st is not None and k not in out:
                    out[k] = st
                    todo.append(k)
    return out


def _end_pids(pids: dict[int, str], grace: float = 3.0) -> None:
    """SIGTERM, then SIGKILL, the processes still alive with the same start time."""
    alive = lambda: [p for p, st in pids.items() if _start_time(p) == st]  # noqa: E731
    left = alive()
    if not left:
        return
    for p in left:
        try:
            os.kill(p, signal.SIGTERM)
        except OSError:
            pass
    t_end = time.monotonic() + grace
    while alive() and time.monotonic() < t_end:
        time.sleep(0.05)
    for p in alive():
        try:
            os.kill(p, signal.SIGKILL)
        except OSError:
            pass


_running: list[ManagedProcess] = []
_running_lock = threading.Lock()
_default_log_dir: Path | None = None


def _register(p: ManagedProcess) -> None:
    with _running_lock:
        _running.append(p)


def _unregister(p: ManagedProcess) -> None:
    with _running_lock:
        if p in _running:
            _running.remove(p)


def _log_dir(log_dir: Path | None) -> Path:
    global _default_log_dir
    if log_dir is not None:
        Path(log_dir).mkdir(parents=True, exist_ok=True)
        return Path(log_dir)
    if _default_log_dir is None:
        _default_log_dir = Path(tempfile.mkdtemp(prefix="hexaglide_rosproc_"))
    return _default_log_dir


def _unique_log(dirpath: Path, name: str) -> Path:
    base = re.sub(r"[^\w.-]", "_", name)
    p = dirpath / f"{base}.log"
    k = 1
    while p.exists():
        k += 1
        p = dirpath / f"{base}.{k}.log"
    return p


def start_process(cmd: Sequence[str], name: str | None = None, env: Mapping[str, str] | None = None,
                  log_path: str | os.PathLike | None = None, cwd: str | os.PathLike | None = None,
                  log_dir: Path | None = None) -> ManagedProcess:
    """Start any command in its own process group with stdout+stderr to a log file; registered for stop_all()."""
    cmd = [str(c) for c in cmd]
    name = name or Path(cmd[0]).name
    d = _log_dir(log_dir)
    lp = Path(log_path) if log_path is not None else _unique_log(d, name)
    lp.parent.mkdir(parents=True, exist_ok=True)
    with open(lp, "wb") as fh:
        fh.write(f"$ {' '.join(cmd)}\n".encode())
        fh.flush()
        popen = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=fh, stderr=subprocess.STDOUT,
                                 env=dict(env) if env is not None else None, cwd=str(cwd) if cwd else str(d),
                                 start_new_session=True)
    proc = ManagedProcess(name, cmd, popen, lp)
    _register(proc)
    return proc


def start_installed(pkg: str, exe: str, args: Iterable[Any] = (), env: Mapping[str, str] | None = None,
                    ros_args: Iterable[Any] | None = None, log_path: str | os.PathLike | None = None,
                    log_dir: Path | None = None, cwd: str | os.PathLike | None = None) -> ManagedProcess:
    """Run ros2_ws/install/<pkg>/lib/<pkg>/<exe> [args] [--ros-args ros_args] with ros_env() unless env is given."""
    path = installed_executable(pkg, exe)
    _check_entry_installed(pkg, exe)
    cmd = [str(path), *[str(a) for a in args]]
    if ros_args:
        cmd += ["--ros-args", *[str(a) for a in ros_args]]
    if env is None:
        env = ros_env()
    return start_process(cmd, name=exe, env=env, log_path=log_path, cwd=cwd, log_dir=log_dir)


def stop_all(timeout: float = 10.0) -> None:
    """Stop every process this module started that is still registered (newest first)."""
    with _running_lock:
        procs = list(reversed(_running))
    for p in procs:
        try:
            p.stop(timeout)
        except Exception:  # noqa: BLE001 - cleanup must go on for the others
            pass


atexit.register(stop_all, 3.0)


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def port_open(port: int, host: str = "127.0.0.1") -> bool:
    try:
        with socket.create_connection((host, port), timeout=0.2):
            return True
    except OSError:
        return False


def start_can_hub(port: int | None = None, channel: str = "hexaglide", env: Mapping[str, str] | None = None,
                  log_path: str | os.PathLike | None = None, log_dir: Path | None = None,
                  timeout: float = 20.0) -> ManagedProcess:
    """python-can-remote hub on 127.0.0.1 (``python -m can_remote -i virtual -c <channel>``), ready to connect.

    The returned process has ``.port``, ``.channel`` and ``.url`` (``ws://127.0.0.1:<port>/``, the channel of
    ``can.Bus(interface='remote', channel=url)``).
    """
    last_err: Exception | None = None
    for _ in range(3):  # the free port can be taken between free_port() and the hub's bind: retry
        p = free_port() if port is None else int(port)
        cmd = [sys.executable, "-m", "can_remote", "-i", "virtual", "-c", channel, "-H", "127.0.0.1", "-p", str(p)]
        proc = start_process(cmd, name=f"can_hub_{p}", env=env if env is not None else dict(os.environ),
                             log_path=log_path, log_dir=log_dir)
        proc.port, proc.channel, proc.url = p, channel, f"ws://127.0.0.1:{p}/"
        try:
            wait_for(lambda: port_open(p) or (not proc.alive() and "exited"), timeout, 0.05,
                     message=f"CAN hub on 127.0.0.1:{p} did not accept connections")
            if proc.alive():
                return proc
            last_err = RuntimeError(f"CAN hub exited (rc {proc.returncode}):\n{proc.log_tail()}")
        except TimeoutError as e:
            last_err = TimeoutError(f"{e}:\n{proc.log_tail()}")
        proc.stop(3.0)
        if port is not None:
            break
    raise last_err  # type: ignore[misc]


def wait_for(predicate: Callable[[], Any], timeout: float = 10.0, interval: float = 0.05,
             message: str | None = None, raise_on_timeout: bool = True) -> Any:
    """Poll ``predicate`` until it returns something truthy (returned); TimeoutError after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while True:
        val = predicate()
        if val:
            return val
        if time.monotonic() >= deadline:
            if raise_on_timeout:
                raise TimeoutError(message or f"condition {getattr(predicate, '__name__', predicate)} not met "
                                              f"within {timeout} s")
            return val
        time.sleep(interval)


# ----------------------------------------------------------------------------------------------------------------
# process manager + fixtures
# ----------------------------------------------------------------------------------------------------------------
class ProcessManager:
    """Per-test owner of child processes: same domain/env for all, logs in the test's tmp dir, stop_all at teardown."""

    def __init__(self, env: Mapping[str, str], log_dir: Path):
        self.env = dict(env)
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env.setdefault("ROS_LOG_DIR", str(self.log_dir / "ros_log"))
        self.procs: list[ManagedProcess] = []

    def start(self, pkg: str, exe: str, args: Iterable[Any] = (), ros_args: Iterable[Any] | None = None,
              env: Mapping[str, str] | None = None, log_path: str | os.PathLike | None = None,
              **env_overrides: str) -> ManagedProcess:
        """start_installed with this test's environment (``env`` entries and keyword overrides merged over it)."""
        e = dict(self.env)
        if env:
            e.update(env)
        e.update({k: str(v) for k, v in env_overrides.items()})
        p = start_installed(pkg, exe, args, env=e, ros_args=ros_args, log_path=log_path, log_dir=self.log_dir)
        self.procs.append(p)
        return p

    def start_cmd(self, cmd: Sequence[Any], name: str | None = None, env: Mapping[str, str] | None = None,
                  log_path: str | os.PathLike | None = None) -> ManagedProcess:
        e = dict(self.env)
        if env:
            e.update(env)
        p = start_process(cmd, name=name, env=e, log_path=log_path, log_dir=self.log_dir)
        self.procs.append(p)
        return p

    def start_can_hub(self, port: int | None = None, channel: str = "hexaglide") -> ManagedProcess:
        p = start_can_hub(port, channel, env=self.env, log_dir=self.log_dir)
        self.procs.append(p)
        return p

    def stop_all(self, timeout: float = 10.0) -> None:
        for p in reversed(self.procs):
            try:
                p.stop(timeout)
            except Exception:  # noqa: BLE001
                pass

    def logs(self, tail: int = 80) -> list[tuple[str, str]]:
        return [(f"{p.name} (pid {p.pid}, rc {p.returncode}, {p.log_path})", p.log_tail(tail)) for p in self.procs]


@pytest.fixture(name="ros_env")
def ros_env_fixture():
    """A unique ROS_DOMAIN_ID for this test (also put into os.environ for in-test rclpy); yields the child env."""
    dom = allocate_domain()
    try:
        with use_domain(dom):
            yield ros_env(dom)
    finally:
        release_domain(dom)


@pytest.fixture(name="proc_manager")
def proc_manager_fixture(ros_env, tmp_path, request):
    """Start installed executables for this test; everything is stopped by pid at teardown, even on failure."""
    mgr = ProcessManager(ros_env, tmp_path / "proc_logs")
    request.node._hexaglide_proc_manager = mgr
    try:
        yield mgr
    finally:
        mgr.stop_all()


@pytest.fixture(name="can_hub")
def can_hub_fixture(proc_manager):
    """A python-can-remote hub on 127.0.0.1:<free port>, channel 'hexaglide'; ``.url`` for can.Bus(interface='remote')."""
    return proc_manager.start_can_hub()


class BusSpec:
    """The CAN bus of one test: ``udp_multicast`` on a port of its own inside the run's private namespace, else a
    hub started for the test. ``controller_params()`` / ``mock_params()`` / ``drive_overrides()`` configure nodes and
    in-test masters for it."""

    GROUP = "239.74.163.2"

    def __init__(self, interface: str, channel: str, port: int):
        self.interface, self.channel, self.port = interface, channel, port

    def controller_params(self) -> dict:
        return {"bus_interface": self.interface, "bus_channel": self.channel, "bus_port": self.port}

    def mock_params(self) -> dict:
        return {"interface": self.interface, "channel": self.channel, "port": self.port}

    def drive_overrides(self) -> dict:
        return {"bus": {"interface": self.interface, "channel": self.channel, "port": self.port}}

    def __repr__(self) -> str:
        return f"BusSpec({self.interface} {self.channel}:{self.port})"


def enter_netns(pid: int) -> None:
    """Move the calling thread into the network namespace of process ``pid`` (threads it starts follow)."""
    import ctypes
    fd = os.open(f"/proc/{pid}/ns/net", os.O_RDONLY)
    try:
        if ctypes.CDLL(None, use_errno=True).setns(fd, 0x40000000) != 0:
            raise OSError(ctypes.get_errno(), f"setns into the network namespace of pid {pid}")
    finally:
        os.close(fd)


def private_network() -> bool:
    """True when this test run lives in its private network namespace (conftest.py at the repository root)."""
    return os.environ.get("HEXAGLIDE_TEST_NET") == "private"


def udp_port() -> int:
    """A free UDP port (for a test's own multicast bus)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(name="can_bus")
def can_bus_fixture(proc_manager):
    """The test's CAN bus (:class:`BusSpec`): kernel-mediated multicast in the private namespace, else a hub."""
    if private_network():
        return BusSpec("udp_multicast", BusSpec.GROUP, udp_port())
    hub = proc_manager.start_can_hub()
    return BusSpec("remote", hub.channel, hub.port)


# ----------------------------------------------------------------------------------------------------------------
# in-test rclpy node
# ----------------------------------------------------------------------------------------------------------------
class RosTestNode:
    """An rclpy node in its own context on the test's domain, spun in a background thread.

    ``with RosTestNode() as rt:`` -> ``rt.subscribe_collect(topic, Type)`` (live list), ``rt.wait_for_messages``,
    ``rt.publisher``, ``rt.wait_for_subscribers``, ``rt.wait_for_publishers``, ``rt.call_service``.
    """

    def __init__(self, name: str = "hexaglide_test_probe", domain_id: int | None = None,
                 netns_pid: int | None = None, discovery_range: str = "LOCALHOST"):
        self.name = name
        self.domain_id = current_domain() if domain_id is None else int(domain_id)
        self.netns_pid = netns_pid          # live in the network namespace of this process (tests/netlab.py)
        self.discovery_range = discovery_range
        self.context = None
        self.node = None
        self.executor = None
        self._thread: threading.Thread | None = None
        self._running = threading.Event()
        self._lock = threading.Lock()
        self._collected: dict[str, list] = {}
        self._subs: dict[str, Any] = {}

    def __enter__(self) -> "RosTestNode":
        if self.netns_pid is None:
            self._start()
            return self
        # DDS sockets and threads belong to the namespace of the thread that creates them: create everything
        # (and the spin thread) from a thread that joined the namespace first
        error: list[BaseException] = []

        def in_namespace() -> None:
            try:
                enter_netns(self.netns_pid)
                self._start()
            except BaseException as e:  # noqa: BLE001 - re-raised in the caller's thread
                error.append(e)
        th = threading.Thread(target=in_namespace, name=f"{self.name}-netns")
        th.start()
        th.join(60)
        if error:
            raise error[0]
        return self

    def _start(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        # the rmw reads the discovery range from this process's environment at init
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = self.discovery_range
        os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=self.domain_id, signal_handler_options=SignalHandlerOptions.NO)
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        try:
            self.node = rclpy.create_node(self.name, context=self.context)
            self.executor = SingleThreadedExecutor(context=self.context)
            self.executor.add_node(self.node)
        except Exception:
            rclpy.shutdown(context=self.context)
            raise
        self._running.set()
        self._thread = threading.Thread(target=self._spin, name=f"{self.name}-spin", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self._running.is_set() and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # noqa: BLE001 - shutdown races end the loop
                if self._running.is_set() and self.context.ok():
                    raise
                break

    def __exit__(self, *exc: Any) -> None:
        import rclpy

        self._running.clear()
        if self._thread is not None:
            self._thread.join(5.0)
        try:
            if self.executor is not None:
                self.executor.shutdown(timeout_sec=1.0)
            if self.node is not None:
                self.node.destroy_node()
        finally:
            if self.context is not None and self.context.ok():
                rclpy.shutdown(context=self.context)

    # -- pub/sub -------------------------------------------------------------------------------------------------
    def subscribe_collect(self, topic: str, msg_type: Any, qos: Any = 10) -> list:
        """Subscribe and append every message to the returned list (thread-safe appends; read it any time)."""
        if topic in self._collected:
            return self._collected[topic]
        box: list = []

        def cb(msg: Any) -> None:
            with self._lock:
                box.append(msg)

        self._collected[topic] = box
        self._subs[topic] = self.node.create_subscription(msg_type, topic, cb, qos)
        return box

    def messages(self, topic: str) -> list:
        with self._lock:
            return list(self._collected[topic])

    def wait_for_messages(self, topic: str, n: int = 1, timeout: float = 20.0,
                          predicate: Callable[[Any], bool] | None = None) -> list:
        """Wait until ``n`` messages (matching ``predicate``, if given) arrived on a subscribe_collect'ed topic."""
        if topic not in self._collected:
            raise KeyError(f"{topic}: call subscribe_collect(topic, Type) first")

        def matching() -> list:
            with self._lock:
                msgs = list(self._collected[topic])
            return [m for m in msgs if predicate is None or predicate(m)]

        deadline = time.monotonic() + timeout
        while True:
            got = matching()
            if len(got) >= n:
                return got
            if time.monotonic() >= deadline:
                raise TimeoutError(f"{topic}: got {len(got)} of {n} messages within {timeout} s on domain "
                                   f"{self.domain_id}; visible topics: {self.topics()}")
            time.sleep(0.02)

    def publisher(self, topic: str, msg_type: Any, qos: Any = 10) -> Any:
        return self.node.create_publisher(msg_type, topic, qos)

    def topics(self) -> dict[str, list[str]]:
        return dict(self.node.get_topic_names_and_types())

    def wait_for_subscribers(self, publisher: Any, n: int = 1, timeout: float = 20.0) -> int:
        """Wait until ``n`` subscriptions matched a publisher (so a first message is not lost to discovery)."""
        return wait_for(lambda: publisher.get_subscription_count() >= n and publisher.get_subscription_count(),
                        timeout, 0.02, message=f"{publisher.topic_name}: no {n} subscriber(s) within {timeout} s "
                                               f"(domain {self.domain_id})")

    def wait_for_publishers(self, topic: str, n: int = 1, timeout: float = 20.0) -> int:
        return wait_for(lambda: self.node.count_publishers(topic) >= n and self.node.count_publishers(topic),
                        timeout, 0.02, message=f"{topic}: no {n} publisher(s) within {timeout} s "
                                               f"(domain {self.domain_id}); visible topics: {self.topics()}")

    def call_service(self, srv_type: Any, name: str, request: Any = None, timeout: float = 20.0) -> Any:
        """Call a service (waiting for it to appear) and return the response."""
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise TimeoutError(f"service {name} not available within {timeout} s (domain {self.domain_id})")
            fut = client.call_async(request if request is not None else srv_type.Request())
            wait_for(fut.done, timeout, 0.01, message=f"service {name}: no response within {timeout} s")
            return fut.result()
        finally:
            self.node.destroy_client(client)
