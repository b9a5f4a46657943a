"""SDO configuration and sequencing of the drives outside the cycle: bring-up, parameters, PDO mapping, error
control, CiA 402 states and homing.

Everything here runs before :meth:`DriveMaster.run` owns the bus (or between two runs), over SDO with canopen's
notifier thread delivering the answers. The cycle itself never waits on an SDO.

Drives differ (docs/drivers.md, "Meeting real drives"). :class:`~hexaglide_drivers.drive_probe.DriveProbe` first
asks each drive what it is and has; :meth:`DriveSetup.configure` then writes only what the drive has, working
around what it lacks: no 0x60C2 (the interpolation period then comes from 0x1006), a refused quick stop option
(the nearest one it accepts), no heartbeat producer (node guarding), a read-only 0x1005.
"""
from __future__ import annotations

import logging
import math
import time
from typing import TYPE_CHECKING, Sequence

import canopen
import numpy as np
from canopen import objectdictionary as odm

from . import cia301 as co
from . import cia402 as ds
from .config import DriveConfig, ip_period_encoding
from .cycle import DriveError
from .drive_probe import DriveFacts, DriveProbe, SdoAccess, sdo_error_text
from .units import AxisScaling

if TYPE_CHECKING:
    from .error_control import DriveLink, ErrorControl

log = logging.getLogger("hexaglide_drivers.master")

NMT_RESET_NODE, NMT_START = co.NMT_RESET_NODE, co.NMT_START
BOOT_PROBE_TIMEOUT = 0.3       # [s] SDO probe of a drive whose boot-up message was not seen
#: quick stop options to fall back to when the configured one is refused (nearest behaviour first)
QUICK_STOP_FALLBACK = {0: (0, 2), 1: (1, 2), 2: (2, 1), 3: (3, 2), 4: (4, 2), 5: (5, 6, 2, 1), 6: (6, 5, 2, 1),
                       7: (7, 6, 2), 8: (8, 6, 2)}


class DriveSetup:
    """Configures the drives of ``cfg`` over SDO and moves them through CiA 402 states one request at a time."""

    def __init__(self, cfg: DriveConfig, nodes: Sequence[canopen.RemoteNode], sdo: SdoAccess):
        self.cfg = cfg
        self.nodes = list(nodes)
        self.sdo = sdo
        self.names = list(cfg.names)
        self.n = cfg.n
        self.probe = DriveProbe(cfg, nodes, sdo)
        self.facts = self.probe.facts

    # ------------------------------------------------------------------ bring-up
    def bring_up(self, errors: "ErrorControl", links: Sequence["DriveLink"]) -> AxisScaling:
        """NMT reset + boot-up wait, probe of every drive (identity, capacity, units), SDO configuration and PDO
        mapping, NMT start confirmed by every drive's heartbeat or node guarding answer; returns the scaling of
        what the drives reported."""
        cfg = self.cfg
        errors.reset()
        for node in self.nodes:
            node.nmt.send_command(NMT_RESET_NODE)
        missing = errors.wait_boot(cfg.boot_timeout, self.answers)
        if missing:
            raise DriveError(f"no boot-up within {cfg.boot_timeout} s after NMT reset (and no SDO answer) from: "
                             f"{', '.join(missing)} (bus {cfg.bus.describe()})")
        time.sleep(0.02)
        for k, link in enumerate(links):
            link.facts = self.probe.probe(k)
            link.identity = link.facts.describe_identity()
        scaling = self.probe.scaling()
        for k in range(self.n):
            self.configure(k, scaling)
        errors.start([f.error_control == "guarding" for f in self.facts])
        for node in self.nodes:
            node.nmt.send_command(NMT_START)
        # every drive must confirm OPERATIONAL in a heartbeat / guarding answer (0x1017 / 0x100C were just written)
        deadline = time.monotonic() + 3.0 * cfg.heartbeat_period + cfg.sdo_timeout
        while bad := errors.not_operational():
            if time.monotonic() > deadline:
                raise DriveError(f"no OPERATIONAL heartbeat / guarding answer after NMT start from: {', '.join(bad)}")
            time.sleep(0.005)
        return scaling

    def answers(self, k: int) -> bool:
        """Drive ``k`` answers an SDO read (its boot-up message may have been missed)."""
        sdo = self.nodes[k].sdo
        old = sdo.RESPONSE_TIMEOUT
        sdo.RESPONSE_TIMEOUT = min(old, BOOT_PROBE_TIMEOUT)
        try:
            self.sdo.read(k, co.DEVICE_TYPE)
            return True
        except DriveError:
            return False
        finally:
            sdo.RESPONSE_TIMEOUT = old

    def check_absolute_positions(self, lam: np.ndarray) -> None:
        """Absolute homing: every axis must read lambda within the software limits (+ homing.max_abs_error)."""
        cfg = self.cfg
        tol = cfg.homing.max_abs_error
        bad = [f"{self.names[k]} at {lam[k]:+.4f} m" for k in range(self.n)
               if not cfg.position_min[k] - tol <= lam[k] <= cfg.position_max[k] + tol]
        if bad:
            raise DriveError("absolute homing: position outside the software limits (wrong scaling.offset?): "
                             + ", ".join(bad))

    # ------------------------------------------------------------------ parameters
    def configure(self, k: int, sc: AxisScaling) -> DriveFacts:
        """Write drive ``k``'s parameters (DCF values first), error control and PDO mapping; returns its facts."""
        cfg, sdo, facts = self.cfg, self.sdo, self.facts[k]
        notes = facts.notes
        self._download_dcf(k)
        hb_ms = int(round(cfg.heartbeat_period * 1000))
        if facts.error_control == "heartbeat":
            sdo.write(k, co.PRODUCER_HEARTBEAT, None, hb_ms)
        else:
            if sdo.has(k, co.PRODUCER_HEARTBEAT):
                sdo.write(k, co.PRODUCER_HEARTBEAT, None, 0)
            sdo.write(k, co.GUARD_TIME, None, hb_ms)
            sdo.write(k, co.LIFE_TIME_FACTOR, None, int(math.ceil(cfg.heartbeat_loss_factor)))
        if sdo.has(k, co.CONSUMER_HEARTBEAT, 1):
            sdo.write(k, co.CONSUMER_HEARTBEAT, 1,
                      (cfg.master_node_id << 16) | int(round(cfg.master_heartbeat_timeout * 1000)))
        elif facts.error_control == "heartbeat":
            notes.append("no heartbeat consumer 0x1016: the drive does not watch the master")
        self._sync_cob(k)
        if sdo.has(k, co.COMM_CYCLE_PERIOD):
            sdo.write(k, co.COMM_CYCLE_PERIOD, None, int(round(cfg.cycle_period * 1e6)))
        mode = ds.MODE_CSP if cfg.mode == "csp" else ds.MODE_IP
        sdo.write(k, ds.MODES_OF_OPERATION, None, mode)
        if sdo.has(k, ds.IP_PERIOD, 1):
            ip_val, ip_idx = ip_period_encoding(cfg.cycle_period)
            sdo.write(k, ds.IP_PERIOD, 1, ip_val)
            sdo.write(k, ds.IP_PERIOD, 2, ip_idx)
        elif sdo.has(k, co.COMM_CYCLE_PERIOD):
            notes.append("no 0x60C2: the drive interpolates over 0x1006")
        elif mode == ds.MODE_IP:
            raise DriveError(f"{sdo.where(k)}: IP mode needs the interpolation period, and the drive has neither "
                             f"0x60C2 nor 0x1006")
        else:
            notes.append("no 0x60C2 and no 0x1006: the drive takes the SYNC interval as it comes")
        pmin, pmax = sc.limits_to_inc(cfg.position_min, cfg.position_max)
        for index, sub, value in (
                (ds.SOFTWARE_LIMITS, 1, pmin[k]), (ds.SOFTWARE_LIMITS, 2, pmax[k]),
                (ds.FOLLOWING_ERROR_WINDOW, None, sc.length_to_inc(cfg.following_error_window)[k]),
                (ds.QUICK_STOP_DECELERATION, None, sc.abs_accel_to_inc(cfg.quick_stop_deceleration)[k]),
                (ds.MAX_PROFILE_VELOCITY, None, sc.abs_velocity_to_inc(cfg.max_velocity)[k])):
            if sdo.has(k, index, sub):
                sdo.write(k, index, sub, value)
            else:
                notes.append(f"no 0x{index:04X}: not written")
        facts.quick_stop_option = self._quick_stop_option(k)
        for index, value in ((ds.FAULT_REACTION_OPTION, cfg.fault_reaction_option),
                             (ds.ABORT_CONNECTION_OPTION, cfg.abort_connection_option)):
            if value is None:
                continue
            if not sdo.has(k, index):
                notes.append(f"no 0x{index:04X}: the drive's own reaction applies")
            elif (code := sdo.try_write(k, index, None, value)) is not None:
                notes.append(f"0x{index:04X} = {value} refused (0x{code:08X}): the drive keeps "
                             f"{sdo.read(k, index, None)}")
                log.warning("%s: %s", sdo.where(k), notes[-1])
        if cfg.homing.method == "drive":
            h = cfg.homing
            for index, sub, value in ((ds.HOMING_METHOD, None, h.drive_method),
                                      (ds.HOME_OFFSET, None, int(sc.offset_units[k])),
                                      (ds.HOMING_SPEEDS, 1, sc.abs_velocity_to_inc(h.search_speed)[k]),
                                      (ds.HOMING_SPEEDS, 2, sc.abs_velocity_to_inc(h.zero_speed)[k]),
                                      (ds.HOMING_ACCELERATION, None, sc.abs_accel_to_inc(h.acceleration)[k])):
                sdo.write(k, index, sub, value)
        self.write_pdo_mapping(k)
        sdo.write(k, ds.CONTROLWORD, None, ds.CW_DISABLE_VOLTAGE)
        for note in notes:
            log.info("%s: %s", sdo.where(k), note)
        return facts

    def release_watch(self, k: int) -> None:
        """Drive ``k`` stops watching the master (a deliberate exit): heartbeat consumer / life guarding off."""
        facts, sdo = self.facts[k], self.sdo
        if facts is None:
            return
        if facts.error_control == "guarding":
            sdo.write(k, co.GUARD_TIME, None, 0)
        if sdo.has(k, co.CONSUMER_HEARTBEAT, 1):
            sdo.write(k, co.CONSUMER_HEARTBEAT, 1, 0)

    def _download_dcf(self, k: int) -> None:
        """The ParameterValues of a DCF (a commissioned drive's values), in index order, before our own writes;
        PDO parameters are left to :meth:`write_pdo_mapping`."""
        od = self.nodes[k].object_dictionary
        for index in sorted(od.indices):
            if co.RPDO_COMM <= index < co.TPDO_MAP + co.PDO_BLOCK:
                continue
            obj = od[index]
            entries = [(None, obj)] if isinstance(obj, odm.ODVariable) else [(s, obj[s]) for s in sorted(obj.subindices)]
            for sub, var in entries:
                if isinstance(var.value, int) and var.writable:
                    self.sdo.write(k, index, sub, var.value)

    def _sync_cob(self, k: int) -> None:
        sdo = self.sdo
        cob = sdo.read_optional(k, co.SYNC_COB_ID)
        if cob is None or cob & co.COB_ID_MASK == co.SYNC_COB_DEFAULT and not cob & co.COB_NO_RTR:
            return
        if sdo.try_write(k, co.SYNC_COB_ID, None, co.SYNC_COB_DEFAULT) is not None:
            raise DriveError(f"{sdo.where(k, co.SYNC_COB_ID)}: the drive expects SYNC on 0x{cob:08X} and refuses "
                             f"0x080, the master's SYNC")

    def _quick_stop_option(self, k: int) -> int:
        """Write drives.quick_stop_option, or the nearest option the drive accepts; returns the one it holds."""
        sdo, want = self.sdo, self.cfg.quick_stop_option
        if not sdo.has(k, ds.QUICK_STOP_OPTION):
            self.facts[k].notes.append("no 0x605A: CiA 402 default quick stop (2, ramp to SWITCH ON DISABLED)")
            return 2
        var = self.nodes[k].object_dictionary[ds.QUICK_STOP_OPTION]
        for option in QUICK_STOP_FALLBACK[want]:
            if var.min is not None and option < var.min or var.max is not None and option > var.max:
                continue                                   # outside the range its EDS gives
            if sdo.try_write(k, ds.QUICK_STOP_OPTION, None, option) is None:
                if option != want:
                    self.facts[k].notes.append(f"quick stop option {want} refused: {option} used "
                                               f"({ds.QUICK_STOP_OPTIONS[option][0]} -> "
                                               f"{ds.QUICK_STOP_OPTIONS[option][1]})")
                    log.warning("%s: %s", sdo.where(k), self.facts[k].notes[-1])
                return option
        raise DriveError(f"{sdo.where(k, ds.QUICK_STOP_OPTION)}: refuses quick stop options {QUICK_STOP_FALLBACK[want]}")

    def write_pdo_mapping(self, k: int) -> None:
        """The configured RPDOs / TPDOs (synchronous, every SYNC); the drive's other PDOs disabled where enabled."""
        node, facts, sdo = self.nodes[k], self.facts[k], self.sdo
        for maps, cfg_maps, count, rx in ((node.rpdo, self.cfg.rpdo, len(facts.rpdo_capacity), True),
                                          (node.tpdo, self.cfg.tpdo, len(facts.tpdo_capacity), False)):
            kind = "RPDO" if rx else "TPDO"
            for i in range(1, count + 1):
                if i <= len(cfg_maps):
                    pm = maps[i]
                    try:
                        pm.clear()
                        pm.cob_id = pm.predefined_cob_id
                        pm.rtr_allowed = rx          # TPDO: bit 30 set (no RTR); RPDO: bit 30 is reserved
                        pm.trans_type = 1
                        for e in cfg_maps[i - 1]:
                            pm.add_variable(e.index, e.subindex, e.bits)
                        pm.enabled = True
                        pm.save()
                    except Exception as e:  # noqa: BLE001
                        raise DriveError(f"{sdo.where(k)}: writing {kind}{i} failed: {sdo_error_text(e)}") from e
                    continue
                comm = (co.RPDO_COMM if rx else co.TPDO_COMM) + i - 1
                cob = sdo.read(k, comm, 1)
                if cob & co.COB_INVALID:
                    continue
                if (code := sdo.try_write(k, comm, 1, cob | co.COB_INVALID)) is not None:
                    facts.notes.append(f"{kind}{i} cannot be disabled (0x{code:08X}): "
                                       + ("its frames are ignored" if not rx else "the master never sends it"))
                    log.warning("%s: %s", sdo.where(k), facts.notes[-1])

    # ------------------------------------------------------------------ states and positions over SDO
    def read_states(self) -> tuple[np.ndarray, list[str]]:
        sw = np.array([self.sdo.read(k, ds.STATUSWORD) for k in range(self.n)], dtype=np.int64)
        return sw, [ds.decode_state(int(x)) for x in sw]

    def read_positions(self) -> np.ndarray:
        return np.array([self.sdo.read(k, ds.POSITION_ACTUAL) for k in range(self.n)], dtype=np.int64)

    def quick_stop_options(self) -> np.ndarray:
        return np.array([f.quick_stop_option if f is not None else self.cfg.quick_stop_option for f in self.facts])

    def state_machine(self, target: str, reset_fault: bool, prev_cw: np.ndarray) -> tuple[np.ndarray, list[str]]:
        """Walk all drives to ``target`` (enabled | switched_on | ready | disabled | halt) over SDO, bounded by
        ``master.state_timeout``; returns the last statuswords and states. ``prev_cw`` is updated in place."""
        deadline = time.monotonic() + self.cfg.state_timeout
        want = {"enabled": ds.OPERATION_ENABLED, "switched_on": ds.SWITCHED_ON, "ready": ds.READY,
                "disabled": ds.SWITCH_ON_DISABLED, "halt": None}[target]
        resets = np.zeros(self.n, dtype=int)
        qso = self.quick_stop_options()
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
                cw = ds.next_controlword(states[k], target, int(prev_cw[k]), reset_fault, int(qso[k]))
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
