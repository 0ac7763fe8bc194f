"""The servo bridge core, clocked cycle by cycle in simulated time."""

import numpy as np
import pytest
from bridge_setup import AMAX, HOME, N, NAMES, QLIM, VMAX, bridge_config

from toas_planner.servo.bridge import BridgeConfig, FaultCode, PeriodicRunner, ServoBridge
from toas_planner.servo.cia402 import Cia402State, decode_state
from toas_planner.servo.drive_model import DriveParameters

S = Cia402State


def make_bridge(**kwargs):
    return ServoBridge(bridge_config(**kwargs))


def enable(bridge):
    ok, message = bridge.request_enable()
    assert ok, message
    for _ in range(3):
        snap = bridge.cycle()
    assert snap.all_operation_enabled, [d.state for d in snap.drives]
    return snap


def stream(bridge, q_start, velocity, cycles):
    """Send a 200 Hz ramp from ``q_start`` and run ``cycles`` servo cycles."""
    snap = None
    for k in range(cycles):
        if k % 5 == 0:
            t = (k + 5) * 1e-3
            bridge.submit_command(q_start + velocity * t, velocity)
        snap = bridge.cycle()
    return snap


def run(bridge, cycles):
    for _ in range(cycles):
        snap = bridge.cycle()
    return snap


def test_power_on_and_enable_statuswords():
    bridge = make_bridge()
    snap = bridge.snapshot()
    assert all(d.state is S.SWITCH_ON_DISABLED for d in snap.drives)
    assert all(d.statusword & 0x4F == 0x40 for d in snap.drives)
    snap = enable(bridge)
    for d in snap.drives:
        assert d.statusword & 0x6F == 0x27
        assert decode_state(d.statusword) is S.OPERATION_ENABLED
        assert d.controlword == 0x0F and d.mode_of_operation == 8
    np.testing.assert_array_equal(snap.position_rad, HOME)  # no jump on enable


def test_commands_are_followed():
    bridge = make_bridge()
    enable(bridge)
    v = np.full(N, 0.05)
    snap = stream(bridge, HOME, v, 1000)
    assert not snap.any_fault
    np.testing.assert_allclose(snap.velocity_rad_s, v, rtol=1e-6)
    # 5 ms interpolation delay and the first cycle of each segment.
    np.testing.assert_allclose(snap.position_rad, HOME + v * 1.0, atol=0.05 * 0.006)
    assert snap.commands_applied == 200 and snap.commands_received == 200


def test_watchdog_faults_mid_motion_and_drive_holds_until_reset():
    bridge = make_bridge(watchdog_timeout_s=0.05)
    enable(bridge)
    v = np.full(N, 0.2)
    stream(bridge, HOME, v, 996)  # last command at cycle 995
    last_command_cycle = bridge.snapshot().cycle - 1
    fault_cycle = None
    for _ in range(200):
        snap = bridge.cycle()
        if fault_cycle is None and snap.drives[0].state is S.FAULT_REACTION_ACTIVE:
            fault_cycle = snap.cycle - 1
    # Detected in the first cycle more than 50 ms after the last command.
    assert fault_cycle - last_command_cycle == 51
    assert all(d.state is S.FAULT for d in snap.drives)
    assert all(d.last_fault is FaultCode.COMMAND_WATCHDOG for d in snap.drives)
    assert all(d.statusword & 0x4F == 0x08 for d in snap.drives)
    assert "no command for" in snap.drives[0].last_fault_message
    held = snap.position_rad.copy()
    snap = run(bridge, 300)
    np.testing.assert_array_equal(snap.position_rad, held)
    np.testing.assert_array_equal(snap.velocity_rad_s, np.zeros(N))
    # Commands do not move a faulted drive; enable is refused until reset.
    bridge.submit_command(held + 0.01, np.zeros(N))
    snap = run(bridge, 20)
    np.testing.assert_array_equal(snap.position_rad, held)
    ok, message = bridge.request_enable()
    assert not ok and "reset_fault" in message and "joint1" in message
    ok, message = bridge.request_fault_reset()
    assert ok, message
    snap = run(bridge, 2)
    assert all(d.state is S.SWITCH_ON_DISABLED for d in snap.drives)
    assert snap.drives[0].last_fault is FaultCode.COMMAND_WATCHDOG  # kept for the record
    assert not snap.any_fault
    enable(bridge)
    snap = stream(bridge, held, np.full(N, 0.05), 200)
    assert snap.all_operation_enabled
    assert np.all(snap.position_rad > held)


def test_stream_ending_at_rest_is_no_watchdog_fault_unless_configured():
    for trip_at_rest, faults in ((False, False), (True, True)):
        bridge = make_bridge(watchdog_trip_at_rest=trip_at_rest)
        enable(bridge)
        for k in range(20):
            bridge.submit_command(HOME + 0.001 * min(k, 10), np.zeros(N))
            run(bridge, 5)
        snap = run(bridge, 200)
        assert snap.any_fault is faults
        assert snap.all_operation_enabled is not faults


def test_command_outside_position_limits_faults_that_drive():
    for stop_all in (True, False):
        bridge = make_bridge(stop_all_on_fault=stop_all)
        enable(bridge)
        q = HOME.copy()
        q[3] = QLIM[3] + 0.01
        bridge.submit_command(q, np.zeros(N))
        snap = run(bridge, 500)
        bad = snap.drives[3]
        assert bad.state is S.FAULT and bad.last_fault is FaultCode.POSITION_LIMIT
        assert bad.statusword & (1 << 11)  # internal limit active
        assert "outside" in bad.last_fault_message
        assert bad.position_rad == pytest.approx(HOME[3], abs=1e-6)  # never went there
        others = [d for i, d in enumerate(snap.drives) if i != 3]
        expected = S.SWITCH_ON_DISABLED if stop_all else S.OPERATION_ENABLED
        assert all(d.state is expected for d in others)


def test_following_error_fault():
    bridge = make_bridge(following_error_limit_rad=0.02, stop_all_on_fault=False)
    enable(bridge)
    q = HOME.copy()
    q[0] += 0.5  # a jump the 0.8 rad/s, 2 rad/s^2 joint cannot follow
    for _ in range(40):
        bridge.submit_command(q, np.zeros(N))
        snap = run(bridge, 5)
    d = snap.drives[0]
    assert d.last_fault is FaultCode.FOLLOWING_ERROR and d.fault_active
    assert d.statusword & (1 << 13)
    assert d.max_following_error_rad > 0.02
    assert all(x.state is S.OPERATION_ENABLED for x in snap.drives[1:])


def test_disable_ramps_down_then_switches_off():
    bridge = make_bridge()
    enable(bridge)
    v = np.full(N, 0.5)
    v0 = np.abs(stream(bridge, HOME, v, 500).velocity_rad_s)
    bridge.request_disable()
    states, speeds = [], []
    for _ in range(600):
        snap = bridge.cycle()
        states.append(snap.drives[0].state)
        speeds.append(np.abs(snap.velocity_rad_s))
    speeds = np.array(speeds)
    assert np.all(np.diff(speeds, axis=0) <= 1e-12)  # a ramp down, never up
    # At the acceleration limit from the first cycle: v0 / amax, in whole
    # 1 ms cycles.
    stop_cycles = np.ceil(v0 / (AMAX * 1e-3)).astype(int)
    for j in range(N):
        assert speeds[stop_cycles[j] - 2, j] > 0 and speeds[stop_cycles[j] - 1, j] == 0
    assert S.QUICK_STOP_ACTIVE in states
    assert all(d.state is S.SWITCH_ON_DISABLED for d in snap.drives)
    assert not snap.any_fault
    np.testing.assert_array_equal(snap.velocity_rad_s, np.zeros(N))


def test_malformed_commands_are_rejected_and_counted():
    bridge = make_bridge()
    enable(bridge)
    assert bridge.submit_command(np.zeros(3), np.zeros(3))[0] is False
    q = HOME.copy()
    q[2] = np.nan
    ok, reason = bridge.submit_command(q, np.zeros(N))
    assert not ok and "non-finite" in reason
    snap = run(bridge, 10)
    assert snap.commands_rejected == 2 and snap.commands_applied == 0
    assert snap.all_operation_enabled


@pytest.mark.parametrize("change, match", [
    (dict(joint_names=NAMES[:-1] + ("joint1",)), "joint_names must be unique"),
    (dict(initial_position_rad=np.r_[HOME[:-1], 4.0]), r"initial_position_rad\[8\]"),
    (dict(position_min_rad=QLIM), r"position_min_rad\[0\] must be <"),
    (dict(watchdog_timeout_s=0.0), "watchdog_timeout_s"),
    (dict(following_error_limit_rad=-1.0), "following_error_limit_rad"),
    (dict(quick_stop_option_code=3), "quick_stop_option_code"),
    (dict(drive=DriveParameters([1.0], [1.0])), "drive has 1 joints"),
])
def test_config_validation_names_the_field(change, match):
    with pytest.raises(ValueError, match=match):
        make_bridge(**change)


class FakeClock:
    """Time that only moves when the runner sleeps or the work 'takes' time."""

    def __init__(self, jitter):
        self.now = 100.0
        self.jitter = list(jitter)

    def __call__(self):
        return self.now

    def sleep(self, seconds):
        # Oversleep by a varying amount, as a loaded machine does.
        self.now += seconds + (self.jitter.pop(0) if self.jitter else 0.0)


def test_periodic_runner_keeps_absolute_deadlines_without_drift():
    import threading

    rng = np.random.default_rng(7)
    clock = FakeClock(rng.uniform(0.0, 0.0008, 5000))
    starts = []
    done = threading.Event()

    def work():
        starts.append(clock.now)
        clock.now += 0.0002  # the cycle's own run time
        if len(starts) == 3000:
            done.set()
            runner.stop()

    runner = PeriodicRunner(0.001, work, clock=clock, sleep=clock.sleep)
    runner.start()
    assert done.wait(30)
    runner.stop()
    starts = np.array(starts)
    deadlines = 100.0 + 0.001 * np.arange(len(starts))
    lateness = starts - deadlines
    # Each call starts at its own deadline plus that sleep's jitter only: the
    # errors do not add up (a relative sleep(period) would drift by ~1.5 s).
    assert np.all(lateness >= -1e-9) and np.all(lateness < 0.0008 + 1e-9)
    assert runner.stats.cycles == 3000 and runner.stats.late_cycles == 0


def test_periodic_runner_resyncs_after_a_long_stall():
    import threading

    clock = FakeClock([])
    starts = []
    done = threading.Event()

    def work():
        starts.append(clock.now)
        if len(starts) == 10:
            clock.now += 1.0  # a 1 s stall: far beyond max_catch_up periods
        if len(starts) == 20:
            done.set()
            runner.stop()

    runner = PeriodicRunner(0.001, work, max_catch_up=50, clock=clock, sleep=clock.sleep)
    runner.start()
    assert done.wait(30)
    runner.stop()
    assert len(starts) == 20 and runner.stats.resyncs == 1
    # After the stall the schedule restarts from now instead of bursting
    # 1000 catch-up calls.
    assert np.allclose(np.diff(starts[11:]), 0.001)


def test_a_burst_of_commands_keeps_the_newest_and_counts_the_stale_ones():
    from toas_planner.servo.bridge import CATCH_UP_BACKLOG

    bridge = make_bridge()
    enable(bridge)
    v = np.full(N, 0.05)
    targets = [HOME + v * 0.005 * (k + 1) for k in range(6)]
    for q in targets:  # six commands arrive at once (a stalled sender catching up)
        bridge.submit_command(q, v)
    applied = [bridge.cycle().commands_applied for _ in range(30)]
    snap = run(bridge, 20)
    # The stale ones beyond CATCH_UP_BACKLOG are skipped, the rest taken one
    # per command period (5 servo cycles); nothing is silently lost.
    kept = CATCH_UP_BACKLOG
    assert snap.commands_received == 6
    assert snap.commands_skipped == 6 - kept
    assert applied[0] == 1 and applied[5] == kept and applied[-1] == kept
    np.testing.assert_allclose(snap.position_rad, targets[-1], atol=1e-3)


def test_queue_overflow_drops_the_oldest_commands_and_counts_them():
    from toas_planner.servo.bridge import MAX_QUEUED_COMMANDS

    bridge = make_bridge()
    enable(bridge)
    for k in range(MAX_QUEUED_COMMANDS + 7):
        bridge.submit_command(HOME, np.zeros(N))
    assert bridge.snapshot().commands_skipped == 7  # on arrival, before any cycle


def test_watchdog_uses_the_given_clock_so_catch_up_cycles_do_not_trip_it():
    wall = [0.0]
    bridge = ServoBridge(BridgeConfig(
        joint_names=NAMES, position_min_rad=-QLIM, position_max_rad=QLIM,
        initial_position_rad=HOME, drive=DriveParameters(VMAX, AMAX)),
        clock=lambda: wall[0])
    enable(bridge)
    v = np.full(N, 0.05)
    bridge.submit_command(HOME + v * 0.005, v)  # moving: the watchdog arms
    # 200 servo cycles run back to back while no wall time passes: a servo
    # thread catching up after a stall. No fault, the stream had no gap.
    snap = run(bridge, 200)
    assert not snap.any_fault
    wall[0] = 0.049
    assert not run(bridge, 1).any_fault
    wall[0] = 0.051  # now the stream really stopped for longer than 50 ms
    snap = run(bridge, 1)
    assert all(d.last_fault is FaultCode.COMMAND_WATCHDOG for d in snap.drives)
