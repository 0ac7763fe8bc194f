"""The trial motion profile (TMP): one S-curve under end-effector limits only.

Paper Section 3.1-3.2: the TMP schedules the whole path with the tool's
``v_max``, ``a_max``, ``j_max`` and is sampled every ``Ts``; its joint
samples are the prior from which Eq. (34)-(38) derive the VLC, and the TMP
itself is the paper's "TMP" baseline.

The paper advances the curve parameter with the first-order update Eq. (28),
``u_{k+1} = u_k + v_{c,k} Ts / |C'(u_k)|``, which drifts off the arc length
the profile prescribes. Here Eq. (28) is only the predictor: every sample is
corrected with the exact inverse map ``u(s)`` of the arc-length path, so the
TMP's samples lie exactly at ``s_k = x(k Ts)``. :func:`eq28_drift` reports
how far the uncorrected update would have drifted.
"""

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.planner.planner_config import EndEffectorLimits
from toas_planner.planner.sampling import PathMotion, sample_segments
from toas_planner.scurve import plan_symmetric
from toas_planner.scurve.profile import SCurveProfile


@dataclass(frozen=True)
class Eq28Drift:
    """How far the raw Eq. (28) update drifts from the profile's arc length.

    Attributes
    ----------
    max_m : float
        Largest ``|s(u_k^raw) - s_k|`` over the samples (m).
    final_m : float
        The same at the last sample (m).
    one_step_max_m : float
        Largest error of one predictor step started from the corrected
        ``u_k`` (m): what the correction removes at every sample.
    """

    max_m: float
    final_m: float
    one_step_max_m: float


@dataclass(frozen=True)
class TrialProfile:
    """The TMP and its samples.

    Attributes
    ----------
    ok : bool
    message : str
    profile : SCurveProfile or None
        One S-curve over the whole path.
    motion : PathMotion or None
        Its samples every ``ts``: ``t``, ``s``, ``sd``, ``sdd``.
    u : numpy.ndarray or None
        (N,) corrected curve parameter of each sample (read-only), inverted
        from the path on first access (a plan never asks for it) unless
        given.
    drift : Eq28Drift or None
        Only when requested.
    path : ArcLengthPath or None
        The path ``u`` is inverted from when it is not given.
    """

    ok: bool
    message: str
    profile: Optional[SCurveProfile] = None
    motion: Optional[PathMotion] = None
    _u: Optional[np.ndarray] = field(default=None, repr=False)
    drift: Optional[Eq28Drift] = None
    path: Optional[ArcLengthPath] = field(default=None, repr=False, compare=False)

    @property
    def u(self) -> Optional[np.ndarray]:
        """numpy.ndarray or None: (N,) curve parameter of each sample."""
        if self._u is None and self.path is not None and self.motion is not None:
            u = np.asarray(self.path.u_of_s(self.motion.s))
            u.setflags(write=False)
            # Frozen: cache the inversion once (its value is a function of the fields).
            object.__setattr__(self, "_u", u)
        return self._u


def eq28_drift(path: ArcLengthPath, motion: PathMotion, u_corrected: np.ndarray) -> Eq28Drift:
    """Run the raw Eq. (28) recurrence and measure its drift.

    Parameters
    ----------
    path : ArcLengthPath
        Provides ``curve``, ``s_of_u`` and ``u_of_s``.
    motion : PathMotion
        The samples ``s_k`` and speeds ``v_c,k`` (m, m/s).
    u_corrected : numpy.ndarray
        (N,) exact ``u(s_k)``.

    Returns
    -------
    Eq28Drift
    """
    curve = path.curve
    u_end = float(curve.domain[1])
    ts = motion.ts
    v = np.asarray(motion.sd)
    # The recurrence is inherently sequential; one scalar |C'| per step.
    u_raw = np.empty(v.size)
    u = float(u_corrected[0])
    for k in range(v.size):
        u_raw[k] = u
        u = min(u + v[k] * ts / float(curve.speed(u)), u_end)
    drift = np.abs(path.s_of_u(u_raw) - motion.s)
    speed = curve.speed(u_corrected[:-1])
    u_pred = np.minimum(u_corrected[:-1] + v[:-1] * ts / speed, u_end)
    one_step = np.abs(path.s_of_u(u_pred) - motion.s[1:])
    return Eq28Drift(float(drift.max()), float(drift[-1]),
                     float(one_step.max()) if one_step.size else 0.0)


def plan_trial(path: ArcLengthPath, v_start: float, v_end: float, ee_limits: EndEffectorLimits,
               ts: float,
               report_drift: bool = False) -> TrialProfile:
    """Plan and sample the TMP.

    Parameters
    ----------
    path : ArcLengthPath
    v_start, v_end : float
        Path speed at the ends (m/s), at most ``ee_limits.v_max``.
    ee_limits : EndEffectorLimits
    ts : float
        Sampling period (s).
    report_drift : bool, optional
        Also run the raw Eq. (28) recurrence (one scalar curve evaluation
        per sample, so it is off by default).

    Returns
    -------
    TrialProfile
        ``ok`` False with a message when no S-curve exists.
    """
    result = plan_symmetric(path.length, v_start, v_end, ee_limits.v_max, ee_limits.a_max,
                            ee_limits.j_max)
    if not result.ok:
        return TrialProfile(False, f"trial profile: {result.message}")
    motion = sample_segments([result.profile], np.zeros(1), path.length, ts)
    if not report_drift:
        # u is inverted when first asked for (a plan does not ask).
        return TrialProfile(True, "", result.profile, motion, path=path)
    u = np.asarray(path.u_of_s(motion.s))
    u.setflags(write=False)
    return TrialProfile(True, "", result.profile, motion, u, eq28_drift(path, motion, u), path)
