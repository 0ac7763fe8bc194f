"""The planner's bag recorder as a child process: its subscriptions off the streamer's interpreter.

Why a process: the bag records ``/joint_states`` and ``/tf`` (200 Hz each)
and ``/diagnostics`` while the planner streams ``/joint_commands``. In the
planner's process every one of those messages held the interpreter lock
the 200 Hz streaming thread needs (the send lateness p99 was 1.85 ms, max
28 ms). Here a child process owns the :class:`~toas_planner.ros.bag_writer.BagWriter`
and the :class:`~toas_planner.ros.bag_recorder.BagRecorder` subscriptions;
the planner sends it, over a socket pair, what it records itself (the plan's
topics, the commands after the run) as CDR bytes.

Lifetime: :class:`RecorderProcess` starts the child (same process group, so
a group signal reaches it; it ignores SIGINT/SIGTERM and leaves when the
parent says so or its socket closes -- the parent exited, even by SIGKILL
-- closing an open bag first). :meth:`RecorderProcess.stop` ends it; the
node calls it on shutdown.

Protocol (pickled tuples over :class:`multiprocessing.connection.Connection`):
``("open", directory, ((topic, type_name), ...))`` -> ``("ok", path)`` or
``("error", exception type name, why)``; ``("topic", name, type_name, qos_dicts)``;
``("message", name, cdr, log_time_ns or None, publish_time_ns or None)``;
``("close",)`` -> ``("closed", why)`` (empty when the bag is complete);
``("exit",)``.
"""

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from multiprocessing.connection import Connection
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

if TYPE_CHECKING:
    from rclpy.node import Node
    from rclpy.qos import QoSProfile

    from toas_planner.ros.bag_recorder import BagRecorder
    from toas_planner.ros.bag_writer import BagWriter

#: Name of the recorder's node (leading underscore: hidden in ``ros2 node list``).
RECORDER_NODE = "_toas_planner_bag_recorder"
#: Seconds between two polls of the subscriptions while a bag is open.
POLL_PERIOD_S = 0.02
#: Seconds the parent waits for a reply (the child's start-up included).
REPLY_TIMEOUT_S = 60.0
#: Seconds the child gets to exit after ``exit`` before it is killed.
EXIT_TIMEOUT_S = 20.0


#: A protocol item the parent sends (see the module docstring).
Request = (tuple[Literal["open"], str, tuple[tuple[str, str], ...]]
           | tuple[Literal["topic"], str, str, tuple[dict[str, Any], ...]]
           | tuple[Literal["message"], str, bytes, int | None, int | None]
           | tuple[Literal["close"]] | tuple[Literal["exit"]])
#: The child's reply to ``open`` and ``close``.
Reply = (tuple[Literal["ok"], str] | tuple[Literal["error"], str, str]
         | tuple[Literal["closed"], str])


class RecorderError(OSError):
    """The recorder process failed or did not answer; the message says what."""


class RemoteBag:
    """An open bag in the recorder process (the parent's handle).

    Attributes
    ----------
    path : pathlib.Path
        The bag directory.
    """

    def __init__(self, process: "RecorderProcess", path: str | os.PathLike[str]) -> None:
        self._process = process
        self.path = Path(path)
        self._closed = False

    def add_topic(self, topic: str, type_name: str,
                  qos: "QoSProfile | list[QoSProfile] | tuple[QoSProfile, ...] | None" = None
                  ) -> None:
        """Add a topic the parent records itself (see ``BagWriter.add_topic``)."""
        from toas_planner.ros.bag_writer import qos_profile_to_dict

        profiles = () if qos is None else (qos if isinstance(qos, (list, tuple)) else [qos])
        self._process.send(("topic", topic, type_name,
                            tuple(qos_profile_to_dict(q) for q in profiles)))

    def write(self, topic: str, msg: Any, log_time_ns: int | None = None,
              publish_time_ns: int | None = None) -> None:
        """Queue one message (instance or CDR bytes); times in ns, None = the child's now."""
        from toas_planner.ros.bag_writer import message_cdr

        data = msg if isinstance(msg, (bytes, bytearray)) else message_cdr(msg)
        self._process.send(("message", topic, bytes(data), log_time_ns, publish_time_ns))

    def record(self, topic: str, msg: Any, publish_time_ns: int | None = None) -> None:
        """Write a message published now (log time: the child's clock when it arrives)."""
        self.write(topic, msg, None, publish_time_ns)

    def close(self, timeout: float = REPLY_TIMEOUT_S) -> None:
        """Close the bag (after everything sent before); raise OSError saying why it is incomplete.

        Idempotent.
        """
        if self._closed:
            return
        self._closed = True
        reply = self._process.request(("close",), timeout)
        if reply[0] != "closed":
            raise RecorderError(f"bag {self.path}: unexpected reply {reply!r}")
        if reply[1]:
            raise OSError(reply[1])


class RecorderProcess:
    """Start and talk to the recorder child process.

    Parameters
    ----------
    env : mapping, optional
        Its environment (default: this process's).
    """

    def __init__(self, env: Mapping[str, str] | None = None) -> None:
        parent, child = socket.socketpair()
        environ = dict(os.environ if env is None else env)
        # The child imports this package the way the parent did.
        root = str(Path(__file__).resolve().parents[2])
        environ["PYTHONPATH"] = os.pathsep.join(
            p for p in (root, environ.get("PYTHONPATH")) if p)
        try:
            self.popen = subprocess.Popen(
                [sys.executable, "-m", "toas_planner.ros.recorder_process",
                 str(child.fileno())], pass_fds=(child.fileno(),), env=environ,
                stdin=subprocess.DEVNULL)
        finally:
            child.close()
        self._conn = Connection(parent.detach())
        self._send_lock = threading.Lock()
        self._request_lock = threading.Lock()

    @property
    def pid(self) -> int:
        """Return the child's process id."""
        return self.popen.pid

    def alive(self) -> bool:
        """Return True while the child runs."""
        return self.popen.poll() is None

    def send(self, item: Request) -> None:
        """Send one protocol item (no reply); raise RecorderError if the child is gone."""
        try:
            with self._send_lock:
                self._conn.send(item)
        except (OSError, ValueError) as exc:
            raise RecorderError(f"bag recorder process gone ({type(exc).__name__}: {exc}; "
                                f"exit code {self.popen.poll()})") from None

    def request(self, item: Request, timeout: float = REPLY_TIMEOUT_S) -> Reply:
        """Send ``item`` and return the child's reply (a tuple)."""
        with self._request_lock:
            self.send(item)
            try:
                ready = self._conn.poll(timeout)
                reply = self._conn.recv() if ready else None
            except (EOFError, OSError) as exc:
                raise RecorderError(f"bag recorder process gone ({type(exc).__name__}; "
                                    f"exit code {self.popen.poll()})") from None
        if reply is None:
            raise RecorderError(f"bag recorder process did not answer {item[0]!r} within "
                                f"{timeout:g} s")
        return reply

    def open(self, directory: str | os.PathLike[str],
             subscribe: Sequence[tuple[str, str]]) -> RemoteBag:
        """Open a bag in the child and subscribe it to topics.

        Parameters
        ----------
        directory : str or pathlib.Path
            The bag directory (see ``BagWriter``).
        subscribe : sequence of (str, str)
            ``(topic, type_name)`` the child records from the bus.

        Returns
        -------
        RemoteBag
            The handle.

        Raises
        ------
        ValueError or OSError
            The child's reason the bag cannot be opened.
        """
        reply = self.request(("open", str(directory),
                              tuple((topic, type_name) for topic, type_name in subscribe)))
        match reply:
            case ("ok", path):
                return RemoteBag(self, path)
            case ("error", kind, why):
                raise (ValueError if kind == "ValueError" else OSError)(why)
        raise RecorderError(f"bag {directory}: unexpected reply {reply!r}")

    def stop(self, timeout: float = EXIT_TIMEOUT_S) -> int:
        """End the child (it closes an open bag first); return its exit code."""
        try:
            self.send(("exit",))
        except RecorderError:
            pass
        try:
            code = self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            code = self.popen.wait(timeout)
        self._conn.close()
        return code


# -- the child ------------------------------------------------------------------

class _Recorder:
    """The child's state: the node, and the open bag (writer + recorder) if any."""

    def __init__(self, node: "Node") -> None:
        self.node = node
        self.writer: BagWriter | None = None
        self.recorder: BagRecorder | None = None

    def handle(self, item: Request) -> Reply | None:
        """Carry out one protocol item; return the reply or None."""
        match item:
            case ("open", directory, subscribe):
                return self._open(directory, subscribe)
            case ("close",):
                return ("closed", self.close())
        if self.recorder is None:
            return None  # a late record for a bag already closed: dropped
        match item:
            case ("topic", name, type_name, qos_dicts):
                try:
                    self.recorder.add_topic(name, type_name, list(qos_dicts) or None)
                except ValueError as exc:
                    self._note(f"topic {name!r} not recorded: {exc}")
            case ("message", topic, data, log_ns, publish_ns):
                try:
                    self.recorder.record(topic, data, publish_ns, log_ns)
                except ValueError as exc:
                    self._note(f"message on {topic!r} not recorded: {exc}")
        return None

    def _note(self, why: str) -> None:
        recorder = self.recorder
        if recorder is None:
            return
        recorder.write_errors += 1
        if not recorder.error:
            recorder.error = why

    def _open(self, directory: str, subscribe: Sequence[tuple[str, str]]) -> Reply:
        from toas_planner.ros.bag_recorder import BagRecorder
        from toas_planner.ros.bag_writer import BagWriter

        if self.writer is not None:
            self.close()
        try:
            writer = BagWriter(directory)
        except (OSError, ValueError) as exc:
            return ("error", type(exc).__name__, str(exc))
        recorder = BagRecorder(self.node, writer)
        try:
            for topic, type_name in subscribe:
                recorder.subscribe(topic, type_name)
        except (OSError, ValueError) as exc:
            recorder.destroy()
            try:
                writer.close()
            except OSError:
                pass
            return ("error", type(exc).__name__, str(exc))
        self.writer, self.recorder = writer, recorder
        return ("ok", str(writer.path))

    def poll(self) -> None:
        """Write what waits on the open bag's subscriptions."""
        if self.recorder is not None:
            self.recorder.poll()

    def close(self) -> str:
        """Close the open bag; return why it is incomplete ('' if it is not)."""
        writer, recorder = self.writer, self.recorder
        self.writer = self.recorder = None
        if writer is None or recorder is None:  # (set together)
            return ""
        recorder.poll()  # what arrived up to now
        recorder.destroy()
        why = ""
        if recorder.error:
            why = f"{recorder.write_errors} messages not recorded: {recorder.error}"
        try:
            writer.close()
        except OSError as exc:
            why = why or str(exc)
        return why


def serve(conn: Connection, node: "Node") -> None:
    """Run the child's loop until ``exit`` or the parent's end; close an open bag last."""
    state = _Recorder(node)
    try:
        while True:
            # Idle: block on the socket; recording: wake to poll the topics.
            timeout = None if state.recorder is None else POLL_PERIOD_S
            next_poll = time.monotonic() + POLL_PERIOD_S
            while conn.poll(timeout):
                item = conn.recv()
                if item[0] == "exit":
                    return
                reply = state.handle(item)
                if reply is not None:
                    conn.send(reply)
                if state.recorder is None:
                    timeout = None
                else:
                    timeout = max(0.0, next_poll - time.monotonic())
            state.poll()
    except (EOFError, OSError):
        pass  # the parent is gone
    finally:
        state.close()


def main(argv: Sequence[str] | None = None) -> int:
    """Child entry point: ``python -m toas_planner.ros.recorder_process FD``."""
    argv = sys.argv[1:] if argv is None else argv
    # The parent decides when recording ends (a Ctrl-C reaches the whole
    # process group; the parent's controlled stop still records).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    conn = Connection(int(argv[0]))
    from toas_planner.runtime.dds_env import apply_loopback_env

    apply_loopback_env()
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(RECORDER_NODE)
    try:
        serve(conn, node)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        conn.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
