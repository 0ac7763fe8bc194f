"""flake8, pydocstyle (numpy convention) and mypy over all Python code."""

import subprocess
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
SOURCES = ["toas_planner", "test", "tools", "setup.py"]
#: Magic methods (``__post_init__`` validation) and ``__init__`` (documented in the class).
LIBRARY_IGNORES = "D105,D107"
#: Tests need no docstrings on modules, classes, functions and fixtures.
TEST_DOCSTRING_IGNORES = "D100,D101,D102,D103,D104,D105,D107"

#: Whole-code checks (a cold mypy alone is ~25 s): `make lint` and `make test` run them.
pytestmark = pytest.mark.lint


def _run(*argv):
    result = subprocess.run([sys.executable, "-m", *argv], cwd=REPO_ROOT,
                            capture_output=True, text=True)
    return result.returncode, result.stdout + result.stderr


def test_flake8():
    code, output = _run("flake8", "--max-line-length", "99", *SOURCES)
    assert code == 0, output


def test_pydocstyle_library():
    code, output = _run("pydocstyle", "--convention=numpy", f"--add-ignore={LIBRARY_IGNORES}",
                        "toas_planner", "setup.py")
    assert code == 0, output


def test_pydocstyle_tests():
    code, output = _run("pydocstyle", "--convention=numpy",
                        f"--add-ignore={TEST_DOCSTRING_IGNORES}", "test")
    assert code == 0, output


#: mypy's incremental cache, kept between runs (ignored by git): a cold run
#: re-analyses numpy and the other typed wheels, ~20 s of test-fast; mypy
#: re-checks every module whose source (or a dependency) changed.
MYPY_CACHE = REPO_ROOT / ".mypy_cache"


def test_mypy_library():
    # setup.cfg's [mypy] section: every function of the library is annotated.
    # Annotated code is checked; rclpy and other untyped wheels are Any.
    code, output = _run("mypy", "--config-file", "setup.cfg", "--ignore-missing-imports",
                        "--no-error-summary",
                        "--cache-dir", str(MYPY_CACHE), "toas_planner")
    assert code == 0, output
