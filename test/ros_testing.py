"""Helpers for tests that talk to nodes: processes, spinning, service calls.

The fixtures that use them live in ``conftest.py``; tests import the helper
functions from here (``from ros_testing import call_service``).
"""

import contextlib
import time
from pathlib import Path

import pytest
from toas_planner.runtime.processes import ManagedProcess

REPO_ROOT = Path(__file__).resolve().parent.parent

#: Seconds a node gets to exit after SIGINT before SIGTERM, then SIGKILL.
STOP_TIMEOUT_S = 5.0


class NodeProcess(ManagedProcess):
    """A node under test as a separate process (see :class:`ManagedProcess`).

    Parameters
    ----------
    argv : list of str
        The command line.
    env : dict
        Its environment.
    log_path : pathlib.Path
        File receiving its stdout and stderr.
    name : str
        Name used in messages.
    """

    def __init__(self, argv, env, log_path, name):
        super().__init__(name, argv, env, log_path, cwd=REPO_ROOT)

    def stop(self, timeout=STOP_TIMEOUT_S):
        """Stop the process: SIGINT, then SIGTERM, then SIGKILL; return its code."""
        return super().stop(timeout)


def wait_until(predicate, timeout, interval=0.05):
    """Poll ``predicate`` until it returns true or ``timeout`` seconds pass."""
    deadline = time.monotonic() + timeout
    while True:
        if predicate():
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(interval)


def spin_until(node, predicate, timeout):
    """Spin ``node`` until ``predicate()`` is true; return whether it became true."""
    import rclpy

    executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() >= deadline:
                return False
            executor.spin_once(timeout_sec=0.05)
        return True
    finally:
        executor.remove_node(node)


def call_service(node, client, request, timeout=30.0, resend_after=None):
    """Call a service and return its response; fail the test on a time-out.

    ``resend_after`` (s), for idempotent services only: send the request
    again when no reply came within that time, until ``timeout``. A server
    that answers at once can lose the reply to a client it discovered less
    than rmw_fastrtps's 100 ms before (the server logs "failed to send
    response"); on a loaded host that happens to the first call after
    ``wait_for_service``, and a second request is then answered.
    """
    if not client.wait_for_service(timeout_sec=timeout):
        pytest.fail(f"service {client.srv_name} not available after {timeout:.0f} s",
                    pytrace=False)
    deadline = time.monotonic() + timeout
    futures = [client.call_async(request)]
    while True:
        remaining = deadline - time.monotonic()
        wait = remaining if resend_after is None else min(remaining, resend_after)
        if spin_until(node, lambda: any(f.done() for f in futures), max(wait, 0.0)):
            return next(f for f in futures if f.done()).result()
        if time.monotonic() >= deadline:
            pytest.fail(f"service {client.srv_name} did not answer within {timeout:.0f} s "
                        f"({len(futures)} request(s) sent)", pytrace=False)
        futures.append(client.call_async(request))


#: Seconds before a warm-up request is sent again, and the most a warm-up
#: waits for its other requests in flight once one is answered.
WARM_UP_RESEND_S = 5.0
WARM_UP_GRACE_S = 30.0


def warm_up(node, client, request, timeout=120.0, answers=None):
    """One round trip on ``client`` with ``request``, re-sent until answered; return the reply.

    ``request`` must be safe to repeat and answered at once (a refusal,
    ``~/stop`` while idle); ``answers(reply)``, where given, tells whether a
    reply counts (a "busy" refusal need not). After the round trip the
    server has discovered the client, so a request that must not be sent
    twice (a plan that executes, a burst, a stop) can then be sent once: its
    reply is not lost to discovery (see :func:`call_service`). The requests
    sent after the first one answered are waited for too (those before it
    were served before it: one client's requests are served in order), so
    none is left in a server's queue; one of them unanswered after
    ``WARM_UP_GRACE_S`` fails the test.
    """
    if not client.wait_for_service(timeout_sec=timeout):
        pytest.fail(f"service {client.srv_name} not available after {timeout:.0f} s",
                    pytrace=False)

    def answered(f):
        return f.done() and (answers is None or answers(f.result()))

    sent = []
    deadline = time.monotonic() + timeout
    while not any(answered(f) for f in sent):
        if time.monotonic() >= deadline:
            pytest.fail(f"service {client.srv_name}: no warm-up reply within {timeout:.0f} s "
                        f"({len(sent)} request(s) sent)", pytrace=False)
        sent.append(client.call_async(request))
        spin_until(node, lambda: any(answered(f) for f in sent), WARM_UP_RESEND_S)
    first = next(i for i, f in enumerate(sent) if answered(f))
    if not spin_until(node, lambda: all(f.done() for f in sent[first:]), WARM_UP_GRACE_S):
        pytest.fail(f"service {client.srv_name}: warm-up requests still in flight after "
                    f"{WARM_UP_GRACE_S:.0f} s", pytrace=False)
    return sent[first].result()


def warm_up_plan(node, client):
    """:func:`warm_up` of a ``PlanTrajectory`` client, with a request refused at once."""
    from toas_planner.path.library import load_curve
    from toas_planner.ros.conversions import plan_request

    request = plan_request(load_curve("diamond"), "bla")
    request.method = "no_such_method"
    reply = warm_up(node, client, request, answers=lambda r: not r.message.startswith("busy"))
    assert not reply.success and "method" in reply.message, reply.message


def read_bag_with_rosbags(bag_dir):
    """Read a bag with rosbags, the independent reader, types taken only from the bag.

    Returns
    -------
    connections : dict
        topic -> (msgtype, msgcount).
    rows : list of tuple
        (topic, msgtype, log_time_ns, message) in log-time order.
    meta : types.SimpleNamespace
        ``message_count``, ``start_time``, ``end_time`` of the bag.
    """
    import types

    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    with Reader(bag_dir) as reader:
        for conn in reader.connections:
            assert conn.msgdef.data, f"{conn.topic}: no schema in the bag"
            store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        connections = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        rows = [(conn.topic, conn.msgtype, t, store.deserialize_cdr(raw, conn.msgtype))
                for conn, t, raw in reader.messages()]
        meta = types.SimpleNamespace(message_count=reader.message_count,
                                     start_time=reader.start_time, end_time=reader.end_time)
    return connections, rows, meta


def check_bag_robot_model(rows, urdf_file, tf_fraction=0.25, min_matched_fraction=0.9):
    """Check a bag's robot model and TF against its joint states; return the pairs checked.

    ``rows`` as from :func:`read_bag_with_rosbags`. The URDF in
    ``/robot_description`` must be ``urdf_file``'s text; composing the recorded
    ``/tf_static`` and each recorded ``/tf`` from the base to ``tool0`` (a tree
    walk with scipy's quaternion conversion, independent of the publisher's
    Pinocchio path) must give Pinocchio's FK of the ``/joint_states`` message
    with the same stamp, to 1e-9. ``tf_fraction``: /tf per joint state
    (the bridge's tf_rate_hz / joint_state_rate_hz).
    """
    from pathlib import Path

    import numpy as np
    from toas_planner.kinematics.link_transforms import compose
    from toas_planner.kinematics.robot import RobotModel

    transforms = link_transforms_of
    by_topic = {}
    for topic, _, _, msg in rows:
        by_topic.setdefault(topic, []).append(msg)
    descriptions = by_topic.get("/robot_description", [])
    assert len(descriptions) == 1, f"{len(descriptions)} /robot_description messages"
    assert descriptions[0].data == Path(urdf_file).read_text(encoding="utf-8")
    statics = by_topic.get("/tf_static", [])
    assert len(statics) == 1, f"{len(statics)} /tf_static messages"
    static = transforms(statics[0])
    assert [(t.parent, t.child) for t in static] == [("link9", "tool0")]
    robot = RobotModel.from_urdf(urdf_file)
    data = robot.make_data()
    tf_by_stamp = {(m.transforms[0].header.stamp.sec, m.transforms[0].header.stamp.nanosec): m
                   for m in by_topic.get("/tf", []) if m.transforms}
    states = by_topic.get("/joint_states", [])
    assert states, "no /joint_states"
    matched = 0
    for state in states:
        tf = tf_by_stamp.get((state.header.stamp.sec, state.header.stamp.nanosec))
        if tf is None:
            continue
        matched += 1
        assert len(tf.transforms) == robot.nq
        q = dict(zip(state.name, state.position))
        rotation, position = compose(static + transforms(tf), "base_link", "tool0")
        r_fk, p_fk = robot.fk([q[n] for n in robot.joint_names], data)
        np.testing.assert_allclose(position, p_fk, rtol=0, atol=1e-9)
        np.testing.assert_allclose(rotation, r_fk, rtol=0, atol=1e-9)
    # /tf comes with every n-th joint state, carrying its stamp. Both are
    # recorded by subscriptions that start and stop a moment apart (at close,
    # the 200 Hz joint states' backlog is longer: measured, the last 0.4 s of
    # /tf had no recorded joint state), so only the /tf inside the recorded
    # joint states' time span must find theirs.
    stamps = [s.header.stamp.sec * 10**9 + s.header.stamp.nanosec for s in states]
    inside = [k for k in tf_by_stamp if min(stamps) <= k[0] * 10**9 + k[1] <= max(stamps)]
    assert inside, "no /tf within the joint states' time span"
    assert matched >= min_matched_fraction * len(inside), (matched, len(inside))
    assert len(inside) >= 0.5 * tf_fraction * len(states), \
        (len(inside), len(states), tf_fraction)
    return matched


def link_transforms_of(msg):
    """Return a TFMessage's transforms as LinkTransforms (parent, child, R, p)."""
    import numpy as np
    from scipy.spatial.transform import Rotation

    from toas_planner.kinematics.link_transforms import LinkTransform

    out = []
    for t in msg.transforms:
        r, p = t.transform.rotation, t.transform.translation
        out.append(LinkTransform(t.header.frame_id, t.child_frame_id,
                                 Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix(),
                                 np.array([p.x, p.y, p.z])))
    return out


@contextlib.contextmanager
def unwritable_directory(path):
    """Make ``path`` refuse new entries inside the block; restore it after.

    As root (mode bits do not stop root) the directory is made immutable
    with ``chattr +i``, as the fault battery did; otherwise its write bits
    are cleared. Files already open inside it stay writable either way.
    Skips the test when neither is possible (no CAP_LINUX_IMMUTABLE).
    """
    import os
    import stat
    import subprocess

    path = Path(path)
    if os.geteuid() == 0:
        done = subprocess.run(["chattr", "+i", str(path)], capture_output=True, text=True)
        if done.returncode != 0:
            pytest.skip(f"cannot make a directory immutable here: {done.stderr.strip()}")
        try:
            yield path
        finally:
            subprocess.run(["chattr", "-i", str(path)], check=True)
    else:
        mode = path.stat().st_mode
        path.chmod(mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
        try:
            yield path
        finally:
            path.chmod(mode)
