"""Values a mock drive accepts in the objects its firmware owns (SDO abort 0x06090030 otherwise).

Modes of operation only those 0x6502 offers (homing 6, IP 7, CSP 8, or 0); homing methods 35 / 37 (on the current
position); the option codes of CiA 402's tables (0x605A 0..8, 0x605E 0..4, 0x6007 0..3) - the EDS's limits narrow
them further (abort 0x06090031 / 0x06090032, :mod:`.objects`); a SYNC COB-ID without the producer bit (this drive
consumes SYNC), without a 29-bit frame and not a restricted CAN-ID.
"""
from __future__ import annotations

from typing import Callable

from canopen.sdo import SdoAbortedError

from .. import cia301 as co
from .. import cia402 as ds
from .objects import ObjectStore

SUPPORTED_HOMING = (35, 37)          # homing on the current position (CiA 402 methods 35 and 37)
SUPPORTED_MODES = (ds.MODE_HOMING, ds.MODE_IP, ds.MODE_CSP)


def _refuse() -> None:
    raise SdoAbortedError(co.ABORT_INVALID_VALUE)


def mode_supported(store: ObjectStore, mode: int) -> bool:
    offered = store.get(ds.SUPPORTED_DRIVE_MODES, 0, 0)
    return mode == 0 or (mode in SUPPORTED_MODES and bool(offered >> (mode - 1) & 1))


def install(store: ObjectStore) -> None:
    """Register the value rules of the firmware-owned objects on ``store``."""
    def mode(index: int, sub: int, value: int) -> None:
        if not mode_supported(store, value):
            _refuse()

    def homing(index: int, sub: int, value: int) -> None:
        if value not in SUPPORTED_HOMING:
            _refuse()

    def sync_cob(index: int, sub: int, value: int) -> None:
        if value & co.COB_NO_RTR:          # bit 30 "gen": this drive cannot produce the SYNC
            _refuse()
        if value & co.COB_FRAME_29BIT or value & co.COB_EXT_BITS or co.restricted_can_id(value & co.COB_ID_MASK):
            _refuse()

    store.validators.update({
        ds.MODES_OF_OPERATION: mode, ds.HOMING_METHOD: homing, co.SYNC_COB_ID: sync_cob,
        ds.QUICK_STOP_OPTION: _table(ds.QUICK_STOP_OPTIONS), ds.FAULT_REACTION_OPTION: _table(ds.FAULT_REACTION_OPTIONS),
        ds.ABORT_CONNECTION_OPTION: _table(ds.ABORT_CONNECTION_OPTIONS)})


def _table(options: dict) -> Callable[[int, int, int], None]:
    def check(index: int, sub: int, value: int) -> None:
        if value not in options:
            _refuse()
    return check
