"""Load NURBS paths from YAML: the paper's built-in paths or a user's file.

A path file is a mapping with the keys ``degree`` (int), ``knots`` (list of
numbers), ``weights`` (list of numbers) and ``control_points`` (list of
``[x, y, z]`` in metres, base frame), plus the optional ``name`` and
``description`` strings. Every problem is a ``ValueError`` that names the
file and the field.
"""

import numbers
import os
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from toas_planner.path.nurbs import NurbsCurve
from toas_planner.resources import config_path

#: Names of the paths shipped in ``config/paths/<name>.yaml``.
BUILTIN_PATHS = ("diamond", "butterfly")

_REQUIRED = ("degree", "knots", "weights", "control_points")
_OPTIONAL = ("name", "description")


def builtin_path_file(name: str) -> Path:
    """Return the YAML file of the built-in path ``name``.

    Raises
    ------
    ValueError
        If ``name`` is not one of :data:`BUILTIN_PATHS`.
    """
    if name not in BUILTIN_PATHS:
        raise ValueError(f"unknown built-in path {name!r}; built-ins: {', '.join(BUILTIN_PATHS)}")
    return config_path("paths", f"{name}.yaml")


def resolve_path_file(name_or_file: str | os.PathLike[str]) -> Path:
    """Return the YAML file for a built-in name or a file path.

    Parameters
    ----------
    name_or_file : str or os.PathLike
        A name in :data:`BUILTIN_PATHS` or the path of a YAML file.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileNotFoundError
        If it is neither a built-in name nor an existing file.
    """
    if isinstance(name_or_file, str) and name_or_file in BUILTIN_PATHS:
        return builtin_path_file(name_or_file)
    path = Path(name_or_file)
    if not path.is_file():
        raise FileNotFoundError(
            f"{str(name_or_file)!r} is neither a built-in path ({', '.join(BUILTIN_PATHS)}) "
            "nor an existing file")
    return path


def _number(field_name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{field_name} must be a number, got {value!r}")
    return float(value)


def _number_list(field_name: str, value: object) -> list[float]:
    if not isinstance(value, list):
        raise ValueError(f"{field_name} must be a list of numbers, got {type(value).__name__}")
    return [_number(f"{field_name}[{i}]", item) for i, item in enumerate(value)]


def curve_from_mapping(data: dict[str, Any]) -> NurbsCurve:
    """Build a :class:`NurbsCurve` from a parsed path-file mapping.

    Parameters
    ----------
    data : dict
        The keys described in the module docstring.

    Returns
    -------
    NurbsCurve

    Raises
    ------
    ValueError
        Naming the missing, unknown or malformed field.
    """
    if not isinstance(data, dict):
        raise ValueError(f"a path file must hold a mapping, got {type(data).__name__}")
    missing = [key for key in _REQUIRED if key not in data]
    if missing:
        raise ValueError(f"missing field(s): {', '.join(missing)}")
    unknown = sorted(str(key) for key in data if key not in _REQUIRED + _OPTIONAL)
    if unknown:
        raise ValueError(
            f"unknown field(s): {', '.join(unknown)}; allowed: "
            f"{', '.join(_REQUIRED + _OPTIONAL)}")
    for key in _OPTIONAL:
        if key in data and not isinstance(data[key], str):
            raise ValueError(f"{key} must be a string, got {data[key]!r}")
    degree = data["degree"]
    if isinstance(degree, bool) or not isinstance(degree, int):
        raise ValueError(f"degree must be an integer, got {degree!r}")
    knots = _number_list("knots", data["knots"])
    weights = _number_list("weights", data["weights"])
    points = data["control_points"]
    if not isinstance(points, list):
        raise ValueError(
            f"control_points must be a list of [x, y, z], got {type(points).__name__}")
    rows = []
    for i, point in enumerate(points):
        if not isinstance(point, list) or len(point) != 3:
            raise ValueError(f"control_points[{i}] must be a list [x, y, z], got {point!r}")
        rows.append([_number(f"control_points[{i}][{j}]", v) for j, v in enumerate(point)])
    if not rows:
        raise ValueError("control_points must not be empty")
    return NurbsCurve(degree=degree, knots=np.asarray(knots), control_points=np.asarray(rows),
                      weights=np.asarray(weights))


def load_curve(name_or_file: str | os.PathLike[str]) -> NurbsCurve:
    """Read and validate the NURBS curve of a built-in path name or of a YAML file.

    Parameters
    ----------
    name_or_file : str or os.PathLike
        ``"diamond"``, ``"butterfly"`` or a file path.

    Returns
    -------
    NurbsCurve

    Raises
    ------
    ValueError
        ``"<file>: <field> ..."`` for invalid YAML or a malformed field.
    FileNotFoundError
        If ``name_or_file`` is neither a built-in name nor a file.
    """
    path = resolve_path_file(name_or_file)
    text = path.read_text(encoding="utf-8")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or type(exc).__name__
        raise ValueError(f"{path}: invalid YAML{where}: {problem}") from None
    try:
        return curve_from_mapping(data)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
