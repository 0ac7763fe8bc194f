"""Every ROS name this package uses, with its type and QoS, declared once.

Plain data (no rclpy), so the rclpy-free parts -- the bag reader, the offline
review, the benchmarks -- and the ROS layer read the same declarations;
:mod:`toas_planner.ros.interfaces` turns them into rclpy QoS profiles and
message classes. ``docs/interfaces.md`` lists them for users.
"""

from dataclasses import dataclass
from types import MappingProxyType

#: Name of the planner node; its private names (``~/x``) resolve under it.
PLANNER_NODE = "toas_planner"
#: Name of the servo bridge node.
BRIDGE_NODE = "servo_bridge"


@dataclass(frozen=True)
class QosSpec:
    """A QoS profile as data.

    Attributes
    ----------
    depth : int
        History depth (KEEP_LAST).
    reliable : bool
        RELIABLE (True) or BEST_EFFORT.
    transient_local : bool
        TRANSIENT_LOCAL (latched, True) or VOLATILE.
    """

    depth: int
    reliable: bool = True
    transient_local: bool = False


#: Latched: the last message for late joiners (plans, paths, the URDF).
LATCHED = QosSpec(depth=1, reliable=True, transient_local=True)
#: The 200 Hz streams: reliable, volatile.
STREAM = QosSpec(depth=10, reliable=True, transient_local=False)
#: ROS's default profile (reliable, volatile, depth 10).
DEFAULT = QosSpec(depth=10)


@dataclass(frozen=True)
class Topic:
    """A topic: absolute name, type (``pkg/msg/Name``) and QoS of its publisher."""

    name: str
    type_name: str
    qos: QosSpec


@dataclass(frozen=True)
class Service:
    """A service: absolute name and type (``pkg/srv/Name``)."""

    name: str
    type_name: str


@dataclass(frozen=True)
class Action:
    """An action: absolute name and type (``pkg/action/Name``)."""

    name: str
    type_name: str


def _planner(name: str) -> str:
    return f"/{PLANNER_NODE}/{name}"


def _bridge(name: str) -> str:
    return f"/{BRIDGE_NODE}/{name}"


JOINT_COMMANDS = Topic("/joint_commands", "sensor_msgs/msg/JointState", STREAM)
JOINT_STATES = Topic("/joint_states", "sensor_msgs/msg/JointState", STREAM)
DIAGNOSTICS = Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", DEFAULT)
PLANNED_TRAJECTORY = Topic(_planner("planned_trajectory"),
                           "trajectory_msgs/msg/JointTrajectory", LATCHED)
PATH = Topic(_planner("path"), "nav_msgs/msg/Path", LATCHED)
VELOCITY_LIMIT = Topic(_planner("velocity_limit"), "std_msgs/msg/Float64MultiArray", LATCHED)
PLANNED_SPEED = Topic(_planner("planned_speed"), "std_msgs/msg/Float64MultiArray", LATCHED)
SEGMENT_BOUNDARIES = Topic(_planner("segment_boundaries"), "std_msgs/msg/Float64MultiArray",
                           LATCHED)
MARKERS = Topic(_planner("markers"), "visualization_msgs/msg/MarkerArray", LATCHED)
#: The robot model, latched for late joiners (as robot_state_publisher does).
ROBOT_DESCRIPTION = Topic("/robot_description", "std_msgs/msg/String", LATCHED)
#: tf2_ros's dynamic broadcaster profile (reliable, volatile, depth 100).
TF = Topic("/tf", "tf2_msgs/msg/TFMessage", QosSpec(depth=100))
TF_STATIC = Topic("/tf_static", "tf2_msgs/msg/TFMessage", LATCHED)
#: Speed override of the running execution (0..1), jerk-limited by the planner.
SPEED_SCALE = Topic(_planner("speed_scale"), "std_msgs/msg/Float64", DEFAULT)
#: ros2_control's forward_command_controller convention: positions in URDF joint order.
FORWARD_COMMANDS = Topic("/forward_position_controller/commands",
                         "std_msgs/msg/Float64MultiArray", DEFAULT)

PLAN = Service(_planner("plan"), "toas_planner_interfaces/srv/PlanTrajectory")
STOP = Service(_planner("stop"), "std_srvs/srv/Trigger")
#: Emergency: end the stream at once (a moving arm's drives then fault).
HALT = Service(_planner("halt"), "std_srvs/srv/Trigger")
ENABLE = Service(_bridge("enable"), "std_srvs/srv/Trigger")
DISABLE = Service(_bridge("disable"), "std_srvs/srv/Trigger")
RESET_FAULT = Service(_bridge("reset_fault"), "std_srvs/srv/Trigger")
#: Plan and execute a path: feedback, cancel (controlled stop), preemption.
EXECUTE_PATH = Action(_planner("execute_path"), "toas_planner_interfaces/action/ExecutePath")

#: Every topic by name.
TOPICS = MappingProxyType({t.name: t for t in (
    JOINT_COMMANDS, JOINT_STATES, DIAGNOSTICS, PLANNED_TRAJECTORY, PATH, VELOCITY_LIMIT,
    PLANNED_SPEED, SEGMENT_BOUNDARIES, MARKERS, ROBOT_DESCRIPTION, TF, TF_STATIC,
    SPEED_SCALE, FORWARD_COMMANDS)})
#: Every service by name.
SERVICES = MappingProxyType(
    {s.name: s for s in (PLAN, STOP, HALT, ENABLE, DISABLE, RESET_FAULT)})
#: Every action by name.
ACTIONS = MappingProxyType({a.name: a for a in (EXECUTE_PATH,)})
#: The planner's topics recorded into each execution's bag, besides what it sends.
PLAN_TOPICS = (PLANNED_TRAJECTORY, PATH, VELOCITY_LIMIT, PLANNED_SPEED, SEGMENT_BOUNDARIES)
#: The servo bridge's topics recorded into each execution's bag.
RECORDED_INPUTS = (JOINT_STATES, DIAGNOSTICS, TF)
