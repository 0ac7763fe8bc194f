"""Locate the package's data files (URDF, config) installed or in-tree.

Installed (``pip install`` / colcon) the files live in
``<prefix>/share/toas_planner``; from a source checkout they sit beside the
package. Core code must not depend on ament_index, so this module looks in
both places itself.
"""

import sys
from pathlib import Path

PACKAGE = "toas_planner"
_SOURCE_ROOT = Path(__file__).resolve().parent.parent


def share_directory() -> Path:
    """Return the package share directory holding ``urdf/`` and ``config/``.

    Returns
    -------
    pathlib.Path
        ``<prefix>/share/toas_planner`` when installed there, else the
        source tree root.
    """
    candidates = [Path(sys.prefix) / "share" / PACKAGE]
    try:  # a real ROS install: the ament index knows best
        from ament_index_python.packages import get_package_share_directory

        candidates.insert(0, Path(get_package_share_directory(PACKAGE)))
    except Exception:  # noqa: BLE001 - not installed in an ament prefix
        pass
    # An editable/source checkout wins so edits to config/ show at once.
    if (_SOURCE_ROOT / "package.xml").is_file():
        candidates.insert(0, _SOURCE_ROOT)
    for candidate in candidates:
        if (candidate / "config").is_dir():
            return candidate
    return _SOURCE_ROOT


def config_path(*parts: str) -> Path:
    """Return the absolute path of a file under ``config/``."""
    return share_directory().joinpath("config", *parts)


def urdf_path(name: str = "toas_9dof.urdf") -> Path:
    """Return the absolute path of a URDF under ``urdf/``."""
    return share_directory().joinpath("urdf", name)
