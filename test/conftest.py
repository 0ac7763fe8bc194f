"""Shared fixtures: loopback-only ROS environment and node subprocesses.

Every test process and every node a test starts runs loopback-only DDS
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` plus the Fast DDS profile in
``config/fastdds_loopback.xml``) on a ``ROS_DOMAIN_ID`` of this pytest run,
claimed with a lock file in ``$TMPDIR/toas_test_domains`` for the whole
session, so parallel runs on one machine never share a domain
(``TOAS_TEST_DOMAIN_ID`` overrides the choice).

Fixtures
--------
ros_env
    The environment (dict) for subprocesses that use rclpy.
ros_node
    An rclpy node in the test process (rclpy initialised once per session).
launch_node, module_launch_node
    ``launch_node(module, *args, wait_services=(), wait_topics=(), ...)``
    starts ``python -m module`` (or a script, if ``module`` ends in ``.py``)
    as a separate process, waits (bounded) until
    its services/topics are discoverable and returns a :class:`NodeProcess`.
    Every process is stopped by PID at teardown, even when the test fails,
    and the logs of the nodes of a failed test are printed in its report.
"""

import fcntl
import os
import sys
import tempfile
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from ros_testing import NodeProcess, wait_until  # noqa: E402
from toas_planner.runtime.dds_env import loopback_environ  # noqa: E402

#: Domains a pytest run may claim: away from 0 (a user's default) and the
#: small ids people use by hand.
TEST_DOMAIN_IDS = range(100, 200)
#: One lock file per domain id; a run holds its lock for the whole session.
DOMAIN_LOCK_DIR = Path(tempfile.gettempdir()) / "toas_test_domains"


def claim_domain_id(lock_dir=DOMAIN_LOCK_DIR, candidates=TEST_DOMAIN_IDS, start=None):
    """Claim a ROS domain id no other pytest run of this machine holds.

    Parameters
    ----------
    lock_dir : pathlib.Path
        Directory of the lock files (created if missing).
    candidates : sequence of int
        Domain ids to try, from ``start`` on, wrapping round.
    start : int, optional
        Index into ``candidates`` to start at (default: from the pid, so
        concurrent runs rarely contend for the same file).

    Returns
    -------
    tuple of (int, file)
        The domain id and its open lock file. The ``flock`` lasts as long
        as the file stays open, i.e. until this process exits (even when
        killed): a crashed run frees its domain by itself. Two runs that
        used ``100 + pid % 100`` could share a domain and see each other's
        nodes; a lock cannot be held twice.

    Raises
    ------
    RuntimeError
        If every candidate is held.
    """
    lock_dir.mkdir(parents=True, exist_ok=True)
    candidates = list(candidates)
    start = os.getpid() if start is None else start
    for i in range(len(candidates)):
        domain = candidates[(start + i) % len(candidates)]
        # open() makes a non-inheritable fd, so node subprocesses do not keep
        # the lock alive after this run ends.
        lock_file = open(lock_dir / f"domain-{domain}.lock", "a+")
        try:
            fcntl.flock(lock_file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            lock_file.close()
            continue
        lock_file.seek(0)
        lock_file.truncate()
        lock_file.write(f"{os.getpid()}\n")
        lock_file.flush()
        return domain, lock_file
    raise RuntimeError(f"every ROS domain id in {candidates[0]}..{candidates[-1]} is held by "
                       f"another test run (locks in {lock_dir}); set TOAS_TEST_DOMAIN_ID")


if os.environ.get("TOAS_TEST_DOMAIN_ID"):
    DOMAIN_ID = int(os.environ["TOAS_TEST_DOMAIN_ID"])
    _DOMAIN_LOCK = None  # chosen by hand: the caller keeps it apart from other runs
else:
    DOMAIN_ID, _DOMAIN_LOCK = claim_domain_id()

# The test process itself uses rclpy too: configure it before rclpy loads.
os.environ.update(loopback_environ(domain_id=DOMAIN_ID))
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
os.environ["ROS_DOMAIN_ID"] = str(DOMAIN_ID)

#: Seconds to wait for a node's services/topics to appear.
DISCOVERY_TIMEOUT_S = 30.0

#: The planner node's ``planning_timeout`` (s) in tests that do not set one.
#: It is a wall-clock deadline (10 s by default): two suites sharing two cores
#: plan several times slower than an idle machine, and a test about anything
#: but the deadline must not fail because of the host's load.
TEST_PLANNING_TIMEOUT_S = 600.0
PLANNER_NODE = "toas_planner.ros.planner_node"


def with_test_planning_timeout(module, args):
    """Return ``args`` with ``planning_timeout`` set for the planner node, unless given."""
    if module != PLANNER_NODE or any("planning_timeout" in str(a) for a in args):
        return tuple(args)
    ros_args = () if "--ros-args" in args else ("--ros-args",)
    return (*args, *ros_args, "-p", f"planning_timeout:={TEST_PLANNING_TIMEOUT_S}")


def pytest_report_header(config):
    """Name the ROS domain of this run in pytest's header."""
    how = "TOAS_TEST_DOMAIN_ID" if _DOMAIN_LOCK is None else f"locked in {DOMAIN_LOCK_DIR}"
    return f"ROS_DOMAIN_ID {DOMAIN_ID} ({how})"


#: Fixtures that make a test a ``system`` test (DDS in this process or node processes).
SYSTEM_FIXTURES = frozenset({"ros_env", "rclpy_session", "ros_node", "launch_node",
                             "module_launch_node"})


#: Markers a test module or test sets itself that keep it out of ``unit``.
NOT_UNIT_MARKERS = ("system", "integration", "lint")


# tryfirst: the markers must be on the items before ``-m`` deselects (its
# hook is in pytest's mark plugin), in pytest-xdist workers as well.
@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Mark every test ``system``, ``integration``, ``lint`` or ``unit``.

    A test is a system test when it uses one of :data:`SYSTEM_FIXTURES`, or
    when it or its module is marked ``system`` (one that starts processes by
    itself). Tests that plan whole paths end to end are marked
    ``integration`` and the whole-code linters ``lint`` by their modules or
    themselves. Every other test is a unit test.
    """
    for item in items:
        if item.get_closest_marker("system") is None and \
                SYSTEM_FIXTURES.intersection(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.system)
        if not any(item.get_closest_marker(name) for name in NOT_UNIT_MARKERS):
            item.add_marker(pytest.mark.unit)


@pytest.hookimpl(tryfirst=True, hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Remember each phase's report on the item, so teardown sees failures."""
    outcome = yield
    report = outcome.get_result()
    setattr(item, f"rep_{report.when}", report)


@pytest.fixture(scope="session")
def ros_env():
    """Return the environment for subprocesses that use rclpy."""
    env = loopback_environ(domain_id=DOMAIN_ID)
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    env["PYTHONUNBUFFERED"] = "1"
    env["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(REPO_ROOT), env.get("PYTHONPATH", "")) if p)
    return env


@pytest.fixture(scope="session")
def rclpy_session():
    """Initialise rclpy once for the test process; shut it down at the end."""
    import rclpy

    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.shutdown(context=context)


@pytest.fixture
def ros_node(rclpy_session, request):
    """Return an rclpy node in the test process, destroyed after the test."""
    import rclpy

    name = "test_" + "".join(c if c.isalnum() else "_" for c in request.node.name)[:40]
    node = rclpy.create_node(name, context=rclpy_session)
    try:
        yield node
    finally:
        node.destroy_node()


def _wait_discoverable(probe, process, services, topics, timeout):
    """Wait until ``services`` and ``topics`` are in the graph, or fail clearly."""
    missing = []

    def ready():
        if not process.alive():
            return True
        names = {name for name, _ in probe.get_service_names_and_types()}
        names |= {name for name, _ in probe.get_topic_names_and_types()}
        missing[:] = [n for n in (*services, *topics) if n not in names]
        return not missing

    wait_until(ready, timeout)
    if not process.alive():
        pytest.fail(f"{process.name} exited with code {process.popen.returncode} "
                    f"during start-up; its log:\n{process.log()}", pytrace=False)
    if missing:
        pytest.fail(f"{process.name}: {missing} not discoverable after {timeout:.0f} s; "
                    f"its log:\n{process.log()}", pytrace=False)


def _launcher(ros_env, log_dir, rclpy_session, failed):
    """Yield a node-process factory; stop its processes after, printing logs if ``failed()``."""
    import rclpy

    processes = []
    probe = rclpy.create_node("test_launch_probe", context=rclpy_session)

    def launch(module, *args, name=None, wait_services=(), wait_topics=(),
               timeout=DISCOVERY_TIMEOUT_S, env=None):
        if module.endswith(".py"):  # a script, e.g. a test-only node
            name = name or Path(module).stem
            argv = [sys.executable, str(Path(module).resolve()), *args]
        else:
            name = name or module.rsplit(".", 1)[-1]
            argv = [sys.executable, "-m", module, *with_test_planning_timeout(module, args)]
        log_path = log_dir / f"{name}-{len(processes)}.log"
        process = NodeProcess(argv,
                              {**ros_env, **(env or {})}, log_path, name)
        processes.append(process)
        _wait_discoverable(probe, process, tuple(wait_services), tuple(wait_topics), timeout)
        return process

    try:
        yield launch
    finally:
        probe.destroy_node()
        for process in processes:
            process.stop()
        if failed():
            for process in processes:
                sys.stderr.write(f"\n----- log of {process.name} (pid {process.pid}, "
                                 f"exit {process.popen.returncode}) -----\n{process.log()}")


@pytest.fixture
def launch_node(request, ros_env, tmp_path, rclpy_session):
    """Return a factory that starts node processes and stops them at teardown."""
    def failed():
        return any(getattr(getattr(request.node, f"rep_{w}", None), "failed", False)
                   for w in ("setup", "call"))

    yield from _launcher(ros_env, tmp_path, rclpy_session, failed)


@pytest.fixture(scope="module")
def module_launch_node(request, ros_env, tmp_path_factory, rclpy_session):
    """Like ``launch_node``, for one node set shared by a module's tests.

    The processes stop after the module's last test; their logs are printed
    when any test failed meanwhile.
    """
    failures_before = request.session.testsfailed
    yield from _launcher(ros_env, tmp_path_factory.mktemp("nodes"), rclpy_session,
                         lambda: request.session.testsfailed > failures_before)
