"""Parameters of the planner node, validated once at start-up.

Kept apart from the node so that the rules (and their messages naming the
parameter) are testable without starting ROS.
"""

import dataclasses
import math
import os
from dataclasses import dataclass
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, Optional, TypedDict

import numpy as np
from geometry_msgs.msg import Quaternion

from toas_planner.kinematics.robot import default_tool_rotation
from toas_planner.path.bounds import PathBounds, echo
from toas_planner.path.nurbs import NurbsCurve
from toas_planner.planner.methods import executable_method_names, method_names
from toas_planner.planner.planner_config import load_planner_defaults
from toas_planner.planner.time_scaling import MIN_SPEED_SCALE
from toas_planner.ros import conversions
from toas_planner.scurve.options import AsymmetricOptions

if TYPE_CHECKING:
    from toas_planner_interfaces.srv import PlanTrajectory

#: Methods a request may name (an empty ``method`` means ``toas``).
REQUEST_METHODS = method_names()
#: Values of the ``preemption`` parameter.
PREEMPTION_MODES = ("reject", "replace")
#: End-effector limit fields of a request, in the order of ``ee_limits``.
EE_LIMIT_FIELDS = ("v_max", "a_max", "j_max")

_DEFAULTS = {
    "urdf_path": "",
    "tool_frame": "tool0",
    "base_frame": "base_link",
    "joint_limits_file": "",
    "default_limits": "simulation",
    "cap_at_v_max": False,
    "woa.agents": 0,
    "woa.iterations": 0,
    "woa.seed": 0,
    "sample_period": 0.005,
    "default_orientation": [0.0, math.sqrt(0.5), 0.0, math.sqrt(0.5)],
    "home_configuration": [],
    "bag_directory": "bags",
    "settle_time": 0.5,
    "command_lead": 0.1,
    "max_control_points": 2000,
    "max_samples": 400000,
    "planning_timeout": 10.0,
    "planning_memory_limit_mb": 3000,
    "plan_queue_depth": 32,
    "require_drive_feedback": True,
    "feedback_timeout": 1.0,
    "feedback_max_error_rad": 0.5,
    "preemption": "reject",
    "path_tolerance": 0.05,
    "goal_tolerance": 0.005,
    "path_bounds.workspace_min": [-4.0, -4.0, -4.0],
    "path_bounds.workspace_max": [4.0, 4.0, 4.0],
    "path_bounds.max_degree": 7,
    "path_bounds.min_knot_domain": 1e-6,
    "path_bounds.max_knot_domain": 1e6,
    "path_bounds.max_abs_knot": 1e6,
    "path_bounds.min_knot_span_ratio": 1e-9,
    "path_bounds.max_weight_ratio": 1e6,
    "path_bounds.min_path_length": 1e-4,
    # Read-only views of the method registry, so that ROS users (and the
    # .srv comment, which points here) learn the names from the node.
    "methods": list(method_names()),
    "executable_methods": list(executable_method_names()),
}


#: The end-effector limits come from config/planner.yaml (the one source); a node
#: parameter ``end_effector_limits.<set>`` = [v_max, a_max, j_max] overrides one set,
#: an empty one (the default) keeps the file's values.
_PLANNER_EE = load_planner_defaults().end_effector
_DEFAULTS.update({f"end_effector_limits.{name}": [] for name in _PLANNER_EE})


#: ``name -> (description, (low, high) or None)`` for ``ros2 param describe``; every
#: parameter is read once at start-up (read-only). Ranges are the validation's.
PARAMETER_DESCRIPTIONS = {
    "urdf_path": ("URDF of the arm; empty = the package's urdf/toas_9dof.urdf", None),
    "tool_frame": ("URDF frame of the tool", None),
    "base_frame": ("frame_id of ~/path and the markers", None),
    "joint_limits_file": ("named joint-limit sets; empty = config/joint_limits.yaml", None),
    "default_limits": ("joint-limit set of a request whose `limits` is empty", None),
    "cap_at_v_max": ("keep the end-effector v_max as a hard cap for TOAS too", None),
    "woa.agents": ("whale optimiser population, where the WOA runs (see woa.iterations); "
                   "0 = config/woa.yaml", (0, 10000)),
    "woa.iterations": ("whale optimiser iterations: in every segment search of toas_paper; "
                       "in toas only where the seed grids found no feasible seed (after a seed "
                       "toas runs config/woa.yaml's seeded_iterations, default 0: none); "
                       "0 = config/woa.yaml", (0, 10000)),
    "woa.seed": ("seed of a request whose `seed` is 0 (default 0: as `toas plan`)",
                 (0, 2**31 - 1)),
    "sample_period": ("Ts (s): one trajectory point and one command per period",
                      (1e-4, 0.1)),
    "default_orientation": ("tool orientation [x, y, z, w] of a request whose quaternion "
                            "is all zero", None),
    "home_configuration": ("start configuration of the IK (rad, 9 values); empty = the "
                           "robot's home", None),
    "bag_directory": ("one bag per execution below this directory; empty = no bags", None),
    "settle_time": ("s of /joint_states recorded after the last command", (0.0, 60.0)),
    "command_lead": ("s each command is sent before its stamp (the servo cycle it is due)",
                     (0.0, 1.0)),
    "max_control_points": ("requests with more control points are refused", (1, 10**7)),
    "max_samples": ("plans with more 5 ms samples are refused", (1, 10**9)),
    "planning_timeout": ("s a plan may take before it fails with `timeout`", (0.1, 3600.0)),
    "planning_memory_limit_mb": ("address-space limit of the planning worker (MB)",
                                 (200, 10**6)),
    "plan_queue_depth": ("plan requests queued while one plans; more are refused "
                         "`busy: queue full`", (1, 10**4)),
    "require_drive_feedback": ("execute only to drives reporting Operation Enabled, and "
                               "stop on lost feedback; false streams open-loop", None),
    "feedback_timeout": ("s without /joint_states after which an execution stops",
                         (1e-3, 60.0)),
    "feedback_max_error_rad": ("largest distance (rad) of a joint from its recent commands "
                               "before an execution stops", (1e-3, 10.0)),
    "preemption": ("a new execute_path goal while one runs: `reject` it, or `replace` the "
                   "running one (controlled stop, aborted `preempted`, the new one starts "
                   "from where the arm is)", None),
    "path_tolerance": ("m an execute_path goal's measured tool position may be from the "
                       "path before the goal is stopped and aborted (a goal's 0)",
                       (1e-6, 10.0)),
    "goal_tolerance": ("m the measured tool position may end from the path's end for an "
                       "execute_path goal to succeed (a goal's 0)", (1e-6, 10.0)),
    "path_bounds.workspace_min": ("lower corner of the box control points must lie in (m)",
                                  None),
    "path_bounds.workspace_max": ("upper corner of the box control points must lie in (m)",
                                  None),
    "path_bounds.max_degree": ("largest NURBS degree accepted", (1, 100)),
    "path_bounds.min_knot_domain": ("smallest knot domain u_max - u_min accepted", None),
    "path_bounds.max_knot_domain": ("largest knot domain u_max - u_min accepted", None),
    "path_bounds.max_abs_knot": ("largest |knot| accepted", None),
    "path_bounds.min_knot_span_ratio": ("smallest non-zero knot span / knot domain", None),
    "path_bounds.max_weight_ratio": ("largest max(weight) / min(weight)", None),
    "path_bounds.min_path_length": ("shortest path accepted (m)", None),
    "methods": ("read-only: the planning methods a request's `method` may name (the "
                "registry, first = the default)", None),
    "executable_methods": ("read-only: the methods feasible by construction, whose plans "
                           "are executed; the others are baselines, reported only", None),
}
PARAMETER_DESCRIPTIONS.update({
    f"end_effector_limits.{name}": (
        f"[v_max m/s, a_max m/s^2, j_max m/s^3] of the {name!r} set; empty = "
        f"config/planner.yaml", None) for name in _PLANNER_EE})


class RequestInputs(TypedDict):
    """A validated PlanTrajectory request, as :meth:`PlannerNodeConfig.request_inputs` returns it.

    Keys: ``curve`` (the path, m), ``rotation`` ((3, 3) tool orientation),
    ``v_start``/``v_end`` (m/s), ``method``, ``limits`` (joint-limit set
    name), ``ee_limits`` (v_max m/s, a_max m/s^2, j_max m/s^3), ``v_max_cap``,
    ``speed_scale`` (in (0, 1]) and ``seed``.
    """

    curve: NurbsCurve
    rotation: np.ndarray
    v_start: float
    v_end: float
    method: str
    limits: str
    ee_limits: tuple[float, float, float]
    v_max_cap: bool
    speed_scale: float
    seed: int


def _absolute(directory: str) -> str:
    """Return ``directory`` (``~`` expanded) absolute, from the node's working directory at start.

    Every bag path the node reports (``ExecutePath.Result.bag``, the log)
    is then usable from any other process (a relative one was relative to
    the planner's working directory). '' (no bags) stays ''.
    """
    return os.path.abspath(os.path.expanduser(directory)) if directory else ""


def _require(condition: object, name: str, message: str) -> None:
    # ``condition`` is tested for truth: callers pass ``x and y`` expressions.
    if not condition:
        raise ValueError(f"{name}: {message}")


@dataclass(frozen=True)
class PlannerNodeConfig:
    """Validated parameters of the ``toas_planner`` node.

    Attributes mirror the parameters of ``config/toas_planner.yaml``;
    ``end_effector_limits`` maps a limit-set name to ``(v_max, a_max,
    j_max)`` in m/s, m/s^2, m/s^3; ``default_rotation`` is the (3, 3) matrix
    of ``default_orientation``; ``home_configuration`` is None for the
    robot's own home configuration.
    """

    urdf_path: str
    tool_frame: str
    base_frame: str
    joint_limits_file: str
    default_limits: str
    end_effector_limits: dict[str, tuple[float, float, float]]
    cap_at_v_max: bool
    woa_agents: int
    woa_iterations: int
    woa_seed: int
    sample_period: float
    default_rotation: np.ndarray
    home_configuration: Optional[np.ndarray]
    bag_directory: str
    settle_time: float
    max_control_points: int
    max_samples: int
    planning_timeout: float = 10.0
    planning_memory_limit_mb: int = 3000
    plan_queue_depth: int = 32
    require_drive_feedback: bool = True
    feedback_timeout: float = 1.0
    feedback_max_error_rad: float = 0.5
    path_bounds: PathBounds = PathBounds()
    preemption: str = "reject"
    path_tolerance: float = 0.05
    goal_tolerance: float = 0.005
    command_lead: float = 0.1

    @staticmethod
    def parameter_defaults() -> dict[str, Any]:
        """Return ``{parameter name: default}`` (dotted names for nested ones)."""
        return {k: (list(v) if isinstance(v, list) else v) for k, v in _DEFAULTS.items()}

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any]) -> "PlannerNodeConfig":
        """Validate parameter values and return the config.

        Parameters
        ----------
        values : dict
            Parameter name -> value (None for an unset array).

        Returns
        -------
        PlannerNodeConfig

        Raises
        ------
        ValueError
            Naming the first invalid parameter.
        """
        v = {**_DEFAULTS, **{k: x for k, x in values.items() if x is not None}}
        for name in ("tool_frame", "base_frame", "default_limits"):
            _require(isinstance(v[name], str) and v[name], name, "must be a non-empty string")
        ee: dict[str, tuple[float, float, float]] = {}
        for name in (k for k in v if k.startswith("end_effector_limits.")):
            set_name = name.split(".", 1)[1]
            if v[name] is None or len(v[name]) == 0:
                if set_name in _PLANNER_EE:
                    file_ee = _PLANNER_EE[set_name]
                    ee[set_name] = (file_ee.v_max, file_ee.a_max, file_ee.j_max)
                    continue
            limits = np.asarray(v[name], dtype=float).ravel()
            _require(limits.shape == (3,), name, "must be [v_max, a_max, j_max]")
            _require(bool(np.all(np.isfinite(limits) & (limits > 0))), name,
                     f"every limit must be finite and > 0, got {limits.tolist()}")
            ee[name.split(".", 1)[1]] = (float(limits[0]), float(limits[1]), float(limits[2]))
        _require(v["default_limits"] in ee, "default_limits",
                 f"{v['default_limits']!r} has no end_effector_limits entry ({sorted(ee)})")
        for name in ("woa.agents", "woa.iterations", "woa.seed"):
            _require(isinstance(v[name], int) and v[name] >= 0, name,
                     f"must be an integer >= 0, got {v[name]!r}")
        ts = v["sample_period"]
        _require(isinstance(ts, float) and math.isfinite(ts) and 1e-4 <= ts <= 0.1,
                 "sample_period", f"must be in [0.0001, 0.1] s, got {ts!r}")
        settle = v["settle_time"]
        _require(isinstance(settle, (int, float)) and 0.0 <= settle <= 60.0, "settle_time",
                 f"must be in [0, 60] s, got {settle!r}")
        lead = v["command_lead"]
        _require(isinstance(lead, (int, float)) and not isinstance(lead, bool)
                 and 0.0 <= lead <= 1.0, "command_lead", f"must be in [0, 1] s, got {lead!r}")
        for name in ("max_control_points", "max_samples"):
            _require(isinstance(v[name], int) and v[name] > 0, name,
                     f"must be an integer > 0, got {v[name]!r}")
        timeout = v["planning_timeout"]
        _require(isinstance(timeout, (int, float)) and math.isfinite(timeout)
                 and 0.1 <= timeout <= 3600.0, "planning_timeout",
                 f"must be in [0.1, 3600] s, got {timeout!r}")
        for name, low in (("planning_memory_limit_mb", 200), ("plan_queue_depth", 1)):
            _require(isinstance(v[name], int) and v[name] >= low, name,
                     f"must be an integer >= {low}, got {v[name]!r}")
        for name, high in (("feedback_timeout", 60.0), ("feedback_max_error_rad", 10.0)):
            value = v[name]
            _require(isinstance(value, (int, float)) and math.isfinite(value)
                     and 0.0 < value <= high, name, f"must be in (0, {high:g}], got {value!r}")
        _require(v["preemption"] in PREEMPTION_MODES, "preemption",
                 f"must be one of {list(PREEMPTION_MODES)}, got {echo(str(v['preemption']))}")
        for name in ("path_tolerance", "goal_tolerance"):
            value = v[name]
            _require(isinstance(value, (int, float)) and math.isfinite(value)
                     and 1e-6 <= value <= 10.0, name, f"must be in [1e-6, 10] m, got {value!r}")
        _require(isinstance(v["require_drive_feedback"], bool), "require_drive_feedback",
                 f"must be true or false, got {v['require_drive_feedback']!r}")
        for name in ("methods", "executable_methods"):
            _require(list(v[name]) == _DEFAULTS[name], name,
                     f"is read-only (it lists the registry: {_DEFAULTS[name]}), got {v[name]!r}")
        bounds = {}
        for name in (k for k in _DEFAULTS if k.startswith("path_bounds.")):
            value = v[name]
            if isinstance(value, (list, tuple)):
                value = tuple(value)
            bounds[name.split(".", 1)[1]] = value
        try:
            path_bounds = PathBounds(**bounds)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"path_bounds: {exc}") from None
        orientation = np.asarray(v["default_orientation"], dtype=float).ravel()
        _require(orientation.shape == (4,), "default_orientation", "must be [x, y, z, w]")
        quaternion = Quaternion(**dict(zip("xyzw", (float(x) for x in orientation))))
        rotation = conversions.rotation_from_quaternion(quaternion, "default_orientation")
        if rotation is None:
            raise ValueError("default_orientation: must not be all zero")
        if np.allclose(rotation, default_tool_rotation(), rtol=0.0, atol=1e-12):
            # The package default, exactly as plan() uses it: the quaternion's
            # matrix carries 2e-16 round-off, and the plan of a request that
            # asks for the default must be the one the core computes.
            rotation = default_tool_rotation()
        home = v["home_configuration"]
        home = None if home is None or len(home) == 0 else np.asarray(home, dtype=float)
        if home is not None:
            _require(bool(np.all(np.isfinite(home))), "home_configuration", "must be finite")
        return cls(urdf_path=v["urdf_path"], tool_frame=v["tool_frame"],
                   base_frame=v["base_frame"], joint_limits_file=v["joint_limits_file"],
                   default_limits=v["default_limits"], end_effector_limits=ee,
                   cap_at_v_max=bool(v["cap_at_v_max"]), woa_agents=v["woa.agents"],
                   woa_iterations=v["woa.iterations"], woa_seed=v["woa.seed"],
                   sample_period=float(ts), default_rotation=rotation,
                   home_configuration=home, bag_directory=_absolute(v["bag_directory"]),
                   settle_time=float(settle), max_control_points=v["max_control_points"],
                   max_samples=v["max_samples"], planning_timeout=float(timeout),
                   planning_memory_limit_mb=v["planning_memory_limit_mb"],
                   plan_queue_depth=v["plan_queue_depth"], path_bounds=path_bounds,
                   require_drive_feedback=v["require_drive_feedback"],
                   feedback_timeout=float(v["feedback_timeout"]),
                   feedback_max_error_rad=float(v["feedback_max_error_rad"]),
                   preemption=v["preemption"], path_tolerance=float(v["path_tolerance"]),
                   goal_tolerance=float(v["goal_tolerance"]), command_lead=float(lead))

    def woa_options(self, defaults: AsymmetricOptions) -> AsymmetricOptions:
        """Return the WOA options: ``defaults`` with ``woa.agents/iterations`` applied.

        Parameters
        ----------
        defaults : toas_planner.scurve.AsymmetricOptions
            Options of ``config/woa.yaml``.

        Returns
        -------
        toas_planner.scurve.AsymmetricOptions
        """
        if not (self.woa_agents or self.woa_iterations):
            return defaults
        return dataclasses.replace(
            defaults, population_size=self.woa_agents or defaults.population_size,
            iterations=self.woa_iterations or defaults.iterations)

    def request_inputs(self, request: "PlanTrajectory.Request", limit_sets: Sequence[str],
                       name: str = "request") -> RequestInputs:
        """Validate a PlanTrajectory request and return the planner's keyword arguments.

        Parameters
        ----------
        request : toas_planner_interfaces.srv.PlanTrajectory.Request
            The request (or a message with its fields).
        limit_sets : sequence of str
            Joint-limit set names the planner knows.
        name : str
            What the client calls the message, in front of each field name
            of an error (``request.weights[3]``; an execute_path goal's
            fields are ``goal.weights[3]``).

        Returns
        -------
        RequestInputs
            ``curve``, ``rotation``, ``v_start``, ``v_end``, ``method``,
            ``limits``, ``ee_limits`` (the set's, each lowered by a request's
            non-zero ``v_max``/``a_max``/``j_max``), ``v_max_cap`` (True if the
            request gave ``v_max``: it is then a hard cap), ``speed_scale``
            (in (0, 1]), ``seed``.

        Raises
        ------
        ValueError
            Naming the field that is wrong, ``name.field``.
        """
        method = request.method or "toas"
        if method not in REQUEST_METHODS:
            # A client's string is echoed cut short: it may be megabytes long.
            raise ValueError(f"{name}.method: unknown method {echo(method)}; "
                             f"one of {list(REQUEST_METHODS)}")
        limits = request.limits or self.default_limits
        if limits not in limit_sets or limits not in self.end_effector_limits:
            known = sorted(set(limit_sets) & set(self.end_effector_limits))
            raise ValueError(f"{name}.limits: unknown joint-limit set {echo(limits)}; "
                             f"one of {known}")
        configured = self.end_effector_limits[limits]
        ee: list[float] = []
        for field, value_set in zip(EE_LIMIT_FIELDS, configured):
            value = getattr(request, field)
            # A request may tighten the configured limits, never widen them.
            if not (math.isfinite(value) and 0.0 <= value <= value_set):
                raise ValueError(f"{name}.{field} must be 0 (configured) or in "
                                 f"(0, {value_set:g}] (limit set {limits!r}), got {value!r}")
            ee.append(float(value) if value > 0.0 else float(value_set))
        scale = request.speed_scale
        if not (math.isfinite(scale) and 0.0 <= scale <= 1.0):
            raise ValueError(f"{name}.speed_scale must be in (0, 1] (0 = 1), got {scale!r}")
        scale = float(scale) if scale > 0.0 else 1.0
        if scale < MIN_SPEED_SCALE:
            raise ValueError(f"{name}.speed_scale must be >= {MIN_SPEED_SCALE} (or 0 = 1), "
                             f"got {scale!r}")
        v_max = ee[0]
        for field in ("start_velocity", "end_velocity"):
            value = getattr(request, field)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name}.{field} must be finite and >= 0, got {value!r}")
            if value > v_max:
                raise ValueError(f"{name}.{field} = {value:.6g} m/s exceeds the end-effector "
                                 f"v_max = {v_max:g} m/s of this request (limit set "
                                 f"{limits!r})")
        curve = conversions.curve_from_request(request, self.max_control_points,
                                               self.path_bounds, name)
        rotation = conversions.rotation_from_quaternion(request.orientation,
                                                        f"{name}.orientation")
        return {"curve": curve,
                "rotation": self.default_rotation if rotation is None else rotation,
                "v_start": float(request.start_velocity), "v_end": float(request.end_velocity),
                "method": method, "limits": limits,
                "ee_limits": (ee[0], ee[1], ee[2]), "v_max_cap": request.v_max > 0.0,
                "speed_scale": scale, "seed": int(request.seed) or self.woa_seed}
