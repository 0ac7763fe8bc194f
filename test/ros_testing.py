"""Helpers for tests that talk to nodes: processes, spinning, service calls.

The fixtures that use them live in ``conftest.py``; tests import the helper
functions from here (``from ros_testing import call_service``).
"""

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent

#: Seconds a node gets to exit after SIGINT before SIGTERM, then SIGKILL.
STOP_TIMEOUT_S = 5.0


class NodeProcess:
    """A node running as a separate process, with its log captured to a file.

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
        self.argv = list(argv)
        self.name = name
        self.log_path = Path(log_path)
        self._log = open(self.log_path, "wb")
        # A session of its own, so the whole group can be signalled.
        self.popen = subprocess.Popen(self.argv, env=env, stdout=self._log,
                                      stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                      start_new_session=True, cwd=str(REPO_ROOT))

    @property
    def pid(self):
        """Return the process id."""
        return self.popen.pid

    def alive(self):
        """Return True while the process runs."""
        return self.popen.poll() is None

    def log(self):
        """Return everything the process printed so far."""
        if not self._log.closed:
            self._log.flush()
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def signal(self, signum):
        """Send ``signum`` to the process group (no-op once it has exited)."""
        if self.alive():
            try:
                os.killpg(self.popen.pid, signum)
            except ProcessLookupError:
                pass

    def stop(self, timeout=STOP_TIMEOUT_S):
        """Stop the process: SIGINT, then SIGTERM, then SIGKILL; return its code."""
        for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if not self.alive():
                break
            self.signal(signum)
            try:
                self.popen.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                continue
        code = self.popen.wait(timeout=timeout)
        self._log.close()
        return code

    def wait_exit(self, timeout):
        """Wait for the process to exit by itself; return its code or None."""
        try:
            return self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None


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


def call_service(node, client, request, timeout=30.0):
    """Call a service and return its response; fail the test on a time-out."""
    if not client.wait_for_service(timeout_sec=timeout):
        pytest.fail(f"service {client.srv_name} not available after {timeout:.0f} s",
                    pytrace=False)
    future = client.call_async(request)
    if not spin_until(node, future.done, timeout):
        pytest.fail(f"service {client.srv_name} did not answer within {timeout:.0f} s",
                    pytrace=False)
    return future.result()
