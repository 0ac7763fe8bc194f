"""Run one node as a program: the start-up, spin and shutdown a node's ``main`` shares.

rclpy is imported only when :func:`run_node` runs, after the loopback DDS
environment is applied (importing this module loads no middleware).
"""

import gc
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, TypeVar

from toas_planner.runtime.dds_env import apply_loopback_env

if TYPE_CHECKING:
    from rclpy.node import Node

NodeT = TypeVar("NodeT", bound="Node")


def run_node(program: str, make_node: Callable[[], NodeT], *,
             stop: Callable[[NodeT], object] | None = None,
             refused: tuple[type[Exception], ...] = (), refused_as: str = "cannot start",
             freeze_gc: bool = False, args: list[str] | None = None) -> int:
    """Create a node, spin it until SIGINT/SIGTERM or shutdown, then clean up.

    Parameters
    ----------
    program : str
        Name in the start-up error line on stderr.
    make_node : callable
        ``make_node() -> Node``, called after ``rclpy.init``.
    stop : callable, optional
        ``stop(node)``, called before the node is destroyed (its threads,
        servers).
    refused : tuple of exception types
        What ``make_node`` raises for a start-up the program refuses (bad
        parameters, a port in use): one line ``<program>: <refused_as>: <error>``
        on stderr and exit code 2 instead of a traceback.
    refused_as : str
        The words before the error in that line.
    freeze_gc : bool
        ``gc.freeze()`` before spinning: what was loaded at start-up lives
        for the whole run, so a full collection need not walk it (a stall
        of a periodic cycle).
    args : list of str, optional
        Arguments for ``rclpy.init`` (default: the process's own).

    Returns
    -------
    int
        0 after a signal or shutdown, 2 for a refused start-up.
    """
    apply_loopback_env()
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=args)
    node = None
    try:
        try:
            node = make_node()
        except refused as exc:
            sys.stderr.write(f"{program}: {refused_as}: {exc}\n")
            return 2
        if freeze_gc:
            gc.freeze()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            if stop is not None:
                stop(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


__all__ = ["run_node"]
