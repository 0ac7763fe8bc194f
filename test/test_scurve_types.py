"""Profile types, reference length, hand-worked examples and input validation."""

import numpy as np
import pytest

from toas_planner.scurve import (AsymmetricOptions, ProfileType, SCurveStatus, SegmentLimits,
                                 classify, plan_asymmetric, plan_symmetric, reference_length)

PAPER = AsymmetricOptions(type_rule="paper")


def test_reference_length_threshold_is_a2_over_j_not_a2_over_j2():
    # a = 1, J = 5: A^2/J = 0.2, A^2/J^2 = 0.04. A speed change of 0.1 lies
    # between them, so the acceleration limit is NOT reached: sqrt branch.
    v_max, a, j = 0.1, 1.0, 5.0
    expected = 2 * (0.0 + v_max) * np.sqrt(v_max / j)
    assert reference_length(0.0, 0.0, v_max, a, j) == pytest.approx(expected, rel=1e-14)
    # The sqrt branch keeps the peak acceleration J*sqrt(dv/J) within A.
    assert j * np.sqrt(v_max / j) <= a


def test_reference_length_equals_distance_of_the_rest_to_rest_profile():
    for v_max, a, j, vs, ve in [(0.5, 1.0, 5.0, 0.0, 0.0), (0.5, 0.3, 2.0, 0.1, 0.4),
                                (1.0, 2.0, 3.0, 0.9, 0.2)]:
        L_ref = reference_length(vs, ve, v_max, a, j)
        res = plan_symmetric(L_ref * 1.5, vs, ve, v_max, a, j)
        p = res.profile
        # The cruise covers exactly L - L_ref at v_max.
        assert p.durations[3] * v_max == pytest.approx(0.5 * L_ref, rel=1e-9)


def _check(res, expected, kind, rel=1e-9):
    assert res.ok, res.message
    assert res.profile_type is kind
    np.testing.assert_allclose(res.profile.durations, expected, rtol=rel, atol=1e-12)


def test_hand_worked_type_1():
    # v_max 0.5, a 1, J 5, rest to rest over 2 m. dv = 0.5 > A^2/J = 0.2:
    # T1 = T3 = A/J = 0.2, T2 = dv/A - A/J = 0.3; each block 0.7 s at mean
    # speed 0.25 -> 0.175 m; cruise (2 - 0.35)/0.5 = 3.3 s.
    expected = [0.2, 0.3, 0.2, 3.3, 0.2, 0.3, 0.2]
    _check(plan_symmetric(2.0, 0.0, 0.0, 0.5, 1.0, 5.0), expected, ProfileType.TYPE_1)
    _check(plan_asymmetric(2.0, 0.0, 0.0, SegmentLimits(0.5, 1.0, 1.0, 5.0)), expected,
           ProfileType.TYPE_1)
    # Asymmetric: a_dec 0.5 -> T5 = T7 = 0.1, T6 = 0.9, block 1.1 s, 0.275 m;
    # cruise (2 - 0.175 - 0.275)/0.5 = 3.1 s.
    _check(plan_asymmetric(2.0, 0.0, 0.0, SegmentLimits(0.5, 1.0, 0.5, 5.0)),
           [0.2, 0.3, 0.2, 3.1, 0.1, 0.9, 0.1], ProfileType.TYPE_1)


def test_hand_worked_type_2_1():
    # vs 0.1 -> ve 0.4 needs 0.125 m (dv 0.3: 0.5 s at mean 0.25); L = 0.025
    # only allows dv = 0.05 < A^2/J: T1 = T3 = sqrt(0.05/5) = 0.1, mean speed
    # 0.125 over 0.2 s = 0.025 m. End speed relaxed to 0.15 <= 0.4.
    for res in (plan_symmetric(0.025, 0.1, 0.4, 0.5, 1.0, 5.0),
                plan_asymmetric(0.025, 0.1, 0.4, SegmentLimits(0.5, 1.0, 0.7, 5.0)),
                plan_asymmetric(0.025, 0.1, 0.4, SegmentLimits(0.5, 1.0, 0.7, 5.0), PAPER)):
        _check(res, [0.1, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0], ProfileType.TYPE_2_1)
        assert res.profile.v_end == pytest.approx(0.15, rel=1e-12)


def test_hand_worked_type_2_2_paper_rule():
    # vs 0.4 -> ve 0.1 (dv 0.3 > 0.2): T5 = T7 = 0.2, T6 = 0.1, 0.125 m.
    # L = 0.2 < L_ref = 0.3073: paper Type 2.2 cruises (0.2 - 0.125)/0.4.
    lim = SegmentLimits(0.5, 1.0, 1.0, 5.0)
    expected = [0.0, 0.0, 0.0, 0.1875, 0.2, 0.1, 0.2]
    _check(plan_asymmetric(0.2, 0.4, 0.1, lim, PAPER), expected, ProfileType.TYPE_2_2)
    _check(plan_symmetric(0.2, 0.4, 0.1, 0.5, 1.0, 5.0, rule="paper"), expected,
           ProfileType.TYPE_2_2)
    # The "reachable" rule plans a reduced-peak Type 1 instead: faster, exact ve.
    res = plan_asymmetric(0.2, 0.4, 0.1, lim)
    assert res.profile_type is ProfileType.TYPE_1
    assert res.profile.duration < sum(expected)
    assert res.profile.v_end == pytest.approx(0.1, abs=1e-12)
    # Shorter than the braking distance: explicit failure, not an exception.
    res = plan_asymmetric(0.1, 0.4, 0.1, lim, PAPER)
    assert res.status is SCurveStatus.UNREACHABLE_END_VELOCITY and not res.ok
    assert plan_symmetric(0.1, 0.4, 0.1, 0.5, 1.0, 5.0).status is \
        SCurveStatus.UNREACHABLE_END_VELOCITY


def test_hand_worked_type_2_3_paper_rule():
    # vs = ve = 0.3, L = 0.06 < L_ref: cruise only, T4 = L / vs = 0.2.
    lim = SegmentLimits(0.5, 1.0, 1.0, 5.0)
    expected = [0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0]
    _check(plan_asymmetric(0.06, 0.3, 0.3, lim, PAPER), expected, ProfileType.TYPE_2_3)
    assert classify(0.06, 0.3, 0.3, 0.5, 1.0, 5.0) is ProfileType.TYPE_2_3


def test_short_rest_to_rest_is_valid():
    # vs = ve = 0 on a path shorter than L_ref: reduced peak, no division by zero.
    assert classify(0.01, 0.0, 0.0, 0.5, 1.0, 5.0) is ProfileType.TYPE_1
    res = plan_asymmetric(0.01, 0.0, 0.0, SegmentLimits(0.5, 1.0, 1.0, 5.0))
    assert res.ok
    p = res.profile
    assert p.length == pytest.approx(0.01, rel=1e-9)
    assert p.v_peak < 0.5
    # Symmetric non-saturated: 2 * (v/J)^0.5 * v = 0.01 -> closed form v_peak.
    v = (0.01 / 2 * np.sqrt(5.0)) ** (2 / 3)
    assert p.v_peak == pytest.approx(v, rel=1e-9)


def test_classify_rules():
    args = (0.5, 1.0, 5.0)
    assert classify(10.0, 0.1, 0.4, *args) is ProfileType.TYPE_1
    assert classify(0.2, 0.1, 0.4, *args) is ProfileType.TYPE_2_1
    assert classify(0.2, 0.1, 0.4, *args, rule="reachable") is ProfileType.TYPE_1
    assert classify(0.01, 0.1, 0.4, *args, rule="reachable") is ProfileType.TYPE_2_1
    assert classify(0.2, 0.4, 0.1, *args) is ProfileType.TYPE_2_2
    assert classify(0.01, 0.4, 0.1, *args, rule="reachable") is ProfileType.TYPE_2_2


@pytest.mark.parametrize("call, field", [
    (lambda: plan_symmetric(-1.0, 0, 0, 0.5, 1, 5), "L"),
    (lambda: plan_symmetric(np.inf, 0, 0, 0.5, 1, 5), "L"),
    (lambda: plan_symmetric(1.0, -0.1, 0, 0.5, 1, 5), "v_start"),
    (lambda: plan_symmetric(1.0, 0.6, 0, 0.5, 1, 5), "v_start"),
    (lambda: plan_symmetric(1.0, 0.0, 0.6, 0.5, 1, 5), "v_end"),
    (lambda: plan_symmetric(1.0, 0, 0, -0.5, 1, 5), "v_max"),
    (lambda: plan_symmetric(1.0, 0, 0, 0.5, np.nan, 5), "a_acc_max"),
    (lambda: SegmentLimits(0.5, 1.0, 1.0, 0.0), "j_max"),
    (lambda: SegmentLimits(0.5, 1.0, -1.0, 1.0), "a_dec_max"),
    (lambda: SegmentLimits(0.5, 1.0, 1.0, 1.0, v_lim=3.0), "v_lim"),
    (lambda: plan_asymmetric(1.0, 0.0, 0.0, (0.5, 1, 1, 5)), "limits"),
    (lambda: plan_asymmetric(1.0, 0.7, 0.0, SegmentLimits(0.5, 1, 1, 5)), "v_start"),
    (lambda: reference_length(0.0, 0.0, 0.5, 1.0, -5.0), "j_max"),
    (lambda: classify(1.0, 0.0, 0.0, 0.5, 1.0, 5.0, rule="x"), "rule"),
    (lambda: AsymmetricOptions(weights=(1, 1, 1, -1, 1, 1, 1)), r"weights\[3\]"),
    (lambda: AsymmetricOptions(population_size=1), "population_size"),
    (lambda: AsymmetricOptions(seeded_iterations=-1), "seeded_iterations"),
])
def test_invalid_input_names_the_field(call, field):
    with pytest.raises(ValueError, match=field):
        call()
