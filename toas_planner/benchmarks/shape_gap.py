"""Where a segmented plan's time over the optimum goes: boundaries, speeds, shape.

For one path, four durations under the same joint path q(s) and limits:

``toas``
    The TOAS plan (default request).
``optimal``
    The jerk-limited optimum (method ``optimal``).
``rest``
    The same transcription with ``sdd = 0`` at every interior boundary of
    the TOAS schedule: the fastest motion that any chain of profiles resting
    their acceleration at those boundaries can give.
``capped``
    ``rest`` with, in addition, the speed at each of those boundaries no
    higher than TOAS's (its 5 ms samples, interpolated): the fastest motion
    that any profile shape inside TOAS's segments, at TOAS's boundary
    speeds or below, can give.

So ``toas - capped`` is what one seven-phase S-curve per segment costs,
``capped - rest`` what TOAS's boundary speeds cost, ``rest - optimal`` what
resting the acceleration at the boundaries costs. Paths that the planner
splits into pieces at corners are left out (the transcription takes a path
whole).

Run as ``python -m toas_planner.benchmarks.shape_gap NAME [NAME ...]``
(suite names of ``generate_suite(seed)``, or ``diamond``, ``butterfly``).
"""

import argparse
import sys
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from toas_planner.kinematics.joint_limits import load_joint_limits
from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.path.library import load_curve
from toas_planner.path.nurbs import NurbsCurve
from toas_planner.path.suite import DEFAULT_SEED, generate_suite
from toas_planner.planner import api
from toas_planner.planner.optimal import plan_optimal
from toas_planner.planner.pieces import split_request
from toas_planner.planner.planner_config import load_planner_defaults

#: Limit sets of the two paper paths (as in the reproduction table).
PAPER_PATHS = {"diamond": "simulation", "butterfly": "experiment"}


@dataclass(frozen=True)
class ShapeGap:
    """The four durations of one path (s); None where a solve failed.

    Attributes
    ----------
    name : str
    limits : str
        Joint limit set.
    toas, optimal, rest, capped : float or None
        Durations at the 5 ms samples (s), see the module docstring.
    boundaries : int
        Interior boundaries of the TOAS schedule.
    message : str
        Why a row is incomplete (empty otherwise).
    """

    name: str
    limits: str
    toas: Optional[float]
    optimal: Optional[float]
    rest: Optional[float]
    capped: Optional[float]
    boundaries: int
    message: str = ""


def _curve(name: str, seed: int) -> tuple[NurbsCurve, str]:
    if name in PAPER_PATHS:
        return load_curve(name), PAPER_PATHS[name]
    for p in generate_suite(seed):
        if p.name == name:
            return p.curve, p.limits
    raise ValueError(f"name {name!r} is neither a paper path nor a suite path of seed {seed}")


def shape_gap(name: str, seed: int = DEFAULT_SEED) -> ShapeGap:
    """Plan ``name`` with TOAS and solve the three transcriptions; see the module docstring."""
    curve, limits_name = _curve(name, seed)
    request = api.PlanRequest(curve=curve, method="toas", limits=limits_name)
    if split_request(request) is not None:
        return ShapeGap(name, limits_name, None, None, None, None, 0, "planned in pieces")
    result = api.plan(request)
    if not result.ok:
        return ShapeGap(name, limits_name, None, None, None, None, 0,
                        f"toas: {result.reason}")
    traj = result.trajectory
    inner = np.asarray(result.diagnostics.segment_boundaries_s, dtype=float)[1:-1]
    defaults = load_planner_defaults()
    limits = load_joint_limits(limits_name)
    ee = defaults.end_effector[limits_name]
    path = ArcLengthPath(curve)
    # The default request's joint path, as plan() forms it.
    jp = api.default_joint_path(path, limits_name)
    joint_path = jp.joint_path
    assert joint_path is not None, jp.message
    speeds = np.interp(inner, traj.s, traj.sd)

    def solve(zero: Sequence[float] = (),
              caps: Sequence[tuple[float, float]] = ()) -> Optional[float]:
        r = plan_optimal(joint_path, path.length, limits, ee.a_max, ee.j_max, traj.ts,
                         zero_acceleration_s=zero, speed_caps=caps)
        # The 5 ms sampled duration, as plan() reports every method's.
        return r.motion.duration if r.ok and r.motion is not None else None

    zero = [float(x) for x in inner]
    caps = [(float(x), float(v)) for x, v in zip(inner, speeds)]
    return ShapeGap(name, limits_name, traj.duration, solve(), solve(zero), solve(zero, caps),
                    inner.size)


def _fmt(x: Optional[float]) -> str:
    return "-" if x is None else f"{x:.3f}"


def table(rows: Sequence[ShapeGap]) -> list[str]:
    """Markdown table of the rows: durations and the three parts of ``toas - optimal``."""
    out = ["| path | limits | TOAS (s) | optimum (s) | sdd = 0 at TOAS's boundaries (s) | "
           "and speeds <= TOAS's (s) | TOAS / optimum | one S-curve per segment (s) | "
           "boundary speeds (s) | sdd = 0 at boundaries (s) | best shape / optimum |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if None in (r.toas, r.optimal, r.rest, r.capped):
            out.append(f"| {r.name} | {r.limits} | {_fmt(r.toas)} | {_fmt(r.optimal)} | "
                       f"{_fmt(r.rest)} | {_fmt(r.capped)} | | | | | {r.message} |")
            continue
        assert r.toas and r.optimal and r.rest and r.capped
        out.append(f"| {r.name} | {r.limits} | {r.toas:.3f} | {r.optimal:.3f} | {r.rest:.3f} | "
                   f"{r.capped:.3f} | {r.toas / r.optimal:.3f} | {r.toas - r.capped:.3f} | "
                   f"{r.capped - r.rest:.3f} | {r.rest - r.optimal:.3f} | "
                   f"{r.capped / r.optimal:.3f} |")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Print the table for the named paths."""
    parser = argparse.ArgumentParser(prog="python -m toas_planner.benchmarks.shape_gap",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="+", help="suite path names, diamond or butterfly")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, help="suite seed")
    args = parser.parse_args(argv)
    rows = []
    for name in args.names:
        rows.append(shape_gap(name, args.seed))
        print(table(rows[-1:])[-1], file=sys.stderr, flush=True)
    print("\n".join(table(rows)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
