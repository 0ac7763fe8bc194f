"""``preemption: replace``: a new execute_path goal stops the running one and starts after it.

Its own node pair (the parameter is read at start-up; ``reject`` is tested
in test_execute_action.py). Judged from the results and both bags: the
replaced goal comes to rest along its path within the joint limits and is
aborted ``preempted``; the new one starts from where the arm stopped (the
approach move from the measured pose) and succeeds; no drive faults. A run
the host spoiled (a drive fault after the bridge dropped late commands, see
``HostStalled``) is repeated, as in test_execute_action.py.
"""

import numpy as np
from action_msgs.msg import GoalStatus
from ros_testing import spin_until
from test_execute_action import (SEND_GOAL, GoalRun, HostStalled, Result, bag_rows,
                                 commands_of, diamond_goal, fd_ratios, no_drive_fault,
                                 ready_action_client, run_repeating_if_host_stalled, REL)
from test_system import (BRIDGE, BRIDGE_ARGS, BRIDGE_SERVICES, PLAN, PLANNER, PLANNER_PARAMS,
                         Watcher)
from toas_planner.kinematics.joint_limits import load_joint_limits


def test_replace_stops_the_running_goal_and_the_new_one_starts_from_the_arm(
        launch_node, ros_node, tmp_path):
    launch_node(BRIDGE, *BRIDGE_ARGS, wait_services=BRIDGE_SERVICES,
                wait_topics=("/joint_states",))
    launch_node(PLANNER, "--ros-args", "--params-file", str(PLANNER_PARAMS),
                "-p", f"bag_directory:={tmp_path / 'bags'}", "-p", "preemption:=replace",
                wait_services=[PLAN, SEND_GOAL])
    watcher = Watcher(ros_node)
    assert watcher.wait_drives(lambda s, v: v["state"] == "Switch On Disabled", timeout=30)
    assert watcher.trigger("enable").success
    assert watcher.wait_drives(lambda s, v: v["state"] == "Operation Enabled", timeout=30)
    client = ready_action_client(ros_node)
    run_repeating_if_host_stalled(watcher, lambda: _replace_once(ros_node, client))


def _wait_out(ros_node, second):
    """Wait for the replacing goal's result, if it was sent."""
    if second:
        assert spin_until(ros_node, second[0][1].done, 60)
        handle = second[0][1].result()
        if handle.accepted:
            assert spin_until(ros_node, handle.get_result_async().done, 300)


def _replace_once(ros_node, client):
    """Run the replace scenario once (raises HostStalled when the host spoiled it)."""
    second = []

    def replace_at_25_percent(run, feedback):
        if feedback.fraction > 0.25 and not second:
            second.append((feedback.arc_length, client.send_goal_async(
                diamond_goal(), feedback_callback=lambda m: None)))

    first = GoalRun(ros_node, client, diamond_goal(), on_feedback=replace_at_25_percent)
    try:
        status, result = first.wait()
    except HostStalled:
        _wait_out(ros_node, second)  # the next run starts with no goal running
        raise
    assert second, "the first goal ended before 25 % feedback"
    replaced_at, sent = second[0]
    assert status == GoalStatus.STATUS_ABORTED, result.message
    assert result.status == Result.STATUS_ABORTED
    assert result.message.startswith("preempted"), result.message
    assert replaced_at <= result.arc_length < result.path_length
    assert spin_until(ros_node, sent.done, 60)
    handle = sent.result()
    assert handle.accepted
    done = handle.get_result_async()
    assert spin_until(ros_node, done.done, 300)
    new = done.result()
    if new.result.bag:
        no_drive_fault(bag_rows(new.result))  # HostStalled before judging the outcome
    assert new.status == GoalStatus.STATUS_SUCCEEDED, new.result.message
    rows_first, rows_new = bag_rows(result), bag_rows(new.result)
    q_first, qd_first = commands_of(rows_first)
    q_new, _ = commands_of(rows_new)
    limits = load_joint_limits("simulation")
    for q in (q_first, q_new):
        v, a, inside = fd_ratios(q, limits)
        assert v <= 1 + REL and a <= 1 + REL and inside
    assert np.all(qd_first[-1] == 0.0)
    # The new goal's stream begins where the arm came to rest (its approach move).
    gap = float(np.max(np.abs(q_new[0] - q_first[-1])))
    print(f"\nreplaced at s = {replaced_at:.4f} m, at rest at s = {result.arc_length:.4f} m; "
          f"new goal: {new.result.message}; first command {gap:.2e} rad from the last one")
    assert gap < 1e-3
    assert new.result.execution_time > new.result.planned_duration  # approach included
    assert no_drive_fault(rows_first) and no_drive_fault(rows_new)
