"""The jerk-limited time-optimal parametrisation of a joint path (method ``optimal``).

The yardstick of every other method: the shortest motion ``s(t)`` along the
same joint path ``q(s)`` under the same constraints as TOAS,

* joint velocity ``|q'(s) sd| <= qd_lim``,
* joint acceleration ``|q'(s) sdd + q''(s) sd^2| <= qdd_lim``,
* path acceleration ``|sdd| <= a_max`` and jerk ``|sddd| <= j_max``,
* ``sd <= v_cap`` only when the request keeps ``v_max`` hard,
* the requested speeds at both ends (and ``sdd = 0`` there: with a finite
  jerk a motion that starts from rest starts with zero acceleration),

found by direct transcription and IPOPT (through CasADi).

The same transcription also bounds what a *family* of motions can reach:
:func:`plan_optimal`'s ``zero_acceleration_s`` imposes ``sdd = 0`` at given
arc lengths and ``speed_caps`` an upper bound on ``sd`` there. With ``sdd = 0``
at a segmented method's boundaries the optimum is the fastest motion that any
chain of profiles resting their acceleration at those boundaries can give;
with the method's own boundary speeds as caps as well, the fastest that any
profile shape inside those segments can give (both are tabulated by
:mod:`toas_planner.benchmarks.shape_gap`).

Transcription (s-domain, nodes ``s_0 < ... < s_N`` fixed): variables are
the speed ``x_k = sd(s_k)`` and acceleration ``a_k = sdd(s_k)`` at the
nodes and the time ``h_k`` spent on each interval. Inside an interval the
jerk is constant, ``j_k = (a_{k+1} - a_k) / h_k``, so ``s(t)`` is a cubic and
the two integration conditions are exact::

    x_{k+1} = x_k + h_k (a_k + a_{k+1}) / 2
    s_{k+1} - s_k = x_k h_k + h_k^2 (2 a_k + a_{k+1}) / 6

The jerk bound ``|a_{k+1} - a_k| <= j_max h_k`` is linear, the joint
velocity bound a bound on ``x_k``, the joint acceleration bound two
inequalities per (node, joint) that can be active (pairs whose worst case
``|q'| a_max + |q''| x_max^2`` lies inside the limit are dropped). The
objective is ``sum h_k``.

The constraints hold at the nodes; the output is verified at its own 5 ms
samples (finite differences, like every method). Where a sample breaks a
limit, the nodes around it get a tightened limit and the samples' arc
lengths become nodes, and the problem is solved again from the previous
solution (``max_refinements`` passes). Without ``j_max`` (``jerk_limited``
False) the same transcription gives the jerk-unlimited optimum, the lower
bound TOPP-RA also computes.
"""

import time
from dataclasses import dataclass
from typing import Any, Optional, Sequence

import numpy as np

from toas_planner.arrays import readonly as _readonly
from toas_planner.kinematics.joint_limits import JointLimits
from toas_planner.kinematics.joint_path import JointPath
from toas_planner.planner.joint_samples import JointSamples, map_to_joints
from toas_planner.planner.sampling import PathMotion
from toas_planner.planner.scheduler import SchedulingProblem, WholePathScheduler
from toas_planner.planner.verify import limit_ratios, verify_samples

#: Default node spacing of the transcription (m).
GRID_M = 1e-3

#: At least this many intervals, whatever the path's length (tiny paths).
MIN_INTERVALS = 60

#: Limits are first asked for at this fraction, so that what happens between
#: the nodes (the constraints hold at the nodes only) rarely needs a repair.
INITIAL_LIMIT_SCALE = 0.9995

#: Each refinement tightens the limits around a violating sample by this
#: factor beyond the measured excess.
REFINE_MARGIN = 0.998

#: Relative margin on a_max and j_max against IPOPT's constraint tolerance.
_END_EFFECTOR_MARGIN = 1e-4

#: Smallest interval time IPOPT may choose (s); keeps 1/h finite.
_MIN_H = 1e-9


@dataclass(frozen=True)
class OptimalResult:
    """Outcome of :func:`plan_optimal`.

    Attributes
    ----------
    ok : bool
        True when IPOPT converged and the 5 ms samples respect every limit.
    message : str
        Empty on success; otherwise why (solver status, or the first
        remaining violation with its arc length and joint).
    motion : PathMotion or None
        ``s(t)``, ``sd``, ``sdd`` every ``ts`` (also when not ``ok`` but a
        solution exists, for review).
    duration : float or None
        Continuous duration of the optimum (s).
    nodes : int
        Transcription nodes of the last solve.
    refinements : int
        Solves after the first.
    solver_status : str
        IPOPT's return status of the last solve.
    solve_time : float
        Wall time of all IPOPT solves (s).
    """

    ok: bool
    message: str
    motion: Optional[PathMotion] = None
    duration: Optional[float] = None
    nodes: int = 0
    refinements: int = 0
    solver_status: str = ""
    solve_time: float = 0.0


def _initial_guess(s: np.ndarray, x_max: np.ndarray, a_lim: float, v_start: float,
                   v_end: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return a speed profile below the bounds: forward/backward pass at ``a_lim``."""
    ds = np.diff(s)
    b_max = x_max ** 2
    b = b_max.copy()
    b[0] = min(b[0], v_start ** 2)
    b[-1] = min(b[-1], v_end ** 2)
    for k in range(len(ds)):
        b[k + 1] = min(b[k + 1], b[k] + 2.0 * a_lim * ds[k])
    for k in range(len(ds) - 1, -1, -1):
        b[k] = min(b[k], b[k + 1] + 2.0 * a_lim * ds[k])
    x = np.sqrt(np.maximum(b, 0.0))
    x[0], x[-1] = v_start, v_end
    # Interval times of constant acceleration; a floor where both ends rest.
    h = 2.0 * ds / np.maximum(x[:-1] + x[1:], 1e-12)
    h = np.minimum(h, np.sqrt(2.0 * ds / a_lim) * 4.0)
    a = np.zeros_like(x)
    a[1:-1] = (x[2:] - x[:-2]) / (h[1:] + h[:-1])
    return x, a, h


class _Transcription:
    """One NLP on fixed nodes; solved by IPOPT through CasADi."""

    def __init__(self, s: np.ndarray, qp: np.ndarray, qpp: np.ndarray, vel: np.ndarray,
                 acc: np.ndarray, scale: np.ndarray, a_max: float, j_max: float | None,
                 v_cap: float | None, v_start: float, v_end: float,
                 ipopt_options: dict[str, Any], zero_acceleration: np.ndarray,
                 cap_nodes: np.ndarray, cap_speeds: np.ndarray) -> None:
        import casadi  # only this method needs it; keep the core import light

        self.s = s
        n = s.size
        ds = np.diff(s)
        vel_k = vel[None, :] * scale[:, None]
        acc_k = acc[None, :] * scale[:, None]
        with np.errstate(divide="ignore"):
            x_max = np.min(np.where(np.abs(qp) > 0, vel_k / np.abs(qp), np.inf), axis=1)
            # The speed at which q''' sd^2 alone uses the whole limit.
            x_acc = np.min(np.where(np.abs(qpp) > 0, np.sqrt(acc_k / np.abs(qpp)), np.inf),
                           axis=1)
        # x_acc is no bound (q' sdd can offset q'' sd^2), only a guess.
        self.x_guess_max = np.minimum(x_max, x_acc)
        if v_cap is not None:
            x_max = np.minimum(x_max, v_cap)
        # Caps at given nodes (speed_caps); the guess below stays under them too.
        x_max[cap_nodes] = np.minimum(x_max[cap_nodes], cap_speeds)
        x_max = np.minimum(x_max, 1e3)
        self.x_max = x_max
        self.x_guess_max = np.minimum(self.x_guess_max, x_max)
        # Joint pairs that can be active at all.
        worst = np.abs(qp) * a_max + np.abs(qpp) * x_max[:, None] ** 2
        k_idx, i_idx = np.nonzero(worst > acc_k * (1.0 - 1e-12))
        x = casadi.SX.sym("x", n)
        a = casadi.SX.sym("a", n)
        h = casadi.SX.sym("h", n - 1)
        g = [x[1:] - x[:-1] - 0.5 * h * (a[:-1] + a[1:]),
             (x[:-1] * h + h * h * (2.0 * a[:-1] + a[1:]) / 6.0) / ds - 1.0]
        lbg = [np.zeros(n - 1), np.zeros(n - 1)]
        ubg = [np.zeros(n - 1), np.zeros(n - 1)]
        if j_max is not None:
            # IPOPT meets constraints to ~1e-8 absolute: a relative margin
            # keeps the jerk of the output at or below j_max.
            j_eff = j_max * (1.0 - _END_EFFECTOR_MARGIN)
            g += [(a[1:] - a[:-1]) / j_eff - h, (a[1:] - a[:-1]) / j_eff + h]
            lbg += [np.full(n - 1, -np.inf), np.zeros(n - 1)]
            ubg += [np.zeros(n - 1), np.full(n - 1, np.inf)]
        if k_idx.size:
            # Scaled by the limit so every row is O(1).
            coef_a = qp[k_idx, i_idx] / acc_k[k_idx, i_idx]
            coef_b = qpp[k_idx, i_idx] / acc_k[k_idx, i_idx]
            xk = x[k_idx.tolist()]
            ak = a[k_idx.tolist()]
            g.append(coef_a * ak + coef_b * xk * xk)
            lbg.append(-np.ones(k_idx.size))
            ubg.append(np.ones(k_idx.size))
        lbx_x = np.zeros(n)
        ubx_x = x_max.copy()
        lbx_x[0] = ubx_x[0] = v_start
        lbx_x[-1] = ubx_x[-1] = v_end
        lbx_a = np.full(n, -a_max * (1.0 - _END_EFFECTOR_MARGIN))
        ubx_a = -lbx_a
        if j_max is not None:
            lbx_a[0] = ubx_a[0] = lbx_a[-1] = ubx_a[-1] = 0.0
        lbx_a[zero_acceleration] = ubx_a[zero_acceleration] = 0.0
        self.lbx = np.concatenate([lbx_x, lbx_a, np.full(n - 1, _MIN_H)])
        self.ubx = np.concatenate([ubx_x, ubx_a, np.full(n - 1, np.inf)])
        self.lbg = np.concatenate(lbg)
        self.ubg = np.concatenate(ubg)
        self.n = n
        self.n_joint_rows = int(k_idx.size)
        nlp = {"x": casadi.vertcat(x, a, h), "f": casadi.sum1(h), "g": casadi.vertcat(*g)}
        self.solver = casadi.nlpsol("optimal", "ipopt", nlp, {
            "ipopt": ipopt_options, "print_time": False})

    def solve(self, x0: np.ndarray, a0: np.ndarray,
              h0: np.ndarray) -> tuple[str, bool, np.ndarray, np.ndarray, np.ndarray]:
        """Solve from a guess; return (status, success, x, a, h)."""
        guess = np.concatenate([np.clip(x0, self.lbx[:self.n], self.ubx[:self.n]),
                                np.clip(a0, self.lbx[self.n:2 * self.n],
                                        self.ubx[self.n:2 * self.n]),
                                np.maximum(h0, 10 * _MIN_H)])
        sol = self.solver(x0=guess, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        stats = self.solver.stats()
        z = np.asarray(sol["x"]).ravel()
        n = self.n
        return (str(stats.get("return_status", "")), bool(stats.get("success", False)),
                z[:n], z[n:2 * n], z[2 * n:])


def sample_cubic_motion(s_nodes: np.ndarray, x: np.ndarray, a: np.ndarray, h: np.ndarray,
                        length: float, ts: float) -> PathMotion:
    """Sample the transcription's piecewise-cubic ``s(t)`` every ``ts``.

    Parameters
    ----------
    s_nodes : numpy.ndarray
        (N+1,) node arc lengths (m).
    x, a : numpy.ndarray
        (N+1,) speed (m/s) and acceleration (m/s^2) at the nodes.
    h : numpy.ndarray
        (N,) interval durations (s).
    length : float
        Path length (m); samples are clipped to [0, length].
    ts : float
        Sampling period (s).

    Returns
    -------
    PathMotion
        One segment; past the continuous end the motion holds the end state.
    """
    starts = np.concatenate([[0.0], np.cumsum(h)])
    total = float(starts[-1])
    steps = int(np.ceil(total / ts - 1e-9)) if total > 0 else 0
    t = np.arange(steps + 1) * ts
    k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, h.size - 1)
    tau = np.minimum(t - starts[k], h[k])
    jerk = (a[k + 1] - a[k]) / h[k]
    s = s_nodes[k] + x[k] * tau + a[k] * tau ** 2 / 2 + jerk * tau ** 3 / 6
    sd = x[k] + a[k] * tau + jerk * tau ** 2 / 2
    sdd = a[k] + jerk * tau
    after = t >= total
    s[after], sd[after], sdd[after] = length, x[-1], 0.0
    # Clipping only removes rounding: the equality constraints make s
    # continuous and increasing up to IPOPT's tolerance.
    s = np.maximum.accumulate(np.clip(s, 0.0, length))
    sd = np.maximum(sd, 0.0)
    return PathMotion(_readonly(t), _readonly(s), _readonly(sd), _readonly(sdd),
                      _readonly(np.zeros(t.size), int), _readonly([0.0, total]), float(ts))


def plan_optimal(joint_path: JointPath, length: float, limits: JointLimits, a_max: float,
                 j_max: float | None, ts: float,
                 v_start: float = 0.0, v_end: float = 0.0, v_cap: float | None = None,
                 grid_m: float = GRID_M, jerk_limited: bool = True, max_refinements: int = 8,
                 ipopt_options: dict[str, Any] | None = None,
                 initial_scale: float = INITIAL_LIMIT_SCALE, *,
                 zero_acceleration_s: Sequence[float] = (),
                 speed_caps: Sequence[tuple[float, float]] = ()) -> OptimalResult:
    """Time-optimal (jerk-limited) parametrisation of a joint path.

    Parameters
    ----------
    joint_path : JointPath
        ``q(s, order)`` for orders 0-2 on [0, length].
    length : float
        Path arc length (m), > 0.
    limits : JointLimits
        Joint position (rad), velocity (rad/s) and acceleration (rad/s^2)
        limits; the samples are verified against all of them.
    a_max : float
        Path acceleration bound (m/s^2).
    j_max : float
        Path jerk bound (m/s^3); ignored when ``jerk_limited`` is False.
    ts : float
        Output sampling period (s).
    v_start, v_end : float, optional
        Path speed at the ends (m/s).
    v_cap : float, optional
        Hard path-speed cap (m/s).
    grid_m : float, optional
        Node spacing (m); the joint path's own nodes are added, so sharp
        features the IK refined are resolved.
    jerk_limited : bool, optional
        False drops the jerk bound and the zero end accelerations: the
        jerk-unlimited optimum (a lower bound of every method).
    max_refinements : int, optional
        Re-solves allowed to remove violations at the 5 ms samples.
    ipopt_options : dict, optional
        Extra IPOPT options.
    initial_scale : float, optional
        Fraction of the joint limits asked for at every node in the first
        solve (1 for a bound: see :func:`jerk_unlimited_bound`).
    zero_acceleration_s : sequence of float, optional
        Arc lengths (m), each inside (0, length), where ``sdd = 0`` is
        imposed; each becomes a node (the bound of a chain of profiles that
        rest their acceleration there).
    speed_caps : sequence of (float, float), optional
        ``(s, v)`` pairs: ``sd(s) <= v`` at arc length ``s`` (m, inside
        (0, length)), ``v`` (m/s) >= 0; each ``s`` becomes a node.

    Returns
    -------
    OptimalResult

    Raises
    ------
    ValueError
        A bad argument, named (``zero_acceleration_s[k]``, ``speed_caps[k]``
        ...).
    """
    for name, value in (("length", length), ("a_max", a_max), ("ts", ts), ("grid_m", grid_m)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    if jerk_limited and (j_max is None or not (np.isfinite(j_max) and j_max > 0)):
        raise ValueError(f"j_max must be finite and > 0, got {j_max!r}")
    options = {"print_level": 0, "sb": "yes", "tol": 1e-9, "acceptable_tol": 1e-6,
               "max_iter": 3000, "mu_strategy": "adaptive"}
    options.update(ipopt_options or {})
    zero_s, cap_s, cap_v = _node_constraints(zero_acceleration_s, speed_caps, length)
    points = np.union1d(zero_s, cap_s)
    vel = np.asarray(limits.velocity, dtype=float)
    acc = np.asarray(limits.acceleration, dtype=float)
    n_grid = max(int(np.ceil(length / grid_m)), MIN_INTERVALS) + 1
    nodes = np.union1d(np.linspace(0.0, length, n_grid),
                       np.clip(joint_path.s_nodes, 0.0, length))
    nodes = _with_points(_merge_close(nodes, 1e-3 * length / n_grid), points,
                         1e-3 * length / n_grid)
    if not 0.0 < initial_scale <= 1.0:
        raise ValueError(f"initial_scale must be in (0, 1], got {initial_scale!r}")
    scale = np.full(nodes.size, float(initial_scale))
    guess = None
    solve_time = 0.0
    status = ""
    motion = None
    message = ""
    for refinement in range(max_refinements + 1):
        qp = np.asarray(joint_path.q(nodes, 1), dtype=float)
        qpp = np.asarray(joint_path.q(nodes, 2), dtype=float)
        nlp = _Transcription(nodes, qp, qpp, vel, acc, scale, a_max,
                             j_max if jerk_limited else None, v_cap, v_start, v_end, options,
                             _node_index(nodes, zero_s), _node_index(nodes, cap_s), cap_v)
        if guess is None:
            qp_peak = np.maximum(np.abs(qp).max(axis=0), 1e-12)
            a_lim = 0.25 * min(a_max, float(np.min(acc / qp_peak)))
            start = _initial_guess(nodes, nlp.x_guess_max * 0.8, a_lim, v_start, v_end)
        else:
            start = _interpolate_guess(guess, nodes)
        t0 = time.perf_counter()
        status, success, x, a, h = nlp.solve(*start)
        solve_time += time.perf_counter() - t0
        if not success:
            return OptimalResult(False, f"optimal: IPOPT did not converge ({status}) on "
                                        f"{nodes.size} nodes", motion, None, nodes.size,
                                 refinement, status, solve_time)
        guess = (nodes, x, a, h)
        motion = sample_cubic_motion(nodes, x, a, h, length, ts)
        joints = map_to_joints(joint_path, motion.s, motion.sd, motion.sdd)
        # Finite differences and the analytic chain-rule values, as every
        # method's output is verified.
        report = verify_samples(joints.q, ts, limits, s=motion.s, qd=joints.qd, qdd=joints.qdd)
        duration = float(np.sum(h))
        if report.ok:
            return OptimalResult(True, "", motion, duration, nodes.size, refinement, status,
                                 solve_time)
        assert report.first_violation is not None  # a report that is not ok has one
        message = (f"optimal: {report.n_violations} violations at the {ts * 1e3:g} ms samples "
                   f"after {refinement} refinements; first: "
                   f"{report.first_violation.describe()}")
        refined, scale = _refine(nodes, scale, motion, joints, ts, limits)
        nodes = _with_points(refined, points, 1e-9)
        scale = np.interp(nodes, refined, scale)
    return OptimalResult(False, message, motion, float(np.sum(h)), nodes.size,
                         max_refinements, status, solve_time)


def _node_constraints(zero_acceleration_s: Sequence[float],
                      speed_caps: Sequence[tuple[float, float]], length: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate the node constraints; return (zero-acceleration s, cap s, cap v), sorted."""
    def inside(name: str, value: Any) -> float:
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a number, got {value!r}") from None
        if not (np.isfinite(x) and 0.0 < x < length):
            raise ValueError(f"{name} = {value!r} m must be inside (0, length = {length!r} m)")
        return x

    for name, value in (("zero_acceleration_s", zero_acceleration_s), ("speed_caps", speed_caps)):
        if isinstance(value, (str, bytes)) or np.ndim(value) == 0:
            raise ValueError(f"{name} must be a sequence, got {value!r}")
    zero = [inside(f"zero_acceleration_s[{k}]", v) for k, v in enumerate(zero_acceleration_s)]
    caps: dict[float, float] = {}
    for k, pair in enumerate(speed_caps):
        if np.ndim(pair) != 1 or np.size(pair) != 2:
            raise ValueError(f"speed_caps[{k}] must be an (s, v) pair, got {pair!r}")
        s_k = inside(f"speed_caps[{k}][0]", pair[0])
        try:
            v_k = float(pair[1])
        except (TypeError, ValueError):
            raise ValueError(f"speed_caps[{k}][1] must be a number, got {pair[1]!r}") from None
        if not (np.isfinite(v_k) and v_k >= 0.0):
            raise ValueError(f"speed_caps[{k}][1] = {pair[1]!r} m/s must be finite and >= 0")
        caps[s_k] = min(v_k, caps.get(s_k, np.inf))
    cap_s = np.array(sorted(caps), dtype=float)
    return (np.unique(np.asarray(zero, dtype=float)), cap_s,
            np.array([caps[x] for x in cap_s], dtype=float))


def _with_points(nodes: np.ndarray, points: np.ndarray, min_gap: float) -> np.ndarray:
    """Return ``nodes`` with every point as a node; nodes within ``min_gap`` of one are dropped."""
    if points.size == 0:
        return nodes
    near = np.zeros(nodes.size, dtype=bool)
    for p in points:
        near |= np.abs(nodes - p) <= min_gap
    near[0] = near[-1] = False  # the path's ends stay (points lie inside)
    return np.union1d(nodes[~near], points)


def _node_index(nodes: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Return the indices of ``points`` in ``nodes`` (each is a node: :func:`_with_points`)."""
    idx = np.searchsorted(nodes, points)
    assert np.array_equal(nodes[idx], points), "every constrained point is a node"
    return idx


def _merge_close(nodes: np.ndarray, min_gap: float) -> np.ndarray:
    keep = np.concatenate([[True], np.diff(nodes) > min_gap])
    keep[-1] = True
    out = nodes[keep]
    if out.size >= 2 and out[-1] - out[-2] <= min_gap:
        out = np.delete(out, -2)
    return out


def _interpolate_guess(guess: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                       nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Carry a solution (nodes, x, a, h) over to new nodes."""
    old_nodes, x, a, h = guess
    x_new = np.interp(nodes, old_nodes, x)
    a_new = np.interp(nodes, old_nodes, a)
    t_old = np.concatenate([[0.0], np.cumsum(h)])
    t_new = np.interp(nodes, old_nodes, t_old)
    h_new = np.maximum(np.diff(t_new), 10 * _MIN_H)
    return x_new, a_new, h_new


def _refine(nodes: np.ndarray, scale: np.ndarray, motion: PathMotion, joints: JointSamples,
            ts: float, limits: JointLimits) -> tuple[np.ndarray, np.ndarray]:
    """Tighten the limits around violating samples and add their arc lengths as nodes."""
    ratios = limit_ratios(joints.q, ts, limits, qd=joints.qd, qdd=joints.qdd)
    analytic_v, analytic_a = ratios.analytic_velocity, ratios.analytic_acceleration
    assert analytic_v is not None and analytic_a is not None  # qd, qdd were given
    worst = np.max(np.stack([ratios.velocity.max(axis=1), ratios.acceleration.max(axis=1),
                             analytic_v.max(axis=1), analytic_a.max(axis=1)]), axis=0)
    bad = np.flatnonzero(worst > 1.0)
    s = np.asarray(motion.s)
    lo = s[np.maximum(bad - 1, 0)]
    hi = s[np.minimum(bad + 1, s.size - 1)]
    new_nodes = np.union1d(nodes, _merge_close(np.unique(s[bad]), 1e-9))
    new_nodes = _merge_close(new_nodes, 1e-9)
    new_scale = np.interp(new_nodes, nodes, scale)
    for k, a_, b_ in zip(bad, lo, hi):
        width = max(b_ - a_, 1e-9)
        inside = (new_nodes >= a_ - width) & (new_nodes <= b_ + width)
        new_scale[inside] = np.minimum(new_scale[inside],
                                       new_scale[inside] / worst[k] * REFINE_MARGIN)
    return new_nodes, new_scale


def jerk_unlimited_bound(joint_path: JointPath, length: float, limits: JointLimits,
                         a_max: float, v_start: float = 0.0, v_end: float = 0.0,
                         v_cap: float | None = None, grid_m: float = GRID_M) -> float | None:
    """Duration of the jerk-unlimited optimum with the limits held at the nodes (s).

    No method under the same joint and path-acceleration limits can be
    faster by more than the discretisation error (no jerk bound, no end
    accelerations, the full limits, no tightening for the 5 ms samples).

    Parameters
    ----------
    joint_path, length, limits, a_max, v_start, v_end, v_cap, grid_m
        As :func:`plan_optimal`.

    Returns
    -------
    float or None
        None when IPOPT did not converge.
    """
    result = plan_optimal(joint_path, length, limits, a_max, None, 0.005, v_start, v_end,
                          v_cap, grid_m, jerk_limited=False, max_refinements=0,
                          initial_scale=1.0)
    return result.duration if result.solver_status in _CONVERGED else None


#: IPOPT statuses whose solution is an optimum.
_CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


class OptimalScheduler(WholePathScheduler):
    """The jerk-limited time-optimal parametrisation (the yardstick of every method)."""

    name = "optimal"
    label = "optimal"
    # A result is returned as a success only when its 5 ms samples respect
    # every joint limit; otherwise the plan fails with where and which joint.
    feasible_by_construction = True
    description = ("jerk-limited time optimum under the same constraints as TOAS "
                   "(direct transcription, IPOPT)")

    def plan_motion(self, problem: SchedulingProblem) -> tuple[PathMotion | None, str]:
        """Solve the transcription on q(s); the base maps and verifies the samples."""
        ee = problem.ee_limits
        result = plan_optimal(problem.joint_path, problem.path_length, problem.limits,
                              ee.a_max, ee.j_max, problem.ts, problem.v_start, problem.v_end,
                              ee.v_max if problem.v_max_hard_cap else None)
        return result.motion, result.message
