"""`canopen_driver`: managed (lifecycle) node around DriveMaster, like ros2_canopen's lifecycle device manager.

configure = NMT reset, boot-up, SDO configuration and PDO mapping (+ absolute homing, no motion);
activate = homing if still needed + enable (CiA 402 OPERATION ENABLED) + start the SYNC cycle;
deactivate = synchronized halt (quick stop) and stop the cycle; cleanup / shutdown = disable and close the bus.

Publishes sensor_msgs/JointState on /hexaglide/drivers/joint_states (slider_1..6: position [m], velocity [m/s],
effort [N]) and /diagnostics (state per drive, EMCY history, heartbeat, bus load, cycle timing). Services
(std_srvs/Trigger): /hexaglide/drivers/{enable,disable,halt,recover,home}. Jog / test commands:
sensor_msgs/JointState on /hexaglide/drivers/command (position targets by slider name; the node ramps to them at
``jog_velocity``; effort, when given, is sent as torque-offset feed-forward). The HIL controller does not use this
node: it embeds the same DriveMaster in its own cycle.
"""
from __future__ import annotations

import logging
import threading

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.executors import ExternalShutdownException
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from .config import SLIDER_NAMES, load_drive_config, parse_overrides as _overrides
from .master import CycleCommand, CycleFeedback, DriveMaster

NS = "/hexaglide/drivers"


class CanopenDriverNode(LifecycleNode):
    def __init__(self) -> None:
        super().__init__("canopen_driver")
        p = self.declare_parameter
        p("config", "")
        p("interface", "")
        p("channel", "")
        p("port", 0)
        p("overrides", "")          # YAML mapping deep-merged over drives.yaml, e.g. "{cycle: {period: 0.01}}"
        p("autostart", True)
        p("jog_velocity", 0.05)
        p("joint_state_rate", 50.0)
        p("diagnostics_rate", 1.0)
        self.master: DriveMaster | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self._jog_target: np.ndarray | None = None
        self._jog_force = np.zeros(6)
        self._cur: np.ndarray | None = None
        self._last_error = ""
        self.pub_js = self.create_publisher(JointState, f"{NS}/joint_states", 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_subscription(JointState, f"{NS}/command", self._on_command, 10)
        for name in ("enable", "disable", "halt", "recover", "home"):
            self.create_service(Trigger, f"{NS}/{name}", self._make_srv(name))
        self.create_timer(1.0 / max(1e-3, self.get_parameter("joint_state_rate").value), self._publish_js)
        self.create_timer(1.0 / max(1e-3, self.get_parameter("diagnostics_rate").value), self._publish_diag)
        if self.get_parameter("autostart").value:
            self._autostart = self.create_timer(0.1, self._do_autostart)

    # ------------------------------------------------------------------ lifecycle
    def _do_autostart(self) -> None:
        self.destroy_timer(self._autostart)
        if self.trigger_configure() == TransitionCallbackReturn.SUCCESS:
            self.trigger_activate()

    def _config(self):
        g = lambda n: self.get_parameter(n).value  # noqa: E731
        over: dict = _overrides(g("overrides"))
        over.setdefault("bus", {})
        if g("interface"):
            over["bus"]["interface"] = g("interface")
        if g("channel"):
            over["bus"]["channel"] = g("channel")
        if g("port"):
            over["bus"]["port"] = int(g("port"))
        return load_drive_config(g("config") or None, overrides=over)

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
        self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def _teardown(self) -> None:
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

    @property
    def _jog_v(self) -> float:
        return float(self.get_parameter("jog_velocity").value)

    def _on_command(self, msg: JointState) -> None:
        if self.master is None:
            return
        if self._cur is None:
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
    def _make_srv(self, name: str):
        def cb(req, resp):
            m = self.master
            if m is None:
                resp.success, resp.message = False, "not configured"
                return resp
            try:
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
                resp.success, resp.message = True, f"{name}: ok"
            except Exception as e:  # noqa: BLE001
                resp.success, resp.message = False, f"{name}: {e}"
            return resp
        return cb

    # ------------------------------------------------------------------ publishing
    def _publish_js(self) -> None:
        m = self.master
        fb = m.last_feedback if m is not None else None
        if fb is None:
            return
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = "hexaglide_base"
        msg.name = list(SLIDER_NAMES)
        msg.position = [float(x) for x in fb.position]
        msg.velocity = [float(x) for x in fb.velocity]
        msg.effort = [float(x) for x in fb.force]
        self.pub_js.publish(msg)

    def _publish_diag(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        if self.master is None:
            st = DiagnosticStatus(name=f"{self.get_name()}: bus", hardware_id="canopen",
                                  level=DiagnosticStatus.WARN if not self._last_error else DiagnosticStatus.ERROR,
                                  message=self._last_error or "not configured")
            arr.status.append(st)
        else:
            for d in self.master.diagnostics():
                st = DiagnosticStatus(name=f"{self.get_name()}: {d['name']}", hardware_id=d["hardware_id"],
                                      level=bytes([d["level"]]),
                                      message=d["message"][:500])
                st.values = [KeyValue(key=k, value=str(v)) for k, v in d["values"].items()]
                arr.status.append(st)
        self.pub_diag.publish(arr)


def main(args: list[str] | None = None) -> None:
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    logging.getLogger("canopen").setLevel(logging.WARNING)
    rclpy.init(args=args)
    node = None
    try:
        node = CanopenDriverNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            try:
                node._teardown()
            finally:
                node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    main()
