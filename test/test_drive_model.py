"""Joint drive dynamics against closed forms and an independent discretisation."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicHermiteSpline
from scipy.linalg import expm
from scipy.signal import cont2discrete

from toas_planner.servo.drive_model import (
    DriveMode, DriveModel, DriveParameters, SetpointInterpolator)

DT = 0.001
W_V = 2 * math.pi * 18.0
BIG = 1e6  # limits far away: the linear loop only

T = DriveMode.TRACK


def linear_model(gain=None, command_period=DT, n=1):
    par = DriveParameters([BIG] * n, [BIG] * n, position_gain_1_s=gain,
                          servo_period_s=DT, command_period_s=command_period)
    return DriveModel(par, [0.0] * n)


def run_stream(model, positions, velocities, modes=None):
    """Push one command per cycle and step; return the samples."""
    n = model.parameters.n_joints
    modes = modes or [T] * n
    out = []
    for p, v in zip(positions, velocities):
        model.push_command(np.full(n, p), np.full(n, v))
        out.append(model.step(modes))
    return out


def test_velocity_loop_step_is_first_order_with_18_hz_bandwidth():
    # Kp = 0: v_ref is the commanded velocity, so this is the velocity loop.
    model = linear_model(gain=0.0)
    v_step = 0.3
    k = np.arange(1, 201)
    samples = run_stream(model, v_step * k * DT, np.full(k.shape, v_step))
    v = np.array([s.velocity_rad_s[0] for s in samples])
    closed_form = v_step * (1.0 - np.exp(-W_V * k * DT))
    np.testing.assert_allclose(v, closed_form, rtol=0, atol=1e-12)


@pytest.mark.parametrize("frequency_hz", [1.8, 18.0, 90.0])
def test_velocity_loop_gain_at_frequency(frequency_hz):
    model = linear_model(gain=0.0)
    w = 2 * math.pi * frequency_hz
    t = np.arange(1, 3001) * DT
    samples = run_stream(model, (1 - np.cos(w * t)) / w, np.sin(w * t))
    v = np.array([s.velocity_rad_s[0] for s in samples])
    keep = t > 1.0  # past the transient
    basis = np.column_stack([np.sin(w * t[keep]), np.cos(w * t[keep])])
    coef, *_ = np.linalg.lstsq(basis, v[keep], rcond=None)
    gain = math.hypot(*coef)
    # Sampled first-order loop: |(1 - a) / (exp(j w dt) - a)|, a = exp(-w_v dt).
    alpha = math.exp(-W_V * DT)
    assert gain == pytest.approx(abs((1 - alpha) / (np.exp(1j * w * DT) - alpha)), rel=1e-6)
    # The continuous loop |1 / (1 + j f / 18 Hz)|: -3 dB at 18 Hz; the 1 kHz
    # sampling moves it by under 1 % up to 18 Hz.
    continuous = 1.0 / math.sqrt(1.0 + (frequency_hz / 18.0) ** 2)
    if frequency_hz <= 18.0:
        assert gain == pytest.approx(continuous, rel=0.01)
    if frequency_hz == 18.0:
        assert 20 * math.log10(gain) == pytest.approx(-3.01, abs=0.05)


def sampled_data_reference(gain, demand_p, demand_v):
    """Independent model: ZOH discretisation of the plant by scipy, P loop."""
    a = np.array([[0.0, 1.0], [0.0, -W_V]])
    b = np.array([[0.0], [W_V]])
    ad, bd, *_ = cont2discrete((a, b, np.eye(2), np.zeros((2, 1))), DT, method="zoh")
    x = np.zeros(2)
    out = []
    for p, v in zip(demand_p, demand_v):
        v_ref = v + gain * (p - x[0])
        x = ad @ x + (bd * v_ref).ravel()
        out.append(x.copy())
    return np.array(out)


def test_position_loop_matches_independent_discretisation():
    gain = W_V / 4
    model = linear_model(gain=gain)
    t = np.arange(1, 801) * DT
    p = 0.2 * np.sin(3.0 * t) + 0.05 * t ** 2
    v = 0.6 * np.cos(3.0 * t) + 0.1 * t
    samples = run_stream(model, p, v)
    got = np.array([[s.position_rad[0], s.velocity_rad_s[0]] for s in samples])
    demand_p = np.array([s.demand_position_rad[0] for s in samples])
    demand_v = np.array([s.demand_velocity_rad_s[0] for s in samples])
    np.testing.assert_allclose(demand_p, p, atol=1e-15)  # 1 ms segments end on the sample
    ref = sampled_data_reference(gain, demand_p, demand_v)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


def test_position_step_close_to_continuous_critically_damped_loop():
    # Default gain w_v / 4: double pole at -w_v / 2 for the continuous loop,
    # q(t) = A (1 - (1 + w t) exp(-w t)), w = w_v / 2.
    model = linear_model()
    assert model.parameters.position_gain_1_s == pytest.approx(W_V / 4)
    amp = 0.01
    k = np.arange(1, 301)
    samples = run_stream(model, np.full(k.shape, amp), np.zeros(k.shape))
    q = np.array([s.position_rad[0] for s in samples])
    w = W_V / 2
    t = k * DT
    continuous = amp * (1 - (1 + w * t) * np.exp(-w * t))
    # The 1 kHz sampled position loop acts about half a cycle late; against a
    # time constant 1 / w = 17.7 ms that is a few percent of the step.
    assert np.max(np.abs(q - continuous)) < 0.03 * amp
    assert q[-1] == pytest.approx(amp, rel=1e-3)
    assert np.max(q) < amp * 1.02  # (nearly) no overshoot: critically damped


def test_200_hz_commands_interpolated_as_hermite_spline():
    par = DriveParameters([BIG], [BIG], servo_period_s=DT, command_period_s=0.005)
    model = DriveModel(par, [0.0])
    t_cmd = np.arange(0, 41) * 0.005
    p_cmd, v_cmd = np.sin(4 * t_cmd), 4 * np.cos(4 * t_cmd)
    demand_p, demand_v, times = [], [], []
    model.push_command([p_cmd[0]], [v_cmd[0]])
    tick = 0
    for i in range(1, len(t_cmd)):
        for _ in range(5):
            s = model.step([T])
            tick += 1
            demand_p.append(s.demand_position_rad[0])
            demand_v.append(s.demand_velocity_rad_s[0])
            times.append(tick * DT)
        model.push_command([p_cmd[i]], [v_cmd[i]])
    # Segment i runs from command i-1 (reached at t_cmd[i-1] + 5 ms) to i:
    # the demand is the Hermite spline through the commands, 5 ms late.
    spline = CubicHermiteSpline(t_cmd + 0.005, p_cmd, v_cmd)
    times = np.array(times)
    sel = times >= 0.010
    np.testing.assert_allclose(np.array(demand_p)[sel], spline(times[sel]), atol=1e-12)
    np.testing.assert_allclose(np.array(demand_v)[sel], spline(times[sel], 1), atol=1e-10)


def test_ramp_within_limits_is_tracked_with_the_closed_loop_error_only():
    vmax, amax = 1.0, 5.0
    par = DriveParameters([vmax], [amax])
    model = DriveModel(par, [0.0])
    v_c, t_acc = 0.5 * vmax, 0.4
    acc = v_c / t_acc  # 1.25 rad/s^2, a quarter of the hardware limit
    fe, qd, times = [], [], []
    for i in range(400):  # 2 s of 200 Hz commands: constant acceleration, then cruise
        t = i * 0.005
        ta = min(t, t_acc)
        model.push_command([0.5 * acc * ta ** 2 + v_c * max(t - t_acc, 0.0)], [acc * ta])
        for k in range(5):
            s = model.step([T])
            assert not s.saturated[0]
            fe.append(s.following_error_rad[0])
            qd.append(s.velocity_rad_s[0])
            times.append(t + (k + 1) * 0.001)
    fe, times = np.array(fe), np.array(times)
    # Under constant acceleration the velocity loop lags by acc / w_v, which
    # the position loop holds with an error acc / (w_v Kp) (continuous loop),
    # plus acc dt / (2 Kp) for the half cycle the sampled loop acts late.
    kp = par.position_gain_1_s
    during = (times > 0.3) & (times < t_acc)
    np.testing.assert_allclose(fe[during], acc / (W_V * kp) + acc * DT / (2 * kp), rtol=1e-3)
    # While cruising the velocity feed-forward leaves no steady lag.
    assert np.max(np.abs(fe[times > 1.5])) < 1e-9
    assert qd[-1] == pytest.approx(v_c, rel=1e-9)


@pytest.mark.parametrize("k_ff", [0.0, 0.5, 1.0])
def test_velocity_feedforward_sets_the_steady_ramp_error(k_ff):
    # A constant-velocity ramp at 200 Hz, well inside the limits.
    vmax, amax, v_c = 1.0, 5.0, 0.3
    par = DriveParameters([vmax], [amax], velocity_feedforward=k_ff)
    assert par.velocity_feedforward == k_ff
    model = DriveModel(par, [0.0])
    fe, lag = [], []
    for i in range(400):  # 2 s; command i arrives at t = 5 i ms and says q = v t
        t_arrival = i * 0.005
        model.push_command([v_c * t_arrival], [v_c])
        for _ in range(5):
            s = model.step([T])
            fe.append(s.following_error_rad[0])
        # Now t = t_arrival + 5 ms: ramp position minus actual position.
        lag.append(v_c * (t_arrival + 0.005) - s.position_rad[0])
    kp = par.position_gain_1_s
    # Steady state of v_ref = k_ff v + Kp e with v_ref = v: e = (1 - k_ff) v / Kp.
    # (The ramp starts from rest with a velocity step: a transient of the
    # critically damped loop first, gone after 2 s.)
    np.testing.assert_allclose(fe[-500:], (1.0 - k_ff) * v_c / kp, rtol=0, atol=1e-9)
    # Behind the ramp: the demand reaches a command one segment (5 ms) after
    # it arrives, the position loop adds (1 - k_ff) v / Kp, and the actual
    # read at the end of a cycle is one cycle (dt) past the error measured
    # at its start. With full feed-forward only the interpolation delay is left.
    np.testing.assert_allclose(lag[-100:], v_c * (0.005 - DT) + (1.0 - k_ff) * v_c / kp,
                               rtol=0, atol=1e-9)
    if k_ff == 1.0:
        assert abs(fe[-1]) < 1e-12


def test_over_limit_command_stream_produces_real_tracking_error():
    vmax, amax = 1.0, 5.0
    par = DriveParameters([vmax], [amax])
    model = DriveModel(par, [0.0])
    v_c = 2.0 * vmax  # twice what the hardware can do
    duration = 1.0
    q, qd, qdd, sat = [], [], [], []
    for i in range(int(duration / 0.005)):
        t = (i + 1) * 0.005
        model.push_command([v_c * t], [v_c])
        for _ in range(5):
            s = model.step([T])
            q.append(s.position_rad[0])
            qd.append(s.velocity_rad_s[0])
            qdd.append(s.acceleration_rad_s2[0])
            sat.append(bool(s.saturated[0]))
    assert max(np.abs(qd)) <= vmax * (1 + 1e-12)
    assert max(np.abs(qdd)) <= amax * (1 + 1e-12)
    assert max(np.abs(qdd)) == pytest.approx(amax)
    assert all(sat[10:])
    # Physical bounds on the lag behind the command at t = 1 s: it cannot be
    # below what the velocity limit forces, and the drive is at full speed
    # after the acceleration time plus a few velocity-loop time constants.
    lag = v_c * duration - q[-1]
    lower = (v_c - vmax) * duration
    upper = v_c * duration - vmax * (duration - vmax / amax - 3.0 / W_V)
    assert lower <= lag <= upper
    assert lag > 0.5  # rad: a tracking error no one can miss


def test_stop_ramps_at_acceleration_limit_then_holds():
    vmax, amax = 1.0, 4.0
    model = DriveModel(DriveParameters([vmax], [amax]), [0.0])
    for i in range(200):
        model.push_command([0.8 * (i + 1) * 0.005], [0.8])
        for _ in range(5):
            model.step([T])
    v0 = model.velocity_rad_s[0]
    q0 = model.position_rad[0]
    assert v0 == pytest.approx(0.8, rel=1e-6)
    cycles = 0
    while not model.is_stopped()[0]:
        s = model.step([DriveMode.STOP])
        assert abs(s.acceleration_rad_s2[0]) <= amax * (1 + 1e-12)
        cycles += 1
        assert cycles < 10000
    assert cycles == math.ceil(v0 / (amax * DT) - 1e-9)
    assert model.position_rad[0] - q0 == pytest.approx(v0 ** 2 / (2 * amax), abs=v0 * DT)
    q_stop = model.position_rad[0]
    for _ in range(50):
        s = model.step([DriveMode.HOLD])
    assert s.position_rad[0] == q_stop and s.velocity_rad_s[0] == 0.0
    assert s.demand_position_rad[0] == q_stop  # re-enable starts without a jump


def test_held_joint_ignores_commands_while_others_track():
    model = DriveModel(DriveParameters([1.0, 1.0], [5.0, 5.0]), [0.1, 0.2])
    for i in range(100):
        model.push_command([0.1 + 0.001 * i, 0.5], [0.2, 0.0])
        s = model.step([T, DriveMode.HOLD])
    assert s.position_rad[1] == 0.2
    assert s.position_rad[0] > 0.1


LIMITS = st.tuples(st.floats(0.1, 2.0), st.floats(0.5, 10.0))
STEP = st.tuples(st.booleans(), st.floats(-2, 2), st.floats(-3, 3),
                 st.sampled_from(list(DriveMode)))


@settings(derandomize=True, max_examples=60, deadline=None)
@given(LIMITS, st.lists(STEP, min_size=1, max_size=400))
def test_random_streams_respect_hardware_limits(limits, steps):
    vmax, amax = limits
    model = DriveModel(DriveParameters([vmax], [amax]), [0.0])
    q_prev = 0.0
    for push, p, v, mode in steps:
        if push:
            model.push_command([p], [v])
        s = model.step([mode])
        assert abs(s.velocity_rad_s[0]) <= vmax * (1 + 1e-12)
        assert abs(s.acceleration_rad_s2[0]) <= amax * (1 + 1e-12)
        assert abs(s.position_rad[0] - q_prev) <= vmax * DT * (1 + 1e-12)
        if mode is DriveMode.HOLD:
            assert s.position_rad[0] == q_prev and s.velocity_rad_s[0] == 0.0
        q_prev = s.position_rad[0]


def test_interpolator_extrapolates_one_late_segment_then_stands_still():
    interp = SetpointInterpolator([0.0], segment_s=0.005, sample_s=0.001)
    interp.push([0.01], [2.0])
    for _ in range(5):
        p, v = interp.advance()
    assert (p[0], v[0]) == (0.01, 2.0)
    for k in range(1, 6):
        p, v = interp.advance()
        assert p[0] == pytest.approx(0.01 + 2.0 * k * 0.001) and v[0] == 2.0
    p, v = interp.advance()
    assert v[0] == 0.0 and p[0] == pytest.approx(0.02)


def test_matrix_exponential_of_velocity_loop_agrees_with_alpha():
    # The model's per-cycle decay exp(-w_v dt), checked against expm.
    a = np.array([[-W_V]])
    assert expm(a * DT)[0, 0] == pytest.approx(math.exp(-W_V * DT), rel=1e-14)


@pytest.mark.parametrize("kwargs, field", [
    (dict(velocity_limit_rad_s=[1.0, -1.0], acceleration_limit_rad_s2=[1, 1]),
     r"velocity_limit_rad_s\[1\] must be > 0, got -1.0"),
    (dict(velocity_limit_rad_s=[1.0], acceleration_limit_rad_s2=[1, 1]),
     "acceleration_limit_rad_s2 must have 1 entries"),
    (dict(velocity_limit_rad_s=[1.0], acceleration_limit_rad_s2=[float("nan")]),
     r"acceleration_limit_rad_s2\[0\] must be finite"),
    (dict(velocity_limit_rad_s=[1.0], acceleration_limit_rad_s2=[1.0],
          velocity_bandwidth_hz=0.0), "velocity_bandwidth_hz"),
    (dict(velocity_limit_rad_s=[1.0], acceleration_limit_rad_s2=[1.0],
          position_gain_1_s=-1.0), "position_gain_1_s"),
    (dict(velocity_limit_rad_s=[1.0], acceleration_limit_rad_s2=[1.0],
          command_period_s=0.0005), "command_period_s must be >= servo_period_s"),
    (dict(velocity_limit_rad_s=[1.0], acceleration_limit_rad_s2=[1.0],
          velocity_feedforward=1.5), r"velocity_feedforward must be a number in \[0, 1\]"),
    (dict(velocity_limit_rad_s=[1.0], acceleration_limit_rad_s2=[1.0],
          velocity_feedforward=float("nan")), "velocity_feedforward"),
    (dict(velocity_limit_rad_s=[1.0], acceleration_limit_rad_s2=[1.0],
          velocity_feedforward="full"), "velocity_feedforward"),
])
def test_parameter_validation_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        DriveParameters(**kwargs)


def test_parameters_are_read_only():
    par = DriveParameters([1.0], [2.0])
    with pytest.raises(ValueError):
        par.velocity_limit_rad_s[0] = 5.0
    with pytest.raises(ValueError, match="initial_position_rad must have 1 entries"):
        DriveModel(par, [0.0, 0.0])
