"""The seven-phase S-curve profile (Eq. 1-3, A1, A2) and its evaluation.

The profile is piecewise-constant in jerk. Instead of transcribing the
printed closed forms (Eq. A1/A2 contain typesetting errors) the state at
every phase boundary is obtained by exact integration of a constant jerk
over each phase, and any time inside a phase is evaluated by the cubic
Taylor polynomial from its left boundary. This is exact (up to rounding)
and continuous in position, velocity and acceleration.
"""

import math
from dataclasses import dataclass, field
from typing import Literal, overload

import numpy as np
import numpy.typing as npt

from toas_planner.scurve.tables import HAVE_NUMBA

#: Relative tolerance on the acceleration returning to zero at the end of
#: the acceleration and deceleration blocks (rounding of J*T products).
_BLOCK_CLOSURE_RELATIVE = 1e-9


def boundary_states(durations: npt.ArrayLike, jerks: npt.ArrayLike, v_start: float | np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Integrate a constant jerk over each phase.

    Parameters
    ----------
    durations : ndarray, shape (N, 7)
        Phase durations T1..T7 (s).
    jerks : ndarray, shape (N, 7)
        Signed jerk of each phase (m/s^3).
    v_start : float or ndarray, shape (N,)
        Start velocity (m/s).

    Returns
    -------
    tau, x, v, a : ndarray, shape (N, 8)
        Time (s), position (m), velocity (m/s) and acceleration (m/s^2) at
        the boundaries tau_0 = 0, tau_1, ..., tau_7.
    """
    durations = np.asarray(durations, dtype=float)
    jerks = np.asarray(jerks, dtype=float)
    n = durations.shape[0]
    if n == 1 and np.size(v_start) == 1 and HAVE_NUMBA:
        return _one_profile_states(durations[0], jerks[0],
                                   float(np.asarray(v_start, dtype=float).reshape(-1)[0]))
    tau = np.zeros((n, 8))
    x = np.zeros((n, 8))
    v = np.zeros((n, 8))
    a = np.zeros((n, 8))
    v[:, 0] = v_start
    for k in range(7):
        dt = durations[:, k]
        j = jerks[:, k]
        tau[:, k + 1] = tau[:, k] + dt
        a[:, k + 1] = a[:, k] + j * dt
        v[:, k + 1] = v[:, k] + dt * (a[:, k] + 0.5 * j * dt)
        x[:, k + 1] = x[:, k] + dt * (v[:, k] + dt * (0.5 * a[:, k] + j * dt / 6.0))
    return tau, x, v, a


def _one_profile_states(durations: np.ndarray, jerks: np.ndarray, v_start: float
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`boundary_states` of one profile, by the compiled loop (the same operations).

    A profile object, the fallback's and TSS's searches build one per
    candidate: the numpy loop's ~100 operations on length-1 arrays cost
    ~80 us there; IEEE doubles either way, so the values are the same bit
    for bit. Imported here, not at the top: this module stays usable
    without loading numba.
    """
    from toas_planner.scurve.compiled import profile_knots
    tau, x, v, a = profile_knots(np.ascontiguousarray(durations, dtype=float),
                                 np.ascontiguousarray(jerks, dtype=float), float(v_start))
    return tau[None, :], x[None, :], v[None, :], a[None, :]


def evaluate_batch(durations: npt.ArrayLike, jerks: npt.ArrayLike,
                   v_start: float | np.ndarray, t: npt.ArrayLike
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Evaluate many profiles at many times.

    Parameters
    ----------
    durations, jerks : ndarray, shape (N, 7)
        As in :func:`boundary_states`.
    v_start : float or ndarray, shape (N,)
        Start velocity (m/s).
    t : ndarray, shape (N, K)
        Times (s) per profile; clamped to [0, duration].

    Returns
    -------
    x, v, a, j : ndarray, shape (N, K)
        Position (m), velocity (m/s), acceleration (m/s^2), jerk (m/s^3).
    """
    jerk_array = np.asarray(jerks, dtype=float)
    tau, xb, vb, ab = boundary_states(durations, jerk_array, v_start)
    times = np.clip(np.asarray(t, dtype=float), 0.0, tau[:, 7:8])
    # Phase index: number of interior boundaries tau_1..tau_6 at or before t.
    k = np.sum(times[:, :, None] >= tau[:, None, 1:7], axis=2)
    rows = np.arange(times.shape[0])[:, None]
    dt = times - tau[rows, k]
    j = jerk_array[rows, k]
    a0 = ab[rows, k]
    v0 = vb[rows, k]
    x0 = xb[rows, k]
    a = a0 + j * dt
    v = v0 + dt * (a0 + 0.5 * j * dt)
    x = x0 + dt * (v0 + dt * (0.5 * a0 + j * dt / 6.0))
    return x, v, a, j


@overload
def evaluate_in_phases(durations: npt.ArrayLike, jerks: npt.ArrayLike, v_start: float,
                       phase: np.ndarray, fraction: np.ndarray,
                       acceleration: Literal[False] = False) -> tuple[np.ndarray, np.ndarray]:
    ...


@overload
def evaluate_in_phases(durations: npt.ArrayLike, jerks: npt.ArrayLike, v_start: float,
                       phase: np.ndarray, fraction: np.ndarray, acceleration: Literal[True]
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ...


def evaluate_in_phases(durations: npt.ArrayLike, jerks: npt.ArrayLike, v_start: float,
                       phase: np.ndarray, fraction: np.ndarray, acceleration: bool = False
                       ) -> tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray,
                                                                  np.ndarray]:
    """Evaluate many profiles at given positions inside given phases.

    Cheaper than :func:`evaluate_batch` when the phase of every sample is
    known in advance (no search for the phase).

    Parameters
    ----------
    durations, jerks : ndarray, shape (N, 7)
        As in :func:`boundary_states`.
    v_start : float
        Start velocity (m/s).
    phase : ndarray of int, shape (K,)
        Phase index 0..6 of every sample.
    fraction : ndarray, shape (K,)
        Position of every sample inside its phase, in [0, 1].
    acceleration : bool, optional
        Also return the acceleration.

    Returns
    -------
    x, v : ndarray, shape (N, K)
        Position (m) and velocity (m/s).
    a : ndarray, shape (N, K)
        Acceleration (m/s^2), only when ``acceleration`` is True.
    """
    durations = np.asarray(durations, dtype=float)
    jerks = np.asarray(jerks, dtype=float)
    _, xb, vb, ab = boundary_states(durations, jerks, v_start)
    dt = durations[:, phase] * fraction[None, :]
    j = jerks[:, phase]
    a0 = ab[:, phase]
    v0 = vb[:, phase]
    v = v0 + dt * (a0 + 0.5 * j * dt)
    x = xb[:, phase] + dt * (v0 + dt * (0.5 * a0 + j * dt / 6.0))
    if acceleration:
        return x, v, a0 + j * dt
    return x, v


def jerks_from_accelerations(durations: npt.ArrayLike, a_acc: np.ndarray,
                             a_dec: np.ndarray) -> np.ndarray:
    """Return the signed jerks (+J1, 0, -J3, 0, -J5, 0, +J7) of Eq. 1-2.

    Parameters
    ----------
    durations : ndarray, shape (N, 7)
        Phase durations (s).
    a_acc, a_dec : ndarray, shape (N,)
        Peak acceleration of the acceleration block and peak deceleration
        magnitude of the deceleration block (m/s^2).

    Returns
    -------
    ndarray, shape (N, 7)
        Signed jerks (m/s^3); a phase of zero duration gets zero jerk.
    """
    durations = np.asarray(durations, dtype=float)
    jerks = np.zeros_like(durations)
    with np.errstate(divide="ignore", invalid="ignore"):
        for k, magnitude, sign in ((0, a_acc, 1.0), (2, a_acc, -1.0),
                                   (4, a_dec, -1.0), (6, a_dec, 1.0)):
            tk = durations[:, k]
            jerks[:, k] = np.where(tk > 0.0, sign * magnitude / np.where(tk > 0, tk, 1.0), 0.0)
    return jerks


def _one_profile_jerks(durations: np.ndarray, a_acc: float, a_dec: float) -> np.ndarray:
    """:func:`jerks_from_accelerations` of one profile in scalar arithmetic (the same bits).

    ``durations`` (7,) finite (s); returns the jerks (7,) (m/s^3). The same
    operations on IEEE doubles as the numpy version (``sign * magnitude /
    T_k`` where ``T_k > 0``, else 0), without its ~20 small-array calls
    (every segment search builds its profile this way).
    """
    jerks = np.zeros(7)
    for k, magnitude, sign in ((0, a_acc, 1.0), (2, a_acc, -1.0), (4, a_dec, -1.0),
                               (6, a_dec, 1.0)):
        tk = float(durations[k])
        if tk > 0.0:
            jerks[k] = sign * magnitude / tk
    return jerks


def _checked_profile(cls: type["SCurveProfile"], durations: np.ndarray, jerks: np.ndarray,
                     v_start: float) -> "SCurveProfile | None":
    """Return ``cls(durations, jerks, v_start)`` formed without its numpy checks, or None.

    ``durations``, ``jerks`` (7,) float arrays of the caller's own (stored,
    read-only). ``SCurveProfile.__post_init__``'s checks on floats (the
    same IEEE products and comparisons) and its boundary states by the
    compiled loop, as it forms them; None where a check fails or numba is
    missing (the constructor then raises, or integrates, as before). Every
    segment search builds its profile here (measured 24 -> 13 us a
    profile against the constructor's small-array checks).
    """
    if not HAVE_NUMBA:
        return None
    d = durations.tolist()
    j = jerks.tolist()
    # Chained comparisons, False for NaN and +-inf: ``isfinite(x) and x >= 0``
    # and ``isfinite(x)`` without a call per entry.
    for x in d:
        if not 0.0 <= x < math.inf:
            return None
    for x in j:
        if not -math.inf < x < math.inf:
            return None
    if j[1] != 0.0 or j[3] != 0.0 or j[5] != 0.0:
        return None
    v = float(v_start)
    if not 0.0 <= v < math.inf:
        return None
    for first, last in ((0, 2), (4, 6)):
        rise = j[first] * d[first]
        fall = j[last] * d[last]
        if abs(rise + fall) > _BLOCK_CLOSURE_RELATIVE * max(abs(rise), abs(fall)):
            return None
    from toas_planner.scurve.compiled import profile_knots

    durations.setflags(write=False)
    jerks.setflags(write=False)
    profile = object.__new__(cls)
    object.__setattr__(profile, "durations", durations)
    object.__setattr__(profile, "jerks", jerks)
    object.__setattr__(profile, "v_start", v)
    for name, arr in zip(("_tau", "_x", "_v", "_a"), profile_knots(durations, jerks, v)):
        arr.setflags(write=False)
        object.__setattr__(profile, name, arr)
    return profile


def _vector7(name: str, value: npt.ArrayLike) -> np.ndarray:
    arr = np.array(value, dtype=float).reshape(-1)
    if arr.shape != (7,):
        raise ValueError(f"{name} must have shape (7,), got {np.shape(value)}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise ValueError(f"{name}[{bad[0]}] must be finite, got {arr[bad[0]]!r}")
    return arr


@dataclass(frozen=True)
class SCurveProfile:
    """A seven-phase S-curve of the path speed.

    Parameters
    ----------
    durations : array_like, shape (7,)
        Phase durations T1..T7 (s), each >= 0.
    jerks : array_like, shape (7,)
        Signed jerk of each phase (m/s^3) in the pattern
        (+J1, J2, -J3, 0, -J5, J6, +J7): the cruise (phase 4) has zero
        jerk, and the acceleration must return to zero after phases 3 and 7
        (J1*T1 + J2*T2 + J3*T3 = 0 and J5*T5 + J6*T6 + J7*T7 = 0). The
        paper's profile (Eq. 1-2) has flat plateaus, J2 = J6 = 0; TOAS
        also slopes them (:mod:`toas_planner.scurve.sloped`).
    v_start : float
        Path speed at t = 0 (m/s), >= 0.

    Notes
    -----
    Both arrays are stored read-only. Use :meth:`from_accelerations` to
    build a profile from durations and the two block accelerations.
    """

    durations: np.ndarray
    jerks: np.ndarray
    v_start: float
    # Boundary states tau_0..tau_7 (s, m, m/s, m/s^2), set by __post_init__.
    _tau: np.ndarray = field(init=False, repr=False, compare=False)
    _x: np.ndarray = field(init=False, repr=False, compare=False)
    _v: np.ndarray = field(init=False, repr=False, compare=False)
    _a: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Validate, store read-only arrays and integrate the phase boundaries."""
        durations = _vector7("durations", self.durations)
        jerks = _vector7("jerks", self.jerks)
        neg = np.flatnonzero(durations < 0.0)
        if neg.size:
            raise ValueError(f"durations[{neg[0]}] must be >= 0, got {durations[neg[0]]!r}")
        if jerks[3] != 0.0:
            raise ValueError(f"jerks[3] must be 0 (the cruise phase), got {jerks[3]!r}")
        v_start = float(self.v_start)
        if not math.isfinite(v_start) or v_start < 0.0:
            raise ValueError(f"v_start must be finite and >= 0, got {self.v_start!r}")
        for first, last, block in ((0, 2, "acceleration"), (4, 6, "deceleration")):
            rise = jerks[first] * durations[first]
            slope = jerks[first + 1] * durations[first + 1]
            fall = jerks[last] * durations[last]
            scale = max(abs(rise), abs(slope), abs(fall))
            if abs(rise + slope + fall) > _BLOCK_CLOSURE_RELATIVE * scale:
                raise ValueError(
                    f"jerks[{first}]*durations[{first}], jerks[{first + 1}]*durations"
                    f"[{first + 1}] and jerks[{last}]*durations[{last}] must cancel so the "
                    f"{block} block ends at zero acceleration, got {rise!r}, {slope!r} "
                    f"and {fall!r}")
        durations.setflags(write=False)
        jerks.setflags(write=False)
        object.__setattr__(self, "durations", durations)
        object.__setattr__(self, "jerks", jerks)
        object.__setattr__(self, "v_start", v_start)
        tau, x, v, a = boundary_states(durations[None, :], jerks[None, :], v_start)
        for name, arr in (("_tau", tau[0]), ("_x", x[0]), ("_v", v[0]), ("_a", a[0])):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @classmethod
    def from_accelerations(cls, durations: npt.ArrayLike, a_acc: float, a_dec: float,
                           v_start: float) -> "SCurveProfile":
        """Build a profile from durations and the block accelerations.

        Parameters
        ----------
        durations : array_like, shape (7,)
            Phase durations (s).
        a_acc : float
            Peak acceleration of phases 1-3 (m/s^2).
        a_dec : float
            Peak deceleration magnitude of phases 5-7 (m/s^2).
        v_start : float
            Start speed (m/s).

        Returns
        -------
        SCurveProfile
        """
        durations = _vector7("durations", durations)
        jerks = _one_profile_jerks(durations, float(a_acc), float(a_dec))
        profile = _checked_profile(cls, durations, jerks, v_start)
        return cls(durations, jerks, v_start) if profile is None else profile

    @property
    def boundary_times(self) -> np.ndarray:
        """ndarray, shape (8,): tau_0 = 0, tau_1, ..., tau_7 (s)."""
        return self._tau

    @property
    def boundary_positions(self) -> np.ndarray:
        """ndarray, shape (8,): the distance travelled (m) at :attr:`boundary_times`."""
        return self._x

    @property
    def a_acc(self) -> float:
        """float: peak acceleration of the acceleration block (m/s^2)."""
        return float(max(self._a[1], self._a[2]))

    @property
    def a_dec(self) -> float:
        """float: peak deceleration magnitude of the deceleration block (m/s^2)."""
        return float(-min(self._a[5], self._a[6]))

    @property
    def v_peak(self) -> float:
        """float: speed of the cruise phase 4 (m/s)."""
        return float(self._v[3])

    @property
    def v_end(self) -> float:
        """float: speed at the end (m/s)."""
        return float(self._v[7])

    @property
    def length(self) -> float:
        """float: distance travelled (m)."""
        return float(self._x[7])

    @property
    def duration(self) -> float:
        """float: total time tau_7 (s)."""
        return float(self._tau[7])

    def evaluate(self, t: npt.ArrayLike) -> tuple[np.ndarray, ...]:
        """Evaluate the profile.

        Parameters
        ----------
        t : array_like, shape (N,) or scalar
            Times (s); values outside [0, duration] are clamped.

        Returns
        -------
        x, v, a, j : ndarray, same shape as ``t``
            Position (m), velocity (m/s), acceleration (m/s^2), jerk (m/s^3).
        """
        t = np.asarray(t, dtype=float)
        out = evaluate_batch(self.durations[None, :], self.jerks[None, :], self.v_start,
                             t.reshape(1, -1))
        return tuple(arr.reshape(t.shape) for arr in out)
