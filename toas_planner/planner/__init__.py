"""Time-optimal path-following planner (paper Sections 3.2-4, Algorithm 2).

Modules, one concept each:

``velocity_limit``
    Velocity-limit curves (VLC): the paper's Eq. (34)-(38) from trial joint
    samples, and a geometric VLC from q'(s), q''(s).
``segmentation``
    Critical points at ripple-robust local minima of a VLC.
``sampling``
    Concatenation of per-segment S-curves into s(t), sd(t), sdd(t) at Ts.
``verify``
    The 5 ms joint-limit verifier (paper finite differences, Eq. 34-35).
``bla``
    Boundary-velocity look-ahead scans and the BLA baseline.
``trial_profile``
    The trial motion profile (TMP) and its Eq. (28) drift.
``toas``
    Multi-segment TOAS scheduling with the feasibility repair loop.
``tss``
    The symmetric S-curve (TSS) baseline.
``toppra_baseline``
    TOPP-RA on the same joint path (comparison only).
``scheduler``
    The ``Scheduler`` interface every method implements, and its input
    ``SchedulingProblem`` and output ``MethodOutcome``.
``methods``
    ``METHODS``: the registry of methods, one line each.
``tmp``
    The TMP baseline (the trial profile as a method).
``api``
    ``plan(PlanRequest) -> PlanResult`` (a ``Trajectory`` and its
    ``PlanDiagnostics``), the one entry point.
"""
