"""CiA 301 (CANopen application layer) constants: object indices, NMT, SDO abort codes, EMCY and PDO rules.

Shared by the master (:mod:`hexaglide_drivers.sdo_setup`, :mod:`hexaglide_drivers.master`) and the mock drives'
firmware (:mod:`hexaglide_drivers.firmware`). Names follow the standard; every number is defined once here.
"""
from __future__ import annotations

# ---------------------------------------------------------------- communication profile objects
COMMUNICATION_AREA = range(0x1000, 0x2000)     # reset communication restores these indices
DEVICE_TYPE = 0x1000
ERROR_REGISTER = 0x1001
SYNC_COB_ID = 0x1005               # bit 30 gen (SYNC producer), bit 29 frame (29-bit id)
COMM_CYCLE_PERIOD = 0x1006         # [us] SYNC interval; 0 = not used (the SYNC consumer's watchdog)
DEVICE_NAME = 0x1008
GUARD_TIME = 0x100C                # [ms] node guarding
LIFE_TIME_FACTOR = 0x100D          # life time = guard time x factor
EMCY_COB_ID = 0x1014
CONSUMER_HEARTBEAT = 0x1016        # sub n: node id << 16 | time [ms]
PRODUCER_HEARTBEAT = 0x1017        # [ms]
IDENTITY = 0x1018                  # sub 1 vendor, 2 product, 3 revision, 4 serial
RPDO_COMM, RPDO_MAP = 0x1400, 0x1600
TPDO_COMM, TPDO_MAP = 0x1800, 0x1A00
PDO_BLOCK = 0x200                  # each of the four PDO parameter blocks spans 0x200 indices (512 PDOs)

IDENTITY_FIELDS = {1: "vendor", 2: "product", 3: "revision", 4: "serial"}

# ---------------------------------------------------------------- NMT
NMT_BOOTUP, NMT_STOPPED, NMT_OPERATIONAL, NMT_PRE_OPERATIONAL = 0x00, 0x04, 0x05, 0x7F
NMT_STATE_NAMES = {NMT_BOOTUP: "BOOT-UP", NMT_STOPPED: "STOPPED", NMT_OPERATIONAL: "OPERATIONAL",
                   NMT_PRE_OPERATIONAL: "PRE-OPERATIONAL"}
NMT_START, NMT_STOP, NMT_ENTER_PRE_OPERATIONAL, NMT_RESET_NODE, NMT_RESET_COMMUNICATION = 0x01, 0x02, 0x80, 0x81, 0x82
NMT_COB, SYNC_COB_DEFAULT = 0x000, 0x080
EMCY_BASE, TPDO_BASE, RPDO_BASE = 0x080, 0x180, 0x200
SDO_TX_BASE, SDO_RX_BASE, ERROR_CONTROL_BASE = 0x580, 0x600, 0x700
GUARD_TOGGLE = 0x80                # bit 7 of a node guarding response

# ---------------------------------------------------------------- SDO abort codes
ABORT_TOGGLE = 0x05030000
ABORT_TIMEOUT = 0x05040000
ABORT_COMMAND = 0x05040001          # client/server command specifier not valid or unknown
ABORT_UNSUPPORTED_ACCESS = 0x06010000
ABORT_WRITE_ONLY = 0x06010001
ABORT_READ_ONLY = 0x06010002
ABORT_NO_OBJECT = 0x06020000
ABORT_NOT_MAPPABLE = 0x06040041
ABORT_PDO_LENGTH = 0x06040042       # number and length of the mapped objects exceed the PDO
ABORT_PARAMETER_INCOMPATIBLE = 0x06040043
ABORT_LENGTH = 0x06070010
ABORT_NO_SUBINDEX = 0x06090011
ABORT_INVALID_VALUE = 0x06090030
ABORT_VALUE_TOO_HIGH = 0x06090031
ABORT_VALUE_TOO_LOW = 0x06090032
ABORT_GENERAL = 0x08000000
ABORT_DEVICE_STATE = 0x08000022     # data cannot be transferred because of the present device state
ABORT_NAMES = {
    ABORT_TOGGLE: "toggle bit not alternated", ABORT_TIMEOUT: "SDO protocol timed out",
    ABORT_COMMAND: "command specifier not valid", ABORT_UNSUPPORTED_ACCESS: "unsupported access",
    ABORT_WRITE_ONLY: "write-only object", ABORT_READ_ONLY: "read-only object",
    ABORT_NO_OBJECT: "object does not exist", ABORT_NOT_MAPPABLE: "object cannot be mapped to the PDO",
    ABORT_PDO_LENGTH: "mapping exceeds the PDO length", ABORT_PARAMETER_INCOMPATIBLE: "parameter incompatibility",
    ABORT_LENGTH: "data length does not match", ABORT_NO_SUBINDEX: "sub-index does not exist",
    ABORT_INVALID_VALUE: "invalid value", ABORT_VALUE_TOO_HIGH: "value too high", ABORT_VALUE_TOO_LOW: "value too low",
    ABORT_GENERAL: "general error", ABORT_DEVICE_STATE: "not possible in the present device state",
}
#: aborts meaning "this device does not have the object" (an optional object probed by the master)
ABORT_ABSENT = (ABORT_NO_OBJECT, ABORT_NO_SUBINDEX)

# ---------------------------------------------------------------- PDO communication / mapping parameters
COB_INVALID = 1 << 31              # bit 31: PDO does not exist / is not valid
COB_NO_RTR = 1 << 30               # TPDO: no RTR allowed (RPDO: reserved); 0x1005: SYNC producer (gen)
COB_FRAME_29BIT = 1 << 29
COB_ID_MASK = 0x7FF
COB_EXT_BITS = 0x1FFFF800           # bits 11..28: only with a 29-bit frame
TRANS_SYNC_ACYCLIC = 0             # synchronous, sent at a SYNC after an event
TRANS_SYNC_MAX = 240               # 1..240: every n-th SYNC
TRANS_RESERVED = range(241, 252)
TRANS_RTR_SYNC, TRANS_RTR_EVENT = 252, 253
TRANS_EVENT_MANUFACTURER, TRANS_EVENT_PROFILE = 254, 255
MAX_PDO_BITS = 64
MAX_MAPPED_OBJECTS = 64


def restricted_can_id(can_id: int) -> bool:
    """CAN-IDs a PDO may never use (CiA 301 restricted CAN-IDs: NMT, reserved, default SDO, error control)."""
    return (can_id == 0x000 or 0x001 <= can_id <= 0x07F or 0x101 <= can_id <= 0x180 or 0x581 <= can_id <= 0x5FF
            or 0x601 <= can_id <= 0x67F or 0x6E0 <= can_id <= 0x6FF or 0x701 <= can_id <= 0x77F
            or 0x780 <= can_id <= 0x7FF)


def pdo_map_entry(index: int, sub: int, bits: int) -> int:
    """A mapping parameter value: index << 16 | sub-index << 8 | length in bits."""
    return (index << 16) | (sub << 8) | bits


def split_map_entry(value: int) -> tuple[int, int, int]:
    """(index, sub-index, bits) of a mapping parameter value."""
    return (value >> 16) & 0xFFFF, (value >> 8) & 0xFF, value & 0xFF


# ---------------------------------------------------------------- EMCY codes and the error register 0x1001
EMCY_ERROR_RESET = 0x0000
EMCY_GENERIC = 0x1000
EMCY_INTERNAL_SOFTWARE = 0x6100
EMCY_CAN_OVERRUN = 0x8110
EMCY_LIFE_GUARD_HEARTBEAT = 0x8130      # life guard error or heartbeat error
EMCY_PROTOCOL = 0x8200                  # protocol error (e.g. a PDO mapping the device cannot serve)
EMCY_PDO_LENGTH = 0x8210                # PDO not processed due to length error
EMCY_PDO_LENGTH_EXCEEDED = 0x8220       # PDO length exceeded
EMCY_RPDO_TIMEOUT = 0x8250

ERR_GENERIC, ERR_CURRENT, ERR_VOLTAGE, ERR_TEMPERATURE = 0x01, 0x02, 0x04, 0x08
ERR_COMMUNICATION, ERR_DEVICE_PROFILE, ERR_MANUFACTURER = 0x10, 0x20, 0x80


def error_register_bits(code: int) -> int:
    """The 0x1001 bits an active EMCY error code sets (always with the generic bit 0)."""
    if code == EMCY_ERROR_RESET:
        return 0
    group = code >> 12
    bits = ERR_GENERIC
    if group == 0x2:
        bits |= ERR_CURRENT
    elif group == 0x3:
        bits |= ERR_VOLTAGE
    elif group == 0x4:
        bits |= ERR_TEMPERATURE
    elif group == 0x8:
        # 0x81xx communication, 0x82xx protocol, 0x87xx sync controller: communication error bit;
        # 0x86xx position control (CiA 402): device-profile-specific bit
        bits |= ERR_DEVICE_PROFILE if code >> 8 == 0x86 else ERR_COMMUNICATION
    elif group == 0xF:
        bits |= ERR_MANUFACTURER
    return bits
