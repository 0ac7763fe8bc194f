# Planner defaults (toas_planner.planner.planner_config).
#
# End-effector limits per joint-limit set. The paper gives none for its
# Section 4 simulation; they are chosen so that the trial motion profile
# (TMP, one symmetric S-curve over the whole path) of the diamond
# (1.3865 m) takes about the paper's 7.030 s:
#   T = L / v + v / a + a / j = 6.7238 + 0.2062 + 0.1 = 7.030 s
# with v_max = 0.2062 m/s, a_max = 1.0 m/s^2, j_max = 10 m/s^3
# (sampled at 5 ms: 7.035 s). The experiment (Section 5, butterfly) specifies
# a tangential speed of 15 mm/s; a_max and j_max there are our choice
# (ramps of 2 sqrt(v / j) = 0.77 s at each end).
end_effector:
  simulation:
    v_max: 0.2062   # m/s
    a_max: 1.0      # m/s^2
    j_max: 10.0     # m/s^3
  experiment:
    v_max: 0.015    # m/s, paper Section 5
    a_max: 0.05     # m/s^2
    j_max: 0.1      # m/s^3

# Output sampling period (s): the 200 Hz servo rate of Section 5.
ts: 0.005

# Default velocity-limit curve: "trial" (paper Eq. 34-38, from the TMP's
# joint samples) or "geometric" (from q'(s), q''(s)). See README.
vlc: geometric

# Bound on the feasibility repair loop (reschedules after the first).
max_repair_iterations: 40

# Null-space gain k of the planner's one CLIK pass (toas_planner.kinematics.clik,
# ClikOptions.null_space_gain; its own default is 100), per joint-limit set.
# k trades joint-limit avoidance against a smoother q(s): a smaller k gives
# smaller |q'(s)|, |q''(s)| and so a higher VLC. Measured with this planner
# (seed 0): diamond, simulation limits -- k = 100: TOAS 8.225 s, TOPP-RA
# 7.26 s, max |q - mid| / half range 0.823; k = 20: TOAS 6.16 s, TOPP-RA
# 5.57 s, position ratio 0.925. Butterfly, experiment limits -- k = 100:
# TOAS 61.11 s; k = 20: TOAS 67.6 s. So each set keeps the better one.
clik_null_space_gain:
  simulation: 20.0
  experiment: 100.0
