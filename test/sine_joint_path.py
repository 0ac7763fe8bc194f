"""A joint path with closed-form derivatives, shared by the joint-rate tests."""

import numpy as np
from toas_planner.kinematics.joint_path import JointPath


def sine_joint_path(length: float, nodes: int) -> JointPath:
    """Return three joints ``q_i(s) = amp_i sin(k_i s)`` on ``nodes`` points of ``[0, length]`` m.

    q', q'' are the exact derivatives, so a test can compare a tabulated
    constraint with the closed form.
    """
    s = np.linspace(0.0, length, nodes)
    k = np.array([3.0, 7.0, 11.0])
    amp = np.array([0.5, 0.2, 0.1])
    return JointPath(s, amp * np.sin(k * s[:, None]), amp * k * np.cos(k * s[:, None]),
                     -amp * k * k * np.sin(k * s[:, None]))


def random_segment_limits(rng: np.random.Generator, jp: JointPath, s: np.ndarray) -> tuple:
    """Draw a segment of ``jp`` under a random joint-rate constraint and speed limit.

    The seeded segment tests' draws, in their order: joint limits scaled
    0.3-3x, a speed limit on ``s`` (m) of three sine bumps over a floor
    (dips to near zero), block limits, a length of 3 mm to 0.3 m and its
    start ``s0``. Returns ``(con, v_lim, a_acc, a_dec, j_max, length, s0,
    ends, v_max)``: ``ends`` the limit at the segment's two ends (m/s),
    ``v_max`` a speed cap drawn after them.
    """
    from toas_planner.planner.joint_constraint import JointRateConstraint
    from toas_planner.scurve import tables

    scale = rng.uniform(0.3, 3.0, 3)
    con = JointRateConstraint(jp, np.array([1.0, 2.0, 0.5]) * scale,
                              np.array([2.0, 1.0, 4.0]) * scale[::-1])
    bumps = sum(rng.uniform(0.02, 0.2) * np.sin(rng.uniform(2.0, 30.0) * s
                                                + rng.uniform(0.0, 6.3))
                for _ in range(3))
    floor = rng.choice([0.002, 0.02, 0.1])
    v_lim = tables.InterpolatedSpeedLimit(s, np.maximum(0.25 + bumps, floor))
    a_acc, a_dec = (float(x) for x in rng.uniform(0.3, 4.0, 2))
    j_max = float(10.0 ** rng.uniform(0.5, 2.0))
    length = float(10.0 ** rng.uniform(-2.5, -0.5))
    s0 = float(rng.uniform(0.0, jp.length - length))
    ends = v_lim(np.array([s0, s0 + length]))
    v_max = float(rng.uniform(0.2, 0.6))
    return con, v_lim, a_acc, a_dec, j_max, length, s0, ends, v_max


def searched_segments(seed: int, count: int, jp: JointPath, s: np.ndarray,
                      cap_by_limit: bool = False) -> tuple[list, object]:
    """Search seeded random segments of ``jp`` until ``count`` have a cruise.

    Draws as :func:`random_segment_limits`, end speeds 0-0.9 of the limit
    there, the search ``plan_asymmetric`` with the default options and
    ``rng_seed=[seed, k]``. The speed cap is the drawn ``v_max`` (or, with
    ``cap_by_limit``, the limit's largest value along the segment, as the
    planner's segment searches cap it). Returns ``(rows, options)``, a row
    ``(result, length, limits, con, s0, v_lim, j_max, v0, v1, a_acc, a_dec)``.
    """
    from toas_planner.scurve import SegmentLimits, plan_asymmetric
    from toas_planner.scurve.options import load_options

    rng = np.random.default_rng(seed)
    options = load_options()
    out: list = []
    while len(out) < count:
        con, v_lim, a_acc, a_dec, j_max, length, s0, ends, v_max = \
            random_segment_limits(rng, jp, s)
        v0, v1 = (float(e) * f for e, f in zip(ends, rng.uniform(0.0, 0.9, 2)))
        if cap_by_limit:
            v_here = v_lim(s0 + np.linspace(0.0, length, 1025))
            v_cap = max(float(v_here.max()), v0, v1)
        else:
            v_cap = max(v_max, v0, v1)
        limits = SegmentLimits(v_cap, a_acc, a_dec, j_max, v_lim.shifted(s0), con.shifted(s0))
        result = plan_asymmetric(length, v0, v1, limits, options, rng_seed=[seed, len(out)])
        if result.ok and result.profile.durations[3] > 0.0:
            out.append((result, length, limits, con, s0, v_lim, j_max, v0, v1, a_acc, a_dec))
    return out, options


def assert_within_limits(seg, v_lim, con, j_max: float, options) -> None:
    """Assert a planned segment (a ``SegmentPlan``) keeps every limit on a fine grid.

    A second source of truth for the re-searched segments (cruise splits,
    merges): the joint constraint's own numpy values on a grid 4x finer than
    the searches' dense check (the searches hold it at 0.99), the speed
    limit at the dense check's own samples (between them a limit with a
    kink may be passed by ~1e-6: the searches' tolerance), the jerk and the
    segment's acceleration bounds.
    """
    from toas_planner import tolerances

    prof = seg.profile
    n = int(np.ceil(max(prof.duration / options.verify_dt,
                        prof.duration * prof.v_peak / options.verify_dx))) + 1
    x, v, _, _ = prof.evaluate(np.linspace(0.0, prof.duration, n))
    assert np.all(v <= v_lim(seg.s_start + x) * (1.0 + tolerances.PROFILE_LIMIT_RELATIVE)
                  + 1e-12)
    x, v, a, j = prof.evaluate(np.linspace(0.0, prof.duration, 4 * n))
    assert np.max(con(seg.s_start + x, v, a)) <= 1.0 + 1e-9
    assert np.all(np.abs(j) <= j_max * (1.0 + 1e-9))
    assert np.max(a) <= seg.a_acc_max * (1.0 + 1e-9)
    assert np.min(a) >= -seg.a_dec_max * (1.0 + 1e-9)
