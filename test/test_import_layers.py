"""Layering runs one way: no module of toas_planner imports a layer above its own.

    cli -> ros | review | benchmarks -> planner -> kinematics | servo -> path | scurve | bags
        -> runtime -> the shared top-level modules (resources, tolerances, interface_names, arrays)

Imports inside functions count too (a lazy import is still a dependency). ``ros``,
``review`` and ``benchmarks`` share a rank and must not import each other; a package
may always import its own modules. The core (everything but ``ros``) never imports
rclpy.
"""

import ast
from pathlib import Path

import pytest

PACKAGE_DIR = Path(__file__).resolve().parent.parent / "toas_planner"

#: Rank of each sub-package; top-level modules are shared foundations (rank 0).
RANKS = {
    "resources": 0, "tolerances": 0, "interface_names": 0, "arrays": 0, "numerics": 0,
    "runtime": 1,
    "path": 2, "scurve": 2, "bags": 2,
    "kinematics": 3, "servo": 3,
    "planner": 4,
    "ros": 5, "review": 5, "benchmarks": 5,
    "cli": 6,
}


def _unit(module_path):
    """Return the package (or top-level module) a file of toas_planner belongs to."""
    parts = module_path.relative_to(PACKAGE_DIR).with_suffix("").parts
    return parts[0] if parts[0] != "__init__" else "__init__"


def _imports(source_path):
    tree = ast.parse(source_path.read_text(), filename=str(source_path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "toas_planner":
                for alias in node.names:
                    yield node.lineno, f"toas_planner.{alias.name}"
            else:
                yield node.lineno, node.module


SOURCES = sorted(p for p in PACKAGE_DIR.rglob("*.py") if p.name != "__init__.py"
                 or p.parent != PACKAGE_DIR)


def test_every_unit_has_a_rank():
    units = {_unit(p) for p in SOURCES} - {"__init__"}
    assert units <= set(RANKS), f"give these a rank: {sorted(units - set(RANKS))}"


@pytest.mark.parametrize("source", SOURCES, ids=lambda p: str(p.relative_to(PACKAGE_DIR)))
def test_no_module_imports_upward_or_sideways(source):
    own = _unit(source)
    bad = []
    for line, name in _imports(source):
        if name.split(".")[0] == "rclpy" and own not in ("ros",):
            bad.append(f"line {line}: {name} (the core never imports rclpy)")
            continue
        if not name.startswith("toas_planner."):
            continue
        target = name.split(".")[1]
        if target == own or target not in RANKS:
            continue
        if RANKS[target] >= RANKS[own]:
            bad.append(f"line {line}: {name} ({target}, rank {RANKS[target]}) from "
                       f"{own} (rank {RANKS[own]})")
    assert not bad, "\n".join(bad)
