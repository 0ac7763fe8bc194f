"""The controlled stop: jerk-limited deceleration along the path within the joint limits.

The core (``plan_stop``) is checked on real plans against hand-written
finite differences; the node's ``~/stop`` is checked from the bag of a run
with the servo bridge (drives stay Operation Enabled, no fault, every
command within the limits, the last one at rest).
"""

import time

import numpy as np
import pytest
from ros_testing import call_service, read_bag_with_rosbags, spin_until, warm_up, warm_up_plan
from std_srvs.srv import Trigger
from toas_planner.kinematics.joint_limits import load_joint_limits
from toas_planner.path.library import load_curve
from toas_planner.planner.api import PlanRequest, plan
from toas_planner.planner.stopping import clock_profile, plan_stop

TS = 0.005
REL = 1e-6


def _fd_within_limits(q, limits, ts=TS):
    """Independent check: the paper's finite differences against the limits."""
    qd = np.diff(q, axis=0) / ts
    qdd = (q[2:] - 2 * q[1:-1] + q[:-2]) / ts ** 2
    v = np.max(np.abs(qd) / np.asarray(limits.velocity))
    a = np.max(np.abs(qdd) / np.asarray(limits.acceleration))
    inside = np.all((q >= np.asarray(limits.position_lower) - 1e-9)
                    & (q <= np.asarray(limits.position_upper) + 1e-9))
    return v, a, inside


@pytest.fixture(scope="module", params=["toas", "bla"])
def planned(request):
    result = plan(PlanRequest(curve=load_curve("diamond"), method=request.param, seed=5))
    assert result.ok, result.message
    return result.trajectory, load_joint_limits("simulation")


def test_clock_profile_goes_from_rate_one_to_rest_with_bounded_jerk():
    for a in (16.0, 2.0, 0.25):
        rate, advance = clock_profile(a, 0.05, TS)
        assert rate[0] == 1.0 and rate[-1] == 0.0
        assert np.all(np.diff(rate) <= 1e-12)  # never speeds up
        assert np.all(np.diff(advance) >= 0.0)
        accel = np.diff(rate) / TS
        assert np.max(-accel) <= a * (1 + 1e-9)
        ramp = min(0.05, 0.5 / a)  # shortened where the rate change is small
        jerk = np.diff(accel) / TS
        assert np.max(np.abs(jerk)) <= a / ramp * (1 + 1e-6)
        # The distance of a symmetric rate ramp from 1 to 0 is half its time.
        total = 1.0 / a + ramp
        assert advance[-1] == pytest.approx(total / 2, rel=1e-3)


def test_stop_from_anywhere_ends_at_rest_on_the_trajectory_within_the_limits(planned):
    trajectory, limits = planned
    n = len(trajectory.q)
    rng = np.random.default_rng(12)
    for k in sorted(rng.integers(0, n - 1, size=25)):
        stop = plan_stop(trajectory.q, trajectory.qd, TS, limits, int(k))
        assert stop.start >= k
        sent = np.vstack([trajectory.q[:stop.start], stop.q, stop.q[-1:]])  # the drives hold
        v, a, inside = _fd_within_limits(sent, limits)
        assert v <= 1 + REL and a <= 1 + REL and inside, (k, v, a)
        assert np.all(stop.qd[-1] == 0.0)
        if not stop.finishes:
            # Sooner at rest than the plan, and on it: the trajectory clock
            # only moves forward, within the plan's time.
            assert stop.time_to_rest < (n - 1 - k) * TS
            assert np.all(np.diff(stop.tau) >= 0)
            assert stop.tau[-1] <= (n - 1) * TS
            # Between the plan's samples: each stop sample is within one
            # sample step of the plan (joint space).
            j = np.clip(np.round(stop.tau / TS).astype(int), 0, n - 1)
            step = np.max(np.abs(np.diff(trajectory.q, axis=0)))
            assert np.max(np.abs(stop.q - trajectory.q[j])) <= step


def test_stop_requested_at_the_very_end_finishes_the_plan(planned):
    trajectory, limits = planned
    stop = plan_stop(trajectory.q, trajectory.qd, TS, limits, len(trajectory.q) - 3)
    assert stop.finishes
    np.testing.assert_array_equal(stop.q, trajectory.q[-3:])


def test_plan_stop_names_bad_arguments(planned):
    trajectory, limits = planned
    with pytest.raises(ValueError, match="k_from"):
        plan_stop(trajectory.q, trajectory.qd, TS, limits, len(trajectory.q))
    with pytest.raises(ValueError, match="q and qd"):
        plan_stop(trajectory.q, trajectory.qd[:-1], TS, limits, 0)


# -- through the node, with the servo bridge ---------------------------------------

PLANNER = "toas_planner.ros.planner_node"
BRIDGE = "toas_planner.ros.servo_bridge_node"


def test_stop_service_decelerates_without_fault_and_the_bag_shows_it(launch_node, ros_node,
                                                                     tmp_path):
    from test_system import BRIDGE_ARGS, BRIDGE_SERVICES, PLANNER_PARAMS, Watcher, \
        diamond_request, in_state

    # The system tests' bridge: its timing windows (a command applied in its
    # cycle up to 0.25 s after its stamp) and watchdog (2 s) let a planner
    # starved by a loaded machine stream on. With the shipped 10 ms window a
    # fresh-clone `make test` beside another one (`make test-stress`) lost
    # nearly every command (lateness p50 135 ms): the drives stood still,
    # faulted after 180 commands and this test failed before its stop. The
    # stop must still end at rest (the last command's velocity is 0 below),
    # so the longer watchdog hides nothing.
    launch_node(BRIDGE, *BRIDGE_ARGS,
                wait_services=BRIDGE_SERVICES, wait_topics=("/joint_states",))
    launch_node(PLANNER, "--ros-args", "--params-file", str(PLANNER_PARAMS),
                "-p", f"bag_directory:={tmp_path / 'bags'}",
                wait_services=["/toas_planner/plan", "/toas_planner/stop"])
    watcher = Watcher(ros_node)
    assert watcher.wait_drives(in_state("Switch On Disabled"), timeout=30)
    assert watcher.trigger("enable").success
    assert watcher.wait_drives(in_state("Operation Enabled"), timeout=30)
    # The experiment limits (0.1 rad/s): slow enough that a bridge starved
    # by a loaded machine keeps its following error far inside its window,
    # so a fault here would be the stop's.
    request = diamond_request("bla")
    request.limits = "experiment"
    # ~/stop answers at once: its client is discovered before the stream (a
    # reply to a client the server discovered less than rmw_fastrtps's
    # 100 ms before can be lost, see call_service), by a call that is safe
    # to repeat while nothing moves.
    stop = ros_node.create_client(Trigger, "/toas_planner/stop")
    idle = warm_up(ros_node, stop, Trigger.Request())
    assert idle.message == "nothing to stop", idle.message
    warm_up_plan(ros_node, watcher.plan)  # the plan executes: sent once
    response = call_service(ros_node, watcher.plan, request, timeout=120)
    assert response.success, response.message
    assert spin_until(ros_node, lambda: len(watcher.commands) >= 300, 60)
    n_before = len(watcher.commands)
    began = time.monotonic()
    reply = call_service(ros_node, stop, Trigger.Request(), timeout=30)
    elapsed = time.monotonic() - began
    assert reply.success, reply.message
    assert reply.message.startswith("stopping"), reply.message
    print(f"\n~/stop after {n_before} commands seen, answered in {elapsed:.3f} s: "
          f"{reply.message}")
    bags = tmp_path / "bags"
    assert spin_until(ros_node, lambda: any((d / "metadata.yaml").is_file()
                                            for d in bags.iterdir()), 60)
    # Every drive is still enabled and none faulted (their own diagnostics).
    assert watcher.wait_drives(lambda s, v: v["state"] == "Operation Enabled"
                               and v["fault_active"] == "false", timeout=30), \
        {j: v["state"] + "/" + v["last_fault"] for j, (_, v) in watcher.drives().items()}
    bag_dir = next(d for d in bags.iterdir() if (d / "metadata.yaml").is_file())
    _, rows, _ = read_bag_with_rosbags(bag_dir)
    commands = np.array([msg.position for topic, _, _, msg in rows
                         if topic == "/joint_commands"])
    last_velocity = [msg.velocity for topic, _, _, msg in rows
                     if topic == "/joint_commands"][-1]
    assert 300 <= len(commands) < len(response.trajectory.points)
    limits = load_joint_limits("experiment")
    v, a, inside = _fd_within_limits(np.vstack([commands, commands[-1:]]), limits)
    print(f"stop from the bag: {len(commands)} commands, max |qd|/limit {v:.4f}, "
          f"max |qdd|/limit {a:.4f}")
    assert v <= 1 + REL and a <= 1 + REL and inside
    assert np.all(np.array(last_velocity) == 0.0)
    # No drive reported a fault at any time of the run (the bag's /diagnostics).
    for topic, _, _, msg in rows:
        if topic == "/diagnostics":
            for status in msg.status:
                if status.name.startswith("servo_bridge: "):
                    values = {kv.key: kv.value for kv in status.values}
                    assert values.get("fault_active") != "true", values
