"""Run the registered benchmarks and write ``results.json`` and ``results.md``."""

import importlib
import json
import os
import platform
import sys
import time
from pathlib import Path

from toas_planner.benchmarks import BENCHMARKS


def machine_info():
    """Return the facts about this machine that the figures depend on.

    Returns
    -------
    dict
        ``cores`` (usable CPUs), ``cpu_model``, ``python``, ``platform``.
    """
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
            else os.cpu_count(),
            "cpu_model": model, "python": platform.python_version(),
            "platform": platform.platform()}


def run_benchmarks(names=None, log=sys.stderr):
    """Run benchmarks and return their results.

    Parameters
    ----------
    names : sequence of str, optional
        Benchmark module names to run (default: every registered one).
    log : file-like
        Where progress lines go.

    Returns
    -------
    dict
        ``machine`` (see :func:`machine_info`), ``date`` (UTC, ISO 8601) and
        ``benchmarks``: name -> ``{"title", "wall_time_s", "result"}``.
    """
    selected = list(BENCHMARKS if not names else names)
    unknown = sorted(set(selected) - set(BENCHMARKS))
    if unknown:
        raise ValueError(f"unknown benchmark(s) {unknown}; known: {list(BENCHMARKS)}")
    results = {}
    for name in selected:
        module = importlib.import_module(f"toas_planner.benchmarks.{name}")
        log.write(f"bench: {name}: {module.TITLE} ...\n")
        log.flush()
        start = time.perf_counter()
        result = module.run()
        wall = time.perf_counter() - start
        results[name] = {"title": module.TITLE, "wall_time_s": wall, "result": result}
        log.write(f"bench: {name}: done in {wall:.1f} s\n")
    return {"machine": machine_info(),
            "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "benchmarks": results}


def markdown_report(report):
    """Return the markdown report of :func:`run_benchmarks` output."""
    machine = report["machine"]
    lines = [f"Measured {report['date']} on {machine['cores']} cores "
             f"({machine['cpu_model']}), Python {machine['python']}. Timings are "
             "medians of repeats in one run.", ""]
    for name, entry in report["benchmarks"].items():
        module = importlib.import_module(f"toas_planner.benchmarks.{name}")
        lines += [f"### {entry['title']}", ""]
        lines += list(module.markdown(entry["result"]))
        lines.append("")
    return "\n".join(lines)


def write_report(report, out_dir):
    """Write ``results.json`` and ``results.md`` into ``out_dir``; return their paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    json_path = out_dir / "results.json"
    md_path = out_dir / "results.md"
    json_path.write_text(json.dumps(report, indent=2) + "\n")
    md_path.write_text(markdown_report(report) + "\n")
    return json_path, md_path
