"""``toas plan NAME_OR_FILE``: plan one trajectory and report its figures."""

import argparse
import csv
import os
from typing import Any, TYPE_CHECKING

from toas_planner.cli.errors import Failed, Subparsers
from toas_planner.kinematics.joint_limits import LIMIT_SETS
from toas_planner.path.library import BUILTIN_PATHS, load_curve
from toas_planner.planner.api import PlanRequest, plan
from toas_planner.planner.methods import METHODS

if TYPE_CHECKING:
    from toas_planner.planner.api import Trajectory


def add_common_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the path and ``--limits`` arguments shared with ``toas compare``."""
    parser.add_argument(
        "name_or_file", metavar="NAME_OR_FILE",
        help=f"built-in path ({', '.join(BUILTIN_PATHS)}) or a YAML path file")
    parser.add_argument("--limits", default="simulation", choices=LIMIT_SETS,
                        help="joint-limit set (default: simulation)")
    parser.add_argument("--seed", type=int, default=0, help="WOA seed (default 0)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def register(subparsers: Subparsers) -> None:
    """Add the ``plan`` sub-command to ``subparsers``."""
    parser = subparsers.add_parser("plan", help="plan a trajectory along a NURBS path",
                                   description=__doc__.splitlines()[0])
    add_common_arguments(parser)
    parser.add_argument("--method", default="toas", choices=tuple(METHODS),
                        help="velocity scheduling method (default: toas): " + "; ".join(
                            f"{name}: {s.description}"
                            + ("" if s.feasible_by_construction else " [baseline]")
                            for name, s in METHODS.items()))
    parser.add_argument("--out", metavar="FILE.csv",
                        help="write t, q1..q9, qd1..qd9, qdd1..qdd9 per 5 ms sample")
    parser.set_defaults(handler=run)


def write_csv(trajectory: "Trajectory", path: str | os.PathLike[str]) -> None:
    """Write one row per sample of a ``Trajectory``: ``t, q1..q9, qd1..qd9, qdd1..qdd9``."""
    n = trajectory.q.shape[1]
    header = (["t"] + [f"q{i + 1}" for i in range(n)] + [f"qd{i + 1}" for i in range(n)]
              + [f"qdd{i + 1}" for i in range(n)])
    with open(path, "w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        for k in range(trajectory.n_samples):
            writer.writerow([repr(float(trajectory.t[k]))]
                            + [repr(float(x)) for x in trajectory.q[k]]
                            + [repr(float(x)) for x in trajectory.qd[k]]
                            + [repr(float(x)) for x in trajectory.qdd[k]])


def run(args: argparse.Namespace) -> dict[str, Any] | Failed:
    """Plan and return the ``plan`` report of docs/interfaces.md (plus status, message).

    A plan that is not ``success`` is :class:`~toas_planner.cli.errors.Failed`
    (exit code 1, its reason on stderr; before, it exited 0), with the same
    report; ``--out`` still writes the samples of a plan that has them (a
    baseline's over its limits, or the last violating schedule of a method
    that failed), for review, and the reason says so.
    """
    curve = load_curve(args.name_or_file)
    result = plan(PlanRequest(curve=curve, method=args.method, limits=args.limits,
                              seed=args.seed))
    written = bool(args.out) and result.trajectory.n_samples > 0
    if written:
        write_csv(result.trajectory, args.out)
    if result.ok:
        return result.summary()
    if written:
        note = f" (its samples written to {args.out} for review: not within the limits)"
    else:
        note = f" (no trajectory: {args.out} not written)" if args.out else ""
    return Failed(result.summary(), (result.reason + note,))
