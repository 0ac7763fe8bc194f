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

#: A refinement of a searched profile (sloped plateaus, a cruise split, a
#: merge of segments) replaces what it refines only when shorter by at least
#: this (s, relative above 1 s): one that gains only rounding rewrites the
#: same motion and would change the trajectory's bits for nothing.
REFINED_MIN_GAIN_S = 1e-9

#: A refined profile must end at the speed (and, sloped, the length) it
#: replaces to this (relative above 1 m/s or 1 m): the chain's handover takes
#: 1e-12 as rounding, and a step in the speed would pass the analytic check.
REFINED_END_RELATIVE = 1e-12

#: NURBS evaluation against an independent Cox-de Boor evaluator (m).
NURBS_EVALUATION_M = 1e-12

#: Review: how far (relative) a recorded plan's analytic joint velocities or
#: accelerations may exceed a limit set and still count as planned for it
#: (the planner verifies finite differences, the bag holds chain-rule values).
LIMIT_SET_INFERENCE_RELATIVE = 0.02


def refined_below(duration_s: float) -> float:
    """Return the duration (s) a refinement of one lasting ``duration_s`` (s) must be under.

    ``duration_s`` less :data:`REFINED_MIN_GAIN_S` (relative above 1 s).
    """
    return duration_s - REFINED_MIN_GAIN_S * max(duration_s, 1.0)
