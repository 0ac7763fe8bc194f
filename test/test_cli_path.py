"""``toas path``: JSON report of the built-in paths and one-line errors."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from toas_planner import cli

REPO_ROOT = Path(__file__).resolve().parent.parent

#: Sanity figures from an independent computation quoted in the issue (m).
EXPECTED = {
    "diamond": {"length_m": 1.3865, "degree": 2, "n_control_points": 9, "n_knots": 12},
    "butterfly": {"length_m": 1.5356, "degree": 3, "n_control_points": 51, "n_knots": 55},
}


def run_toas(*arguments):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(REPO_ROOT)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    return subprocess.run([sys.executable, "-m", "toas_planner.cli", "path", *arguments],
                          cwd=REPO_ROOT, env=env, capture_output=True, text=True, timeout=120)


def check_report(report, name):
    expected = EXPECTED[name]
    assert abs(report["length_m"] - expected["length_m"]) <= 1e-3
    for key in ("degree", "n_control_points", "n_knots"):
        assert report[key] == expected[key], key
    assert Path(report["source"]).name == f"{name}.yaml"


@pytest.mark.system
@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_subprocess_json(name):
    result = run_toas(name, "--json")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) == 1
    check_report(json.loads(lines[0]), name)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_in_process_json(name, capsys):
    assert cli.main(["path", name, "--json"]) == 0
    captured = capsys.readouterr()
    check_report(json.loads(captured.out), name)


def test_in_process_plain_text(capsys):
    assert cli.main(["path", "diamond"]) == 0
    lines = dict(line.split(": ", 1) for line in capsys.readouterr().out.splitlines())
    assert abs(float(lines["length_m"]) - EXPECTED["diamond"]["length_m"]) <= 1e-3
    assert lines["n_knots"] == "12" and lines["degree"] == "2"


def test_file_argument(tmp_path, capsys):
    file = tmp_path / "mine.yaml"
    file.write_text((REPO_ROOT / "config" / "paths" / "diamond.yaml").read_text())
    assert cli.main(["path", str(file), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["source"] == str(file)
    assert abs(report["length_m"] - EXPECTED["diamond"]["length_m"]) <= 1e-3


MALFORMED = "degree: 2\nknots: [0, 0, 0, 1, 1, 1]\nweights: [1, 0, 1]\n" \
            "control_points: [[0, 0, 0], [1, 0, 0], [1, 1, 0]]\n"


def _error_cases(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(MALFORMED)
    broken = tmp_path / "broken.yaml"
    broken.write_text("degree: [2\n")
    return [
        ([str(bad), "--json"], r"weights[1] must be > 0"),
        ([str(broken)], "invalid YAML"),
        ([str(tmp_path / "missing.yaml"), "--json"], "nor an existing file"),
        (["spiral", "--json"], "'spiral' is neither a built-in path"),
    ]


@pytest.mark.system
def test_errors_in_subprocess(tmp_path):
    for arguments, fragment in _error_cases(tmp_path):
        result = run_toas(*arguments)
        assert result.returncode == 2, arguments
        assert result.stdout == ""
        lines = result.stderr.splitlines()
        assert len(lines) == 1, result.stderr
        assert lines[0].startswith("toas path: error: ")
        assert fragment in lines[0]
        assert "Traceback" not in result.stderr


def test_errors_in_process(tmp_path, capsys):
    for arguments, fragment in _error_cases(tmp_path):
        assert cli.main(["path", *arguments]) == 2, arguments
        captured = capsys.readouterr()
        assert captured.out == ""
        lines = captured.err.splitlines()
        assert len(lines) == 1 and fragment in lines[0]
