"""A stand-in for toas.sampled_schedule that fakes a violation (the refinement tests)."""

import dataclasses


def violating(real, where, calls):
    """Return ``sampled_schedule`` that reports a violation wherever ``where`` says.

    ``real`` is the function it stands in for; ``where(schedule)`` returns the
    arc length (m) of a faked analytic acceleration violation of joint1 on
    the sampled ``schedule``, or None for the real report; ``calls`` gets
    each verified schedule's segment count.
    """
    from toas_planner.planner.verify import ANALYTIC, Violation

    def sampled(schedule, *args, **kwargs):
        motion, joints, report = real(schedule, *args, **kwargs)
        calls.append(len(schedule.segments))
        s_m = where(schedule)
        if s_m is not None:
            bad = Violation("acceleration", 0, 0.0, float(s_m), 0, "joint1", 1.0, 0.5, 2.0,
                            ANALYTIC)
            report = dataclasses.replace(report, n_acceleration_violations=1,
                                         first_violation=bad, worst_violation=bad)
        return motion, joints, report
    return sampled
