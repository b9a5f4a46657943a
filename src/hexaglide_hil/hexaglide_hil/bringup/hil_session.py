"""``hil_session``: bring-up of a whole HIL session, then a summary of how well it tracked.

Simulated (default): the session first moves itself into a private network namespace (only ``lo``, multicast on
it), so the CAN bus is python-can's ``udp_multicast`` mediated by the kernel (no hub process) and the session's
DDS traffic stays inside; it prints the ``nsenter`` line that joins it (RViz, ``ros2 topic``, ...). Where
namespaces are not permitted it falls back to the CAN hub on 127.0.0.1 and says so. It starts, each as its
installed executable in its own process group: the mock drives (``mock_drives``: firmware and plant in a child
process without rclpy), the controller (``controller``: the ROS adapter, which starts the real-time core), the
recorder and the setpoint source: ``sea_state`` (``--mode prescribed``) or ``sea_model`` (``--mode closed_loop``).
It homes and arms through the controller's services, runs ``--duration`` seconds, prints the TCP tracking error
per DoF, the peak slider forces against the drive limits and the cycle timing, then stops every process it started
(SIGINT -> soft park, then SIGTERM/SIGKILL by pid), also on Ctrl-C and on errors.

``--rig``: the real rig on SocketCAN (``can0``): no namespace, no mock, no hub. ``--replay BAG``: the setpoints
recorded in an earlier session are driven into this one (``replay --redrive``: it refuses a bag of another robot
config or frame; the controller soft-starts onto it and its supervisor checks every point).

    hil_session                       # 60 s of the embedded JONSWAP sea state, simulated
    hil_session --duration 20 --mode closed_loop --note "controller B, blade pitch 2 deg"
    hil_session --replay bags/hil_20261215_101500 --note "same sea, controller B"
    hil_session --rig --can-channel can0
"""
from __future__ import annotations

import argparse
import os
import random
import re
import shutil
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Sequence

from hexaglide_kinematics.configio import ConfigError, Section, load_yaml

from .processes import CpuMeter, Proc, find_executable, free_port, port_open, ros_params
from .session_summary import SessionStats

EXIT_OK, EXIT_START_FAILED, EXIT_CONFIG, EXIT_INTERRUPTED = 0, 1, 2, 130
MULTICAST_GROUP = "239.74.163.2"      # inside the session's own namespace: no other session can hear it
SETPOINT_TOPIC = "/hexaglide/setpoint/trajectory"      # as recorded: replay re-drives it (remapped by --namespace)


class Session:
    """The processes of one session, started in order and stopped in reverse."""

    def __init__(self, args: argparse.Namespace, cfg: dict, transport: str):
        self.args = args
        self.cfg = cfg
        self.transport = transport                  # udp_multicast | remote | socketcan
        self.procs: list[Proc] = []
        self.log_dir = Path(tempfile.mkdtemp(prefix="hil_session_"))
        self.domain = args.domain_id if args.domain_id is not None else random.randint(120, 230)
        self.env = dict(os.environ)
        if not args.rig:
            self.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
            self.env.pop("ROS_STATIC_PEERS", None)
        self.env["ROS_DOMAIN_ID"] = str(self.domain)
        self.env["PYTHONUNBUFFERED"] = "1"
        os.environ.update({k: self.env[k] for k in ("ROS_DOMAIN_ID",)})
        if not args.rig:
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.stats = SessionStats()
        self.ns = "/" + args.namespace.strip("/")
        self.ctl_services = f"{self.ns}/controller"
        self.source: Proc | None = None
        self.bag: Path | None = None        # the bag this session records (None: not recorded)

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

    def _replay_ended(self) -> None:
        """The re-drive's replay exited: its own lines (the checks it made) into the session's output; an exit
        other than 0 means it refused the bag (or failed) and ends the session with an error."""
        src = self.source
        own = re.compile(r"^replay:|\[(\w+\.)*replay\]: ")
        lines = [ln for ln in src.log_path.read_text(errors="replace").splitlines() if own.search(ln)]
        for ln in lines[-8:]:
            self.say(ln)
        self.procs.remove(src)
        rc = src.stop()
        if rc != 0:
            raise RuntimeError(f"replay exited with {rc}:\n{src.tail(5)}")
        self.say("the re-driven setpoints ended")

    # -------------------------------------------------------------------- bring-up
    def _bus(self) -> tuple[dict, dict]:
        """(controller bus parameters, mock bus parameters) of the session's transport."""
        a = self.args
        if self.transport == "socketcan":
            return {"bus_interface": "socketcan", "bus_channel": a.can_channel}, {}
        if self.transport == "udp_multicast":
            port = free_port()
            self.say(f"CAN bus: udp_multicast {MULTICAST_GROUP}:{port} in the private namespace (kernel, no hub)")
            return ({"bus_interface": "udp_multicast", "bus_channel": MULTICAST_GROUP, "bus_port": port},
                    {"interface": "udp_multicast", "channel": MULTICAST_GROUP, "port": port})
        channel, port = "hexaglide", free_port()
        self.start("hexaglide_drivers", "can_hub", ["--port", str(port), "--channel", channel])
        t_end = time.monotonic() + 10.0
        while not port_open(port):
            self.check_alive()
            if time.monotonic() > t_end:
                raise RuntimeError("CAN hub did not open its port")
            time.sleep(0.05)
        self.say(f"CAN bus: hub ws://127.0.0.1:{port}/ (fallback: no private network namespace)")
        return ({"bus_interface": "remote", "bus_channel": channel, "bus_port": port},
                {"interface": "remote", "channel": channel, "port": port})

    def run(self) -> int:
        a, c = self.args, self.cfg
        self.say(f"ROS_DOMAIN_ID={self.domain}, logs in {self.log_dir}")
        if self.transport == "udp_multicast":
            self.say(f"network: private namespace; join it with: nsenter --net=/proc/{os.getpid()}/ns/net bash")
        ctl_bus, mock_bus = self._bus()
        over = a.drive_overrides if a.drive_overrides is not None else c["drive_overrides"]
        if not a.rig:
            mock = dict(mock_bus)
            if a.mode == "closed_loop":
                mock["aero_model"] = "rotor_thrust"
            if over:
                mock["overrides"] = over
            mock.update(c["mock_params"])
            self.start("hexaglide_drivers", "mock_drives", ros_params(mock, self.ns))
        ctl = dict(ctl_bus)
        if over:
            ctl["drive_overrides"] = over
        if a.feedforward:
            ctl["feedforward"] = a.feedforward
        ctl.update(c["controller_params"])
        self.start("hexaglide_hil", "controller", ros_params(ctl, self.ns))
        if c["record"] and not a.no_record:
            rec = {"bag_dir": str(Path(a.bags_dir or c["bags_dir"]).resolve()),
                   "session": time.strftime("hil_%Y%m%d_%H%M%S", time.gmtime())}
            self.bag = Path(rec["bag_dir"]) / rec["session"]
            self.say(f"recording every topic to {self.bag}")
            if a.note:
                rec["note"] = a.note
            self.start("hexaglide_hil", "recorder", ros_params(rec, self.ns))
        import rclpy
        rclpy.init()
        node = rclpy.create_node("hil_session")
        try:
            return self._drive(node)
        finally:
            node.destroy_node()
            rclpy.try_shutdown()

    def _start_when_recorded(self, node, spin_for, call, topic: str, timeout: float) -> None:
        """Wait (bounded) until the recorder subscribes ``topic``, then start the sea state's motion clock
        (``sea_state/start``; it holds the start pose until then). The recorder finds a new topic by polling the
        graph, up to a second after it appears: started at once, the sea lost up to 2.2 s of its beginning in the
        bag (docs/recording.md)."""
        t_end = time.monotonic() + timeout
        # the recorder subscribes from its node "recorder_subscriptions" (recording.recorder)
        while not any(i.node_name.startswith("recorder") for i in node.get_subscriptions_info_by_topic(topic)):
            self.check_alive()
            if time.monotonic() > t_end:
                raise RuntimeError(f"the recorder did not subscribe {topic} within {timeout} s")
            spin_for(0.05)
        ok, msg = call("start", max(t_end - time.monotonic(), 5.0), f"{self.ns}/sea_state/start")
        if not ok:
            raise RuntimeError(f"sea_state/start: {msg}")
        self.say(f"sea state started with the recorder listening ({msg})")

    def _drive(self, node) -> int:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from std_srvs.srv import Trigger

        a, c, st = self.args, self.cfg, self.stats

        def on_diag(msg):
            for s in msg.status:
                if s.name.startswith("controller: "):
                    st.add_diagnostic(s.name, {kv.key: kv.value for kv in s.values})
        node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 50)
        closed = None
        if a.mode == "closed_loop" and not a.replay:
            from geometry_msgs.msg import PoseStamped
            from ..setpoint_msgs import pose_stamped_to_pose
            from .closed_loop_summary import SEA_STATUS_NAMES, ClosedLoopMonitor
            closed = ClosedLoopMonitor()

            def on_sea_diag(msg):
                for s in msg.status:
                    if s.name in SEA_STATUS_NAMES:
                        closed.add_status(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
                                          {kv.key: kv.value for kv in s.values})

            def on_pose(msg):
                closed.add_pose(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec, pose_stamped_to_pose(msg))
            node.create_subscription(DiagnosticArray, "/diagnostics", on_sea_diag, 50)
            node.create_subscription(PoseStamped, f"{self.ns}/platform/pose", on_pose, 50)

        def spin_for(seconds: float) -> None:
            t_end = time.monotonic() + seconds
            while time.monotonic() < t_end:
                rclpy.spin_once(node, timeout_sec=min(0.05, max(t_end - time.monotonic(), 0.0)))

        def call(name: str, timeout: float, service: str = "") -> tuple[bool, str]:
            service = service or f"{self.ctl_services}/{name}"
            cli = node.create_client(Trigger, service)
            try:
                t_end = time.monotonic() + timeout
                while not cli.wait_for_service(timeout_sec=0.2):
                    self.check_alive()
                    if time.monotonic() > t_end:
                        return False, f"service {service} not available"
                fut = cli.call_async(Trigger.Request())
                while not fut.done():
                    rclpy.spin_once(node, timeout_sec=0.05)
                    if time.monotonic() > t_end + 40.0:
                        return False, f"{name}: no answer"
                r = fut.result()
                return bool(r.success), r.message
            finally:
                node.destroy_client(cli)

        startup = c["startup_timeout"]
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

        settle = c["settle_time"]
        if a.replay:
            remap = [] if self.ns == "/hexaglide" else ["--remap", f"{SETPOINT_TOPIC}:={self.ns}/setpoint/trajectory"]
            self.source = self.start("hexaglide_hil", "replay", [a.replay, "--redrive", "--wait-subscribers", "10",
                                                                  "--nice", str(c["replay_nice"]), *remap,
                                                                  "--ros-args", "-r", f"__ns:={self.ns}"])
            what = f"the setpoints recorded in {a.replay}"
        elif a.mode == "closed_loop":
            self.source = self.start("hexaglide_hil", "sea_model", ros_params(dict(c["sea_state_params"]), self.ns))
            what = "closed-loop sea model"
        else:
            src = {"duration": a.duration + settle + 2.0}
            if c["sea_state_config"]:
                src["preset"] = c["sea_state_config"]
            src.update(c["sea_state_params"])
            if self.bag is not None:        # the sea's clock starts once the recorder listens: none of it is lost
                src["autostart"] = False
            self.source = self.start("hexaglide_hil", "sea_state", ros_params(src, self.ns))
            if self.bag is not None:
                self._start_when_recorded(node, spin_for, call, f"{self.ns}/setpoint/trajectory", startup)
            what = "sea state"
        self.say(f"soft start, then {a.duration:.0f} s of {what}")
        spin_for(settle)
        self.check_alive()
        call("reset_statistics", 10.0)
        st.collecting = True
        cpu = CpuMeter([p.pid for p in self.procs] + [os.getpid()])
        cpu.start()
        t_start = time.monotonic()
        t_run = t_start + a.duration
        next_note = t_start + 10.0
        while time.monotonic() < t_run:
            spin_for(min(1.0, t_run - time.monotonic()))
            if a.replay and not self.source.alive():
                self._replay_ended()
                break
            self.check_alive()
            if time.monotonic() >= next_note:
                next_note += 10.0
                rms = st.rms
                self.say(f"{a.duration - (t_run - time.monotonic()):5.0f} s: state {st.controller.get('state', '?')}, "
                         f"RMS x {rms[0] * 1e3:.3f} mm, z {rms[2] * 1e3:.3f} mm, "
                         f"missed deadlines {st.timing.get('missed_deadlines', '?')}")
        st.collecting = False
        ran = time.monotonic() - t_start
        usage = cpu.stop()
        spin_for(1.5)      # the last diagnostics
        mode = f"re-drive of {Path(a.replay).name}" if a.replay else f"mode {a.mode}"
        print(st.report(f"HIL session: {ran:.0f} s, {mode}, {a.feedforward or 'configured'} "
                        f"feedforward, transport {self.transport}"), flush=True)
        print("CPU per process over the run (% of one core): "
              + ", ".join(f"{name} {pct:.0f}" for name, _, pct in usage), flush=True)
        closed_out = None
        if closed is not None:
            import json
            skip = 60.0 if a.duration >= 150.0 else 30.0      # the ramp-ins (waves 100 s full scale, aero 20 s)
            lines, closed_out = closed.summary(st.peak_force, st.max_force, sea_params=c["sea_state_params"],
                                               aero_params=json.loads(str(c["mock_params"].get("aero_params", "{}"))),
                                               skip=skip)
            print("\n".join(lines), flush=True)
        if a.stats_json:
            import json
            Path(a.stats_json).write_text(json.dumps({
                "duration_s": ran, "mode": a.mode, "replay": a.replay, "feedforward": a.feedforward, "transport": self.transport,
                "timing": st.timing, "tracking": st.tracking, "controller": st.controller, "setpoints": st.setpoints,
                "states": st.states, "closed_loop": closed_out, "cpu_percent": [{"process": n, "pid": pid, "cpu": c} for n, pid, c in usage],
                "load_average": os.getloadavg()}, indent=1, default=float))
        if st.n_err == 0:
            self.say("WARNING: no tracking-error samples while tracking (did the controller track?)")
            return EXIT_START_FAILED
        return EXIT_OK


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
        "replay_nice": sec.integer("replay_nice", -5, min=-20, max=19),
    }


def apply_overlay(cfg: dict, path: str) -> dict:
    """identify's overlay.yaml into the session config: its ``controller.ros__parameters`` over the controller's,
    and, when it carries the identified ``payload:``, the sea model's inertial compensation uses it
    (``compensation.payload_overlay``, unless the session config sets one)."""
    data, resolved = load_yaml(path)
    cfg["controller_params"].update(Section(data, path).section("controller").section("ros__parameters").data)
    if isinstance(data, dict) and ("payload" in data or "identified_payload" in data):
        cfg["sea_state_params"].setdefault("compensation.payload_overlay", str(Path(resolved).resolve()))
    return cfg


def choose_transport(args: argparse.Namespace, say) -> str:
    """socketcan on the rig; else a private namespace with udp_multicast, or the hub where that is refused."""
    if args.rig:
        return "socketcan"
    if args.net == "hub":
        return "remote"
    from hexaglide_drivers.netns import enter_private_network
    why = enter_private_network()
    if not why:
        return "udp_multicast"
    if args.net == "private":
        raise RuntimeError(f"--net private: {why}")
    say(f"no private network namespace ({why}): falling back to the CAN hub on 127.0.0.1")
    return "remote"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="hil_session", description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="session.yaml", help="session config (config/session.yaml)")
    ap.add_argument("--duration", type=float, default=None, help="seconds of motion (default: session.duration)")
    ap.add_argument("--mode", choices=("prescribed", "closed_loop"), default=None,
                    help="prescribed waves (sea_state) or the closed-loop sea model (sea_model)")
    ap.add_argument("--feedforward", choices=("none", "merlet", "full"), default=None)
    ap.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: random 120..230)")
    ap.add_argument("--no-record", action="store_true", help="do not start the recorder")
    ap.add_argument("--bags-dir", default="", help="where the session's bag goes (default: session.bags_dir)")
    ap.add_argument("--note", default="", help="operator's note, recorded in the bag's campaign metadata")
    ap.add_argument("--net", choices=("auto", "private", "hub"), default="auto",
                    help="simulated CAN/DDS isolation: private namespace (auto falls back to the hub)")
    ap.add_argument("--rig", action="store_true", help="the real rig on SocketCAN: no namespace, no mock drives")
    ap.add_argument("--namespace", default="/hexaglide", help="ROS namespace of the session's nodes (two rigs, one domain)")
    ap.add_argument("--replay", default="", metavar="BAG",
                    help="re-drive the setpoints recorded in BAG (replay --redrive) instead of sea_state / sea_model")
    ap.add_argument("--can-channel", default="can0", help="SocketCAN interface of the rig (--rig)")
    ap.add_argument("--stats-json", default="", help="write the session's figures (timing, tracking, CPU) here")
    ap.add_argument("--overlay", default="", metavar="YAML",
                    help="identify's overlay.yaml: its controller.ros__parameters over session.controller_params")
    ap.add_argument("--drive-overrides", default=None,
                    help="YAML mapping merged over drives.yaml (default: session.drive_overrides)")
    args = ap.parse_args(argv)
    try:
        cfg = load_session_config(args.config)
    except ConfigError as exc:
        print(f"hil_session: configuration error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    if args.overlay:        # identify's overlay: the controller runs the identified payload, lead and belt
        try:
            apply_overlay(cfg, args.overlay)
        except ConfigError as exc:
            print(f"hil_session: --overlay: {exc}", file=sys.stderr)
            return EXIT_CONFIG
    args.duration = cfg["duration"] if args.duration is None else args.duration
    args.mode = cfg["mode"] if args.mode is None else args.mode
    if args.duration <= 0:
        print("hil_session: --duration: expected a number > 0", file=sys.stderr)
        return EXIT_CONFIG
    say = lambda text: print(f"[hil_session] {text}", flush=True)  # noqa: E731
    try:
        transport = choose_transport(args, say)
    except RuntimeError as exc:
        print(f"hil_session: {exc}", file=sys.stderr)
        return EXIT_START_FAILED
    session = Session(args, cfg, transport)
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
