"""The approach move: exact ends, rest to rest, every joint within its limits."""

import numpy as np
import pytest
from toas_planner.planner.approach import APPROACH_LIMIT_FRACTION, approach_motion

QD = np.array([0.8, 0.8, 0.9, 0.9, 0.9, 0.9, 1.0, 1.0, 1.0])
QDD = np.array([2.0, 2.0, 3.0, 3.0, 3.0, 3.0, 5.0, 5.0, 5.0])
TS = 0.005


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_approach_reaches_the_goal_within_the_limits(seed):
    rng = np.random.default_rng(seed)
    q_from, q_to = rng.uniform(-1.0, 1.0, 9), rng.uniform(-1.0, 1.0, 9)
    move = approach_motion(q_from, q_to, QD, QDD, TS)
    np.testing.assert_array_equal(move.q[0], q_from)
    np.testing.assert_allclose(move.q[-1], q_to, atol=1e-12)
    np.testing.assert_array_equal(move.qd[[0, -1]], 0.0)
    np.testing.assert_allclose(np.diff(move.t), TS)
    # Finite differences at the 5 ms samples, as the planner's verifier does.
    qd_fd = np.diff(move.q, axis=0) / TS
    qdd_fd = np.diff(move.q, 2, axis=0) / TS ** 2
    assert np.all(np.abs(qd_fd) <= APPROACH_LIMIT_FRACTION * QD * 1.01)
    assert np.all(np.abs(qdd_fd) <= APPROACH_LIMIT_FRACTION * QDD * 1.05)
    # Synchronised: every joint's progress is the same fraction at each sample.
    progress = (move.q - q_from) / (q_to - q_from)
    np.testing.assert_allclose(progress, progress[:, :1].repeat(9, axis=1), atol=1e-12)
    # The tightest joint uses its share of the limit (the move is not lazy).
    assert np.max(np.abs(qd_fd) / QD) > 0.8 * APPROACH_LIMIT_FRACTION


def test_no_move_is_one_sample():
    q = np.linspace(-0.5, 0.5, 9)
    move = approach_motion(q, q, QD, QDD, TS)
    assert move.t.tolist() == [0.0] and move.duration == 0.0
    np.testing.assert_array_equal(move.q, q[None, :])


@pytest.mark.parametrize("kwargs, field", [
    (dict(velocity_limit=-QD), "velocity_limit"),
    (dict(acceleration_limit=QDD[:3]), "acceleration_limit"),
    (dict(ts=0.0), "ts"),
    (dict(fraction=1.5), "fraction"),
])
def test_bad_arguments_are_named(kwargs, field):
    args = dict(q_from=np.zeros(9), q_to=np.ones(9), velocity_limit=QD,
                acceleration_limit=QDD, ts=TS)
    args.update(kwargs)
    with pytest.raises(ValueError, match=field):
        approach_motion(**args)
