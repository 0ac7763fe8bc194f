"""A generated, seeded suite of NURBS paths to plan on (benchmark ``path_suite``).

Every path lies in the arm's workspace for the default orientation (tool
z-axis along +x), in the box :data:`WORKSPACE_BOX` around the paper's paths,
unless its kind is ``unreachable`` (placed where the arm cannot go, so the
planner must fail there and say where). The kinds:

``random``
    Smooth cubic NURBS with random weights and non-uniform knots through a
    random sum of sines, 4 to 500 control points.
``circle``, ``arc``
    Exact rational quadratic NURBS (weights cos(half angle)) in random planes.
``helix``
    Cubic interpolation of a helix whose axis is along x (x varies).
``line``
    Straight lines: degree 1, and degree 3 with unevenly spaced collinear
    control points (|C'| varies along it).
``polyline``
    Degree-1 polylines with 1 to 20 corners.
``tangent_corner``
    Degree 2 and 3 curves with interior knots of multiplicity = degree.
``cusp``
    Exact cusps (C'(u) = 0 inside): the cubic Bezier cusp, an out-and-back
    quadratic, and random cubics with three equal control points.
``near_cusp``
    The same with the equal points spread by 10 um to 1 mm.
``long``
    5 m or more (a long helix, a long polyline, a long random curve).
``tiny``
    1 mm and below (down to 10 um).
``paper``
    The paper's diamond and butterfly.

Half of the paths use the ``simulation`` joint-limit set, half
``experiment`` (alternating within each kind). :func:`write_suite` writes
each as a YAML path file, replayable with ``toas plan FILE --limits L``.
"""

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from toas_planner.path.library import load_curve
from toas_planner.path.nurbs import NurbsCurve

#: (lower, upper) corners of the box every reachable path stays in (m).
WORKSPACE_BOX = (np.array([0.62, -0.22, 0.74]), np.array([0.78, 0.22, 1.06]))

#: Seed of the suite the benchmark and the tests use.
DEFAULT_SEED = 20261214

#: Kinds in the order of the suite.
KINDS = ("paper", "random", "circle", "arc", "helix", "line", "polyline", "tangent_corner",
         "cusp", "near_cusp", "long", "tiny", "unreachable")

#: One path of each kind, small enough for ``make test``.
TEST_SUBSET = ("polyline_01", "tangent_corner_00", "cusp_01", "cusp_02", "near_cusp_01",
               "circle_01", "long_01", "tiny_00", "tiny_03", "random_00", "unreachable_00")


@dataclass(frozen=True)
class SuitePath:
    """One generated path.

    Attributes
    ----------
    name : str
        ``<kind>_<nn>``, unique in the suite.
    kind : str
        One of :data:`KINDS`.
    curve : NurbsCurve
    limits : str
        Joint-limit set to plan it with.
    description : str
        How it was made (one line).
    expect : str
        ``"plan"`` (every method must succeed) or ``"unreachable"`` (the
        planner must fail, naming where and why).
    """

    name: str
    kind: str
    curve: NurbsCurve
    limits: str
    description: str
    expect: str = "plan"


def _center_and_half() -> tuple[np.ndarray, np.ndarray]:
    lo, hi = WORKSPACE_BOX
    return 0.5 * (lo + hi), 0.5 * (hi - lo)


def _clamped_knots(n: int, degree: int, rng: np.random.Generator | None = None) -> np.ndarray:
    """Clamped knot vector for n control points; interior knots jittered when rng given."""
    inner = n - degree - 1
    interior = np.linspace(0.0, 1.0, inner + 2)[1:-1]
    if rng is not None and inner > 0:
        step = 1.0 / (inner + 1)
        interior = np.sort(interior + rng.uniform(-0.3, 0.3, inner) * step)
    return np.concatenate([np.zeros(degree + 1), interior, np.ones(degree + 1)])


def _random_frame(rng: np.random.Generator) -> np.ndarray:
    """Rotation with random orientation (columns: orthonormal axes)."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def _random_smooth_points(rng: np.random.Generator, n: int, scale: float = 1.0) -> np.ndarray:
    """Return n points of a random smooth curve inside the box (scaled about its centre)."""
    center, half = _center_and_half()
    t = np.linspace(0.0, 1.0, n)
    modes = max(1, min(n // 4, 12))
    out = np.zeros((n, 3))
    for axis in range(3):
        for k in range(1, modes + 1):
            amplitude = rng.normal() / k
            frequency = 2 * np.pi * k * rng.uniform(0.3, 1.0)
            out[:, axis] += amplitude * np.sin(frequency * t + rng.uniform(0, 2 * np.pi))
    out -= out.mean(axis=0)
    span = np.abs(out).max(axis=0)
    out = out / np.maximum(span, 1e-12) * half * 0.95 * scale
    return center + out


def _circle(center: np.ndarray, radius: float, frame: np.ndarray, start_angle: float,
            sweep: float) -> NurbsCurve:
    """Exact rational quadratic NURBS arc (sweep <= 2 pi) in the frame's x-y plane."""
    n_arcs = int(np.ceil(sweep / (np.pi / 2) - 1e-9))
    dtheta = sweep / n_arcs
    w_mid = np.cos(dtheta / 2)
    points, weights = [], []
    for i in range(n_arcs):
        a0 = start_angle + i * dtheta
        am = a0 + dtheta / 2
        p0 = np.array([np.cos(a0), np.sin(a0), 0.0]) * radius
        pm = np.array([np.cos(am), np.sin(am), 0.0]) * radius / w_mid
        if i == 0:
            points.append(p0)
            weights.append(1.0)
        a1 = a0 + dtheta
        points += [pm, np.array([np.cos(a1), np.sin(a1), 0.0]) * radius]
        weights += [w_mid, 1.0]
    knots = [0.0] * 3
    for i in range(1, n_arcs):
        knots += [i / n_arcs] * 2
    knots += [1.0] * 3
    pts = center + np.asarray(points) @ frame.T
    return NurbsCurve(2, np.array(knots), pts, np.array(weights))


def _helix_curve(center: np.ndarray, radius: float, pitch_x: float, turns: float,
                 n_per_turn: int = 16) -> NurbsCurve:
    from scipy.interpolate import make_interp_spline

    t = np.linspace(0.0, 1.0, int(turns * n_per_turn) + 1)
    angle = 2 * np.pi * turns * t
    pts = np.column_stack([center[0] + pitch_x * (t - 0.5),
                           center[1] + radius * np.cos(angle),
                           center[2] + radius * np.sin(angle)])
    spline = make_interp_spline(t, pts, k=3)
    knots = np.asarray(spline.t)
    coef = np.asarray(spline.c)
    return NurbsCurve(3, knots, coef, np.ones(coef.shape[0]))


def _polyline(points: np.ndarray) -> NurbsCurve:
    n = len(points)
    chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    knots = np.concatenate([[0.0], chord / chord[-1], [1.0]])
    return NurbsCurve(1, knots, np.asarray(points), np.ones(n))


def _cusp_bezier(center: np.ndarray, size: float, frame: np.ndarray) -> NurbsCurve:
    local = np.array([[0, 0, 0], [1, 1, 0], [0, 1, 0], [1, 0, 0]], dtype=float) - [0.5, 0.5, 0]
    pts = center + size * local @ frame.T
    return NurbsCurve(3, np.array([0., 0, 0, 0, 1, 1, 1, 1]), pts, np.ones(4))


def _triple_point_cubic(rng: np.random.Generator, n: int, spread: float,
                        scale: float = 0.5) -> NurbsCurve:
    """Random cubic with three (nearly) equal control points: a (near-)cusp there."""
    pts = _random_smooth_points(rng, n, scale)
    i = n // 2 - 1
    base = pts[i + 1].copy()
    pts[i] = base
    pts[i + 2] = base
    if spread > 0:
        direction = rng.normal(size=(2, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        pts[i] = base + spread * direction[0]
        pts[i + 2] = base + spread * direction[1]
    return NurbsCurve(3, _clamped_knots(n, 3, rng), pts, rng.uniform(0.6, 1.6, n))


def _limits_for(index: int) -> str:
    return "simulation" if index % 2 == 0 else "experiment"


def generate_suite(seed: int = DEFAULT_SEED) -> tuple[SuitePath, ...]:
    """Generate the suite.

    Parameters
    ----------
    seed : int
        Everything random derives from ``numpy.random.default_rng(seed)``
        (one child generator per kind, so adding paths of one kind does not
        change the others).

    Returns
    -------
    tuple of SuitePath
    """
    children = dict(zip(KINDS, np.random.SeedSequence(seed).spawn(len(KINDS))))
    rng = {kind: np.random.default_rng(children[kind]) for kind in KINDS}
    center, half = _center_and_half()
    out: list[SuitePath] = []

    def add(kind: str, curve: NurbsCurve, description: str, limits: str | None = None,
            expect: str = "plan") -> None:
        index = sum(1 for p in out if p.kind == kind)
        out.append(SuitePath(f"{kind}_{index:02d}", kind, curve,
                             limits or _limits_for(index), description, expect))

    add("paper", load_curve("diamond"), "paper Table A1 (diamond)", "simulation")
    add("paper", load_curve("butterfly"), "paper Table A2 (butterfly)", "experiment")

    r = rng["random"]
    for n in (4, 5, 6, 8, 10, 12, 16, 20, 24, 32, 40, 48, 64, 80, 100, 150, 200, 300, 500):
        scale = float(r.uniform(0.3, 1.0))
        pts = _random_smooth_points(r, n, scale)
        add("random", NurbsCurve(3, _clamped_knots(n, 3, r), pts, r.uniform(0.5, 2.0, n)),
            f"random smooth cubic, {n} control points, random weights in [0.5, 2]")

    r = rng["circle"]
    for _ in range(4):
        radius = float(r.uniform(0.04, 0.15))
        add("circle", _circle(center + r.uniform(-0.3, 0.3, 3) * (half - radius), radius,
                              _random_frame(r), float(r.uniform(0, 2 * np.pi)), 2 * np.pi),
            f"full circle, radius {radius:.3f} m, random plane (exact rational NURBS)")
    r = rng["arc"]
    for _ in range(4):
        radius = float(r.uniform(0.04, 0.15))
        sweep = float(r.uniform(np.pi / 6, 1.5 * np.pi))
        add("arc", _circle(center + r.uniform(-0.3, 0.3, 3) * (half - radius), radius,
                           _random_frame(r), float(r.uniform(0, 2 * np.pi)), sweep),
            f"arc of {np.degrees(sweep):.0f} deg, radius {radius:.3f} m (exact rational NURBS)")

    r = rng["helix"]
    for turns in (1.5, 3.0, 4.0):
        radius = float(r.uniform(0.05, 0.12))
        add("helix", _helix_curve(center, radius, float(r.uniform(0.05, 0.15)), turns),
            f"helix about the x axis, {turns} turns, radius {radius:.3f} m, x varying")

    r = rng["line"]
    for i in range(4):
        a = center + r.uniform(-0.9, 0.9, 3) * half
        b = center + r.uniform(-0.9, 0.9, 3) * half
        if i % 2 == 0:
            add("line", NurbsCurve(1, np.array([0., 0, 1, 1]), np.array([a, b]), np.ones(2)),
                f"straight line, degree 1, {np.linalg.norm(b - a):.3f} m")
        else:
            f = np.sort(r.uniform(0.0, 1.0, 2))
            line_pts = np.array([a, a + f[0] * (b - a), a + f[1] * (b - a), b])
            add("line", NurbsCurve(3, np.array([0., 0, 0, 0, 1, 1, 1, 1]), line_pts,
                                   r.uniform(0.5, 2, 4)),
                "straight line, degree 3, uneven collinear control points")

    r = rng["polyline"]
    for corners in (1, 2, 3, 5, 8, 13, 20):
        pts = center + r.uniform(-0.9, 0.9, (corners + 2, 3)) * half * float(
            r.uniform(0.3, 1.0))
        add("polyline", _polyline(pts), f"degree-1 polyline, {corners} corners")

    r = rng["tangent_corner"]
    for degree, n in ((2, 7), (3, 10), (2, 12), (3, 16)):
        pts = _random_smooth_points(r, n, float(r.uniform(0.4, 0.9)))
        inner = list(np.linspace(0, 1, (n - degree - 1) // degree + 2)[1:-1])
        knots = [0.0] * (degree + 1)
        for k in inner:
            knots += [k] * degree
        # Fill up with simple knots so that len(knots) = n + degree + 1.
        extra = n + degree + 1 - len(knots) - (degree + 1)
        simple = list(np.linspace(inner[-1] if inner else 0, 1, extra + 2)[1:-1])
        knots = sorted(knots + simple) + [1.0] * (degree + 1)
        add("tangent_corner", NurbsCurve(degree, np.array(knots), pts, r.uniform(0.5, 2.0, n)),
            f"degree {degree}, {n} control points, interior knots of multiplicity {degree}")

    r = rng["cusp"]
    add("cusp", _cusp_bezier(center, float(r.uniform(0.05, 0.15)), _random_frame(r)),
        "cubic Bezier with a cusp at u = 0.5")
    a = center + r.uniform(-0.5, 0.5, 3) * half
    b = center + r.uniform(-0.5, 0.5, 3) * half
    add("cusp", NurbsCurve(2, np.array([0., 0, 0, 1, 1, 1]), np.array([a, b, a]), np.ones(3)),
        "out-and-back quadratic (C'(0.5) = 0, straight back)")
    for n in (9, 16):
        add("cusp", _triple_point_cubic(r, n, 0.0),
            f"random cubic, {n} control points, three equal control points (exact cusp)")

    r = rng["near_cusp"]
    for spread in (1e-3, 1e-4, 3e-5, 1e-5):
        add("near_cusp", _triple_point_cubic(r, 12, spread),
            f"random cubic, three control points within {spread:.0e} m (near-cusp)")

    r = rng["long"]
    add("long", _helix_curve(center, 0.1, 0.12, 8.5), "helix, 8.5 turns (>= 5 m)")
    pts = center + r.uniform(-0.9, 0.9, (31, 3)) * half
    add("long", _polyline(pts), "degree-1 polyline through 31 random points (>= 5 m)")
    n = 400
    pts = _random_smooth_points(r, n, 1.0)
    # Many fast modes: a long, wiggly curve.
    t = np.linspace(0, 1, n)[:, None]
    pts = pts + 0.4 * half * np.sin(2 * np.pi * 14 * t + r.uniform(0, 6.3, 3))
    pts = np.clip(pts, *WORKSPACE_BOX)
    add("long", NurbsCurve(3, _clamped_knots(n, 3, r), pts, r.uniform(0.5, 2.0, n)),
        "random cubic with 400 control points and 14 oscillations (>= 5 m)")

    r = rng["tiny"]
    for length in (1e-3, 3e-4, 1e-4, 1e-5):
        a = center + r.uniform(-0.5, 0.5, 3) * half
        direction = _random_frame(r)[:, 0]
        if len(out) % 2 == 0:
            curve = NurbsCurve(1, np.array([0., 0, 1, 1]), np.array([a, a + length * direction]),
                               np.ones(2))
            what = "line"
        else:
            curve = _circle(a, length / np.pi, _random_frame(r), 0.0, np.pi)
            what = "half circle"
        add("tiny", curve, f"{what} of {length * 1e3:g} mm")

    r = rng["unreachable"]
    far = np.array([1.6, 0.0, 0.9])
    add("unreachable", NurbsCurve(1, np.array([0., 0, 1, 1]),
                                  np.array([far, far + [0.0, 0.2, 0.0]]), np.ones(2)),
        "line 1.6 m in front of the base (beyond the arm's reach)", "simulation",
        expect="unreachable")
    add("unreachable", NurbsCurve(1, np.array([0., 0, 1, 1]), np.array([center, [0.7, 0.0, 2.2]]),
                                  np.ones(2)),
        "line from the workspace up to z = 2.2 m (leaves the reach on the way)", "experiment",
        expect="unreachable")
    return tuple(out)


def suite_path(name: str, seed: int = DEFAULT_SEED) -> SuitePath:
    """Return the suite path called ``name``."""
    for path in generate_suite(seed):
        if path.name == name:
            return path
    raise ValueError(f"no suite path named {name!r}")


def path_mapping(path: SuitePath) -> dict[str, Any]:
    """Return the YAML mapping of a suite path (the path-file format of ``toas plan``)."""
    c = path.curve
    return {"name": path.name,
            "description": f"{path.description}; limits {path.limits}; expect {path.expect}",
            "degree": int(c.degree),
            "knots": [float(k) for k in c.knots],
            "weights": [float(w) for w in c.weights],
            "control_points": [[float(v) for v in row] for row in c.control_points]}


def write_suite(directory: str | os.PathLike[str], seed: int = DEFAULT_SEED) -> list[Path]:
    """Write every path of the suite as ``<directory>/<name>.yaml``.

    Parameters
    ----------
    directory : str or os.PathLike
        Created if missing.
    seed : int

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    files = []
    for path in generate_suite(seed):
        target = directory / f"{path.name}.yaml"
        header = (f"# toas_planner path suite (seed {seed}): {path.kind}\n"
                  f"# replay: toas plan {target.name} --limits {path.limits}\n")
        target.write_text(header + yaml.safe_dump(path_mapping(path), sort_keys=False),
                          encoding="utf-8")
        files.append(target)
    return files
