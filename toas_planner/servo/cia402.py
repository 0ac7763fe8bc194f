"""CiA 402 (IEC 61800-7-201) drive state machine of one simulated servo drive.

The power drive system state machine, its controlword commands and its
statusword bits, as the CANopen / EtherCAT (CoE) drive profile defines them:

====================== ============= ========================================
state                  statusword    (mask, value), ``x`` bits ignored
====================== ============= ========================================
Not Ready To Switch On xxxx xxxx x0xx 0000   (0x4F, 0x00)
Switch On Disabled     xxxx xxxx x1xx 0000   (0x4F, 0x40)
Ready To Switch On     xxxx xxxx x01x 0001   (0x6F, 0x21)
Switched On            xxxx xxxx x01x 0011   (0x6F, 0x23)
Operation Enabled      xxxx xxxx x01x 0111   (0x6F, 0x27)
Quick Stop Active      xxxx xxxx x00x 0111   (0x6F, 0x07)
Fault Reaction Active  xxxx xxxx x0xx 1111   (0x4F, 0x0F)
Fault                  xxxx xxxx x0xx 1000   (0x4F, 0x08)
====================== ============= ========================================

Controlword commands (bit 7 fault reset, 3 enable operation, 2 quick stop
(active low), 1 enable voltage, 0 switch on): shutdown ``0x06``, switch on
``0x07``, enable operation ``0x0F``, disable voltage ``0x00``, quick stop
``0x02``, disable operation ``0x07``, fault reset = rising edge of bit 7.

The machine is level-triggered like a real drive: the controlword is
evaluated once per servo cycle, so ``0x0F`` sent in Ready To Switch On takes
two cycles (transition 3, then 4). Only the fault reset is edge-triggered.
"""

import enum

#: Mode of operation (object 0x6060) for cyclic synchronous position.
MODE_CYCLIC_SYNCHRONOUS_POSITION = 8

# Statusword bits (object 0x6041).
SW_READY_TO_SWITCH_ON = 1 << 0
SW_SWITCHED_ON = 1 << 1
SW_OPERATION_ENABLED = 1 << 2
SW_FAULT = 1 << 3
SW_VOLTAGE_ENABLED = 1 << 4
SW_QUICK_STOP = 1 << 5
SW_SWITCH_ON_DISABLED = 1 << 6
SW_WARNING = 1 << 7
SW_REMOTE = 1 << 9
SW_INTERNAL_LIMIT_ACTIVE = 1 << 11
#: CSP mode: 1 = the target position is used as input to the position loop.
SW_CSP_TARGET_POSITION_USED = 1 << 12
#: CSP mode: 1 = following error.
SW_CSP_FOLLOWING_ERROR = 1 << 13

# Controlword bits (object 0x6040).
CW_SWITCH_ON = 1 << 0
CW_ENABLE_VOLTAGE = 1 << 1
CW_QUICK_STOP = 1 << 2  # active low: 0 requests a quick stop
CW_ENABLE_OPERATION = 1 << 3
CW_FAULT_RESET = 1 << 7

# Controlword values of the device control commands.
CW_CMD_SHUTDOWN = 0x06
CW_CMD_SWITCH_ON = 0x07
CW_CMD_ENABLE_OPERATION = 0x0F
CW_CMD_DISABLE_VOLTAGE = 0x00
CW_CMD_QUICK_STOP = 0x02
CW_CMD_DISABLE_OPERATION = 0x07
CW_CMD_FAULT_RESET = 0x80

#: Quick stop option codes (object 0x605A) this model supports: 2 = slow down
#: on the quick stop ramp and go to Switch On Disabled; 6 = slow down on the
#: quick stop ramp and stay in Quick Stop Active.
QUICK_STOP_OPTION_CODES = (2, 6)


class Cia402State(enum.Enum):
    """The eight states of the CiA 402 power drive system state machine."""

    NOT_READY_TO_SWITCH_ON = "Not Ready To Switch On"
    SWITCH_ON_DISABLED = "Switch On Disabled"
    READY_TO_SWITCH_ON = "Ready To Switch On"
    SWITCHED_ON = "Switched On"
    OPERATION_ENABLED = "Operation Enabled"
    QUICK_STOP_ACTIVE = "Quick Stop Active"
    FAULT_REACTION_ACTIVE = "Fault Reaction Active"
    FAULT = "Fault"


class Cia402Command(enum.Enum):
    """Device control commands a controlword decodes to."""

    SHUTDOWN = "shutdown"
    SWITCH_ON = "switch on"
    ENABLE_OPERATION = "enable operation"
    DISABLE_VOLTAGE = "disable voltage"
    QUICK_STOP = "quick stop"
    DISABLE_OPERATION = "disable operation"


#: (mask, value) of the statusword for each state.
STATE_MASKS = {
    Cia402State.NOT_READY_TO_SWITCH_ON: (0x4F, 0x00),
    Cia402State.SWITCH_ON_DISABLED: (0x4F, 0x40),
    Cia402State.READY_TO_SWITCH_ON: (0x6F, 0x21),
    Cia402State.SWITCHED_ON: (0x6F, 0x23),
    Cia402State.OPERATION_ENABLED: (0x6F, 0x27),
    Cia402State.QUICK_STOP_ACTIVE: (0x6F, 0x07),
    Cia402State.FAULT_REACTION_ACTIVE: (0x4F, 0x0F),
    Cia402State.FAULT: (0x4F, 0x08),
}

#: States in which the power stage is on and the motor is controlled.
POWERED_STATES = frozenset({Cia402State.OPERATION_ENABLED, Cia402State.QUICK_STOP_ACTIVE,
                            Cia402State.FAULT_REACTION_ACTIVE})


def decode_state(statusword: int) -> Cia402State | None:
    """Return the state a statusword reports.

    Parameters
    ----------
    statusword : int
        Statusword, 16 bits.

    Returns
    -------
    Cia402State or None
        None when the low byte matches no state (not a valid statusword).
    """
    for state, (mask, value) in STATE_MASKS.items():
        if statusword & mask == value:
            return state
    return None


def statusword_bits(state: Cia402State) -> int:
    """Return the state bits (0-3, 5, 6) of the statusword for a state.

    Parameters
    ----------
    state : Cia402State

    Returns
    -------
    int
        The ``value`` of :data:`STATE_MASKS` for the state; the ``x`` bits
        are zero.
    """
    return STATE_MASKS[state][1]


def decode_command(controlword: int) -> Cia402Command | None:
    """Return the device control command of a controlword (bits 0-3).

    Bit 7 (fault reset) is edge-triggered and handled by the machine itself;
    a controlword with bit 7 set decodes to no command here, as in the
    standard's command table where every command has bit 7 = 0.

    Parameters
    ----------
    controlword : int

    Returns
    -------
    Cia402Command or None
        ``SWITCH_ON`` stands for both *switch on* and *disable operation*
        (the same bit pattern ``0111``; which one applies depends on the
        state). None for bit patterns that are no command.
    """
    if controlword & CW_FAULT_RESET:
        return None
    low = controlword & 0x0F
    if not low & CW_ENABLE_VOLTAGE:
        return Cia402Command.DISABLE_VOLTAGE
    if not low & CW_QUICK_STOP:
        return Cia402Command.QUICK_STOP
    if not low & CW_SWITCH_ON:
        return Cia402Command.SHUTDOWN
    if low & CW_ENABLE_OPERATION:
        return Cia402Command.ENABLE_OPERATION
    return Cia402Command.SWITCH_ON


class Cia402Drive:
    """The state machine of one drive, evaluated once per servo cycle.

    Parameters
    ----------
    quick_stop_option_code : int
        Object 0x605A, one of :data:`QUICK_STOP_OPTION_CODES`.

    Notes
    -----
    The drive starts in Not Ready To Switch On; the first :meth:`update`
    runs the self-test (transitions 0 and 1) to Switch On Disabled.
    ``transition`` holds the number of the last transition taken, as the
    standard numbers them (0-16), or None.
    """

    def __init__(self, quick_stop_option_code: int = 2) -> None:
        if quick_stop_option_code not in QUICK_STOP_OPTION_CODES:
            raise ValueError(
                f"quick_stop_option_code must be one of {QUICK_STOP_OPTION_CODES}, "
                f"got {quick_stop_option_code!r}")
        self._quick_stop_option_code = int(quick_stop_option_code)
        self._state = Cia402State.NOT_READY_TO_SWITCH_ON
        self._previous_controlword = 0
        self._fault_pending = False
        self.transition: int | None = None

    @property
    def state(self) -> Cia402State:
        """Cia402State: the current state."""
        return self._state

    @property
    def quick_stop_option_code(self) -> int:
        """int: object 0x605A."""
        return self._quick_stop_option_code

    def raise_fault(self) -> None:
        """Signal a fault; the next :meth:`update` takes transition 13.

        A fault raised while already in Fault Reaction Active or Fault is
        absorbed (the drive is already handling one).
        """
        if self._state not in (Cia402State.FAULT_REACTION_ACTIVE, Cia402State.FAULT):
            self._fault_pending = True

    def update(self, controlword: int, motion_stopped: bool = True) -> Cia402State:
        """Evaluate one servo cycle with the current controlword.

        Parameters
        ----------
        controlword : int
            Object 0x6040 as received this cycle.
        motion_stopped : bool
            True when the motor is at standstill; ends Fault Reaction Active
            (transition 14) and, with option code 2, Quick Stop Active
            (transition 12).

        Returns
        -------
        Cia402State
            The state after this cycle.
        """
        controlword = int(controlword) & 0xFFFF
        reset_edge = bool(controlword & CW_FAULT_RESET
                          and not self._previous_controlword & CW_FAULT_RESET)
        self._previous_controlword = controlword
        self.transition = None
        if self._fault_pending:
            self._fault_pending = False
            self._go(Cia402State.FAULT_REACTION_ACTIVE, 13)
            return self._state
        state = self._state
        command = decode_command(controlword)
        s = Cia402State
        c = Cia402Command
        if state is s.NOT_READY_TO_SWITCH_ON:
            self._go(s.SWITCH_ON_DISABLED, 1)  # self-test passed
        elif state is s.FAULT_REACTION_ACTIVE:
            if motion_stopped:
                self._go(s.FAULT, 14)
        elif state is s.FAULT:
            if reset_edge:
                self._go(s.SWITCH_ON_DISABLED, 15)
        elif state is s.SWITCH_ON_DISABLED:
            if command is c.SHUTDOWN:
                self._go(s.READY_TO_SWITCH_ON, 2)
        elif state is s.READY_TO_SWITCH_ON:
            if command in (c.SWITCH_ON, c.ENABLE_OPERATION):
                self._go(s.SWITCHED_ON, 3)
            elif command in (c.DISABLE_VOLTAGE, c.QUICK_STOP):
                self._go(s.SWITCH_ON_DISABLED, 7)
        elif state is s.SWITCHED_ON:
            if command is c.ENABLE_OPERATION:
                self._go(s.OPERATION_ENABLED, 4)
            elif command is c.SHUTDOWN:
                self._go(s.READY_TO_SWITCH_ON, 6)
            elif command in (c.DISABLE_VOLTAGE, c.QUICK_STOP):
                self._go(s.SWITCH_ON_DISABLED, 10)
        elif state is s.OPERATION_ENABLED:
            if command is c.SWITCH_ON:  # disable operation
                self._go(s.SWITCHED_ON, 5)
            elif command is c.SHUTDOWN:
                self._go(s.READY_TO_SWITCH_ON, 8)
            elif command is c.DISABLE_VOLTAGE:
                self._go(s.SWITCH_ON_DISABLED, 9)
            elif command is c.QUICK_STOP:
                self._go(s.QUICK_STOP_ACTIVE, 11)
        elif state is s.QUICK_STOP_ACTIVE:
            if command is c.DISABLE_VOLTAGE:
                self._go(s.SWITCH_ON_DISABLED, 12)
            elif self._quick_stop_option_code == 2 and motion_stopped:
                self._go(s.SWITCH_ON_DISABLED, 12)
            elif self._quick_stop_option_code == 6 and command is c.ENABLE_OPERATION:
                self._go(s.OPERATION_ENABLED, 16)
        return self._state

    def statusword(self, following_error: bool = False, target_position_used: bool | None = None,
                   internal_limit: bool = False, warning: bool = False) -> int:
        """Return the statusword (object 0x6041) of the current state.

        Parameters
        ----------
        following_error : bool
            CSP bit 13.
        target_position_used : bool, optional
            CSP bit 12; default: True exactly in Operation Enabled.
        internal_limit : bool
            Bit 11 (a software position limit is active).
        warning : bool
            Bit 7.

        Returns
        -------
        int
            16-bit statusword. Voltage enabled (bit 4) and remote (bit 9)
            are set: the simulated DC bus is always on and the drive always
            follows the fieldbus controlword.
        """
        word = statusword_bits(self._state) | SW_VOLTAGE_ENABLED | SW_REMOTE
        if target_position_used is None:
            target_position_used = self._state is Cia402State.OPERATION_ENABLED
        if target_position_used:
            word |= SW_CSP_TARGET_POSITION_USED
        if following_error:
            word |= SW_CSP_FOLLOWING_ERROR
        if internal_limit:
            word |= SW_INTERNAL_LIMIT_ACTIVE
        if warning:
            word |= SW_WARNING
        return word

    def _go(self, state: Cia402State, transition: int) -> None:
        self._state = state
        self.transition = transition


__all__ = [
    "CW_CMD_DISABLE_OPERATION", "CW_CMD_DISABLE_VOLTAGE", "CW_CMD_ENABLE_OPERATION",
    "CW_CMD_FAULT_RESET", "CW_CMD_QUICK_STOP", "CW_CMD_SHUTDOWN", "CW_CMD_SWITCH_ON",
    "CW_ENABLE_OPERATION", "CW_ENABLE_VOLTAGE", "CW_FAULT_RESET", "CW_QUICK_STOP",
    "CW_SWITCH_ON", "MODE_CYCLIC_SYNCHRONOUS_POSITION", "POWERED_STATES",
    "QUICK_STOP_OPTION_CODES", "STATE_MASKS", "SW_CSP_FOLLOWING_ERROR",
    "SW_CSP_TARGET_POSITION_USED", "SW_FAULT", "SW_INTERNAL_LIMIT_ACTIVE",
    "SW_OPERATION_ENABLED", "SW_QUICK_STOP", "SW_READY_TO_SWITCH_ON", "SW_REMOTE",
    "SW_SWITCHED_ON", "SW_SWITCH_ON_DISABLED", "SW_VOLTAGE_ENABLED", "SW_WARNING",
    "Cia402Command", "Cia402Drive", "Cia402State", "decode_command", "decode_state",
    "statusword_bits",
]
