"""The object dictionary of one mock drive: canopen's LocalNode (SDO server on the EDS/DCF), a decoded parameter
cache for the firmware, the SDO access rules a real drive enforces, and the user-unit factors.

LocalNode serves expedited and segmented SDO transfers and checks existence, access type and length. What it does
not check is added here: a sub-index other than 0 of a plain variable, or one an array does not define (canopen's
ODArray makes up any sub-index 1..255) - abort 0x06090011 -, the value limits of the
EDS (0x06090031 / 0x06090032), and the rules of the objects the firmware owns (a validator per index, raising
``SdoAbortedError``). Objects whose value lives in the firmware (statusword, actual position, ...) are answered by a
reader callback instead of the store.
"""
from __future__ import annotations

import logging
from fractions import Fraction
from pathlib import Path
from typing import Callable, Optional

import canopen
from canopen import objectdictionary as odm
from canopen.sdo import SdoAbortedError

from .. import cia301 as co
from .. import cia402 as ds

log = logging.getLogger("hexaglide_drivers.mock")

#: validator(index, sub, value) -> None, raises SdoAbortedError to refuse the write
Validator = Callable[[int, int, int], None]
#: reader(index, sub) -> value, or None to answer from the store
Reader = Callable[[int, int], Optional[int]]
#: observer(index, sub, value) after a write was accepted (and stored)
Observer = Callable[[int, int, int], None]


class ObjectStore:
    """Object dictionary + parameter cache of one drive (node ``node_id``, dictionary from ``eds``)."""

    def __init__(self, node_id: int, eds: str | Path):
        self.node_id = node_id
        self.node = canopen.LocalNode(node_id, str(eds))
        # canopen's NmtSlave would start a python-can periodic heartbeat on 0x1017 writes; the firmware sends
        # heartbeats itself (comm.py)
        self.node._write_callbacks.remove(self.node.nmt.on_write)
        self.od = self.node.object_dictionary
        self.node.add_read_callback(self._on_read)
        self.node.add_write_callback(self._on_write)
        self._cache: dict[tuple[int, int], Optional[int]] = {}
        self._fixed: dict[tuple[int, int], int] = {}        # values the firmware imposes (identity, mechanics)
        self.validators: dict[int, Validator] = {}
        self.readers: dict[int, Reader] = {}
        self.observers: list[Observer] = []
        self.version = 0                                     # bumped by every accepted write and every reset

    # ------------------------------------------------------------------ dictionary queries
    def has(self, index: int, sub: int | None = None) -> bool:
        """The object (and sub-index) exists in this drive's dictionary."""
        if index not in self.od:
            return False
        obj = self.od[index]
        if sub is None or isinstance(obj, odm.ODVariable):
            return sub in (None, 0)
        return sub in obj.subindices          # (an ODArray would make up any sub-index 1..255)

    def variable(self, index: int, sub: int = 0) -> odm.ODVariable:
        obj = self.od[index]
        return obj if isinstance(obj, odm.ODVariable) else obj[sub]

    def subs(self, index: int) -> list[int]:
        """Sub-indices of a record / array (without 0), [] for a variable or a missing object."""
        if index not in self.od or isinstance(self.od[index], odm.ODVariable):
            return []
        return sorted(s for s in self.od[index].subindices if s != 0)

    def get(self, index: int, sub: int = 0, default: Optional[int] = None) -> Optional[int]:
        """Decoded value (cached) of a stored object, ``default`` when the drive does not have it."""
        key = (index, sub)
        if key in self._cache:
            v = self._cache[key]
            return default if v is None else v
        v = None
        if self.has(index, sub):
            var = self.variable(index, sub)
            try:
                raw = self.node.data_store.get(index, {}).get(sub)
                if raw is None:
                    val = var.value if var.value is not None else var.default
                    v = None if val is None else int(val)
                else:
                    v = int(var.decode_raw(raw))
            except (TypeError, ValueError):
                v = None
        self._cache[key] = v
        return default if v is None else v

    def set(self, index: int, sub: int, value: int) -> None:
        """Store a value as the firmware (no SDO rules), e.g. a value computed from the mechanics."""
        var = self.variable(index, sub)
        self.node.data_store.setdefault(index, {})[sub] = var.encode_raw(int(value))
        self._cache[(index, sub)] = int(value)
        self.version += 1

    def fix(self, index: int, sub: int, value: int) -> None:
        """A value the firmware imposes now and after every reset (serial number, encoder resolution, ...)."""
        if self.has(index, sub):
            self._fixed[(index, sub)] = int(value)
            self.set(index, sub, value)

    def reset(self, communication_only: bool) -> None:
        """NMT reset: back to the EDS/DCF values (0x1000-0x1FFF only for reset communication)."""
        store = self.node.data_store
        for index in [i for i in store if not communication_only or i in co.COMMUNICATION_AREA]:
            del store[index]
        self._cache.clear()
        for (index, sub), value in self._fixed.items():
            if not communication_only or index in co.COMMUNICATION_AREA:
                self.set(index, sub, value)
        self.version += 1

    # ------------------------------------------------------------------ SDO hooks (called by LocalNode)
    def _check_sub(self, index: int, subindex: int) -> None:
        if not self.has(index, subindex):
            raise SdoAbortedError(co.ABORT_NO_SUBINDEX)

    def _on_read(self, index: int, subindex: int, od) -> Optional[int]:
        self._check_sub(index, subindex)
        reader = self.readers.get(index)
        return reader(index, subindex) if reader is not None else None

    def _on_write(self, index: int, subindex: int, od, data: bytes) -> None:
        self._check_sub(index, subindex)
        value = od.decode_raw(data)
        if isinstance(value, int):
            if od.min is not None and value < od.min:
                raise SdoAbortedError(co.ABORT_VALUE_TOO_LOW)
            if od.max is not None and value > od.max:
                raise SdoAbortedError(co.ABORT_VALUE_TOO_HIGH)
            check = self.validators.get(index) or self.validators.get(_block(index))
            if check is not None:
                check(index, subindex, value)
            self._cache[(index, subindex)] = value
        else:
            self._cache.pop((index, subindex), None)
        self.version += 1
        for observe in self.observers:
            observe(index, subindex, value)

    # ------------------------------------------------------------------ user units (CiA 402 factor objects)
    def unit_factors(self) -> tuple[float, float, float]:
        """Increments per position user unit, (increments/s) per velocity unit, (increments/s^2) per acceleration
        unit. The factor group 0x6093 / 0x6094 / 0x6097 when the drive has it, else the feed constant chain
        0x608F x 0x6091 / 0x6092; 1 (user unit = increment) when neither exists."""
        pos = self._ratio(ds.POSITION_FACTOR)
        if pos is None:
            feed = self._ratio(ds.FEED_CONSTANT)
            enc = self._ratio(ds.ENCODER_RESOLUTION) or Fraction(1)
            gear = self._ratio(ds.GEAR_RATIO) or Fraction(1)
            pos = enc * gear / feed if feed else Fraction(1)
        vel = self._ratio(ds.VELOCITY_ENCODER_FACTOR) or pos
        acc = self._ratio(ds.ACCELERATION_FACTOR) or pos
        return float(pos), float(vel), float(acc)

    def _ratio(self, index: int) -> Optional[Fraction]:
        num, den = self.get(index, 1), self.get(index, 2)
        if not num or not den:
            return None
        return Fraction(num, den)


def _block(index: int) -> int:
    """The first index of a PDO parameter block (0x1400, 0x1600, 0x1800, 0x1A00) or ``index`` itself."""
    if co.RPDO_COMM <= index < co.TPDO_MAP + co.PDO_BLOCK:
        return index & ~(co.PDO_BLOCK - 1)
    return index
