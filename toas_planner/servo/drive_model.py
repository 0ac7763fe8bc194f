"""Joint dynamics of the simulated servo drives at the 1 kHz servo cycle.

Each joint is a position loop over a velocity loop, as in the paper's
robot (Section 5: commands at 200 Hz over EtherCAT, encoders at 1 kHz, a
velocity loop of 18 Hz bandwidth):

* Setpoint interpolation. A 200 Hz command (position, velocity) starts a
  cubic Hermite segment from the current demand to the command, one
  command period long; the 1 kHz servo cycle samples it. This is the
  usual one-period interpolation delay of a CSP drive, and it keeps the
  demand C1 even when commands arrive with jitter.
* Position loop (1 kHz, sampled): ``v_ref = k_ff v_demand + Kp (q_demand - q)``,
  saturated at the hardware velocity limit. ``v_demand`` is the
  interpolated commanded velocity and ``k_ff`` the velocity feed-forward
  gain (CiA 402 velocity offset, object 0x60B1, as CSP drives add it):
  with ``k_ff = 1`` a constant-velocity ramp is followed without steady
  following error, with ``k_ff = 0`` the position loop alone lags by
  ``v / Kp``.
* Velocity loop: first order, ``dv/dt = w_v (v_ref - v)`` with
  ``w_v = 2 pi f_v``; ``f_v`` is the -3 dB bandwidth of ``V / V_ref``. The
  acceleration is saturated at the hardware acceleration limit.

With ``v_ref`` held over a cycle the unsaturated step is integrated exactly
(the sampled-data model of the continuous loop); a saturated step has
constant acceleration and is integrated exactly too. So a command stream
that breaks the hardware limits produces real tracking error, and one that
respects them is followed with the closed-loop dynamics only.

All arrays have shape ``(n,)``, one entry per joint; positions in rad,
velocities in rad/s, accelerations in rad/s^2, times in s.
"""

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import numpy.typing as npt

from toas_planner.arrays import readonly

#: Velocity-loop bandwidth of the paper's robot (Section 5), Hz.
PAPER_VELOCITY_BANDWIDTH_HZ = 18.0


def joint_vector(values: npt.ArrayLike, name: str, n: int | None = None) -> np.ndarray:
    """Return one finite value per joint as a read-only float array.

    Parameters
    ----------
    values : array_like
        Flattened to shape (n,).
    name : str
        The field, named in the error.
    n : int, optional
        The number of joints; None accepts any length.

    Returns
    -------
    numpy.ndarray
        Shape (n,), a copy with ``writeable`` False.

    Raises
    ------
    ValueError
        ``"<name> must have <n> entries ..."`` or ``"<name>[i] must be finite ..."``.
    """
    arr = readonly(values).reshape(-1)
    if n is not None and arr.shape != (n,):
        raise ValueError(f"{name} must have {n} entries (one per joint), got {arr.shape[0]}")
    for i, value in enumerate(arr):
        if not math.isfinite(value):
            raise ValueError(f"{name}[{i}] must be finite, got {value}")
    return arr


class DriveMode(enum.IntEnum):
    """What a drive does in a servo cycle."""

    #: Follow the interpolated demand (CSP, Operation Enabled).
    TRACK = 0
    #: Ramp the velocity to zero at the acceleration limit (quick stop,
    #: fault reaction); the demand follows the actual position.
    STOP = 1
    #: Stand still, brake engaged (power stage off, or Fault).
    HOLD = 2


@dataclass(frozen=True)
class DriveParameters:
    """Hardware limits and loop settings of ``n`` joint drives.

    Parameters
    ----------
    velocity_limit_rad_s : array_like, shape (n,)
        Hardware velocity limit of each joint, > 0.
    acceleration_limit_rad_s2 : array_like, shape (n,)
        Hardware acceleration limit of each joint, > 0.
    velocity_bandwidth_hz : float
        -3 dB bandwidth of the velocity loop, > 0 (paper: 18 Hz).
    position_gain_1_s : float, optional
        Position-loop gain Kp, >= 0. Default ``2 pi f_v / 4``: the
        critically damped double pole at ``-pi f_v``.
    servo_period_s : float
        Servo cycle, > 0 (1 ms: the paper's 1 kHz encoders).
    command_period_s : float
        Length of an interpolation segment, >= ``servo_period_s`` (5 ms:
        the paper's 200 Hz commands).
    velocity_feedforward : float
        Gain ``k_ff`` in [0, 1] of the commanded velocity added to the
        position loop's output (default 1: full feed-forward).
    """

    velocity_limit_rad_s: np.ndarray
    acceleration_limit_rad_s2: np.ndarray
    velocity_bandwidth_hz: float = PAPER_VELOCITY_BANDWIDTH_HZ
    position_gain_1_s: Optional[float] = None
    servo_period_s: float = 0.001
    command_period_s: float = 0.005
    velocity_feedforward: float = 1.0
    n_joints: int = field(init=False)

    def __post_init__(self) -> None:
        vmax = joint_vector(self.velocity_limit_rad_s, "velocity_limit_rad_s")
        n = vmax.shape[0]
        if n == 0:
            raise ValueError("velocity_limit_rad_s must have at least one entry")
        amax = joint_vector(self.acceleration_limit_rad_s2, "acceleration_limit_rad_s2", n)
        for name, arr in (("velocity_limit_rad_s", vmax), ("acceleration_limit_rad_s2", amax)):
            for i, value in enumerate(arr):
                if not value > 0.0:
                    raise ValueError(f"{name}[{i}] must be > 0, got {value}")
        for name in ("velocity_bandwidth_hz", "servo_period_s", "command_period_s"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a finite number > 0, got {value}")
            object.__setattr__(self, name, value)
        if self.command_period_s < self.servo_period_s:
            raise ValueError(
                f"command_period_s must be >= servo_period_s ({self.servo_period_s}), "
                f"got {self.command_period_s}")
        gain = self.position_gain_1_s
        gain = self.velocity_bandwidth_rad_s / 4.0 if gain is None else float(gain)
        if not (math.isfinite(gain) and gain >= 0.0):
            raise ValueError(f"position_gain_1_s must be a finite number >= 0, got {gain}")
        object.__setattr__(self, "position_gain_1_s", gain)
        k_ff = self.velocity_feedforward
        if isinstance(k_ff, bool) or not isinstance(k_ff, (int, float)) \
                or not 0.0 <= float(k_ff) <= 1.0:
            raise ValueError(f"velocity_feedforward must be a number in [0, 1], got {k_ff!r}")
        object.__setattr__(self, "velocity_feedforward", float(k_ff))
        object.__setattr__(self, "velocity_limit_rad_s", vmax)
        object.__setattr__(self, "acceleration_limit_rad_s2", amax)
        object.__setattr__(self, "n_joints", n)

    @property
    def velocity_bandwidth_rad_s(self) -> float:
        """float: ``w_v = 2 pi f_v`` (rad/s)."""
        return 2.0 * math.pi * self.velocity_bandwidth_hz


@dataclass(frozen=True)
class DriveSample:
    """State of all joints after one servo cycle (read-only arrays, shape (n,)).

    Attributes
    ----------
    position_rad, velocity_rad_s
        Actual joint state at the end of the cycle (the next encoder read).
    acceleration_rad_s2
        Acceleration applied during the cycle.
    demand_position_rad, demand_velocity_rad_s
        Interpolated setpoint of this cycle (CiA 402 position demand value).
    following_error_rad
        Demand minus the actual position the position loop measured at the
        start of this cycle (CiA 402 object 0x60F4); zero where the drive
        does not track.
    saturated
        True where the velocity or acceleration limit clipped this cycle.
    """

    position_rad: np.ndarray
    velocity_rad_s: np.ndarray
    acceleration_rad_s2: np.ndarray
    demand_position_rad: np.ndarray
    demand_velocity_rad_s: np.ndarray
    following_error_rad: np.ndarray
    saturated: np.ndarray


class SetpointInterpolator:
    """Cubic Hermite interpolation of cyclic commands for the servo cycle.

    Parameters
    ----------
    initial_position_rad : array_like, shape (n,)
    segment_s : float
        Duration of one segment (the nominal command period), > 0.
    sample_s : float
        Servo period at which :meth:`advance` samples, in (0, segment_s].
    extrapolate : bool
        What the demand does when a segment ends without a new command (a
        missed frame): True (default) goes on with the last commanded
        velocity for one more segment, then stands still; False holds the
        last commanded position at once.

    Notes
    -----
    :meth:`push` starts a segment from the current demand (position and
    velocity) to the command, so the demand stays C1 whatever the arrival
    times. Time inside a segment is counted in whole servo samples, so a
    segment ends exactly on a sample (its length is ``segment_s`` rounded
    to whole samples). A command that comes late is bridged
    by extrapolating with the last commanded velocity for at most one more
    segment; after that the demand stands still.
    """

    def __init__(self, initial_position_rad: npt.ArrayLike, segment_s: float, sample_s: float,
                 extrapolate: bool = True) -> None:
        for name, value in (("segment_s", segment_s), ("sample_s", sample_s)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a finite number > 0, got {value}")
        if sample_s > segment_s:
            raise ValueError(f"sample_s must be <= segment_s ({segment_s}), got {sample_s}")
        self._dt = float(sample_s)
        self._extrapolate = bool(extrapolate)
        self._segment_ticks = max(1, round(segment_s / sample_s))
        self._h = self._segment_ticks * self._dt
        self.reset(initial_position_rad)

    def reset(self, position_rad: npt.ArrayLike, mask: npt.ArrayLike | None = None) -> None:
        """Stand still at ``position_rad``: demand = position, velocity 0.

        Parameters
        ----------
        position_rad : array_like, shape (n,)
        mask : array_like of bool, shape (n,), optional
            Reset only these joints (default: all, and end the segment).
        """
        p = np.array(position_rad, dtype=float).reshape(-1)
        if mask is None:
            self._p0 = p.copy()
            self._v0 = np.zeros_like(p)
            self._p1 = p.copy()
            self._v1 = np.zeros_like(p)
            self._ticks: int | None = None  # no segment running
            self._p = p.copy()
            self._v = np.zeros_like(p)
            return
        mask = np.asarray(mask, dtype=bool)
        # p0 = p1 with zero end velocities makes the segment constant there.
        for arr in (self._p0, self._p1, self._p):
            arr[mask] = p[mask]
        for arr in (self._v0, self._v1, self._v):
            arr[mask] = 0.0

    def push(self, position_rad: npt.ArrayLike, velocity_rad_s: npt.ArrayLike) -> None:
        """Start a segment to a new command (position rad, velocity rad/s)."""
        self._p0 = self._p.copy()
        self._v0 = self._v.copy()
        self._p1 = np.array(position_rad, dtype=float).reshape(self._p.shape)
        self._v1 = np.array(velocity_rad_s, dtype=float).reshape(self._p.shape)
        self._ticks = 0

    def advance(self) -> tuple[np.ndarray, np.ndarray]:
        """Advance one servo sample; return ``(position_rad, velocity_rad_s)``."""
        if self._ticks is None:
            return self._p, self._v
        self._ticks += 1
        h = self._h
        late_ticks = self._ticks - self._segment_ticks
        if late_ticks >= 0:
            if not self._extrapolate and late_ticks > 0:
                # A segment's last sample (late_ticks 0) is its end point.
                self._p = self._p1.copy()
                self._v = np.zeros_like(self._p1)
                self._ticks = None
            elif late_ticks <= self._segment_ticks:
                self._p = self._p1 + self._v1 * (late_ticks * self._dt)
                self._v = self._v1.copy()
            else:
                self._v = np.zeros_like(self._p1)
                self._ticks = None
            return self._p, self._v
        s = self._ticks / self._segment_ticks
        s2 = s * s
        s3 = s2 * s
        h00 = 2 * s3 - 3 * s2 + 1
        h10 = s3 - 2 * s2 + s
        h01 = -2 * s3 + 3 * s2
        h11 = s3 - s2
        d00 = (6 * s2 - 6 * s) / h
        d10 = 3 * s2 - 4 * s + 1
        d01 = (-6 * s2 + 6 * s) / h
        d11 = 3 * s2 - 2 * s
        self._p = h00 * self._p0 + h10 * h * self._v0 + h01 * self._p1 + h11 * h * self._v1
        self._v = d00 * self._p0 + d10 * self._v0 + d01 * self._p1 + d11 * self._v1
        return self._p, self._v

    @property
    def target_position_rad(self) -> np.ndarray:
        """numpy.ndarray: the position of the last command (end of segment)."""
        return self._p1.copy()


class DriveModel:
    """Dynamics of ``n`` joint drives, stepped once per servo cycle.

    Parameters
    ----------
    parameters : DriveParameters
    initial_position_rad : array_like, shape (n,)
        Actual position at start-up; the joints stand still there.
    extrapolate : bool
        Missed-frame behaviour of the setpoint interpolator (see
        :class:`SetpointInterpolator`).
    """

    def __init__(self, parameters: "DriveParameters", initial_position_rad: npt.ArrayLike,
                 extrapolate: bool = True) -> None:
        if not isinstance(parameters, DriveParameters):
            raise ValueError("parameters must be a DriveParameters, "
                             f"got {type(parameters).__name__}")
        self.parameters = parameters
        q0 = joint_vector(initial_position_rad, "initial_position_rad", parameters.n_joints)
        self._alpha = math.exp(-parameters.velocity_bandwidth_rad_s * parameters.servo_period_s)
        self._interpolator = SetpointInterpolator(
            q0, parameters.command_period_s, parameters.servo_period_s, extrapolate)
        self._q = q0.copy()
        self._v = np.zeros_like(self._q)

    @property
    def position_rad(self) -> np.ndarray:
        """numpy.ndarray, shape (n,): actual positions (a copy)."""
        return self._q.copy()

    @property
    def velocity_rad_s(self) -> np.ndarray:
        """numpy.ndarray, shape (n,): actual velocities (a copy)."""
        return self._v.copy()

    def push_command(self, position_rad: npt.ArrayLike, velocity_rad_s: npt.ArrayLike) -> None:
        """Take a new cyclic command for all joints.

        Parameters
        ----------
        position_rad, velocity_rad_s : array_like, shape (n,)
        """
        self._interpolator.push(position_rad, velocity_rad_s)

    def step(self, modes: Sequence[DriveMode]) -> DriveSample:
        """Advance all joints by one servo cycle.

        Parameters
        ----------
        modes : sequence of DriveMode, length n
            What each drive does this cycle.

        Returns
        -------
        DriveSample
        """
        par = self.parameters
        dt = par.servo_period_s
        codes = np.asarray([int(m) for m in modes])
        track = codes == DriveMode.TRACK
        stop = codes == DriveMode.STOP
        hold = codes == DriveMode.HOLD
        vmax = par.velocity_limit_rad_s
        amax = par.acceleration_limit_rad_s2
        q, v = self._q, self._v

        p_d, v_d = self._interpolator.advance()
        following_error = np.where(track, p_d - q, 0.0)
        v_ref = par.velocity_feedforward * v_d + par.position_gain_1_s * following_error
        v_ref_clipped = np.clip(v_ref, -vmax, vmax)
        v_target = v_ref_clipped + (v - v_ref_clipped) * self._alpha
        a_wanted = np.where(stop, -v / dt, (v_target - v) / dt)
        a = np.clip(a_wanted, -amax, amax)
        a_saturated = np.abs(a_wanted) > amax
        saturated = track & ((np.abs(v_ref) > vmax) | a_saturated)
        v_new = v + a * dt
        # Unsaturated tracking: exact integral of the first-order response;
        # otherwise the acceleration is constant over the cycle.
        w = par.velocity_bandwidth_rad_s
        q_exact = q + v_ref_clipped * dt + (v - v_ref_clipped) * (1.0 - self._alpha) / w
        q_const_a = q + 0.5 * (v + v_new) * dt
        q_new = np.where(track & ~a_saturated, q_exact, q_const_a)
        q_new = np.where(hold, q, q_new)
        v_new = np.where(hold, 0.0, v_new)
        a = np.where(hold, 0.0, a)
        self._q, self._v = q_new, v_new

        not_tracking = ~track
        if np.any(not_tracking):
            # Outside CSP tracking the position demand follows the actual
            # position, so re-enabling starts without a jump.
            self._interpolator.reset(q_new, mask=not_tracking)
            p_d = np.where(not_tracking, q_new, p_d)
            v_d = np.where(not_tracking, 0.0, v_d)
        return _sample(q_new, v_new, a, p_d, v_d, following_error, saturated)

    def is_stopped(self) -> np.ndarray:
        """Return a bool array, shape (n,): True where the joint is at rest."""
        return self._v == 0.0


def _sample(q: np.ndarray, v: np.ndarray, a: np.ndarray, p_d: np.ndarray, v_d: np.ndarray,
            following_error: np.ndarray, saturated: np.ndarray) -> "DriveSample":
    arrays = [np.array(x, dtype=float) for x in (q, v, a, p_d, v_d, following_error)]
    arrays.append(np.array(saturated, dtype=bool))
    for arr in arrays:
        arr.setflags(write=False)
    return DriveSample(*arrays)


__all__ = ["DriveMode", "DriveModel", "DriveParameters", "DriveSample",
           "SetpointInterpolator", "PAPER_VELOCITY_BANDWIDTH_HZ", "joint_vector"]
