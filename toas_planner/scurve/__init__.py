"""Seven-phase asymmetric S-curve velocity scheduling (paper Section 2).

Public API
----------
:class:`SCurveProfile`
    The profile data object and its vectorised evaluation.
:class:`ProfileType`, :func:`reference_length`, :func:`classify`
    The four profile types of Section 2.2.
:class:`SegmentLimits`
    Velocity/acceleration/jerk limits of one path segment.
:func:`plan_asymmetric`
    WOA-based asymmetric S-curve (the TOAS scheduler of one segment).
:func:`plan_symmetric`
    The classical symmetric S-curve baseline (TSS).
:class:`SCurveResult`, :class:`SCurveStatus`
    Explicit result of either planner.
"""

from toas_planner.scurve.asymmetric import plan_asymmetric
from toas_planner.scurve.limits import SegmentLimits
from toas_planner.scurve.options import AsymmetricOptions, load_options
from toas_planner.scurve.profile import SCurveProfile
from toas_planner.scurve.profile_type import ProfileType, classify, reference_length
from toas_planner.scurve.result import SCurveResult, SCurveStatus
from toas_planner.scurve.symmetric import plan_symmetric

__all__ = [
    "AsymmetricOptions",
    "ProfileType",
    "SCurveProfile",
    "SCurveResult",
    "SCurveStatus",
    "SegmentLimits",
    "classify",
    "load_options",
    "plan_asymmetric",
    "plan_symmetric",
    "reference_length",
]
