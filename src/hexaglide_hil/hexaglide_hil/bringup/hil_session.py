"""``hil_session``: bring-up of a whole simulated HIL session, then a summary of how well it tracked.

Starts, each as its installed executable in its own process group (ROS launch is not installable here):
the CAN hub (``can_hub``, 127.0.0.1, a free port), the mock drives (``mock_drives``), the controller
(``controller``), the recorder (``recorder``, when installed), and the setpoint source: ``sea_state`` (default
JONSWAP sea state, ``--mode prescribed``) or ``sea_model`` (``--mode closed_loop``: the floating-body model driven
by the mock balance wrench, the mock drives applying the rotor thrust model). DDS stays on loopback
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) in a domain of its own. It homes and arms through the controller's
services, runs ``--duration`` seconds of motion, prints RMS and max TCP tracking error per DoF, peak slider forces
against the drive limits and the cycle timing, then stops every process it started (SIGINT -> soft park, then
SIGTERM/SIGKILL by pid), also on Ctrl-C and on errors.

    hil_session                       # 60 s of the embedded JONSWAP sea state
    hil_session --duration 20 --mode closed_loop
"""
from __future__ import annotations

import argparse
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Sequence

from hexaglide_kinematics.configio import ConfigError, Section, load_yaml

from .session_summary import SessionStats

EXIT_OK, EXIT_START_FAILED, EXIT_CONFIG, EXIT_INTERRUPTED = 0, 1, 2, 130


# ----------------------------------------------------------------------------------------------- processes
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


# ----------------------------------------------------------------------------------------------- session
class Session:
    def __init__(self, args: argparse.Namespace, cfg: dict):
        self.args = args
        self.cfg = cfg
        self.procs: list[Proc] = []
        self.log_dir = Path(tempfile.mkdtemp(prefix="hil_session_"))
        self.domain = args.domain_id if args.domain_id is not None else random.randint(120, 230)
        self.env = dict(os.environ)
        self.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.env["ROS_DOMAIN_ID"] = str(self.domain)
        self.env.pop("ROS_STATIC_PEERS", None)
        self.env["PYTHONUNBUFFERED"] = "1"
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        os.environ["ROS_DOMAIN_ID"] = str(self.domain)
        self.stats = SessionStats()

    def say(self, text: str) -> None:
        print(f"[hil_session] {text}", flush=True)

    def start(self, pkg: str, exe: str, args: Sequence[str] = ()) -> Proc:
        path = find_executable(pkg, exe)
        if path is None:
            raise RuntimeError(f"executable {pkg}/{exe} not installed (build: cd ros2_ws && colcon build; "
                               f"source ros2_ws/install/setup.bash)")
        p = Proc(exe, [path, *args], self.env, self.log_dir)
        self.procs.append(p)
        self.say(f"started {exe} (pid {p.pid})")
        return p

    def stop_all(self) -> None:
        # reverse start order: the source first, the controller parks, then recorder, mock drives, hub
        for p in reversed(self.procs):
            rc = p.stop(grace=40.0 if p.name == "controller" else 8.0)
            self.say(f"stopped {p.name} (pid {p.pid}, exit {rc})")
        self.procs.clear()

    def check_alive(self) -> None:
        for p in self.procs:
            if not p.alive():
                raise RuntimeError(f"{p.name} exited with {p.popen.returncode}:\n{p.tail()}")

    def run(self) -> int:
        a, c = self.args, self.cfg
        channel = f"hexaglide_{os.getpid()}"
        port = free_port()
        self.say(f"ROS_DOMAIN_ID={self.domain} (localhost only), CAN hub 127.0.0.1:{port}, logs in {self.log_dir}")
        self.start("hexaglide_drivers", "can_hub", ["--port", str(port), "--channel", channel])
        t_end = time.monotonic() + 10.0
        while not port_open(port):
            self.check_alive()
            if time.monotonic() > t_end:
                raise RuntimeError("CAN hub did not open its port")
            time.sleep(0.05)
        bus = {"bus_interface": "remote", "bus_channel": channel, "bus_port": port}
        mock = {"interface": "remote", "channel": channel, "port": port}
        if a.mode == "closed_loop":
            mock["aero_model"] = "rotor_thrust"
        over = a.drive_overrides if a.drive_overrides is not None else c.get("drive_overrides", "")
        if over:
            mock["overrides"] = over
        mock.update(c.get("mock_params") or {})
        self.start("hexaglide_drivers", "mock_drives", ros_params(mock))
        ctl = dict(bus)
        if over:
            ctl["drive_overrides"] = over
        if a.feedforward:
            ctl["feedforward"] = a.feedforward
        ctl.update(c.get("controller_params") or {})
        self.start("hexaglide_hil", "controller", ros_params(ctl))
        if c.get("record", True) and not a.no_record:
            if find_executable("hexaglide_hil", "recorder") is not None and _module_exists("hexaglide_hil.recording.recorder_node"):
                rec = {"bag_dir": str(Path(c.get("bags_dir", "bags")).resolve()),
                       "session": time.strftime("hil_%Y%m%d_%H%M%S", time.gmtime())}
                self.start("hexaglide_hil", "recorder", ros_params(rec))
            else:
                self.say("recorder not installed: session not recorded")

        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        rclpy.init()
        node = rclpy.create_node("hil_session")
        try:
            return self._drive(node, port)
        finally:
            node.destroy_node()
            rclpy.try_shutdown()

    def _drive(self, node, port: int) -> int:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import TwistStamped
        from sensor_msgs.msg import JointState
        from std_srvs.srv import Trigger

        a, c = self.args, self.cfg
        st = self.stats
        node.create_subscription(TwistStamped, "/hexaglide/tracking_error", lambda m: st.add_error(
            [m.twist.linear.x, m.twist.linear.y, m.twist.linear.z,
             m.twist.angular.x, m.twist.angular.y, m.twist.angular.z], m.header.frame_id), 50)
        node.create_subscription(JointState, "/hexaglide/sliders/state",
                                 lambda m: st.add_force(list(m.effort)) if len(m.effort) == 6 else None, 50)

        def on_diag(msg):
            for s in msg.status:
                if s.name.startswith("hexaglide/controller"):
                    st.add_diagnostic(s.name, {kv.key: kv.value for kv in s.values})
        node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 50)

        def spin_for(seconds: float) -> None:
            t_end = time.monotonic() + seconds
            while time.monotonic() < t_end:
                rclpy.spin_once(node, timeout_sec=min(0.05, max(t_end - time.monotonic(), 0.0)))

        def call(name: str, timeout: float) -> tuple[bool, str]:
            cli = node.create_client(Trigger, f"/hexaglide/controller/{name}")
            try:
                t_end = time.monotonic() + timeout
                while not cli.wait_for_service(timeout_sec=0.2):
                    self.check_alive()
                    if time.monotonic() > t_end:
                        return False, f"service /hexaglide/controller/{name} not available"
                fut = cli.call_async(Trigger.Request())
                while not fut.done():
                    rclpy.spin_once(node, timeout_sec=0.05)
                    if time.monotonic() > t_end + 10.0:
                        return False, f"{name}: no answer"
                r = fut.result()
                return bool(r.success), r.message
            finally:
                node.destroy_client(cli)

        startup = float(c.get("startup_timeout", 60.0))
        t_end = time.monotonic() + startup
        for step in ("home", "arm"):
            while True:
                self.check_alive()
                ok, msg = call(step, max(t_end - time.monotonic(), 1.0))
                if ok:
                    self.say(f"{step}: {msg}")
                    break
                if time.monotonic() > t_end:
                    raise RuntimeError(f"{step} failed within {startup} s: {msg}")
                spin_for(0.5)

        settle = float(c.get("settle_time", 3.0))
        if a.mode == "closed_loop":
            src = dict(c.get("sea_state_params") or {})
            self.start("hexaglide_hil", "sea_model", ros_params(src))
        else:
            src = {"duration": a.duration + settle + 2.0}
            if c.get("sea_state_config"):
                src["preset"] = c["sea_state_config"]
            src.update(c.get("sea_state_params") or {})
            self.start("hexaglide_hil", "sea_state", ros_params(src))
        self.say(f"soft start, then {a.duration:.0f} s of {'closed-loop sea model' if a.mode == 'closed_loop' else 'sea state'}")
        spin_for(settle)
        self.check_alive()
        st.collecting = True
        t_run = time.monotonic() + a.duration
        next_note = time.monotonic() + 10.0
        while time.monotonic() < t_run:
            spin_for(min(1.0, t_run - time.monotonic()))
            self.check_alive()
            if time.monotonic() >= next_note:
                next_note += 10.0
                rms = st.rms
                self.say(f"{a.duration - (t_run - time.monotonic()):5.0f} s: state {st.controller.get('state', '?')}, "
                         f"RMS x {rms[0] * 1e3:.3f} mm, z {rms[2] * 1e3:.3f} mm, "
                         f"missed deadlines {st.timing.get('missed_deadlines', '?')}")
        st.collecting = False
        spin_for(1.0)      # the last timing diagnostics
        print(st.report(f"HIL session: {a.duration:.0f} s, mode {a.mode}"), flush=True)
        if st.n_err == 0:
            self.say("WARNING: no tracking-error samples while tracking (did the controller track?)")
            return EXIT_START_FAILED
        return EXIT_OK


def _module_exists(name: str) -> bool:
    import importlib.util
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        return False


def load_session_config(path: str = "session.yaml") -> dict:
    data, resolved = load_yaml(path)
    sec = Section(data, resolved.name).section("session")
    return {
        "mode": sec.string("mode", "prescribed", choices=("prescribed", "closed_loop")),
        "duration": sec.number("duration", 60.0, min=0.0, min_exclusive=True),
        "sea_state_config": sec.string("sea_state_config", ""),
        "record": sec.boolean("record", True),
        "bags_dir": sec.string("bags_dir", "bags"),
        "startup_timeout": sec.number("startup_timeout", 60.0, min=1.0),
        "settle_time": sec.number("settle_time", 3.0, min=0.0),
        "drive_overrides": sec.string("drive_overrides", ""),
        "controller_params": dict(sec.raw("controller_params", {}) or {}),
        "mock_params": dict(sec.raw("mock_params", {}) or {}),
        "sea_state_params": dict(sec.raw("sea_state_params", {}) or {}),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="hil_session", description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="session.yaml", help="session config (config/session.yaml)")
    ap.add_argument("--duration", type=float, default=None, help="seconds of motion (default: session.duration)")
    ap.add_argument("--mode", choices=("prescribed", "closed_loop"), default=None,
                    help="prescribed waves (sea_state) or the closed-loop sea model (sea_model)")
    ap.add_argument("--feedforward", choices=("none", "merlet", "full"), default=None)
    ap.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: random 120..230)")
    ap.add_argument("--no-record", action="store_true", help="do not start the recorder")
    ap.add_argument("--drive-overrides", default=None,
                    help="YAML mapping merged over drives.yaml (default: session.drive_overrides)")
    args = ap.parse_args(argv)
    try:
        cfg = load_session_config(args.config)
    except ConfigError as exc:
        print(f"hil_session: configuration error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    args.duration = cfg["duration"] if args.duration is None else args.duration
    args.mode = cfg["mode"] if args.mode is None else args.mode
    if args.duration <= 0:
        print("hil_session: --duration: expected a number > 0", file=sys.stderr)
        return EXIT_CONFIG
    session = Session(args, cfg)
    interrupted = threading.Event()

    def on_term(signum, frame):
        interrupted.set()
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, on_term)
    rc = EXIT_START_FAILED
    try:
        rc = session.run()
    except KeyboardInterrupt:
        session.say("interrupted: stopping every process")
        rc = EXIT_INTERRUPTED
    except Exception as exc:  # noqa: BLE001 - reported, then everything is stopped
        session.say(f"ERROR: {exc}")
        rc = EXIT_START_FAILED
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)   # a second Ctrl-C must not abort the cleanup
        session.stop_all()
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if rc != EXIT_OK:
        session.say(f"logs: {session.log_dir}")
    else:
        shutil.rmtree(session.log_dir, ignore_errors=True)
    return rc


if __name__ == "__main__":
    sys.exit(main())
