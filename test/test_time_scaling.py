"""Speed override of a running trajectory: the warped stream stays within the joint limits.

The core :class:`~toas_planner.planner.time_scaling.TimeWarp` is driven
sample by sample (the sample index is its clock: no wall time), and every
command it hands out is checked with hand-written finite differences, a
second source of truth next to the planner's verifier it uses itself.
"""

import numpy as np
import pytest
from toas_planner.kinematics.joint_limits import load_joint_limits
from toas_planner.path.library import load_curve
from toas_planner.planner.api import PlanRequest, plan
from toas_planner.planner.time_scaling import MIN_SPEED_SCALE, TimeWarp, check_speed_scale

TS = 0.005
REL = 1e-6


@pytest.fixture(scope="module")
def planned():
    result = plan(PlanRequest(curve=load_curve("diamond"), seed=5))
    assert result.ok, result.message
    return result.trajectory, load_joint_limits("simulation")


def _ratios(q, limits):
    """Max |qd|/limit and |qdd|/limit of 5 ms samples (the drives hold the last one)."""
    q = np.vstack([q, q[-1:]])
    qd = np.diff(q, axis=0) / TS
    qdd = (q[2:] - 2 * q[1:-1] + q[:-2]) / TS ** 2
    return (float(np.max(np.abs(qd) / np.asarray(limits.velocity))),
            float(np.max(np.abs(qdd) / np.asarray(limits.acceleration))))


def _run(warp, requests, limit=200000):
    """Hand out samples until the last one; ``requests`` maps a sample index to a scale."""
    commands, rates, taus, outcomes = [], [], [], {}
    for k in range(limit):
        if k in requests:
            outcomes[k] = warp.request(requests[k])[0]
        sample = warp.sample(k)
        commands.append(sample.q)
        rates.append(sample.rate)
        taus.append(sample.tau)
        if sample.last:
            break
    return np.array(commands), np.array(rates), np.array(taus), outcomes


def test_speed_override_one_to_03_to_one_stays_within_the_limits(planned):
    result, limits = planned
    n = len(result.q)
    warp = TimeWarp(result.q, result.qd, TS, limits)
    q, rates, taus, outcomes = _run(warp, {n // 5: 0.3, n // 2: 1.0})
    assert outcomes[n // 5] == "changed" and outcomes[n // 2] == "changed"
    assert rates.min() == pytest.approx(0.3) and rates[-1] == 1.0
    assert np.all(np.diff(taus) >= 0.0) and taus[-1] == pytest.approx(result.t[-1])
    np.testing.assert_allclose(q[-1], result.q[-1], atol=1e-12)
    # Longer than the plan by the time lost at the lower rates (tau advances
    # rate * TS per sample, so the extra samples are the sum of 1 - rate),
    # and most of the 0.3 n samples between the two requests ran slow.
    extra = float(np.sum(1.0 - rates))
    assert abs((len(q) - n) - extra) <= 2.0
    assert extra > 0.15 * n
    v, a = _ratios(q, limits)
    v_plan, a_plan = _ratios(result.q, limits)
    print(f"override 1 -> 0.3 -> 1: max velocity ratio {v:.4f}, acceleration ratio {a:.4f} "
          f"(plan: {v_plan:.4f}, {a_plan:.4f}), {len(q)} samples vs {n}")
    assert v <= 1.0 + REL and a <= 1.0 + REL
    # Every command is the plan's pose at its trajectory time (it stays on the path).
    k = np.searchsorted(result.t, taus[::50])
    k = np.minimum(k, n - 1)
    near = np.abs(result.t[k] - taus[::50]) < 1e-9
    np.testing.assert_allclose(q[::50][near], result.q[k[near]], atol=1e-9)


@pytest.mark.parametrize("scale", [0.3, MIN_SPEED_SCALE])
def test_a_constant_lower_scale_from_the_start_stays_within_the_limits(planned, scale):
    result, limits = planned
    q, rates, _, _ = _run(TimeWarp(result.q, result.qd, TS, limits, scale=scale), {})
    assert np.all(rates == scale)
    v, a = _ratios(q, limits)
    assert v <= scale * (1.0 + 1e-3) + REL and a <= 1.0 + REL
    assert len(q) == pytest.approx((len(result.q) - 1) / scale + 1, abs=2)


def test_stop_while_scaled_ends_at_rest_within_the_limits(planned):
    result, limits = planned
    n = len(result.q)
    warp = TimeWarp(result.q, result.qd, TS, limits)
    q, rates, taus, outcomes = _run(warp, {n // 5: 0.5, n // 2: 0.0})
    assert outcomes == {n // 5: "changed", n // 2: "changed"}
    assert rates[-1] == 0.0 and warp.stopping
    assert taus[-1] < result.t[-1]  # stopped before the end of the path
    v, a = _ratios(q, limits)
    assert v <= 1.0 + REL and a <= 1.0 + REL
    assert warp.request(1.0)[0] == "stopping"  # a stop is final
    # While stopping, the time left is the time to rest, down to 0 at the last command.
    last = len(q) - 1
    assert warp.time_to_end(last) == 0.0
    assert warp.time_to_end(last - 10) == pytest.approx(10 * TS)


def test_speed_scale_inputs_are_checked_with_the_field_named():
    assert check_speed_scale(0.0, "x") == MIN_SPEED_SCALE
    assert check_speed_scale(1, "x") == 1.0
    for bad in (-0.1, 1.5, float("nan"), True, "1"):
        with pytest.raises(ValueError, match="speed_scale"):
            check_speed_scale(bad, "speed_scale")


def test_a_streamer_on_a_fake_clock_sends_the_override_and_ends_at_the_last_sample(planned):
    """The node's wiring: the streamer runs until the warp's last sample (send -> False)."""
    from test_streaming import FakeClock, fake_streamer

    result, limits = planned
    warp = TimeWarp(result.q, result.qd, TS, limits)
    clock = FakeClock(jitter=[0.002] * 50)  # some late wake-ups: deadlines stay absolute
    sent, times = [], []

    def send(k):
        if k == 300:
            assert warp.request(0.3)[0] == "changed"
        sample = warp.sample(k)
        sent.append(sample.q)
        times.append(clock.now)
        return not sample.last

    streamer = fake_streamer(clock)
    assert streamer.start(warp.max_samples(), send, planned=len(result.q))
    assert streamer.wait(timeout=60.0)
    report = streamer.last_report
    assert not report.stopped and report.error == "" and report.sent == len(sent)
    assert report.planned == len(result.q) < report.sent < warp.max_samples()
    np.testing.assert_allclose(sent[-1], result.q[-1], atol=1e-12)
    v, a = _ratios(np.array(sent), limits)
    assert v <= 1.0 + REL and a <= 1.0 + REL
    # On the fake clock sample k went out at its deadline t0 + k Ts (or later, never earlier).
    lateness = np.array(times) - (times[0] + TS * np.arange(len(times)))
    assert lateness.min() >= -1e-9
