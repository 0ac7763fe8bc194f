# Defaults of the WOA-based asymmetric S-curve scheduler
# (toas_planner.scurve.plan_asymmetric; paper Section 2.3-2.4, Algorithm 1).
# Loaded by toas_planner.scurve.options.load_options(); every key is optional
# and falls back to the AsymmetricOptions default of the same value.

# Swarm size N_s (>= 2) and iteration count N_iter (>= 0) of Algorithm 1.
# The seeds (bisected fastest-block family) and the polish do most of the
# work: measured on the planner (toas compare, seed 0), N_s = 20 / N_iter = 40
# gave diamond 8.640 s / butterfly 62.700 s, N_s = 12 / N_iter = 10 gave
# 8.720 s / 62.935 s (+0.9 % / +0.4 %) in about half the WOA time.
# N_iter applies to a search whose seed grids found no feasible seed: there
# the swarm's own population is the only way to a profile
# (test_seed_plannable has such a segment).
population_size: 12
iterations: 10
# WOA iterations of a search whose seed grids did find a seed; 0: no WOA
# there, the polish starts from the best seed (toas_paper sets it to N_iter,
# as Algorithm 1 runs the WOA in every search:
# ToasPaperScheduler.woa_after_seeds). Measured on the path suite
# (62 plannable paths, seed 20261214; every segment search of the TOAS plans
# also run with the other options, same inputs): with 10 iterations the WOA's
# best beat the best seed in 110 of 2750 successful searches (mean 0.085 %),
# and its polished result was better than the polished best seed in 16 of
# the 3153 searches by > 0.1 %, worse in 57; the durations summed over all
# searches 0.66 s shorter without it, the searches' CPU 15 % lower; per path
# 4 of the 62 trajectories shorter by > 0.2 %, none longer by as much.
seeded_iterations: 0

# Logarithmic-spiral shape constant b of Eq. 21, and the range of the
# spiral parameter l (the paper states l in [0, 1]; Mirjalili's original
# WOA uses [-1, 1]).
spiral_b: 1.0
spiral_l_range: [0.0, 1.0]

# Weight factors theta_j of the fitness 1 / sum(theta_j T_j), Eq. 25 (> 0).
weights: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]

# Box bounds of every free duration: [0, bound_factor * sum(theta T_seed) / theta_j]
# where T_seed is the best feasible seed. With bound_factor = 1 no better
# solution is cut off (any improvement has sum(theta T) below the seed's).
bound_factor: 1.0

# Fraction of the initial population drawn as multiplicative perturbations
# (log-uniform within +-perturbation) of the seeds; the rest is uniform in
# the box, as in Algorithm 1.
perturbed_fraction: 0.5
perturbation: 0.25

# Points per phase (T1..T7, uniform within the phase, plus the end point) at
# which v(t) <= v_lim(x(t)) is checked during the search; per phase so that
# short jerk phases are never skipped. The returned profile is re-checked
# every verify_dt seconds plus verify_per_phase points in every phase, and
# the next-best candidate is tried if that fails. A candidate that passed the
# coarse check but fails the dense one adds its violating phase positions to
# the coarse plan and the search is repeated, at most `refinements` times.
# TOAS's searches start from a sparser plan of their own
# (toas.TOAS_SAMPLES_PER_PHASE, (6, 3, 6, 12, 6, 3, 6): measured on the path
# suite, planning CPU a median 0.954 per path, durations within 1.1 %);
# toas_paper, and plan_asymmetric called with these options, keep this one.
samples_per_phase: [16, 8, 16, 32, 16, 8, 16]
# During the search candidates must stay below v_lim - v_lim_margin * d(v),
# d(v) = distance of v to the nearer boundary speed (which may sit on v_lim
# at the segment ends), so that v - v_lim varying between samples does not
# hide a violation; the final check uses the plain limit.
v_lim_margin: 0.003
# With a path constraint (the planner's joint limits, ratio(x, v, a) <= 1)
# candidates must stay below 1 - constraint_margin at the search samples;
# the final dense check uses 1. TOAS searches with 0 in its place (its
# scheduler's constraint_margin; measured faster on the path suite, and its
# trajectories are verified at every 5 ms sample as before); toas_paper, and
# plan_asymmetric called with these options, keep this value.
constraint_margin: 0.01
verify_dt: 0.001
# ... and at most verify_dx (m) apart along the path: the planner's joint
# constraint is tabulated every 25 um, linear between its nodes, and has peaks
# one cell wide; one sample per cell finds them (10 um cost 1.8x the dense
# checking for the same durations on the path suite but one).
verify_dx: 2.5e-5
verify_per_phase: 64
refinements: 3

# Seeds for a varying v_lim: for each pair of scales (acceleration block,
# deceleration block) from seed_jerk_scales, applied to the block's jerk AND
# acceleration limit, the largest feasible peak speed
# of the time-optimal shape is found by a vectorised grid bisection with
# seed_grid points per round and seed_rounds rounds.
seed_jerk_scales: [1.0, 0.25, 0.06, 0.015]
# Only when no pair of the coarse scales yields a feasible seed, all pairs of
# this finer grid are tried (a falling v_lim near a stop can admit only a
# narrow band of block accelerations, e.g. 0.06..0.1 m/s^2, between two
# coarse scales).
seed_jerk_scales_fine: [1.0, 0.7, 0.5, 0.35, 0.25, 0.18, 0.125, 0.09, 0.06, 0.045, 0.03,
                        0.015, 0.0075, 0.003]
# Only when neither grid yields a feasible seed, skewed blocks are tried for
# all pairs (J1 scale, J7 scale) of this list (geometric, 1 .. 0.003): the
# jerk next to the boundary speed (J1 of the acceleration block, J7 of the
# deceleration block) is scaled alone, J3, J5 and the acceleration limits
# stay at their maxima. Starting from (or stopping at) a near-stop under a
# v_lim that rises with the distance from it, the acceleration may only grow
# as slowly as v does, and the block must then end hard; e.g. L = 0.5 m,
# 0 -> 0.375 m/s under min(0.05 + x, 0.875 - x) is feasible only for
# J1 / J_max in about [0.009, 0.0135] (neighbouring scales differ by 1.22x).
seed_skewed_scales: [1.0, 0.8185, 0.6699, 0.5483, 0.4488, 0.3673, 0.3006, 0.2461, 0.2014,
                     0.1648, 0.1349, 0.1104, 0.09038, 0.07397, 0.06054, 0.04955, 0.04056,
                     0.03319, 0.02717, 0.02224, 0.0182, 0.0149, 0.01219, 0.009979, 0.008168,
                     0.006685, 0.005472, 0.004478, 0.003665, 0.003]
seed_grid: 10
# Then the best (acc, dec) scale pair is refined seed_refine_rounds times:
# each block's scale alone is multiplied by step^(k/4), k = -3..3, where step
# is the ratio between neighbouring grid scales (shrinking fourfold per
# round). Under the joint constraint the fastest block acceleration usually
# lies between two grid values: diamond TOAS 8.72 s -> 8.23 s (k = 100 CLIK).
# On the path suite (as above) the rounds changed the best seed in 1540 of
# 2750 successful searches (round 1 by 1.26 % on average, round 2 by 0.42 %);
# 1 round instead of 2: 26 of 62 paths longer by > 0.2 % (cusp_00 +7.8 %);
# 3 rounds: 19 paths shorter by > 0.2 %, none longer, for ~10 % more search
# CPU (not taken: this budget round traded for CPU). seed_rounds 2 instead of
# 3, seed_grid 6 or 8 instead of 10: 2-5 % less search CPU, 37-97 searches
# worse by > 0.1 % (seed_rounds 2 and seed_grid 6: 3 and 4 paths longer by
# > 0.2 %).
seed_refine_rounds: 2
seed_rounds: 3

# Deterministic polish after the WOA (or of the best seed): polish_sweeps
# sweeps, each trying polish_factors shrink factors 0.5^1 .. 0.5^n on every
# free duration at once. Measured as above (no WOA with a seed): 8 factors
# instead of 12 changed the searches' summed durations by +0.03 s of ~3000 s
# (17 instead of 16 searches worse by > 0.1 %) for 4 % less search CPU.
# With the WOA after every seed (before): 1 sweep instead of 3 made 18
# searches worse, 6 better; no polish made 4 paths longer by > 0.2 %.
polish_sweeps: 3
polish_factors: 8

# Type rule for classify(): "reachable" (exact end speed whenever an
# accelerate-brake profile can meet it; never slower) or "paper"
# (Section 2.2 literally: Type 2.x on every L < L_ref).
type_rule: reachable

# Seed of the numpy Generator used when plan_asymmetric gets rng=None.
seed: 0

# Also check the best seed densely to report SCurveResult.seed_duration (the
# optimiser's gain); the planner turns it off (it never reads it and the
# check was half of its dense checks).
report_seed_duration: true
