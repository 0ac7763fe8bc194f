"""Benchmarks run by ``toas bench`` / ``make bench`` (never by ``make test``).

Each benchmark is a module ``toas_planner.benchmarks.<name>`` listed in
:data:`BENCHMARKS` that defines

``TITLE``
    One-line title for the report.
``run() -> dict``
    Runs the benchmark and returns JSON-serialisable figures. Timings are
    medians over repeats measured in this one run, never single shots.
``markdown(result) -> list[str]``
    Lines of a markdown table (header included) for the report.
"""

#: Benchmark modules, in report order.
BENCHMARKS = ("ik_throughput", "scurve_vs_ruckig", "planning_latency", "path_suite",
              "holdout_seeds", "streaming_latency")
