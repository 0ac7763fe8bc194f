"""docs/interfaces.md lists every declared ROS name with its type."""

from pathlib import Path

import pytest

from toas_planner import interface_names as ifn

DOC = (Path(__file__).resolve().parent.parent / "docs" / "interfaces.md").read_text()
DECLARED = [*ifn.TOPICS.values(), *ifn.SERVICES.values(), *ifn.ACTIONS.values()]


@pytest.mark.parametrize("declared", DECLARED, ids=lambda d: d.name)
def test_every_declared_name_is_documented_with_its_type(declared):
    rows = [line for line in DOC.splitlines() if line.startswith(f"| `{declared.name}` |")]
    assert rows, f"{declared.name} is not in docs/interfaces.md"
    assert f"`{declared.type_name}`" in rows[0]
    if hasattr(declared, "qos"):
        durability = "transient_local" if declared.qos.transient_local else "volatile"
        assert durability in rows[0] and f"depth {declared.qos.depth}" in rows[0]
