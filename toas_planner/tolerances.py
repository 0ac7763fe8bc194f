"""Numerical tolerances, one constant per quantity.

Every comparison against a tolerance in the library and its tests uses a
name from this module, so a reader can see at once how exact each result is
meant to be.
"""

#: Arc-length integration and the inverse map s -> u (m).
ARC_LENGTH_M = 1e-9

#: Closed-loop IK pose error, norm of the 6-D twist error (m, rad).
IK_POSE = 1e-10

#: Forward kinematics of an output sample against the path (m).
PATH_POSITION_M = 1e-6

#: Forward kinematics of an output sample against the path orientation (rad).
PATH_ORIENTATION_RAD = 1e-6

#: Relative tolerance of the joint-limit verifier (|value| / limit - 1).
LIMIT_RELATIVE = 1e-6

#: Relative tolerance of S-curve end conditions x(T) = L, v(T) = ve.
PROFILE_END_RELATIVE = 1e-9

#: Relative tolerance of S-curve limit checks (velocity, acceleration, jerk).
PROFILE_LIMIT_RELATIVE = 1e-9

#: NURBS evaluation against an independent Cox-de Boor evaluator (m).
NURBS_EVALUATION_M = 1e-12

#: Review: how far (relative) a recorded plan's analytic joint velocities or
#: accelerations may exceed a limit set and still count as planned for it
#: (the planner verifies finite differences, the bag holds chain-rule values).
LIMIT_SET_INFERENCE_RELATIVE = 0.02
