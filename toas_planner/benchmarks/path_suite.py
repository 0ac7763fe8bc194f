"""Every method on the generated path suite: success, duration against the optimum, planning time.

The suite is :func:`toas_planner.path.suite.generate_suite` (seeded). For
each path: the status and duration of TOAS, the jerk-limited optimum
(``optimal``), TOPP-RA (no jerk limit; comparison only) and BLA, the
ratios toas/optimal and optimal/TOPP-RA, and the planning time of each.
Success counts paths the generator expects to plan (``expect = plan``); on
the paths it marks unreachable a method succeeds by failing with status
``unreachable``.
"""

import sys
import time
import traceback

import numpy as np

from toas_planner.path.suite import DEFAULT_SEED, generate_suite
from toas_planner.planner.api import PlanRequest, plan

TITLE = "Path suite: every method on generated paths, TOAS against the jerk-limited optimum"

#: Methods run on every path.
METHODS = ("toas", "optimal", "toppra", "bla")

#: Methods that must succeed on every plannable path (TOPP-RA is a comparison).
REQUIRED = ("toas", "optimal", "bla")


def _run_one(path, method):
    start = time.perf_counter()
    try:
        result = plan(PlanRequest(curve=path.curve, method=method, limits=path.limits))
    except Exception as exc:  # reported, never hidden: a crash is a failure of the planner
        return {"status": "error", "duration_s": None, "violations": None,
                "planning_time_s": time.perf_counter() - start,
                "message": f"{type(exc).__name__}: {exc}"[:300],
                "traceback": traceback.format_exc(limit=3)[-600:]}
    traj, diag = result.trajectory, result.diagnostics
    return {"status": result.status.value,
            "duration_s": traj.duration if traj.n_samples else None,
            "violations": None if diag.verification is None else int(diag.violations),
            "planning_time_s": diag.planning_time,
            "segments": int(diag.segments),
            "rest_points": int(len(traj.rest_points_s)),
            "message": result.message[:300]}


def _passed(path, entry, method):
    if path.expect == "unreachable":
        return entry["status"] == "unreachable"
    if method == "toppra":
        return entry["status"] in ("success", "limits_violated")
    return entry["status"] == "success" and entry["violations"] == 0


def _percentile(values, q):
    return float(np.percentile(values, q)) if values else None


def run(seed=DEFAULT_SEED, names=None, log=sys.stderr):
    """Plan every suite path with every method.

    Parameters
    ----------
    seed : int, optional
        Suite seed.
    names : sequence of str, optional
        Only these suite paths (default all).
    log : file-like or None, optional
        Progress lines (one per path); default stderr.

    Returns
    -------
    dict
        ``seed``, ``paths`` (name -> kind, limits, expect, length, and per
        method the :func:`_run_one` entry) and ``summary``.
    """
    from toas_planner.path.arc_length import ArcLengthPath
    from toas_planner.path.split import split_curve

    suite = [p for p in generate_suite(seed) if names is None or p.name in names]
    paths = {}
    for path in suite:
        entry = {"kind": path.kind, "limits": path.limits, "expect": path.expect,
                 "control_points": int(path.curve.n_control_points),
                 "length_m": float(sum(ArcLengthPath(piece.curve).length
                                       for piece in split_curve(path.curve)))}
        for method in METHODS:
            entry[method] = _run_one(path, method)
            entry[method]["passed"] = _passed(path, entry[method], method)
        toas, opt, topp = (entry[m]["duration_s"] for m in ("toas", "optimal", "toppra"))
        ok = path.expect == "plan"
        entry["toas_over_optimal"] = (toas / opt if ok and toas and opt
                                      and entry["toas"]["passed"] and entry["optimal"]["passed"]
                                      else None)
        entry["optimal_over_toppra"] = (opt / topp if ok and opt and topp
                                        and entry["optimal"]["passed"] else None)
        paths[path.name] = entry
        if log is not None:
            log.write(f"path_suite: {path.name}: " + ", ".join(
                f"{m} {entry[m]['status']} {entry[m]['duration_s']}" for m in METHODS) + "\n")
            log.flush()
    return {"seed": seed, "paths": paths, "summary": summarize(paths)}


def summarize(paths):
    """Success rates, the toas/optimal distribution and planning-time percentiles."""
    summary = {"paths": len(paths),
               "plannable": sum(1 for e in paths.values() if e["expect"] == "plan"),
               "methods": {}}
    for method in METHODS:
        passed = [e[method]["passed"] for e in paths.values()]
        times = [e[method]["planning_time_s"] for e in paths.values()]
        summary["methods"][method] = {
            "passed": int(sum(passed)), "of": len(passed),
            "success_rate": float(np.mean(passed)) if passed else None,
            "failed": sorted(name for name, e in paths.items() if not e[method]["passed"]),
            "planning_time_p50_s": _percentile(times, 50),
            "planning_time_p99_s": _percentile(times, 99)}
    ratios = sorted(((e["toas_over_optimal"], name) for name, e in paths.items()
                     if e["toas_over_optimal"] is not None), reverse=True)
    values = [r for r, _ in ratios]
    summary["toas_over_optimal"] = {
        "paths": len(values), "median": _percentile(values, 50), "p90": _percentile(values, 90),
        "worst": values[0] if values else None, "best": values[-1] if values else None,
        "worst_paths": [name for _, name in ratios[:5]]}
    below = [name for name, e in paths.items()
             if e["toas_over_optimal"] is not None and e["toas_over_optimal"] < 1.0 - 0.005]
    summary["toas_faster_than_optimal"] = below
    return summary


def markdown(result):
    """Return markdown lines: the summary, then the worst five paths by toas/optimal."""
    s = result["summary"]
    lines = [f"Suite seed {result['seed']}: {s['paths']} paths ({s['plannable']} plannable, "
             f"the rest marked unreachable and expected to fail as such).", "",
             "| method | passed | success rate | planning time p50 (s) | p99 (s) | failed |",
             "|---|---|---|---|---|---|"]
    for method, m in s["methods"].items():
        failed = ", ".join(m["failed"][:8]) + (" ..." if len(m["failed"]) > 8 else "")
        lines.append(f"| {method} | {m['passed']}/{m['of']} | {100 * m['success_rate']:.1f} % "
                     f"| {m['planning_time_p50_s']:.2f} | {m['planning_time_p99_s']:.2f} "
                     f"| {failed or '-'} |")
    r = s["toas_over_optimal"]
    if r["paths"]:
        lines += ["", f"toas / optimal over {r['paths']} paths: median {r['median']:.3f}, "
                      f"p90 {r['p90']:.3f}, worst {r['worst']:.3f}, best {r['best']:.3f}.", ""]
    lines += ["| worst paths | kind | limits | length (m) | toas (s) | optimal (s) | TOPP-RA (s) "
              "| BLA (s) | toas/optimal | optimal/TOPP-RA |", "|---" * 10 + "|"]

    def fmt(value, digits=3):
        return "-" if value is None else f"{value:.{digits}f}"

    for name in r["worst_paths"]:
        e = result["paths"][name]
        lines.append(f"| {name} | {e['kind']} | {e['limits']} | {e['length_m']:.4g} | "
                     f"{fmt(e['toas']['duration_s'])} | {fmt(e['optimal']['duration_s'])} | "
                     f"{fmt(e['toppra']['duration_s'])} | {fmt(e['bla']['duration_s'])} | "
                     f"{fmt(e['toas_over_optimal'])} | {fmt(e['optimal_over_toppra'])} |")
    return lines
