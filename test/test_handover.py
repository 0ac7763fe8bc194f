"""The speed one segment hands to the next in a chain (TOAS: the requested one, up to rounding).

:func:`toas_planner.planner.schedule.handover_speed` returns a profile's end
speed, or with ``exact=False`` the requested end speed where the profile
reached it up to :data:`~toas_planner.planner.schedule.HANDOVER_RELATIVE`;
:func:`~toas_planner.planner.schedule.chain_segments` hands it on. Checked
with a planner that ends its profiles a few ulps off the request (as
integrated profiles do): the next request is then the same number whatever
the previous profile's last bits, so a memoising planner is not asked again.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from toas_planner.planner.schedule import HANDOVER_RELATIVE, chain_segments, handover_speed
from toas_planner.planner.toas import ToasPaperScheduler, ToasScheduler
from toas_planner.scurve import plan_symmetric


def _ending_at(v_end):
    return SimpleNamespace(v_end=v_end)


@pytest.mark.parametrize("v_end", [1e-6, 0.3, 2.5])
def test_an_end_speed_off_by_rounding_hands_over_the_request(v_end):
    # (At rest, v_end = 0, the chain's own clamp to the scanned speed takes
    # any rounding above it down to 0.)
    off = np.nextafter(np.nextafter(v_end, 1.0), 1.0)
    assert handover_speed(_ending_at(off), v_end, exact=False) == v_end
    assert handover_speed(_ending_at(off), v_end) == off
    below = v_end * (1.0 - 0.5 * HANDOVER_RELATIVE)
    assert handover_speed(_ending_at(below), v_end, exact=False) == v_end


@pytest.mark.parametrize("factor", [1.0 - 1e-9, 0.9, 1.0 + 1e-9])
def test_an_end_speed_off_by_more_than_rounding_is_handed_over_itself(factor):
    # A relaxed (Type 2.x) segment ends below its request: the next starts there.
    assert handover_speed(_ending_at(0.3 * factor), 0.3, exact=False) == 0.3 * factor


def _planner(ulps, calls):
    """Symmetric S-curves ending ``ulps[i]`` floats above their end speed, each asked once."""
    memo = {}

    def plan_segment(i, length, v_start, v_end, a_acc, a_dec):
        key = (i, length, v_start, v_end, a_acc, a_dec)
        if key not in memo:
            calls.append(key)
            res = plan_symmetric(length, v_start, v_end, 0.6, min(a_acc, a_dec), 2.0)
            profile = res.profile
            end = float(profile.v_end)
            for _ in range(ulps[i]):
                end = float(np.nextafter(end, np.inf))
            memo[key] = SimpleNamespace(ok=res.ok, profile=SimpleNamespace(
                v_end=end, duration=profile.duration), profile_type=res.profile_type,
                message="", status=res.status)
        return memo[key]
    return plan_segment


def test_the_chain_asks_the_next_segment_at_the_requested_speed_whatever_the_last_bits():
    b = np.array([0.0, 0.05, 0.12, 0.2, 0.26])
    request = np.array([0.0, 0.2, 0.25, 0.15, 0.0])
    starts = {}
    for ulps in ([0, 0, 0, 0], [2, 1, 3, 0], [1, 2, 1, 0]):
        calls = []
        sched = chain_segments(b, request, _planner(ulps, calls), 0.5, 0.5, 2.0,
                               exact_handover=False)
        assert sched.ok
        starts[tuple(ulps)] = [seg.v_start for seg in sched.segments]
        # Every interior start is the scanned boundary speed itself.
        assert starts[tuple(ulps)][1:] == [float(v) for v in sched.boundary_v[1:-1]]
    assert len({tuple(s) for s in starts.values()}) == 1
    # With the exact handover, the bits of the profile's end reach the next request.
    calls = []
    sched = chain_segments(b, request, _planner([2, 1, 3, 0], calls), 0.5, 0.5, 2.0)
    assert [seg.v_start for seg in sched.segments][1:] != starts[(0, 0, 0, 0)][1:]


def test_toas_hands_over_the_requested_speed_and_the_paper_variant_the_profiles():
    assert ToasScheduler.exact_handover is False
    assert ToasPaperScheduler.exact_handover is True
