"""`canopen_driver`: managed (lifecycle) node around DriveMaster, like ros2_canopen's lifecycle device manager.

configure = NMT reset, boot-up, SDO configuration and PDO mapping (+ absolute homing, no motion);
activate = homing if still needed + enable (CiA 402 OPERATION ENABLED) + start the SYNC cycle;
deactivate = synchronized halt (quick stop) and stop the cycle; cleanup / shutdown = disable and close the bus.

In the namespace ``/hexaglide`` (relative names, ros2_canopen's per-device interfaces under ``~/slider_N/``):

- ``joint_states`` (sensor_msgs/JointState, the measured sliders slider_1..6: position [m], velocity [m/s],
  effort [N]); ``~/command`` (JointState, jog targets by slider name, ramped at ``jog_velocity``; effort, when
  given, is sent as torque-offset feed-forward);
- ``~/enable``, ``~/disable``, ``~/halt``, ``~/recover``, ``~/home`` (std_srvs/Trigger);
- per drive: ``~/slider_N/sdo_read`` (canopen_interfaces/srv/CORead), ``~/slider_N/sdo_write`` (COWrite; the object's
  size comes from the drive's EDS), ``~/slider_N/nmt_reset_node`` (Trigger; refused while the cycle runs),
  ``~/slider_N/nmt_state`` (std_msgs/String, latched, on every change of the drive's heartbeat state);
- ``/diagnostics``: ``canopen_driver: slider_N`` (hardware_id = the CAN node id) and ``canopen_driver: bus``.

The master's Python ``logging`` (halts, faults, EMCY) is routed to this node's rclpy logger, so it reaches
``/rosout`` and the bag. The HIL controller does not use this node: it embeds the same DriveMaster in its core.
"""
from __future__ import annotations

import logging
import sys
import threading
from typing import Any, Callable

import numpy as np
from canopen_interfaces.srv import CORead, COWrite
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from hexaglide_kinematics import names
from hexaglide_kinematics.ros_node import Param, declare_params, reject_unless, run_node, yaml_defaults

from . import cia301 as co
from .bus_params import BUS_PARAMS
from .config import SLIDER_NAMES, load_drive_config, parse_overrides
from .master import CycleCommand, CycleFeedback, DriveMaster

NODE = "canopen_driver"
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
NMT_RESET_NODE = 0x81            # CiA 301 NMT command specifier "reset node"
PARAMS = (
    *BUS_PARAMS,
    Param("autostart", True, "configure and activate at start-up (else: through the lifecycle services)"),
    Param("jog_velocity", 0.05, "[m/s] ramp speed towards ~/command targets", (1e-4, 1.0), read_only=False),
    Param("joint_state_rate", 50.0, "[Hz] joint_states", (0.1, 1000.0)),
    Param("diagnostics_rate", 1.0, "[Hz] /diagnostics and nmt_state checks", (0.01, 100.0)),
)


class _RclpyLogHandler(logging.Handler):
    """Python logging records (the master's, canopen's) -> the node's rclpy logger (-> /rosout)."""

    def __init__(self, logger: Any) -> None:
        super().__init__(level=logging.INFO)
        self.logger = logger

    def emit(self, record: logging.LogRecord) -> None:
        try:
            text = f"{record.name}: {record.getMessage()}"
            if record.levelno >= logging.ERROR:
                self.logger.error(text)
            elif record.levelno >= logging.WARNING:
                self.logger.warning(text)
            else:
                self.logger.info(text)
        except Exception:  # noqa: BLE001 - logging must never raise into the master's threads
            pass


class CanopenDriverNode(LifecycleNode):
    def __init__(self, **node_kwargs: Any) -> None:
        node_kwargs.setdefault("namespace", names.DEFAULT_NAMESPACE)
        super().__init__(NODE, **node_kwargs)
        self.p = declare_params(self, PARAMS, yaml_defaults("drives.yaml", NODE))
        self._jog_v = float(self.p["jog_velocity"])
        reject_unless(self, {"jog_velocity": self._on_jog_velocity})
        self._log_handler = _RclpyLogHandler(self.get_logger())
        for name in ("hexaglide_drivers", "canopen"):
            lg = logging.getLogger(name)
            lg.addHandler(self._log_handler)
            lg.setLevel(logging.INFO if name == "hexaglide_drivers" else logging.WARNING)
        self.master: DriveMaster | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self._jog_target: np.ndarray | None = None
        self._jog_force = np.zeros(6)
        self._cur: np.ndarray | None = None
        self._last_error = ""
        self._nmt_sent = [""] * len(SLIDER_NAMES)
        self.pub_js = self.create_publisher(JointState, names.JOINT_STATES, 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS, 10)
        self.create_subscription(JointState, "~/command", self._on_command, 10)
        for name in ("enable", "disable", "halt", "recover", "home"):
            self.create_service(Trigger, f"~/{name}", self._make_srv(name))
        self.pub_nmt = []
        for k, slider in enumerate(SLIDER_NAMES):
            self.create_service(CORead, f"~/{slider}/sdo_read", self._make_sdo_read(k))
            self.create_service(COWrite, f"~/{slider}/sdo_write", self._make_sdo_write(k))
            self.create_service(Trigger, f"~/{slider}/nmt_reset_node", self._make_nmt_reset(k))
            self.pub_nmt.append(self.create_publisher(String, f"~/{slider}/nmt_state", LATCHED))
        self.create_timer(1.0 / self.p["joint_state_rate"], self._publish_js)
        self.create_timer(1.0 / self.p["diagnostics_rate"], self._publish_diag)
        if self.p["autostart"]:
            self._autostart = self.create_timer(0.1, self._do_autostart)

    def _on_jog_velocity(self, value: Any) -> str:
        self._jog_v = float(value)        # the descriptor's range was checked by rclpy
        return ""

    # ------------------------------------------------------------------ lifecycle
    def _do_autostart(self) -> None:
        self.destroy_timer(self._autostart)
        if self.trigger_configure() == TransitionCallbackReturn.SUCCESS:
            self.trigger_activate()

    def _config(self):
        over: dict = parse_overrides(self.p["overrides"])
        over.setdefault("bus", {})
        for key in ("interface", "channel", "port"):
            if self.p[key]:
                over["bus"][key] = self.p[key]
        return load_drive_config(self.p["config"] or None, overrides=over)

    def on_configure(self, state) -> TransitionCallbackReturn:
        try:
            cfg = self._config()
            self.master = DriveMaster(cfg)
            budget = self.master.configure()
            self.get_logger().info(budget.table())
            if cfg.homing.method == "absolute":
                self.master.home()
            self.get_logger().info(f"configured {cfg.n} drives on {cfg.bus.describe()}")
            return TransitionCallbackReturn.SUCCESS
        except Exception as e:  # noqa: BLE001 - report every configuration problem as a failed transition
            self._last_error = str(e)
            self.get_logger().error(f"configure failed: {e}")
            if self.master is not None:
                self.master.shutdown()
                self.master = None
            return TransitionCallbackReturn.FAILURE

    def on_activate(self, state) -> TransitionCallbackReturn:
        try:
            if not self.master.homed:
                self.master.home()
            self.master.enable()
            self._start_cycle()
            self.get_logger().info("drives enabled, SYNC cycle running")
            return super().on_activate(state)
        except Exception as e:  # noqa: BLE001
            self._last_error = str(e)
            self.get_logger().error(f"activate failed: {e}")
            return TransitionCallbackReturn.FAILURE

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        if self.master is not None:
            self.master.halt("deactivate")
        self._stop_cycle()
        self.get_logger().info("halted (quick stop), cycle stopped")
        return super().on_deactivate(state)

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        self.shutdown()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        self.shutdown()
        return TransitionCallbackReturn.SUCCESS

    def shutdown(self) -> None:
        """Quick stop if running, stop the cycle, release the drives (also run by :func:`run_node` at exit)."""
        if self.master is not None and self._thread is not None:
            self.master.halt("shutdown")
        self._stop_cycle()
        if self.master is not None:
            self.master.shutdown()
            self.master = None

    # ------------------------------------------------------------------ cycle
    def _start_cycle(self) -> None:
        if self._thread is not None:
            return
        self._stop.clear()
        self._cur = None
        self._thread = threading.Thread(target=self.master.run, args=(self._cycle, self._stop),
                                        name="canopen_driver-cycle", daemon=True)
        self._thread.start()

    def _stop_cycle(self) -> None:
        if self._thread is not None:
            self._stop.set()
            self._thread.join(5.0)
            self._thread = None

    def _cycle(self, fb: CycleFeedback) -> CycleCommand | None:
        """Jog: ramp from the feedback position to the latest commanded target at jog_velocity."""
        if not fb.all_enabled or fb.halted or self._cur is None:
            self._cur = fb.position.copy()
            with self._lock:
                self._jog_target = None if not fb.all_enabled or fb.halted else self._jog_target
            return CycleCommand(position=self._cur)
        with self._lock:
            tgt = self._jog_target
            force = self._jog_force
        step = self._jog_v * self.master.cfg.cycle_period
        if tgt is None:
            return CycleCommand(position=self._cur)
        d = np.clip(tgt - self._cur, -step, step)
        self._cur = self._cur + d
        return CycleCommand(position=self._cur, velocity=d / self.master.cfg.cycle_period, force=force)

    def _on_command(self, msg: JointState) -> None:
        if self.master is None or self._cur is None:
            return
        tgt = self._cur.copy() if self._jog_target is None else self._jog_target.copy()
        force = np.zeros(6)
        for i, name in enumerate(msg.name):
            if name not in SLIDER_NAMES:
                self.get_logger().warning(f"command: unknown joint {name!r} (expected slider_1..slider_6)")
                return
            k = SLIDER_NAMES.index(name)
            if i < len(msg.position):
                tgt[k] = msg.position[i]
            if i < len(msg.effort):
                force[k] = msg.effort[i]
        if not (np.all(np.isfinite(tgt)) and np.all(np.isfinite(force))):
            self.get_logger().error("command: non-finite value rejected")
            return
        cfg = self.master.cfg
        clipped = np.clip(tgt, cfg.position_min, cfg.position_max)
        if np.any(clipped != tgt):
            self.get_logger().warning("command: target clipped to the software limits")
        with self._lock:
            self._jog_target = clipped
            self._jog_force = np.clip(force, -cfg.max_force, cfg.max_force)

    # ------------------------------------------------------------------ services
    def _answer(self, resp: Any, action: Callable[[], None], done: str, failed: str, log_as: str) -> Any:
        """A Trigger answer: ``done`` when ``action()`` returns, else ``failed`` and the error; logged."""
        try:
            action()
            resp.success, resp.message = True, done
        except Exception as e:  # noqa: BLE001 - the error goes back to the caller
            resp.success, resp.message = False, f"{failed}{e}"
        self.get_logger().info(f"{log_as}: {resp.message}")
        return resp

    def _make_srv(self, name: str) -> Callable:
        def run() -> None:
            m = self.master
            if name == "enable":
                m.enable()
            elif name == "disable":
                m.disable()
            elif name == "halt":
                m.halt("halt service")
            elif name == "recover":
                m.recover()
            elif name == "home":
                if self._thread is not None:
                    raise RuntimeError("home while the cycle runs: deactivate first")
                m.home()

        def cb(req, resp):
            if self.master is None:
                resp.success, resp.message = False, "not configured"
                return resp
            return self._answer(resp, run, f"{name}: ok", f"{name}: ", f"service {name}")
        return cb

    def _make_sdo_read(self, k: int) -> Callable:
        def cb(req: CORead.Request, resp: CORead.Response) -> CORead.Response:
            resp.success, resp.data = False, 0
            if self.master is None:
                self.get_logger().warning(f"{SLIDER_NAMES[k]}/sdo_read: not configured")
                return resp
            try:
                raw = self.master.nodes[k].sdo.upload(int(req.index), int(req.subindex))
                resp.data = int.from_bytes(bytes(raw[:4]).ljust(4, b"\0"), "little")
                resp.success = True
            except Exception as e:  # noqa: BLE001 - SDO abort / timeout: success = false, logged
                self.get_logger().warning(f"{SLIDER_NAMES[k]}/sdo_read 0x{req.index:04X}:{req.subindex:02X}: {e}")
            return resp
        return cb

    def _make_sdo_write(self, k: int) -> Callable:
        def cb(req: COWrite.Request, resp: COWrite.Response) -> COWrite.Response:
            resp.success = False
            if self.master is None:
                self.get_logger().warning(f"{SLIDER_NAMES[k]}/sdo_write: not configured")
                return resp
            node = self.master.nodes[k]
            where = f"{SLIDER_NAMES[k]}/sdo_write 0x{req.index:04X}:{req.subindex:02X}"
            try:
                size = 4
                try:          # the object's size from the EDS (uint32 data carries its low bytes, two's complement)
                    od = node.object_dictionary[int(req.index)]
                    od = od[int(req.subindex)] if hasattr(od, "subindices") else od
                    size = max(1, len(od) // 8)
                except (KeyError, TypeError):
                    pass
                data = (int(req.data) & ((1 << (8 * size)) - 1)).to_bytes(size, "little")
                node.sdo.download(int(req.index), int(req.subindex), data)
                resp.success = True
                self.get_logger().info(f"{where}: wrote 0x{int(req.data):X} ({size} bytes)")
            except Exception as e:  # noqa: BLE001
                self.get_logger().warning(f"{where}: {e}")
            return resp
        return cb

    def _make_nmt_reset(self, k: int) -> Callable:
        name, where = SLIDER_NAMES[k], f"{SLIDER_NAMES[k]}/nmt_reset_node"

        def cb(req, resp):
            if self.master is None or self._thread is not None:
                resp.success = False
                resp.message = ("not configured" if self.master is None
                                else "refused while the SYNC cycle runs: deactivate first")
                self.get_logger().info(f"{where}: {resp.message}")
                return resp
            return self._answer(resp, lambda: self.master.nodes[k].nmt.send_command(NMT_RESET_NODE),
                                f"{name}: NMT reset node sent", f"{name}: NMT reset node failed: ", where)
        return cb

    # ------------------------------------------------------------------ publishing
    def _publish_js(self) -> None:
        m = self.master
        fb = m.last_feedback if m is not None else None
        if fb is None:
            return
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = names.BASE_FRAME
        msg.name = list(SLIDER_NAMES)
        msg.position = [float(x) for x in fb.position]
        msg.velocity = [float(x) for x in fb.velocity]
        msg.effort = [float(x) for x in fb.force]
        self.pub_js.publish(msg)

    def _publish_nmt(self) -> None:
        m = self.master
        for k, pub in enumerate(self.pub_nmt):
            st = m.axes[k].hb_state if m is not None else None
            text = "UNKNOWN" if st is None else co.NMT_STATE_NAMES.get(st, f"0x{st:02X}")
            if text != self._nmt_sent[k]:
                self._nmt_sent[k] = text
                pub.publish(String(data=text))
                self.get_logger().info(f"{SLIDER_NAMES[k]}: NMT {text}")

    def _publish_diag(self) -> None:
        self._publish_nmt()
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        if self.master is None:
            st = DiagnosticStatus(name=f"{NODE}: bus", hardware_id="canopen bus",
                                  level=DiagnosticStatus.WARN if not self._last_error else DiagnosticStatus.ERROR,
                                  message=self._last_error or "not configured")
            arr.status.append(st)
        else:
            for d in self.master.diagnostics():
                st = DiagnosticStatus(name=f"{NODE}: {d['name']}", hardware_id=d["hardware_id"],
                                      level=bytes([d["level"]]), message=d["message"][:500])
                st.values = [KeyValue(key=k, value=str(v)) for k, v in d["values"].items()]
                arr.status.append(st)
        self.pub_diag.publish(arr)


def main(args: list[str] | None = None) -> int:
    return run_node(CanopenDriverNode, args, NODE, params=PARAMS)

if __name__ == "__main__":
    sys.exit(main())
