"""The memo of TOAS's segment searches reuses a result only for the same speed limit.

:func:`toas_planner.planner.toas.woa_segment_planner` keeps each segment's
result and reuses it when the repair loop asks again with the same inputs.
Its key once held the limit at 1025 points of the segment, so two limits
that agree there but differ between two of them (a 2 mm speed cap on a
segment over ~1 m) shared a key and the second got the first one's plan.
The key of an :class:`~toas_planner.scurve.tables.InterpolatedSpeedLimit`
is now exact: the nodes that bracket and fill the segment.
"""

import numpy as np

from toas_planner.planner import toas
from toas_planner.scurve.tables import InterpolatedSpeedLimit

#: A segment of 1.024 m from s0: its 1025 samples fall on a 1 mm grid.
S0, LENGTH = 0.5, 1.024
#: The node between two samples where the second limit dips.
DIP_AT, DIP = S0 + 0.3005, 0.2


def _two_limits():
    """Two limits equal at every sample of the segment, different between two of them."""
    samples = S0 + np.linspace(0.0, LENGTH, toas._MEMO_SAMPLES)
    s = np.sort(np.concatenate([[0.0], samples, [DIP_AT], [2.0]]))
    plain = np.full(s.shape, 1.0)
    dipped = np.where(s == DIP_AT, DIP, plain)
    return InterpolatedSpeedLimit(s, plain), InterpolatedSpeedLimit(s, dipped), samples


def test_limits_equal_at_the_samples_but_not_between_have_different_keys():
    plain, dipped, samples = _two_limits()
    # The premise: the 1025 samples (the key before) cannot tell them apart.
    np.testing.assert_array_equal(plain(samples), dipped(samples))
    assert float(dipped(DIP_AT)) == DIP
    assert toas._limit_key(plain, S0, LENGTH) != toas._limit_key(dipped, S0, LENGTH)
    # Equal limits, equal keys; and one limit's key of another segment differs.
    assert toas._limit_key(plain, S0, LENGTH) == toas._limit_key(
        InterpolatedSpeedLimit(plain.s.copy(), plain.v.copy()), S0, LENGTH)
    assert toas._limit_key(plain, S0, LENGTH) != toas._limit_key(plain, S0, 0.5 * LENGTH)


def test_the_key_holds_the_bracketing_nodes_where_the_segment_has_none_inside():
    limit = InterpolatedSpeedLimit(np.array([0.0, 1.0, 2.0, 3.0]), np.array([1.0, 2.0, 3.0, 4.0]))
    offset, s, v = toas._limit_key(limit, 1.2, 0.5)
    assert offset == 0.0
    np.testing.assert_array_equal(np.frombuffer(s), [1.0, 2.0])
    np.testing.assert_array_equal(np.frombuffer(v), [2.0, 3.0])
    # On nodes: the nodes on either side too (a rounding past an end is
    # interpolated from them); beyond the nodes: the held end value's node.
    np.testing.assert_array_equal(np.frombuffer(toas._limit_key(limit, 1.0, 1.0)[1]),
                                  [0.0, 1.0, 2.0, 3.0])
    np.testing.assert_array_equal(np.frombuffer(toas._limit_key(limit, 3.5, 1.0)[1]), [3.0])
    # A shifted limit: the same nodes, its offset in the key.
    shifted = limit.shifted(1.0)
    assert toas._limit_key(shifted, 0.2, 0.5) == (1.0, s, v)


def test_a_segment_planned_under_one_limit_is_not_reused_under_another():
    plain, dipped, _ = _two_limits()
    factory = toas.woa_segment_planner(30.0)  # one memo for every factory call
    boundaries = np.array([S0, S0 + LENGTH])
    args = (0, LENGTH, 0.5, 0.5, 3.0, 3.0)
    first = factory(plain, boundaries)(*args)
    assert factory(InterpolatedSpeedLimit(plain.s, plain.v), boundaries)(*args) is first
    # The key before: the dipped limit got the plain limit's result object.
    assert factory(dipped, boundaries)(*args) is not first


def test_equal_keys_give_equal_limits_a_rounding_beyond_a_segment_on_nodes():
    # The segments TOAS plans start and end on the limit's nodes (the VLC
    # grid), and a profile's positions reach its segment's ends only up to
    # rounding (on the paper paths 55 chained segment profiles ended up to
    # 5.6e-17 m beyond their segment): there the limit is interpolated from
    # the node on the far side of the end, which the key must hold too.
    s = np.linspace(0.0, 1.0, 11)
    base = np.linspace(1.0, 2.0, 11)
    s0, length = float(s[3]), float(s[7] - s[3])
    a, b = s0, s0 + length
    assert a in s and b in s  # the premise: the segment's ends are nodes
    probes = np.array([np.nextafter(a, -np.inf), a, b, np.nextafter(b, np.inf)])
    for changed in range(s.size):
        v = base.copy()
        v[changed] = 0.5
        one, other = InterpolatedSpeedLimit(s, base), InterpolatedSpeedLimit(s, v)
        if toas._limit_key(one, s0, length) == toas._limit_key(other, s0, length):
            np.testing.assert_array_equal(one(probes), other(probes),
                                          err_msg=f"node {changed} changed, keys equal")
