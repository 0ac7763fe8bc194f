"""A sloped one-block profile where a segment's search finds none (``sloped.sloped_one_block``).

A closed-form case (a braking bound that rises along the segment: every
flat level the search can try breaks it, a sloped one passes), seeded
random segments of a joint path under its joint-rate constraint (each
profile found checked on a grid four times finer than the dense check's,
by the constraint's own numpy values), and TOAS's segment planner asking
for it where its search fails (``toas_paper``'s does not).
"""

import types

import numpy as np
import pytest

from sine_joint_path import assert_within_limits, random_segment_limits, sine_joint_path
from toas_planner.planner import toas
from toas_planner.scurve import SegmentLimits, load_options, plan_asymmetric, sloped
from toas_planner.scurve.profile import SCurveProfile
from toas_planner.scurve.result import SCurveStatus

JP = sine_joint_path(1.0, 401)
GRID = np.linspace(0.0, 1.0, 2001)

#: The closed-form case: braking from V0 to V1 within LENGTH (m) under a bound
#: that rises from A_START at the segment's start to A_END at its end (m/s^2).
LENGTH, V0, V1, A_START, A_END = 0.1, 0.33, 0.05, 0.5, 1.0


def _rising_braking_bound(x, v, a):
    """``|a| / allowed(x)``, ``allowed`` rising linearly from A_START to A_END over LENGTH."""
    allowed = A_START + (A_END - A_START) * np.clip(np.asarray(x) / LENGTH, 0.0, 1.0)
    return np.abs(np.asarray(a)) / allowed


def _rising_limits():
    return SegmentLimits(0.6, 1.0, 1.0, 10.0, path_constraint=_rising_braking_bound)


def _ends_and_shape(profile, length, v0, v1):
    assert profile.v_start == v0
    assert profile.v_end == pytest.approx(v1, rel=1e-9, abs=1e-12)
    assert profile.length == pytest.approx(length, rel=1e-9)
    # A cruise at the higher boundary speed, and one block.
    assert profile.v_peak == pytest.approx(max(v0, v1), rel=1e-12)
    other = slice(0, 3) if v0 >= v1 else slice(4, 7)
    assert np.all(profile.durations[other] == 0.0)


def test_a_rising_braking_bound_is_met_by_a_sloped_block_where_no_flat_level_is():
    limits = _rising_limits()
    options = load_options()
    flat = plan_asymmetric(LENGTH, V0, V1, limits, options, rng_seed=[1, 0])
    # Braking at a flat level within 0.5 m/s^2 needs more than the 100 mm, and
    # a higher level breaks the bound where the block starts: the search fails
    # (measured: from 0.30 m/s it finds a profile, from 0.32 m/s none).
    assert flat.status is SCurveStatus.VELOCITY_LIMIT_INFEASIBLE
    out = sloped.sloped_one_block(LENGTH, V0, V1, limits, options)
    assert out is not None
    _ends_and_shape(out, LENGTH, V0, V1)
    # Its plateau is sloped (a flat one cannot pass), and it keeps the bound
    # on a fine grid (closed form), with the search's headroom.
    assert out.jerks[5] != 0.0
    t = np.linspace(0.0, out.duration, 20001)
    x, v, a, j = out.evaluate(t)
    assert np.max(_rising_braking_bound(x, v, a)) <= 1.0 - options.constraint_margin + 1e-9
    assert np.max(np.abs(j)) <= limits.j_max * (1.0 + 1e-12)
    assert np.min(a) >= -limits.a_dec_max * (1.0 + 1e-12)
    # Deterministic.
    again = sloped.sloped_one_block(LENGTH, V0, V1, limits, options)
    assert again.durations.tobytes() == out.durations.tobytes()


def test_none_where_the_block_does_not_fit_or_nothing_moves():
    limits = _rising_limits()
    options = load_options()
    # Braking 0.33 -> 0.05 m/s takes more than 50 mm even at the 1 m/s^2 bound.
    assert sloped.sloped_one_block(0.05, V0, V1, limits, options) is None
    assert sloped.sloped_one_block(LENGTH, 0.0, 0.0, limits, options) is None
    # A bound no level can keep (0.05 m/s^2 at the start, far too low to brake
    # within the segment at any slope the jerk limit allows).

    def tight(x, v, a):
        return np.abs(np.asarray(a)) / (0.05 + 0.0 * np.asarray(x))
    strict = SegmentLimits(0.6, 1.0, 1.0, 10.0, path_constraint=tight)
    assert sloped.sloped_one_block(LENGTH, V0, V1, strict, options) is None


def _random_segment(rng, low, high):
    """Draw a segment, its end speeds ``low``-``high`` of the limit there, capped as TOAS caps.

    Returns ``(length, v0, v1, limits, con, v_lim, s0, j_max, a_acc, a_dec)``.
    """
    con, v_lim, a_acc, a_dec, j_max, length, s0, ends, _ = random_segment_limits(rng, JP, GRID)
    v0, v1 = (float(e) * f for e, f in zip(ends, rng.uniform(low, high, 2)))
    # (Capped as the planner caps a segment's searches.)
    v_here = v_lim(s0 + np.linspace(0.0, length, toas._MEMO_SAMPLES))
    limits = SegmentLimits(max(float(v_here.max()), v0, v1), a_acc, a_dec, j_max,
                           v_lim.shifted(s0), con.shifted(s0))
    return length, v0, v1, limits, con, v_lim, s0, j_max, a_acc, a_dec


def _failed_random_segments(seed, want):
    """Seeded random segments whose search fails under the joint-rate constraint."""
    rng = np.random.default_rng(seed)
    options = load_options()
    out = []
    for k in range(20000):
        row = _random_segment(rng, 0.6, 1.0)
        length, v0, v1, limits = row[:4]
        result = plan_asymmetric(length, v0, v1, limits, options, rng_seed=[seed, k])
        if result.status is SCurveStatus.VELOCITY_LIMIT_INFEASIBLE:
            out.append(row)
        if len(out) == want:
            break
    return out, options


@pytest.fixture(scope="module")
def failed():
    rows, options = _failed_random_segments(20261217, 300)
    assert len(rows) == 300
    return rows, options


@pytest.fixture(scope="module")
def rescued(failed):
    """The failed segments that have a one-block profile: (row, profile) pairs."""
    rows, options = failed
    found = [(row, sloped.sloped_one_block(*row[:4], options)) for row in rows]
    return [(row, out) for row, out in found if out is not None], options


def test_seeded_failed_segments_get_profiles_within_every_limit(rescued):
    pairs, options = rescued
    for (length, v0, v1, limits, con, v_lim, s0, j_max, a_acc, a_dec), out in pairs:
        _ends_and_shape(out, length, v0, v1)
        # No pair is faster than the flat block at its bound (what lets a
        # comparison with a searched profile skip the search).
        T, J, flat = sloped._one_block_flat(length, v0, v1, limits)
        assert flat == SCurveProfile(T, J, v0).duration
        assert out.duration >= flat * (1.0 - 1e-12)
        seg = types.SimpleNamespace(profile=out, s_start=s0, a_acc_max=a_acc, a_dec_max=a_dec)
        assert_within_limits(seg, v_lim, con, j_max, options)
    # It must find some, or the test shows nothing (measured: 11 of 300).
    assert len(pairs) >= 8, len(pairs)


def _planner(one_block, limits, s0, length, con, v_lim, options, fallback=False,
             tally=None):
    factory = toas.woa_segment_planner(limits.j_max, options, seed=3, fallback=fallback,
                                       constraint=con, one_block=one_block,
                                       tally=tally)
    return factory(v_lim, np.array([s0, s0 + length]))


def test_toas_segment_planner_asks_for_it_where_its_search_fails(rescued):
    pairs, options = rescued
    seen = 0
    for (length, v0, v1, limits, con, v_lim, s0, j_max, a_acc, a_dec), want in pairs:
        seen += 1
        with_it = _planner(True, limits, s0, length, con, v_lim, options)
        without = _planner(False, limits, s0, length, con, v_lim, options)
        # The probe first (the back-off search asks it), then the plan.
        assert with_it.plannable(0, length, v0, v1, a_acc, a_dec)
        assert not without.plannable(0, length, v0, v1, a_acc, a_dec)
        got = with_it(0, length, v0, v1, a_acc, a_dec)
        assert got.ok and got.profile.durations.tobytes() == want.durations.tobytes()
        assert not without(0, length, v0, v1, a_acc, a_dec).ok
        if seen == 5:
            break
    assert seen == 5


def test_the_one_block_pairs_find_what_every_pair_finds(failed, monkeypatch):
    # The flat block at its bound (the factors above 1 are capped to it) or a
    # triangle (a level above it needs a plateau jerk above j_max): leaving
    # the factors above 1 out changed no profile of these segments.
    rows, options = failed
    lean = [sloped.sloped_one_block(r[0], r[1], r[2], r[3], options) for r in rows]
    monkeypatch.setattr(sloped, "_PAIRS_ONE_BLOCK", sloped._PAIRS)
    found = 0
    for r, want in zip(rows, lean):
        got = sloped.sloped_one_block(r[0], r[1], r[2], r[3], options)
        assert (got is None) == (want is None)
        if got is not None:
            found += 1
            assert got.durations.tobytes() == want.durations.tobytes()
            assert got.jerks.tobytes() == want.jerks.tobytes()
    assert found >= 5, found


def test_with_the_fallback_the_sloped_profile_is_taken_and_counted(rescued):
    # TOAS plans with the fallback on: a segment whose search fails and that has
    # a sloped one-block profile gets it (the fallback is not asked), and the
    # tally says so; toas_paper does not ask for it, TOAS does.
    from toas_planner.planner.toas import SegmentChoice, ToasPaperScheduler, ToasScheduler

    assert ToasScheduler.one_block and not ToasPaperScheduler.one_block
    pairs, options = rescued
    seen = 0
    for (length, v0, v1, limits, con, v_lim, s0, j_max, a_acc, a_dec), want in pairs:
        tally = SegmentChoice()
        plan_segment = _planner(True, limits, s0, length, con, v_lim, options, fallback=True,
                                tally=tally)
        with pytest.MonkeyPatch.context() as mp:
            # The fallback is not asked where a one-block profile passes.
            def no_fallback(*args, **kwargs):
                raise AssertionError("the fallback was planned")
            mp.setattr(toas, "bla_segment_planner", no_fallback)
            got = plan_segment(0, length, v0, v1, a_acc, a_dec)
        if tally.woa:  # the planner's own search found a profile (its WOA draws differ)
            continue
        seen += 1
        assert got.ok and got.profile.durations.tobytes() == want.durations.tobytes()
        assert tally.as_dict() == {"woa": 0, "fallback": 0, "woa_failed": 1, "sloped": 1}
    assert seen >= 5, seen


def test_no_pair_is_faster_than_the_flat_block_at_its_bound(failed):
    # What lets a comparison with a searched profile skip the search: every
    # candidate of every factor pair (all 360, the factors above 1 too) of the
    # flat block lasts at least as long, up to rounding.
    rows, options = failed
    checked = 0
    for length, v0, v1, limits, *_ in rows:
        formed = sloped._one_block_flat(length, v0, v1, limits)
        if formed is None:
            continue
        T, J, flat = formed
        profile = SCurveProfile(T, J, v0)
        block = 0 if T[0] > 0.0 else 1
        durations, _, _, _ = sloped._candidates(profile, length, block, limits)
        checked += durations.size
        assert np.all(durations >= flat * (1.0 - 1e-12)), (durations.min(), flat)
    assert checked >= 1000, checked


def test_a_searched_profile_that_barely_peaks_gives_way_to_a_faster_one_block(monkeypatch):
    # Seeded random segments whose search succeeds: where TOAS's planner keeps
    # the one-block profile, it is faster than the search's own (the planner
    # without it), counted in the tally, and within every limit.
    from toas_planner.planner.toas import SegmentChoice

    rng = np.random.default_rng(20261219)
    options = load_options()
    seen = 0
    for k in range(400):
        length, v0, v1, limits, con, v_lim, s0, j_max, a_acc, a_dec = \
            _random_segment(rng, 0.3, 0.9)
        tally = SegmentChoice()
        got = _planner(True, limits, s0, length, con, v_lim, options, tally=tally)(
            0, length, v0, v1, a_acc, a_dec)
        if tally.as_dict() != {"woa": 1, "fallback": 0, "woa_failed": 0, "sloped": 1}:
            continue
        seen += 1
        searched = _planner(False, limits, s0, length, con, v_lim, options)(
            0, length, v0, v1, a_acc, a_dec)
        assert searched.ok
        assert searched.profile.v_peak <= toas.ONE_BLOCK_PEAK_RATIO * max(v0, v1)
        assert got.profile.duration < searched.profile.duration
        _ends_and_shape(got.profile, length, v0, v1)
        seg = types.SimpleNamespace(profile=got.profile, s_start=s0, a_acc_max=a_acc,
                                    a_dec_max=a_dec)
        assert_within_limits(seg, v_lim, con, j_max, options)
        if seen == 5:
            break
    assert seen == 5, seen
