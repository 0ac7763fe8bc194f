"""Child processes the project starts itself (nodes in the demo, benchmarks, tests).

There is no ros2 launch here, so the demo, the streaming benchmark and the
test fixtures start nodes as processes of their own. Each runs in a session
of its own with its output in a log file, and is stopped by process group:
SIGINT (what ros2 launch sends), then SIGTERM, then SIGKILL, each with a
time-out. Nothing here imports rclpy.
"""

import os
import signal
import subprocess
from collections.abc import Mapping, Sequence
from pathlib import Path

#: Seconds a process gets to exit after each of SIGINT and SIGTERM.
STOP_TIMEOUT_S = 10.0


class ManagedProcess:
    """A child process in its own session, its stdout and stderr in a log file.

    Parameters
    ----------
    name : str
        Name used in messages.
    argv : sequence of str
        The command line.
    env : mapping
        Its environment.
    log_path : str or pathlib.Path
        File receiving its output.
    cwd : str or pathlib.Path, optional
        Working directory.
    """

    def __init__(self, name: str, argv: Sequence[str], env: Mapping[str, str],
                 log_path: str | os.PathLike[str],
                 cwd: str | os.PathLike[str] | None = None) -> None:
        self.name = name
        self.argv = list(argv)
        self.log_path = Path(log_path)
        self._log = open(self.log_path, "wb")
        self.popen = subprocess.Popen(self.argv, env=dict(env), stdout=self._log,
                                      stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                      start_new_session=True,
                                      cwd=None if cwd is None else str(cwd))

    @property
    def pid(self) -> int:
        """Return the process id (also its process group id)."""
        return self.popen.pid

    def alive(self) -> bool:
        """Return True while the process runs."""
        return self.popen.poll() is None

    def log(self) -> str:
        """Return everything the process printed so far."""
        if not self._log.closed:
            self._log.flush()
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def tail(self, lines: int = 20) -> str:
        """Return the last ``lines`` lines of the log."""
        return "\n".join(self.log().splitlines()[-lines:])

    def signal(self, signum: int) -> None:
        """Send ``signum`` to the process group (no-op once it has exited)."""
        if self.alive():
            try:
                os.killpg(self.popen.pid, signum)
            except ProcessLookupError:
                pass

    def stop(self, timeout: float = STOP_TIMEOUT_S) -> int:
        """Stop the process (SIGINT, SIGTERM, SIGKILL); return its exit code."""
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

    def wait_exit(self, timeout: float) -> int | None:
        """Wait for the process to exit by itself; return its code or None."""
        try:
            return self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None
