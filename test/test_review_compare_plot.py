"""The Figure 7 overlay from small synthetic PlanResults, and ``toas compare --plot``."""

import json

import numpy as np
import pytest
from PIL import Image

from toas_planner.cli import compare_cmd, main
from toas_planner.planner.api import PlanResult, PlanStatus, plan_result
from toas_planner.planner.methods import METHODS
from toas_planner.review.compare_plot import duration_rows, plot_comparison

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
LENGTH_M = 0.5


def _result(method, duration, status=PlanStatus.SUCCESS):
    """A rest-to-rest cosine speed profile over LENGTH_M in ``duration`` seconds."""
    if duration is None:
        return PlanResult(status=status, method=method, message="no trajectory")
    t = np.arange(0.0, duration + 1e-12, 0.005)
    phase = np.pi * t / duration
    s = LENGTH_M * (1.0 - np.cos(phase)) / 2.0
    sd = LENGTH_M * np.pi / (2.0 * duration) * np.sin(phase)
    sdd = LENGTH_M * np.pi ** 2 / (2.0 * duration ** 2) * np.cos(phase)
    vlc_s = np.linspace(0.0, LENGTH_M, 51)
    return plan_result(status=status, method=method, t=t, s=s, sd=sd, sdd=sdd,
                       duration=float(t[-1]), segments=2,
                       segment_boundaries_s=np.array([0.0, 0.2, LENGTH_M]),
                       vlc_s=vlc_s, vlc_v=0.4 + 0.2 * np.cos(8 * vlc_s))


@pytest.fixture
def results():
    return {"tmp": _result("tmp", 2.1, PlanStatus.LIMITS_VIOLATED), "toas": _result("toas", 2.0),
            "bla": _result("bla", 2.5), "tss": _result("tss", 2.4, PlanStatus.LIMITS_VIOLATED),
            "toppra": _result("toppra", None, PlanStatus.INFEASIBLE)}


def test_plot_comparison_writes_a_png(tmp_path, results):
    out = plot_comparison(results, tmp_path / "sub" / "compare.png")
    assert out.read_bytes()[:8] == PNG_SIGNATURE
    with Image.open(out) as image:
        width, height = image.size
        colours = image.convert("RGB").getcolors(maxcolors=1 << 20)
    assert 800 <= width <= 4000 and 300 <= height <= 4000
    assert colours is None or len(colours) > 50
    assert out.stat().st_size > 10_000


def test_duration_table_rows(results):
    rows = duration_rows(results)
    # TOAS first, then the paper's order; failed methods listed without a duration.
    assert [r[0] for r in rows] == ["TOAS", "BLA", "TSS", "TMP", "TOPP-RA"]
    by_name = {r[0]: r for r in rows}
    assert by_name["TOAS"][1:] == ["2.000", "", "success"]
    assert by_name["BLA"][1:] == ["2.500", "+25.0%", "success"]
    assert by_name["TSS"][3] == "limits_violated"
    assert by_name["TOPP-RA"][1:] == ["-", "", "infeasible"]


def test_plot_comparison_rejects_bad_input(tmp_path, results):
    with pytest.raises(ValueError, match="at least one"):
        plot_comparison({}, tmp_path / "x.png")
    with pytest.raises(ValueError, match=r"results\['bla'\] must be a PlanResult"):
        plot_comparison({"toas": results["toas"], "bla": 2.5}, tmp_path / "x.png")


def test_compare_plot_option_draws_the_planned_results(tmp_path, monkeypatch, capsys):
    durations = {"toas": 2.0, "toas_paper": 2.05, "bla": 2.5, "tss": 2.4, "tmp": 2.1,
                 "optimal": 1.95, "toppra": 1.9}
    planned = []

    def fake_plan(request):
        # A method added to the registry later plans (slower than TOAS) too.
        planned.append(request.method)
        return _result(request.method, durations.get(request.method, 3.0))

    monkeypatch.setattr(compare_cmd, "plan", fake_plan)
    out = tmp_path / "fig7.png"
    code = main(["compare", "diamond", "--plot", str(out), "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    report = json.loads(captured.out)
    assert report["plot"] == str(out)
    assert planned == list(METHODS)  # every registered method, in registry order
    assert set(durations) <= set(METHODS)
    assert out.read_bytes()[:8] == PNG_SIGNATURE
    assert report["toas_vs_bla_saving"] == pytest.approx(0.2)
    assert report["toas_over_optimal"] == pytest.approx(2.0 / 1.95)
    # Every registered method against the optimum, new ones included.
    assert set(report["over_optimal"]) == set(METHODS)
    for method, ratio in report["over_optimal"].items():
        assert ratio == pytest.approx(durations.get(method, 3.0) / 1.95), method


def test_compare_plot_must_be_a_png(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(compare_cmd, "plan", lambda request: pytest.fail("planned anyway"))
    code = main(["compare", "diamond", "--plot", str(tmp_path / "fig.jpg")])
    captured = capsys.readouterr()
    assert code == 2
    assert captured.err.strip().count("\n") == 0 and ".png" in captured.err
