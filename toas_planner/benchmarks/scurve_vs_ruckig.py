"""S-curve engine against Ruckig: optimality and planning time per segment.

Part 1 (constant limits): seeded single-segment problems with separate
acceleration/deceleration limits. Ruckig (time-optimal, jerk-limited) solves
the same rest-acceleration to rest-acceleration problem; problems where
Ruckig's profile goes backwards (v < 0, not a valid path profile) are
skipped, and so are those where the planner must relax the end speed
(Types 2.1/2.2: L shorter than the direct speed transition), as Ruckig then
solves a different problem. Reported: WOA time / Ruckig time and TSS time /
Ruckig time (TSS uses the smaller of the two acceleration limits).

Part 2 (varying v_lim): tent-shaped velocity-limit curves with V-shaped
minima at the segment ends, as at the corners of a path. No reference
optimum exists, so the gain of the search (the polish; the WOA only where
no seed is feasible, ``config/woa.yaml`` ``seeded_iterations``) over its best
deterministic seed (the best seed that passes the dense final check) is
reported, with the wall time per segment. "WOA" in the figures' names is
:func:`~toas_planner.scurve.plan_asymmetric` as a whole.
"""

import time
from typing import Any

import numpy as np
import numpy.typing as npt

from toas_planner.scurve import ProfileType, SegmentLimits, plan_asymmetric, plan_symmetric

TITLE = "S-curve engine vs Ruckig (single segments)"

N_CONSTANT = 300
N_VLIM = 60
SEED = 20261212


def ruckig_profile(L: float, vs: float, ve: float, v_max: float, a_acc: float, a_dec: float,
                   j_max: float, samples: int = 1001) -> tuple[float | None, float]:
    """Return Ruckig's time-optimal duration of one rest-acceleration segment.

    The reference the S-curve engine is compared with: Ruckig solves the
    same single-axis problem (from ``vs`` to ``ve`` over ``L`` at zero
    acceleration at both ends) with constant limits.

    Parameters
    ----------
    L : float
        Segment length (m), > 0.
    vs, ve : float
        Start and end speeds (m/s).
    v_max, a_acc, a_dec, j_max : float
        Speed, acceleration, deceleration and jerk limits (m/s, m/s^2,
        m/s^2, m/s^3), > 0.
    samples : int
        Points of Ruckig's trajectory at which its lowest speed is read.

    Returns
    -------
    duration : float or None
        Ruckig's duration (s); None when it reports no solution.
    v_min : float
        The lowest speed over ``samples`` points (m/s; < 0 where Ruckig's
        optimum moves backwards, which an S-curve along a path cannot), nan
        without a solution.
    """
    import ruckig

    inp = ruckig.InputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [vs], [0.0]
    inp.target_position, inp.target_velocity, inp.target_acceleration = [L], [ve], [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v_max], [a_acc], [j_max]
    inp.min_acceleration = [-a_dec]
    traj = ruckig.Trajectory(1)
    if ruckig.Ruckig(1).calculate(inp, traj) != ruckig.Result.Working:
        return None, np.nan
    t = np.linspace(0.0, traj.duration, samples)
    v_min = min(traj.at_time(float(ti))[1][0] for ti in t)
    return traj.duration, v_min


def _constant_limits(rng: np.random.Generator) -> dict[str, Any]:
    rows: list[tuple[float, float, float, bool]] = []
    skipped_backwards = skipped_relaxed = 0
    while len(rows) < N_CONSTANT:
        v_max = rng.uniform(0.1, 1.5)
        a_acc, a_dec = rng.uniform(0.2, 3.0, 2)
        j_max = rng.uniform(0.5, 30.0)
        L = float(np.exp(rng.uniform(np.log(0.005), np.log(3.0))))
        vs, ve = rng.uniform(0.0, v_max, 2)
        t_ref, v_min = ruckig_profile(L, vs, ve, v_max, a_acc, a_dec, j_max)
        if t_ref is None or v_min < -1e-9:
            skipped_backwards += 1
            continue
        lim = SegmentLimits(v_max, a_acc, a_dec, j_max)
        start = time.perf_counter()
        res = plan_asymmetric(L, vs, ve, lim)
        wall = time.perf_counter() - start
        if not res.ok or res.profile is None or res.profile_type is not ProfileType.TYPE_1:
            skipped_relaxed += 1
            continue
        if res.seed_duration is None:
            # (off in config/woa.yaml, or no seed fitted: the gain is undefined)
            raise RuntimeError(f"plan_asymmetric reported no seed duration for L={L} m, "
                               f"v_start={vs} m/s, v_end={ve} m/s")
        tss = plan_symmetric(L, vs, ve, v_max, min(a_acc, a_dec), j_max)
        # With the smaller acceleration limit TSS may not reach v_e at all.
        t_tss = tss.profile.duration if tss.ok and tss.profile is not None \
            and tss.profile_type is ProfileType.TYPE_1 else np.nan
        rows.append((res.profile.duration / t_ref, t_tss / t_ref, wall,
                     res.profile.duration < res.seed_duration * (1 - 1e-9)))
    arr = np.array(rows, dtype=float)
    return {
        "problems": N_CONSTANT,
        "skipped_ruckig_backwards": skipped_backwards,
        "skipped_relaxed_end_speed": skipped_relaxed,
        "woa_over_ruckig_median": float(np.median(arr[:, 0])),
        "woa_over_ruckig_worst": float(arr[:, 0].max()),
        "woa_over_ruckig_best": float(arr[:, 0].min()),
        "tss_over_ruckig_median": float(np.nanmedian(arr[:, 1])),
        "tss_over_ruckig_worst": float(np.nanmax(arr[:, 1])),
        "tss_unreachable": int(np.isnan(arr[:, 1]).sum()),
        "woa_wall_ms_median": float(np.median(arr[:, 2]) * 1e3),
        "woa_wall_ms_p90": float(np.percentile(arr[:, 2], 90) * 1e3),
        "woa_improved_on_seed": int(arr[:, 3].sum()),
    }


def _varying_limit(rng: np.random.Generator) -> dict[str, Any]:
    gains: list[float] = []
    walls: list[float] = []
    failures = unverified = 0
    for _ in range(N_VLIM):
        L = rng.uniform(0.2, 2.0)
        vs, ve = rng.uniform(0.0, 0.4, 2)
        v_top = rng.uniform(0.5, 1.0)
        slope = rng.uniform(0.5, 3.0)
        v0, v1 = max(vs, 0.05), max(ve, 0.05)

        def v_lim(x: npt.ArrayLike, v0: float = v0, v1: float = v1, L: float = L,
                  v_top: float = v_top, slope: float = slope) -> np.ndarray:
            x = np.asarray(x, dtype=float)
            return np.minimum(np.minimum(v0 + slope * x, v1 + slope * (L - x)), v_top)

        lim = SegmentLimits(1.0, rng.uniform(0.5, 2.0), rng.uniform(0.5, 2.0),
                            rng.uniform(2.0, 20.0), v_lim=v_lim)
        start = time.perf_counter()
        res = plan_asymmetric(L, vs, ve, lim)
        walls.append(time.perf_counter() - start)
        if not res.ok or res.profile is None:
            failures += 1
            continue
        if res.seed_duration is None:  # no seed passed the dense check
            unverified += 1
            continue
        gains.append(res.profile.duration / res.seed_duration)
    ratios = np.array(gains)
    return {
        "problems": N_VLIM,
        "failures": failures,
        "no_verified_seed": unverified,
        "woa_over_seed_median": float(np.median(ratios)),
        "woa_over_seed_best": float(ratios.min()),
        "improved_fraction": float(np.mean(ratios < 1 - 1e-6)),
        "woa_wall_ms_median": float(np.median(walls) * 1e3),
        "woa_wall_ms_p90": float(np.percentile(walls, 90) * 1e3),
    }


def run() -> dict[str, Any]:
    """Run both parts; return a JSON-serialisable dict of figures."""
    rng = np.random.default_rng(SEED)
    return {"constant_limits": _constant_limits(rng), "varying_v_lim": _varying_limit(rng)}


def markdown(result: dict[str, Any]) -> list[str]:
    """Return the markdown table lines of a :func:`run` result."""
    c = result["constant_limits"]
    v = result["varying_v_lim"]
    return [
        "| figure | value |",
        "|---|---|",
        f"| constant limits: problems compared (skipped: Ruckig v<0 "
        f"{c['skipped_ruckig_backwards']}, relaxed end speed "
        f"{c['skipped_relaxed_end_speed']}) | {c['problems']} |",
        f"| search / Ruckig time, median | {c['woa_over_ruckig_median']:.6f} |",
        f"| search / Ruckig time, worst | {c['woa_over_ruckig_worst']:.6f} |",
        f"| search / Ruckig time, best | {c['woa_over_ruckig_best']:.6f} |",
        f"| TSS / Ruckig time, median (TSS cannot meet v_e: {c['tss_unreachable']}) | "
        f"{c['tss_over_ruckig_median']:.4f} |",
        f"| TSS / Ruckig time, worst | {c['tss_over_ruckig_worst']:.4f} |",
        f"| search wall time per segment, median / p90 (ms) | {c['woa_wall_ms_median']:.1f} / "
        f"{c['woa_wall_ms_p90']:.1f} |",
        f"| problems where the search (polish; WOA without a seed) improved on its seed | "
        f"{c['woa_improved_on_seed']} |",
        f"| varying v_lim: problems (failures; no densely verified seed) | {v['problems']} "
        f"({v['failures']}; {v.get('no_verified_seed', 0)}) |",
        f"| varying v_lim: search / seed time, median / best | {v['woa_over_seed_median']:.4f} / "
        f"{v['woa_over_seed_best']:.4f} |",
        f"| varying v_lim: fraction improved on seed | {v['improved_fraction']:.2f} |",
        f"| varying v_lim: wall time per segment, median / p90 (ms) | "
        f"{v['woa_wall_ms_median']:.1f} / {v['woa_wall_ms_p90']:.1f} |",
    ]
