"""CiA 402 state machine against the standard's tables, written out as bit strings."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from toas_planner.servo import cia402
from toas_planner.servo.cia402 import Cia402Command, Cia402Drive, Cia402State

S = Cia402State

# IEC 61800-7-201 / CiA 402 statusword patterns, bit 7 .. bit 0 ("x" = any).
STATUS_PATTERNS = {
    S.NOT_READY_TO_SWITCH_ON: "x0xx0000",
    S.SWITCH_ON_DISABLED: "x1xx0000",
    S.READY_TO_SWITCH_ON: "x01x0001",
    S.SWITCHED_ON: "x01x0011",
    S.OPERATION_ENABLED: "x01x0111",
    S.QUICK_STOP_ACTIVE: "x00x0111",
    S.FAULT_REACTION_ACTIVE: "x0xx1111",
    S.FAULT: "x0xx1000",
}

# Controlword command patterns, bit 7 .. bit 0 (bit 7 = fault reset is 0).
COMMAND_PATTERNS = {
    Cia402Command.SHUTDOWN: "0xxxx110",
    Cia402Command.SWITCH_ON: "0xxx0111",  # = disable operation
    Cia402Command.ENABLE_OPERATION: "0xxx1111",
    Cia402Command.DISABLE_VOLTAGE: "0xxxxx0x",
    Cia402Command.QUICK_STOP: "0xxxx01x",
}

# Numbered transitions of the standard: number -> (from, to, controlword).
TRANSITIONS = {
    2: (S.SWITCH_ON_DISABLED, S.READY_TO_SWITCH_ON, 0x06),
    3: (S.READY_TO_SWITCH_ON, S.SWITCHED_ON, 0x07),
    4: (S.SWITCHED_ON, S.OPERATION_ENABLED, 0x0F),
    5: (S.OPERATION_ENABLED, S.SWITCHED_ON, 0x07),
    6: (S.SWITCHED_ON, S.READY_TO_SWITCH_ON, 0x06),
    7: (S.READY_TO_SWITCH_ON, S.SWITCH_ON_DISABLED, 0x00),
    8: (S.OPERATION_ENABLED, S.READY_TO_SWITCH_ON, 0x06),
    9: (S.OPERATION_ENABLED, S.SWITCH_ON_DISABLED, 0x00),
    10: (S.SWITCHED_ON, S.SWITCH_ON_DISABLED, 0x02),
    11: (S.OPERATION_ENABLED, S.QUICK_STOP_ACTIVE, 0x02),
    12: (S.QUICK_STOP_ACTIVE, S.SWITCH_ON_DISABLED, 0x00),
}

ALLOWED_EDGES = {(a, b) for a, b, _ in TRANSITIONS.values()} | {
    (S.NOT_READY_TO_SWITCH_ON, S.SWITCH_ON_DISABLED),
    (S.FAULT_REACTION_ACTIVE, S.FAULT), (S.FAULT, S.SWITCH_ON_DISABLED),
    (S.QUICK_STOP_ACTIVE, S.OPERATION_ENABLED),  # 16, option codes 5-8
} | {(s, S.FAULT_REACTION_ACTIVE) for s in S if s not in (S.FAULT_REACTION_ACTIVE, S.FAULT)}


def matches(pattern, word):
    for k, ch in enumerate(reversed(pattern)):
        bit = (word >> k) & 1
        if ch != "x" and int(ch) != bit:
            return False
    return True


def pattern_mask_value(pattern):
    mask = value = 0
    for k, ch in enumerate(reversed(pattern)):
        if ch != "x":
            mask |= 1 << k
            value |= int(ch) << k
    return mask, value


def drive_in(state, option=2):
    """Drive the machine to ``state`` through its public interface only."""
    drive = Cia402Drive(quick_stop_option_code=option)
    drive.update(0x00)
    assert drive.state is S.SWITCH_ON_DISABLED
    path = {
        S.SWITCH_ON_DISABLED: [],
        S.READY_TO_SWITCH_ON: [0x06],
        S.SWITCHED_ON: [0x06, 0x07],
        S.OPERATION_ENABLED: [0x06, 0x07, 0x0F],
        S.QUICK_STOP_ACTIVE: [0x06, 0x07, 0x0F, 0x02],
    }
    if state in path:
        for i, word in enumerate(path[state]):
            stopped = not (state is S.QUICK_STOP_ACTIVE and i == 3)
            drive.update(word, motion_stopped=stopped)
    else:
        drive.raise_fault()
        drive.update(0x00, motion_stopped=False)
        if state is S.FAULT:
            drive.update(0x00, motion_stopped=True)
    assert drive.state is state
    return drive


def test_state_masks_are_the_standard_patterns():
    for state, pattern in STATUS_PATTERNS.items():
        assert cia402.STATE_MASKS[state] == pattern_mask_value(pattern)
        assert cia402.STATE_MASKS[state][0] in (0x4F, 0x6F)


def test_decode_state_matches_patterns_for_every_statusword():
    for word in range(1 << 16):
        expected = [s for s, p in STATUS_PATTERNS.items() if matches(p, word & 0xFF)]
        assert len(expected) <= 1, (hex(word), expected)
        assert cia402.decode_state(word) is (expected[0] if expected else None), hex(word)


def test_decode_command_matches_patterns_for_every_low_byte():
    for word in range(256):
        expected = [c for c, p in COMMAND_PATTERNS.items() if matches(p, word)]
        assert len(expected) <= 1, (hex(word), expected)
        assert cia402.decode_command(word) is (expected[0] if expected else None), hex(word)


def test_command_constants_are_the_standard_values():
    assert (cia402.CW_CMD_SHUTDOWN, cia402.CW_CMD_SWITCH_ON, cia402.CW_CMD_ENABLE_OPERATION,
            cia402.CW_CMD_DISABLE_VOLTAGE, cia402.CW_CMD_QUICK_STOP,
            cia402.CW_CMD_DISABLE_OPERATION, cia402.CW_CMD_FAULT_RESET) == (
        0x06, 0x07, 0x0F, 0x00, 0x02, 0x07, 0x80)
    assert cia402.MODE_CYCLIC_SYNCHRONOUS_POSITION == 8


@pytest.mark.parametrize("number", sorted(TRANSITIONS))
def test_numbered_transitions(number):
    start, end, word = TRANSITIONS[number]
    drive = drive_in(start)
    drive.update(word, motion_stopped=False)
    assert drive.state is end
    assert drive.transition == number


def test_transition_10_and_7_also_by_other_command():
    drive = drive_in(S.SWITCHED_ON)
    drive.update(0x00)
    assert (drive.state, drive.transition) == (S.SWITCH_ON_DISABLED, 10)
    drive = drive_in(S.READY_TO_SWITCH_ON)
    drive.update(0x02)
    assert (drive.state, drive.transition) == (S.SWITCH_ON_DISABLED, 7)


def test_power_on_self_test_and_enable_sequence_statuswords():
    drive = Cia402Drive()
    assert drive.state is S.NOT_READY_TO_SWITCH_ON
    assert drive.statusword() & 0x4F == 0x00
    words = []
    for cw in (0x00, 0x06, 0x07, 0x0F):
        drive.update(cw)
        words.append(drive.statusword())
    assert [w & 0x6F for w in words] == [0x40 | 0x00, 0x21, 0x23, 0x27]
    assert drive.statusword() & cia402.SW_CSP_TARGET_POSITION_USED
    assert not drive.statusword() & cia402.SW_CSP_FOLLOWING_ERROR
    assert drive.statusword(following_error=True) & (1 << 13)


def test_enable_operation_from_ready_takes_two_cycles():
    drive = drive_in(S.READY_TO_SWITCH_ON)
    drive.update(0x0F)
    assert (drive.state, drive.transition) == (S.SWITCHED_ON, 3)
    drive.update(0x0F)
    assert (drive.state, drive.transition) == (S.OPERATION_ENABLED, 4)


def test_fault_reaction_waits_for_standstill_and_reset_needs_rising_edge():
    drive = drive_in(S.OPERATION_ENABLED)
    drive.raise_fault()
    drive.update(0x0F, motion_stopped=False)
    assert (drive.state, drive.transition) == (S.FAULT_REACTION_ACTIVE, 13)
    assert drive.statusword() & 0x4F == 0x0F
    drive.update(0x80, motion_stopped=False)  # a reset while stopping does nothing
    assert drive.state is S.FAULT_REACTION_ACTIVE
    drive.update(0x80, motion_stopped=True)
    assert (drive.state, drive.transition) == (S.FAULT, 14)
    assert drive.statusword() & 0x4F == 0x08
    drive.update(0x80)  # bit 7 still high: no new edge
    assert drive.state is S.FAULT
    drive.update(0x00)
    drive.update(0x80)
    assert (drive.state, drive.transition) == (S.SWITCH_ON_DISABLED, 15)


def test_fault_in_fault_is_absorbed():
    drive = drive_in(S.FAULT)
    drive.raise_fault()
    drive.update(0x00)
    assert drive.state is S.FAULT


def test_quick_stop_option_codes():
    drive = drive_in(S.QUICK_STOP_ACTIVE, option=2)
    drive.update(0x02, motion_stopped=False)
    assert drive.state is S.QUICK_STOP_ACTIVE
    drive.update(0x02, motion_stopped=True)
    assert (drive.state, drive.transition) == (S.SWITCH_ON_DISABLED, 12)
    drive = drive_in(S.QUICK_STOP_ACTIVE, option=6)
    drive.update(0x02, motion_stopped=True)
    assert drive.state is S.QUICK_STOP_ACTIVE
    drive.update(0x0F)
    assert (drive.state, drive.transition) == (S.OPERATION_ENABLED, 16)


def test_invalid_option_code():
    with pytest.raises(ValueError, match="quick_stop_option_code"):
        Cia402Drive(quick_stop_option_code=4)


WORDS = st.one_of(st.sampled_from([0x00, 0x02, 0x06, 0x07, 0x0F, 0x80, 0x86]),
                  st.integers(0, 0xFFFF))
STEPS = st.lists(st.tuples(WORDS, st.booleans(), st.booleans()), min_size=1, max_size=60)


@settings(derandomize=True, max_examples=300, deadline=None)
@given(STEPS, st.sampled_from(cia402.QUICK_STOP_OPTION_CODES))
def test_random_controlword_sequences_take_only_allowed_transitions(steps, option):
    drive = Cia402Drive(quick_stop_option_code=option)
    for word, stopped, fault in steps:
        before = drive.state
        if fault:
            drive.raise_fault()
        drive.update(word, motion_stopped=stopped)
        after = drive.state
        assert cia402.decode_state(drive.statusword()) is after
        if after is before:
            assert drive.transition is None
        else:
            assert (before, after) in ALLOWED_EDGES, (before, hex(word), after)
            numbered = [k for k, (a, b, _) in TRANSITIONS.items() if (a, b) == (before, after)]
            if numbered:
                assert drive.transition in numbered
