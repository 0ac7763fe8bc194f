"""The ``toas`` command line: one module per sub-command.

Each sub-command module ``toas_planner.cli.<name>_cmd`` defines
``register(subparsers)``, which adds its parser and sets ``handler`` to a
function ``handler(args) -> dict | Failed | int | None``. A returned dict is
the command's report: printed as exactly one JSON object with ``--json``,
else as ``key: value`` lines. A :class:`~toas_planner.cli.errors.Failed`
report (a plan the planner refused, a goal that did not succeed) is
printed the same way, its reasons go to stderr and the exit code is 1. Bad
input raises :class:`CliError` or ``ValueError`` and becomes one line on
stderr with exit code 2, never a traceback (the codes:
:mod:`toas_planner.cli.errors`).
"""

import argparse
import importlib
import json
import sys
from collections.abc import Sequence
from typing import Any, NoReturn, TextIO

from toas_planner.cli.errors import EXIT_FAILED, EXIT_OK, EXIT_USAGE, CliError, Failed

#: Sub-command modules, in the order ``toas --help`` lists them.
COMMANDS = ("path", "plan", "compare", "suite", "bench", "demo", "execute", "report", "live",
            "bag")


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line, exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """Return the ``toas`` argument parser with every sub-command."""
    parser = _Parser(prog="toas", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND",
                                       parser_class=_Parser)
    subparsers.required = True
    for name in COMMANDS:
        module = importlib.import_module(f"toas_planner.cli.{name}_cmd")
        module.register(subparsers)
    return parser


def emit(report: dict[str, Any], as_json: bool, stream: TextIO | None = None) -> None:
    """Print a sub-command's report as one JSON object or as plain lines."""
    stream = sys.stdout if stream is None else stream
    if as_json:
        stream.write(json.dumps(report, sort_keys=False) + "\n")
        return
    for key, value in report.items():
        if isinstance(value, float):
            value = f"{value:.6g}"
        elif isinstance(value, (dict, list)):
            value = json.dumps(value)
        stream.write(f"{key}: {value}\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``toas`` command line; return the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        report = args.handler(args)
    except (CliError, ValueError, FileNotFoundError, IsADirectoryError) as exc:
        message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        sys.stderr.write(f"toas {args.command}: error: {message}\n")
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130
    if isinstance(report, int):
        return report
    if isinstance(report, Failed):
        emit(dict(report.report), getattr(args, "json", False))
        for reason in report.reasons:
            line = reason.replace("\n", " | ")  # one line per reason, as an error's
            sys.stderr.write(f"toas {args.command}: failed: {line}\n")
        return EXIT_FAILED
    if report is not None:
        emit(report, getattr(args, "json", False))
    return EXIT_OK


def console_main() -> None:
    """Entry point of the ``toas`` console script."""
    sys.exit(main())
