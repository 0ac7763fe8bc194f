"""Loopback-only DDS environment for every process of this project.

DDS must never leave the loopback interface here (tests, demo, CI, user
tools). Every entry point calls :func:`apply_loopback_env` before rclpy is
imported, and every test or demo that starts a subprocess passes it
:func:`loopback_environ`. A user who has a DDS set-up of their own keeps it
only by asking explicitly, with ``TOAS_KEEP_DDS_ENV=1``.
"""

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

#: Set to ``1`` to keep an already-set discovery range / Fast DDS profile.
KEEP_ENV_VAR = "TOAS_KEEP_DDS_ENV"

PROFILE_NAME = "fastdds_loopback.xml"


def loopback_profile_path() -> Path:
    """Return the path of the loopback-only Fast DDS profile.

    Looks in the installed package share first, then in the source tree.

    Returns
    -------
    pathlib.Path
        Absolute path of ``config/fastdds_loopback.xml``.
    """
    from toas_planner.resources import config_path

    return config_path(PROFILE_NAME)


def loopback_environ(base: Mapping[str, Any] | None = None,
                     domain_id: int | None = None) -> dict[str, Any]:
    """Return a copy of an environment with loopback-only DDS settings.

    Parameters
    ----------
    base : mapping, optional
        Environment to start from (default: ``os.environ``).
    domain_id : int, optional
        ``ROS_DOMAIN_ID`` to set; left as in ``base`` when None.

    Returns
    -------
    dict
        The new environment; ``base`` is not modified.
    """
    env = dict(os.environ if base is None else base)
    keep = env.get(KEEP_ENV_VAR) == "1"
    if not (keep and env.get("ROS_AUTOMATIC_DISCOVERY_RANGE")):
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if not (keep and env.get("FASTRTPS_DEFAULT_PROFILES_FILE")):
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(loopback_profile_path())
    # Static peers from a user's shell would point discovery elsewhere.
    if not keep:
        env.pop("ROS_STATIC_PEERS", None)
        env.pop("ROS_LOCALHOST_ONLY", None)
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(int(domain_id))
    return env


def apply_loopback_env() -> None:
    """Apply :func:`loopback_environ` to this process, before rclpy loads."""
    env = loopback_environ()
    for key in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTRTPS_DEFAULT_PROFILES_FILE",
                "RMW_IMPLEMENTATION"):
        os.environ[key] = env[key]
    if os.environ.get(KEEP_ENV_VAR) != "1":
        os.environ.pop("ROS_STATIC_PEERS", None)
        os.environ.pop("ROS_LOCALHOST_ONLY", None)


__all__ = ["apply_loopback_env", "loopback_environ", "loopback_profile_path",
           "KEEP_ENV_VAR"]
