"""Map a sampled path motion s(t) to joint samples through the joint path q(s).

The joint path is geometric -- one CLIK pass along arc length fixes q(s)
with its derivatives -- so every 5 ms sample is taken from the interpolant
instead of a second IK pass per time sample, and by the chain rule::

    q = q(s),   qd = q'(s) sd,   qdd = q'(s) sdd + q''(s) sd^2.

That these samples follow the path to 1e-6 m / 1e-6 rad is checked by FK of
every output sample in the tests (see ``test/test_planner_plan.py``).
"""

from dataclasses import dataclass

import numpy as np

from toas_planner.kinematics.joint_path import JointPath


@dataclass(frozen=True)
class JointSamples:
    """Joint position, velocity and acceleration per sample.

    Attributes
    ----------
    q : numpy.ndarray
        (N, n) rad.
    qd : numpy.ndarray
        (N, n) rad/s, analytic (chain rule).
    qdd : numpy.ndarray
        (N, n) rad/s^2, analytic (chain rule).
    q_prime : numpy.ndarray
        (N, n) ``dq/ds`` at the samples (rad/m).
    q_second : numpy.ndarray
        (N, n) ``d2q/ds2`` at the samples (rad/m^2).
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    q_prime: np.ndarray
    q_second: np.ndarray


def map_to_joints(joint_path: JointPath, s: np.ndarray, sd: np.ndarray,
                  sdd: np.ndarray) -> JointSamples:
    """Evaluate the joint samples of a path motion.

    Parameters
    ----------
    joint_path : JointPath
        ``joint_path.q(s, order)`` for order 0, 1, 2.
    s, sd, sdd : numpy.ndarray
        (N,) arc length (m), path speed (m/s), path acceleration (m/s^2).

    Returns
    -------
    JointSamples
        All arrays read-only.
    """
    s = np.asarray(s, dtype=float)
    sd = np.asarray(sd, dtype=float)[:, None]
    sdd = np.asarray(sdd, dtype=float)[:, None]
    q = np.asarray(joint_path.q(s, 0), dtype=float)
    qp = np.asarray(joint_path.q(s, 1), dtype=float)
    qpp = np.asarray(joint_path.q(s, 2), dtype=float)
    qd = qp * sd
    qdd = qp * sdd + qpp * sd * sd
    for array in (q, qd, qdd, qp, qpp):
        array.setflags(write=False)
    return JointSamples(q, qd, qdd, qp, qpp)
