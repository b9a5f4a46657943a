"""PDOs of one mock drive: CiA 301 validation of every configuration write, and the channels built from it.

Rules enforced at write time (abort codes of CiA 301):

* communication parameter sub 1 (COB-ID): bits 11..28 only with a 29-bit frame, and 29-bit frames are not
  supported; a valid PDO keeps its CAN-ID (disable it first, bit 31); restricted CAN-IDs are refused
  -> 0x06090030;
* sub 2 (transmission type): 241..251 reserved; 252/253 (RTR-only) not supported; RPDOs 241..253 -> 0x06090030;
* sub 3 (inhibit time) and sub 6 (SYNC start value, 0..240) only while the PDO is not valid -> 0x06090030;
* mapping sub 0: not while the PDO is valid (0x06090030); more objects than the entries this PDO has, or more
  than 64 bits (0x06040042); every entry up to the count must be mappable (below);
* mapping sub 1..n: not while the PDO is valid or sub 0 is not 0 (0x06090030); the object must exist
  (0x06020000 / 0x06090011), be mappable in that direction (RPDO: writable, TPDO: readable) and mapped with its
  full length (0x06040041); dummy entries 0x0002..0x0007 only where the EDS lists them, and only in RPDOs.

Writing the value a parameter already has is always accepted (it changes nothing). A configuration that passes
these rules can always be built; :class:`PdoConfigError` is left for values that came from the EDS/DCF itself.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import Optional

from canopen import objectdictionary as odm
from canopen.sdo import SdoAbortedError

from .. import cia301 as co
from .objects import ObjectStore

#: struct format of the mappable data types (CiA 301 basic types up to 32 bits)
_FORMATS = {odm.BOOLEAN: "?", odm.INTEGER8: "b", odm.INTEGER16: "h", odm.INTEGER32: "i",
            odm.UNSIGNED8: "B", odm.UNSIGNED16: "H", odm.UNSIGNED32: "I", odm.REAL32: "f"}
DUMMY_TYPES = range(0x0002, 0x0008)       # INTEGER8 .. UNSIGNED32 as dummy entries (index = data type)


_RANGES = {"b": (-128, 127), "B": (0, 255), "h": (-32768, 32767), "H": (0, 65535),
           "i": (-(2 ** 31), 2 ** 31 - 1), "I": (0, 2 ** 32 - 1)}


def _saturate(v, fmt: str):
    lo, hi = _RANGES.get(fmt, (None, None))
    return v if lo is None else max(lo, min(hi, int(v)))


class PdoConfigError(ValueError):
    """A PDO configuration (from the EDS/DCF) the drive cannot serve."""


def _abort(code: int) -> None:
    raise SdoAbortedError(code)


@dataclass
class PdoChannel:
    """One RPDO or TPDO as configured: communication parameters, mapped objects and their codec."""

    rx: bool
    number: int                         # 1-based
    cob_id: int                         # 11-bit CAN-ID
    valid: bool
    trans_type: int
    inhibit: float = 0.0                # [s]
    event_timer: float = 0.0            # [s]
    entries: list[tuple[int, int, int]] = field(default_factory=list)   # (index, sub, bits); dummies index < 8
    codec: struct.Struct = field(default_factory=lambda: struct.Struct("<"))
    keys: list[Optional[tuple[int, int]]] = field(default_factory=list)  # per value, None for a dummy
    # runtime
    data: Optional[bytes] = None        # RPDO: received, not yet applied (synchronous types)
    sync_count: int = 0                 # TPDO: SYNCs since the last transmission
    last_sent: Optional[bytes] = None   # TPDO: last transmitted data (change detection)
    last_time: float = -1e9             # TPDO: time of the last transmission (inhibit / event timer)

    @property
    def synchronous(self) -> bool:
        return self.trans_type <= co.TRANS_SYNC_MAX

    @property
    def size(self) -> int:
        return self.codec.size

    def label(self) -> str:
        return f"{'RPDO' if self.rx else 'TPDO'}{self.number} 0x{self.cob_id:03X}"

    def encode(self, values: list) -> bytes:
        """The frame of these values (a value outside its type's range is saturated, as a drive clamps it)."""
        try:
            return self.codec.pack(*values)
        except struct.error:
            chars = [c for c in self.codec.format.lstrip("<") if c.isalpha() and c != "x"]
            return self.codec.pack(*[_saturate(v, c) for v, c in zip(values, chars)])


class PdoConfig:
    """The PDO channels of one drive: validates writes to 0x1400-0x1BFF and builds the channels."""

    def __init__(self, store: ObjectStore):
        self.store = store
        self.rpdo_count = self._count(co.RPDO_COMM)
        self.tpdo_count = self._count(co.TPDO_COMM)
        for block in (co.RPDO_COMM, co.RPDO_MAP, co.TPDO_COMM, co.TPDO_MAP):
            store.validators[block] = self.validate

    def _count(self, base: int) -> int:
        n = 0
        while self.store.has(base + n) and self.store.has(base + 0x200 + n):
            n += 1
        return n

    # ------------------------------------------------------------------ write validation
    def validate(self, index: int, sub: int, value: int) -> None:
        """Raise SdoAbortedError when writing ``value`` to ``index:sub`` breaks a CiA 301 PDO rule."""
        rx = index < co.TPDO_COMM
        n = index - (index & ~(co.PDO_BLOCK - 1))
        comm_index = (co.RPDO_COMM if rx else co.TPDO_COMM) + n
        if value == self.store.get(index, sub):
            return
        cob = self.store.get(comm_index, 1, co.COB_INVALID)
        valid = not cob & co.COB_INVALID
        if index == comm_index:
            self._validate_comm(valid, cob & co.COB_ID_MASK, sub, value, rx)
        else:
            self._validate_map(rx, valid, comm_index + 0x200, sub, value)

    @staticmethod
    def _validate_comm(valid: bool, can_id_now: int, sub: int, value: int, rx: bool) -> None:
        if sub == 1:
            if value & co.COB_FRAME_29BIT or value & co.COB_EXT_BITS:
                _abort(co.ABORT_INVALID_VALUE)         # 29-bit CAN-IDs are not supported
            new_valid = not value & co.COB_INVALID
            can_id = value & co.COB_ID_MASK
            if new_valid and co.restricted_can_id(can_id):
                _abort(co.ABORT_INVALID_VALUE)
            if new_valid and valid and can_id != can_id_now:
                _abort(co.ABORT_INVALID_VALUE)         # a valid PDO keeps its CAN-ID: disable it first
        elif sub == 2:
            if value in co.TRANS_RESERVED or value in (co.TRANS_RTR_SYNC, co.TRANS_RTR_EVENT):
                _abort(co.ABORT_INVALID_VALUE)
        elif sub == 3 and valid:
            _abort(co.ABORT_INVALID_VALUE)
        elif sub == 6 and (valid or value > co.TRANS_SYNC_MAX):
            _abort(co.ABORT_INVALID_VALUE)

    def _validate_map(self, rx: bool, valid: bool, map_index: int, sub: int, value: int) -> None:
        if valid:
            _abort(co.ABORT_INVALID_VALUE)
        if sub == 0:
            capacity = len(self.store.subs(map_index))
            if value > capacity or value > co.MAX_MAPPED_OBJECTS:
                _abort(co.ABORT_PDO_LENGTH)
            bits = 0
            for s in range(1, value + 1):
                entry = self.store.get(map_index, s, 0)
                if not entry:
                    _abort(co.ABORT_NOT_MAPPABLE)
                bits += self._check_entry(rx, entry)
            if bits > co.MAX_PDO_BITS:
                _abort(co.ABORT_PDO_LENGTH)
        else:
            if self.store.get(map_index, 0, 0):
                _abort(co.ABORT_INVALID_VALUE)
            if value:
                self._check_entry(rx, value)

    def _check_entry(self, rx: bool, entry: int) -> int:
        """Bits of a mapping entry; aborts when the object cannot be mapped this way."""
        index, sub, bits = co.split_map_entry(entry)
        if index in DUMMY_TYPES and sub == 0:
            if not rx or index not in self.store.od:
                _abort(co.ABORT_NOT_MAPPABLE if index in self.store.od else co.ABORT_NO_OBJECT)
            var = self.store.od[index]
            if bits != len(var):
                _abort(co.ABORT_NOT_MAPPABLE)
            return bits
        if index not in self.store.od or index < co.DEVICE_TYPE:
            _abort(co.ABORT_NO_OBJECT)
        if not self.store.has(index, sub):
            _abort(co.ABORT_NO_SUBINDEX)
        var = self.store.variable(index, sub)
        usable = var.writable if rx else var.readable
        if not var.pdo_mappable or not usable or var.data_type not in _FORMATS or bits != len(var):
            _abort(co.ABORT_NOT_MAPPABLE)
        return bits

    # ------------------------------------------------------------------ channels
    def build(self) -> tuple[list[PdoChannel], list[PdoChannel]]:
        """(RPDOs, TPDOs) as configured now; invalid PDOs are included with ``valid = False``."""
        return ([self.channel(True, n) for n in range(self.rpdo_count)],
                [self.channel(False, n) for n in range(self.tpdo_count)])

    def channel(self, rx: bool, n: int) -> PdoChannel:
        """PDO ``n`` (0-based) as configured now; PdoConfigError when it cannot be served."""
        st = self.store
        comm = (co.RPDO_COMM if rx else co.TPDO_COMM) + n
        cob = st.get(comm, 1, co.COB_INVALID)
        ch = PdoChannel(rx=rx, number=n + 1, cob_id=cob & co.COB_ID_MASK, valid=not cob & co.COB_INVALID,
                        trans_type=st.get(comm, 2, co.TRANS_EVENT_PROFILE),
                        inhibit=st.get(comm, 3, 0) * 1e-4, event_timer=st.get(comm, 5, 0) * 1e-3)
        count = st.get(comm + 0x200, 0, 0)
        fmt = "<"
        for s in range(1, count + 1):
            entry = st.get(comm + 0x200, s, 0)
            index, sub, bits = co.split_map_entry(entry)
            try:
                self._check_entry(rx, entry)
            except SdoAbortedError as e:
                raise PdoConfigError(f"{ch.label()}: mapping entry {s} = 0x{entry:08X} refused "
                                     f"({co.ABORT_NAMES.get(e.code, hex(e.code))})") from None
            ch.entries.append((index, sub, bits))
            if index in DUMMY_TYPES:
                fmt += f"{bits // 8}x"
            else:
                fmt += _FORMATS[st.variable(index, sub).data_type]
                ch.keys.append((index, sub))
        ch.codec = struct.Struct(fmt)
        if ch.codec.size * 8 > co.MAX_PDO_BITS:
            raise PdoConfigError(f"{ch.label()}: {ch.codec.size} bytes mapped, more than 8")
        if ch.valid and co.restricted_can_id(ch.cob_id):
            raise PdoConfigError(f"{ch.label()}: restricted CAN-ID")
        return ch
