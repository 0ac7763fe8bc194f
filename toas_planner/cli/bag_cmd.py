"""``toas bag reindex DIR``: rebuild a bag directory's metadata.yaml from its MCAP."""

import argparse
from typing import Any

from toas_planner.bags.metadata import reindex
from toas_planner.cli.errors import Subparsers


def register(subparsers: Subparsers) -> None:
    """Add the ``bag`` sub-command (with its ``reindex`` action) to ``subparsers``."""
    parser = subparsers.add_parser(
        "bag", help="repair a recorded bag directory",
        description=__doc__.splitlines()[0])
    actions = parser.add_subparsers(dest="action", metavar="ACTION",
                                    parser_class=type(parser))
    actions.required = True
    sub = actions.add_parser(
        "reindex", help="rebuild metadata.yaml (rosbag2 version 9) from the bag's MCAP",
        description="Rebuild DIR/metadata.yaml from DIR's one MCAP file (topics, types, "
                    "QoS, message counts, time range), e.g. after the directory was made "
                    "read-only while recording. An existing metadata.yaml is replaced.")
    sub.add_argument("bag_dir", metavar="DIR", help="bag directory with one .mcap file")
    sub.add_argument("--json", action="store_true", help="print one JSON object")
    sub.set_defaults(handler=run)


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Rebuild the metadata; return the report.

    Returns
    -------
    dict
        ``bag``, ``mcap``, ``replaced``, ``topics``, ``message_count``.
    """
    try:
        return reindex(args.bag_dir)
    except OSError as exc:  # a read-only or immutable directory
        raise ValueError(f"cannot write {args.bag_dir}/metadata.yaml: "
                         f"{exc.strerror or exc}") from None
