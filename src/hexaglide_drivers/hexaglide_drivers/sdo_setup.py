"""SDO configuration and sequencing of the drives outside the cycle: identity, probing, units, parameters, PDO
mapping, error control, CiA 402 states and homing.

Everything here runs before :meth:`DriveMaster.run` owns the bus (or between two runs), over SDO with canopen's
notifier thread delivering the answers. The cycle itself never waits on an SDO.

Drives differ (docs/drivers.md, "Meeting real drives"). :meth:`DriveSetup.probe` asks each drive what it is and
what it has - identity 0x1018 against the expectation, PDO channels and mapping capacity (its EDS/DCF), the
optional objects, its position units - and :meth:`DriveSetup.configure` writes only what the drive has, working
around what it lacks: no 0x60C2 (the interpolation period then comes from 0x1006), a refused quick stop option
(the nearest one it accepts), no heartbeat producer (node guarding), a read-only 0x1005.
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence

import canopen
import numpy as np
from canopen import objectdictionary as odm
from canopen.sdo import SdoAbortedError

from . import cia301 as co
from . import cia402 as ds
from .config import DriveConfig, ip_period_encoding
from .cycle import DriveError
from .units import AxisScaling

log = logging.getLogger("hexaglide_drivers.master")

NMT_RESET_NODE, NMT_START = co.NMT_RESET_NODE, co.NMT_START
#: quick stop options to fall back to when the configured one is refused (nearest behaviour first)
QUICK_STOP_FALLBACK = {0: (0, 2), 1: (1, 2), 2: (2, 1), 3: (3, 2), 4: (4, 2), 5: (5, 6, 2, 1), 6: (6, 5, 2, 1),
                       7: (7, 6, 2), 8: (8, 6, 2)}


class SdoAccess:
    """SDO reads and writes of drive ``k`` that raise :class:`DriveError` naming the slider, the object and why."""

    def __init__(self, nodes: Sequence[canopen.RemoteNode], names: Sequence[str], node_ids: Sequence[int]):
        self.nodes = list(nodes)
        self.names = list(names)
        self.node_ids = list(node_ids)

    def where(self, k: int, index: int | None = None, sub: int | None = None) -> str:
        at = "" if index is None else f": 0x{index:04X}" + ("" if sub is None else f":{sub:02X}")
        return f"{self.names[k]} (node {self.node_ids[k]}){at}"

    def _var(self, k: int, index: int, sub: int | None):
        node = self.nodes[k]
        return node.sdo[index] if sub is None else node.sdo[index][sub]

    def write(self, k: int, index: int, sub: int | None, value: int) -> None:
        try:
            self._var(k, index, sub).raw = int(value)
        except Exception as e:  # noqa: BLE001 - canopen raises SdoAbortedError / SdoCommunicationError / KeyError
            raise DriveError(f"{self.where(k, index, sub)}: SDO write {int(value)} failed: {_why(e)}") from e

    def read(self, k: int, index: int, sub: int | None = None) -> int:
        try:
            return int(self._var(k, index, sub).raw)
        except Exception as e:  # noqa: BLE001
            raise DriveError(f"{self.where(k, index, sub)}: SDO read failed: {_why(e)}") from e

    def has(self, k: int, index: int, sub: int | None = None) -> bool:
        """The drive's EDS/DCF lists the object (and sub-index)."""
        od = self.nodes[k].object_dictionary
        if index not in od:
            return False
        obj = od[index]
        return sub is None or isinstance(obj, odm.ODVariable) or sub in obj.subindices

    def read_optional(self, k: int, index: int, sub: int | None = None) -> Optional[int]:
        """The value, or None when the drive does not have the object (not in its EDS, or aborted as absent)."""
        if not self.has(k, index, sub):
            return None
        try:
            return int(self._var(k, index, sub).raw)
        except SdoAbortedError as e:
            if e.code in co.ABORT_ABSENT:
                return None
            raise DriveError(f"{self.where(k, index, sub)}: SDO read failed: {_why(e)}") from e
        except Exception as e:  # noqa: BLE001
            raise DriveError(f"{self.where(k, index, sub)}: SDO read failed: {_why(e)}") from e

    def try_write(self, k: int, index: int, sub: int | None, value: int) -> Optional[int]:
        """Write; the abort code when the drive refuses the value (other failures raise DriveError)."""
        try:
            self._var(k, index, sub).raw = int(value)
            return None
        except SdoAbortedError as e:
            return e.code
        except Exception as e:  # noqa: BLE001
            raise DriveError(f"{self.where(k, index, sub)}: SDO write {int(value)} failed: {_why(e)}") from e


def _why(e: Exception) -> str:
    if isinstance(e, SdoAbortedError):
        return f"abort 0x{e.code:08X} ({co.ABORT_NAMES.get(e.code, 'abort')})"
    return f"{type(e).__name__}: {e}"


@dataclass
class DriveFacts:
    """What :meth:`DriveSetup.probe` learned about one drive."""

    identity: dict[str, int]                 # vendor / product / revision / serial as read
    error_control: str                       # heartbeat | guarding
    rpdo_capacity: list[int]                 # mapping entries of each RPDO the drive has
    tpdo_capacity: list[int]
    counts_per_rev: float
    gear_ratio: float
    rated_torque: float                      # [N m]
    inc_per_unit: float                      # increments per position unit (1 = raw increments)
    vel_inc_per_unit: float
    acc_inc_per_unit: float
    units: str                               # how the units were found, for diagnostics
    quick_stop_option: int = 2               # the option the drive holds after configure
    notes: list[str] = field(default_factory=list)         # workarounds taken

    def describe_identity(self) -> str:
        i = self.identity
        return "vendor 0x%08X product 0x%08X rev 0x%08X serial %s" % (
            i["vendor"], i["product"], i["revision"], "?" if i.get("serial") is None else f"0x{i['serial']:08X}")


class DriveSetup:
    """Configures the drives of ``cfg`` over SDO and moves them through CiA 402 states one request at a time."""

    def __init__(self, cfg: DriveConfig, nodes: Sequence[canopen.RemoteNode], sdo: SdoAccess):
        self.cfg = cfg
        self.nodes = list(nodes)
        self.sdo = sdo
        self.names = list(cfg.names)
        self.n = cfg.n
        self.facts: list[Optional[DriveFacts]] = [None] * self.n

    # ------------------------------------------------------------------ probing
    def probe(self, k: int) -> DriveFacts:
        """Identity, profile, PDO capacity, error control and units of drive ``k``; DriveError when it cannot be
        the drive the configuration describes."""
        cfg, sdo = self.cfg, self.sdo
        where = sdo.where(k)
        identity = self._check_identity(k)
        dev = sdo.read(k, co.DEVICE_TYPE)
        if dev & 0xFFFF != 402:
            raise DriveError(f"{where}: device type 0x{dev:08X} is not a CiA 402 drive")
        notes: list[str] = []
        mode = ds.MODE_CSP if cfg.mode == "csp" else ds.MODE_IP
        modes = sdo.read_optional(k, ds.SUPPORTED_DRIVE_MODES)
        if modes is None:
            notes.append("no 0x6502: mode support not verified")
        elif not modes >> (mode - 1) & 1:
            raise DriveError(f"{where}: supported drive modes 0x{modes:08X} lack mode {mode} ({ds.MODE_NAMES[mode]}); "
                             f"set cycle.mode")
        rcap, tcap = self._capacity(k, True), self._capacity(k, False)
        for maps, cap, kind in ((cfg.rpdo, rcap, "RPDO"), (cfg.tpdo, tcap, "TPDO")):
            if len(maps) > len(cap):
                raise DriveError(f"{where}: pdo.{kind.lower()} needs {len(maps)} {kind}s, the drive has {len(cap)} "
                                 f"({Path(cfg.eds[k]).name})")
            for i, m in enumerate(maps):
                if len(m) > cap[i]:
                    raise DriveError(f"{where}: {kind}{i + 1} maps {len(m)} objects, the drive maps at most {cap[i]}")
                for e in m:
                    if not self._mappable(k, e.index, e.subindex):
                        raise DriveError(f"{where}: {e.name} (0x{e.index:04X}:{e.subindex:02X}) is not PDO-mappable "
                                         f"on this drive ({Path(cfg.eds[k]).name})")
        error_control = self._error_control(k)
        facts = DriveFacts(identity=identity, error_control=error_control, rpdo_capacity=rcap, tpdo_capacity=tcap,
                           notes=notes, **self._units(k, notes))
        self.facts[k] = facts
        return facts

    def _check_identity(self, k: int) -> dict[str, int]:
        sdo, want = self.sdo, self.cfg.identity[k]
        got = {name: sdo.read(k, co.IDENTITY, sub) for sub, name in co.IDENTITY_FIELDS.items() if sub < 4}
        got["serial"] = sdo.read_optional(k, co.IDENTITY, 4)
        bad = [f"{name} 0x{got[name]:08X} on the bus, 0x{getattr(want, name):08X} expected"
               for name in ("vendor", "product", "revision", "serial")
               if getattr(want, name) is not None and got[name] != getattr(want, name)]
        if bad:
            raise DriveError(f"{sdo.where(k)}: identity 0x1018 does not match ({'; '.join(bad)}; expectation from "
                             f"drives.identity / {Path(self.cfg.eds[k]).name}): wrong or swapped drive on this node id")
        return got

    def _capacity(self, k: int, rx: bool) -> list[int]:
        """Mapping entries of each PDO channel the drive's EDS/DCF describes."""
        od = self.nodes[k].object_dictionary
        comm, mapping = (co.RPDO_COMM, co.RPDO_MAP) if rx else (co.TPDO_COMM, co.TPDO_MAP)
        out = []
        for i in range(co.PDO_BLOCK):
            if comm + i not in od or mapping + i not in od:
                break
            out.append(len([s for s in od[mapping + i].subindices if s != 0]))
        return out

    def _mappable(self, k: int, index: int, sub: int) -> bool:
        od = self.nodes[k].object_dictionary
        if index not in od:
            return False
        obj = od[index]
        var = obj if isinstance(obj, odm.ODVariable) else obj.subindices.get(sub)
        return var is not None and var.pdo_mappable

    def _error_control(self, k: int) -> str:
        want, sdo = self.cfg.error_control, self.sdo
        heartbeat = sdo.has(k, co.PRODUCER_HEARTBEAT)
        guarding = sdo.has(k, co.GUARD_TIME) and sdo.has(k, co.LIFE_TIME_FACTOR)
        if want == "heartbeat" and not heartbeat or want == "guarding" and not guarding:
            raise DriveError(f"{sdo.where(k)}: drives.error_control = {want}, but the drive has no "
                             f"{'heartbeat producer 0x1017' if want == 'heartbeat' else 'node guarding 0x100C/0x100D'}")
        if want != "auto":
            return want
        if heartbeat:
            return "heartbeat"
        if guarding:
            return "guarding"
        raise DriveError(f"{sdo.where(k)}: neither a heartbeat producer (0x1017) nor node guarding (0x100C/0x100D): "
                         f"a lost drive could not be detected")

    def _units(self, k: int, notes: list[str]) -> dict:
        """Encoder, gear, rated torque and the position / velocity / acceleration unit factors of drive ``k``."""
        sdo, sc = self.sdo, self.cfg.scaling
        where = sdo.where(k)

        def ratio(index: int) -> Optional[float]:
            a, b = sdo.read_optional(k, index, 1), sdo.read_optional(k, index, 2)
            return a / b if a and b else None

        counts = ratio(ds.ENCODER_RESOLUTION) or float(sc.counts_per_rev[k])
        gear = ratio(ds.GEAR_RATIO) or float(sc.gear_ratio[k])
        torque_mnm = sdo.read_optional(k, ds.RATED_TORQUE)
        torque = torque_mnm / 1000.0 if torque_mnm else float(sc.rated_torque[k])
        for what, drive, config in (("encoder resolution 0x608F", counts, sc.counts_per_rev[k]),
                                    ("gear ratio 0x6091", gear, sc.gear_ratio[k]),
                                    ("rated torque 0x6076", torque, sc.rated_torque[k])):
            if abs(drive - config) > 0.01 * abs(config):
                notes.append(f"{what} = {drive:g} on the drive, {config:g} in drives.yaml scaling: the drive's value is used")
                log.warning("%s: %s", where, notes[-1])
        pos = ratio(ds.POSITION_FACTOR)
        if pos is not None:
            units = f"factor group 0x6093: {pos:g} increments per position unit"
        else:
            feed = ratio(ds.FEED_CONSTANT)
            pos = counts * gear / feed if feed else 1.0
            units = (f"feed constant 0x6092: {pos:g} increments per position unit" if feed
                     else "raw increments (no 0x6092 / 0x6093)")
        vel = ratio(ds.VELOCITY_ENCODER_FACTOR) or pos
        acc = ratio(ds.ACCELERATION_FACTOR) or pos
        return dict(counts_per_rev=counts, gear_ratio=gear, rated_torque=torque, inc_per_unit=pos,
                    vel_inc_per_unit=vel, acc_inc_per_unit=acc, units=units)

    def scaling(self) -> AxisScaling:
        """The configured scaling with the values the drives reported (after :meth:`probe` of all drives)."""
        f = self.facts
        return self.cfg.scaling.for_drives(
            counts_per_rev=[x.counts_per_rev for x in f], gear_ratio=[x.gear_ratio for x in f],
            rated_torque=[x.rated_torque for x in f], inc_per_unit=[x.inc_per_unit for x in f],
            vel_inc_per_unit=[x.vel_inc_per_unit for x in f], acc_inc_per_unit=[x.acc_inc_per_unit for x in f])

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
                        raise DriveError(f"{sdo.where(k)}: writing {kind}{i} failed: {_why(e)}") from e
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
