"""`mock_drives` node: six mock CiA 402 drives + the coupled slider plant, in their own process on the CAN bus.

Publishes the 6-axis balance wrench (geometry_msgs/WrenchStamped, /hexaglide/balance/wrench, frame hexaglide_base:
force/moment the payload exerts on the platform, about the TCP), the true carriage state
(sensor_msgs/JointState, /hexaglide/mock/joint_states: lambda [m], lambda-dot [m/s], rail force tau [N]) and
/diagnostics. Fault injection through the parameter ``inject_fault`` ("<kind> <slider 1..6> [value]", kinds:
emcy [code], overcurrent, glitch [m], silent, stop_heartbeat, clear [slider]).
"""
from __future__ import annotations

import json
import logging

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState

from .config import SLIDER_NAMES, load_drive_config, parse_overrides as _overrides
from .mock_drives import FAULT_KINDS, MockDriveSet


def parse_fault(text: str) -> tuple[str, int | None, float | None]:
    """'emcy 3 0x2310' -> ('emcy', 2, 8976.0); slider numbers are 1-based, returned 0-based."""
    parts = text.split()
    if not parts or parts[0] not in FAULT_KINDS:
        raise ValueError(f"inject_fault {text!r}: expected '<kind> <slider 1..6> [value]' with kind in {FAULT_KINDS}")
    kind = parts[0]
    axis = None
    if len(parts) > 1:
        axis = int(parts[1]) - 1
        if not 0 <= axis < 6:
            raise ValueError(f"inject_fault {text!r}: slider number must be 1..6")
    elif kind != "clear":
        raise ValueError(f"inject_fault {text!r}: expected a slider number 1..6")
    value = float(int(parts[2], 0)) if len(parts) > 2 and kind == "emcy" else (
        float(parts[2]) if len(parts) > 2 else None)
    return kind, axis, value


class MockDrivesNode(Node):
    def __init__(self) -> None:
        super().__init__("mock_drives")
        p = self.declare_parameter
        p("config", "")
        p("interface", "")
        p("channel", "")
        p("port", 0)
        p("overrides", "")          # YAML mapping deep-merged over drives.yaml, e.g. "{cycle: {period: 0.01}}"
        p("mechanism", "")
        p("aero_model", "none")
        p("aero_params", "{}")
        p("wrench_rate", 100.0)
        p("wrench_frame", "hexaglide_base")
        p("joint_state_rate", 50.0)
        p("diagnostics_rate", 1.0)
        p("inject_fault", "")
        p("realtime_priority", 0)   # >0: SCHED_FIFO for the thread that answers the SYNCs
        g = lambda n: self.get_parameter(n).value  # noqa: E731
        over: dict = _overrides(g("overrides"))
        over.setdefault("bus", {})
        over.setdefault("mock", {})
        if g("interface"):
            over["bus"]["interface"] = g("interface")
        if g("channel"):
            over["bus"]["channel"] = g("channel")
        if g("port"):
            over["bus"]["port"] = int(g("port"))
        if g("mechanism"):
            over["mock"]["mechanism"] = g("mechanism")
        self.cfg = load_drive_config(g("config") or None, overrides=over)
        aero = None
        model = g("aero_model")
        if model == "rotor_thrust":
            try:
                from .aero_model import RotorThrustModel
            except ImportError as e:
                raise RuntimeError(f"aero_model 'rotor_thrust' requested but hexaglide_drivers.aero_model is not "
                                   f"available ({e}); use aero_model:=none") from e
            params = json.loads(g("aero_params") or "{}")
            aero = RotorThrustModel.from_params(params).wrench
        elif model != "none":
            raise ValueError(f"parameter aero_model: expected 'none' or 'rotor_thrust', got {model!r}")
        self.frame = g("wrench_frame")
        if self.frame not in ("hexaglide_base", "hexaglide_platform"):
            raise ValueError(f"parameter wrench_frame: expected hexaglide_base or hexaglide_platform, got {self.frame!r}")
        self.drives = MockDriveSet(self.cfg, aero=aero, rt_priority=int(g("realtime_priority")))
        self.drives.start()
        self.pub_w = self.create_publisher(WrenchStamped, "/hexaglide/balance/wrench", 10)
        self.pub_js = self.create_publisher(JointState, "/hexaglide/mock/joint_states", 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_timer(1.0 / max(1e-3, g("wrench_rate")), self._publish_wrench)
        self.create_timer(1.0 / max(1e-3, g("joint_state_rate")), self._publish_js)
        self.create_timer(1.0 / max(1e-3, g("diagnostics_rate")), self._publish_diag)
        self.add_on_set_parameters_callback(self._on_params)
        if g("inject_fault"):
            self._inject(g("inject_fault"))
        self.get_logger().info(f"mock drives up: nodes {self.cfg.node_ids} on {self.cfg.bus.describe()}, "
                               f"mechanism {self.drives.params.mechanism}, aero {model}")

    def _inject(self, text: str) -> str:
        kind, axis, value = parse_fault(text)
        return self.drives.inject(kind, axis, value)

    def _on_params(self, params) -> SetParametersResult:
        for prm in params:
            if prm.name == "inject_fault" and prm.value:
                try:
                    msg = self._inject(str(prm.value))
                    self.get_logger().warning(msg)
                except ValueError as e:
                    return SetParametersResult(successful=False, reason=str(e))
            elif prm.name in ("config", "interface", "channel", "port", "mechanism", "aero_model", "aero_params"):
                return SetParametersResult(successful=False, reason=f"{prm.name} is read at start only")
        return SetParametersResult(successful=True)

    def _publish_wrench(self) -> None:
        with self.drives.lock:
            plant = self.drives.plant
            if plant._dyn is None:
                return
            w = self.robot_wrench(plant)
        msg = WrenchStamped()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.frame
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = (float(x) for x in w[0:3])
        msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z = (float(x) for x in w[3:6])
        self.pub_w.publish(msg)

    def robot_wrench(self, plant):
        frame = "base" if self.frame == "hexaglide_base" else "platform"
        return plant.robot.balance_wrench(plant.pose, plant.twist, plant.accel,
                                          plant.wrench if plant.aero is not None else None, frame=frame)

    def _publish_js(self) -> None:
        s = self.drives.snapshot()
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = "hexaglide_base"
        msg.name = list(SLIDER_NAMES)
        msg.position = [float(x) for x in s["lam"]]
        msg.velocity = [float(x) for x in s["lamd"]]
        msg.effort = [float(x) for x in s["tau"]]
        self.pub_js.publish(msg)

    def _publish_diag(self) -> None:
        s = self.drives.snapshot()
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        for k, d in enumerate(self.drives.drives):
            st = DiagnosticStatus()
            st.name = f"mock_drives: {d.name}"
            st.hardware_id = f"mock canopen node {d.node.id}"
            st.level = DiagnosticStatus.ERROR if d.error_code else DiagnosticStatus.OK
            st.message = d.state + (f" (error 0x{d.error_code:04X} {d.fault_reason})" if d.error_code else "")
            st.values = [KeyValue(key="nmt", value=str(d.nmt)), KeyValue(key="lambda_m", value=f"{s['lam'][k]:.6f}"),
                         KeyValue(key="rail_force_N", value=f"{s['tau'][k]:.1f}"),
                         KeyValue(key="silent", value=str(d.silent)), KeyValue(key="heartbeat_off", value=str(d.no_heartbeat))]
            arr.status.append(st)
        st = DiagnosticStatus()
        st.name = "mock_drives: plant"
        st.hardware_id = "mock plant"
        st.level = DiagnosticStatus.ERROR if s["plant_error"] else DiagnosticStatus.OK
        st.message = s["plant_error"] or "ok"
        st.values = [KeyValue(key="sync_count", value=str(s["sync_count"])),
                     KeyValue(key="sim_time_s", value=f"{s['t']:.3f}"),
                     KeyValue(key="end_stop_hits", value=str(self.drives.plant.end_stop_hits))]
        arr.status.append(st)
        self.pub_diag.publish(arr)

    def destroy_node(self) -> None:
        self.drives.stop()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    logging.getLogger("canopen").setLevel(logging.WARNING)
    rclpy.init(args=args)
    node = None
    try:
        node = MockDrivesNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    main()
