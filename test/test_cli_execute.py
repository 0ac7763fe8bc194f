"""``toas execute``: arguments, progress bar and report (the run: test_execute_action)."""

import math
from types import SimpleNamespace

from toas_planner.cli import build_parser
from toas_planner.cli.execute_cmd import BAR_WIDTH, progress_line, result_report


def _feedback(**fields):
    base = dict(fraction=0.5, arc_length=0.69, path_length=1.38, time_from_start=3.0,
                time_remaining=3.1, path_deviation=2.5e-4, speed_scale=0.3, segment=2)
    return SimpleNamespace(**{**base, **fields})


def test_execute_arguments_parse():
    args = build_parser().parse_args(["execute", "diamond", "--speed-scale", "0.5",
                                      "--v-max", "0.1", "--json"])
    assert (args.path, args.speed_scale, args.v_max, args.a_max, args.json) == \
        ("diamond", 0.5, 0.1, 0.0, True)


def test_progress_line_shows_fraction_remaining_and_deviation():
    line = progress_line(_feedback())
    assert line.count("#") == BAR_WIDTH // 2 and "50.0 %" in line
    assert "remaining   3.10 s" in line and "deviation  0.250 mm" in line
    assert "scale 0.30" in line and "segment 2" in line
    # During the approach move there is no path deviation yet.
    assert "n/a" in progress_line(_feedback(path_deviation=math.nan, fraction=0.0))
    assert progress_line(_feedback(fraction=1.0)).count("#") == BAR_WIDTH


def test_result_report_has_every_figure():
    result = SimpleNamespace(message="succeeded", planned_duration=6.15, execution_time=6.2,
                             arc_length=1.38, path_length=1.38, max_path_deviation=4e-4,
                             max_tracking_error=1.6e-3, lateness_p99_ms=3.9, bag="/b")
    report = result_report(SimpleNamespace(result=result, status="SUCCEEDED",
                                           feedback=(1, 2, 3)))
    assert report["status"] == "SUCCEEDED" and report["feedback_messages"] == 3
    assert report["max_tracking_error_m"] == 1.6e-3 and report["bag"] == "/b"
