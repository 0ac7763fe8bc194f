"""Plans of the built-in paths shared by every test module of one pytest process.

:func:`toas_planner.planner.api.plan` is deterministic (test_planner_determinism
checks it bit for bit) and a ``PlanResult`` is immutable with read-only
arrays, so tests that only read a default plan of the diamond or the
butterfly share one computation instead of planning it again per module.
Tests about planning itself (determinism, the worker, hashes against a fresh
plan in a fresh process) call ``plan`` directly.
"""

import functools

from toas_planner.path.library import load_curve
from toas_planner.planner.api import PlanRequest, plan


@functools.lru_cache(maxsize=None)
def cached_plan(path, method, limits="simulation"):
    """Return ``plan()`` of a built-in path with the default request fields.

    Parameters
    ----------
    path : str
        ``diamond`` or ``butterfly``.
    method : str
    limits : str
        Joint-limit set name.

    Returns
    -------
    PlanResult
    """
    return plan(PlanRequest(curve=load_curve(path), method=method, limits=limits))
