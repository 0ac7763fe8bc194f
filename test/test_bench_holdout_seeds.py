"""The hold-out benchmark's per-seed summary and report (its suites: make bench only)."""

from toas_planner.benchmarks import holdout_seeds


def _entry(status="success", duration=1.0, repairs=0, message="", passed=None):
    # (passed as path_suite.run records it: on an unreachable path, failing so passes.)
    return {"status": status, "duration_s": duration, "violations": 0,
            "planning_time_s": 0.2, "planning_cpu_s": 0.1, "repair_iterations": repairs,
            "max_piece_repair_iterations": repairs, "message": message,
            "passed": status == "success" if passed is None else passed}


def _path(expect="plan", **methods):
    entry = {"kind": "random", "limits": "simulation", "expect": expect, "control_points": 8,
             "length_m": 0.5}
    entry.update(methods)
    return entry


def _others(**changed):
    # toas_paper, TSS and TMP as path_suite.run records them: a comparison
    # returned as limits_violated passes.
    entries = {"toas_paper": _entry(duration=1.4),
               "tss": _entry(status="limits_violated", duration=1.1, passed=True),
               "tmp": _entry(status="limits_violated", duration=0.9, passed=True)}
    entries.update(changed)
    return entries


def _paths():
    unreachable = _entry(status="unreachable", duration=None, passed=True)
    return {
        "a": _path(toas=_entry(duration=1.2, repairs=5), bla=_entry(duration=1.5, repairs=9),
                   **_others()),
        "b": _path(toas=_entry(duration=3.3), bla=_entry(duration=3.1), **_others()),
        "c": _path(toas=_entry(), bla=_entry(status="infeasible", duration=None,
                                             message="no feasible trajectory"),
                   **_others(tss=_entry(status="infeasible", duration=None,
                                        message="closed-form TSS profile failed"))),
        "u": _path("unreachable", toas=unreachable,
                   bla=_entry(status="success", duration=2.0, passed=False),
                   **{m: unreachable for m in ("toas_paper", "tss", "tmp")}),
    }


def test_a_seed_summary_lists_failures_repairs_and_slower_than_bla_by_name():
    paths = _paths()
    s = holdout_seeds.summarize_seed(paths)
    toas, bla = s["methods"]["toas"], s["methods"]["bla"]
    assert (s["paths"], s["plannable"]) == (4, 3)
    assert (toas["passed"], toas["of"], toas["failed"]) == (4, 4, [])
    assert (bla["passed"], bla["of"]) == (2, 4)
    assert [f[:2] for f in bla["failed"]] == [["c", "infeasible"], ["u", "success"]]
    assert (toas["most_repairs"], toas["most_repairs_path"]) == (5, "a")
    assert s["toas_slower_than_bla"] == [["b", 3.3, 3.1]]
    assert s["toas_over_repair_limit"] == ["a"]
    assert (s["methods"]["tss"]["passed"], s["methods"]["tss"]["of"]) == (3, 4)
    assert [f[:2] for f in s["methods"]["tss"]["failed"]] == [["c", "infeasible"]]
    assert s["methods"]["tmp"]["passed"] == s["methods"]["toas_paper"]["passed"] == 4


def test_the_report_sums_the_seeds_and_names_every_failure():
    paths = _paths()
    per_seed = {"11": holdout_seeds.summarize_seed(paths),
                "12": holdout_seeds.summarize_seed({"b": paths["b"]})}
    result = {"seeds": [11, 12], "jobs": 2, "per_seed": per_seed,
              "total": holdout_seeds.total(per_seed)}
    assert result["total"]["methods"]["bla"] == {"passed": 3, "of": 5}
    assert result["total"]["toas_slower_than_bla"] == 2
    lines = holdout_seeds.markdown(result)
    assert any("toas_paper / tss / tmp passed" in line for line in lines[:1])
    assert any(line.startswith("| 11 | 4 | 4/4 | 2/4 | 4/4 / 3/4 / 4/4 | 5 (a) | 9 (a) | 1 |")
               for line in lines)
    assert any(line.startswith("| 12 | 1 | 1/1 | 1/1 | 1/1 / 1/1 / 1/1 | 0 | 0 | 1 |")
               for line in lines)
    assert any("CPU of plans 2 side by side" in line for line in lines)
    assert any("toas passed 5/5, BLA 3/5, toas_paper 5/5, tss 4/5, tmp 5/5; "
               "TOAS slower than BLA on 2 path(s)" in line for line in lines)
    assert "- seed 11 c: tss infeasible: closed-form TSS profile failed" in lines
    assert "- seed 11 c: bla infeasible: no feasible trajectory" in lines
    assert "- seed 12 b: toas 3.3 s slower than BLA 3.1 s" in lines
    assert "- seed 11 a: toas needed more than 3 repair iterations in one plan" in lines


def test_the_hold_out_seeds_are_neither_the_suites_tuned_on_nor_the_sessions_checks():
    from toas_planner.path.suite import DEFAULT_SEED

    # Session 29's eight fresh seeds, session 30's four; the benchmark's own
    # until session 31 (1001-1010) and that session's check (3001-3010).
    seen = ({DEFAULT_SEED, 7, 101, 202, 303, 404, 505, 606, 707, 808, 2001, 2002, 2003, 2004}
            | set(range(1001, 1011)) | set(range(3001, 3011)))
    assert holdout_seeds.SEEDS and not seen & set(holdout_seeds.SEEDS)
