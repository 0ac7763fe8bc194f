"""The faster forms of a plan's work outside the segment searches give the same bits.

The boundary scans' compiled loop, the envelope bound's windowed sample
selection, the segmentation's float loop and the trial profile's lazy curve
parameters: each against the form it replaced.
"""

import numpy as np
import pytest

from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.path.library import load_curve
from toas_planner.planner import boundary_scan
from toas_planner.planner.boundary_scan import scan_boundary_speeds, speed_change_distance
from toas_planner.planner.planner_config import EndEffectorLimits
from toas_planner.planner.repair import window_min
from toas_planner.planner.segmentation import subdivide
from toas_planner.planner.toas import near_samples
from toas_planner.planner.trial_profile import plan_trial
from toas_planner.scurve.tables import HAVE_NUMBA


def _subdivide_reference(s, v_lim, boundaries_s, ratio, a_max, j_max):
    # The loop before: numpy scalars and the array form of the distance.
    out = [float(boundaries_s[0])]
    for a, c in zip(boundaries_s[:-1], boundaries_s[1:]):
        last = float(a)
        lo = hi = float(np.interp(a, s, v_lim))
        for k in np.flatnonzero((s > a) & (s < c)):
            v = float(v_lim[k])
            lo, hi = min(lo, v), max(hi, v)
            fell = v * (1.0 + ratio) < hi
            ref = hi if fell else lo
            if ((fell or v > (1.0 + ratio) * lo)
                    and s[k] - last >= speed_change_distance(ref, v, a_max, j_max)):
                last = float(s[k])
                out.append(last)
                lo = hi = v
        out.append(float(c))
    return np.array(out)


def _random_vlc(rng, n):
    s = np.sort(rng.uniform(0.0, rng.uniform(0.05, 3.0), n))
    s[0] = 0.0
    v = np.exp(rng.normal(-3.0, 0.7, n)) * (1.0 + 0.5 * np.sin(rng.uniform(5, 80) * s))
    return s, v


@pytest.mark.skipif(not HAVE_NUMBA, reason="needs numba")
def test_compiled_scan_equals_the_python_scans_bit_for_bit():
    rng = np.random.default_rng(11)
    for trial in range(300):
        m = int(rng.integers(1, 40))
        v = np.exp(rng.normal(-2.0, 1.5, m + 1))
        v[rng.random(m + 1) < 0.1] = 0.0
        lengths = np.exp(rng.normal(-3.0, 1.5, m))
        if trial % 3 == 0:
            a_acc, a_dec, j = (float(np.exp(rng.normal(0.0, 1.0))) for _ in range(3))
        else:
            a_acc, a_dec, j = (np.exp(rng.normal(0.0, 1.0, m)) for _ in range(3))
        fast = scan_boundary_speeds(v, lengths, a_acc, a_dec, j, compiled=True)
        slow = scan_boundary_speeds(v, lengths, a_acc, a_dec, j, compiled=False)
        assert fast.v.tobytes() == slow.v.tobytes()
        assert (fast.start_lowered, fast.end_lowered) == (slow.start_lowered, slow.end_lowered)


def test_subdivide_equals_its_numpy_scalar_loop():
    rng = np.random.default_rng(5)
    hits = 0
    for _ in range(60):
        s, v = _random_vlc(rng, int(rng.integers(20, 2000)))
        inner = np.sort(rng.choice(s[1:-1], size=int(rng.integers(0, 5)), replace=False))
        bounds = np.concatenate([[s[0]], inner, [s[-1]]])
        ratio, a_max, j_max = rng.uniform(0.05, 0.5), rng.uniform(0.1, 3.0), rng.uniform(1, 30)
        got = subdivide(s, v, bounds, ratio, a_max, j_max)
        want = _subdivide_reference(s, v, bounds, ratio, a_max, j_max)
        assert got.tobytes() == want.tobytes()
        hits += got.size > bounds.size
    assert hits > 10  # the splits themselves are exercised


def test_near_samples_selects_as_the_full_mask():
    rng = np.random.default_rng(3)
    for _ in range(200):
        s = np.sort(rng.uniform(0.0, 5.0, int(rng.integers(1, 500))))
        s = np.concatenate([[s[0]], s, [s[-1]]])  # repeated ends, as the envelope bound has
        v = rng.random(s.size)
        x = float(rng.choice(s)) if rng.random() < 0.5 else float(rng.uniform(-0.5, 5.5))
        reach = float(np.exp(rng.normal(-3.0, 2.0))) + 1e-9
        mask = np.abs(s - x) <= reach
        for ordered in (True, False):
            s_near, v_near = near_samples(s, v, x, reach, ordered)
            assert s_near.tobytes() == s[mask].tobytes()
            assert v_near.tobytes() == v[mask].tobytes()


def test_trial_profile_inverts_its_curve_parameters_when_asked():
    path = ArcLengthPath(load_curve("diamond"))
    ee = EndEffectorLimits(0.05, 0.5, 5.0)
    trial = plan_trial(path, 0.0, 0.0, ee, 0.005)
    assert trial.ok and trial.drift is None
    u = trial.u
    assert u is not None and not u.flags.writeable
    assert u.tobytes() == np.asarray(path.u_of_s(trial.motion.s)).tobytes()
    assert trial.u is u  # inverted once
    with_drift = plan_trial(path, 0.0, 0.0, ee, 0.005, report_drift=True)
    assert with_drift.drift is not None
    assert with_drift.u.tobytes() == u.tobytes()


def test_scan_without_numba_path_is_the_max_reachable_speed_loop():
    # compiled=False is the reference the compiled scan is tested against.
    v = np.array([0.0, 0.3, 0.2, 0.0])
    lengths = np.array([0.01, 0.02, 0.01])
    scan = scan_boundary_speeds(v, lengths, 1.0, 1.0, 10.0, compiled=False)
    w = v.copy()
    for i in range(2, -1, -1):
        w[i] = min(w[i], boundary_scan.max_reachable_speed(w[i + 1], lengths[i], 1.0, 10.0))
    for i in range(3):
        w[i + 1] = min(w[i + 1], boundary_scan.max_reachable_speed(w[i], lengths[i], 1.0, 10.0))
    assert scan.v.tobytes() == w.tobytes()


def test_window_min_equals_the_masked_minimum():
    rng = np.random.default_rng(8)
    for _ in range(300):
        s = np.sort(rng.uniform(0.0, 2.0, int(rng.integers(1, 300))))
        if rng.random() < 0.3:
            s = np.repeat(s, 2)  # ties
        v = rng.random(s.size)
        x = float(rng.choice(s)) if rng.random() < 0.5 else float(rng.uniform(-0.2, 2.2))
        w = float(rng.choice([0.0, np.exp(rng.normal(-4.0, 2.0))]))
        near = (s >= x - w) & (s <= x + w)
        want = float(v[near].min()) if near.any() else np.inf
        for ordered in (True, False):
            assert window_min(s, v, x, w, ordered) == want
