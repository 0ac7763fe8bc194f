"""The servo bridge core: nine simulated CiA 402 drives behind one object.

:class:`ServoBridge` plays both sides of an EtherCAT segment: the master,
which turns ``enable`` / ``disable`` / ``reset_fault`` requests into
controlwords and feeds the latest joint command to the drives each cycle,
and the drives themselves (a :class:`~toas_planner.servo.cia402.Cia402Drive`
per joint over a shared :class:`~toas_planner.servo.drive_model.DriveModel`).
It is clocked by :meth:`ServoBridge.cycle`, one call per 1 ms servo cycle,
in simulated time (cycle count x servo period); :class:`PeriodicRunner`
calls it from a thread on absolute wall-clock deadlines.

Faults, each taking the drive through Fault Reaction Active (a stop at the
acceleration limit) into Fault, where it holds position until reset:

* command watchdog: the command stream stalls for ``watchdog_timeout_s``
  while the drive is enabled (see :class:`BridgeConfig` for when it arms);
* following error: ``|demand - actual| > following_error_limit_rad``;
* position limit: a command outside ``[position_min_rad, position_max_rad]``.

With ``stop_all_on_fault`` a fault on one drive quick-stops the others, as
a master does for a coupled arm.

Command timing (``BridgeConfig.clock``):

* ``"dc"`` (default), as with EtherCAT distributed clocks: a command that
  carries a stamp (servo time it is due, see :meth:`ServoBridge.submit_command`)
  is applied at the servo cycle its stamp belongs to, whenever the host gets
  round to computing that cycle. The drive physics then depend on the
  command stream only, not on when the host ran the simulation. A command
  sent more than ``late_window_s`` after its stamp, or one that reaches the
  bridge after its cycle was computed, is a missed frame: dropped and
  counted (``commands_late``), while the drive extrapolates or holds
  (``missed_frame``) as a CSP drive does.
* ``"wall"``: commands are queued on arrival and taken one per command
  period of servo time, which the node keeps in step with the wall clock;
  host stalls then show in the physics (for studying host jitter).

Commands without a stamp always take the ``wall`` path.
"""

import collections
import enum
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from toas_planner.servo import cia402
from toas_planner.servo.cia402 import Cia402Drive, Cia402State
from toas_planner.servo.drive_model import DriveMode, DriveModel, DriveParameters, joint_vector

_S = Cia402State


class FaultCode(enum.Enum):
    """Why a drive went to Fault."""

    NONE = "none"
    COMMAND_WATCHDOG = "command watchdog"
    FOLLOWING_ERROR = "following error"
    POSITION_LIMIT = "command outside position limits"


#: Values of ``BridgeConfig.clock``.
CLOCK_MODES = ("dc", "wall")
#: Values of ``BridgeConfig.missed_frame``.
MISSED_FRAME_POLICIES = ("extrapolate", "hold")
#: A stamped command due further ahead of its send time than this (s) is
#: rejected: no sender plans that far ahead.
MAX_COMMAND_LEAD_S = 2.0
#: ... and one due further ahead of the servo time than this (s): it bounds
#: the schedule (servo time may trail the sender's clock by a stalled
#: host's catch-up, so this is looser).
MAX_SCHEDULE_AHEAD_S = 30.0


@dataclass(frozen=True)
class BridgeConfig:
    """Configuration of the servo bridge, validated in full on construction.

    Parameters
    ----------
    joint_names : sequence of str
        One unique, non-empty name per drive.
    position_min_rad, position_max_rad : array_like, shape (n,)
        Position limits; a command outside them faults the drive.
    initial_position_rad : array_like, shape (n,)
        Actual joint positions at power-on (home configuration), inside
        the limits.
    drive : DriveParameters
        Hardware velocity/acceleration limits and loop settings, n joints.
    watchdog_timeout_s : float
        Longest gap between commands while enabled, > 0.
    following_error_limit_rad : float
        Following-error window, > 0.
    watchdog_trip_at_rest : bool
        The watchdog arms with the first command after an enable. When
        False (default) a stream whose last command is at rest (every
        ``|velocity| <= watchdog_rest_velocity_rad_s``) may end without a
        fault: that is a finished trajectory, while a stream that stops
        mid-motion trips. When True any gap trips.
    watchdog_rest_velocity_rad_s : float
        Velocity at or below which a command counts as at rest, >= 0.
    quick_stop_option_code : int
        Object 0x605A of every drive, see ``cia402.QUICK_STOP_OPTION_CODES``.
    stop_all_on_fault : bool
        Quick-stop every other drive when one faults.
    clock : str
        ``"dc"`` (default) or ``"wall"``: how stamped commands are timed,
        see the module docstring.
    late_window_s : float
        ``dc``: how late (s, > 0) after its stamp a command may be sent and
        still be applied in its cycle (default 10 ms: two command periods).
    missed_frame : str
        What the demand does when a command period passes without a
        command: ``"extrapolate"`` (default; the last commanded velocity for
        one more period, then stand still) or ``"hold"`` (the last
        commanded position).
    """

    joint_names: tuple[str, ...]
    position_min_rad: np.ndarray
    position_max_rad: np.ndarray
    initial_position_rad: np.ndarray
    drive: DriveParameters
    watchdog_timeout_s: float = 0.05
    following_error_limit_rad: float = 0.1
    watchdog_trip_at_rest: bool = False
    watchdog_rest_velocity_rad_s: float = 1e-3
    quick_stop_option_code: int = 2
    stop_all_on_fault: bool = True
    clock: str = "dc"
    late_window_s: float = 0.01
    missed_frame: str = "extrapolate"

    def __post_init__(self) -> None:
        names = tuple(self.joint_names)
        if not names:
            raise ValueError("joint_names must not be empty")
        for i, name in enumerate(names):
            if not isinstance(name, str) or not name:
                raise ValueError(f"joint_names[{i}] must be a non-empty string, got {name!r}")
        if len(set(names)) != len(names):
            raise ValueError(f"joint_names must be unique, got {list(names)}")
        n = len(names)
        if not isinstance(self.drive, DriveParameters):
            raise ValueError(f"drive must be a DriveParameters, got {type(self.drive).__name__}")
        if self.drive.n_joints != n:
            raise ValueError(f"drive has {self.drive.n_joints} joints, joint_names has {n}")
        qmin = joint_vector(self.position_min_rad, "position_min_rad", n)
        qmax = joint_vector(self.position_max_rad, "position_max_rad", n)
        q0 = joint_vector(self.initial_position_rad, "initial_position_rad", n)
        for i in range(n):
            if not qmin[i] < qmax[i]:
                raise ValueError(f"position_min_rad[{i}] must be < position_max_rad[{i}], "
                                 f"got {qmin[i]} >= {qmax[i]}")
            if not qmin[i] <= q0[i] <= qmax[i]:
                raise ValueError(f"initial_position_rad[{i}] must lie in [{qmin[i]}, "
                                 f"{qmax[i]}], got {q0[i]}")
        for name, lower_open in (("watchdog_timeout_s", True), ("following_error_limit_rad", True),
                                 ("watchdog_rest_velocity_rad_s", False), ("late_window_s", True)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{name} must be a number, got {value!r}")
            value = float(value)
            ok = math.isfinite(value) and (value > 0.0 if lower_open else value >= 0.0)
            if not ok:
                raise ValueError(f"{name} must be a finite number {'>' if lower_open else '>='}"
                                 f" 0, got {value}")
            object.__setattr__(self, name, value)
        for name in ("watchdog_trip_at_rest", "stop_all_on_fault"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be a bool, got {getattr(self, name)!r}")
        if self.quick_stop_option_code not in cia402.QUICK_STOP_OPTION_CODES:
            raise ValueError(f"quick_stop_option_code must be one of "
                             f"{cia402.QUICK_STOP_OPTION_CODES}, got "
                             f"{self.quick_stop_option_code!r}")
        if self.clock not in CLOCK_MODES:
            raise ValueError(f"clock must be one of {CLOCK_MODES}, got {self.clock!r}")
        if self.missed_frame not in MISSED_FRAME_POLICIES:
            raise ValueError(f"missed_frame must be one of {MISSED_FRAME_POLICIES}, "
                             f"got {self.missed_frame!r}")
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "position_min_rad", qmin)
        object.__setattr__(self, "position_max_rad", qmax)
        object.__setattr__(self, "initial_position_rad", q0)

    @property
    def n_joints(self) -> int:
        """int: number of drives."""
        return len(self.joint_names)


@dataclass(frozen=True)
class DriveDiagnostics:
    """Diagnostics of one drive after a servo cycle.

    Attributes
    ----------
    name : str
        Joint name.
    state : Cia402State
    statusword : int
        Object 0x6041.
    controlword : int
        Object 0x6040 the master sent this cycle.
    mode_of_operation : int
        Object 0x6061 (8: cyclic synchronous position).
    position_rad, velocity_rad_s : float
        Actual position and velocity.
    demand_position_rad : float
        Position demand value (interpolated setpoint).
    following_error_rad : float
        ``demand - actual`` this cycle.
    max_following_error_rad : float
        Largest ``|following error|`` since the last enable.
    fault_active : bool
        True in Fault Reaction Active and Fault.
    last_fault : FaultCode
        The most recent fault; kept after a reset, for the record.
    last_fault_message : str
        What tripped it, with values; empty if none yet.
    fault_count : int
        Faults since start-up.
    """

    name: str
    state: Cia402State
    statusword: int
    controlword: int
    mode_of_operation: int
    position_rad: float
    velocity_rad_s: float
    demand_position_rad: float
    following_error_rad: float
    max_following_error_rad: float
    fault_active: bool
    last_fault: FaultCode
    last_fault_message: str
    fault_count: int


@dataclass(frozen=True)
class BridgeSnapshot:
    """Consistent view of all drives after one servo cycle.

    Attributes
    ----------
    cycle : int
        Servo cycles since start-up.
    time_s : float
        Simulated time, ``cycle * servo_period_s``.
    joint_names : tuple of str
    position_rad, velocity_rad_s : numpy.ndarray, shape (n,)
        Actual joint state (read-only).
    drives : tuple of DriveDiagnostics
    commands_received : int
        Commands handed to :meth:`ServoBridge.submit_command`.
    commands_applied : int
        Commands the drives took, one per command period (commands while
        not enabled are not applied).
    commands_rejected : int
        Malformed commands (wrong length, not finite).
    watchdog_armed : bool
    commands_skipped : int
        Commands dropped because the queue overflowed (servo loop behind),
        or a second command stamped for the same cycle.
    commands_late : int
        Stamped commands that missed their cycle (missed frames), since
        start-up; counted once their cycle was computed (or on arrival,
        when that was after it), so with ``commands_applied`` it refers to
        commands already due.
    stream_start_s : float
        Stamp (servo time, s) of the first command of the current stream,
        NaN before any; a stamped command more than ``watchdog_timeout_s``
        after the previous one starts a new stream.
    stream_commands_applied, stream_commands_late : int
        Commands of the current stream applied in their cycle / missed.
    """

    cycle: int
    time_s: float
    joint_names: tuple[str, ...]
    position_rad: np.ndarray
    velocity_rad_s: np.ndarray
    drives: tuple[DriveDiagnostics, ...]
    commands_received: int
    commands_applied: int
    commands_rejected: int
    watchdog_armed: bool
    commands_skipped: int = 0
    commands_late: int = 0
    stream_start_s: float = float("nan")
    stream_commands_applied: int = 0
    stream_commands_late: int = 0

    @property
    def all_operation_enabled(self) -> bool:
        """bool: every drive in Operation Enabled."""
        return all(d.state is _S.OPERATION_ENABLED for d in self.drives)

    @property
    def any_fault(self) -> bool:
        """bool: some drive in Fault Reaction Active or Fault."""
        return any(d.fault_active for d in self.drives)


class _Target(enum.Enum):
    DISABLED = 0
    ENABLED = 1


#: Commands the bridge buffers (100 ms at 200 Hz) before it drops the oldest.
MAX_QUEUED_COMMANDS = 20
#: Queued commands beyond which the oldest are skipped (sender behind).
CATCH_UP_BACKLOG = 2
#: Joint-state samples kept for :meth:`ServoBridge.drain_samples` (10 s at 200 Hz).
MAX_STORED_SAMPLES = 2000


class ServoBridge:
    """Nine (n) simulated drives and their EtherCAT-style master.

    Parameters
    ----------
    config : BridgeConfig
    clock : callable, optional
        Seconds on a monotonic clock, used by the command watchdog. Default:
        the simulated servo time (cycle count x period), which suits
        stepping the bridge by hand; a node passes ``time.monotonic`` so
        that a servo thread catching up after a stall on a loaded machine
        does not see a gap the command stream never had (``wall`` timing;
        with ``dc`` the default is right: gaps are measured in servo time).
    sample_every_cycles : int, optional
        Keep the joint state every this many cycles for
        :meth:`drain_samples` (0, the default: keep none).

    Notes
    -----
    Thread safety: :meth:`submit_command`, the ``request_*`` methods and
    :meth:`snapshot` may be called from any thread while another thread
    runs :meth:`cycle`.

    Commands are queued, not overwritten: the drives take one per command
    period of servo time (every ``command_period_s / servo_period_s``
    cycles), so a burst after a stall on either side is replayed at the
    command rate; of a backlog longer than :data:`CATCH_UP_BACKLOG` (the
    sender stalled, then caught up) the oldest commands are skipped, counted
    in ``commands_skipped``, as a CSP drive takes the newest setpoint.
    """

    def __init__(self, config: BridgeConfig, clock: Callable[[], float] | None = None,
                 sample_every_cycles: int = 0) -> None:
        if not isinstance(config, BridgeConfig):
            raise ValueError(f"config must be a BridgeConfig, got {type(config).__name__}")
        self.config = config
        self._cycle = 0
        self._clock = clock if clock is not None else (
            lambda: self._cycle * self.config.drive.servo_period_s)
        n = config.n_joints
        if isinstance(sample_every_cycles, bool) or not isinstance(sample_every_cycles, int) \
                or sample_every_cycles < 0:
            raise ValueError(f"sample_every_cycles must be an int >= 0, got "
                             f"{sample_every_cycles!r}")
        self._sample_every = sample_every_cycles
        self._lock = threading.Lock()
        self._model = DriveModel(config.drive, config.initial_position_rad,
                                 extrapolate=config.missed_frame == "extrapolate")
        self._drives = [Cia402Drive(config.quick_stop_option_code) for _ in range(n)]
        self._target = [_Target.DISABLED] * n
        self._reset_request = [False] * n
        self._controlword = [cia402.CW_CMD_DISABLE_VOLTAGE] * n
        self._pending: collections.deque[tuple[np.ndarray, np.ndarray]] = collections.deque()
        # dc: due cycle -> (q, v), and the current stream's counts.
        self._scheduled: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._late_marks: dict[int, int] = {}
        self._late = 0
        self._stream_start = float("nan")
        self._stream_last: float | None = None
        self._stream_applied = 0
        self._stream_late = 0
        self._samples: collections.deque[tuple[float, np.ndarray, np.ndarray]] = \
            collections.deque(maxlen=MAX_STORED_SAMPLES)
        self._skipped = 0
        self._cycles_per_command = max(1, round(config.drive.command_period_s
                                                / config.drive.servo_period_s))
        self._cycles_since_command = self._cycles_per_command
        self._watchdog_armed = False
        self._last_arrival_s = 0.0
        self._last_command_at_rest = True
        self._received = 0
        self._applied = 0
        self._rejected = 0
        self._fault_latched = [False] * n
        self._last_fault = [FaultCode.NONE] * n
        self._last_fault_message = [""] * n
        self._fault_count = [0] * n
        self._max_following_error = np.zeros(n)
        q0 = config.initial_position_rad
        self._sample_position = q0
        self._sample_velocity = np.zeros(n)
        self._sample_demand = q0
        self._sample_following_error = np.zeros(n)
        # Power-on: one cycle runs the drives' self-test to Switch On Disabled.
        self.cycle()

    # -- requests (any thread) ------------------------------------------------

    def submit_command(self, position_rad: npt.ArrayLike, velocity_rad_s: npt.ArrayLike,
                       stamp_s: float | None = None,
                       sent_s: float | None = None) -> tuple[bool, str]:
        """Hand over a joint command.

        Parameters
        ----------
        position_rad, velocity_rad_s : array_like, shape (n,)
            Target positions (rad) and velocity feed-forward (rad/s), in
            ``joint_names`` order.
        stamp_s : float, optional
            ``dc`` clock: the servo time (s, on the :attr:`time_s` scale) the
            command is due; it is applied at the first cycle starting at or
            after it. None: queued for the next cycles (``wall`` timing).
        sent_s : float, optional
            Servo time the sender sent it (default: now, the servo time
            reached); more than ``late_window_s`` after ``stamp_s`` makes
            it a missed frame.

        Returns
        -------
        tuple of (bool, str)
            ``(True, "")`` when accepted, else ``(False, reason)``; a
            malformed or late command is dropped and counted, never raised.
        """
        n = self.config.n_joints
        try:
            q = np.array(position_rad, dtype=float).reshape(-1)
            v = np.array(velocity_rad_s, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            return self._reject(f"command not numeric: {exc}")
        if q.shape != (n,):
            return self._reject(f"command position has {q.shape[0]} entries, expected {n}")
        if v.shape != (n,):
            return self._reject(f"command velocity has {v.shape[0]} entries, expected {n}")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            return self._reject("command has non-finite values")
        if stamp_s is not None and self.config.clock == "dc":
            return self._schedule(q, v, float(stamp_s), sent_s)
        with self._lock:
            self._received += 1
            self._last_arrival_s = self._clock()
            self._pending.append((q, v))
            while len(self._pending) > MAX_QUEUED_COMMANDS:
                self._pending.popleft()
                self._skipped += 1
        return True, ""

    def _schedule(self, q: np.ndarray, v: np.ndarray, stamp: float,
                  sent: float | None) -> tuple[bool, str]:
        cfg = self.config
        period = cfg.drive.servo_period_s
        if not math.isfinite(stamp) or (sent is not None and not math.isfinite(sent)):
            return self._reject(f"command stamp not finite: {stamp}, sent {sent}")
        # First cycle starting at or after the stamp (a nanosecond of slack
        # for stamps that sit on the cycle grid).
        due = math.ceil(stamp / period - 1e-6)
        with self._lock:
            now = self._cycle * period
            sent_at = now if sent is None else float(sent)
            for ahead, limit, of in ((stamp - sent_at, MAX_COMMAND_LEAD_S, "its send time"),
                                     (stamp - now, MAX_SCHEDULE_AHEAD_S, "servo time")):
                if ahead > limit:
                    self._received += 1
                    self._rejected += 1
                    return False, (f"command stamp {stamp:.6f} s is {ahead:.3f} s ahead of "
                                   f"{of} (at most {limit:g} s)")
            self._received += 1
            if self._stream_last is None or stamp - self._stream_last > cfg.watchdog_timeout_s:
                self._stream_start = stamp
                self._stream_applied = 0
                self._stream_late = 0
            self._stream_last = max(stamp, self._stream_last or stamp)
            late_by = sent_at - stamp
            if late_by > cfg.late_window_s or due < self._cycle:
                if due < self._cycle:
                    self._late += 1
                    self._stream_late += 1
                else:
                    # Counted when its cycle comes, like an applied command:
                    # every count then refers to commands already due.
                    self._late_marks[due] = self._late_marks.get(due, 0) + 1
                why = (f"sent {late_by * 1e3:.3f} ms after its stamp (window "
                       f"{cfg.late_window_s * 1e3:g} ms)" if late_by > cfg.late_window_s else
                       f"arrived after its cycle {due} (servo at cycle {self._cycle})")
                return False, f"missed frame: command {why}"
            if due in self._scheduled:
                self._skipped += 1
            self._scheduled[due] = (q, v)
        return True, ""

    def _reject(self, reason: str) -> tuple[bool, str]:
        with self._lock:
            self._received += 1
            self._rejected += 1
        return False, reason

    def request_enable(self) -> tuple[bool, str]:
        """Ask every drive to go to Operation Enabled.

        Returns
        -------
        tuple of (bool, str)
            False with the faulted joints named when a drive is in Fault
            (reset first). True means the request is queued; watch
            :meth:`snapshot` for ``all_operation_enabled`` (a few cycles).
        """
        with self._lock:
            faulted = [self.config.joint_names[i] for i, d in enumerate(self._drives)
                       if d.state in (_S.FAULT, _S.FAULT_REACTION_ACTIVE)]
            if faulted:
                return False, f"drives in Fault, call reset_fault first: {', '.join(faulted)}"
            self._target = [_Target.ENABLED] * self.config.n_joints
            self._watchdog_armed = False
            self._pending.clear()
            self._scheduled.clear()
            self._max_following_error[:] = 0.0
        return True, "enable requested"

    def request_disable(self) -> tuple[bool, str]:
        """Ask every drive to stop (quick stop ramp) and switch off.

        Returns
        -------
        tuple of (bool, str)
        """
        with self._lock:
            self._target = [_Target.DISABLED] * self.config.n_joints
            self._watchdog_armed = False
        return True, "disable requested"

    def request_fault_reset(self) -> tuple[bool, str]:
        """Send a fault reset (rising edge of controlword bit 7) to drives in Fault.

        Returns
        -------
        tuple of (bool, str)
            True with the joints reset (possibly none); False when a drive
            is still in Fault Reaction Active (stopping), so the reset
            cannot take effect yet.
        """
        with self._lock:
            reacting = [self.config.joint_names[i] for i, d in enumerate(self._drives)
                        if d.state is _S.FAULT_REACTION_ACTIVE]
            if reacting:
                return False, ("drives still stopping (Fault Reaction Active): "
                               + ", ".join(reacting))
            names = []
            for i, drive in enumerate(self._drives):
                if drive.state is _S.FAULT:
                    self._reset_request[i] = True
                    names.append(self.config.joint_names[i])
        if not names:
            return True, "no drive in Fault"
        return True, f"fault reset sent to {', '.join(names)}"

    # -- the servo cycle ------------------------------------------------------

    def cycle(self, snapshot: bool = True) -> BridgeSnapshot | None:
        """Run one servo cycle: master, state machines, dynamics, checks.

        Parameters
        ----------
        snapshot : bool
            Build and return the snapshot (skip it in the real-time loop,
            where readers call :meth:`snapshot` at their own rate).

        Returns
        -------
        BridgeSnapshot or None
            The state after this cycle.
        """
        with self._lock:
            self._cycle_locked()
            return self._snapshot_locked() if snapshot else None

    def _cycle_locked(self) -> None:
        cfg = self.config
        n = cfg.n_joints
        self._cycles_since_command += 1
        command = None
        # One command per command period. Behind schedule (a burst after the
        # sender stalled), the stale ones are skipped, as a CSP drive takes
        # the newest setpoint at its sync: a faster replay would ask more of
        # actuators already near their limits, a delayed one would add up.
        while len(self._pending) > CATCH_UP_BACKLOG:
            self._pending.popleft()
            self._skipped += 1
        if self._pending and self._cycles_since_command >= self._cycles_per_command:
            command = self._pending.popleft()
            self._cycles_since_command = 0
        from_schedule = self._scheduled.pop(self._cycle, None)
        late_here = self._late_marks.pop(self._cycle, 0)
        if late_here:
            self._late += late_here
            self._stream_late += late_here
        if from_schedule is not None:
            # dc: the command due this cycle, whatever the queue holds.
            command = from_schedule
            self._cycles_since_command = 0
        enabled = [d.state is _S.OPERATION_ENABLED for d in self._drives]

        if command is not None and any(enabled):
            q_cmd, v_cmd = command
            self._last_command_at_rest = bool(
                np.all(np.abs(v_cmd) <= cfg.watchdog_rest_velocity_rad_s))
            self._watchdog_armed = True
            qmin, qmax = cfg.position_min_rad, cfg.position_max_rad
            for i in range(n):
                if enabled[i] and not qmin[i] <= q_cmd[i] <= qmax[i]:
                    self._fault(i, FaultCode.POSITION_LIMIT,
                                f"command {q_cmd[i]:.6g} rad outside [{qmin[i]:.6g}, "
                                f"{qmax[i]:.6g}] rad")
        elif (command is None and not self._pending and not self._scheduled
              and self._watchdog_armed and any(enabled)):
            gap = self._clock() - self._last_arrival_s
            stalled = cfg.watchdog_trip_at_rest or not self._last_command_at_rest
            if gap > cfg.watchdog_timeout_s and stalled:
                self._watchdog_armed = False
                for i in range(n):
                    if enabled[i]:
                        self._fault(i, FaultCode.COMMAND_WATCHDOG,
                                    f"no command for {gap * 1e3:.1f} ms (timeout "
                                    f"{cfg.watchdog_timeout_s * 1e3:.1f} ms) while enabled")

        stopped = self._model.is_stopped()
        for i, drive in enumerate(self._drives):
            word = self._master_controlword(i, drive, bool(stopped[i]))
            self._controlword[i] = word
            drive.update(word, motion_stopped=bool(stopped[i]))
            if drive.transition == 15:
                self._fault_latched[i] = False

        modes = [self._mode(d.state) for d in self._drives]
        if command is not None and DriveMode.TRACK in modes:
            self._model.push_command(*command)
            self._applied += 1
            if from_schedule is not None:
                self._stream_applied += 1
        sample = self._model.step(modes)
        fe = sample.following_error_rad
        for i in range(n):
            if modes[i] is DriveMode.TRACK:
                self._max_following_error[i] = max(self._max_following_error[i], abs(fe[i]))
                if abs(fe[i]) > cfg.following_error_limit_rad:
                    self._fault(i, FaultCode.FOLLOWING_ERROR,
                                f"following error {fe[i]:.6g} rad beyond "
                                f"{cfg.following_error_limit_rad:.6g} rad")
        self._sample_position = sample.position_rad
        self._sample_velocity = sample.velocity_rad_s
        self._sample_demand = sample.demand_position_rad
        self._sample_following_error = fe
        if from_schedule is not None:
            # dc: the watchdog measures gaps from the cycle a command was due
            # (servo time with the default clock), not from its arrival.
            self._last_arrival_s = self._clock()
        self._cycle += 1
        if self._sample_every and self._cycle % self._sample_every == 0:
            self._samples.append((self._cycle * cfg.drive.servo_period_s,
                                  sample.position_rad, sample.velocity_rad_s))

    def _fault(self, i: int, code: FaultCode, message: str) -> None:
        if self._fault_latched[i]:
            return
        self._fault_latched[i] = True
        self._drives[i].raise_fault()
        self._target[i] = _Target.DISABLED
        self._last_fault[i] = code
        self._last_fault_message[i] = message
        self._fault_count[i] += 1
        if self.config.stop_all_on_fault:
            self._target = [_Target.DISABLED] * self.config.n_joints
            self._watchdog_armed = False

    def _master_controlword(self, i: int, drive: Cia402Drive, stopped: bool) -> int:
        state = drive.state
        if state is _S.FAULT:
            if self._reset_request[i]:
                self._reset_request[i] = False
                return cia402.CW_CMD_FAULT_RESET
            return cia402.CW_CMD_DISABLE_VOLTAGE
        if self._target[i] is _Target.ENABLED:
            return {
                _S.SWITCH_ON_DISABLED: cia402.CW_CMD_SHUTDOWN,
                _S.READY_TO_SWITCH_ON: cia402.CW_CMD_SWITCH_ON,
            }.get(state, cia402.CW_CMD_ENABLE_OPERATION)
        # Disabling: ramp down with a quick stop before the power goes off.
        if state is _S.OPERATION_ENABLED or (state is _S.QUICK_STOP_ACTIVE and not stopped):
            return cia402.CW_CMD_QUICK_STOP
        return cia402.CW_CMD_DISABLE_VOLTAGE

    @staticmethod
    def _mode(state: Cia402State) -> DriveMode:
        if state is _S.OPERATION_ENABLED:
            return DriveMode.TRACK
        if state in (_S.QUICK_STOP_ACTIVE, _S.FAULT_REACTION_ACTIVE):
            return DriveMode.STOP
        return DriveMode.HOLD

    def run_until(self, time_s: float, max_cycles: int = 1000) -> int:
        """Run the cycles that end at or before servo time ``time_s``.

        Parameters
        ----------
        time_s : float
            Servo time (s) to catch up to.
        max_cycles : int
            At most this many cycles per call (the caller comes back).

        Returns
        -------
        int
            Cycles run.
        """
        period = self.config.drive.servo_period_s
        done = 0
        while done < max_cycles:
            with self._lock:
                if (self._cycle + 1) * period > time_s + 1e-9:
                    break
                self._cycle_locked()
            done += 1
        return done

    @property
    def time_s(self) -> float:
        """float: servo time (s) reached, ``cycle * servo_period_s``."""
        with self._lock:
            return self._cycle * self.config.drive.servo_period_s

    def drain_samples(self) -> list[tuple[float, np.ndarray, np.ndarray]]:
        """Return and forget the kept joint states (see ``sample_every_cycles``).

        Returns
        -------
        list of tuple
            ``(time_s, position_rad, velocity_rad_s)`` in cycle order: servo
            time at the end of the cycle and read-only arrays of shape (n,).
            At most :data:`MAX_STORED_SAMPLES`; older ones were dropped.
        """
        with self._lock:
            samples = list(self._samples)
            self._samples.clear()
        return samples

    # -- reading --------------------------------------------------------------

    def snapshot(self) -> BridgeSnapshot:
        """Return the :class:`BridgeSnapshot` of the last cycle."""
        with self._lock:
            return self._snapshot_locked()

    def _snapshot_locked(self) -> BridgeSnapshot:
        cfg = self.config
        drives = []
        for i, drive in enumerate(self._drives):
            fault_active = drive.state in (_S.FAULT, _S.FAULT_REACTION_ACTIVE)
            code = self._last_fault[i] if fault_active else FaultCode.NONE
            word = drive.statusword(
                following_error=code is FaultCode.FOLLOWING_ERROR,
                internal_limit=code is FaultCode.POSITION_LIMIT)
            drives.append(DriveDiagnostics(
                name=cfg.joint_names[i], state=drive.state, statusword=word,
                controlword=self._controlword[i],
                mode_of_operation=cia402.MODE_CYCLIC_SYNCHRONOUS_POSITION,
                position_rad=float(self._sample_position[i]),
                velocity_rad_s=float(self._sample_velocity[i]),
                demand_position_rad=float(self._sample_demand[i]),
                following_error_rad=float(self._sample_following_error[i]),
                max_following_error_rad=float(self._max_following_error[i]),
                fault_active=fault_active, last_fault=self._last_fault[i],
                last_fault_message=self._last_fault_message[i],
                fault_count=self._fault_count[i]))
        return BridgeSnapshot(
            cycle=self._cycle, time_s=self._cycle * cfg.drive.servo_period_s,
            joint_names=cfg.joint_names, position_rad=self._sample_position,
            velocity_rad_s=self._sample_velocity, drives=tuple(drives),
            commands_received=self._received, commands_applied=self._applied,
            commands_rejected=self._rejected, watchdog_armed=self._watchdog_armed,
            commands_skipped=self._skipped, commands_late=self._late,
            stream_start_s=self._stream_start, stream_commands_applied=self._stream_applied,
            stream_commands_late=self._stream_late)


@dataclass(frozen=True)
class RunnerStats:
    """Timing of a :class:`PeriodicRunner` (seconds).

    Attributes
    ----------
    cycles : int
        Calls made.
    late_cycles : int
        Calls that started more than one period after their deadline.
    max_lateness_s : float
        Largest start time minus deadline.
    resyncs : int
        Times the schedule was moved forward after falling far behind.
    """

    cycles: int
    late_cycles: int
    max_lateness_s: float
    resyncs: int


class PeriodicRunner:
    """Call a function periodically from its own thread on absolute deadlines.

    Deadline ``k`` is ``t0 + k * period_s`` on ``time.monotonic``, so
    sleeping errors never accumulate into drift. A call that starts late is
    still made (the simulated clock advances one period per call); if the
    thread falls more than ``max_catch_up`` periods behind, the schedule is
    moved to now and the jump counted in :class:`RunnerStats`.

    Parameters
    ----------
    period_s : float
        > 0.
    function : callable
        Called with no arguments; an exception stops the runner and is
        kept in ``error``.
    name : str
        Thread name.
    max_catch_up : int
        >= 1.
    clock : callable, optional
        Returns seconds; default ``time.monotonic``.
    sleep : callable, optional
        ``sleep(seconds)``; default: a wait that :meth:`stop` interrupts.
        (Both are injectable so the schedule can be tested without time.)
    """

    def __init__(self, period_s: float, function: Callable[[], object], name: str = "periodic",
                 max_catch_up: int = 50, clock: Callable[[], float] | None = None,
                 sleep: Callable[[float], object] | None = None) -> None:
        if not (math.isfinite(period_s) and period_s > 0.0):
            raise ValueError(f"period_s must be a finite number > 0, got {period_s}")
        if int(max_catch_up) < 1:
            raise ValueError(f"max_catch_up must be >= 1, got {max_catch_up}")
        self._period = float(period_s)
        self._function = function
        self._max_catch_up = int(max_catch_up)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._stats_lock = threading.Lock()
        self._cycles = 0
        self._late = 0
        self._max_lateness = 0.0
        self._resyncs = 0
        self.error: Exception | None = None
        self._clock: Callable[[], float] = time.monotonic if clock is None else clock
        self._sleep: Callable[[float], object] = self._stop.wait if sleep is None else sleep

    def start(self) -> None:
        """Start the thread."""
        self._thread.start()

    def stop(self, timeout_s: float = 1.0) -> None:
        """Stop the thread and wait up to ``timeout_s`` for it to end.

        Called from the function itself, it only asks the loop to end.
        """
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout_s)

    @property
    def stats(self) -> RunnerStats:
        """RunnerStats: timing so far."""
        with self._stats_lock:
            return RunnerStats(self._cycles, self._late, self._max_lateness, self._resyncs)

    def _run(self) -> None:
        period = self._period
        clock = self._clock
        t0 = clock()
        k = 0
        while not self._stop.is_set():
            deadline = t0 + k * period
            delay = deadline - clock()
            if delay > 0.0:
                self._sleep(delay)
                if self._stop.is_set():
                    break
            lateness = clock() - deadline
            try:
                self._function()
            except Exception as exc:  # noqa: BLE001 - kept for the owner to report
                self.error = exc
                break
            with self._stats_lock:
                self._cycles += 1
                self._max_lateness = max(self._max_lateness, lateness)
                if lateness > period:
                    self._late += 1
            k += 1
            if lateness > self._max_catch_up * period:
                with self._stats_lock:
                    self._resyncs += 1
                t0 = clock()
                k = 1


__all__ = ["CLOCK_MODES", "MISSED_FRAME_POLICIES", "BridgeConfig", "BridgeSnapshot",
           "DriveDiagnostics", "FaultCode",
           "PeriodicRunner", "RunnerStats", "ServoBridge"]
