"""``plan_optimal``'s node constraints: ``sdd = 0`` and speed caps at given arc lengths."""

import functools

import numpy as np
import pytest

from toas_planner.kinematics.joint_limits import load_joint_limits
from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.path.library import load_curve
from toas_planner.planner import api
from toas_planner.planner.optimal import plan_optimal
from toas_planner.planner.planner_config import load_planner_defaults

#: A coarser grid than the default keeps each solve to about a second; the
#: constraints are what is tested, not the grid's resolution.
GRID_M = 4e-3
TS = 0.005


@functools.lru_cache(maxsize=1)
def _diamond():
    defaults = load_planner_defaults()
    limits = load_joint_limits("simulation")
    path = ArcLengthPath(load_curve("diamond"))
    jp = api.default_joint_path(path, "simulation")
    return jp.joint_path, path.length, limits, defaults.end_effector["simulation"]


@functools.lru_cache(maxsize=None)
def _solve(zero=(), caps=()):
    joint_path, length, limits, ee = _diamond()
    return plan_optimal(joint_path, length, limits, ee.a_max, ee.j_max, TS, grid_m=GRID_M,
                        zero_acceleration_s=zero, speed_caps=caps)


def _at(motion, s):
    """Index of the sample nearest to arc length ``s``."""
    return int(np.argmin(np.abs(np.asarray(motion.s) - s)))


@pytest.mark.integration
def test_zero_acceleration_holds_where_the_free_optimum_accelerates_hard():
    free = _solve()
    assert free.ok, free.message
    sdd = np.asarray(free.motion.sdd)
    s = np.asarray(free.motion.s)
    _, length, _, ee = _diamond()
    # The free optimum's strongest acceleration away from the ends: an sdd = 0
    # there is a real restriction.
    inside = (s > 0.05 * length) & (s < 0.95 * length)
    k = int(np.flatnonzero(inside)[np.argmax(np.abs(sdd[inside]))])
    point = float(s[k])
    assert abs(sdd[k]) > 0.5 * ee.a_max
    held = _solve(zero=(point,))
    assert held.ok, held.message
    m = held.motion
    i = _at(m, point)
    # sdd is 0 at the node and changes at most j_max per second around it:
    # the nearest sample is within one period of the node.
    assert abs(m.sdd[i]) <= ee.j_max * TS * (1 + 1e-6)
    # A constraint more never makes the optimum faster (5 ms rounding aside).
    assert held.duration >= free.duration - 1e-6
    assert held.duration > free.duration + TS  # and this one costs time


@pytest.mark.integration
def test_a_speed_cap_holds_at_its_point_and_only_slows_the_motion():
    free = _solve()
    m = free.motion
    s = np.asarray(m.s)
    sd = np.asarray(m.sd)
    _, length, _, ee = _diamond()
    k = int(np.argmax(sd))
    point, cap = float(s[k]), 0.8 * float(sd[k])
    capped = _solve(caps=((point, cap),))
    assert capped.ok, capped.message
    c = capped.motion
    i = _at(c, point)
    # The cap holds at the node; the nearest sample is at most half a period
    # of motion away from it (|sdd| <= a_max).
    assert c.sd[i] <= cap + ee.a_max * TS
    assert capped.duration > free.duration + TS
    # Both constraints at one point: the same node carries both.
    both = _solve(zero=(point,), caps=((point, cap),))
    assert both.ok, both.message
    assert both.duration >= capped.duration - 1e-6
    assert abs(both.motion.sdd[_at(both.motion, point)]) <= ee.j_max * TS * (1 + 1e-6)


@pytest.mark.parametrize("kwargs,field", [
    (dict(zero_acceleration_s=[0.0]), "zero_acceleration_s[0]"),
    (dict(zero_acceleration_s=[0.2, 99.0]), "zero_acceleration_s[1]"),
    (dict(zero_acceleration_s=[float("nan")]), "zero_acceleration_s[0]"),
    (dict(zero_acceleration_s=["x"]), "zero_acceleration_s[0]"),
    (dict(speed_caps=[(0.2,)]), "speed_caps[0]"),
    (dict(speed_caps=[(0.2, 0.1), (-1.0, 0.1)]), "speed_caps[1][0]"),
    (dict(speed_caps=[(0.2, -0.1)]), "speed_caps[0][1]"),
    (dict(speed_caps=[(0.2, float("inf"))]), "speed_caps[0][1]"),
    (dict(speed_caps=[(0.2, "fast")]), "speed_caps[0][1]"),
    (dict(zero_acceleration_s=0.3), "zero_acceleration_s must be a sequence"),
    (dict(speed_caps=(0.2, 0.1)), "speed_caps[0]"),
    (dict(speed_caps="fast"), "speed_caps must be a sequence"),
])
def test_bad_node_constraints_are_named(kwargs, field):
    # Validated before any solve: a stand-in joint path is never evaluated.
    limits = load_joint_limits("simulation")
    with pytest.raises(ValueError, match=field.replace("[", r"\[").replace("]", r"\]")):
        plan_optimal(object(), 1.0, limits, 1.0, 5.0, TS,  # type: ignore[arg-type]
                     **kwargs)


def test_shape_gap_leaves_out_paths_planned_in_pieces_and_names_unknown_paths():
    from toas_planner.benchmarks import shape_gap
    from toas_planner.path.suite import generate_suite
    # The first suite path the planner splits at a corner (by the same rule plan() uses).
    split = next(p for p in generate_suite(shape_gap.DEFAULT_SEED)
                 if shape_gap.split_request(api.PlanRequest(curve=p.curve)) is not None)
    row = shape_gap.shape_gap(split.name)
    assert row.message == "planned in pieces" and row.toas is None
    with pytest.raises(ValueError, match="name 'nowhere'"):
        shape_gap.shape_gap("nowhere")


def test_shape_gap_table_splits_the_gap_into_its_three_parts():
    from toas_planner.benchmarks.shape_gap import ShapeGap, table
    row = ShapeGap("p", "simulation", toas=6.0, optimal=5.0, rest=5.2, capped=5.5, boundaries=3)
    line = table([row])[-1].split("|")[1:-1]
    cells = [c.strip() for c in line]
    # toas/optimum, then toas - capped, capped - rest, rest - optimal, capped/optimum.
    assert cells[6:] == ["1.200", "0.500", "0.300", "0.200", "1.100"]
    parts = sum(float(c) for c in cells[7:10])
    assert parts == pytest.approx(row.toas - row.optimal)
    failed = ShapeGap("q", "experiment", 6.0, None, None, None, 0, "why")
    assert table([failed])[-1].endswith("| why |")
