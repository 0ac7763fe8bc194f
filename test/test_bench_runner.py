"""The benchmark runner's report plumbing (the benchmarks themselves never run here)."""

import subprocess
import sys

import pytest
from toas_planner.benchmarks import BENCHMARKS
from toas_planner.benchmarks.runner import (README_END, README_START, machine_info,
                                            update_readme)
from toas_planner.numerics import numerics_fingerprint


def test_every_registered_benchmark_has_the_documented_interface():
    import importlib

    assert BENCHMARKS, "no benchmark registered"
    for name in BENCHMARKS:
        module = importlib.import_module(f"toas_planner.benchmarks.{name}")
        assert isinstance(module.TITLE, str) and module.TITLE
        assert callable(module.run) and callable(module.markdown)


def test_update_readme_replaces_only_the_generated_section(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"# T\n\nbefore\n{README_START}\nold table\n{README_END}\nafter\n")
    update_readme(readme, "| a | b |\n|---|---|\n| 1 | 2 |\n")
    assert readme.read_text() == (f"# T\n\nbefore\n{README_START}\n| a | b |\n|---|---|\n"
                                  f"| 1 | 2 |\n{README_END}\nafter\n")
    update_readme(readme, "new")
    assert "| a | b |" not in readme.read_text() and "\nnew\n" in readme.read_text()


def test_update_readme_without_markers_is_an_error(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("# no markers\n")
    with pytest.raises(ValueError, match="no '<!-- bench:start"):
        update_readme(readme, "x")


def test_machine_info_states_cores_and_cpu():
    info = machine_info()
    assert info["cores"] >= 1 and info["cpu_model"]
    assert info["numerics"] == numerics_fingerprint()


@pytest.mark.system
def test_unknown_benchmark_is_a_one_line_error(tmp_path):
    result = subprocess.run([sys.executable, "-m", "toas_planner.cli", "bench", "--only",
                             "nosuch", "--out", str(tmp_path)], capture_output=True, text=True)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "nosuch" in result.stderr
