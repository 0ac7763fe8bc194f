"""The live path deviation of an execution judges a measurement by its own place in the stream."""

import math

import numpy as np

from toas_planner.kinematics.robot import RobotModel
from toas_planner.path.library import load_curve
from toas_planner.planner.progress import PathProgress

TS = 0.005


def _progress(n_approach=40, n_path=100):
    robot = RobotModel.from_urdf()
    curve = load_curve("diamond")
    progress = PathProgress(robot, curve, 1.0, np.array([0.0, 1.0]), TS)
    progress.start(np.r_[np.zeros(n_approach), np.linspace(0.0, 0.1, n_path)], n_approach)
    return robot, progress


def test_a_measurement_still_on_the_approach_is_not_judged_against_the_path():
    robot, progress = _progress()
    q_off = robot.home_configuration() + 0.2  # far from the path, as mid-approach
    k = 60  # the last command is on the path ...
    # ... but the measurement trails it, stamped at sample 30 of the approach.
    behind = progress.progress(k, k * TS, 1.0, q_off, q_off, 1.0, measured_tau=30 * TS)
    assert math.isnan(behind.path_deviation)
    # Once the measurement itself is on the path, it is judged.
    caught_up = progress.progress(k, k * TS, 1.0, q_off, q_off, 1.0, measured_tau=45 * TS)
    expected = float(np.min(np.linalg.norm(
        progress.path_points - robot.fk(q_off, robot.make_data())[1], axis=1)))
    assert caught_up.path_deviation == expected > 0.01
    # Without a stamp the command's sample decides, as before.
    assert progress.progress(k, k * TS, 1.0, q_off, q_off, 1.0).path_deviation == expected
    assert math.isnan(progress.progress(10, 10 * TS, 1.0, q_off, q_off, 1.0).path_deviation)


def test_at_half_speed_the_approach_lasts_twice_the_commands_and_is_not_judged():
    # A goal's speed_scale slows the clock: command k is at trajectory time
    # about rate * k * ts, so the 40-sample approach lasts 80 commands. A
    # measurement of command 60 (time 30 samples) is still on the approach;
    # judged by its command index it was on the path and the goal was
    # aborted for the path tolerance mid-approach (found in a hostile-client
    # test: ``toas execute diamond --speed-scale 0.5`` from the path's end).
    robot, progress = _progress()
    q_off = robot.home_configuration() + 0.2
    k, rate = 70, 0.5
    mid_approach = progress.progress(k, rate * k * TS, rate, q_off, q_off, 1.0,
                                     measured_tau=rate * 60 * TS)
    assert math.isnan(mid_approach.path_deviation)
    assert math.isnan(progress.progress(k, rate * k * TS, rate, q_off, q_off, 1.0).path_deviation)
    on_path = progress.progress(90, rate * 90 * TS, rate, q_off, q_off, 1.0,
                                measured_tau=rate * 84 * TS)
    assert on_path.path_deviation > 0.01


def test_the_outcome_of_a_run_with_no_joint_states_measured_has_only_the_commands():
    """Open loop without a bridge: no measurement, and the outcome says so (NaN, 0 samples)."""
    robot, progress = _progress(n_approach=0)
    k = np.arange(100)
    q = np.tile(robot.home_configuration(), (k.size, 1))
    # What execute_action hands over when run["measured"] stayed empty.
    measured = []
    outcome = progress.outcome(k * TS, q, k * TS, np.array([t for t, _ in measured]),
                               np.array([q for _, q in measured]))
    assert outcome.samples == 0
    assert outcome.execution_time == 99 * TS
    assert outcome.arc_length == progress.arc_length_at(99 * TS)
    assert math.isnan(outcome.max_path_deviation) and math.isnan(outcome.max_tracking_error)
    assert math.isnan(outcome.final_distance_to_end)
