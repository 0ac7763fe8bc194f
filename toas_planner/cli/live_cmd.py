"""``toas live [--port N]``: watch the running system in Foxglove (WebSocket, 127.0.0.1 only)."""

import argparse

from toas_planner.cli.errors import CliError, Subparsers


def register(subparsers: Subparsers) -> None:
    """Add the ``live`` sub-command to ``subparsers``."""
    parser = subparsers.add_parser(
        "live", help="Foxglove live view of the running system (ws://127.0.0.1:PORT)",
        description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=8765,
                        help="TCP port of the WebSocket server on 127.0.0.1 (0 = any free "
                             "port; default 8765)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run the ``toas_live`` node until Ctrl-C; return its exit code."""
    if not 0 <= args.port <= 65535:
        raise CliError(f"--port must be in [0, 65535], got {args.port}")
    from toas_planner.ros.live_view import main

    return main(["toas_live", "--ros-args", "-p", f"port:={args.port}"])
