"""Exit codes of the sub-commands whose outcome can fail: ``plan``, ``compare``, ``execute``.

Found in a hostile-client test: ``toas plan`` exited 0 on a plan that
failed (``status: unreachable`` in its report, nothing on stderr), so a
script could not tell. A failed outcome now exits 1 (a usage error stays
2), the report still on stdout (one JSON object with ``--json``) and the
reason as one line on stderr.
"""

import json
from types import SimpleNamespace

import numpy as np
import pytest

from toas_planner.cli import compare_cmd, main, plan_cmd
from toas_planner.cli.errors import EXIT_FAILED, EXIT_OK, EXIT_USAGE, Failed
from toas_planner.planner.api import PlanResult, PlanStatus, plan_result
from toas_planner.planner.methods import METHODS

#: A line 3 m beyond the arm's reach: its plan fails at the first IK sample.
FAR_PATH = """name: far
degree: 1
knots: [0.0, 0.0, 1.0, 1.0]
weights: [1.0, 1.0]
control_points:
  - [3.0, 0.0, 1.0]
  - [3.0, 0.3, 1.0]
"""


@pytest.fixture
def far_path(tmp_path):
    path = tmp_path / "far.yaml"
    path.write_text(FAR_PATH)
    return path


def _planned(method, status=PlanStatus.SUCCESS, message=""):
    """A small result: ten samples of a rest-to-rest crawl, or none on failure."""
    if status is PlanStatus.UNREACHABLE:
        return PlanResult(status=status, method=method, message=message)
    t = np.arange(10) * 0.005
    q = np.zeros((10, 9))
    return plan_result(status=status, method=method, message=message, t=t, s=t, sd=t, sdd=t,
                       q=q, qd=q, qdd=q, duration=float(t[-1]), segments=1)


def test_a_plan_that_fails_exits_1_with_its_report_and_reason(far_path, capsys):
    code = main(["plan", str(far_path), "--method", "bla", "--json"])
    captured = capsys.readouterr()
    assert code == EXIT_FAILED, captured
    report = json.loads(captured.out)  # the report as on success: one JSON object
    assert report["status"] == "unreachable" and report["samples"] == 0
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0] == f"toas plan: failed: unreachable: {report['message']}"
    assert lines[0].startswith("toas plan: failed: unreachable: path not trackable at s = ")
    # Plain text: the same exit code and line.
    assert main(["plan", str(far_path), "--method", "bla"]) == EXIT_FAILED
    captured = capsys.readouterr()
    assert "status: unreachable" in captured.out.splitlines()
    assert captured.err.splitlines() == lines


def test_a_failed_plan_with_out_says_nothing_was_written(far_path, tmp_path, capsys):
    out = tmp_path / "q.csv"
    code = main(["plan", str(far_path), "--method", "bla", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == EXIT_FAILED, captured
    assert not out.exists()
    assert captured.err.rstrip().endswith(f"(no trajectory: {out} not written)"), captured.err


def test_a_baseline_over_its_limits_fails_and_its_samples_are_written(tmp_path, monkeypatch,
                                                                      capsys):
    monkeypatch.setattr(plan_cmd, "plan", lambda request: _planned(
        request.method, PlanStatus.LIMITS_VIOLATED, "velocity limit of joint joint1 exceeded"))
    out = tmp_path / "q.csv"
    code = main(["plan", "diamond", "--method", "tss", "--out", str(out), "--json"])
    captured = capsys.readouterr()
    assert code == EXIT_FAILED
    assert json.loads(captured.out)["status"] == "limits_violated"
    assert captured.err == ("toas plan: failed: limits_violated: velocity limit of joint "
                            f"joint1 exceeded (its samples written to {out} for review: not "
                            "within the limits)\n")
    assert len(out.read_text().splitlines()) == 11  # header + 10 samples, for review


def test_a_plan_that_succeeds_exits_0_with_nothing_on_stderr(monkeypatch, capsys):
    monkeypatch.setattr(plan_cmd, "plan", lambda request: _planned(request.method))
    assert main(["plan", "diamond", "--json"]) == EXIT_OK
    captured = capsys.readouterr()
    assert json.loads(captured.out)["status"] == "success" and captured.err == ""


def test_compare_fails_when_an_executable_method_does_not_plan(monkeypatch, capsys):
    def fake_plan(request):
        if request.method == "toas":
            return _planned("toas", PlanStatus.UNREACHABLE, "path not trackable at s = 0.1 m")
        return _planned(request.method)

    monkeypatch.setattr(compare_cmd, "plan", fake_plan)
    code = main(["compare", "diamond", "--json"])
    captured = capsys.readouterr()
    assert code == EXIT_FAILED
    report = json.loads(captured.out)
    assert report["methods"]["toas"]["status"] == "unreachable"
    assert captured.err == ("toas compare: failed: toas: unreachable: path not trackable at "
                            "s = 0.1 m\n")


def test_compare_of_baselines_over_their_limits_succeeds(monkeypatch, capsys):
    # The paper's comparison: TMP, TSS and TOPP-RA break the limits there
    # (README); that is what it shows, not a failure of the command.
    baselines = [name for name, s in METHODS.items() if not s.feasible_by_construction]
    assert baselines

    def fake_plan(request):
        if request.method in baselines:
            return _planned(request.method, PlanStatus.LIMITS_VIOLATED, "a limit exceeded")
        return _planned(request.method)

    monkeypatch.setattr(compare_cmd, "plan", fake_plan)
    assert main(["compare", "diamond", "--json"]) == EXIT_OK
    captured = capsys.readouterr()
    assert json.loads(captured.out)["methods"][baselines[0]]["status"] == "limits_violated"
    assert captured.err == ""


@pytest.mark.parametrize("status", ["ABORTED", "PLANNING_FAILED", "CANCELED"])
def test_execute_that_does_not_succeed_exits_1_with_the_message_on_stderr(monkeypatch, capsys,
                                                                          status):
    from toas_planner.ros import execute_client

    result = SimpleNamespace(message="halted: the stream ended at once (~/halt)",
                             planned_duration=6.15, execution_time=2.0, arc_length=0.4,
                             path_length=1.38, max_path_deviation=4e-4,
                             max_tracking_error=1.6e-3, lateness_p99_ms=3.9, bag="/b")
    monkeypatch.setattr(execute_client, "execute_standalone", lambda goal, **kwargs:
                        execute_client.ExecuteOutcome(result, (), status))
    code = main(["execute", "diamond", "--json"])
    captured = capsys.readouterr()
    assert code == EXIT_FAILED
    report = json.loads(captured.out)
    assert report["status"] == status and report["message"] == result.message
    assert captured.err.splitlines()[-1] == \
        f"toas execute: failed: {status}: halted: the stream ended at once (~/halt)"
    # SUCCEEDED: exit 0, the report alone.
    monkeypatch.setattr(execute_client, "execute_standalone", lambda goal, **kwargs:
                        execute_client.ExecuteOutcome(result, (), "SUCCEEDED"))
    assert main(["execute", "diamond", "--json"]) == EXIT_OK
    assert "failed" not in capsys.readouterr().err


def test_a_rejected_goal_exits_1_with_the_reason(monkeypatch, capsys):
    from toas_planner.ros import execute_client

    monkeypatch.setattr(execute_client, "execute_standalone", lambda goal, **kwargs:
                        execute_client.ExecuteOutcome(None, (), "REJECTED", accepted=False))
    assert main(["execute", "diamond", "--json"]) == EXIT_FAILED
    captured = capsys.readouterr()
    assert json.loads(captured.out)["status"] == "REJECTED"
    assert captured.err.splitlines()[-1] == ("toas execute: failed: REJECTED: goal rejected: "
                                             "an execution is running (preemption: reject)")


def test_a_usage_error_stays_exit_2(capsys):
    assert main(["plan", "no_such_path_anywhere"]) == EXIT_USAGE
    assert capsys.readouterr().err.startswith("toas plan: error: ")


def test_a_failure_has_a_reason():
    with pytest.raises(ValueError, match="reasons"):
        Failed({}, ())
