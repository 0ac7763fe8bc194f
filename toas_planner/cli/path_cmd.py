"""``toas path NAME_OR_FILE``: validate a NURBS path and report its size and length."""

import argparse
from typing import Any

from toas_planner.cli.errors import Subparsers
from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.path.library import BUILTIN_PATHS, load_curve, resolve_path_file
from toas_planner.path.split import find_split_points, split_curve


def register(subparsers: Subparsers) -> None:
    """Add the ``path`` sub-command to ``subparsers``."""
    parser = subparsers.add_parser(
        "path", help="validate a NURBS path and print its arc length",
        description=__doc__.splitlines()[0])
    parser.add_argument(
        "name_or_file", metavar="NAME_OR_FILE",
        help=f"built-in path ({', '.join(BUILTIN_PATHS)}) or a YAML path file")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Load, validate and measure the path; return the report.

    Returns
    -------
    dict
        ``source`` (file), ``length_m`` (m), ``degree``, ``n_control_points``,
        ``n_knots``, ``corners`` and ``cusps`` (where the planner splits the
        path and rests).
    """
    source = resolve_path_file(args.name_or_file)
    curve = load_curve(source)
    # Split where the path has no tangent (corners, cusps): the length is
    # that of the pieces the planner plans, the split points are reported.
    pieces = split_curve(curve)
    points = find_split_points(curve)
    return {
        "source": str(source),
        "length_m": float(sum(ArcLengthPath(piece.curve).length for piece in pieces)),
        "degree": curve.degree,
        "n_control_points": curve.n_control_points,
        "n_knots": int(curve.knots.size),
        "corners": sum(1 for p in points if p.kind == "corner"),
        "cusps": sum(1 for p in points if p.kind == "cusp"),
    }
