"""End-to-end planning time per stage, and TOAS / TOPP-RA duration, per path.

TOPP-RA (no jerk limit) is the lower bound TOAS is measured against; its
own 5 ms violations are reported beside the ratio, because where its grid
misses a sharp feature (the butterfly's near-cusps) its duration is not a
valid bound.
"""

import statistics
from typing import Any

from toas_planner.path.library import load_curve
from toas_planner.planner.api import PlanRequest, plan

TITLE = "Planning latency (per stage) and TOAS / TOPP-RA duration"

#: (path, joint-limit set) pairs benchmarked.
CASES = (("diamond", "simulation"), ("butterfly", "experiment"))

#: Repeats per case; the medians are reported.
REPEATS = 3

STAGES = ("ik", "tmp", "vlc", "segmentation", "woa", "output")


def run() -> dict[str, Any]:
    """Plan TOAS ``REPEATS`` times and TOPP-RA once per case; return medians."""
    out: dict[str, Any] = {}
    for name, limits in CASES:
        curve = load_curve(name)
        runs = [plan(PlanRequest(curve=curve, method="toas", limits=limits))
                for _ in range(REPEATS)]
        toppra = plan(PlanRequest(curve=curve, method="toppra", limits=limits))
        toas = runs[0]
        out[name] = {
            "limits": limits,
            "status": toas.status.value,
            "planning_time_s": statistics.median(r.diagnostics.planning_time for r in runs),
            "stages_s": {k: statistics.median(r.diagnostics.stage_times[k] for r in runs)
                         for k in STAGES},
            "toas_duration_s": toas.trajectory.duration if toas.ok else None,
            "toppra_duration_s": toppra.trajectory.duration,
            "toppra_violations": toppra.diagnostics.violations,
            "toppra_max_acceleration_ratio": toppra.diagnostics.max_acceleration_ratio,
            "toas_over_toppra": (toas.trajectory.duration / toppra.trajectory.duration)
            if toas.ok else None,
            "repair_iterations": toas.diagnostics.repair_iterations,
            "segments": toas.diagnostics.segments,
        }
    return out


def markdown(result: dict[str, Any]) -> list[str]:
    """Return markdown table lines for the report."""
    lines = ["| path | status | planning (s) | " + " | ".join(STAGES)
             + " | TOAS (s) | repairs | TOPP-RA (s) | ratio"
             + " | TOPP-RA violations (max qdd ratio) |",
             "|---" * (len(STAGES) + 8) + "|"]
    for name, r in result.items():
        ratio = "n/a" if r["toas_over_toppra"] is None else f"{r['toas_over_toppra']:.3f}"
        toas = "n/a" if r["toas_duration_s"] is None else f"{r['toas_duration_s']:.3f}"
        lines.append(f"| {name} | {r['status']} | {r['planning_time_s']:.3f} | "
                     + " | ".join(f"{r['stages_s'][k]:.3f}" for k in STAGES)
                     + f" | {toas} | {r['repair_iterations']} | {r['toppra_duration_s']:.3f} | "
                     f"{ratio} | {r['toppra_violations']} "
                     f"({r['toppra_max_acceleration_ratio']:.3f}) |")
    return lines
