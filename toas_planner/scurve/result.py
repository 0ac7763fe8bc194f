"""Explicit outcome of an S-curve planning call (never an exception)."""

import enum
from dataclasses import dataclass
from typing import Optional

from toas_planner.scurve.profile import SCurveProfile
from toas_planner.scurve.profile_type import ProfileType


class SCurveStatus(enum.Enum):
    """Why a planning call did or did not return a profile."""

    #: A feasible profile was found.
    SUCCESS = "success"
    #: The start velocity cannot be braked to the end velocity within the
    #: segment length (Type 2.2 with the end-velocity constraint of Eq. 14).
    UNREACHABLE_END_VELOCITY = "unreachable_end_velocity"
    #: No candidate satisfies the velocity-limit function v_lim(x) (Eq. 39).
    VELOCITY_LIMIT_INFEASIBLE = "velocity_limit_infeasible"
    #: A bounded search stopped: every candidate it had left was at least
    #: as long as the bound its caller gave (``plan_asymmetric``'s ``below``).
    ABOVE_BOUND = "above_bound"


@dataclass(frozen=True)
class SCurveResult:
    """Result of :func:`plan_asymmetric` or :func:`plan_symmetric`.

    Attributes
    ----------
    status : SCurveStatus
        Outcome of the search.
    profile : SCurveProfile or None
        The planned profile; ``None`` unless ``status`` is SUCCESS.
    profile_type : ProfileType or None
        The block structure that was planned (see
        :func:`toas_planner.scurve.profile_type.classify`).
    message : str
        Human-readable explanation (empty on plain success).
    seed_duration : float or None
        Duration (s) of the best deterministic seed profile (of the search
        round that succeeded) that also passes the dense final check, before
        the polish (and the WOA, where it runs); the search's gain over its
        seeds is ``seed_duration - profile.duration``.
        None also when ``options.report_seed_duration`` is False.
    evaluations : int
        Number of candidate profiles evaluated.
    """

    status: SCurveStatus
    profile: Optional[SCurveProfile]
    profile_type: Optional[ProfileType]
    message: str = ""
    seed_duration: Optional[float] = None
    evaluations: int = 0

    @property
    def ok(self) -> bool:
        """bool: True iff a feasible profile was returned."""
        return self.status is SCurveStatus.SUCCESS and self.profile is not None
