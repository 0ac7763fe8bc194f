"""Compiled (numba) CLIK tracking of a serial chain: the samples that go as expected.

:func:`toas_planner.kinematics.clik.track_path_resumable` spends its time in
Python around Pinocchio: per sample a predictor, one to three Newton
corrector steps (each a frame Jacobian, a ``log3`` and a 6 x 6 solve) and the
derivatives q', q'' (two Cholesky solves and the Jacobian's time
variation), about 50 us a sample, a tenth of a TOAS plan over the path
suite. :func:`track_loop` runs the same steps for a
:class:`~toas_planner.kinematics.serial_chain.SerialChain` with its own
kinematics and stops at the first sample that does not go as expected (a
corrector that does not converge in its steps, a jump away from the
prediction, a Jacobian whose J J^T is not positive definite, a q' beyond
its bound, a rotation error too large for its ``log3``): the Python loop
then takes that sample with Pinocchio, its damped fallback and its
messages, and hands the next one back. The numbers are not Pinocchio's bit
for bit (another order of operations); tests compare the kinematics with
Pinocchio's to 1e-12 and whole tracked paths with the Pinocchio loop.

numba is a pinned dependency; import this module only where it is installed
(:data:`toas_planner.scurve.tables.HAVE_NUMBA`). Its on-disk cache keeps the
compiled code between processes.
"""

from typing import Any

import numba
import numpy as np

from toas_planner.kinematics.serial_chain import REVOLUTE, SerialChain

#: IEEE arithmetic as numpy does it (no ZeroDivisionError, no fast-math).
_jit: Any = numba.njit(cache=True, nogil=True, error_model="numpy")

#: Largest rotation error (cosine of its angle, from below) the compiled
#: ``log3`` takes; beyond it (angles over ~2.7 rad, only far from a
#: solution) the sample goes to Pinocchio.
_LOG3_MIN_COSINE = -0.9


@_jit
def forward(kinds: np.ndarray, axes: np.ndarray, placement_rotation: np.ndarray,
            placement_translation: np.ndarray, tool_rotation: np.ndarray,
            tool_translation: np.ndarray, q: np.ndarray, axis_world: np.ndarray,
            origin_world: np.ndarray, R_tool: np.ndarray,
            p_tool: np.ndarray) -> None:  # pragma: no cover - compiled
    """Forward kinematics: every joint's world axis and origin, and the tool pose.

    Parameters
    ----------
    kinds, axes, placement_rotation, placement_translation, tool_rotation, tool_translation
        The :class:`~toas_planner.kinematics.serial_chain.SerialChain` arrays.
    q : numpy.ndarray
        (n,) joint positions (rad or m).
    axis_world, origin_world : numpy.ndarray
        (n, 3) filled: joint ``j``'s unit axis and origin in the world (m).
    R_tool : numpy.ndarray
        (3, 3) filled: the tool frame's rotation in the world.
    p_tool : numpy.ndarray
        (3,) filled: its origin (m).
    """
    forward_into(kinds, axes, placement_rotation, placement_translation, tool_rotation,
                 tool_translation, q, axis_world, origin_world, R_tool, p_tool,
                 np.empty((3, 3, 3)))


@_jit
def forward_into(kinds: np.ndarray, axes: np.ndarray, placement_rotation: np.ndarray,
                 placement_translation: np.ndarray, tool_rotation: np.ndarray,
                 tool_translation: np.ndarray, q: np.ndarray, axis_world: np.ndarray,
                 origin_world: np.ndarray, R_tool: np.ndarray, p_tool: np.ndarray,
                 work: np.ndarray) -> None:  # pragma: no cover - compiled
    """:func:`forward` in the scratch space ``work`` (3, 3, 3), allocating nothing.

    :func:`track_loop` runs the kinematics two or three times a sample: the
    three small arrays a call allocated (and one per revolute joint) were
    about half of its time. The arithmetic is the same, in the same order
    (``p_tool`` holds the running origin until the tool offset is added).
    """
    n = kinds.shape[0]
    R = work[0]
    Rn = work[1]
    rot = work[2]
    p = p_tool
    for r in range(3):
        p[r] = 0.0
        for c in range(3):
            R[r, c] = 1.0 if r == c else 0.0
    for j in range(n):
        # The joint frame at q = 0: parent * placement.
        for r in range(3):
            acc = p[r]
            for c in range(3):
                acc += R[r, c] * placement_translation[j, c]
            origin_world[j, r] = acc
        for r in range(3):
            for c in range(3):
                acc = 0.0
                for k in range(3):
                    acc += R[r, k] * placement_rotation[j, k, c]
                Rn[r, c] = acc
        for r in range(3):
            acc = 0.0
            for c in range(3):
                acc += Rn[r, c] * axes[j, c]
            axis_world[j, r] = acc
            p[r] = origin_world[j, r]
        if kinds[j] == REVOLUTE:
            # Rn * Rot(axis, q): Rodrigues in the joint frame.
            ct = np.cos(q[j])
            st = np.sin(q[j])
            a0, a1, a2 = axes[j, 0], axes[j, 1], axes[j, 2]
            vt = 1.0 - ct
            rot[0, 0] = ct + a0 * a0 * vt
            rot[0, 1] = a0 * a1 * vt - a2 * st
            rot[0, 2] = a0 * a2 * vt + a1 * st
            rot[1, 0] = a1 * a0 * vt + a2 * st
            rot[1, 1] = ct + a1 * a1 * vt
            rot[1, 2] = a1 * a2 * vt - a0 * st
            rot[2, 0] = a2 * a0 * vt - a1 * st
            rot[2, 1] = a2 * a1 * vt + a0 * st
            rot[2, 2] = ct + a2 * a2 * vt
            for r in range(3):
                for c in range(3):
                    acc = 0.0
                    for k in range(3):
                        acc += Rn[r, k] * rot[k, c]
                    R[r, c] = acc
        else:
            for r in range(3):
                p[r] += axis_world[j, r] * q[j]
                for c in range(3):
                    R[r, c] = Rn[r, c]
    for r in range(3):
        acc = p[r]
        for c in range(3):
            acc += R[r, c] * tool_translation[c]
        p_tool[r] = acc
        for c in range(3):
            acc = 0.0
            for k in range(3):
                acc += R[r, k] * tool_rotation[k, c]
            R_tool[r, c] = acc


@_jit
def jacobian(kinds: np.ndarray, axis_world: np.ndarray, origin_world: np.ndarray,
             p_tool: np.ndarray, J: np.ndarray) -> None:  # pragma: no cover - compiled
    """Fill ``J`` (6, n): the tool's frame Jacobian, world-aligned at the tool origin.

    Rows 0-2 the tool origin's velocity, rows 3-5 the angular velocity, both
    in world axes (Pinocchio's ``LOCAL_WORLD_ALIGNED``).
    """
    n = kinds.shape[0]
    for j in range(n):
        a = axis_world[j]
        if kinds[j] == REVOLUTE:
            d0 = p_tool[0] - origin_world[j, 0]
            d1 = p_tool[1] - origin_world[j, 1]
            d2 = p_tool[2] - origin_world[j, 2]
            J[0, j] = a[1] * d2 - a[2] * d1
            J[1, j] = a[2] * d0 - a[0] * d2
            J[2, j] = a[0] * d1 - a[1] * d0
            J[3, j] = a[0]
            J[4, j] = a[1]
            J[5, j] = a[2]
        else:
            J[0, j] = a[0]
            J[1, j] = a[1]
            J[2, j] = a[2]
            J[3, j] = 0.0
            J[4, j] = 0.0
            J[5, j] = 0.0


@_jit
def jacobian_rate(kinds: np.ndarray, axis_world: np.ndarray, origin_world: np.ndarray,
                  p_tool: np.ndarray, J: np.ndarray, dq: np.ndarray,
                  dJ: np.ndarray) -> None:  # pragma: no cover - compiled
    """Fill ``dJ`` (6, n): d/dt of :func:`jacobian`'s ``J`` at joint velocity ``dq``.

    A joint's world axis turns with the angular velocity of the links before
    it; its origin and the tool origin move with their velocities (the
    earlier joints' columns applied to them).
    """
    jacobian_rate_into(kinds, axis_world, origin_world, p_tool, J, dq, dJ, np.empty((3, 3)))


@_jit
def jacobian_rate_into(kinds: np.ndarray, axis_world: np.ndarray, origin_world: np.ndarray,
                       p_tool: np.ndarray, J: np.ndarray, dq: np.ndarray, dJ: np.ndarray,
                       work: np.ndarray) -> None:  # pragma: no cover - compiled
    """:func:`jacobian_rate` in the scratch space ``work`` (3, 3), allocating nothing."""
    n = kinds.shape[0]
    v_tool = work[0]
    for r in range(3):
        acc = 0.0
        for j in range(n):
            acc += J[r, j] * dq[j]
        v_tool[r] = acc
    omega = work[1]      # angular velocity of the link before joint j
    v_origin = work[2]   # velocity of joint j's origin
    for r in range(3):
        omega[r] = 0.0
    for j in range(n):
        a = axis_world[j]
        o = origin_world[j]
        # The origin's velocity from the joints before j.
        for r in range(3):
            v_origin[r] = 0.0
        for i in range(j):
            if kinds[i] == REVOLUTE:
                b = axis_world[i]
                e0 = o[0] - origin_world[i, 0]
                e1 = o[1] - origin_world[i, 1]
                e2 = o[2] - origin_world[i, 2]
                v_origin[0] += (b[1] * e2 - b[2] * e1) * dq[i]
                v_origin[1] += (b[2] * e0 - b[0] * e2) * dq[i]
                v_origin[2] += (b[0] * e1 - b[1] * e0) * dq[i]
            else:
                for r in range(3):
                    v_origin[r] += axis_world[i, r] * dq[i]
        da0 = omega[1] * a[2] - omega[2] * a[1]
        da1 = omega[2] * a[0] - omega[0] * a[2]
        da2 = omega[0] * a[1] - omega[1] * a[0]
        if kinds[j] == REVOLUTE:
            d0 = p_tool[0] - o[0]
            d1 = p_tool[1] - o[1]
            d2 = p_tool[2] - o[2]
            w0 = v_tool[0] - v_origin[0]
            w1 = v_tool[1] - v_origin[1]
            w2 = v_tool[2] - v_origin[2]
            dJ[0, j] = (da1 * d2 - da2 * d1) + (a[1] * w2 - a[2] * w1)
            dJ[1, j] = (da2 * d0 - da0 * d2) + (a[2] * w0 - a[0] * w2)
            dJ[2, j] = (da0 * d1 - da1 * d0) + (a[0] * w1 - a[1] * w0)
            dJ[3, j] = da0
            dJ[4, j] = da1
            dJ[5, j] = da2
            omega[0] += a[0] * dq[j]
            omega[1] += a[1] * dq[j]
            omega[2] += a[2] * dq[j]
        else:
            dJ[0, j] = da0
            dJ[1, j] = da1
            dJ[2, j] = da2
            dJ[3, j] = 0.0
            dJ[4, j] = 0.0
            dJ[5, j] = 0.0


@_jit
def log3(R: np.ndarray, out: np.ndarray) -> bool:  # pragma: no cover - compiled
    """Fill ``out`` (3,) with the rotation vector of ``R``.

    False (``out`` untouched) where the angle's cosine is below
    :data:`_LOG3_MIN_COSINE`.
    """
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    if not c >= _LOG3_MIN_COSINE:
        return False
    w0 = 0.5 * (R[2, 1] - R[1, 2])
    w1 = 0.5 * (R[0, 2] - R[2, 0])
    w2 = 0.5 * (R[1, 0] - R[0, 1])
    s = np.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    theta = np.arctan2(s, c)
    # theta / sin(theta), by its series where the quotient loses digits.
    f = 1.0 + theta * theta / 6.0 if s < 1e-6 else theta / s
    out[0] = f * w0
    out[1] = f * w1
    out[2] = f * w2
    return True


@_jit
def cholesky_solve(A: np.ndarray, b: np.ndarray, L: np.ndarray,
                   x: np.ndarray) -> bool:  # pragma: no cover - compiled
    """Solve ``A x = b`` for a symmetric positive definite ``A`` (m, m); False if it is not.

    ``L`` (m, m) receives the lower Cholesky factor (as LAPACK's dpotrf, a
    pivot that is not > 0 fails).
    """
    m = A.shape[0]
    for j in range(m):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return False
        L[j, j] = np.sqrt(d)
        for i in range(j + 1, m):
            acc = A[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = acc / L[j, j]
    solve_factored(L, b, x)
    return True


@_jit
def solve_factored(L: np.ndarray, b: np.ndarray, x: np.ndarray) -> None:  # pragma: no cover
    """Solve ``L L^T x = b`` given the lower Cholesky factor ``L`` (m, m)."""
    m = L.shape[0]
    for i in range(m):
        acc = b[i]
        for k in range(i):
            acc -= L[i, k] * x[k]
        x[i] = acc / L[i, i]
    for i in range(m - 1, -1, -1):
        acc = x[i]
        for k in range(i + 1, m):
            acc -= L[k, i] * x[k]
        x[i] = acc / L[i, i]


@_jit
def _gram(J: np.ndarray, A: np.ndarray) -> None:  # pragma: no cover - compiled
    """Fill ``A`` (6, 6) with J J^T."""
    n = J.shape[1]
    for r in range(6):
        for c in range(r + 1):
            acc = 0.0
            for k in range(n):
                acc += J[r, k] * J[c, k]
            A[r, c] = acc
            A[c, r] = acc


@_jit
def track_loop(kinds: np.ndarray, axes: np.ndarray, placement_rotation: np.ndarray,
               placement_translation: np.ndarray, tool_rotation: np.ndarray,
               tool_translation: np.ndarray, R_target: np.ndarray, centre: np.ndarray,
               gain_weight: np.ndarray, s: np.ndarray, positions: np.ndarray, xi: np.ndarray,
               xi_s: np.ndarray, k0: int, tol: float, max_corrector: int, max_jump: float,
               max_dq_ds: float, q_out: np.ndarray, dq_out: np.ndarray, ddq_out: np.ndarray,
               res_out: np.ndarray, iters_out: np.ndarray,
               total: int) -> tuple[int, int]:  # pragma: no cover - compiled
    """Track samples ``k0, k0 + 1, ...`` (k0 >= 1) from sample ``k0 - 1``'s state.

    Per sample as the Python loop of ``track_path_resumable``: the
    second-order prediction, at most ``max_corrector`` Newton steps
    ``q += J^T (J J^T)^-1 e`` until ``|e| <= tol``, the joint-jump check, the
    CLIK derivatives q', q'' and the ``max_dq_ds`` check; results into the
    ``*_out`` rows, ``iters_out[k]`` the running count of Newton steps.

    Returns
    -------
    k : int
        The first sample not tracked (``s.size`` when all are): the Python
        loop takes it (its prediction from sample ``k - 1`` again).
    total : int
        The running count of Newton steps up to sample ``k - 1``.
    """
    n = s.shape[0]
    nj = kinds.shape[0]
    axis_world = np.empty((nj, 3))
    origin_world = np.empty((nj, 3))
    R_tool = np.empty((3, 3))
    p_tool = np.empty(3)
    R_err = np.empty((3, 3))
    J = np.empty((6, nj))
    dJ = np.empty((6, nj))
    A = np.empty((6, 6))
    L = np.empty((6, 6))
    err = np.empty(6)
    x = np.empty(6)
    rhs = np.empty(6)
    rot = np.empty(3)
    z = np.empty(nj)
    g = np.empty(nj)
    fk_work = np.empty((3, 3, 3))
    rate_work = np.empty((3, 3))
    q = q_out[k0 - 1].copy()
    dq = dq_out[k0 - 1].copy()
    ddq = ddq_out[k0 - 1].copy()
    q_pred = np.empty(nj)
    for k in range(k0, n):
        h = s[k] - s[k - 1]
        for j in range(nj):
            q_pred[j] = q[j] + h * dq[j] + (0.5 * h * h) * ddq[j]
            q[j] = q_pred[j]
        converged = False
        steps = 0
        residual = np.inf
        for _ in range(max_corrector + 1):
            forward_into(kinds, axes, placement_rotation, placement_translation, tool_rotation,
                         tool_translation, q, axis_world, origin_world, R_tool, p_tool, fk_work)
            jacobian(kinds, axis_world, origin_world, p_tool, J)
            for r in range(3):
                err[r] = positions[k, r] - p_tool[r]
                for c in range(3):
                    acc = 0.0
                    for m in range(3):
                        acc += R_target[r, m] * R_tool[c, m]
                    R_err[r, c] = acc
            if not log3(R_err, rot):
                return k, total
            err[3], err[4], err[5] = rot[0], rot[1], rot[2]
            # np.sum(err * err) without its temporary: numba's sum adds from 0.0
            # in index order, as this loop does.
            acc = 0.0
            for r in range(6):
                acc += err[r] * err[r]
            residual = np.sqrt(acc)
            if residual <= tol:
                converged = True
                break
            _gram(J, A)
            if not cholesky_solve(A, err, L, x):
                break
            for j in range(nj):
                acc = 0.0
                for r in range(6):
                    acc += J[r, j] * x[r]
                q[j] += acc
            steps += 1
        if not converged:
            return k, total
        jump = 0.0
        for j in range(nj):
            jump = max(jump, abs(q[j] - q_pred[j]))
        if jump > max_jump:
            return k, total
        # The derivatives q', q'' of the CLIK field (see clik._Kinematics.derivatives).
        _gram(J, A)
        for j in range(nj):
            z[j] = -gain_weight[j] * (q[j] - centre[j])
        for r in range(6):
            acc = xi[k, r]
            for j in range(nj):
                acc -= J[r, j] * z[j]
            rhs[r] = acc
        if not cholesky_solve(A, rhs, L, x):
            return k, total
        for j in range(nj):
            acc = z[j]
            for r in range(6):
                acc += J[r, j] * x[r]
            dq[j] = acc
        jacobian_rate_into(kinds, axis_world, origin_world, p_tool, J, dq, dJ, rate_work)
        for j in range(nj):
            acc = -gain_weight[j] * dq[j]
            for r in range(6):
                acc += dJ[r, j] * x[r]
            g[j] = acc
        for r in range(6):
            acc = xi_s[k, r]
            for j in range(nj):
                acc -= dJ[r, j] * dq[j] + J[r, j] * g[j]
            rhs[r] = acc
        solve_factored(L, rhs, err)
        for j in range(nj):
            acc = g[j]
            for r in range(6):
                acc += J[r, j] * err[r]
            ddq[j] = acc
            # Not max(): it would pass over a NaN, which the Pinocchio loop
            # reports as a singularity.
            if not abs(dq[j]) <= max_dq_ds:
                return k, total
        total += steps
        for j in range(nj):
            q_out[k, j] = q[j]
            dq_out[k, j] = dq[j]
            ddq_out[k, j] = ddq[j]
        res_out[k] = residual
        iters_out[k] = total
    return n, total


@_jit
def task_errors_loop(kinds: np.ndarray, axes: np.ndarray, placement_rotation: np.ndarray,
                     placement_translation: np.ndarray, tool_rotation: np.ndarray,
                     tool_translation: np.ndarray, q: np.ndarray, positions: np.ndarray,
                     R_target: np.ndarray, pos_err: np.ndarray,
                     rot_err: np.ndarray) -> None:  # pragma: no cover - compiled
    """Tool position and orientation errors of configurations, by this file's kinematics.

    The quantities of
    :func:`toas_planner.kinematics.joint_path.task_errors` (there by
    Pinocchio, one Python call per configuration): the distance of the tool
    origin from its target and the rotation angle of ``R_target R^T``,
    ``arctan2(|skew part|, clip((trace - 1) / 2, -1, 1))``. Not Pinocchio's
    numbers bit for bit (another order of operations); tests compare them
    to 1e-12.

    Parameters
    ----------
    kinds, axes, placement_rotation, placement_translation, tool_rotation, tool_translation
        The :class:`~toas_planner.kinematics.serial_chain.SerialChain` arrays.
    q : numpy.ndarray
        (N, n) joint positions (rad or m).
    positions : numpy.ndarray
        (N, 3) target tool positions (m).
    R_target : numpy.ndarray
        (3, 3) target tool orientation.
    pos_err, rot_err : numpy.ndarray
        (N,) filled: position error (m) and orientation error (rad).
    """
    nj = kinds.shape[0]
    axis_world = np.empty((nj, 3))
    origin_world = np.empty((nj, 3))
    R_tool = np.empty((3, 3))
    p_tool = np.empty(3)
    work = np.empty((3, 3, 3))
    rel = np.empty((3, 3))
    for k in range(q.shape[0]):
        forward_into(kinds, axes, placement_rotation, placement_translation, tool_rotation,
                     tool_translation, q[k], axis_world, origin_world, R_tool, p_tool, work)
        acc = 0.0
        for r in range(3):
            d = p_tool[r] - positions[k, r]
            acc += d * d
        pos_err[k] = np.sqrt(acc)
        # R_target R_tool^T.
        for r in range(3):
            for c in range(3):
                acc = 0.0
                for m in range(3):
                    acc += R_target[r, m] * R_tool[c, m]
                rel[r, c] = acc
        cos_angle = 0.5 * (rel[0, 0] + rel[1, 1] + rel[2, 2] - 1.0)
        # np.clip's (a NaN stays NaN).
        if cos_angle < -1.0:
            cos_angle = -1.0
        elif cos_angle > 1.0:
            cos_angle = 1.0
        w0 = 0.5 * (rel[2, 1] - rel[1, 2])
        w1 = 0.5 * (rel[0, 2] - rel[2, 0])
        w2 = 0.5 * (rel[1, 0] - rel[0, 1])
        rot_err[k] = np.arctan2(np.sqrt(w0 * w0 + w1 * w1 + w2 * w2), cos_angle)


def chain_arguments(chain: SerialChain) -> tuple[np.ndarray, ...]:
    """Return the chain's arrays in the order :func:`forward` and :func:`track_loop` take them."""
    return (chain.kinds, chain.axes, chain.placement_rotation, chain.placement_translation,
            chain.tool_rotation, chain.tool_translation)


def warm_up() -> None:
    """Load (or compile) :func:`track_loop` with the argument types the CLIK passes."""
    chain = SerialChain(np.array([REVOLUTE]), np.array([[0.0, 0.0, 1.0]]),
                        np.eye(3)[None], np.zeros((1, 3)), np.eye(3), np.array([1.0, 0.0, 0.0]))
    rows = np.zeros((2, 6))
    out = np.zeros((2, 1))
    track_loop(*chain_arguments(chain), np.eye(3), np.zeros(1), np.ones(1),
               np.array([0.0, 1e-3]), np.zeros((2, 3)), rows, rows, 1, 1e-10, 1, 1.0, 1.0,
               out, out.copy(), out.copy(), np.zeros(2), np.zeros(2, dtype=np.int64), 0)
    task_errors_loop(*chain_arguments(chain), np.zeros((2, 1)), np.zeros((2, 3)), np.eye(3),
                     np.empty(2), np.empty(2))
