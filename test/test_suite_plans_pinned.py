"""Plans of a rule-chosen subset of the seeded path suite, pinned bit for bit.

test_method_registry pins the default plans of the diamond and the butterfly;
this module pins the TOAS, toas_paper and BLA plans of some of the generated
suite's paths (:func:`toas_planner.path.suite.generate_suite` with its default
seed), so that ``make test`` sees a refactor that moves any of them.

The paths are chosen by a rule (:func:`pinned_paths`), not by their plans:
every :data:`EVERY`-th path of the suite in its order, plus the first path of
each kind that rule misses, so that every kind of
:data:`toas_planner.path.suite.KINDS` (random, circle, arc, helix, line,
polyline, tangent corners, cusps, near cusps, long, tiny, unreachable, the
paper's) is planned. With the default seed that is 18 paths, 54 plans, about
4 s of CPU after the planner's warm-up (long_01 is one of them, about 1 s of
that).

Each plan's digest is :func:`toas_planner.benchmarks.path_suite._trajectory_digest`
(the ``trajectory_sha256`` of ``toas bench``: sha256 of t, s, sd, sdd, q, qd,
qdd and the segment boundaries), first 16 hex digits: the digest of the
"same trajectories" rule, so a table can be checked against the
``trajectory_sha256`` of a ``toas bench`` run (test_method_registry's
``_digest`` also hashes the VLC the plan used). The digests depend on
the machine's numerics (see :mod:`toas_planner.numerics`), so they are kept
per :func:`toas_planner.numerics.numerics_fingerprint`; on a machine with
another fingerprint the bit-for-bit test skips and says why, and the
shape of each plan (:data:`SHAPES`: sample count, segments, violations,
status) is checked everywhere: exactly for toas_paper and BLA; for TOAS, whose
choice among nearly equal schedules other kernels can tip, the status and
violations exactly and the sample count to :data:`TOAS_SAMPLES_REL`.

Re-recording after an intended trajectory change: run this module as a script
from the repository root,

    .venv/bin/python test/test_suite_plans_pinned.py

It plans the same cases and prints, for this machine's fingerprint, the
entries of :data:`DIGESTS_BY_FINGERPRINT` and :data:`SHAPES` to paste over the
old ones. A table of another fingerprint that cannot be re-recorded on its
machine is deleted in the same commit (that machine then checks the shapes
only). The commit says which plans moved and why, as test_method_registry's
comments do; a refactor must leave the tables alone.
"""

import functools

import pytest

from test_method_registry import _numerics_differ
from toas_planner.benchmarks.path_suite import _trajectory_digest
from toas_planner.numerics import numerics_fingerprint
from toas_planner.path.suite import DEFAULT_SEED, KINDS, SuitePath, generate_suite
from toas_planner.planner.api import PlanRequest, PlanResult, plan

#: The methods pinned (the registry's executable ones but ``optimal``, whose
#: plans take minutes per path).
METHODS = ("toas", "toas_paper", "bla")

#: Every EVERY-th path of the suite (by its index in the suite) is pinned.
EVERY = 4


def pinned_paths(suite):
    """Return the pinned paths of ``suite``: every :data:`EVERY`-th, plus one of each missed kind.

    Parameters
    ----------
    suite : sequence of SuitePath
        The generated suite, in its order.

    Returns
    -------
    list of SuitePath
        The paths at indices 0, EVERY, 2 EVERY, ..., then, for each kind of
        :data:`KINDS` none of those has, the suite's first path of that kind.
    """
    chosen = [path for index, path in enumerate(suite) if index % EVERY == 0]
    kinds = {path.kind for path in chosen}
    chosen += [next(path for path in suite if path.kind == kind)
               for kind in KINDS if kind not in kinds and any(p.kind == kind for p in suite)]
    return chosen


def pinned_cases():
    """Return the (path name, method) pairs the rule chooses, in the suite's order."""
    return [(path.name, method) for path in pinned_paths(generate_suite(DEFAULT_SEED))
            for method in METHODS]


@functools.lru_cache(maxsize=1)
def _suite_by_name() -> dict[str, SuitePath]:
    return {path.name: path for path in generate_suite(DEFAULT_SEED)}


@functools.lru_cache(maxsize=None)
def _suite_plan(name: str, method: str) -> PlanResult:
    """Return the plan of suite path ``name`` by ``method`` (once per pytest process)."""
    path = _suite_by_name()[name]
    return plan(PlanRequest(curve=path.curve, method=method, limits=path.limits))


def _shape(result):
    diag = result.diagnostics
    return (result.trajectory.n_samples, diag.segments, diag.violations, result.status.value)


#: Per numerics fingerprint (test_method_registry names the machines): the first
#: 16 hex digits of each pinned plan's trajectory digest: the toas_paper and BLA
#: entries recorded from main 179d6b0 (they equal the trajectory digests of the same
#: plans of main 4937a86, whose plans test_method_registry's table of this
#: fingerprint was recorded from); the TOAS entries again in session 17, when TOAS
#: began to slope its plateaus (scurve.sloped; 12 of the 18 TOAS plans moved, 10 of
#: them by whole samples), and in session 18, when it began to split cruises
#: (planner.cruise_split) and refined the sloping's level grid (13 of 18 moved), and
#: in session 19, when it began to merge neighbouring segments (planner.segment_merge;
#: 12 of 18 moved, each with fewer segments), and in session 21, when a cruise split
#: began to keep the segment's own motion over a part its search misses
#: (cruise_split.cruise_piece; 8 of 18 moved), and in session 22, when a segment
#: whose search finds no profile, or whose profile barely peaks above its higher
#: end, began to get a sloped one-block one (sloped.sloped_one_block; 12 of the 18
#: TOAS plans moved since session 21, toas_paper's and BLA's did not), and in session
#: 23, when TOAS's searches began to hold the joint constraint at the limit
#: (ToasScheduler.constraint_margin 0; 16 of the 18 TOAS plans moved, toas_paper's and
#: BLA's did not), and in session 25, when TOAS's searches began to check their
#: candidates first at TOAS_SAMPLES_PER_PHASE (10 of the 18 TOAS plans moved, random_18
#: by 12 samples and 3 segments; toas_paper's and BLA's did not), and in session 26, when
#: TOAS began to plan the split schedule first and the paper's segment per split stretch
#: only where it beats the split there (3 of the 18 TOAS plans moved: random_14 by 1
#: sample and 2 segments, polyline_04 by 1 segment (the same samples), line_00 in its last
#: bits; toas_paper's and BLA's did not). Re-keyed in session 25, the digests the same,
#: when the fingerprint began to name OpenBLAS's kernels and GLIBC_TUNABLES (this
#: machine's was "2e7dbe2976c7fda4" before: see test_method_registry).
DIGESTS_BY_FINGERPRINT = {
    "8f5d4c75dadfb87f": {
        ("paper_00", "toas"): "718ad019df0d7d2b",
        ("paper_00", "toas_paper"): "eab8947c1ff44168",
        ("paper_00", "bla"): "42a0092166f91183",
        ("random_02", "toas"): "e1e10258b55b5f1c",
        ("random_02", "toas_paper"): "c1a2f54247bd57d2",
        ("random_02", "bla"): "3f64670e21ed422a",
        ("random_06", "toas"): "01a446907f586fa7",
        ("random_06", "toas_paper"): "2e60aecc7605e147",
        ("random_06", "bla"): "3c38959456c3e658",
        ("random_10", "toas"): "c61caaf6035611a1",
        ("random_10", "toas_paper"): "0cc53fd205f18a22",
        ("random_10", "bla"): "a66111ec2217aae5",
        ("random_14", "toas"): "22b3d58e24a02b5d",
        ("random_14", "toas_paper"): "c42af301e780218a",
        ("random_14", "bla"): "b27fc0c2e2e7c837",
        ("random_18", "toas"): "9f44763e57868251",
        ("random_18", "toas_paper"): "cbde16bbcf38cbb2",
        ("random_18", "bla"): "551c10c6e22484bd",
        ("circle_03", "toas"): "d45d2e22f7f3797c",
        ("circle_03", "toas_paper"): "e3a2771b6b1db5f8",
        ("circle_03", "bla"): "c81e5b55ef0c980a",
        ("arc_03", "toas"): "5c155bb9f610e4b5",
        ("arc_03", "toas_paper"): "5aa77f6b8a14e4be",
        ("arc_03", "bla"): "6554bb8e2f5dbe06",
        ("line_00", "toas"): "b7e717fd978e6dba",
        ("line_00", "toas_paper"): "4fb041628032e621",
        ("line_00", "bla"): "3d9904743f2d6799",
        ("polyline_00", "toas"): "e12f60f2ad5102ce",
        ("polyline_00", "toas_paper"): "ac6b3ed21c0da590",
        ("polyline_00", "bla"): "d8bbac3f60959b36",
        ("polyline_04", "toas"): "d5ca0021f2f19300",
        ("polyline_04", "toas_paper"): "75a0b900b4a546b9",
        ("polyline_04", "bla"): "a46c9606e76ec61f",
        ("tangent_corner_01", "toas"): "8a2b151bffe47c9a",
        ("tangent_corner_01", "toas_paper"): "cd4dedbece57e907",
        ("tangent_corner_01", "bla"): "38d5cd19a452283c",
        ("cusp_01", "toas"): "f51118ad79b27009",
        ("cusp_01", "toas_paper"): "d7f2b7aee281848f",
        ("cusp_01", "bla"): "ec799f653560c52f",
        ("near_cusp_01", "toas"): "fce31739dafed13c",
        ("near_cusp_01", "toas_paper"): "3a6ebb4c3e003c03",
        ("near_cusp_01", "bla"): "5bfc2c3e7ab41ab2",
        ("long_01", "toas"): "39d95d35a18ca456",
        ("long_01", "toas_paper"): "c809183953726e8f",
        ("long_01", "bla"): "b135150a2b6980de",
        ("tiny_02", "toas"): "3352219e87db3022",
        ("tiny_02", "toas_paper"): "a60fc01f2fab9261",
        ("tiny_02", "bla"): "a1d9136d323361a7",
        ("helix_00", "toas"): "58364edba530be18",
        ("helix_00", "toas_paper"): "76adfbc8f64e77e4",
        ("helix_00", "bla"): "c4ea455b2fb40c4f",
        ("unreachable_00", "toas"): "e3b0c44298fc1c14",
        ("unreachable_00", "toas_paper"): "e3b0c44298fc1c14",
        ("unreachable_00", "bla"): "e3b0c44298fc1c14",
    },
}

#: (sample count, segments, violations, status) of each pinned plan (violations
#: -1: not verified, the path was not planned), as planned with the numerics of
#: DIGESTS_BY_FINGERPRINT; compared on every machine as
#: test_suite_plans_keep_their_samples_segments_and_status says.
SHAPES = {
    ("paper_00", "toas"): (1188, 16, 0, "success"),
    ("paper_00", "toas_paper"): (1231, 6, 0, "success"),
    ("paper_00", "bla"): (1716, 6, 0, "success"),
    ("random_02", "toas"): (793, 17, 0, "success"),
    ("random_02", "toas_paper"): (846, 4, 0, "success"),
    ("random_02", "bla"): (1060, 4, 0, "success"),
    ("random_06", "toas"): (1325, 18, 0, "success"),
    ("random_06", "toas_paper"): (1367, 10, 0, "success"),
    ("random_06", "bla"): (1810, 10, 0, "success"),
    ("random_10", "toas"): (1305, 27, 0, "success"),
    ("random_10", "toas_paper"): (1988, 11, 0, "success"),
    ("random_10", "bla"): (2502, 11, 0, "success"),
    ("random_14", "toas"): (1536, 35, 0, "success"),
    ("random_14", "toas_paper"): (1787, 15, 0, "success"),
    ("random_14", "bla"): (2201, 15, 0, "success"),
    ("random_18", "toas"): (1122, 29, 0, "success"),
    ("random_18", "toas_paper"): (1333, 10, 0, "success"),
    ("random_18", "bla"): (1788, 10, 0, "success"),
    ("circle_03", "toas"): (4587, 30, 0, "success"),
    ("circle_03", "toas_paper"): (5800, 3, 0, "success"),
    ("circle_03", "bla"): (8959, 3, 0, "success"),
    ("arc_03", "toas"): (2074, 7, 0, "success"),
    ("arc_03", "toas_paper"): (2356, 1, 0, "success"),
    ("arc_03", "bla"): (5685, 1, 0, "success"),
    ("line_00", "toas"): (196, 2, 0, "success"),
    ("line_00", "toas_paper"): (198, 1, 0, "success"),
    ("line_00", "bla"): (456, 1, 0, "success"),
    ("polyline_00", "toas"): (295, 5, 0, "success"),
    ("polyline_00", "toas_paper"): (323, 2, 0, "success"),
    ("polyline_00", "bla"): (1072, 2, 0, "success"),
    ("polyline_04", "toas"): (1677, 23, 0, "success"),
    ("polyline_04", "toas_paper"): (1865, 10, 0, "success"),
    ("polyline_04", "bla"): (4177, 10, 0, "success"),
    ("tangent_corner_01", "toas"): (6029, 24, 0, "success"),
    ("tangent_corner_01", "toas_paper"): (6588, 4, 0, "success"),
    ("tangent_corner_01", "bla"): (9014, 4, 0, "success"),
    ("cusp_01", "toas"): (1286, 7, 0, "success"),
    ("cusp_01", "toas_paper"): (1409, 2, 0, "success"),
    ("cusp_01", "bla"): (1865, 2, 0, "success"),
    ("near_cusp_01", "toas"): (3274, 14, 0, "success"),
    ("near_cusp_01", "toas_paper"): (3690, 4, 0, "success"),
    ("near_cusp_01", "bla"): (5848, 4, 0, "success"),
    ("long_01", "toas"): (49105, 203, 0, "success"),
    ("long_01", "toas_paper"): (54329, 39, 0, "success"),
    ("long_01", "bla"): (81826, 39, 0, "success"),
    ("tiny_02", "toas"): (15, 1, 0, "success"),
    ("tiny_02", "toas_paper"): (15, 1, 0, "success"),
    ("tiny_02", "bla"): (15, 1, 0, "success"),
    ("helix_00", "toas"): (909, 16, 0, "success"),
    ("helix_00", "toas_paper"): (943, 5, 0, "success"),
    ("helix_00", "bla"): (1082, 5, 0, "success"),
    ("unreachable_00", "toas"): (0, 0, -1, "unreachable"),
    ("unreachable_00", "toas_paper"): (0, 0, -1, "unreachable"),
    ("unreachable_00", "bla"): (0, 0, -1, "unreachable"),
}


@pytest.mark.integration
@pytest.mark.parametrize("name,method", list(SHAPES))
def test_suite_plans_are_unchanged_bit_for_bit(name, method):
    reason = _numerics_differ(DIGESTS_BY_FINGERPRINT)
    if reason is not None:
        pytest.skip(reason)
    digest = _trajectory_digest(_suite_plan(name, method))[:16]
    assert digest == DIGESTS_BY_FINGERPRINT[numerics_fingerprint()][(name, method)]


#: Methods whose plans keep their whole shape (samples, segments, violations,
#: status) under other numerics.
EXACT_SHAPE_METHODS = ("toas_paper", "bla")

#: The relative difference of a TOAS plan's sample count from SHAPES allowed
#: under other numerics. TOAS keeps, per stretch, the faster of schedules whose
#: durations can tie to the last bits (the paper's segments, the split ones,
#: their mix, the raise), so other kernels can tip a choice. Seen on this
#: machine with other numerics (OpenBLAS's Sandybridge, Nehalem or Prescott
#: kernels by OPENBLAS_CORETYPE, glibc's non-FMA variants by GLIBC_TUNABLES,
#: numpy's baseline kernels by NPY_DISABLE_CPU_FEATURES, alone and together):
#: the TOAS plans of random_10, random_14, circle_03, long_01 and helix_00 moved
#: by 2 to 9 samples (at most 0.6 %; random_14 by 1 segment, helix_00 by 6), and
#: no toas_paper or BLA shape, status or violation count moved.
TOAS_SAMPLES_REL = 0.01


@pytest.mark.integration
@pytest.mark.parametrize("name,method", list(SHAPES))
def test_suite_plans_keep_their_samples_segments_and_status(name, method):
    shape, recorded = _shape(_suite_plan(name, method)), SHAPES[(name, method)]
    if method in EXACT_SHAPE_METHODS:
        assert shape == recorded
    else:  # TOAS: the same status and violations, nearly the same duration
        assert shape[2:] == recorded[2:]
        assert abs(shape[0] - recorded[0]) <= TOAS_SAMPLES_REL * recorded[0], (shape, recorded)


def test_the_pinned_cases_are_the_rules_and_in_every_table():
    # A change of the suite or of the rule must re-record the tables, not drift from them.
    cases = pinned_cases()
    assert list(SHAPES) == cases
    for fingerprint, digests in DIGESTS_BY_FINGERPRINT.items():
        assert list(digests) == cases, fingerprint
    assert {_suite_by_name()[name].kind for name, _ in cases} == set(KINDS)


def _record():
    """Print this machine's table and the shapes of the pinned plans, as source."""
    digests, shapes = [], []
    for name, method in pinned_cases():
        result = _suite_plan(name, method)
        key = f'("{name}", "{method}")'
        samples, segments, violations, status = _shape(result)
        digests.append(f'        {key}: "{_trajectory_digest(result)[:16]}",')
        shapes.append(f'    {key}: ({samples}, {segments}, {violations}, "{status}"),')
    print("DIGESTS_BY_FINGERPRINT = {")
    print(f'    "{numerics_fingerprint()}": {{')
    print("\n".join(digests))
    print("    },")
    print("}")
    print("SHAPES = {")
    print("\n".join(shapes))
    print("}")


if __name__ == "__main__":
    _record()
