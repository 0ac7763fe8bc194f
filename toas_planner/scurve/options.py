"""Options of the WOA-based asymmetric scheduler, with defaults from config/woa.yaml."""

import functools
import math
from dataclasses import dataclass, fields
import os
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from toas_planner.resources import config_path
from toas_planner.scurve.profile_type import RULES


@dataclass(frozen=True)
class AsymmetricOptions:
    """Parameters of :func:`toas_planner.scurve.plan_asymmetric`.

    The meaning of every field is documented in ``config/woa.yaml``.
    """

    population_size: int = 12
    iterations: int = 10
    seeded_iterations: int = 0
    spiral_b: float = 1.0
    spiral_l_range: tuple[float, float] = (0.0, 1.0)
    weights: tuple[float, ...] = (1.0,) * 7
    bound_factor: float = 1.0
    perturbed_fraction: float = 0.5
    perturbation: float = 0.25
    samples_per_phase: tuple[int, ...] = (16, 8, 16, 32, 16, 8, 16)
    v_lim_margin: float = 0.003
    constraint_margin: float = 0.01
    verify_dt: float = 1e-3
    verify_dx: float = 2.5e-5
    verify_per_phase: int = 64
    refinements: int = 3
    seed_jerk_scales: tuple[float, ...] = (1.0, 0.25, 0.06, 0.015)
    seed_jerk_scales_fine: tuple[float, ...] = (
        1.0, 0.7, 0.5, 0.35, 0.25, 0.18, 0.125, 0.09, 0.06, 0.045, 0.03, 0.015, 0.0075, 0.003)
    seed_skewed_scales: tuple[float, ...] = (
        1.0, 0.8185, 0.6699, 0.5483, 0.4488, 0.3673, 0.3006, 0.2461, 0.2014, 0.1648, 0.1349,
        0.1104, 0.09038, 0.07397, 0.06054, 0.04955, 0.04056, 0.03319, 0.02717, 0.02224, 0.0182,
        0.0149, 0.01219, 0.009979, 0.008168, 0.006685, 0.005472, 0.004478, 0.003665, 0.003)
    seed_refine_rounds: int = 2
    seed_grid: int = 10
    seed_rounds: int = 3
    polish_sweeps: int = 3
    polish_factors: int = 8
    type_rule: str = "reachable"
    seed: int = 0
    report_seed_duration: bool = True

    def __post_init__(self) -> None:
        """Validate every field (ValueError names it)."""
        for name, low in (("population_size", 2), ("iterations", 0), ("seeded_iterations", 0),
                          ("verify_per_phase", 1),
                          ("refinements", 0), ("seed_grid", 2), ("seed_refine_rounds", 0),
                          ("seed_rounds", 1),
                          ("polish_sweeps", 0), ("polish_factors", 1), ("seed", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
            object.__setattr__(self, name, int(value))
        for name in ("spiral_b", "bound_factor", "verify_dt", "verify_dx",
                     "perturbation"):
            value = float(getattr(self, name))
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
            object.__setattr__(self, name, value)
        margin = float(self.v_lim_margin)
        if not 0.0 <= margin < 1.0:
            raise ValueError(f"v_lim_margin must be in [0, 1), got {margin!r}")
        object.__setattr__(self, "v_lim_margin", margin)
        margin = float(self.constraint_margin)
        if not 0.0 <= margin < 1.0:
            raise ValueError(f"constraint_margin must be in [0, 1), got {margin!r}")
        object.__setattr__(self, "constraint_margin", margin)
        frac = float(self.perturbed_fraction)
        if not 0.0 <= frac <= 1.0:
            raise ValueError(f"perturbed_fraction must be in [0, 1], got {frac!r}")
        object.__setattr__(self, "perturbed_fraction", frac)
        lrange = tuple(float(v) for v in self.spiral_l_range)
        if len(lrange) != 2 or not all(map(math.isfinite, lrange)) or lrange[0] >= lrange[1]:
            raise ValueError(f"spiral_l_range must be [low, high] with low < high, "
                             f"got {self.spiral_l_range!r}")
        object.__setattr__(self, "spiral_l_range", lrange)
        weights = tuple(float(w) for w in self.weights)
        if len(weights) != 7:
            raise ValueError(f"weights must have 7 entries, got {len(weights)}")
        for k, w in enumerate(weights):
            if not math.isfinite(w) or w <= 0.0:
                raise ValueError(f"weights[{k}] must be > 0, got {w!r}")
        object.__setattr__(self, "weights", weights)
        counts = tuple(self.samples_per_phase)
        if len(counts) != 7:
            raise ValueError(f"samples_per_phase must have 7 entries, got {len(counts)}")
        for k, c in enumerate(counts):
            if isinstance(c, bool) or not isinstance(c, (int, np.integer)) or c < 1:
                raise ValueError(f"samples_per_phase[{k}] must be an integer >= 1, got {c!r}")
        object.__setattr__(self, "samples_per_phase", tuple(int(c) for c in counts))
        for name in ("seed_jerk_scales", "seed_jerk_scales_fine", "seed_skewed_scales"):
            scales = tuple(float(s) for s in getattr(self, name))
            if not scales:
                raise ValueError(f"{name} must not be empty")
            for k, s in enumerate(scales):
                if not math.isfinite(s) or not 0.0 < s <= 1.0:
                    raise ValueError(f"{name}[{k}] must be in (0, 1], got {s!r}")
            object.__setattr__(self, name, scales)
        if not isinstance(self.report_seed_duration, bool):
            raise ValueError(f"report_seed_duration must be a bool, got "
                             f"{self.report_seed_duration!r}")
        if self.type_rule not in RULES:
            raise ValueError(f"type_rule must be one of {RULES}, got {self.type_rule!r}")


def options_from_mapping(mapping: dict[str, Any]) -> AsymmetricOptions:
    """Build :class:`AsymmetricOptions` from a dict (unknown keys are an error).

    Parameters
    ----------
    mapping : dict
        Field name -> value.

    Returns
    -------
    AsymmetricOptions
    """
    known = {f.name for f in fields(AsymmetricOptions)}
    for key in mapping:
        if key not in known:
            raise ValueError(f"unknown WOA option {key!r}; known: {sorted(known)}")
    return AsymmetricOptions(**mapping)


@functools.lru_cache(maxsize=None)
def _load_default(path: str | os.PathLike[str]) -> "AsymmetricOptions":
    with open(path, encoding="utf-8") as stream:
        data = yaml.safe_load(stream) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: top level must be a mapping")
    return options_from_mapping(data)


def load_options(path: str | Path | None = None) -> AsymmetricOptions:
    """Load options from a YAML file (default ``config/woa.yaml``).

    Parameters
    ----------
    path : str or pathlib.Path, optional
        YAML file; keys as in :class:`AsymmetricOptions`.

    Returns
    -------
    AsymmetricOptions
    """
    return _load_default(str(config_path("woa.yaml") if path is None else path))
