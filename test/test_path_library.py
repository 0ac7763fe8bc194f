"""The built-in paths against the paper's tables, and path-file validation."""

from pathlib import Path

import numpy as np
import pytest

from toas_planner.path.arc_length import ArcLengthPath
from toas_planner.path.library import (BUILTIN_PATHS, builtin_path_file, curve_from_mapping,
                                       load_curve, resolve_path_file)

#: Sanity figures from an independent computation quoted in the issue (m).
EXPECTED_LENGTH_M = {"diamond": 1.3865, "butterfly": 1.5356}


def test_builtin_names():
    assert BUILTIN_PATHS == ("diamond", "butterfly")
    for name in BUILTIN_PATHS:
        assert builtin_path_file(name).is_file()
        assert resolve_path_file(name) == builtin_path_file(name)


@pytest.mark.parametrize("name", BUILTIN_PATHS)
def test_builtin_lengths(name):
    assert abs(ArcLengthPath(load_curve(name)).length - EXPECTED_LENGTH_M[name]) <= 1e-3


def test_diamond_is_table_a1_closed_by_a_ninth_point():
    curve = load_curve("diamond")
    assert curve.degree == 2
    np.testing.assert_array_equal(
        curve.knots, [0, 0, 0, 0.25, 0.25, 0.5, 0.5, 0.75, 0.75, 1, 1, 1])
    np.testing.assert_array_equal(curve.weights, [1, 10, 1, 10, 1, 10, 1, 10, 1])
    table_a1 = [(0.70, -0.15, 1.00), (0.70, 0, 1.10), (0.70, 0.15, 1.00), (0.70, 0.30, 0.90),
                (0.70, 0.15, 0.80), (0.70, 0, 0.70), (0.70, -0.15, 0.80), (0.70, -0.30, 0.90)]
    np.testing.assert_array_equal(curve.control_points[:8], table_a1)
    np.testing.assert_array_equal(curve.control_points[8], [0.70, -0.15, 1.00])
    # Closed and tangent-continuous at the seam: C'(0) and C'(1) are parallel.
    np.testing.assert_array_equal(curve.evaluate(0.0), curve.evaluate(1.0))
    start, end = curve.unit_tangent(0.0), curve.unit_tangent(1.0)
    assert np.dot(start, end) == pytest.approx(1.0, abs=1e-12)


def test_butterfly_is_table_a2_as_a_cubic():
    curve = load_curve("butterfly")
    assert (curve.degree, curve.n_control_points, curve.knots.size) == (3, 51, 55)
    assert curve.weights.size == 51
    np.testing.assert_array_equal(curve.knots[:4], 0.0)
    np.testing.assert_array_equal(curve.knots[-4:], 1.0)
    # A few entries copied from Table A2.
    assert curve.knots[4] == 0.0083 and curve.knots[27] == 0.5 and curve.knots[50] == 0.9917
    np.testing.assert_array_equal(curve.control_points[7], [0.700, 0.206, 1.055])
    np.testing.assert_array_equal(curve.control_points[25], [0.700, 0.0, 0.860])
    assert curve.weights[14] == 5.0 and curve.weights[15] == 3.0
    # The table is mirror-symmetric about the xz-plane (y -> -y, u -> 1 - u);
    # a transcription slip would break this.
    mirrored = curve.control_points[::-1] * [1, -1, 1]
    np.testing.assert_array_equal(curve.control_points, mirrored + 0.0)
    np.testing.assert_array_equal(curve.weights, curve.weights[::-1])
    # The printed knots are symmetric only to 2e-4 (e.g. 0.2273 against
    # 1 - 0.7729 = 0.2271); the file keeps them as printed.
    asymmetry = np.abs(curve.knots - (1.0 - curve.knots[::-1]))
    assert np.max(asymmetry) <= 2e-4 + 1e-12
    np.testing.assert_array_equal(curve.evaluate(0.0), curve.evaluate(1.0))
    assert np.all(curve.control_points[:, 0] == 0.7)


def test_butterfly_read_as_degree_2_is_rejected():
    # Table A2 says degree 2; with its 55 knots and 51 points that is only
    # possible with a fourfold end knot, which the validator rejects.
    curve = load_curve("butterfly")
    with pytest.raises(ValueError, match=r"knots: the last knot 1.0 appears 4 times"):
        curve_from_mapping({"degree": 2, "knots": curve.knots[1:].tolist(),
                            "weights": curve.weights.tolist(),
                            "control_points": curve.control_points.tolist()})


def test_load_curve_accepts_a_file_path(tmp_path):
    source = builtin_path_file("diamond")
    copy = tmp_path / "copy.yaml"
    copy.write_text(source.read_text())
    for argument in (copy, str(copy)):
        curve = load_curve(argument)
        np.testing.assert_array_equal(curve.control_points, load_curve("diamond").control_points)


def test_missing_file_and_unknown_name():
    with pytest.raises(FileNotFoundError, match=r"'no_such_path' is neither a built-in path "
                                                r"\(diamond, butterfly\) nor an existing file"):
        load_curve("no_such_path")
    with pytest.raises(FileNotFoundError, match=r"neither a built-in"):
        load_curve(Path("/nonexistent/dir/path.yaml"))
    with pytest.raises(ValueError, match=r"unknown built-in path 'circle'"):
        builtin_path_file("circle")


# ----------------------------------------------------------------------------
GOOD_YAML = """\
name: triangle
degree: 1
knots: [0, 0, 0.5, 1, 1]
weights: [1, 1, 1]
control_points:
  - [0.7, 0.0, 1.0]
  - [0.7, 0.1, 1.0]
  - [0.7, 0.1, 1.1]
"""


def test_good_yaml(tmp_path):
    file = tmp_path / "good.yaml"
    file.write_text(GOOD_YAML)
    curve = load_curve(file)
    assert curve.degree == 1 and curve.n_control_points == 3
    assert ArcLengthPath(curve).length == pytest.approx(0.2, rel=1e-14)


@pytest.mark.parametrize("old, new, pattern", [
    ("degree: 1", "degree: one", r"degree must be an integer, got 'one'"),
    ("degree: 1", "degree: 1.5", r"degree must be an integer, got 1.5"),
    ("degree: 1", "degree: 0", r"degree must be >= 1, got 0"),
    ("degree: 1\n", "", r"missing field\(s\): degree"),
    ("weights: [1, 1, 1]\n", "", r"missing field\(s\): weights"),
    ("name: triangle", "colour: red", r"unknown field\(s\): colour"),
    ("name: triangle", "name: [1]", r"name must be a string"),
    ("knots: [0, 0, 0.5, 1, 1]", "knots: [0, 0, x, 1, 1]",
     r"knots\[2\] must be a number, got 'x'"),
    ("knots: [0, 0, 0.5, 1, 1]", "knots: 0.5", r"knots must be a list of numbers, got float"),
    ("knots: [0, 0, 0.5, 1, 1]", "knots: [0, 0, .nan, 1, 1]", r"knots\[2\] must be finite"),
    ("knots: [0, 0, 0.5, 1, 1]", "knots: [0, 0.5, 1, 1]", r"knots must have .* got 4"),
    ("knots: [0, 0, 0.5, 1, 1]", "knots: [0, 0, 1.5, 1, 1]", r"knots must be non-decreasing"),
    ("weights: [1, 1, 1]", "weights: [1, -2, 1]", r"weights\[1\] must be > 0, got -2.0"),
    ("weights: [1, 1, 1]", "weights: [1, 1]", r"weights must have one entry per control point"),
    ("weights: [1, 1, 1]", "weights: [1, true, 1]", r"weights\[1\] must be a number, got True"),
    ("  - [0.7, 0.1, 1.0]\n", "  - [0.7, 0.1]\n",
     r"control_points\[1\] must be a list \[x, y, z\], got \[0.7, 0.1\]"),
    ("  - [0.7, 0.1, 1.0]\n", "  - [0.7, zz, 1.0]\n",
     r"control_points\[1\]\[1\] must be a number, got 'zz'"),
    ("control_points:\n", "control_points: 3\nx_unused:\n",
     r"unknown field\(s\): x_unused"),
])
def test_malformed_yaml_names_the_field(tmp_path, old, new, pattern):
    assert old in GOOD_YAML
    file = tmp_path / "bad.yaml"
    file.write_text(GOOD_YAML.replace(old, new, 1))
    with pytest.raises(ValueError, match=pattern) as info:
        load_curve(file)
    assert str(info.value).startswith(f"{file}: ")
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("text, pattern", [
    ("degree: [1\n", r"invalid YAML at line \d+"),
    ("", r"a path file must hold a mapping, got NoneType"),
    ("- 1\n- 2\n", r"a path file must hold a mapping, got list"),
    ("degree: 1\nknots: [0, 0, 1, 1]\nweights: [1, 1]\ncontrol_points: []\n",
     r"control_points must not be empty"),
    ("degree: 1\nknots: [0, 0, 1, 1]\nweights: [1, 1]\ncontrol_points: {a: 1}\n",
     r"control_points must be a list of \[x, y, z\], got dict"),
])
def test_malformed_file_structure(tmp_path, text, pattern):
    file = tmp_path / "bad.yaml"
    file.write_text(text)
    with pytest.raises(ValueError, match=pattern):
        load_curve(file)


def test_curve_from_mapping_validates_through_nurbs_curve():
    data = {"degree": 2, "knots": [0, 0, 0, 1, 1, 1], "weights": [1, 1, 1],
            "control_points": [[0, 0, 0], [0, 0, 0], [0, 0, 0]]}
    with pytest.raises(ValueError, match=r"control_points are all equal"):
        curve_from_mapping(data)
