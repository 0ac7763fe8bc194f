"""A joint path with closed-form derivatives, shared by the joint-rate tests."""

import numpy as np
from toas_planner.kinematics.joint_path import JointPath


def sine_joint_path(length: float, nodes: int) -> JointPath:
    """Return three joints ``q_i(s) = amp_i sin(k_i s)`` on ``nodes`` points of ``[0, length]`` m.

    q', q'' are the exact derivatives, so a test can compare a tabulated
    constraint with the closed form.
    """
    s = np.linspace(0.0, length, nodes)
    k = np.array([3.0, 7.0, 11.0])
    amp = np.array([0.5, 0.2, 0.1])
    return JointPath(s, amp * np.sin(k * s[:, None]), amp * k * np.cos(k * s[:, None]),
                     -amp * k * k * np.sin(k * s[:, None]))
