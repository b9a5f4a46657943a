"""`mock_drives` node: six mock CiA 402 drives + the coupled slider plant, for tests and the simulated session.

The drives' firmware and plant run in a child process without rclpy (:mod:`hexaglide_drivers.mock_core`), so the
thread that answers the SYNCs never shares an interpreter with this node's executor. This node reads the plant
snapshot from shared memory and publishes the 6-axis balance wrench (geometry_msgs/WrenchStamped,
``balance/wrench``: force/moment the payload exerts on the platform, as ROS defines a WrenchStamped: moment about the
origin of ``header.frame_id`` = ``wrench_frame``, i.e. about the TCP in the platform axes for ``hexaglide_platform``
(what a 6-axis balance between platform and payload measures; the default), about the base origin in base axes for
``hexaglide_base``), the true
carriage state (sensor_msgs/JointState, ``mock/joint_states``: lambda [m], lambda-dot [m/s], rail force tau [N]) and
``/diagnostics``. With ``sync_samples`` the firmware process hands over the plant state of every SYNC (a ring) and
both topics carry one message per SYNC, stamped with the wall-clock time the state stands for (what a balance DAQ
sampling at the SYNC rate records; identification data, docs/identification.md); the wrench is then the mean
over the SYNC period's sub-steps (an anti-aliased DAQ sample). Fault injection through the parameter ``inject_fault`` ("<kind> <slider 1..6> [value]", kinds:
emcy [code], overcurrent, glitch [m], silent, stop_heartbeat, clear [slider]). If the firmware process dies the
node reports it and exits with an error code.
"""
from __future__ import annotations

import json
import math
import sys

import numpy as np

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState

from hexaglide_kinematics import load_robot
from hexaglide_kinematics.configio import ConfigError
from hexaglide_kinematics.rotations import rpy_to_matrix
from hexaglide_kinematics.ros_node import (DEFAULT_NAMESPACE, Param, declare_params, reject_unless, run_node,
                                          yaml_defaults)

from .bus_params import BUS_PARAMS
from .config import SLIDER_NAMES, load_drive_config, parse_overrides
from .mock_core import COMMAND_WIDTH, SNAPSHOT_SIZE, mock_layout, unpack_samples, unpack_snapshot
from .mock_drives import FAULT_KINDS
from .plant import PlantParams
from .rt_process import RtChild

NODE = "mock_drives"
PARAMS = (
    *BUS_PARAMS,
    Param("mechanism", "", "plant model override: full | rigid ('' = drives.yaml mock.mechanism)"),
    Param("aero_model", "none", "rotor load on the payload", choices=("none", "rotor_thrust")),
    Param("aero_params", "{}", "JSON parameters of the aero model"),
    Param("wrench_rate", 100.0, "balance wrench publish rate [Hz]", (0.1, 1000.0)),
    Param("wrench_frame", "hexaglide_platform", "frame of the balance wrench: its origin is the point the moment is "
          "about (hexaglide_platform = the TCP, platform axes)", choices=("hexaglide_base", "hexaglide_platform")),
    Param("joint_state_rate", 50.0, "true carriage state publish rate [Hz]", (0.1, 1000.0)),
    Param("sync_samples", False, "balance/wrench and mock/joint_states carry the plant state of EVERY SYNC, stamped "
          "with the time it stands for (a DAQ sampling at the SYNC rate), instead of the latest state at wrench_rate "
          "/ joint_state_rate stamped at publication"),
    Param("diagnostics_rate", 1.0, "diagnostics publish rate [Hz]", (0.01, 100.0)),
    Param("inject_fault", "", "fault injection '<kind> <slider 1..6> [value]'", read_only=False),
    Param("realtime_priority", 0, "SCHED_FIFO priority of the firmware thread (0 = normal scheduling)", (0, 99)),
)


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
    """ROS side of the mock drives: starts the firmware process, publishes what its plant does."""

    def __init__(self) -> None:
        super().__init__(NODE, namespace=DEFAULT_NAMESPACE)
        self.p = declare_params(self, PARAMS, yaml_defaults("drives.yaml", NODE))
        over: dict = parse_overrides(self.p["overrides"])
        bus = over.setdefault("bus", {})
        for key in ("interface", "channel", "port"):
            if self.p[key]:
                bus[key] = self.p[key]
        if self.p["mechanism"]:
            over.setdefault("mock", {})["mechanism"] = self.p["mechanism"]
        self.cfg = load_drive_config(self.p["config"] or None, overrides=over)
        json.loads(self.p["aero_params"] or "{}")                       # a bad JSON is a config error here
        self.aero = self.p["aero_model"] != "none"
        plant_params = PlantParams.from_config(self.cfg)
        self.robot = load_robot(plant_params.robot_config)
        self.full = plant_params.mechanism == "full"
        self.frame = "base" if self.p["wrench_frame"] == "hexaglide_base" else "platform"
        self.exit_code = 0
        self._cmd_id = 0
        self._snap = np.zeros(SNAPSHOT_SIZE)
        self._seq = 0
        self.snapshot: dict | None = None
        self.child = RtChild("hexaglide_drivers.mock_core", [
            "--config", self.p["config"], "--overrides", json.dumps(over), "--aero-model", self.p["aero_model"],
            "--aero-params", self.p["aero_params"], "--rt-priority", str(self.p["realtime_priority"]),
            *(["--sync-samples"] if self.p["sync_samples"] else [])],
            mock_layout(), "mock_core", die_with_parent=True)
        if not self.child.wait_attached(30.0):
            code = self.child.stop()
            raise ConfigError(f"mock drives firmware process did not start (exit {code}); see the log above")
        self.pub_w = self.create_publisher(WrenchStamped, "balance/wrench", 10)
        self.pub_js = self.create_publisher(JointState, "mock/joint_states", 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        if self.p["sync_samples"]:
            self.create_timer(0.01, self._publish_samples)
        else:
            self.create_timer(1.0 / self.p["wrench_rate"], self._publish_wrench)
            self.create_timer(1.0 / self.p["joint_state_rate"], self._publish_js)
        self.create_timer(1.0 / self.p["diagnostics_rate"], self._publish_diag)
        self.create_timer(0.05, self._watch)
        reject_unless(self, {"inject_fault": self._on_inject})
        if self.p["inject_fault"]:
            self._on_inject(self.p["inject_fault"])
        self.get_logger().info(f"mock drives up: nodes {self.cfg.node_ids} on {self.cfg.bus.describe()}, "
                               f"firmware pid {self.child.pid}, aero {self.p['aero_model']}")

    # -------------------------------------------------------------------- firmware process
    def _watch(self) -> None:
        self.child.region["parent_beat"].tick()
        self.child.forward_logs(self.get_logger())
        if not self.child.alive() and self.exit_code == 0:
            self.exit_code = 3
            self.get_logger().error(f"mock drives firmware process exited with {self.child.returncode}")
            self._publish_diag()
            raise SystemExit(self.exit_code)

    def _read(self) -> dict | None:
        n, seq = self.child.region["snapshot"].read(self._snap)
        if n == SNAPSHOT_SIZE and seq != self._seq:
            self._seq = seq
            self.snapshot = unpack_snapshot(self._snap)
        return self.snapshot

    def _on_inject(self, text: str) -> str:
        if not text:
            return ""
        try:
            kind, axis, value = parse_fault(str(text))
        except ValueError as e:
            return str(e)
        self._cmd_id += 1
        row = np.array([self._cmd_id, FAULT_KINDS.index(kind), -1 if axis is None else axis,
                        math.nan if value is None else value], dtype=float)[:COMMAND_WIDTH]
        if not self.child.region["commands"].push(row):
            return "fault injection queue full"
        self.get_logger().warning(f"fault injection queued: {text}")
        return ""

    # -------------------------------------------------------------------- publishing
    def _wrench(self, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray, aero: np.ndarray) -> np.ndarray:
        """Balance wrench(es) of plant state(s) in ``wrench_frame`` (one (6,) or a batch (n, 6))."""
        w = np.array(self.robot.balance_wrench(pose, twist, accel, aero if self.aero else None, frame=self.frame),
                     dtype=float)
        if self.frame == "base":       # about the base origin (the frame's origin), not the TCP
            w[..., 3:6] += np.cross(np.asarray(pose, dtype=float)[..., :3], w[..., 0:3])
        return w

    def _send_wrench(self, stamp, w: np.ndarray) -> None:
        msg = WrenchStamped()
        msg.header.stamp = stamp
        msg.header.frame_id = self.p["wrench_frame"]
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = (float(x) for x in w[0:3])
        msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z = (float(x) for x in w[3:6])
        self.pub_w.publish(msg)

    def _send_js(self, stamp, lam: np.ndarray, lamd: np.ndarray, tau: np.ndarray) -> None:
        msg = JointState()
        msg.header.stamp = stamp
        msg.header.frame_id = "hexaglide_base"
        msg.name = list(SLIDER_NAMES)
        msg.position = [float(x) for x in lam]
        msg.velocity = [float(x) for x in lamd]
        msg.effort = [float(x) for x in tau]
        self.pub_js.publish(msg)

    def _publish_wrench(self) -> None:
        s = self._read()
        if s is None:
            return
        w = self._wrench(s["pose"], s["twist"], s["accel"], s["aero_wrench"])
        self._send_wrench(self.get_clock().now().to_msg(), w)

    def _publish_js(self) -> None:
        s = self._read()
        if s is None:
            return
        self._send_js(self.get_clock().now().to_msg(), s["lam"], s["lamd"], s["tau"])

    def _publish_samples(self) -> None:
        """sync_samples: every SYNC's plant state since the last call, each stamped with the time it stands for."""
        rows = self.child.region["samples"].pop()
        if not rows.shape[0]:
            return
        s = unpack_samples(rows)
        if self.full:      # the balance averaged over the SYNC period (plant.balance_mean: platform frame, TCP)
            w = np.array(s["balance_mean"], dtype=float)
            if self.frame == "base":
                R = rpy_to_matrix(s["pose"][:, 3:6])
                w = np.concatenate([np.einsum("nij,nj->ni", R, w[:, :3]), np.einsum("nij,nj->ni", R, w[:, 3:])], -1)
                w[:, 3:6] += np.cross(s["pose"][:, :3], w[:, 0:3])
        else:
            w = self._wrench(s["pose"], s["twist"], s["accel"], s["aero_wrench"]).reshape(-1, 6)
        for k in range(rows.shape[0]):
            ns = int(round(s["stamp"][k] * 1e9))
            stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
            self._send_wrench(stamp, w[k])
            self._send_js(stamp, s["lam"][k], s["lamd"][k], s["tau"][k])

    def _publish_diag(self) -> None:
        s = self._read()
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        alive = self.child.alive()
        for k, nid in enumerate(self.cfg.node_ids):
            st = DiagnosticStatus(name=f"{NODE}: {SLIDER_NAMES[k]}", hardware_id=f"mock canopen node {nid}")
            if s is None or not alive:
                st.level, st.message = DiagnosticStatus.ERROR, "firmware process not running"
            else:
                code = int(s["error_code"][k])
                st.level = DiagnosticStatus.ERROR if code else DiagnosticStatus.OK
                st.message = s["states"][k] + (f" (error 0x{code:04X})" if code else "")
                st.values = [KeyValue(key="nmt", value=s["nmt_names"][k]),
                             KeyValue(key="lambda_m", value=f"{s['lam'][k]:.6f}"),
                             KeyValue(key="rail_force_N", value=f"{s['tau'][k]:.1f}"),
                             KeyValue(key="silent", value=str(bool(s["silent"][k]))),
                             KeyValue(key="heartbeat_off", value=str(bool(s["no_heartbeat"][k])))]
            arr.status.append(st)
        st = DiagnosticStatus(name=f"{NODE}: plant", hardware_id="mock plant")
        if s is None or not alive:
            st.level, st.message = DiagnosticStatus.ERROR, "firmware process not running"
        else:
            st.level = DiagnosticStatus.ERROR if s["plant_error"] else DiagnosticStatus.OK
            st.message = "mechanism fault (see log)" if s["plant_error"] else "ok"
            st.values = [KeyValue(key="sync_count", value=str(int(s["sync_count"]))),
                         KeyValue(key="sim_time_s", value=f"{s['t']:.3f}"),
                         KeyValue(key="end_stop_hits", value=str(int(s["end_stop_hits"]))),
                         KeyValue(key="overruns", value=str(int(s["overruns"]))),
                         KeyValue(key="firmware_pid", value=str(self.child.pid))]
            if self.p["sync_samples"]:
                st.values.append(KeyValue(key="sync_samples_dropped", value=str(self.child.region["samples"].dropped)))
        arr.status.append(st)
        self.pub_diag.publish(arr)

    def shutdown(self) -> None:
        """Stop the firmware process (the drives vanish from the bus)."""
        self.child.stop(3.0)
        self.child.forward_logs(self.get_logger())


def main(args: list[str] | None = None) -> int:
    return run_node(MockDrivesNode, args, NODE)


if __name__ == "__main__":
    sys.exit(main())
