"""Every method on the generated path suite: success, duration against the optimum, planning time.

The suite is :func:`toas_planner.path.suite.generate_suite` (seeded). For
each path: the status and duration of TOAS, the jerk-limited optimum
(``optimal``), TOPP-RA (no jerk limit; comparison only) and BLA, the
ratios toas/optimal and optimal/TOPP-RA, and the planning time of each.
Success counts paths the generator expects to plan (``expect = plan``); on
the paths it marks unreachable a method succeeds by failing with status
``unreachable``.

The (path, method) plans are independent, so ``jobs`` worker processes
plan them side by side (``toas bench --jobs N``). Each plan's CPU time
(``time.process_time`` in its worker, the whole ``plan()`` with IK) is
reported beside its wall time: on a machine shared with other work the
wall time measures the host as much as the planner, the CPU time less so
-- but not by much less. Planned side by side with another worker on the
2-core machine here, a TOAS plan's CPU time was 1.23 times (median over
the suite's paths; 0.6-2.2 times) its CPU time planned alone. So the
planning times of the timed methods (:data:`TIMED_METHODS`) are measured
in a second pass, one plan at a time in one worker process, every path
:data:`TIMING_REPEATS` times in turn (medians): that pass's CPU is the
``planning_cpu_s`` of the table, the first pass's is kept beside it as
``side_by_side_cpu_s``. Every repeat must return the first pass's
trajectory bit for bit (``trajectory_sha256``); any that does not is
listed as ``nondeterministic`` in the summary.
"""

import concurrent.futures
import hashlib
import multiprocessing
import resource
import sys
import time
import traceback
from collections.abc import Callable, Collection, Sequence
from typing import Any, TextIO

import numpy as np

from toas_planner.path.suite import DEFAULT_SEED, SuitePath, generate_suite
from toas_planner.planner.api import PlanRequest, PlanResult, plan
from toas_planner.planner.methods import METHODS as REGISTRY

TITLE = "Path suite: every method on generated paths, TOAS against the jerk-limited optimum"

#: Methods run on every path by default (:func:`run` takes any registered one).
METHODS = ("toas", "optimal", "toppra", "bla")

#: Address-space limit of a worker process (bytes): a runaway plan fails
#: with MemoryError in its worker instead of taking the machine.
WORKER_MEMORY_LIMIT = 6_000_000_000

#: Paths of SHORT_PATH_M (m) are "short" in the seconds-per-metre figure,
#: paths at least :data:`LONG_PATH_M` long are "long". The tiny paths
#: (1 mm and less) are left out of it: their fixed costs per plan divided
#: by a millimetre say nothing about growth with length.
SHORT_PATH_M = (0.1, 1.0)
LONG_PATH_M = 5.0

#: Planned once in every process before the measured plans, so that the
#: first measured plan does not pay one-off costs (compiling the numba
#: loops, loading the robot model and configuration).
WARM_UP_PATH = "line_00"


#: Methods whose planning time the table reports from the timing pass (one
#: plan at a time, medians of :data:`TIMING_REPEATS`); the others' (the
#: optimum: minutes per path; TOPP-RA: a comparison) from the first pass.
TIMED_METHODS = ("toas", "bla")

#: Plans of every (path, timed method) in the timing pass. Three: the CPU of
#: one plan moved by up to +-20 % between runs here (a 2-core virtual
#: machine); paths are taken in turn, so a slow stretch of the host spreads
#: over many paths instead of one path's repeats.
TIMING_REPEATS = 3


#: One plan's figures (:func:`_run_one`): status, duration_s, violations,
#: planning_time_s, planning_cpu_s, ... (JSON-serialisable).
Entry = dict[str, Any]


def _run_one(path: SuitePath, method: str) -> Entry:
    start, cpu_start = time.perf_counter(), time.process_time()
    try:
        result = plan(PlanRequest(curve=path.curve, method=method, limits=path.limits))
    except Exception as exc:  # reported, never hidden: a crash is a failure of the planner
        return {"status": "error", "duration_s": None, "violations": None,
                "planning_time_s": time.perf_counter() - start,
                "planning_cpu_s": time.process_time() - cpu_start,
                "message": f"{type(exc).__name__}: {exc}"[:300],
                "traceback": traceback.format_exc(limit=3)[-600:]}
    cpu = time.process_time() - cpu_start
    traj, diag = result.trajectory, result.diagnostics
    return {"status": result.status.value,
            "trajectory_sha256": _trajectory_digest(result),
            "duration_s": traj.duration if traj.n_samples else None,
            "violations": None if diag.verification is None else int(diag.violations),
            "planning_time_s": diag.planning_time,
            "planning_cpu_s": cpu,
            "repair_iterations": int(diag.repair_iterations),
            "max_piece_repair_iterations": int(diag.max_piece_repair_iterations),
            "segments": int(diag.segments),
            "rest_points": int(len(traj.rest_points_s)),
            "message": result.message[:300]}


def _trajectory_digest(result: PlanResult) -> str:
    """Return the sha256 of a plan's samples (t, s, sd, sdd, q, qd, qdd) and boundaries."""
    h = hashlib.sha256()
    traj, diag = result.trajectory, result.diagnostics
    for a in (traj.t, traj.s, traj.sd, traj.sdd, traj.q, traj.qd, traj.qdd,
              diag.segment_boundaries_s):
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    return h.hexdigest()


def _warm_up(seed: int) -> None:
    """Warm a worker up as the planner node's worker is, then plan one suite path.

    The compiled loops first (:func:`~toas_planner.planner.joint_constraint.warm_up`):
    which of them one plan reaches depends on the plan (a plan whose searches
    all find a profile never reaches the BLA fallback's loop, whose first
    compilation, without numba's on-disk cache, took ~13 s of a later path's
    planning time).

    Parameters
    ----------
    seed : int
        The suite's seed (the warm-up path is planned from that suite).
    """
    from toas_planner.planner.joint_constraint import warm_up

    warm_up()
    path = next(p for p in generate_suite(seed) if p.name == WARM_UP_PATH)
    plan(PlanRequest(curve=path.curve, method="toas", limits=path.limits))


def _start_worker(seed: int) -> None:
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    limit = WORKER_MEMORY_LIMIT if hard == resource.RLIM_INFINITY else min(
        hard, WORKER_MEMORY_LIMIT)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    _warm_up(seed)


def _run_by_name(seed: int, name: str, method: str) -> Entry:
    """Worker entry point: regenerate the (seeded) suite and plan one path."""
    path = next(p for p in generate_suite(seed) if p.name == name)
    return _run_one(path, method)


def _passed(path: SuitePath, entry: Entry, method: str) -> bool:
    """Whether ``method`` did on ``path`` what it is for.

    On a path the generator marks unreachable: failing as unreachable. On
    the others, a method whose plans are within the joint limits by
    construction (toas, toas_paper, BLA, the optimum) must succeed without
    a violation; the comparisons that are not (TSS, TMP, TOPP-RA) must
    plan, within the limits or returned as ``limits_violated``.
    """
    if path.expect == "unreachable":
        return entry["status"] == "unreachable"
    if not REGISTRY[method].feasible_by_construction:
        return entry["status"] in ("success", "limits_violated")
    return entry["status"] == "success" and entry["violations"] == 0


def piece_repairs(entry: dict[str, Any]) -> int:
    """Return the repair iterations of one plan of a method's entry (0 where none recorded).

    A path cut at corners is planned piece by piece: its entry's
    ``max_piece_repair_iterations`` is the most of one piece (entries from
    before it was recorded have ``repair_iterations`` only).
    """
    return entry.get("max_piece_repair_iterations", entry.get("repair_iterations")) or 0


def _percentile(values: Sequence[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def _timing_pass(seed: int, tasks: Sequence[tuple[str, str]], repeats: int
                 ) -> dict[tuple[str, str], list[Entry]]:
    """Plan every task ``repeats`` times, one plan at a time, in one worker process.

    The worker is spawned (a fresh interpreter, warmed up as the first
    pass's), so neither the first pass's workers nor this process's heap
    run beside or under it. Repeat ``r`` of every task before repeat
    ``r + 1`` of any.
    """
    runs: dict[tuple[str, str], list[Entry]] = {task: [] for task in tasks}
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(
            1, mp_context=context, initializer=_start_worker, initargs=(seed,)) as pool:
        for _ in range(repeats):
            for task in tasks:
                try:
                    entry = pool.submit(_run_by_name, seed, *task).result()
                except Exception as exc:  # a worker that died: reported, never hidden
                    entry = {"status": "error", "planning_time_s": float("nan"),
                             "planning_cpu_s": float("nan"),
                             "message": f"worker: {type(exc).__name__}: {exc}"[:300]}
                runs[task].append(entry)
    return runs


def _apply_timing(entry: Entry, runs: Sequence[Entry]) -> None:
    """Give ``entry`` (the first pass's) the timing pass's medians, keeping its own CPU beside.

    The medians are over the repeats that ran (a worker that died gives an
    ``error`` repeat, kept in ``timing_errors``); where none ran, the first
    pass's times stay. A repeat that ran and returned another trajectory or
    status than the first pass marks the entry ``deterministic: False``
    (the summary lists it).
    """
    ran = [r for r in runs if not str(r.get("message", "")).startswith("worker:")]
    entry["timing_errors"] = [r["message"] for r in runs if r not in ran]
    entry["side_by_side_cpu_s"] = entry["planning_cpu_s"]
    entry["side_by_side_time_s"] = entry["planning_time_s"]
    entry["timing_cpu_s"] = [r["planning_cpu_s"] for r in ran]
    if ran:
        entry["planning_cpu_s"] = float(np.median(entry["timing_cpu_s"]))
        entry["planning_time_s"] = float(np.median([r["planning_time_s"] for r in ran]))
    entry["deterministic"] = all(
        r["status"] == entry["status"]
        and r.get("trajectory_sha256") == entry.get("trajectory_sha256") for r in ran)


def run(seed: int = DEFAULT_SEED, names: Collection[str] | None = None,
        log: TextIO | None = sys.stderr, jobs: int = 1,
        methods: Sequence[str] = METHODS,
        timing_repeats: int = TIMING_REPEATS) -> dict[str, Any]:
    """Plan every suite path with every method.

    Parameters
    ----------
    seed : int, optional
        Suite seed.
    names : sequence of str, optional
        Only these suite paths (default all).
    log : file-like or None, optional
        Progress lines (one per path); default stderr.
    jobs : int, optional
        Worker processes planning side by side (default 1: in this
        process). Results do not depend on it; planning times do, through
        the machine's load.
    methods : sequence of str, optional
        Registered methods to run (default :data:`METHODS`); ratios need
        toas, optimal and TOPP-RA.
    timing_repeats : int, optional
        Plans of every path with each of :data:`TIMED_METHODS` in the
        timing pass (one at a time, one worker process; the medians are
        the reported planning times). 0: no timing pass, the first pass's
        times are reported.

    Returns
    -------
    dict
        ``seed``, ``jobs``, ``timing_repeats``, ``methods``, ``paths``
        (name -> kind, limits, expect, length, and per method the
        :func:`_run_one` entry, with the timing pass's figures where
        timed) and ``summary``.
    """
    from toas_planner.path.arc_length import ArcLengthPath
    from toas_planner.path.split import split_curve

    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    if (isinstance(timing_repeats, bool) or not isinstance(timing_repeats, int)
            or timing_repeats < 0):
        raise ValueError(f"timing_repeats must be an integer >= 0, got {timing_repeats!r}")
    methods = tuple(methods)
    unknown = sorted(set(methods) - set(REGISTRY))
    if not methods or unknown:
        raise ValueError(f"methods must be a non-empty subset of {tuple(REGISTRY)}, "
                         f"got {methods!r}")
    suite = [p for p in generate_suite(seed) if names is None or p.name in names]
    paths: dict[str, dict[str, Any]] = {}
    for path in suite:
        paths[path.name] = {
            "kind": path.kind, "limits": path.limits, "expect": path.expect,
            "control_points": int(path.curve.n_control_points),
            "length_m": float(sum(ArcLengthPath(piece.curve).length
                                  for piece in split_curve(path.curve)))}
    by_name = {p.name: p for p in suite}

    def record(name: str, method: str, entry: Entry) -> None:
        entry["passed"] = _passed(by_name[name], entry, method)
        paths[name][method] = entry
        if log is not None:
            log.write(f"path_suite: {name} {method}: {entry['status']} "
                      f"{entry['duration_s']} (cpu {entry['planning_cpu_s']:.2f} s)\n")
            log.flush()

    tasks = [(p.name, m) for p in suite for m in methods]
    if jobs == 1:
        _warm_up(seed)
        for name, method in tasks:
            record(name, method, _run_one(by_name[name], method))
    else:
        context = multiprocessing.get_context("spawn")
        with concurrent.futures.ProcessPoolExecutor(
                jobs, mp_context=context, initializer=_start_worker,
                initargs=(seed,)) as pool:
            futures = {pool.submit(_run_by_name, seed, name, method): (name, method)
                       for name, method in tasks}
            for future in concurrent.futures.as_completed(futures):
                name, method = futures[future]
                try:
                    entry = future.result()
                except Exception as exc:  # a worker that died: a failure, reported
                    entry = {"status": "error", "duration_s": None, "violations": None,
                             "planning_time_s": float("nan"), "planning_cpu_s": float("nan"),
                             "message": f"worker: {type(exc).__name__}: {exc}"[:300]}
                record(name, method, entry)
    timed = [(p.name, m) for p in suite for m in methods if m in TIMED_METHODS]
    if timing_repeats and timed:
        for (name, method), runs in _timing_pass(seed, timed, timing_repeats).items():
            _apply_timing(paths[name][method], runs)
            if log is not None:
                cpu = paths[name][method]["timing_cpu_s"]
                log.write(f"path_suite: timing {name} {method}: cpu "
                          + " ".join(f"{c:.3f}" for c in cpu) + " s\n")
                log.flush()
    for name, entry in paths.items():
        ok = entry["expect"] == "plan"

        def duration(method: str) -> float | None:
            return entry[method]["duration_s"] if method in entry else None

        toas, opt, topp = duration("toas"), duration("optimal"), duration("toppra")
        entry["toas_over_optimal"] = (toas / opt if ok and toas and opt
                                      and entry["toas"]["passed"] and entry["optimal"]["passed"]
                                      else None)
        entry["optimal_over_toppra"] = (opt / topp if ok and opt and topp
                                        and entry["optimal"]["passed"] else None)
    return {"seed": seed, "jobs": jobs, "timing_repeats": timing_repeats,
            "methods": list(methods), "paths": paths, "summary": summarize(paths, methods)}


def _seconds_per_metre(paths: dict[str, dict[str, Any]], method: str,
                       keep: Callable[[dict[str, Any]], bool]) -> tuple[float | None, int]:
    """Median CPU seconds of planning per metre of path over the paths ``keep`` selects."""
    values = [e[method]["planning_cpu_s"] / e["length_m"] for e in paths.values()
              if method in e and e["expect"] == "plan" and e["length_m"] > 0 and keep(e)]
    return (_percentile(values, 50), len(values))


def summarize(paths: dict[str, dict[str, Any]],
              methods: Sequence[str] = METHODS) -> dict[str, Any]:
    """Success rates, the toas/optimal distribution and planning-time percentiles.

    Parameters
    ----------
    paths : dict
        ``run()``'s per-path entries.
    methods : sequence of str, optional
        The methods the entries hold.

    Returns
    -------
    dict
        ``paths``, ``plannable``, ``methods`` (per method: passed, of,
        success_rate, failed, wall and CPU planning time p50/p99 (s), CPU
        seconds per metre on short and long paths, most repairs: summed over
        a path's pieces, and of one plan, ``max_piece_repairs``),
        ``toas_over_optimal`` (median, p90, worst, best, worst_paths),
        ``toas_faster_than_optimal`` and ``toas_slower_than_bla`` (names),
        ``nondeterministic`` ("path/method" whose timing pass returned
        another trajectory or status than the first pass). Methods timed
        in a timing pass also have the first pass's CPU p50/p99,
        ``side_by_side_cpu_p50_s`` / ``side_by_side_cpu_p99_s``.
    """
    summary: dict[str, Any] = {
        "paths": len(paths),
        "plannable": sum(1 for e in paths.values() if e["expect"] == "plan"),
        "methods": {}}
    for method in methods:
        entries = [e for e in paths.values() if method in e]
        passed = [e[method]["passed"] for e in entries]
        times = [e[method]["planning_time_s"] for e in entries]
        cpu = [e[method]["planning_cpu_s"] for e in entries]
        repairs = [(e[method].get("repair_iterations") or 0, name) for name, e in paths.items()
                   if method in e and e["expect"] == "plan"]
        one_plan = [(piece_repairs(e[method]), name)
                    for name, e in paths.items() if method in e and e["expect"] == "plan"]
        short = _seconds_per_metre(
            paths, method, lambda e: SHORT_PATH_M[0] <= e["length_m"] < SHORT_PATH_M[1])
        long = _seconds_per_metre(paths, method, lambda e: e["length_m"] >= LONG_PATH_M)
        side = [e[method]["side_by_side_cpu_s"] for e in entries
                if "side_by_side_cpu_s" in e[method]]
        summary["methods"][method] = {
            "passed": int(sum(passed)), "of": len(passed),
            "success_rate": float(np.mean(passed)) if passed else None,
            "failed": sorted(name for name, e in paths.items()
                             if method in e and not e[method]["passed"]),
            "planning_time_p50_s": _percentile(times, 50),
            "planning_time_p99_s": _percentile(times, 99),
            "planning_cpu_p50_s": _percentile(cpu, 50),
            "planning_cpu_p99_s": _percentile(cpu, 99),
            "cpu_s_per_m_short": short[0], "short_paths": short[1],
            "cpu_s_per_m_long": long[0], "long_paths": long[1],
            "max_repairs": max(repairs)[0] if repairs else None,
            "max_repairs_path": max(repairs)[1] if repairs else None,
            "max_piece_repairs": max(one_plan)[0] if one_plan else None,
            "max_piece_repairs_path": max(one_plan)[1] if one_plan else None}
        if side:
            summary["methods"][method].update(
                side_by_side_cpu_p50_s=_percentile(side, 50),
                side_by_side_cpu_p99_s=_percentile(side, 99))
    ratios = sorted(((e["toas_over_optimal"], name) for name, e in paths.items()
                     if e.get("toas_over_optimal") is not None), reverse=True)
    values = [r for r, _ in ratios]
    summary["toas_over_optimal"] = {
        "paths": len(values), "median": _percentile(values, 50), "p90": _percentile(values, 90),
        "worst": values[0] if values else None, "best": values[-1] if values else None,
        "worst_paths": [name for _, name in ratios[:5]]}
    summary["toas_faster_than_optimal"] = sorted(
        name for name, e in paths.items()
        if e.get("toas_over_optimal") is not None and e["toas_over_optimal"] < 1.0 - 0.005)
    summary["toas_slower_than_bla"] = sorted(
        name for name, e in paths.items()
        if "toas" in e and "bla" in e and e["toas"]["passed"] and e["bla"]["passed"]
        and e["expect"] == "plan" and e["toas"]["duration_s"] > e["bla"]["duration_s"])
    summary["nondeterministic"] = sorted(
        f"{name}/{method}" for name, e in paths.items() for method in methods
        if method in e and e[method].get("deterministic") is False)
    return summary


def markdown(result: dict[str, Any]) -> list[str]:
    """Return markdown lines: the summary, then the worst five paths by toas/optimal."""
    s = result["summary"]

    def fmt(value: float | None, digits: int = 3) -> str:
        return "-" if value is None else f"{value:.{digits}f}"

    repeats = result.get("timing_repeats", 0)
    side = {m: v for m, v in s["methods"].items() if "side_by_side_cpu_p50_s" in v}
    timing = (f" Planning times of {', '.join(side)}: medians of {repeats} plans one at a "
              f"time in one worker process; in the {result.get('jobs', 1)}-worker pass "
              "beside the other plans their CPU p50/p99 was "
              + ", ".join(f"{fmt(v['side_by_side_cpu_p50_s'], 2)}/"
                          f"{fmt(v['side_by_side_cpu_p99_s'], 2)} s ({m})"
                          for m, v in side.items())
              + ("; every repeat returned the same trajectory." if not s.get("nondeterministic")
                 else f"; OTHER TRAJECTORY on repeat: {', '.join(s['nondeterministic'][:8])}.")
              if side else "")
    lines = [f"Suite seed {result['seed']}: {s['paths']} paths ({s['plannable']} plannable, "
             f"the rest marked unreachable and expected to fail as such); "
             f"{result.get('jobs', 1)} worker process(es).{timing}", "",
             "| method | passed | success rate | CPU p50 (s) | CPU p99 (s) | wall p50 (s) "
             "| wall p99 (s) | CPU s/m, paths 0.1-1 m | CPU s/m, paths >= 5 m "
             "| most repairs (sum over pieces) "
             "| failed |",
             "|---" * 11 + "|"]
    for method, m in s["methods"].items():
        failed = ", ".join(m["failed"][:8]) + (" ..." if len(m["failed"]) > 8 else "")
        repairs = ("-" if m["max_repairs"] is None
                   else f"{m['max_repairs']} ({m['max_repairs_path']})" if m["max_repairs"]
                   else "0")
        if m.get("max_piece_repairs") is not None and m["max_piece_repairs"] != m["max_repairs"]:
            repairs += (f"; one piece {m['max_piece_repairs']} "
                        f"({m['max_piece_repairs_path']})")
        lines.append(f"| {method} | {m['passed']}/{m['of']} | {100 * m['success_rate']:.1f} % "
                     f"| {fmt(m['planning_cpu_p50_s'], 2)} | {fmt(m['planning_cpu_p99_s'], 2)} "
                     f"| {fmt(m['planning_time_p50_s'], 2)} | {fmt(m['planning_time_p99_s'], 2)} "
                     f"| {fmt(m['cpu_s_per_m_short'], 2)} | {fmt(m['cpu_s_per_m_long'], 2)} "
                     f"| {repairs} | {failed or '-'} |")
    r = s["toas_over_optimal"]
    if r["paths"]:
        lines += ["", f"toas / optimal over {r['paths']} paths: median {r['median']:.3f}, "
                      f"p90 {r['p90']:.3f}, worst {r['worst']:.3f}, best {r['best']:.3f}. "
                      f"TOAS slower than BLA on {len(s['toas_slower_than_bla'])} path(s)"
                      + (f" ({', '.join(s['toas_slower_than_bla'][:8])})"
                         if s["toas_slower_than_bla"] else "") + ".", ""]
        lines += ["| worst paths | kind | limits | length (m) | toas (s) | optimal (s) "
                  "| TOPP-RA (s) | BLA (s) | toas/optimal | optimal/TOPP-RA |",
                  "|---" * 10 + "|"]
        for name in r["worst_paths"]:
            e = result["paths"][name]
            lines.append(f"| {name} | {e['kind']} | {e['limits']} | {e['length_m']:.4g} | "
                         f"{fmt(e['toas']['duration_s'])} | {fmt(e['optimal']['duration_s'])} | "
                         f"{fmt(e.get('toppra', {}).get('duration_s'))} | "
                         f"{fmt(e.get('bla', {}).get('duration_s'))} | "
                         f"{fmt(e['toas_over_optimal'])} | {fmt(e['optimal_over_toppra'])} |")
    return lines
