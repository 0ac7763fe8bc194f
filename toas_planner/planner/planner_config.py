"""End-effector limits and planner defaults, read from ``config/planner.yaml``."""

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import yaml

from toas_planner.resources import config_path

#: Velocity-limit curve constructions.
VLC_KINDS = ("trial", "geometric")


def _positive(name: str, value: Any) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return value


@dataclass(frozen=True)
class EndEffectorLimits:
    """Limits of the tool's path speed (Eq. 5-6 and the jerk limit).

    Attributes
    ----------
    v_max : float
        Path speed (m/s).
    a_max : float
        Path acceleration magnitude (m/s^2).
    j_max : float
        Path jerk magnitude (m/s^3).
    """

    v_max: float
    a_max: float
    j_max: float

    def __post_init__(self) -> None:
        """Validate: every limit finite and > 0."""
        for name in ("v_max", "a_max", "j_max"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))


@dataclass(frozen=True)
class PlannerDefaults:
    """Defaults of ``config/planner.yaml``.

    Attributes
    ----------
    end_effector : dict
        Joint-limit set name -> :class:`EndEffectorLimits` used with it.
    ts : float
        Output sampling period (s).
    vlc : str
        Default velocity-limit curve, one of :data:`VLC_KINDS`.
    max_repair_iterations : int
    null_space_gain : dict
        Joint-limit set name -> CLIK null-space gain of the planner's IK pass
        (sets without an entry use the ``ClikOptions`` default).
    """

    end_effector: dict[str, EndEffectorLimits]
    ts: float
    vlc: str
    max_repair_iterations: int
    null_space_gain: Optional[dict[str, float]] = None


def load_planner_defaults(path: str | Path | None = None) -> PlannerDefaults:
    """Read the planner defaults.

    Parameters
    ----------
    path : str or pathlib.Path, optional
        A YAML file; default ``config/planner.yaml``.

    Returns
    -------
    PlannerDefaults

    Raises
    ------
    ValueError
        Naming the malformed field.
    """
    path = config_path("planner.yaml") if path is None else path
    with open(path, encoding="utf-8") as stream:
        data = yaml.safe_load(stream)
    if not isinstance(data, dict):
        raise ValueError(f"{path}: top level must be a mapping")
    ee = data.get("end_effector")
    if not isinstance(ee, dict) or not ee:
        raise ValueError(f"{path}: end_effector must be a non-empty mapping of limit sets")
    limits = {}
    for set_name, values in ee.items():
        if not isinstance(values, dict):
            raise ValueError(f"{path}: end_effector.{set_name} must be a mapping")
        try:
            # A missing value is None here, which EndEffectorLimits refuses by name.
            limits[str(set_name)] = EndEffectorLimits(
                values.get("v_max"), values.get("a_max"),  # type: ignore[arg-type]
                values.get("j_max"))  # type: ignore[arg-type]
        except ValueError as exc:
            raise ValueError(f"{path}: end_effector.{set_name}.{exc}") from None
    ts = _positive("ts", data.get("ts", 0.005))
    vlc = data.get("vlc", "geometric")
    if vlc not in VLC_KINDS:
        raise ValueError(f"{path}: vlc must be one of {VLC_KINDS}, got {vlc!r}")
    repairs = data.get("max_repair_iterations", 30)
    if not isinstance(repairs, int) or repairs < 0:
        raise ValueError(f"{path}: max_repair_iterations must be an integer >= 0, got {repairs!r}")
    gains = data.get("clik_null_space_gain", {}) or {}
    if not isinstance(gains, dict):
        raise ValueError(f"{path}: clik_null_space_gain must be a mapping of limit sets")
    null_space_gain = {}
    for set_name, value in gains.items():
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{path}: clik_null_space_gain.{set_name} must be a number, "
                             f"got {value!r}") from None
        if not (value >= 0.0 and value < float("inf")):
            raise ValueError(f"{path}: clik_null_space_gain.{set_name} must be finite and "
                             f">= 0, got {value!r}")
        null_space_gain[str(set_name)] = value
    return PlannerDefaults(limits, ts, vlc, repairs, null_space_gain)
