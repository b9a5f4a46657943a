"""CiA 402 drive profile constants: objects, states, statusword decoding, controlword commands, the device state
table with its option codes (quick stop 0x605A, fault reaction 0x605E, abort connection 0x6007), EMCY error codes.

Shared by the master (which sequences the controlword in its cycle) and the mock drives' firmware (which walks
the device state table, :mod:`hexaglide_drivers.firmware.state_machine`). Values from CiA 402 / IEC 61800-7-201;
the object list is in docs/drivers.md.
"""
from __future__ import annotations

# ---------------------------------------------------------------- object indices
ABORT_CONNECTION_OPTION = 0x6007
ERROR_CODE = 0x603F
CONTROLWORD = 0x6040
STATUSWORD = 0x6041
QUICK_STOP_OPTION = 0x605A
FAULT_REACTION_OPTION = 0x605E
MODES_OF_OPERATION = 0x6060
MODES_DISPLAY = 0x6061
POSITION_ACTUAL = 0x6064
FOLLOWING_ERROR_WINDOW = 0x6065
FOLLOWING_ERROR_TIMEOUT = 0x6066
VELOCITY_ACTUAL = 0x606C
RATED_TORQUE = 0x6076
TORQUE_ACTUAL = 0x6077
TARGET_POSITION = 0x607A
HOME_OFFSET = 0x607C
SOFTWARE_LIMITS = 0x607D
MAX_PROFILE_VELOCITY = 0x607F
PROFILE_DECELERATION = 0x6084
QUICK_STOP_DECELERATION = 0x6085
ENCODER_RESOLUTION = 0x608F       # sub 1 increments, sub 2 motor revolutions
GEAR_RATIO = 0x6091               # sub 1 motor revolutions, sub 2 driving-shaft revolutions
FEED_CONSTANT = 0x6092            # sub 1 feed [user units], sub 2 driving-shaft revolutions
POSITION_FACTOR = 0x6093          # factor group (DS402 v2, e.g. Festo): increments = user units x num / div
VELOCITY_ENCODER_FACTOR = 0x6094
ACCELERATION_FACTOR = 0x6097
HOMING_METHOD = 0x6098
HOMING_SPEEDS = 0x6099
HOMING_ACCELERATION = 0x609A
VELOCITY_OFFSET = 0x60B1
TORQUE_OFFSET = 0x60B2
IP_DATA = 0x60C1
IP_PERIOD = 0x60C2
FOLLOWING_ERROR_ACTUAL = 0x60F4
SUPPORTED_DRIVE_MODES = 0x6502

# ---------------------------------------------------------------- modes of operation
MODE_HOMING = 6
MODE_IP = 7
MODE_CSP = 8
MODE_NAMES = {0: "none", 1: "PP", 3: "PV", 4: "PT", 6: "HM", 7: "IP", 8: "CSP", 9: "CSV", 10: "CST"}

# ---------------------------------------------------------------- states (statusword mask / value)
NOT_READY = "NOT READY TO SWITCH ON"
SWITCH_ON_DISABLED = "SWITCH ON DISABLED"
READY = "READY TO SWITCH ON"
SWITCHED_ON = "SWITCHED ON"
OPERATION_ENABLED = "OPERATION ENABLED"
QUICK_STOP_ACTIVE = "QUICK STOP ACTIVE"
FAULT_REACTION = "FAULT REACTION ACTIVE"
FAULT = "FAULT"
UNKNOWN = "UNKNOWN"
#: every state name in a fixed order: its index is the state's code in shared-memory records
STATES = (UNKNOWN, NOT_READY, SWITCH_ON_DISABLED, READY, SWITCHED_ON, OPERATION_ENABLED, QUICK_STOP_ACTIVE,
          FAULT_REACTION, FAULT)
STATE_CODE = {name: i for i, name in enumerate(STATES)}

_STATE_TABLE = (
    (0x4F, 0x00, NOT_READY),
    (0x4F, 0x40, SWITCH_ON_DISABLED),
    (0x6F, 0x21, READY),
    (0x6F, 0x23, SWITCHED_ON),
    (0x6F, 0x27, OPERATION_ENABLED),
    (0x6F, 0x07, QUICK_STOP_ACTIVE),
    (0x4F, 0x0F, FAULT_REACTION),
    (0x4F, 0x08, FAULT),
)

# statusword value bits a slave reports for each state (bit 4 voltage enabled and bit 9 remote added by the slave)
STATE_BITS = {
    NOT_READY: 0x0000,
    SWITCH_ON_DISABLED: 0x0040,
    READY: 0x0021,
    SWITCHED_ON: 0x0023,
    OPERATION_ENABLED: 0x0027,
    QUICK_STOP_ACTIVE: 0x0007,
    FAULT_REACTION: 0x000F,
    FAULT: 0x0008,
}

SW_VOLTAGE_ENABLED = 1 << 4
SW_WARNING = 1 << 7
SW_REMOTE = 1 << 9
SW_TARGET_REACHED = 1 << 10
SW_INTERNAL_LIMIT = 1 << 11
SW_OP_SPECIFIC_12 = 1 << 12   # CSP: target value ignored = 0 / drive follows; IP: ip mode active; HM: homing attained
SW_OP_SPECIFIC_13 = 1 << 13   # CSP/HM: following error / homing error

# ---------------------------------------------------------------- controlword commands
CW_DISABLE_VOLTAGE = 0x0000
CW_SHUTDOWN = 0x0006
CW_SWITCH_ON = 0x0007
CW_ENABLE_OPERATION = 0x000F
CW_QUICK_STOP = 0x0002
CW_FAULT_RESET = 0x0080
CW_BIT4 = 0x0010               # IP: enable ip mode; HM: homing operation start


# ---------------------------------------------------------------- device state table (slave side)
#: (state, command) -> (transition number, next state); the commands are those of :func:`command_of`.
#: READY + enable_operation runs 3 then 4; QUICK STOP ACTIVE + enable_operation (16) only with 0x605A = 5..8;
#: the fault reset edge (15), the fault (13, 14) and the end of a quick stop with 0x605A = 0..4 (12) are not
#: commands and are handled by the state machine itself.
DEVICE_TRANSITIONS = {
    (SWITCH_ON_DISABLED, "shutdown"): (2, READY),
    (READY, "switch_on"): (3, SWITCHED_ON),
    (READY, "enable_operation"): (3, SWITCHED_ON),
    (READY, "disable_voltage"): (7, SWITCH_ON_DISABLED),
    (READY, "quick_stop"): (7, SWITCH_ON_DISABLED),
    (SWITCHED_ON, "enable_operation"): (4, OPERATION_ENABLED),
    (SWITCHED_ON, "shutdown"): (6, READY),
    (SWITCHED_ON, "disable_voltage"): (10, SWITCH_ON_DISABLED),
    (SWITCHED_ON, "quick_stop"): (10, SWITCH_ON_DISABLED),
    (OPERATION_ENABLED, "switch_on"): (5, SWITCHED_ON),          # disable operation
    (OPERATION_ENABLED, "shutdown"): (8, READY),
    (OPERATION_ENABLED, "disable_voltage"): (9, SWITCH_ON_DISABLED),
    (OPERATION_ENABLED, "quick_stop"): (11, QUICK_STOP_ACTIVE),
    (QUICK_STOP_ACTIVE, "disable_voltage"): (12, SWITCH_ON_DISABLED),
    (QUICK_STOP_ACTIVE, "enable_operation"): (16, OPERATION_ENABLED),
}
#: states in which the power stage is on (the holding brake is released)
POWERED_STATES = (OPERATION_ENABLED, QUICK_STOP_ACTIVE, FAULT_REACTION)

# how a drive stops (quick stop, fault reaction): the kinds of CiA 402's option codes
STOP_DISABLE = "disable drive function"     # power stage off at once, the brake holds
STOP_SLOW_DOWN = "slow down ramp"           # profile deceleration 0x6084
STOP_QUICK = "quick stop ramp"              # quick stop deceleration 0x6085
STOP_CURRENT_LIMIT = "current limit"        # stop as hard as the current limit allows
STOP_VOLTAGE_LIMIT = "voltage limit"        # the mock treats it as the current limit

#: 0x605A quick stop option code -> (how to stop, state after the stop)
QUICK_STOP_OPTIONS = {
    0: (STOP_DISABLE, SWITCH_ON_DISABLED), 1: (STOP_SLOW_DOWN, SWITCH_ON_DISABLED),
    2: (STOP_QUICK, SWITCH_ON_DISABLED), 3: (STOP_CURRENT_LIMIT, SWITCH_ON_DISABLED),
    4: (STOP_VOLTAGE_LIMIT, SWITCH_ON_DISABLED), 5: (STOP_SLOW_DOWN, QUICK_STOP_ACTIVE),
    6: (STOP_QUICK, QUICK_STOP_ACTIVE), 7: (STOP_CURRENT_LIMIT, QUICK_STOP_ACTIVE),
    8: (STOP_VOLTAGE_LIMIT, QUICK_STOP_ACTIVE),
}
#: 0x605E fault reaction option code -> how to stop before FAULT
FAULT_REACTION_OPTIONS = {0: STOP_DISABLE, 1: STOP_SLOW_DOWN, 2: STOP_QUICK, 3: STOP_CURRENT_LIMIT,
                          4: STOP_VOLTAGE_LIMIT}
#: 0x6007 abort connection option code (heartbeat / life guarding / SYNC lost) -> reaction
ABORT_NONE, ABORT_FAULT, ABORT_DISABLE_VOLTAGE, ABORT_QUICK_STOP = "no action", "fault", "disable voltage", "quick stop"
ABORT_CONNECTION_OPTIONS = {0: ABORT_NONE, 1: ABORT_FAULT, 2: ABORT_DISABLE_VOLTAGE, 3: ABORT_QUICK_STOP}


def decode_state(statusword: int) -> str:
    """CiA 402 device state name from a statusword."""
    for mask, value, name in _STATE_TABLE:
        if statusword & mask == value:
            return name
    return UNKNOWN


def command_of(cw: int) -> str:
    """Device-control command carried by a controlword (the bit-7 fault-reset edge is handled by the slave)."""
    if cw & 0x02 == 0:
        return "disable_voltage"
    if cw & 0x04 == 0:
        return "quick_stop"
    if cw & 0x07 == 0x06:
        return "shutdown"
    if cw & 0x0F == 0x07:
        return "switch_on"          # also "disable operation"
    if cw & 0x0F == 0x0F:
        return "enable_operation"
    return "none"


def next_controlword(state: str, target: str, prev_cw: int, reset_fault: bool, quick_stop_option: int) -> int:
    """Controlword that moves a drive one step from ``state`` towards ``target``.

    target: "enabled" (OPERATION ENABLED), "switched_on", "ready", "disabled" (SWITCH ON DISABLED) or "halt"
    (quick stop). Fault reset is a rising edge of bit 7: when ``reset_fault`` and the previous word had bit 7 set,
    bit 7 is cleared first so that the next word makes an edge.
    """
    if target == "halt":
        if state in (OPERATION_ENABLED, QUICK_STOP_ACTIVE):
            return CW_QUICK_STOP
        if state in (READY, SWITCHED_ON):
            return CW_QUICK_STOP      # -> SWITCH ON DISABLED (transitions 7 / 10)
        return CW_DISABLE_VOLTAGE
    if state in (FAULT, FAULT_REACTION):
        if state == FAULT and reset_fault:
            return CW_DISABLE_VOLTAGE if prev_cw & CW_FAULT_RESET else CW_FAULT_RESET
        return CW_DISABLE_VOLTAGE
    if state == NOT_READY or state == UNKNOWN:
        return CW_DISABLE_VOLTAGE
    if target == "disabled":
        return CW_DISABLE_VOLTAGE
    if state == SWITCH_ON_DISABLED:
        return CW_SHUTDOWN
    if state == READY:
        return CW_SHUTDOWN if target == "ready" else CW_SWITCH_ON
    if state == SWITCHED_ON:
        if target == "enabled":
            return CW_ENABLE_OPERATION
        return CW_SHUTDOWN if target == "ready" else CW_SWITCH_ON
    if state == OPERATION_ENABLED:
        if target == "enabled":
            return CW_ENABLE_OPERATION
        return CW_SWITCH_ON if target == "switched_on" else CW_SHUTDOWN
    if state == QUICK_STOP_ACTIVE:
        if target == "enabled" and 5 <= quick_stop_option <= 8:
            return CW_ENABLE_OPERATION   # transition 16
        return CW_DISABLE_VOLTAGE        # transition 12 -> SWITCH ON DISABLED
    return CW_DISABLE_VOLTAGE


# ---------------------------------------------------------------- EMCY error codes (CiA 301 / CiA 402)
EMCY_OVER_CURRENT = 0x2310
EMCY_DEVICE_HARDWARE = 0x5000
EMCY_FOLLOWING_ERROR = 0x8611
EMCY_SYNC_LOST = 0x8700
EMCY_CODES = {
    0x0000: "error reset or no error",
    0x1000: "generic error",
    0x2310: "continuous over current",
    0x2320: "short circuit / earth leakage",
    0x3210: "DC link over voltage",
    0x3220: "DC link under voltage",
    0x4210: "excess temperature device",
    0x5000: "device hardware",
    0x6100: "internal software",
    0x7305: "incremental sensor 1 fault",
    0x7320: "position sensor fault",
    0x8110: "CAN overrun (objects lost)",
    0x8130: "life guard error or heartbeat error",
    0x8140: "recovered from bus off",
    0x8250: "RPDO timeout",
    0x8200: "protocol error (PDO configuration)",
    0x8210: "PDO not processed due to length error",
    0x8220: "PDO length exceeded",
    0x8611: "following error",
    0x8612: "reference limit",
    0x8700: "sync controller error (SYNC lost)",
    0xFF00: "manufacturer specific",
}


def describe_emcy(code: int) -> str:
    """Text for an EMCY error code (exact match, else its CiA 301 class)."""
    if code in EMCY_CODES:
        return EMCY_CODES[code]
    classes = {0x1: "generic", 0x2: "current", 0x3: "voltage", 0x4: "temperature", 0x5: "device hardware",
               0x6: "device software", 0x7: "additional modules", 0x8: "monitoring / communication",
               0x9: "external error", 0xF: "additional functions"}
    return f"{classes.get(code >> 12, 'unknown')} error 0x{code:04X}"
