"""Review metrics against closed forms and naive loops."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from toas_planner.kinematics.joint_limits import JointLimits
from toas_planner.review.bag_data import series_from_decoded
from toas_planner.review.metrics import (command_lateness_s, densify_polyline,
                                         increasing_samples, infer_limit_set, max_abs_ratio,
                                         percentiles_ms, resampled_derivative, windowed_speed)
from toas_planner.ros import conversions

NAMES = tuple(f"j{i}" for i in range(3))


def _limits(name, velocity, acceleration):
    return JointLimits(NAMES, [-3.0] * 3, [3.0] * 3, velocity, acceleration, name)


@settings(derandomize=True, max_examples=40, deadline=None)
@given(st.lists(st.floats(0.0, 0.02), min_size=1, max_size=50))
def test_command_lateness_is_the_delay_beyond_the_least_late_command(delays):
    period = 0.005
    base_ns = 1_765_000_000_123_456_789
    stamps = [base_ns + int(round((k * period + d) * 1e9)) for k, d in enumerate(delays)]
    lateness = command_lateness_s(np.array(stamps), period)
    expected = np.array(delays) - min(delays)
    np.testing.assert_allclose(lateness, expected, atol=2e-9)


def test_percentiles_ms():
    values = np.arange(101) * 1e-3  # 0..100 ms
    p = percentiles_ms(values)
    assert p["p50"] == pytest.approx(50.0) and p["max"] == pytest.approx(100.0)
    assert p["p99"] == pytest.approx(99.0)
    assert all(np.isnan(v) for v in percentiles_ms([]).values())


def test_windowed_speed_of_constant_acceleration_is_exact():
    # d = a t^2 / 2 sampled irregularly at grid points: a central difference of
    # a quadratic is exact, a t, away from the ends.
    a = 0.8
    t = np.sort(np.concatenate([np.linspace(0.0, 1.0, 201), [0.3001, 0.6002]]))
    d, speed = windowed_speed(t, a * t ** 2 / 2.0, 0.005, 0.05)
    grid = 0.005 * np.arange(d.size)
    interior = slice(5, -5)
    np.testing.assert_allclose(speed[interior], a * grid[interior], rtol=0, atol=1e-3)
    np.testing.assert_allclose(d, a * grid ** 2 / 2.0, atol=1e-5)  # linear interpolation


def test_resampled_derivative_of_sine():
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0.0, 2.0, 800))
    t = t[increasing_samples(t)]
    values = np.column_stack([np.sin(3.0 * t), t ** 2])
    grid, derivative = resampled_derivative(t, values, 0.005)
    inner = slice(2, -2)
    # Linear interpolation between ~2.5 ms samples, then 5 ms central differences.
    np.testing.assert_allclose(derivative[inner, 0], 3.0 * np.cos(3.0 * grid[inner]),
                               atol=0.05)
    np.testing.assert_allclose(derivative[inner, 1], 2.0 * grid[inner], atol=0.02)


def test_increasing_samples_matches_a_loop():
    t = np.array([0.0, 1.0, 1.0, 0.5, 2.0, 3.0, 2.5, 4.0])
    assert increasing_samples(t).tolist() == [True, True, False, False, True, True, False,
                                              True]


def test_infer_limit_set_prefers_the_set_a_plan_nearly_uses():
    slow = _limits("slow", [0.1] * 3, [0.5] * 3)
    fast = _limits("fast", [1.0] * 3, [5.0] * 3)
    qd = np.array([[0.0, 0.099, 0.05]])
    qdd = np.array([[0.1, 0.2, 0.4]])
    guess = infer_limit_set(qd, qdd, {"fast": fast, "slow": slow})
    assert guess.name == "slow" and guess.fits
    assert guess.worst_ratio["slow"] == pytest.approx(0.99)
    guess = infer_limit_set(qd * 5, qdd, {"fast": fast, "slow": slow})
    assert guess.name == "fast" and guess.fits
    guess = infer_limit_set(qd * 20, qdd, {"fast": fast, "slow": slow})
    assert guess.name == "fast" and not guess.fits
    assert guess.worst_ratio["fast"] == pytest.approx(1.98)
    with pytest.raises(ValueError, match="candidates"):
        infer_limit_set(qd, qdd, {})


def test_max_abs_ratio_per_joint():
    values = np.array([[1.0, -4.0], [-3.0, 2.0]])
    np.testing.assert_allclose(max_abs_ratio(values, np.array([2.0, 8.0])), [1.5, 0.5])


def test_densify_polyline_stays_on_the_edges():
    points = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 2.0, 0.0]])
    dense = densify_polyline(points, 4)
    assert dense.shape == (9, 3)
    np.testing.assert_allclose(dense[[0, 4, 8]], points)
    np.testing.assert_allclose(dense[2], [0.5, 0.0, 0.0])
    np.testing.assert_allclose(dense[6], [1.0, 1.0, 0.0])


def test_series_from_decoded_inverts_series_msg():
    msg = conversions.series_msg({"s_m": [0.0, 0.5, 1.0], "v_lim_m_s": [0.2, 0.3, 0.4]})
    series = series_from_decoded(msg)
    assert list(series) == ["s_m", "v_lim_m_s"]
    np.testing.assert_array_equal(series["v_lim_m_s"], [0.2, 0.3, 0.4])
    assert not series["s_m"].flags.writeable
    msg.data = msg.data[:-1]
    with pytest.raises(ValueError, match="5 values"):
        series_from_decoded(msg)
