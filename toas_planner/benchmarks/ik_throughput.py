"""CLIK throughput along the diamond and arc-length set-up time of both paths.

IK is measured at 200 Hz spacing of a ~0.2 m/s motion, i.e. one sample per
millimetre of path (the spacing JointPath uses), warm-started sample to
sample by :func:`toas_planner.kinematics.clik.track_path`. Also reported: the time to
build the arc-length parametrisation (``ArcLengthPath``) of each built-in
path, the time of ``JointPath.from_path`` (CLIK plus adaptive refinement),
JointPath evaluation throughput, and the largest |q| / limit on each path.
"""

import time
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from toas_planner.kinematics.clik import track_path
from toas_planner.kinematics.joint_path import JointPath
from toas_planner.kinematics.robot import RobotModel
from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.path.library import BUILTIN_PATHS, load_curve

TITLE = "CLIK along the paths (1 mm spacing) and arc-length set-up"

#: Path speed (m/s) and sample period (s) whose product is the IK spacing.
SPEED_M_S = 0.2
PERIOD_S = 0.005
REPEATS = 5

T = TypeVar("T")


def _median_time(fn: Callable[[], T], repeats: int = REPEATS) -> tuple[float, T]:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), value


def run() -> dict[str, Any]:
    """Run the benchmark.

    Returns
    -------
    dict
        ``spacing_m``; per path name: ``arc_length_setup_s``, ``length_m``,
        ``ik_samples``, ``ik_s`` and ``ik_samples_per_s`` (diamond and
        butterfly), ``joint_path_s``, ``joint_path_nodes``,
        ``max_position_ratio`` (max |q| / limit) and its joint; and
        ``joint_path_eval_samples_per_s`` (20 000 random s, diamond).
    """
    robot = RobotModel.from_urdf()
    spacing = SPEED_M_S * PERIOD_S
    paths: dict[str, dict[str, Any]] = {}
    out: dict[str, Any] = {"spacing_m": spacing, "repeats": REPEATS, "paths": paths}
    for name in BUILTIN_PATHS:
        curve = load_curve(name)
        setup_s, path = _median_time(lambda: ArcLengthPath(curve))
        s = np.linspace(0.0, path.length, int(np.ceil(path.length / spacing)) + 1)
        ik_s, result = _median_time(lambda: track_path(robot, path, s))
        jp_s, jp_result = _median_time(lambda: JointPath.from_path(robot, path, spacing=spacing),
                                       repeats=3)
        entry: dict[str, Any] = {
            "length_m": path.length, "arc_length_setup_s": setup_s, "ik_samples": int(s.size),
            "ik_s": ik_s, "ik_ok": result.ok, "ik_samples_per_s": s.size / ik_s,
            "joint_path_s": jp_s, "joint_path_ok": jp_result.ok}
        if jp_result.ok:
            jp = jp_result.joint_path
            assert jp is not None  # a result that is ok has its joint path
            dense = jp.q(np.linspace(0.0, jp.length, 200001))
            ratio = np.abs(dense).max(axis=0) / robot.position_upper
            entry.update(joint_path_nodes=int(jp.s_nodes.size),
                         max_position_ratio=float(ratio.max()),
                         max_position_ratio_joint=int(np.argmax(ratio)) + 1,
                         position_ratio_per_joint=[round(float(r), 4) for r in ratio])
            if name == BUILTIN_PATHS[0]:
                query = np.random.default_rng(0).uniform(0.0, jp.length, 20000)
                eval_s, _ = _median_time(lambda: jp.q(query, 2))
                out["joint_path_eval_samples_per_s"] = query.size / eval_s
        paths[name] = entry
    return out


def markdown(result: dict[str, Any]) -> list[str]:
    """Return markdown table lines for :func:`run`'s result."""
    lines = [f"IK spacing {result['spacing_m'] * 1e3:.1f} mm "
             f"({SPEED_M_S} m/s at {PERIOD_S * 1e3:.0f} ms), medians of {result['repeats']}.",
             "",
             "| path | length (m) | ArcLengthPath set-up (ms) | IK samples | IK samples/s "
             "| JointPath.from_path (ms) | nodes | max abs(q)/limit (joint) |",
             "|---|---|---|---|---|---|---|---|"]
    for name, e in result["paths"].items():
        ratio = (f"{e['max_position_ratio']:.3f} (joint {e['max_position_ratio_joint']})"
                 if "max_position_ratio" in e else "failed")
        lines.append(f"| {name} | {e['length_m']:.4f} | {e['arc_length_setup_s'] * 1e3:.1f} "
                     f"| {e['ik_samples']} | {e['ik_samples_per_s']:.0f} "
                     f"| {e['joint_path_s'] * 1e3:.0f} | {e.get('joint_path_nodes', '-')} "
                     f"| {ratio} |")
    if "joint_path_eval_samples_per_s" in result:
        lines += ["", f"JointPath.q(s, 2) evaluation: "
                      f"{result['joint_path_eval_samples_per_s']:.3g} samples/s (20 000 s)."]
    return lines
