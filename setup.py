"""Install script of the toas_planner ament_python package."""

from glob import glob
import os

from setuptools import find_packages, setup

PACKAGE = "toas_planner"


def share(*patterns):
    """Return the files matching ``patterns`` (relative to this directory)."""
    here = os.path.dirname(os.path.abspath(__file__))
    files = []
    for pattern in patterns:
        files.extend(os.path.relpath(f, here) for f in glob(os.path.join(here, pattern)))
    return sorted(files)


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/urdf", share("urdf/*.urdf")),
        (f"share/{PACKAGE}/config", share("config/*.yaml", "config/*.xml")),
        (f"share/{PACKAGE}/config/paths", share("config/paths/*.yaml")),
        (f"share/{PACKAGE}/launch", share("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="toas_planner developers",
    maintainer_email="toas-planner@users.noreply.github.com",
    description="Time-optimal asymmetric S-curve trajectory planning for a 9-DOF arm.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "toas = toas_planner.cli:console_main",
            "planner_node = toas_planner.ros.planner_node:main",
            "servo_bridge = toas_planner.ros.servo_bridge_node:main",
            "topic_echo = toas_planner.ros.topic_echo:main",
            "live_view = toas_planner.ros.live_view:main",
        ],
    },
)
