"""TOAS: WOA-based asymmetric S-curves per segment under the VLC (Algorithm 2).

Per segment the WOA scheduler (:func:`toas_planner.scurve.plan_asymmetric`)
gets the segment length, the chained start speed, the scanned end speed,
the end-effector acceleration/jerk limits (lowered per segment by the repair
loop where the joints need it) and the VLC as its in-segment speed limit
``v_lim(x)``. The segment's own speed cap is the largest VLC value in it, so
TOAS may exceed the end-effector ``v_max`` wherever the joints allow --
unless the request keeps ``v_max`` as a hard cap, in which case the VLC has
already been capped by the caller.
"""

import numpy as np

from toas_planner.scurve import SegmentLimits, plan_asymmetric


def woa_segment_planner(boundaries_s, j_max, options=None, seed=0):
    """Return the ``plan_factory`` of TOAS for :func:`schedule_and_repair`.

    Parameters
    ----------
    boundaries_s : numpy.ndarray
        (M+1,) segment boundaries (m).
    j_max : float
        Path jerk limit (m/s^3).
    options : AsymmetricOptions, optional
        WOA parameters; default ``config/woa.yaml``.
    seed : int, optional
        Segment ``i`` uses ``numpy.random.default_rng([seed, i])``, so a plan
        is reproducible and a segment's search does not depend on how many
        repairs came before.

    Returns
    -------
    callable
        ``factory(v_lim_fn) -> plan_segment(i, L, v_start, v_end, a_acc, a_dec)``.
    """
    boundaries_s = np.asarray(boundaries_s, dtype=float)

    def factory(v_lim_fn):
        def plan_segment(i, length, v_start, v_end, a_acc, a_dec):
            s0 = boundaries_s[i]
            x = np.linspace(0.0, length, 257)
            v_cap = max(float(np.max(v_lim_fn(s0 + x))), v_start, v_end)

            def v_lim(dist):
                return v_lim_fn(s0 + np.asarray(dist, dtype=float))

            limits = SegmentLimits(v_cap, a_acc, a_dec, j_max, v_lim)
            return plan_asymmetric(length, v_start, v_end, limits, options,
                                   np.random.default_rng([int(seed), int(i)]))
        return plan_segment
    return factory
