"""``toas demo``: its node-parameter overrides (the run itself: test_system.py)."""

import pytest

from toas_planner.cli import build_parser
from toas_planner.cli.demo_cmd import _node_params
from toas_planner.cli.errors import CliError


def test_demo_passes_parameter_overrides_to_each_node():
    args = build_parser().parse_args([
        "demo", "--bridge-param", "watchdog_timeout_s:=2.0",
        "--planner-param", "planning_timeout:=30.0", "--planner-param", "woa.seed:=3"])
    assert args.bridge_param == ["watchdog_timeout_s:=2.0"]
    assert _node_params("--planner-param", args.planner_param) == \
        ["planning_timeout:=30.0", "woa.seed:=3"]


@pytest.mark.parametrize("item", ["planning_timeout", "planning_timeout:=", ":=3",
                                  "planning timeout:=3", "a;b:=1"])
def test_a_malformed_override_names_its_option(item):
    with pytest.raises(CliError, match=r"--planner-param must be NAME:=VALUE"):
        _node_params("--planner-param", [item])
