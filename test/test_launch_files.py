"""Launch files in launch/: what can be checked without launch, and a real run when it is there.

Without ``launch``/``launch_ros`` (ROS 2 from PyPI wheels has neither) the
files are checked statically: they compile, define
``generate_launch_description``, name only console scripts of this package
and parameter files that are installed in the share directory. On a real
Jazzy install the description is also built and its nodes inspected.
"""

import ast
import importlib.util
import sys
from importlib import metadata
from pathlib import Path

import pytest
from ros_testing import REPO_ROOT

LAUNCH_FILES = sorted((REPO_ROOT / "launch").glob("*.launch.py"))
SHARE = Path(sys.prefix) / "share" / "toas_planner"


def _console_scripts():
    dist = metadata.distribution("toas_planner")
    return {ep.name for ep in dist.entry_points if ep.group == "console_scripts"}


def _keyword_strings(tree, keyword):
    return [kw.value.value for node in ast.walk(tree) if isinstance(node, ast.Call)
            for kw in node.keywords
            if kw.arg == keyword and isinstance(kw.value, ast.Constant)]


def test_the_two_launch_files_exist():
    assert {p.name for p in LAUNCH_FILES} == {"demo.launch.py", "planner.launch.py"}


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=lambda p: p.name)
def test_launch_file_compiles_and_names_real_scripts_and_params(path):
    source = path.read_text(encoding="utf-8")
    tree = ast.parse(source, filename=str(path))
    compile(tree, str(path), "exec")
    functions = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in functions
    assert not functions["generate_launch_description"].args.args
    executables = _keyword_strings(tree, "executable")
    assert executables, "no Node(executable=...)"
    assert set(executables) <= _console_scripts(), set(executables) - _console_scripts()
    assert set(_keyword_strings(tree, "package")) == {"toas_planner"}
    params = [c.value for c in ast.walk(tree)
              if isinstance(c, ast.Constant) and isinstance(c.value, str)
              and c.value.endswith(".yaml")]
    assert params
    for name in params:
        assert (SHARE / "config" / name).is_file(), f"{name} is not installed in {SHARE}"
        assert (REPO_ROOT / "config" / name).is_file()
    # Installed by setup.py where ros2 launch looks, and up to date.
    installed = SHARE / "launch" / path.name
    assert installed.is_file(), f"{installed} missing: run make setup"
    assert installed.read_bytes() == path.read_bytes(), f"{installed} is stale"


def test_demo_launch_starts_the_bridge_and_the_planner():
    tree = ast.parse((REPO_ROOT / "launch" / "demo.launch.py").read_text())
    assert {"servo_bridge", "planner_node"} <= set(_keyword_strings(tree, "executable"))


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=lambda p: p.name)
def test_launch_description_builds_on_a_real_install(path):
    # Imported, not looked up: the repository's own launch/ directory is a
    # namespace package named "launch" when the tests run from the root.
    try:
        from launch import LaunchDescription
        from launch_ros.actions import Node
    except ImportError as exc:
        pytest.skip(f"launch/launch_ros are not importable ({exc}; ROS 2 from PyPI wheels "
                    "has no launch packages); the static checks above still ran")

    spec = importlib.util.spec_from_file_location(path.stem.replace(".", "_"), path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    assert isinstance(description, LaunchDescription)
    nodes = [e for e in description.entities if isinstance(e, Node)]
    assert nodes
