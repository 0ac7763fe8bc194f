"""The servo bridge with distributed-clock timing: physics from the stamps, not the host.

Stamped commands are applied at the cycle their stamp belongs to; the tests
feed the same stream with different host timing (cycles run in bursts,
commands arriving early or just in time) and compare the drive response bit
for bit, against the queue path stepped by hand (the naive reference) and
against the closed-form lag of the loops. Missed frames are injected.
"""

import numpy as np
import pytest
from bridge_setup import HOME, N, VMAX, bridge_config

from toas_planner.servo.bridge import FaultCode, ServoBridge

DT = 0.001
PERIOD = 0.005


def make_bridge(**kwargs):
    return ServoBridge(bridge_config(**kwargs), sample_every_cycles=1)


def enabled_bridge(**kwargs):
    bridge = make_bridge(**kwargs)
    assert bridge.request_enable()[0]
    bridge.run_until(0.010)
    assert bridge.snapshot().all_operation_enabled
    bridge.drain_samples()
    return bridge


def profile(n, seed=0):
    """A smooth random joint stream: accelerate, cruise, decelerate (positions, velocities)."""
    rng = np.random.default_rng(seed)
    peak = rng.uniform(0.1, 0.3, N) * VMAX * rng.choice([-1.0, 1.0], N)
    t = np.arange(n) * PERIOD
    shape = np.sin(np.pi * t / t[-1]) ** 2  # rest to rest
    v = shape[:, None] * peak
    q = HOME + np.cumsum(v, axis=0) * PERIOD
    return q, v


def stamps(n, t0):
    return t0 + PERIOD * np.arange(n)


def test_same_stream_same_physics_however_the_host_runs_the_cycles():
    q, v = profile(300, seed=1)
    t0 = 0.020
    ts = stamps(300, t0)

    # A: every command handed over long before it is due, cycles one by one.
    a = enabled_bridge()
    for k in range(300):
        assert a.submit_command(q[k], v[k], stamp_s=ts[k], sent_s=ts[k] - 0.5) == (True, "")
    while a.time_s < ts[-1] + 0.3:
        a.cycle(snapshot=False)
    ref = a.drain_samples()

    # B: commands just in time (sent up to 9 ms late), cycles run in bursts of
    # up to 80 ms of servo time, as a stalled host would catch up.
    rng = np.random.default_rng(2)
    b = enabled_bridge()
    k = 0
    horizon = b.time_s
    while b.time_s < ts[-1] + 0.3:
        horizon += rng.choice([0.001, 0.003, 0.080], p=[0.6, 0.3, 0.1])
        while k < 300 and ts[k] <= horizon + 0.002:
            assert b.submit_command(q[k], v[k], stamp_s=ts[k],
                                    sent_s=ts[k] + rng.uniform(0.0, 0.009))[0]
            k += 1
        b.run_until(horizon)
    got = b.drain_samples()
    n = min(len(ref), len(got))
    assert n > 500
    assert [s[0] for s in got[:n]] == [s[0] for s in ref[:n]]
    np.testing.assert_array_equal(np.array([s[1] for s in got[:n]]),
                                  np.array([s[1] for s in ref[:n]]))
    snap = b.snapshot()
    assert snap.commands_late == 0 and snap.stream_commands_applied == 300
    assert snap.stream_start_s == pytest.approx(t0)

    # The queue path, each command handed over right before its cycle: the
    # naive reference of "applied at the cycle its stamp belongs to".
    c = enabled_bridge()
    while c.time_s < ts[-1] + 0.3:
        cycle = round(c.time_s / DT)
        due = np.flatnonzero(np.isclose(ts / DT, cycle))
        if due.size:
            c.submit_command(q[due[0]], v[due[0]])
        c.cycle(snapshot=False)
    legacy = c.drain_samples()
    np.testing.assert_array_equal(np.array([s[1] for s in legacy[:n]]),
                                  np.array([s[1] for s in ref[:n]]))


def test_constant_acceleration_ramp_lags_by_the_closed_form_error():
    bridge = enabled_bridge()
    par = bridge.config.drive
    acc = 0.5  # rad/s^2, a quarter of joint 1's limit
    t0 = 0.020
    fe = []
    for k in range(160):  # 0.8 s of constant acceleration from rest
        t = k * PERIOD
        bridge.submit_command(HOME + 0.5 * acc * t ** 2, np.full(N, acc * t),
                              stamp_s=t0 + t, sent_s=t0 + t)
        bridge.run_until(t0 + t + PERIOD)
        fe.append(bridge.snapshot().drives[0].following_error_rad)
    # Velocity loop lag acc / w_v, held by the position loop with an error
    # acc / (w_v Kp), plus acc dt / (2 Kp) for the sampled loop's half cycle.
    kp, w_v = par.position_gain_1_s, par.velocity_bandwidth_rad_s
    np.testing.assert_allclose(fe[100:], acc / (w_v * kp) + acc * DT / (2 * kp), rtol=1e-3)


@pytest.mark.parametrize("policy", ["extrapolate", "hold"])
def test_a_late_command_is_a_missed_frame_counted_while_the_drive_bridges_it(policy):
    bridge = enabled_bridge(missed_frame=policy)
    velocity = np.full(N, 0.05)
    t0 = 0.020
    demand = {}
    late_seen_at = None
    for k in range(60):
        t = t0 + k * PERIOD
        q = HOME + velocity * (k + 1) * PERIOD
        late = k == 30
        ok, reason = bridge.submit_command(q, velocity, stamp_s=t,
                                           sent_s=t + (0.015 if late else 0.001))
        assert ok is not late
        if late:
            assert "missed frame" in reason and "15.000 ms after its stamp" in reason
        for _ in range(5):
            bridge.run_until(bridge.time_s + DT)
            snap = bridge.snapshot()
            demand[round(snap.time_s / DT)] = snap.drives[0].demand_position_rad
            if snap.commands_late and late_seen_at is None:
                late_seen_at = round(snap.time_s / DT)
    bridge.run_until(0.33)  # the last commands were due 5 and 10 ms ahead of the loop
    snap = bridge.snapshot()
    assert snap.commands_late == 1 and snap.stream_commands_late == 1
    assert late_seen_at == round((t0 + 30 * PERIOD) / DT) + 1  # counted once it was due
    assert snap.stream_commands_applied == 59 and snap.commands_applied == 59
    # Command 29 is applied at cycle 20 + 145 and reached 5 ms later (cycle
    # 170); the period of the missed command 30 follows.
    q29 = HOME[0] + 0.05 * 30 * PERIOD
    after = [demand[170 + j] for j in range(1, 5)]
    if policy == "extrapolate":
        np.testing.assert_allclose(after, q29 + 0.05 * DT * np.arange(1, 5), atol=1e-12)
    else:
        np.testing.assert_allclose(after, q29, atol=1e-12)
    assert not snap.any_fault


def test_a_command_reaching_the_bridge_after_its_cycle_is_a_missed_frame():
    bridge = enabled_bridge()
    bridge.run_until(0.100)
    ok, reason = bridge.submit_command(HOME, np.zeros(N), stamp_s=0.050, sent_s=0.051)
    assert not ok and "arrived after its cycle 50" in reason
    assert bridge.snapshot().commands_late == 1


def test_watchdog_runs_on_servo_time_and_late_commands_do_not_feed_it():
    bridge = enabled_bridge(watchdog_timeout_s=0.05)
    velocity = np.full(N, 0.2)
    t0 = 0.020
    for k in range(40):  # a moving stream whose sender then stalls: the rest come late
        t = t0 + k * PERIOD
        sent = t if k < 20 else t + 0.5
        bridge.submit_command(HOME + velocity * (k + 1) * PERIOD, velocity, stamp_s=t,
                              sent_s=sent)
    last_applied_cycle = round((t0 + 19 * PERIOD) / DT)
    fault_cycle = None
    while bridge.time_s < 0.5:
        bridge.run_until(bridge.time_s + DT)
        snap = bridge.snapshot()
        if fault_cycle is None and snap.any_fault:
            fault_cycle = snap.cycle - 1
    # The first cycle more than 50 ms of servo time after the last command
    # applied, however the host ran the cycles.
    assert fault_cycle - last_applied_cycle == 51
    assert all(d.last_fault is FaultCode.COMMAND_WATCHDOG for d in snap.drives)
    assert snap.commands_late == 20


def test_streams_are_counted_from_their_first_stamp():
    bridge = enabled_bridge(watchdog_timeout_s=0.25)
    for k in range(10):
        bridge.submit_command(HOME, np.zeros(N), stamp_s=0.02 + k * PERIOD)
    bridge.run_until(0.2)
    assert bridge.snapshot().stream_commands_applied == 10
    for k in range(4):  # 0.3 s later: a new stream
        bridge.submit_command(HOME, np.zeros(N), stamp_s=0.365 + k * PERIOD)
    bridge.run_until(0.5)
    snap = bridge.snapshot()
    assert snap.stream_start_s == pytest.approx(0.365)
    assert snap.stream_commands_applied == 4 and snap.commands_applied == 14


def test_stamps_far_ahead_or_not_finite_are_rejected_and_counted():
    bridge = enabled_bridge()
    ok, reason = bridge.submit_command(HOME, np.zeros(N), stamp_s=5.0)
    assert not ok and "ahead of its send time" in reason
    # Servo time trailing the sender (a stalled host catching up) is fine...
    assert bridge.submit_command(HOME, np.zeros(N), stamp_s=5.0, sent_s=4.9)[0]
    # ... within bounds.
    ok, reason = bridge.submit_command(HOME, np.zeros(N), stamp_s=50.0, sent_s=49.9)
    assert not ok and "ahead of servo time" in reason
    ok, reason = bridge.submit_command(HOME, np.zeros(N), stamp_s=float("nan"))
    assert not ok and "not finite" in reason
    snap = bridge.snapshot()
    assert snap.commands_rejected == 3 and snap.commands_late == 0


def test_drained_samples_are_bounded_and_in_cycle_order():
    from toas_planner.servo.bridge import MAX_STORED_SAMPLES

    bridge = make_bridge()
    end = MAX_STORED_SAMPLES * DT + 0.5
    while bridge.run_until(end, max_cycles=1000):  # at most 1000 per call
        pass
    assert bridge.time_s == pytest.approx(end)
    samples = bridge.drain_samples()
    assert len(samples) == MAX_STORED_SAMPLES
    times = np.array([s[0] for s in samples])
    np.testing.assert_allclose(np.diff(times), DT)
    assert bridge.drain_samples() == []


@pytest.mark.parametrize("change, match", [
    (dict(clock="ptp"), "clock must be one of"),
    (dict(missed_frame="skip"), "missed_frame must be one of"),
    (dict(late_window_s=0.0), "late_window_s"),
])
def test_dc_config_validation_names_the_field(change, match):
    with pytest.raises(ValueError, match=match):
        make_bridge(**change)
