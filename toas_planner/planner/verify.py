"""The joint-limit verifier every returned trajectory passes through.

A trajectory is checked at its own samples (5 ms apart) with the paper's
finite differences, Eq. (34)-(35)::

    qd_{k+1}  = (q_{k+1} - q_k) / T
    qdd_k     = (q_{k+1} - 2 q_k + q_{k-1}) / T^2

against joint position, velocity and acceleration limits. A value violates
its limit when ``|value| / limit > 1 + rel_tol`` (positions: when outside
``[lower, upper]`` by more than ``rel_tol * max(1, |bound|)``). Velocities
are attributed to the later sample of their step (the paper's index
``k+1``), accelerations to the central sample. Only differences inside the
trajectory are checked; what happens before its first and after its last
sample is the executor's business.

When the caller also gives the trajectory's own analytic joint velocities
and accelerations (the chain-rule values ``q' sd`` and ``q' sdd + q'' sd^2``
that a ``JointTrajectory`` carries in ``velocities`` / ``accelerations``),
each sample's values are checked against the same limits with the same
relative tolerance. The two checks differ: a finite difference averages the
motion over one or two periods, so a narrow peak of ``q''(s) sd^2`` between
samples can be above the limit at a sample while the difference is not.
"""

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Optional

import numpy as np
import numpy.typing as npt

from toas_planner import tolerances
from toas_planner.arrays import readonly_view
from toas_planner.scurve.tables import HAVE_NUMBA

if TYPE_CHECKING:
    from toas_planner.kinematics.joint_limits import JointLimits

QUANTITIES = ("position", "velocity", "acceleration")

#: ``Violation.source`` of a 5 ms finite difference (Eq. 34-35) ...
FINITE_DIFFERENCE = "finite difference"
#: ... and of a sample's own analytic (chain-rule) value.
ANALYTIC = "analytic"


@dataclass(frozen=True)
class Violation:
    """One sample and joint beyond its limit.

    Attributes
    ----------
    quantity : str
        ``"position"``, ``"velocity"`` or ``"acceleration"``.
    sample : int
        Sample index the value is attributed to.
    time_s : float
        Time of that sample (s).
    s_m : float or None
        Arc length of that sample (m), when the caller gave ``s``.
    joint : int
        Joint index (0-based).
    joint_name : str
    value : float
        The finite-difference value (rad, rad/s, rad/s^2).
    limit : float
        The bound it was compared with.
    ratio : float
        ``|value| / limit`` (position: distance from mid-range over half range).
    source : str
        ``FINITE_DIFFERENCE`` or ``ANALYTIC`` (the sample's own velocity or
        acceleration); positions are always ``FINITE_DIFFERENCE``.
    """

    quantity: str
    sample: int
    time_s: float
    s_m: Optional[float]
    joint: int
    joint_name: str
    value: float
    limit: float
    ratio: float
    source: str = FINITE_DIFFERENCE

    def describe(self) -> str:
        """Return a one-line human description naming where and which joint."""
        where = f"s = {self.s_m:.4f} m, " if self.s_m is not None else ""
        what = "analytic " if self.source == ANALYTIC else ""
        return (f"{what}{self.quantity} limit of joint {self.joint_name} exceeded at "
                f"{where}t = {self.time_s:.3f} s: |{self.value:.6g}| vs limit "
                f"{self.limit:.6g} (ratio {self.ratio:.4f})")


@dataclass(frozen=True)
class VerificationReport:
    """Result of :func:`verify_samples`.

    Attributes
    ----------
    max_position_ratio : float
        Max over samples and joints of ``|q - mid| / half_range`` (1 = at a bound).
    max_velocity_ratio, max_acceleration_ratio : float
        Max over samples and joints of ``|value| / limit`` (finite differences).
    velocity_ratio_per_joint, acceleration_ratio_per_joint : numpy.ndarray
        (n,) the same maxima per joint.
    n_position_violations, n_velocity_violations, n_acceleration_violations : int
        Number of (sample, joint) pairs beyond the limit (finite differences).
    first_violation : Violation or None
        The earliest violation in time (ties: position, velocity,
        acceleration, then lowest joint).
    worst_violation : Violation or None
        The violation with the largest ratio.
    rel_tol : float
        The relative tolerance used.
    n_samples : int
    max_analytic_velocity_ratio, max_analytic_acceleration_ratio : float
        Max over samples and joints of ``|qd| / limit`` and ``|qdd| / limit``
        of the analytic values; NaN when none were given.
    n_analytic_velocity_violations, n_analytic_acceleration_violations : int
        Number of (sample, joint) pairs whose analytic value is beyond the limit.
    """

    max_position_ratio: float
    max_velocity_ratio: float
    max_acceleration_ratio: float
    velocity_ratio_per_joint: np.ndarray
    acceleration_ratio_per_joint: np.ndarray
    n_position_violations: int
    n_velocity_violations: int
    n_acceleration_violations: int
    first_violation: Optional[Violation]
    worst_violation: Optional[Violation]
    rel_tol: float
    n_samples: int
    max_analytic_velocity_ratio: float = float("nan")
    max_analytic_acceleration_ratio: float = float("nan")
    n_analytic_velocity_violations: int = 0
    n_analytic_acceleration_violations: int = 0

    @property
    def analytic_checked(self) -> bool:
        """True when the analytic velocities and accelerations were checked."""
        return not np.isnan(self.max_analytic_velocity_ratio)

    @property
    def n_violations(self) -> int:
        """Total number of violating (sample, joint) pairs, both checks."""
        return (self.n_position_violations + self.n_velocity_violations
                + self.n_acceleration_violations + self.n_analytic_velocity_violations
                + self.n_analytic_acceleration_violations)

    @property
    def ok(self) -> bool:
        """True when nothing exceeds its limit."""
        return self.n_violations == 0

    def as_dict(self) -> dict[str, Any]:
        """Return a JSON-serialisable summary."""
        first = self.first_violation
        return {
            "max_position_ratio": self.max_position_ratio,
            "max_velocity_ratio": self.max_velocity_ratio,
            "max_acceleration_ratio": self.max_acceleration_ratio,
            "violations": self.n_violations,
            "position_violations": self.n_position_violations,
            "velocity_violations": self.n_velocity_violations,
            "acceleration_violations": self.n_acceleration_violations,
            "max_analytic_velocity_ratio": None if not self.analytic_checked else
            self.max_analytic_velocity_ratio,
            "max_analytic_acceleration_ratio": None if not self.analytic_checked else
            self.max_analytic_acceleration_ratio,
            "analytic_velocity_violations": self.n_analytic_velocity_violations,
            "analytic_acceleration_violations": self.n_analytic_acceleration_violations,
            "first_violation": None if first is None else first.describe(),
        }


@dataclass(frozen=True)
class LimitRatios:
    """Per-sample ratios from :func:`limit_ratios`.

    Attributes
    ----------
    position : numpy.ndarray
        (N, n) ``|q - mid| / half_range``; > 1 is outside.
    position_excess : numpy.ndarray
        (N, n) distance outside ``[lower, upper]`` (rad), 0 inside.
    velocity : numpy.ndarray
        (N, n) ``|qd| / qd_lim`` with row 0 zero (no step ends there).
    acceleration : numpy.ndarray
        (N, n) ``|qdd| / qdd_lim`` with rows 0 and N-1 zero.
    qd : numpy.ndarray
        (N, n) the finite-difference velocities (rad/s), row 0 zero.
    qdd : numpy.ndarray
        (N, n) the finite-difference accelerations (rad/s^2), end rows zero.
    analytic_velocity, analytic_acceleration : numpy.ndarray or None
        (N, n) ``|qd| / qd_lim`` and ``|qdd| / qdd_lim`` of the given
        analytic values at every sample; None when not given.
    """

    position: np.ndarray
    position_excess: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    analytic_velocity: Optional[np.ndarray] = None
    analytic_acceleration: Optional[np.ndarray] = None


def _limit_arrays(limits: "JointLimits", n_joints: int) -> dict[str, np.ndarray]:
    arrays = {}
    for name in ("position_lower", "position_upper", "velocity", "acceleration"):
        value = np.asarray(getattr(limits, name), dtype=float)
        if value.shape != (n_joints,):
            raise ValueError(f"limits.{name} must have shape ({n_joints},), got {value.shape}")
        arrays[name] = value
    for name in ("velocity", "acceleration"):
        bad = np.flatnonzero(~(arrays[name] > 0.0))
        if bad.size:
            raise ValueError(f"limits.{name}[{bad[0]}] must be > 0, got {arrays[name][bad[0]]}")
    return arrays


def _analytic(name: str, value: npt.ArrayLike | None,
              shape: tuple[int, ...]) -> np.ndarray | None:
    if value is None:
        return None
    array = np.asarray(value, dtype=float)
    if array.shape != shape:
        raise ValueError(f"{name} must have shape {shape} like q, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite")
    return array


def limit_ratios(q: npt.ArrayLike, ts: float, limits: "JointLimits",
                 qd: npt.ArrayLike | None = None,
                 qdd: npt.ArrayLike | None = None) -> "LimitRatios":
    """Return the per-sample ratios to the joint limits.

    Parameters
    ----------
    q : numpy.ndarray
        (N, n) joint positions sampled every ``ts`` (rad), N >= 1.
    ts : float
        Sampling period (s), > 0.
    limits : JointLimits
        Anything with ``position_lower``, ``position_upper`` (rad),
        ``velocity`` (rad/s) and ``acceleration`` (rad/s^2), each (n,).
    qd, qdd : numpy.ndarray, optional
        (N, n) analytic joint velocities (rad/s) and accelerations
        (rad/s^2) of the same samples; give both or neither.

    Returns
    -------
    LimitRatios
    """
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[0] < 1:
        raise ValueError(f"q must be (N, n) with N >= 1, got shape {q.shape}")
    if not ts > 0.0:
        raise ValueError(f"ts must be > 0, got {ts}")
    lim = _limit_arrays(limits, q.shape[1])
    if (qd is None) != (qdd is None):
        raise ValueError("qd/qdd: give both analytic arrays or neither")
    qd_a = _analytic("qd", qd, q.shape)
    qdd_a = _analytic("qdd", qdd, q.shape)
    lower, upper = lim["position_lower"], lim["position_upper"]
    mid = 0.5 * (lower + upper)
    half = np.maximum(0.5 * (upper - lower), np.finfo(float).tiny)
    position = np.abs(q - mid) / half
    excess = np.maximum(q - upper, 0.0) + np.maximum(lower - q, 0.0)
    fd_qd = np.zeros_like(q)
    fd_qdd = np.zeros_like(q)
    fd_qd[1:] = np.diff(q, axis=0) / ts
    if q.shape[0] >= 3:
        fd_qdd[1:-1] = (q[2:] - 2.0 * q[1:-1] + q[:-2]) / ts ** 2
    return LimitRatios(position, excess, np.abs(fd_qd) / lim["velocity"],
                       np.abs(fd_qdd) / lim["acceleration"], fd_qd, fd_qdd,
                       None if qd_a is None else np.abs(qd_a) / lim["velocity"],
                       None if qdd_a is None else np.abs(qdd_a) / lim["acceleration"])


def _clean_report(q: npt.ArrayLike, ts: float, limits: "JointLimits",
                  s: npt.ArrayLike | None, rel_tol: float, qd: npt.ArrayLike | None,
                  qdd: npt.ArrayLike | None) -> "VerificationReport | None":
    """Return :func:`verify_samples`'s report where nothing is exceeded, else None.

    One compiled pass (:func:`~toas_planner.planner.compiled_verify.clean_maxima_loop`)
    instead of the per-sample arrays; None without numba, for inputs the
    numpy path must refuse or describe (not finite, wrong shapes), and
    wherever a limit is exceeded (the numpy path then names the violations).
    """
    if not HAVE_NUMBA:
        return None
    q_arr = np.asarray(q, dtype=float)
    if q_arr.ndim != 2 or q_arr.shape[0] < 1 or not ts > 0.0 or (qd is None) != (qdd is None):
        return None
    analytic = qd is not None
    qd_arr = np.asarray(qd if analytic else q_arr, dtype=float)
    qdd_arr = np.asarray(qdd if analytic else q_arr, dtype=float)
    if qd_arr.shape != q_arr.shape or qdd_arr.shape != q_arr.shape:
        return None
    if s is not None and np.shape(s) != (q_arr.shape[0],):
        return None
    n_joints = q_arr.shape[1]
    lim = _limit_arrays(limits, n_joints)
    lower, upper = lim["position_lower"], lim["position_upper"]
    # The operands exactly as limit_ratios and verify_samples form them.
    mid = 0.5 * (lower + upper)
    half = np.maximum(0.5 * (upper - lower), np.finfo(float).tiny)
    bounds = np.maximum(np.abs(lower), np.abs(upper))
    position_tol = rel_tol * np.maximum(1.0, bounds)
    from toas_planner.planner import compiled_verify

    out = np.empty(3)
    vel_pj, acc_pj = np.empty(n_joints), np.empty(n_joints)
    # Read-only views throughout: the one signature compiled_verify.warm_up loads.
    ro = readonly_view
    if not compiled_verify.clean_maxima_loop(
            ro(q_arr), ro(qd_arr), ro(qdd_arr), analytic, ro(lower), ro(upper), ro(mid),
            ro(half), ro(position_tol), ro(lim["velocity"]), ro(lim["acceleration"]),
            float(ts), float(ts ** 2), float(1.0 + rel_tol), out, vel_pj, acc_pj):
        return None
    vel_pj.setflags(write=False)
    acc_pj.setflags(write=False)
    return VerificationReport(
        max_position_ratio=float(out[0]), max_velocity_ratio=float(vel_pj.max()),
        max_acceleration_ratio=float(acc_pj.max()), velocity_ratio_per_joint=vel_pj,
        acceleration_ratio_per_joint=acc_pj, n_position_violations=0,
        n_velocity_violations=0, n_acceleration_violations=0, first_violation=None,
        worst_violation=None, rel_tol=float(rel_tol), n_samples=int(q_arr.shape[0]),
        max_analytic_velocity_ratio=float(out[1]) if analytic else float("nan"),
        max_analytic_acceleration_ratio=float(out[2]) if analytic else float("nan"))


def verify_samples(q: npt.ArrayLike, ts: float, limits: "JointLimits",
                   s: npt.ArrayLike | None = None, t0: float = 0.0,
                   rel_tol: float = tolerances.LIMIT_RELATIVE, qd: npt.ArrayLike | None = None,
                   qdd: npt.ArrayLike | None = None) -> "VerificationReport":
    """Check a sampled joint trajectory against joint limits.

    Parameters
    ----------
    q : numpy.ndarray
        (N, n) joint positions at ``t0 + k ts`` (rad).
    ts : float
        Sampling period (s).
    limits : JointLimits
        See :func:`limit_ratios`; ``names`` is used when present.
    s : numpy.ndarray, optional
        (N,) arc length of each sample (m), to say where a violation is.
    t0 : float, optional
        Time of sample 0 (s).
    rel_tol : float, optional
        Relative tolerance (default ``tolerances.LIMIT_RELATIVE``).
    qd, qdd : numpy.ndarray, optional
        (N, n) the samples' analytic joint velocities (rad/s) and
        accelerations (rad/s^2); when given (both), each is checked against
        the limits too, with the same tolerance.

    Returns
    -------
    VerificationReport
    """
    clean = _clean_report(q, ts, limits, s, rel_tol, qd, qdd)
    if clean is not None:
        return clean
    ratios = limit_ratios(q, ts, limits, qd, qdd)
    q = np.asarray(q, dtype=float)
    n_samples, n_joints = q.shape
    s_samples = None if s is None else np.asarray(s, dtype=float)
    if s_samples is not None and s_samples.shape != (n_samples,):
        raise ValueError(f"s must have shape ({n_samples},), got {s_samples.shape}")
    names = tuple(getattr(limits, "names", None) or (f"joint{i + 1}" for i in range(n_joints)))
    lim = _limit_arrays(limits, n_joints)
    bounds = np.maximum(np.abs(lim["position_lower"]), np.abs(lim["position_upper"]))
    masks = {
        "position": ratios.position_excess > rel_tol * np.maximum(1.0, bounds),
        "velocity": ratios.velocity > 1.0 + rel_tol,
        "acceleration": ratios.acceleration > 1.0 + rel_tol,
    }
    values = {"position": q, "velocity": ratios.qd, "acceleration": ratios.qdd}
    ratio_of = {"position": ratios.position, "velocity": ratios.velocity,
                "acceleration": ratios.acceleration}

    def violation(quantity: str, k: int | np.integer[Any], j: int | np.integer[Any],
                  source: str, ratio: np.ndarray,
                  values: np.ndarray) -> Violation:
        value = float(values[k, j])
        if quantity == "position":
            limit = float(lim["position_upper"][j] if value > lim["position_upper"][j]
                          else lim["position_lower"][j])
        else:
            limit = float(lim[quantity][j])
        return Violation(quantity, int(k), float(t0 + k * ts),
                         None if s_samples is None else float(s_samples[k]), int(j), names[j],
                         value, limit,
                         float(ratio[k, j]), source)

    checks: list[tuple[str, str, np.ndarray, np.ndarray, np.ndarray]] = [
        (quantity, FINITE_DIFFERENCE, masks[quantity], ratio_of[quantity], values[quantity])
        for quantity in QUANTITIES]
    analytic: dict[str, np.ndarray] = {}
    if ratios.analytic_velocity is not None and ratios.analytic_acceleration is not None:
        analytic = {"velocity": ratios.analytic_velocity,
                    "acceleration": ratios.analytic_acceleration}
        given = {"velocity": np.asarray(qd, dtype=float),
                 "acceleration": np.asarray(qdd, dtype=float)}
        for quantity in ("velocity", "acceleration"):
            checks.append((quantity, ANALYTIC, analytic[quantity] > 1.0 + rel_tol,
                           analytic[quantity], given[quantity]))

    first: Violation | None = None
    worst: Violation | None = None
    first_key: tuple[int | np.integer[Any], int] | None = None  # (sample from argwhere, check)
    worst_ratio: float | None = None
    for order, (quantity, source, mask, ratio, value) in enumerate(checks):
        # (Most schedules verify clean: any() is far cheaper than argwhere's indices.)
        if not mask.any():
            continue
        hits = np.argwhere(mask)
        k, j = hits[0]  # argwhere is row-major: earliest sample, lowest joint
        if first_key is None or (k, order) < first_key:
            first_key, first = (k, order), violation(quantity, k, j, source, ratio, value)
        r = np.where(mask, ratio, -np.inf)
        kw, jw = np.unravel_index(np.argmax(r), r.shape)
        if worst_ratio is None or r[kw, jw] > worst_ratio:
            worst_ratio, worst = r[kw, jw], violation(quantity, kw, jw, source, ratio, value)
    vel_pj = ratios.velocity.max(axis=0)
    acc_pj = ratios.acceleration.max(axis=0)
    vel_pj.setflags(write=False)
    acc_pj.setflags(write=False)
    return VerificationReport(
        max_position_ratio=float(ratios.position.max()),
        max_velocity_ratio=float(vel_pj.max()),
        max_acceleration_ratio=float(acc_pj.max()),
        velocity_ratio_per_joint=vel_pj,
        acceleration_ratio_per_joint=acc_pj,
        n_position_violations=int(masks["position"].sum()),
        n_velocity_violations=int(masks["velocity"].sum()),
        n_acceleration_violations=int(masks["acceleration"].sum()),
        first_violation=first, worst_violation=worst, rel_tol=float(rel_tol),
        n_samples=int(n_samples),
        max_analytic_velocity_ratio=float(analytic["velocity"].max()) if analytic
        else float("nan"),
        max_analytic_acceleration_ratio=float(analytic["acceleration"].max()) if analytic
        else float("nan"),
        n_analytic_velocity_violations=int(checks[3][2].sum()) if analytic else 0,
        n_analytic_acceleration_violations=int(checks[4][2].sum()) if analytic else 0)
