"""TOAS, BLA and the baselines on suites of seeds the planner was never tuned on.

The path-suite benchmark plans one seeded suite (seed 20261214), and the
tests plan it and seed 7; every planning change has been measured on those
two, so they are no longer unseen. This benchmark plans the same kinds of
paths generated from :data:`SEEDS` (:func:`toas_planner.path.suite.generate_suite`),
which no planning change was measured on when they were chosen, with every
method in :data:`METHODS`: per seed, how
many paths each method passes (``path_suite``'s rule: a method within the
limits by construction plans within every limit, a comparison such as TSS
plans, within the limits or not; on a path the generator marks unreachable,
each fails as unreachable), the failures with their messages, TOAS's and
BLA's most repair iterations of one plan and where, and the paths where TOAS
is slower than BLA. The plans run as the path suite's first pass runs them
(:func:`toas_planner.benchmarks.path_suite.run`, ``jobs`` workers side by
side, no timing pass), so the CPU figures are of plans beside each other.

Run before seeds 1001-1010 were added (session 29, eight other fresh seeds,
101-808): TOAS planned all 496 plannable paths within every limit, one of
them with 5 repair iterations (near_cusp_02 of seed 606); BLA failed 4 with
its repairs used up. With BLA's dense re-check testing the speed too (see
:func:`toas_planner.planner.bla._dense_speed_ok`) it planned all 496, and
TOAS's 512 plans kept their durations. Session 30 planned toas_paper, TSS,
TMP and TOPP-RA on four more (2001-2004): TSS failed 2 of 256 paths as
infeasible, its closed-form profile failing its own check by rounding
(:func:`toas_planner.scurve.symmetric._without_rounding_blocks`), which is
why those methods are planned here too. Seeds 1001-1010 were this
benchmark's from session 29 to 30; two of their paths needed 4 repair
iterations, which led to the deep stage of TOAS's back-off search
(:data:`toas_planner.planner.repair.BACKOFF_DEEP_LADDER`, session 31,
checked on ten more seeds, 3001-3010), so they are seen too. Those seeds
are all seen now; :data:`SEEDS` are others.
"""

from collections.abc import Sequence
from typing import Any

from toas_planner.benchmarks import path_suite

TITLE = ("Hold-out suites: TOAS, BLA, toas_paper, TSS and TMP on path-suite seeds no change "
         "was tuned on")

#: Suite seeds planned (not 20261214 or 7, nor those of sessions 29-31's checks).
SEEDS = tuple(range(4001, 4011))

#: Methods planned: TOAS and BLA first (the per-seed table), then the others.
#: Not the optimum (minutes per path) nor TOPP-RA (a wrapper of the toppra
#: library, which costs a plan as much as TOAS: the benchmark's time would
#: double; session 30 planned it on seeds 2001-2004, 256 of 256 passed).
METHODS = ("toas", "bla", "toas_paper", "tss", "tmp")

#: Repair iterations of one plan that issue 11 allows TOAS.
MAX_TOAS_REPAIRS = 3


def run(jobs: int = 1, seeds: Sequence[int] = SEEDS) -> dict[str, Any]:
    """Plan every path of every seed's suite with every method of :data:`METHODS`.

    Parameters
    ----------
    jobs : int, optional
        Worker processes planning side by side.
    seeds : sequence of int, optional
        Suite seeds (default :data:`SEEDS`).

    Returns
    -------
    dict
        ``seeds``, ``jobs``, ``per_seed`` (seed -> :func:`summarize_seed`
        of its suite) and ``total`` (:func:`total`).
    """
    per_seed = {}
    for seed in seeds:
        result = path_suite.run(seed=int(seed), jobs=jobs, methods=METHODS, timing_repeats=0,
                                log=None)
        per_seed[str(seed)] = summarize_seed(result["paths"])
    return {"seeds": [int(s) for s in seeds], "jobs": jobs, "per_seed": per_seed,
            "total": total(per_seed)}


def summarize_seed(paths: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Return one suite's figures from :func:`path_suite.run`'s per-path entries.

    Returns
    -------
    dict
        ``paths``, ``plannable``; per method (``methods``): ``passed``,
        ``of``, ``failed`` (``[name, status, message]``), ``most_repairs``
        and ``most_repairs_path`` (of one plan), ``cpu_p50_s``,
        ``cpu_p99_s``; ``toas_slower_than_bla`` (``[name, toas s, BLA s]``)
        and ``toas_over_repair_limit`` (names of the paths whose TOAS plan
        needed more than :data:`MAX_TOAS_REPAIRS` repair iterations).
    """
    summary = path_suite.summarize(paths, METHODS)
    methods: dict[str, Any] = {}
    for method in METHODS:
        s = summary["methods"][method]
        methods[method] = {
            "passed": s["passed"], "of": s["of"],
            "failed": [[name, paths[name][method]["status"],
                        str(paths[name][method].get("message", ""))[:200]]
                       for name in s["failed"]],
            "most_repairs": s["max_piece_repairs"],
            "most_repairs_path": s["max_piece_repairs_path"],
            "cpu_p50_s": s["planning_cpu_p50_s"], "cpu_p99_s": s["planning_cpu_p99_s"]}
    over = sorted(name for name, e in paths.items()
                  if e["expect"] == "plan" and "toas" in e
                  and path_suite.piece_repairs(e["toas"]) > MAX_TOAS_REPAIRS)
    return {"paths": summary["paths"], "plannable": summary["plannable"], "methods": methods,
            "toas_slower_than_bla": [[name, paths[name]["toas"]["duration_s"],
                                      paths[name]["bla"]["duration_s"]]
                                     for name in summary["toas_slower_than_bla"]],
            "toas_over_repair_limit": over}


def total(per_seed: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Return the seeds' counts summed: paths, and per method passed and of."""
    return {"paths": sum(s["paths"] for s in per_seed.values()),
            "plannable": sum(s["plannable"] for s in per_seed.values()),
            "methods": {m: {"passed": sum(s["methods"][m]["passed"] for s in per_seed.values()),
                            "of": sum(s["methods"][m]["of"] for s in per_seed.values())}
                        for m in METHODS},
            "toas_slower_than_bla": sum(len(s["toas_slower_than_bla"])
                                        for s in per_seed.values()),
            "toas_over_repair_limit": sum(len(s["toas_over_repair_limit"])
                                          for s in per_seed.values())}


def markdown(result: dict[str, Any]) -> list[str]:
    """Return markdown lines: one row per seed, the totals, then every failure by name."""
    def fmt(value: float | None) -> str:
        return "-" if value is None else f"{value:.2f}"

    def most(figures: dict[str, Any]) -> str:
        # (No repairs anywhere: no path to name.)
        count = figures["most_repairs"]
        return str(count or 0) + (f" ({figures['most_repairs_path']})" if count else "")

    others = METHODS[2:]
    lines = ["| seed | paths | toas passed | BLA passed | " + " / ".join(others)
             + " passed | toas most repairs (one plan) "
             "| BLA most repairs | toas slower than BLA | toas CPU p50 / p99 (s) "
             "| BLA CPU p50 / p99 (s) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    notes = []
    for seed, s in result["per_seed"].items():
        t, b = s["methods"]["toas"], s["methods"]["bla"]
        rest = " / ".join(f"{s['methods'][m]['passed']}/{s['methods'][m]['of']}" for m in others)
        lines.append(
            f"| {seed} | {s['paths']} | {t['passed']}/{t['of']} | {b['passed']}/{b['of']} | "
            f"{rest} | {most(t)} | {most(b)} | "
            f"{len(s['toas_slower_than_bla'])} | {fmt(t['cpu_p50_s'])} / {fmt(t['cpu_p99_s'])} "
            f"| {fmt(b['cpu_p50_s'])} / {fmt(b['cpu_p99_s'])} |")
        for method in METHODS:
            for name, status, message in s["methods"][method]["failed"]:
                notes.append(f"- seed {seed} {name}: {method} {status}: {message}")
        for name, toas, bla in s["toas_slower_than_bla"]:
            notes.append(f"- seed {seed} {name}: toas {toas} s slower than BLA {bla} s")
        for name in s["toas_over_repair_limit"]:
            notes.append(f"- seed {seed} {name}: toas needed more than {MAX_TOAS_REPAIRS} "
                         "repair iterations in one plan")
    tot = result["total"]
    t, b = tot["methods"]["toas"], tot["methods"]["bla"]
    rest = ", ".join(f"{m} {tot['methods'][m]['passed']}/{tot['methods'][m]['of']}"
                     for m in others)
    lines += ["", f"Seeds {', '.join(str(s) for s in result['seeds'])}: {tot['paths']} paths "
              f"({tot['plannable']} plannable); toas passed {t['passed']}/{t['of']}, BLA "
              f"{b['passed']}/{b['of']}, {rest}; TOAS slower than BLA on "
              f"{tot['toas_slower_than_bla']} path(s); TOAS over {MAX_TOAS_REPAIRS} repair "
              f"iterations on {tot['toas_over_repair_limit']} path(s). CPU of plans "
              f"{result.get('jobs', 1)} side by side (no timing pass)."]
    if notes:
        lines += [""] + notes
    return lines
