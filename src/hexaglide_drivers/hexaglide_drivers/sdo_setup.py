"""SDO configuration and sequencing of the drives outside the cycle: boot, parameters, PDO mapping, homing.

Everything here runs before :meth:`DriveMaster.run` owns the bus (or between two runs), over SDO with canopen's
notifier thread delivering the answers. The cycle itself never waits on an SDO.
"""
from __future__ import annotations

import logging
import time
from typing import Sequence

import canopen
import numpy as np

from . import cia402 as ds
from .config import DriveConfig, ip_period_encoding
from .cycle import DriveError

log = logging.getLogger("hexaglide_drivers.master")

NMT_RESET_NODE, NMT_START = 0x81, 0x01


class SdoAccess:
    """SDO reads and writes of drive ``k`` that raise :class:`DriveError` naming the slider, the object and why."""

    def __init__(self, nodes: Sequence[canopen.RemoteNode], names: Sequence[str], node_ids: Sequence[int]):
        self.nodes = list(nodes)
        self.names = list(names)
        self.node_ids = list(node_ids)

    def _where(self, k: int, index: int, sub: int | None) -> str:
        return (f"{self.names[k]} (node {self.node_ids[k]}): 0x{index:04X}"
                f"{'' if sub is None else f':{sub:02X}'}")

    def write(self, k: int, index: int, sub: int | None, value: int) -> None:
        node = self.nodes[k]
        try:
            var = node.sdo[index] if sub is None else node.sdo[index][sub]
            var.raw = int(value)
        except Exception as e:  # noqa: BLE001 - canopen raises SdoAbortedError / SdoCommunicationError
            raise DriveError(f"{self._where(k, index, sub)}: SDO write {int(value)} failed: {e}") from e

    def read(self, k: int, index: int, sub: int | None = None) -> int:
        node = self.nodes[k]
        try:
            var = node.sdo[index] if sub is None else node.sdo[index][sub]
            return int(var.raw)
        except Exception as e:  # noqa: BLE001
            raise DriveError(f"{self._where(k, index, sub)}: SDO read failed: {e}") from e


class DriveSetup:
    """Configures the drives of ``cfg`` over SDO and moves them through CiA 402 states one request at a time."""

    def __init__(self, cfg: DriveConfig, nodes: Sequence[canopen.RemoteNode], sdo: SdoAccess):
        self.cfg = cfg
        self.nodes = list(nodes)
        self.sdo = sdo
        self.names = list(cfg.names)
        self.n = cfg.n

    # ------------------------------------------------------------------ parameters
    def check_and_configure(self, k: int) -> str:
        """Check drive ``k`` is the drive the config describes, write its parameters; returns its identity."""
        cfg, sc, sdo = self.cfg, self.cfg.scaling, self.sdo
        name = f"{self.names[k]} (node {cfg.node_ids[k]})"
        mode = ds.MODE_CSP if cfg.mode == "csp" else ds.MODE_IP
        dev = sdo.read(k, 0x1000)
        if dev & 0xFFFF != 402:
            raise DriveError(f"{name}: device type 0x{dev:08X} is not a CiA 402 drive")
        modes = sdo.read(k, 0x6502)
        if not modes & (1 << (mode - 1)):
            raise DriveError(f"{name}: supported drive modes 0x{modes:08X} lack mode {mode} "
                             f"({ds.MODE_NAMES[mode]}); set cycle.mode")
        rated_mnm = sdo.read(k, ds.RATED_TORQUE)
        want = sc.rated_torque[k] * 1000.0
        if abs(rated_mnm - want) > 0.01 * want:
            raise DriveError(f"{name}: rated torque 0x6076 = {rated_mnm} mN m but scaling.rated_torque = "
                             f"{sc.rated_torque[k]} N m: force scaling would be wrong")
        enc = sdo.read(k, ds.ENCODER_RESOLUTION, 1)
        revs = sdo.read(k, ds.ENCODER_RESOLUTION, 2)
        if revs <= 0 or abs(enc / revs - sc.counts_per_rev[k]) > 0.5:
            raise DriveError(f"{name}: encoder resolution 0x608F = {enc}/{revs} increments/rev but "
                             f"scaling.counts_per_rev = {sc.counts_per_rev[k]:g}")
        try:
            identity = "vendor 0x%08X product 0x%08X rev 0x%08X serial %d" % tuple(
                sdo.read(k, 0x1018, s) for s in (1, 2, 3, 4))
        except DriveError:
            identity = "identity not readable"
        pmin_inc, pmax_inc = sc.limits_to_inc(cfg.position_min, cfg.position_max)
        ip_val, ip_idx = ip_period_encoding(cfg.cycle_period)
        consumer = (cfg.master_node_id << 16) | int(round(cfg.master_heartbeat_timeout * 1000))
        writes = [
            (0x1017, None, int(round(cfg.heartbeat_period * 1000))),
            (0x1016, 1, consumer),
            (0x1005, None, 0x80),
            (ds.MODES_OF_OPERATION, None, mode),
            (ds.IP_PERIOD, 1, ip_val),
            (ds.IP_PERIOD, 2, ip_idx),
            (ds.SOFTWARE_LIMITS, 1, pmin_inc[k]),
            (ds.SOFTWARE_LIMITS, 2, pmax_inc[k]),
            (ds.FOLLOWING_ERROR_WINDOW, None, sc.length_to_inc(cfg.following_error_window)[k]),
            (ds.QUICK_STOP_OPTION, None, cfg.quick_stop_option),
            (ds.QUICK_STOP_DECELERATION, None, sc.abs_accel_to_inc(cfg.quick_stop_deceleration)[k]),
            (ds.MAX_PROFILE_VELOCITY, None, sc.abs_velocity_to_inc(cfg.max_velocity)[k]),
        ]
        if cfg.homing.method == "drive":
            h = cfg.homing
            writes += [(ds.HOMING_METHOD, None, h.drive_method), (ds.HOME_OFFSET, None, int(sc.offset[k])),
                       (ds.HOMING_SPEEDS, 1, sc.abs_velocity_to_inc(h.search_speed)[k]),
                       (ds.HOMING_SPEEDS, 2, sc.abs_velocity_to_inc(h.zero_speed)[k]),
                       (ds.HOMING_ACCELERATION, None, sc.abs_accel_to_inc(h.acceleration)[k])]
        for index, sub, value in writes:
            sdo.write(k, index, sub, value)
        self.write_pdo_mapping(k)
        sdo.write(k, ds.CONTROLWORD, None, ds.CW_DISABLE_VOLTAGE)
        return identity

    def write_pdo_mapping(self, k: int) -> None:
        """RPDO/TPDO 1..4 of drive ``k``: the configured maps, synchronous (every SYNC); the others disabled."""
        node = self.nodes[k]
        try:
            for maps, cfg_maps in ((node.rpdo, self.cfg.rpdo), (node.tpdo, self.cfg.tpdo)):
                for i in range(1, 5):
                    pm = maps[i]
                    pm.clear()
                    pm.cob_id = pm.predefined_cob_id
                    pm.trans_type = 1
                    if i <= len(cfg_maps):
                        for e in cfg_maps[i - 1]:
                            pm.add_variable(e.index, e.subindex, e.bits)
                        pm.enabled = True
                    else:
                        pm.enabled = False
                    pm.save()
        except Exception as e:  # noqa: BLE001
            raise DriveError(f"{self.names[k]} (node {self.cfg.node_ids[k]}): writing the PDO mapping failed: "
                             f"{e}") from e

    # ------------------------------------------------------------------ states and positions over SDO
    def read_states(self) -> tuple[np.ndarray, list[str]]:
        sw = np.array([self.sdo.read(k, ds.STATUSWORD) for k in range(self.n)], dtype=np.int64)
        return sw, [ds.decode_state(int(x)) for x in sw]

    def read_positions(self) -> np.ndarray:
        return np.array([self.sdo.read(k, ds.POSITION_ACTUAL) for k in range(self.n)], dtype=np.int64)

    def state_machine(self, target: str, reset_fault: bool, prev_cw: np.ndarray) -> tuple[np.ndarray, list[str]]:
        """Walk all drives to ``target`` (enabled | switched_on | ready | disabled | halt) over SDO, bounded by
        ``master.state_timeout``; returns the last statuswords and states. ``prev_cw`` is updated in place."""
        deadline = time.monotonic() + self.cfg.state_timeout
        want = {"enabled": ds.OPERATION_ENABLED, "switched_on": ds.SWITCHED_ON, "ready": ds.READY,
                "disabled": ds.SWITCH_ON_DISABLED, "halt": None}[target]
        resets = np.zeros(self.n, dtype=int)
        while True:
            sw, states = self.read_states()
            if target == "halt":
                ok = [s in (ds.QUICK_STOP_ACTIVE, ds.SWITCH_ON_DISABLED, ds.FAULT) for s in states]
            else:
                ok = [s == want for s in states]
            if all(ok):
                return sw, states
            if time.monotonic() > deadline:
                raise DriveError(f"state change to {target} timed out after {self.cfg.state_timeout} s: "
                                 + ", ".join(f"{a}={s}" for a, s in zip(self.names, states)))
            for k in range(self.n):
                if ok[k]:
                    continue
                if states[k] == ds.FAULT and not reset_fault:
                    raise DriveError(f"{self.names[k]} is in FAULT: recover() to reset it")
                cw = ds.next_controlword(states[k], target, int(prev_cw[k]), reset_fault, self.cfg.quick_stop_option)
                if cw == ds.CW_FAULT_RESET:
                    resets[k] += 1
                    if resets[k] > 5:
                        raise DriveError(f"{self.names[k]}: fault reset did not clear the fault "
                                         f"(statusword 0x{int(sw[k]):04X})")
                if cw == ds.CW_ENABLE_OPERATION:       # enable where the drive stands
                    pos = self.sdo.read(k, ds.POSITION_ACTUAL)
                    csp = self.cfg.mode == "csp"
                    self.sdo.write(k, ds.TARGET_POSITION if csp else ds.IP_DATA, None if csp else 1, pos)
                self.sdo.write(k, ds.CONTROLWORD, None, cw)
                prev_cw[k] = cw
            time.sleep(0.005)

    # ------------------------------------------------------------------ homing
    def home_with_drives(self, prev_cw: np.ndarray) -> None:
        """The drives' own homing mode (0x6098), all six at once; returns with them SWITCHED ON in the cycle mode."""
        cfg, sdo = self.cfg, self.sdo
        for k in range(self.n):
            sdo.write(k, ds.MODES_OF_OPERATION, None, ds.MODE_HOMING)
        self.state_machine("enabled", True, prev_cw)
        for k in range(self.n):
            sdo.write(k, ds.CONTROLWORD, None, ds.CW_ENABLE_OPERATION | ds.CW_BIT4)
        deadline = time.monotonic() + max(cfg.state_timeout, 30.0)
        done = np.zeros(self.n, dtype=bool)
        while not done.all():
            for k in np.flatnonzero(~done):
                sw = sdo.read(k, ds.STATUSWORD)
                if sw & ds.SW_OP_SPECIFIC_13:
                    raise DriveError(f"{self.names[k]}: homing error (statusword 0x{sw:04X})")
                if sw & ds.SW_OP_SPECIFIC_12 and sw & ds.SW_TARGET_REACHED:
                    done[k] = True
            if time.monotonic() > deadline:
                raise DriveError("homing did not finish: " + ", ".join(self.names[k] for k in np.flatnonzero(~done)))
            time.sleep(0.01)
        mode = ds.MODE_CSP if cfg.mode == "csp" else ds.MODE_IP
        for k in range(self.n):
            sdo.write(k, ds.CONTROLWORD, None, ds.CW_SWITCH_ON)
            sdo.write(k, ds.MODES_OF_OPERATION, None, mode)
