"""What each drive is and has, asked over SDO before anything is written: identity 0x1018 against the
expectation (drives.identity, else the drive's EDS/DCF), device type, supported modes, PDO channels and mapping
capacity and mappability (its EDS/DCF), heartbeat producer or node guarding, and its position units - the factor
group 0x6093/0x6094/0x6097, or the feed constant chain 0x608F x 0x6091 / 0x6092, else raw increments.

:class:`SdoAccess` is the SDO access of the master that names the drive and the object in every error.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence

import canopen
from canopen import objectdictionary as odm
from canopen.sdo import SdoAbortedError

from . import cia301 as co
from . import cia402 as ds
from .config import DriveConfig
from .cycle import DriveError
from .units import AxisScaling

log = logging.getLogger("hexaglide_drivers.master")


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
            raise DriveError(f"{self.where(k, index, sub)}: SDO write {int(value)} failed: {sdo_error_text(e)}") from e

    def read(self, k: int, index: int, sub: int | None = None) -> int:
        try:
            return int(self._var(k, index, sub).raw)
        except Exception as e:  # noqa: BLE001
            raise DriveError(f"{self.where(k, index, sub)}: SDO read failed: {sdo_error_text(e)}") from e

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
            raise DriveError(f"{self.where(k, index, sub)}: SDO read failed: {sdo_error_text(e)}") from e
        except Exception as e:  # noqa: BLE001
            raise DriveError(f"{self.where(k, index, sub)}: SDO read failed: {sdo_error_text(e)}") from e

    def try_write(self, k: int, index: int, sub: int | None, value: int) -> Optional[int]:
        """Write; the abort code when the drive refuses the value (other failures raise DriveError)."""
        try:
            self._var(k, index, sub).raw = int(value)
            return None
        except SdoAbortedError as e:
            return e.code
        except Exception as e:  # noqa: BLE001
            raise DriveError(f"{self.where(k, index, sub)}: SDO write {int(value)} failed: {sdo_error_text(e)}") from e


def sdo_error_text(e: Exception) -> str:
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


class DriveProbe:
    """Probes the drives of ``cfg`` over ``sdo``; ``facts[k]`` holds what drive ``k`` told."""

    def __init__(self, cfg: DriveConfig, nodes: Sequence[canopen.RemoteNode], sdo: SdoAccess):
        self.cfg = cfg
        self.nodes = list(nodes)
        self.sdo = sdo
        self.facts: list[Optional[DriveFacts]] = [None] * cfg.n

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
