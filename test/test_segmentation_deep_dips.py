"""Segmentation keeps a VLC dip narrower than its resampling grid as a boundary."""

import numpy as np

from toas_planner.planner.segmentation import DEEP_DIP_RATIO, critical_points, segment


def _vlc_with_narrow_dip(depth):
    # A smooth VLC on 0.2 m with one dip 0.1 mm wide at s = 0.1234 m.
    s = np.union1d(np.linspace(0.0, 0.2, 401), 0.1234 + np.linspace(-5e-5, 5e-5, 11))
    v = 0.02 + 0.005 * np.sin(2 * np.pi * s / 0.2)
    dip = np.abs(s - 0.1234) < 5e-5
    v[dip] = depth
    return s, v


def test_a_narrow_deep_dip_becomes_a_boundary():
    s, v = _vlc_with_narrow_dip(4e-4)
    # The smoothed, resampled search alone misses it ...
    s_crit, _ = critical_points(s, v)
    assert not np.any(np.abs(s_crit - 0.1234) < 1e-4)
    # ... the segmentation does not.
    seg = segment(s, v)
    interior = seg.boundaries_s[1:-1]
    assert np.any(np.abs(interior - 0.1234) <= 5e-5)
    assert seg.critical_v.min() == 4e-4


def test_a_shallow_dip_is_left_inside_its_segment():
    # Above DEEP_DIP_RATIO of the boundary limits: not split.
    s, v = _vlc_with_narrow_dip(0.02 * (DEEP_DIP_RATIO + 0.2))
    seg = segment(s, v)
    assert not np.any(np.abs(seg.boundaries_s - 0.1234) < 1e-4)
