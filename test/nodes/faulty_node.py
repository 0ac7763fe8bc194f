"""Test-only: the planner node or the servo bridge with a fault injected into callbacks.

``faulty_node.py planner|bridge [--ros-args ...]`` runs the real node with:

- ``planner``: its 1 Hz diagnostics timer raising on its first call, the
  feedback poller's /diagnostics handler on its first and third (the
  planner takes its own diagnostics too), and the
  ``/toas_planner/speed_scale`` subscription raising for the value
  :data:`POISON`;
- ``bridge``: the ``/forward_position_controller/commands`` subscription
  raising for a command whose first position is :data:`POISON`.

The raise is ``RuntimeError(FAULT)``. The callback guard logs a callback's
traceback at most once per :data:`LOG_PERIOD_S` here (an hour: within a test
every further error of the same callback is only counted).
"""

import sys

from toas_planner.runtime.dds_env import apply_loopback_env

apply_loopback_env()

from toas_planner.ros import callback_guard  # noqa: E402

#: The value that makes an injected callback raise.
POISON = 12345.0
#: Text of the injected exception.
FAULT = "injected fault for the callback guard test"
#: The guard's log period in this process (s).
LOG_PERIOD_S = 3600.0


def _planner(args):
    from toas_planner.ros import planner_node

    check = planner_node.check_speed_scale

    def poisoned_check(value, name):
        if value == POISON:
            raise RuntimeError(FAULT)
        return check(value, name)

    status = planner_node.PlannerNode._diagnostic_status
    calls = []

    def first_call_raises(self):
        calls.append(None)
        if len(calls) == 1:
            raise RuntimeError(FAULT)
        return status(self)

    on_diagnostics = planner_node.PlannerNode._on_diagnostics
    handled = []

    def first_and_third_raise(self, msg):
        handled.append(None)
        if len(handled) in (1, 3):
            raise RuntimeError(FAULT)
        return on_diagnostics(self, msg)

    planner_node.check_speed_scale = poisoned_check
    planner_node.PlannerNode._diagnostic_status = first_call_raises
    planner_node.PlannerNode._on_diagnostics = first_and_third_raise
    return planner_node.main(args)


def _bridge(args):
    from toas_planner.ros import servo_bridge_node
    from toas_planner.servo.bridge import ServoBridge

    submit = ServoBridge.submit_command

    def poisoned_submit(self, q, v, *rest, **kwargs):
        if len(q) and q[0] == POISON:
            raise RuntimeError(FAULT)
        return submit(self, q, v, *rest, **kwargs)

    ServoBridge.submit_command = poisoned_submit
    return servo_bridge_node.main(args)


def main():
    """Run the node named by the first argument with its fault injected."""
    callback_guard.LOG_PERIOD_S = LOG_PERIOD_S
    which, rest = sys.argv[1], sys.argv[2:]
    args = [sys.argv[0], *rest]
    return {"planner": _planner, "bridge": _bridge}[which](args)


if __name__ == "__main__":
    sys.exit(main())
