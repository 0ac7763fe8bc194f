"""The planner's CLIK null-space gain: request field, config parsing, and its measured effect."""

import pytest

from toas_planner.kinematics.clik import ClikOptions
from toas_planner.path.library import load_curve
from toas_planner.planner.api import PlanRequest, plan
from toas_planner.planner.planner_config import load_planner_defaults


def test_clik_options_must_be_clik_options():
    with pytest.raises(ValueError, match="clik_options"):
        PlanRequest(curve=load_curve("diamond"), clik_options={"null_space_gain": 20})


@pytest.mark.parametrize("value", [-1.0, "fast", float("inf")])
def test_bad_gain_in_config_names_the_field(tmp_path, value):
    text = (tmp_path / "p.yaml")
    text.write_text("end_effector:\n  simulation: {v_max: 0.2, a_max: 1.0, j_max: 10.0}\n"
                    f"clik_null_space_gain:\n  simulation: {value!r}\n")
    with pytest.raises(ValueError, match="clik_null_space_gain.simulation"):
        load_planner_defaults(text)


@pytest.mark.integration
def test_configured_gain_is_used_and_beats_the_clik_default_on_the_diamond():
    curve = load_curve("diamond")
    configured = plan(PlanRequest(curve=curve, method="toas"))
    default_k = plan(PlanRequest(curve=curve, method="toas",
                                 clik_options=ClikOptions(null_space_gain=100.0)))
    assert load_planner_defaults().null_space_gain["simulation"] != 100.0
    assert configured.ok and default_k.ok
    # Lower |q'| -> higher VLC -> shorter trajectory, with the joints still
    # strictly inside their position limits.
    assert configured.trajectory.duration < default_k.trajectory.duration
    assert configured.diagnostics.verification.max_position_ratio < 1.0
    assert configured.diagnostics.verification.n_violations == 0
