"""The nine-drive servo bridge the bridge-core tests clock in simulated time."""

import math

import numpy as np
from toas_planner.servo.bridge import BridgeConfig
from toas_planner.servo.drive_model import DriveParameters

N = 9
NAMES = tuple(f"joint{i + 1}" for i in range(N))
#: Position limits +-QLIM (rad), velocity and acceleration limits, home pose.
QLIM = np.array([math.pi, math.pi / 2] * 4 + [math.pi])
VMAX = np.array([0.8, 0.8, 0.9, 0.9, 0.9, 0.9, 1.0, 1.0, 1.0])
AMAX = np.array([2.0, 2.0, 3.0, 3.0, 3.0, 3.0, 5.0, 5.0, 5.0])
HOME = np.linspace(-0.3, 0.3, N)


def bridge_config(**overrides):
    """Return the tests' ``BridgeConfig`` with ``overrides`` of its fields."""
    fields = dict(joint_names=NAMES, position_min_rad=-QLIM, position_max_rad=QLIM,
                  initial_position_rad=HOME, drive=DriveParameters(VMAX, AMAX))
    fields.update(overrides)
    return BridgeConfig(**fields)
