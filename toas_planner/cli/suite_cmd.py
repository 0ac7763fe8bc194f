"""``toas suite --out DIR``: write the generated path suite as YAML path files."""

import argparse
from pathlib import Path
from typing import Any

from toas_planner.cli.errors import Subparsers
from toas_planner.path.suite import DEFAULT_SEED, generate_suite, write_suite


def register(subparsers: Subparsers) -> None:
    """Add the ``suite`` sub-command to ``subparsers``."""
    parser = subparsers.add_parser(
        "suite", help="write the generated path suite (YAML, replayable with toas plan)",
        description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="directory for <name>.yaml (created if missing)")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED,
                        help=f"suite seed (default {DEFAULT_SEED}, the benchmark's)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Write the files; return ``{"seed", "directory", "paths": [{name, kind, limits, ...}]}``."""
    files = write_suite(args.out, args.seed)
    paths = [{"name": p.name, "kind": p.kind, "limits": p.limits, "expect": p.expect,
              "file": str(f), "replay": f"toas plan {f} --limits {p.limits}"}
             for p, f in zip(generate_suite(args.seed), files)]
    return {"seed": args.seed, "directory": str(args.out), "paths": paths}
