"""The method registry: one place that every list of method names comes from."""

import hashlib
import re
from pathlib import Path

import numpy as np
import pytest

from plan_cache import cached_plan
from toas_planner.numerics import numerics_fingerprint, numerics_platform
from toas_planner.path.library import load_curve
from toas_planner.planner import api
from toas_planner.planner.api import PlanRequest, PlanStatus, plan
from toas_planner.planner.methods import METHODS, executable_method_names, method_names
from toas_planner.planner.sampling import PathMotion
from toas_planner.planner.scheduler import Scheduler, WholePathScheduler

REPO = Path(__file__).resolve().parent.parent


def test_every_registered_method_is_a_named_scheduler():
    assert method_names()[0] == "toas"
    for name, scheduler in METHODS.items():
        assert isinstance(scheduler, Scheduler)
        assert scheduler.name == name and name == name.lower()
        assert scheduler.label and scheduler.description
    assert set(executable_method_names()) == {"toas", "toas_paper", "bla", "optimal"}


def test_srv_comment_points_to_the_node_parameters_that_list_the_methods():
    # The .srv names no method but the default, so a new method needs no edit
    # there; it points to the read-only parameters that list the registry.
    text = (REPO / "toas_planner_interfaces/srv/PlanTrajectory.srv").read_text()
    comment = text[:text.index("string method")]
    block = comment[comment.rindex("# Planning method"):]
    assert re.findall(r'"([a-z_]+)"', block) == ["toas"]  # the default when empty
    assert "`methods`" in block and "`executable_methods`" in block
    assert not set(re.findall(r"[a-z_]+", block.replace("toas plan", ""))) & (
        set(METHODS) - {"toas"})
    from toas_planner.ros.node_config import PARAMETER_DESCRIPTIONS, PlannerNodeConfig

    defaults = PlannerNodeConfig.parameter_defaults()
    assert defaults["methods"] == list(method_names())
    assert defaults["executable_methods"] == list(executable_method_names())
    assert "read-only" in PARAMETER_DESCRIPTIONS["methods"][0]
    with pytest.raises(ValueError, match="methods: is read-only"):
        PlannerNodeConfig.from_parameters({"methods": ["toas"]})


def test_node_and_cli_take_their_method_lists_from_the_registry():
    from toas_planner.cli import build_parser
    from toas_planner.ros.node_config import REQUEST_METHODS

    assert tuple(REQUEST_METHODS) == method_names()
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    plan_method = next(a for a in sub.choices["plan"]._actions if a.dest == "method")
    demo_method = next(a for a in sub.choices["demo"]._actions if a.dest == "method")
    assert tuple(plan_method.choices) == method_names()
    assert tuple(demo_method.choices) == executable_method_names()


def test_unknown_method_is_named_and_a_long_one_is_not_echoed_whole():
    with pytest.raises(ValueError, match=r"method must be one of .*'toas'"):
        PlanRequest(curve=load_curve("diamond"), method="nope")
    with pytest.raises(ValueError) as info:
        PlanRequest(curve=load_curve("diamond"), method="x" * 100_000)
    assert len(str(info.value)) < 400


class _ConstantSpeed(WholePathScheduler):
    """A toy method: creep along the path at a constant, joint-safe speed."""

    name = "creep"
    label = "creep"
    description = "toy"

    def plan_motion(self, problem):
        speed = 0.5 * float(np.min(problem.vlc.v_lim))
        steps = int(np.ceil(problem.path_length / (speed * problem.ts)))
        t = np.arange(steps + 1) * problem.ts
        s = np.minimum(t * speed, problem.path_length)
        sd = np.where(s < problem.path_length, speed, 0.0)
        arrays = [t, s, sd, np.zeros_like(t), np.zeros(t.size, dtype=int),
                  np.array([0.0, steps * problem.ts])]
        for a in arrays:
            a.setflags(write=False)
        return PathMotion(*arrays, problem.ts), ""


def test_a_new_method_is_a_scheduler_plus_one_registry_entry(monkeypatch):
    # plan() dispatches through the registry only: a scheduler it has never
    # seen plans, is sampled through q(s) and is verified like any other.
    registry = dict(METHODS, creep=_ConstantSpeed())
    monkeypatch.setattr(api, "METHODS", registry)
    result = plan(PlanRequest(curve=load_curve("diamond"), method="creep"))
    traj, diag = result.trajectory, result.diagnostics
    assert result.method == "creep" and diag.segments == 1
    assert diag.verification is not None and traj.n_samples > 100
    assert traj.s[-1] == pytest.approx(diag.segment_boundaries_s[-1])
    # The toy steps from rest to its speed in one sample: the verifier sees the joint
    # acceleration of that step, and a method that is not feasible by construction is
    # reported as limits_violated with where, not repaired.
    assert result.status is PlanStatus.LIMITS_VIOLATED
    assert diag.verification.n_violations > 0 and "s = " in result.message


def _digest(result):
    h = hashlib.sha256()
    traj, diag = result.trajectory, result.diagnostics
    for a in (traj.t, traj.s, traj.sd, traj.sdd, traj.q, traj.qd, traj.qdd,
              diag.segment_boundaries_s, diag.vlc_used):
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    return h.hexdigest()[:16]


#: sha256 (first 16 hex digits) of (t, s, sd, sdd, q, qd, qdd, boundaries, vlc_used) of the
#: default plans. A deliberate planning change updates these in the same commit and says so;
#: a refactor must leave them alone. Changed deliberately: TOAS butterfly (61.110 -> 61.120 s)
#: when the segment searches began to check the joint constraint densely in arc length, and
#: again, all four (the last bits of the path, same durations), when NurbsCurve began to
#: scale its weights to a largest weight of 1. TOAS butterfly again (61.120 -> 58.970 s) when
#: TOAS began to also plan on segments split where the limit changes and keep the shorter;
#: toas_paper, the paper's segments only, keeps TOAS's former trajectories bit for bit.
#: TOAS both (diamond 6.150 -> 6.120 s, butterfly 58.970 -> 56.915 s) when its split
#: schedule began to split at narrow dips, to move (or drop) splits where a speed change,
#: not the limit, binds, and TOAS to also plan the mix of the faster schedule per stretch.
#: TOAS diamond (6.120 -> 6.110 s) when TOAS began to raise the boundary speeds a feasible
#: schedule left below their requests (the butterfly is unchanged). TOAS both (diamond
#: 6.110 s, the same duration, other speeds; butterfly 56.915 -> 56.670 s) when TOAS began to
#: ask for 0.98 of the VLC at its boundaries instead of 0.97 (BLA and toas_paper keep 0.97).
#: All six (the same durations; joint paths within 3e-15 rad of the former at the nodes) when
#: the CLIK began to track serial chains in its compiled loop (its own kinematics, not
#: Pinocchio's operations). TOAS both and toas_paper butterfly (the same durations) when the
#: segment search's fitness began to sum each candidate's weighted durations in order (as the
#: compiled WOA does) instead of by a matrix product.
#: TOAS diamond (6.110 -> 6.120 s) when the raise began to skip boundaries already at 0.9 of
#: their top speed (was 0.98) and the split schedule to plan the stretches it leaves whole
#: with the paper's planner (the butterfly is unchanged).
#: TOAS both (the same durations, 6.120 and 56.670 s) when a TOAS segment that reached its
#: requested end speed up to rounding (1e-12 relative) began to hand the requested speed to
#: the next instead of its profile's last bits (schedule.handover_speed).
#: TOAS and toas_paper (diamond TOAS 6.120 -> 6.115 s, butterfly toas_paper 61.120 ->
#: 61.095 s, the others' durations unchanged) when a segment search whose seed grids found a
#: seed stopped running the WOA (config/woa.yaml seeded_iterations 0; the polish starts from
#: the best seed) and the polish took 8 shrink factors instead of 12 (with
#: seeded_iterations 10 and polish_factors 12 the four hashes before are reproduced).
#: toas_paper both (diamond 6.150 s, butterfly 61.095 -> 61.125 s) when the paper variant
#: went back to running the WOA in every search, after a seed too, as Algorithm 1 does
#: (ToasPaperScheduler.woa_after_seeds; its polish keeps the 8 factors).
#: TOAS both (diamond 6.115 -> 6.055 s, butterfly 56.670 -> 56.640 s; toas_paper, BLA and
#: TSS unchanged) when TOAS began to slope its returned schedule's plateaus where the
#: joints allow (scurve.sloped, ToasScheduler.sloped).
#:
#: Per ``toas_planner.numerics.numerics_fingerprint()``: the hashes of the default plans recorded
#: on a machine with those numerics. "8f5d4c75dadfb87f": x86_64 with FMA3/AVX2 (X86_V3) and no
#: AVX-512 (an AMD EPYC here), numpy 2.4.6, the versions of requirements.txt, OpenBLAS on its
#: Haswell kernels (numpy's and scipy's copies) and GLIBC_TUNABLES unset (until session 25 the
#: fingerprint left the last two out, and this machine's was "2e7dbe2976c7fda4": with
#: OPENBLAS_CORETYPE=Prescott the same fingerprint ran other kernels and the pinned TOAS plans'
#: bytes failed here; the hashes are the same ones, re-keyed); the TOAS entries recorded in session
#: 19 (segment merges: diamond 6.010 -> 6.005 s, 14 -> 11 segments; butterfly 56.605 -> 56.370 s,
#: 81 -> 63) and the butterfly's again in session 20 (its searches under the VLC's velocity part,
#: toas.search_speed_limit: the same 56.370 s, 11275 samples and 63 segments) and in session 21 (a
#: cruise split part is the faster of its search's profile and the segment's own motion over it,
#: cruise_split.cruise_piece: 56.370 -> 56.360 s, 63 -> 66 segments), both in session 22 (a segment
#: whose search finds no profile, or whose profile barely peaks above its higher end, gets a sloped
#: one-block one where that passes and is faster, sloped.sloped_one_block: diamond 6.005 -> 5.965
#: s, 11 -> 13 segments; butterfly 56.360 -> 56.345 s, 66 -> 67 segments), and both in session 23
#: (TOAS's searches hold the joint constraint at the limit, ToasScheduler.constraint_margin:
#: diamond 5.965 -> 5.935 s, 13 -> 16 segments; butterfly 56.345 -> 56.155 s, 67 -> 66 segments),
#: both in session 25 (TOAS's searches check their candidates first at TOAS_SAMPLES_PER_PHASE:
#: the same durations, samples and segments, other bytes), the butterfly's TOAS again in
#: session 30 (a repair's speed-term cap takes the largest |q''| within one sample's travel,
#: repair._curvature_spread: the same 56.155 s, 11232 samples and 66 segments, other bytes),
#: the others from main 4937a86, whose every TOAS, toas_paper and BLA plan of the path suite (seeds
#: 20261214 and 7) the later commits of that session reproduce bit for bit. The table of
#: "4c9f88b651cfc083" (x86_64 with AVX-512, an Intel Xeon) was deleted when the TOAS plans changed,
#: since it could not be recorded again on that machine: there the shapes below are checked, not
#: the bytes. Where the numerics differ (another CPU's SIMD kernels, other library versions) the
#: bytes of a plan may differ in their last bits and the hashes cannot be compared; what the plans
#: must still be is checked by test_default_plans_keep_their_samples_and_segments. Seen: with
#: numpy's AVX-512 kernels switched off (NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL AVX512_SPR",
#: an AVX2 machine's choice) all six hashes differ, their sample, segment and violation counts do
#: not.
HASHES_BY_FINGERPRINT = {
    "8f5d4c75dadfb87f": {
        ("diamond", "simulation", "toas"): "b5340910566f988f",
        ("diamond", "simulation", "toas_paper"): "786e047218e0dd67",
        ("diamond", "simulation", "bla"): "4a220ad191829e37",
        ("diamond", "simulation", "tss"): "71f40207c4508d61",
        ("butterfly", "experiment", "toas"): "5c75f1b3648f8561",
        ("butterfly", "experiment", "toas_paper"): "f2ff0db2c4efd745",
    },
}

#: The pinned cases (the same in every fingerprint's table, see
#: test_the_pinned_cases_are_the_same_in_every_table).
TRAJECTORY_HASHES = HASHES_BY_FINGERPRINT["8f5d4c75dadfb87f"]

#: (sample count, segments, violations) of the same plans: the same on every machine.
#: (diamond TOAS 1225 -> 1224 and butterfly toas_paper 12225 -> 12220 samples with the
#: budget of seeded_iterations 0 / polish_factors 8, toas_paper 12220 -> 12226 when it ran
#: the WOA after a seed again, see HASHES_BY_FINGERPRINT.)
TRAJECTORY_SHAPES = {
    ("diamond", "simulation", "toas"): (1188, 16, 0),
    ("diamond", "simulation", "toas_paper"): (1231, 6, 0),
    ("diamond", "simulation", "bla"): (1716, 6, 0),
    ("diamond", "simulation", "tss"): (1478, 6, 329),
    ("butterfly", "experiment", "toas"): (11232, 66, 0),
    ("butterfly", "experiment", "toas_paper"): (12226, 17, 0),
}


def _numerics_differ(tables=HASHES_BY_FINGERPRINT):
    """Why the pinned bytes of ``tables`` (keyed by fingerprint) cannot be compared here, or None.

    test_suite_plans_pinned passes its own table.
    """
    here = numerics_fingerprint()
    if here in tables:
        return None
    info = numerics_platform()
    recorded = ", ".join(sorted(tables))
    return (f"trajectory hashes were recorded on numerics fingerprints {recorded}; "
            f"this machine is {here} ({info['machine']}, numpy {info['versions']['numpy']}, "
            f"SIMD {' '.join(info['cpu_features']) or 'baseline'}): its kernels may differ in "
            f"the last bits; samples and segments are checked instead")


@pytest.mark.integration
@pytest.mark.parametrize("path,limits,method", sorted(TRAJECTORY_HASHES))
def test_default_plans_are_unchanged_bit_for_bit(path, limits, method):
    reason = _numerics_differ()
    if reason is not None:
        pytest.skip(reason)
    result = cached_plan(path, method, limits)  # the default request, as plan() returns it
    assert _digest(result) == HASHES_BY_FINGERPRINT[numerics_fingerprint()][(path, limits, method)]


@pytest.mark.integration
@pytest.mark.parametrize("path,limits,method", sorted(TRAJECTORY_SHAPES))
def test_default_plans_keep_their_samples_and_segments(path, limits, method):
    result = cached_plan(path, method, limits)
    diag = result.diagnostics
    shape = (result.trajectory.n_samples, diag.segments, diag.violations)
    assert shape == TRAJECTORY_SHAPES[(path, limits, method)]


def test_the_pinned_cases_are_the_same_in_every_table():
    for fingerprint, hashes in HASHES_BY_FINGERPRINT.items():
        assert set(hashes) == set(TRAJECTORY_SHAPES), fingerprint
