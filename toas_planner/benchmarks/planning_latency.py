"""Planning time per stage, and TOAS, its paper variant, BLA and the optimum side by side.

On the paper's two paths: TOAS (``toas``), Algorithm 2 as published
(``toas_paper``) and BLA are planned :data:`REPEATS` times each (medians
of wall and CPU time); the jerk-limited optimum (``optimal``) and TOPP-RA
(no jerk limit) once each, being deterministic and slow (optimal) or a
comparison only (TOPP-RA). Every duration is divided by the optimum's.
TOPP-RA's own 5 ms violations are reported beside it, because where its
grid misses a sharp feature (the butterfly's near-cusps) its duration is
not a valid bound.

Everything is planned in one fresh worker process (spawned), as the
planning service plans in its own worker
(:class:`toas_planner.planner.worker.PlanWorker`): not in the process that
ran the other benchmarks before it. Measured here with the helpers of
those benchmarks run first in the same process, the diamond's TOAS CPU
(median of five) was 0.274 and 0.286 s against 0.212 and 0.247 s in a
fresh process (two runs each, a loaded 2-core machine).
"""

import concurrent.futures
import multiprocessing
import statistics
import time
from typing import Any

from toas_planner.path.library import load_curve
from toas_planner.path.nurbs import NurbsCurve
from toas_planner.planner.api import PlanRequest, PlanResult, plan

TITLE = "Planning time per stage, and TOAS / paper variant / BLA against the optimum"

#: (path, joint-limit set) pairs benchmarked.
CASES = (("diamond", "simulation"), ("butterfly", "experiment"))

#: Methods planned REPEATS times (medians) and the ones planned once.
REPEATED = ("toas", "toas_paper", "bla")
ONCE = ("optimal", "toppra")

#: Repeats per repeated method; the medians are reported. Five, not three: the
#: CPU of one TOAS plan of a paper path moved by +-20 % between runs of three here
#: (a 2-core virtual machine), and a median of five is steadier for the same
#: few seconds.
REPEATS = 5

STAGES = ("ik", "tmp", "vlc", "segmentation", "woa", "output")


def _timed(curve: NurbsCurve, method: str, limits: str) -> tuple[PlanResult, float]:
    cpu = time.process_time()
    result = plan(PlanRequest(curve=curve, method=method, limits=limits))
    return result, time.process_time() - cpu


def run() -> dict[str, Any]:
    """Plan every case with every method in a fresh worker process (see the module's text).

    Returns
    -------
    dict
        Path name -> ``{"limits", "methods": {method: figures}}``; durations
        and times in s, ratios dimensionless (JSON-serialisable).
    """
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(1, mp_context=context) as pool:
        return pool.submit(measure).result()


def measure() -> dict[str, Any]:
    """Plan every case with every method in this process; return :func:`run`'s result."""
    out: dict[str, Any] = {}
    for name, limits in CASES:
        curve = load_curve(name)
        plan(PlanRequest(curve=curve, method="toas", limits=limits))  # warm-up: caches, JIT
        methods: dict[str, dict[str, Any]] = {}
        case = {"limits": limits, "methods": methods}
        for method in REPEATED + ONCE:
            runs = [_timed(curve, method, limits)
                    for _ in range(REPEATS if method in REPEATED else 1)]
            result = runs[0][0]
            diag = result.diagnostics
            methods[method] = {
                "status": result.status.value,
                "duration_s": result.trajectory.duration if result.trajectory.n_samples else None,
                "violations": diag.violations,
                "max_acceleration_ratio": diag.max_acceleration_ratio,
                "planning_time_s": statistics.median(r.diagnostics.planning_time
                                                     for r, _ in runs),
                "planning_cpu_s": statistics.median(cpu for _, cpu in runs),
                "repeats": len(runs),
                "stages_s": {k: statistics.median(r.diagnostics.stage_times.get(k, 0.0)
                                                  for r, _ in runs) for k in STAGES},
                "repair_iterations": diag.repair_iterations,
                "segments": diag.segments}
        optimum = methods["optimal"]["duration_s"]
        for entry in methods.values():
            entry["over_optimal"] = (entry["duration_s"] / optimum
                                     if entry["duration_s"] and optimum else None)
        out[name] = case
    return out


def markdown(result: dict[str, Any]) -> list[str]:
    """Return markdown table lines for the report (the :func:`run` result)."""
    def fmt(value: float | None, digits: int = 3) -> str:
        return "n/a" if value is None else f"{value:.{digits}f}"

    lines = ["| path | method | status | duration (s) | / optimal | violations (max qdd ratio) "
             "| CPU (s) | wall (s) | repeats | repairs | segments |",
             "|---" * 11 + "|"]
    for name, case in result.items():
        for method, r in case["methods"].items():
            lines.append(f"| {name} | {method} | {r['status']} | {fmt(r['duration_s'])} | "
                         f"{fmt(r['over_optimal'])} | {r['violations']} "
                         f"({fmt(r['max_acceleration_ratio'])}) | {fmt(r['planning_cpu_s'])} | "
                         f"{fmt(r['planning_time_s'])} | {r['repeats']} | "
                         f"{r['repair_iterations']} | {r['segments']} |")
    lines += ["", "TOAS wall time per stage (s, medians):", "",
              "| path | " + " | ".join(STAGES) + " |", "|---" * (len(STAGES) + 1) + "|"]
    for name, case in result.items():
        stages = case["methods"]["toas"]["stages_s"]
        lines.append(f"| {name} | " + " | ".join(f"{stages[k]:.3f}" for k in STAGES) + " |")
    return lines
