"""SCurveProfile evaluation and the jerk solve against independent references."""

import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from toas_planner import tolerances
from toas_planner.scurve import SCurveProfile
from toas_planner.scurve.jerk_solve import (solve_acceleration_only, solve_deceleration_only,
                                            solve_type1)


def _random_profile(rng):
    T = rng.uniform(0.0, 0.5, 7)
    # Constant phases may vanish; a jerk phase only together with its block.
    T[[1, 3, 5]] *= rng.random(3) < 0.7
    return SCurveProfile.from_accelerations(T, rng.uniform(0, 2), rng.uniform(0, 2),
                                            rng.uniform(0, 1))


def _integrate(profile, t_eval):
    """Integrate the piecewise-constant jerk with an ODE solver, phase by phase."""
    tau = profile.boundary_times
    state = np.array([0.0, profile.v_start, 0.0])
    out = np.zeros((t_eval.size, 3))
    for k in range(7):
        lo, hi = tau[k], tau[k + 1]
        mask = (t_eval >= lo) & (t_eval <= hi)
        if hi <= lo:
            continue
        jerk = profile.jerks[k]
        sol = solve_ivp(lambda t, y: [y[1], y[2], jerk], (lo, hi), state, rtol=1e-12,
                        atol=1e-14, dense_output=True)
        if mask.any():
            out[mask] = sol.sol(t_eval[mask]).T
        state = sol.y[:, -1]
    return out


def test_evaluate_matches_numerical_integration_of_the_jerk():
    rng = np.random.default_rng(1)
    for _ in range(5):
        p = _random_profile(rng)
        t = np.linspace(0.0, p.duration, 301)
        x, v, a, _ = p.evaluate(t)
        ref = _integrate(p, t)
        np.testing.assert_allclose(x, ref[:, 0], atol=1e-9)
        np.testing.assert_allclose(v, ref[:, 1], atol=1e-9)
        np.testing.assert_allclose(a, ref[:, 2], atol=1e-9)


def test_evaluate_continuous_and_derivatives_consistent():
    p = SCurveProfile.from_accelerations([0.1, 0.2, 0.15, 0.3, 0.12, 0.05, 0.2], 0.8, 0.6, 0.2)
    tau = p.boundary_times
    eps = 1e-9
    for tk in tau[1:-1]:
        before = np.array(p.evaluate(np.array([tk - eps]))[:3])
        after = np.array(p.evaluate(np.array([tk + eps]))[:3])
        np.testing.assert_allclose(before, after, atol=1e-7)
    # Finite differences: dx/dt = v, dv/dt = a.
    t = np.linspace(0.01, p.duration - 0.01, 97)
    h = 1e-6
    xp, vp, _, _ = p.evaluate(t + h)
    xm, vm, _, _ = p.evaluate(t - h)
    _, v, a, _ = p.evaluate(t)
    np.testing.assert_allclose((xp - xm) / (2 * h), v, atol=1e-7)
    np.testing.assert_allclose((vp - vm) / (2 * h), a, atol=1e-6)


def test_properties_and_clamping():
    p = SCurveProfile.from_accelerations([0.2, 0.3, 0.2, 1.0, 0.2, 0.3, 0.2], 1.0, 1.0, 0.0)
    assert p.a_acc == pytest.approx(1.0)
    assert p.a_dec == pytest.approx(1.0)
    assert p.v_peak == pytest.approx(0.5)
    assert p.v_end == pytest.approx(0.0, abs=1e-15)
    assert p.duration == pytest.approx(2.4)
    # Type-1 length: two blocks of mean speed 0.25 over 0.7 s plus 1 s cruise.
    assert p.length == pytest.approx(0.25 * 0.7 * 2 + 0.5)
    x, v, a, j = p.evaluate(np.array([-1.0, 10.0]))
    assert x[0] == 0.0 and v[0] == 0.0
    assert x[1] == pytest.approx(p.length) and v[1] == pytest.approx(0.0, abs=1e-15)
    with pytest.raises(ValueError):
        p.durations[0] = 1.0


@pytest.mark.parametrize("kwargs, field", [
    (dict(durations=[0.1] * 6, jerks=[0.0] * 7, v_start=0.0), "durations"),
    (dict(durations=[-0.1] + [0.1] * 6, jerks=[0.0] * 7, v_start=0.0), "durations[0]"),
    (dict(durations=[0.1] * 7, jerks=[1, 0, -1, 1, -1, 0, 1], v_start=0.0), "jerks[3]"),
    (dict(durations=[0.1] * 7, jerks=[1, 1, -1, 0, -1, 0, 1], v_start=0.0), "jerks[0]"),
    (dict(durations=[0.1] * 7, jerks=[1, 0, -1, 0, -1, 1, 1], v_start=0.0), "jerks[4]"),
    (dict(durations=[0.1] * 7, jerks=[1, 0, -2, 0, -1, 0, 1], v_start=0.0), "jerks[0]"),
    (dict(durations=[0.1] * 7, jerks=[0.0] * 7, v_start=-1.0), "v_start"),
    (dict(durations=[0.1, np.nan] + [0.1] * 5, jerks=[0.0] * 7, v_start=0.0), "durations[1]"),
])
def test_profile_validation_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field.replace("[", r"\[").replace("]", r"\]")):
        SCurveProfile(**kwargs)


def test_type1_linear_solve_meets_end_conditions():
    rng = np.random.default_rng(7)
    T = rng.uniform(0.05, 0.6, (50, 7))
    L, vs, ve = 2.0, 0.3, 0.1
    a_acc, a_dec = solve_type1(T, L, vs, ve)
    for k in range(T.shape[0]):
        p = SCurveProfile.from_accelerations(T[k], a_acc[k], a_dec[k], vs)
        # Numerical integration is the independent reference for x(tau_7), v(tau_7).
        end = _integrate(p, np.array([p.duration]))[0]
        assert end[0] == pytest.approx(L, rel=1e-9)
        assert end[1] == pytest.approx(ve, abs=1e-9)
        assert p.length == pytest.approx(L, rel=tolerances.PROFILE_END_RELATIVE)


def test_single_block_solves_match_printed_eq11_and_sign_corrected_eq13():
    rng = np.random.default_rng(3)
    T = rng.uniform(0.05, 0.6, (20, 7))
    L, vs = 0.5, 0.2
    a_acc, v_end = solve_acceleration_only(T, L, vs)
    t1, t2, t3, t4 = (T[:, k] for k in range(4))
    # Eq. 11 as printed (J1 = a_acc / T1).
    j1 = 6 / t1 * (L - (t1 + t2 + t3 + t4) * vs) / (
        t1 ** 2 - t3 ** 2 + 3 * t2 * t4 + 3 * (t1 + t2 + t3) * (t2 + t3 + t4))
    np.testing.assert_allclose(a_acc / t1, j1, rtol=1e-12)
    for k in range(T.shape[0]):
        Tk = T[k].copy()
        Tk[4:] = 0.0
        p = SCurveProfile.from_accelerations(Tk, a_acc[k], 0.0, vs)
        assert p.length == pytest.approx(L, rel=1e-12)
        assert p.v_end == pytest.approx(v_end[k], rel=1e-12)
    vs = 1.0
    a_dec, v_end = solve_deceleration_only(T, L, vs)
    t4, t5, t6, t7 = (T[:, k] for k in range(3, 7))
    # Eq. 13 with its numerator sign corrected so that J5 >= 0 means braking.
    j5 = 6 / t5 * ((t4 + t5 + t6 + t7) * vs - L) / (
        t5 ** 2 + 3 * t6 ** 2 + 2 * t7 ** 2 + 3 * t5 * t6 + 3 * t5 * t7 + 6 * t6 * t7)
    np.testing.assert_allclose(a_dec / t5, j5, rtol=1e-12)
    for k in range(T.shape[0]):
        Tk = T[k].copy()
        Tk[:3] = 0.0
        p = SCurveProfile.from_accelerations(Tk, 0.0, a_dec[k], vs)
        assert p.length == pytest.approx(L, rel=1e-12)
        assert p.v_end == pytest.approx(v_end[k], rel=1e-12)


def test_one_profile_boundary_states_equal_the_batch_ones_bit_for_bit():
    # boundary_states of a single profile runs in Python floats; its values
    # are the numpy loop's (row 0 of a two-row batch), non-finite ones too.
    from toas_planner.scurve.profile import boundary_states

    rng = np.random.default_rng(3)
    for i in range(3000):
        T = rng.uniform(0.0, 2.0, (1, 7)) * rng.choice([1e-6, 1e-3, 1.0, 10.0, 1e3], (1, 7))
        J = rng.normal(0.0, 10.0, (1, 7))
        if i % 97 == 0:
            T[0, i % 7] = np.inf
        if i % 89 == 0:
            J[0, i % 7] = np.nan
        v_start = float(rng.uniform(0.0, 1.0))
        with np.errstate(invalid="ignore"):
            one = boundary_states(T, J, v_start)
            two = boundary_states(np.repeat(T, 2, axis=0), np.repeat(J, 2, axis=0),
                                  np.array([v_start, v_start]))
        for got, want in zip(one, two):
            assert got.shape == (1, 8)
            assert np.array_equal(got[0], want[0], equal_nan=True)


def test_one_profile_jerks_equal_the_batch_formula_bit_for_bit():
    # from_accelerations forms one profile's jerks in scalar arithmetic: the
    # same bits as jerks_from_accelerations, zero (and -0.0) durations included.
    from toas_planner.scurve import profile

    rng = np.random.default_rng(31)
    T = rng.uniform(0.0, 2.0, (4000, 7)) * rng.choice([1e-6, 1e-3, 1.0, 10.0], (4000, 1))
    T[rng.random((4000, 7)) < 0.2] = 0.0
    T[rng.random((4000, 7)) < 0.02] = -0.0
    a_acc = rng.uniform(0.0, 5.0, 4000) * rng.choice([0.0, 1e-9, 1.0], 4000)
    a_dec = rng.uniform(0.0, 5.0, 4000)
    want = profile.jerks_from_accelerations(T, a_acc, a_dec)
    for k in range(T.shape[0]):
        got = profile._one_profile_jerks(T[k], float(a_acc[k]), float(a_dec[k]))
        assert got.tobytes() == want[k].tobytes(), k
    # The profile built from them: the same arrays as from the batch jerks.
    T1 = np.array([0.1, 0.2, 0.1, 0.5, 0.05, 0.0, 0.05])
    prof = SCurveProfile.from_accelerations(T1, 1.5, 0.7, 0.2)
    ref = SCurveProfile(T1, profile.jerks_from_accelerations(T1[None, :], np.array([1.5]),
                                                             np.array([0.7]))[0], 0.2)
    assert prof.jerks.tobytes() == ref.jerks.tobytes()
    assert prof.boundary_times.tobytes() == ref.boundary_times.tobytes()


def test_profiles_checked_on_floats_equal_the_constructors(monkeypatch):
    # from_accelerations checks a profile on floats and integrates its
    # boundaries in the compiled loop: every field the same bits as the
    # constructor's, read-only; where a check fails the constructor raises
    # its own error (negative, non-finite and unclosed blocks, v_start).
    from toas_planner.scurve import profile

    rng = np.random.default_rng(43)
    names = ("durations", "jerks", "_tau", "_x", "_v", "_a")
    built = raised = 0
    for i in range(3000):
        T = rng.uniform(0.0, 2.0, 7) * rng.choice([1e-9, 1e-3, 1.0, 10.0, 1e3], 7)
        T[rng.random(7) < 0.2] = rng.choice([0.0, -0.0])
        a_acc, a_dec = (float(x) * rng.choice([0.0, 1.0, 1e300]) for x in rng.uniform(0, 5, 2))
        v_start = float(rng.choice([0.0, -0.0, rng.uniform(0.0, 1.0)]))
        if i % 50 == 0:
            T[i % 7] = rng.choice([-1e-12, np.inf, np.nan])
        if i % 70 == 0:
            v_start = float(rng.choice([-1e-9, np.inf, np.nan]))
        with monkeypatch.context() as m:
            m.setattr(profile, "_checked_profile", lambda *args: None)
            try:
                want = SCurveProfile.from_accelerations(T, a_acc, a_dec, v_start)
            except ValueError as error:
                with pytest.raises(ValueError, match=re.escape(str(error))):
                    SCurveProfile.from_accelerations(T, a_acc, a_dec, v_start)
                raised += 1
                continue
        got = SCurveProfile.from_accelerations(T, a_acc, a_dec, v_start)
        built += 1
        for name in names:
            a, b = getattr(got, name), getattr(want, name)
            assert a.tobytes() == b.tobytes() and a.shape == b.shape and not a.flags.writeable
        assert got.v_start == want.v_start and type(got.v_start) is float
        assert np.signbit(got.v_start) == np.signbit(want.v_start)
    assert built > 1000 and raised > 100
