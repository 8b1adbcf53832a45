"""The CiA 402 drive profile: power states, control and status words, the objects the console uses.

One source for both sides of the bus: the driver reads states from statuswords and picks the next
controlword towards *operation enabled*; the simulated drive applies controlwords to its state
(``next_state``) and reports it (``statusword_from_state``). Bit patterns are CiA 402's.
"""

from __future__ import annotations

import enum

# Object dictionary indices (CiA 301 communication, CiA 402 drive profile).
DEVICE_TYPE = 0x1000
ERROR_REGISTER = 0x1001
HEARTBEAT_CONSUMER = 0x1016
HEARTBEAT_PRODUCER = 0x1017
CONTROLWORD = 0x6040
STATUSWORD = 0x6041
QUICK_STOP_OPTION = 0x605A
MODES_OF_OPERATION = 0x6060
MODES_DISPLAY = 0x6061
POSITION_ACTUAL = 0x6064
VELOCITY_ACTUAL = 0x606C
MAX_TORQUE = 0x6072
MOTOR_RATED_TORQUE = 0x6076
TORQUE_ACTUAL = 0x6077
ERROR_BEHAVIOUR = 0x1029           # :01 communication error
ABORT_CONNECTION_OPTION = 0x6007
FAULT_REACTION_OPTION = 0x605E
FOLLOWING_ERROR_WINDOW = 0x6065
FOLLOWING_ERROR_TIMEOUT = 0x6066
TARGET_TORQUE = 0x6071
TARGET_POSITION = 0x607A
SOFTWARE_POSITION_LIMIT = 0x607D
QUICK_STOP_DECELERATION = 0x6085
TORQUE_OFFSET = 0x60B2
INTERPOLATION_PERIOD = 0x60C2
SUPPORTED_DRIVE_MODES = 0x6502

PROFILE_402 = 402                 # low 16 bits of 0x1000 for a drive
CYCLIC_SYNCHRONOUS_POSITION = 8   # 0x6060 / 0x6061 mode
CYCLIC_SYNCHRONOUS_TORQUE = 10
CSP_SUPPORTED_BIT = 1 << 7        # in 0x6502
CST_SUPPORTED_BIT = 1 << 9
QUICK_STOP_THEN_DISABLE = 2       # 0x605A: brake on the quick-stop ramp, then switch on disabled
NMT_OPERATIONAL = 5               # heartbeat state byte
ABORT_CONNECTION_FAULT = 1        # 0x6007: a lost console (heartbeat) is a fault
FAULT_REACTION_QUICK_STOP_RAMP = 2   # 0x605E: a fault brakes on the quick-stop ramp first
COMMUNICATION_ERROR_PRE_OPERATIONAL = 0   # 0x1029:01: NMT pre-operational on a bus error


class State(enum.Enum):
    NOT_READY_TO_SWITCH_ON = "not ready to switch on"
    SWITCH_ON_DISABLED = "switch on disabled"
    READY_TO_SWITCH_ON = "ready to switch on"
    SWITCHED_ON = "switched on"
    OPERATION_ENABLED = "operation enabled"
    QUICK_STOP_ACTIVE = "quick stop active"
    FAULT_REACTION_ACTIVE = "fault reaction active"
    FAULT = "fault"


# (mask, value) of the statusword for each state, in the order they must be tested.
_STATUS_PATTERNS = (
    (State.NOT_READY_TO_SWITCH_ON, 0x4F, 0x00),
    (State.SWITCH_ON_DISABLED, 0x4F, 0x40),
    (State.READY_TO_SWITCH_ON, 0x6F, 0x21),
    (State.SWITCHED_ON, 0x6F, 0x23),
    (State.OPERATION_ENABLED, 0x6F, 0x27),
    (State.QUICK_STOP_ACTIVE, 0x6F, 0x07),
    (State.FAULT_REACTION_ACTIVE, 0x4F, 0x0F),
    (State.FAULT, 0x4F, 0x08),
)
_STATE_BITS = {state: value for state, _, value in _STATUS_PATTERNS}
VOLTAGE_ENABLED = 1 << 4
REMOTE = 1 << 9
FOLLOWS_COMMAND = 1 << 12          # CSP: the drive follows the target value
_POWERED = {State.READY_TO_SWITCH_ON, State.SWITCHED_ON, State.OPERATION_ENABLED,
            State.QUICK_STOP_ACTIVE}


class Command(enum.IntEnum):
    """Controlwords the console sends (bit 7 = fault reset, on its rising edge)."""

    DISABLE_VOLTAGE = 0x0000
    QUICK_STOP = 0x0002
    SHUTDOWN = 0x0006
    SWITCH_ON = 0x0007
    ENABLE_OPERATION = 0x000F
    FAULT_RESET = 0x0080


def state_from_statusword(statusword: int) -> State:
    for state, mask, value in _STATUS_PATTERNS:
        if statusword & mask == value:
            return state
    raise ValueError(f"statusword 0x{statusword:04X} matches no CiA 402 state")


def state_or_none(statusword: int) -> State | None:
    """The state of ``statusword``; None when it matches none."""
    try:
        return state_from_statusword(statusword)
    except ValueError:
        return None


def describe_statusword(statusword: int) -> str:
    try:
        return f"0x{statusword:04X} ({state_from_statusword(statusword).value})"
    except ValueError:
        return f"0x{statusword:04X} (no CiA 402 state)"


def statusword_from_state(state: State, *, csp: bool) -> int:
    """The statusword a drive in ``state`` reports (remote on; CSP follow bit when enabled)."""
    word = _STATE_BITS[state] | REMOTE
    if state in _POWERED:
        word |= VOLTAGE_ENABLED
    if state is State.OPERATION_ENABLED and csp:
        word |= FOLLOWS_COMMAND
    return word


def next_state(state: State, controlword: int, previous: int) -> State:
    """The drive's transition on receiving ``controlword`` (``previous`` was the last one)."""
    if state is State.FAULT:
        rising_reset = controlword & 0x80 and not previous & 0x80
        return State.SWITCH_ON_DISABLED if rising_reset else state
    if state in (State.FAULT_REACTION_ACTIVE, State.NOT_READY_TO_SWITCH_ON):
        return state
    if controlword & 0x80:
        return state
    if controlword & 0x02 == 0:                                  # disable voltage
        return State.SWITCH_ON_DISABLED
    if controlword & 0x06 == 0x02:                               # quick stop
        if state is State.OPERATION_ENABLED:
            return State.QUICK_STOP_ACTIVE
        return state if state is State.QUICK_STOP_ACTIVE else State.SWITCH_ON_DISABLED
    if controlword & 0x07 == 0x06:                               # shutdown
        if state is State.QUICK_STOP_ACTIVE:
            return state
        return State.READY_TO_SWITCH_ON
    if controlword & 0x0F == 0x07:                               # switch on / disable operation
        if state in (State.READY_TO_SWITCH_ON, State.OPERATION_ENABLED):
            return State.SWITCHED_ON
        return state
    if controlword & 0x0F == 0x0F:                               # enable operation
        if state in (State.SWITCHED_ON, State.QUICK_STOP_ACTIVE):
            return State.OPERATION_ENABLED
        return state
    return state


def command_towards_enabled(state: State) -> Command | None:
    """The next controlword on the way to *operation enabled*; None when there or when the
    drive must be waited for: not ready, fault reaction, and quick stop active, whose ramp is
    let run to its end (option code 2 then drops to switch on disabled by itself; cutting the
    ramp with disable voltage would leave the joint coasting). A fault needs the explicit
    reset."""
    if state is State.FAULT:
        raise ValueError("a drive in fault needs the explicit fault reset")
    return {State.SWITCH_ON_DISABLED: Command.SHUTDOWN,
            State.READY_TO_SWITCH_ON: Command.SWITCH_ON,
            State.SWITCHED_ON: Command.ENABLE_OPERATION}.get(state)


# EMCY error codes (CiA 301 / CiA 402) a servo drive commonly sends.
_EMCY_CODES = {
    0x1000: "generic error",
    0x2310: "continuous over-current",
    0x2320: "short circuit at outputs",
    0x3210: "DC link over-voltage",
    0x3220: "DC link under-voltage",
    0x4210: "excess temperature, device",
    0x4310: "excess temperature, drive",
    0x5441: "safe torque off input",
    0x7305: "position sensor fault",
    0x8130: "heartbeat or life guard error",
    0x8611: "following error",
    0x8612: "reference limit",
}
_EMCY_CLASSES = {0x2: "current", 0x3: "voltage", 0x4: "temperature", 0x5: "device hardware",
                 0x6: "device software", 0x7: "additional modules", 0x8: "monitoring",
                 0x9: "external error", 0xF: "additional functions"}


def describe_emcy(code: int) -> str:
    """A short name for an EMCY error code: the exact code when known, else its class."""
    if code in _EMCY_CODES:
        return _EMCY_CODES[code]
    if code & 0xFF00 == 0xFF00:
        return "device specific"
    return _EMCY_CLASSES.get(code >> 12, "unknown error class")


def error_register_from_emcy(code: int) -> int:
    """The 0x1001 error register a drive sets with ``code``: generic bit plus the class bit."""
    class_bit = {0x2: 0x02, 0x3: 0x04, 0x4: 0x08, 0x8: 0x10}.get(code >> 12, 0x80)
    return 0x01 | class_bit
