"""The path-suite benchmark: its summary and its worker pool (the full suite: make bench only)."""

import math

import pytest
from toas_planner.benchmarks import path_suite


def _entry(status="success", duration=1.0, cpu=0.1, repairs=0, violations=0):
    return {"status": status, "duration_s": duration, "violations": violations,
            "planning_time_s": 2 * cpu, "planning_cpu_s": cpu, "repair_iterations": repairs,
            "passed": status == "success" and violations == 0}


def _path(length, expect="plan", **methods):
    entry = {"kind": "random", "limits": "simulation", "expect": expect, "control_points": 8,
             "length_m": length}
    entry.update(methods)
    toas, opt = entry["toas"], entry["optimal"]
    entry["toas_over_optimal"] = (toas["duration_s"] / opt["duration_s"]
                                  if toas["passed"] and opt["passed"] else None)
    entry["optimal_over_toppra"] = None
    return entry


def test_summary_counts_ratios_repairs_and_slower_than_bla_from_the_entries():
    paths = {
        "a": _path(0.5, toas=_entry(duration=1.2, cpu=0.2, repairs=2),
                   optimal=_entry(duration=1.0), bla=_entry(duration=1.5)),
        "b": _path(6.0, toas=_entry(duration=3.3, cpu=6.0),
                   optimal=_entry(duration=3.0), bla=_entry(duration=3.1)),
        "c": _path(0.0005, toas=_entry(duration=0.2, cpu=0.05),
                   optimal=_entry(duration=0.2), bla=_entry(duration=0.2)),
        "d": _path(0.3, toas=_entry(status="infeasible", duration=None),
                   optimal=_entry(duration=2.0), bla=_entry(duration=2.5)),
    }
    s = path_suite.summarize(paths, methods=("toas", "optimal", "bla"))
    toas = s["methods"]["toas"]
    assert (toas["passed"], toas["of"], toas["failed"]) == (3, 4, ["d"])
    assert toas["max_repairs"] == 2 and toas["max_repairs_path"] == "a"
    # Seconds per metre: short paths 0.1-1 m only (the 0.5 mm path is left out).
    assert toas["short_paths"] == 2 and toas["long_paths"] == 1
    assert math.isclose(toas["cpu_s_per_m_long"], 1.0)
    ratios = s["toas_over_optimal"]
    assert ratios["paths"] == 3 and ratios["worst_paths"][:2] == ["a", "b"]
    assert math.isclose(ratios["worst"], 1.2) and math.isclose(ratios["best"], 1.0)
    assert s["toas_slower_than_bla"] == ["b"]
    assert s["toas_faster_than_optimal"] == []
    lines = path_suite.markdown({"seed": 1, "jobs": 1, "paths": paths, "summary": s})
    assert any(line.startswith("| toas | 3/4 | 75.0 %") for line in lines)
    assert any("TOAS slower than BLA on 1 path(s) (b)" in line for line in lines)


def test_timing_pass_medians_replace_the_first_pass_times_and_a_changed_trajectory_is_listed():
    first = _entry(cpu=0.5)
    first["trajectory_sha256"] = "aa"
    runs = [dict(_entry(cpu=c), trajectory_sha256="aa") for c in (0.3, 0.1, 0.2)]
    path_suite._apply_timing(first, runs)
    assert first["planning_cpu_s"] == 0.2 and first["side_by_side_cpu_s"] == 0.5
    assert first["timing_cpu_s"] == [0.3, 0.1, 0.2] and first["deterministic"] is True
    other = _entry(cpu=0.5)
    other["trajectory_sha256"] = "aa"
    path_suite._apply_timing(other, [dict(_entry(cpu=0.4), trajectory_sha256="bb")])
    assert other["deterministic"] is False
    # A worker that died in one repeat: the medians of the others, listed apart.
    died = _entry(cpu=0.5)
    died["trajectory_sha256"] = "aa"
    dead = {"status": "error", "planning_time_s": float("nan"), "planning_cpu_s": float("nan"),
            "message": "worker: BrokenProcessPool: gone"}
    path_suite._apply_timing(died, [dict(_entry(cpu=0.3), trajectory_sha256="aa"), dead])
    assert died["planning_cpu_s"] == 0.3 and died["deterministic"] is True
    assert died["timing_errors"] == ["worker: BrokenProcessPool: gone"]
    paths = {"a": _path(0.5, toas=first, optimal=_entry()),
             "b": _path(0.4, toas=other, optimal=_entry())}
    s = path_suite.summarize(paths, methods=("toas", "optimal"))
    assert s["nondeterministic"] == ["b/toas"]
    toas = s["methods"]["toas"]
    assert toas["planning_cpu_p50_s"] == pytest.approx(0.3)  # medians 0.2 and 0.4
    assert toas["side_by_side_cpu_p50_s"] == pytest.approx(0.5)
    assert "side_by_side_cpu_p50_s" not in s["methods"]["optimal"]
    lines = path_suite.markdown({"seed": 1, "jobs": 2, "timing_repeats": 3, "paths": paths,
                                 "summary": s})
    assert "medians of 3 plans one at a time" in lines[0]
    assert "0.50/0.50 s (toas)" in lines[0] and "OTHER TRAJECTORY on repeat: b/toas" in lines[0]


def test_bad_jobs_and_methods_are_refused_by_name():
    with pytest.raises(ValueError, match="jobs"):
        path_suite.run(names=["tiny_03"], jobs=0, log=None)
    with pytest.raises(ValueError, match="methods"):
        path_suite.run(names=["tiny_03"], methods=("nosuch",), log=None)
    with pytest.raises(ValueError, match="timing_repeats"):
        path_suite.run(names=["tiny_03"], timing_repeats=-1, log=None)


@pytest.mark.parametrize("method, status, violations, passed", [
    ("tss", "limits_violated", 12, True), ("tmp", "limits_violated", 3, True),
    ("toppra", "limits_violated", 1, True), ("tss", "success", 0, True),
    ("tss", "infeasible", 0, False), ("toppra", "infeasible", 0, False),
    ("toas_paper", "limits_violated", 2, False), ("bla", "limits_violated", 1, False),
    ("toas", "success", 0, True), ("optimal", "infeasible", 0, False)])
def test_a_comparison_passes_with_violations_and_a_method_within_the_limits_does_not(
        method, status, violations, passed):
    # Which is which comes from the method registry (feasible_by_construction).
    from types import SimpleNamespace

    path = SimpleNamespace(expect="plan")
    assert path_suite._passed(path, {"status": status, "violations": violations},
                              method) is passed
    unreachable = SimpleNamespace(expect="unreachable")
    assert path_suite._passed(unreachable, {"status": "unreachable", "violations": 0}, method)
    assert not path_suite._passed(unreachable, {"status": status, "violations": 0}, method)


def test_any_registered_method_runs_on_the_suite():
    result = path_suite.run(names=["tiny_03"], methods=("tss", "toas_paper"), log=None,
                            timing_repeats=0)
    entry = result["paths"]["tiny_03"]
    assert entry["tss"]["status"] in ("success", "limits_violated")
    assert entry["tss"]["passed"] and entry["toas_paper"]["passed"]
    assert entry["toas_paper"]["status"] == "success"


@pytest.mark.system  # spawns worker processes
def test_worker_processes_give_the_same_plans_as_one_process():
    # Spawned workers regenerate the seeded suite; statuses and durations must
    # not depend on where a plan ran.
    # The timing pass (two) plans each again in a third, spawned process.
    kwargs = dict(names=["tiny_03", "line_00"], methods=("bla",), log=None)
    one = path_suite.run(jobs=1, timing_repeats=0, **kwargs)
    two = path_suite.run(jobs=2, timing_repeats=2, **kwargs)
    assert two["jobs"] == 2 and two["timing_repeats"] == 2
    for name in ("tiny_03", "line_00"):
        a, b = one["paths"][name]["bla"], two["paths"][name]["bla"]
        assert a["status"] == b["status"] == "success"
        assert a["duration_s"] == b["duration_s"] and a["violations"] == b["violations"] == 0
        assert a["trajectory_sha256"] == b["trajectory_sha256"]
        assert "timing_cpu_s" not in a and len(b["timing_cpu_s"]) == 2
        assert b["deterministic"] is True and b["side_by_side_cpu_s"] > 0
        assert b["planning_cpu_s"] == pytest.approx(sum(b["timing_cpu_s"]) / 2)
    assert two["summary"]["nondeterministic"] == []
    assert "side_by_side_cpu_p50_s" in two["summary"]["methods"]["bla"]


def test_most_repairs_of_one_piece_is_reported_beside_the_sum_over_pieces():
    a = _entry(repairs=5)
    a["max_piece_repair_iterations"] = 2  # a polyline: five repairs over its pieces
    b = _entry(repairs=3)
    b["max_piece_repair_iterations"] = 3
    paths = {"a": _path(0.5, toas=a, optimal=_entry()), "b": _path(0.4, toas=b, optimal=_entry())}
    s = path_suite.summarize(paths, methods=("toas", "optimal"))
    toas = s["methods"]["toas"]
    assert (toas["max_repairs"], toas["max_repairs_path"]) == (5, "a")
    assert (toas["max_piece_repairs"], toas["max_piece_repairs_path"]) == (3, "b")
    lines = path_suite.markdown({"seed": 1, "jobs": 1, "paths": paths, "summary": s})
    assert any("| 5 (a); one piece 3 (b) |" in line for line in lines)
