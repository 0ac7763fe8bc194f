# Butterfly-shaped NURBS path of the paper's Figure 10 (Table A2, Appendix B
# of "Time-Optimal Asymmetric S-Curve Trajectory Planning of Redundant
# Manipulators under Kinematic Constraints", Sensors 2023).
# Units: metres, robot base frame; parameter u in [0, 1].
#
# Discrepancies in the paper:
# - Table A2 states degree 2, "U 1x55", "omega 1x55" and "d 55x3", but the
#   printed data hold 55 knots, 51 weights and 51 control points. With 51
#   control points, 55 knots are consistent only with degree
#   55 - 51 - 1 = 3, and the knot vector is clamped with four equal end
#   knots (0,0,0,0 ... 1,1,1,1), as a cubic needs. This file therefore uses
#   degree 3 and the data exactly as printed.
# - The paper's text gives the path length as 1.62 m; this curve (degree 3)
#   measures 1.5356 m (adaptive Simpson to 1e-9 m, confirmed by scipy quad).
#   Reading the same data as degree 2 reproduces the paper's figure: with one
#   of the four leading zeros dropped (54 knots) the curve measures 1.6213 m,
#   with one trailing one dropped 1.6217 m. Either way a fourfold end knot
#   makes one end control point inert and the curve no longer closes (it
#   ends 4 mm from its start), so that reading is not a valid clamped NURBS;
#   toas_planner rejects it and uses degree 3.
# - The data are mirror-symmetric about the xz-plane (y -> -y), except that
#   the printed knots are symmetric (u -> 1 - u) only to 2e-4.
# Geometry worth knowing when planning: the curve is tangent-continuous but
# has two near-cusps, curvature up to 1.05e4 1/m (radius about 0.1 mm) at
# u = 0.2564 and u = 0.7436.
name: butterfly
degree: 3
knots: [
  0.0, 0.0, 0.0, 0.0, 0.0083, 0.015, 0.0361, 0.0855, 0.1293, 0.1509,
  0.1931, 0.2273, 0.2435, 0.2561, 0.2692, 0.2889, 0.317, 0.3316, 0.3482, 0.3553,
  0.3649, 0.3837, 0.4005, 0.4269, 0.451, 0.466, 0.4891, 0.5, 0.5109, 0.534,
  0.5489, 0.5731, 0.5994, 0.6163, 0.6351, 0.6447, 0.6518, 0.6683, 0.683, 0.7111,
  0.7307, 0.7439, 0.7565, 0.7729, 0.8069, 0.8491, 0.8707, 0.9145, 0.9639, 0.985,
  0.9917, 1.0, 1.0, 1.0, 1.0
]
weights: [
  1.0, 1.0, 1.0, 1.2, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 2.0, 1.0, 1.0, 5.0, 3.0, 1.0, 1.1, 1.0, 1.0,
  1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
  1.0, 1.0, 1.0, 1.1, 1.0, 3.0, 5.0, 1.0, 1.0, 2.0,
  1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.2, 1.0, 1.0,
  1.0
]
control_points:
  - [0.700, 0.000, 1.009]
  - [0.700, 0.004, 1.009]
  - [0.700, 0.006, 0.998]
  - [0.700, 0.009, 0.980]
  - [0.700, 0.060, 1.005]
  - [0.700, 0.093, 1.034]
  - [0.700, 0.144, 1.068]
  - [0.700, 0.206, 1.055]
  - [0.700, 0.184, 0.990]
  - [0.700, 0.160, 0.960]
  - [0.700, 0.152, 0.922]
  - [0.700, 0.116, 0.935]
  - [0.700, 0.150, 0.914]
  - [0.700, 0.140, 0.882]
  - [0.700, 0.115, 0.862]
  - [0.700, 0.136, 0.819]
  - [0.700, 0.106, 0.837]
  - [0.700, 0.101, 0.858]
  - [0.700, 0.086, 0.834]
  - [0.700, 0.063, 0.850]
  - [0.700, 0.039, 0.867]
  - [0.700, 0.022, 0.888]
  - [0.700, 0.005, 0.945]
  - [0.700, 0.010, 0.900]
  - [0.700, 0.021, 0.879]
  - [0.700, 0.000, 0.860]
  - [0.700, -0.021, 0.879]
  - [0.700, -0.010, 0.900]
  - [0.700, -0.005, 0.945]
  - [0.700, -0.022, 0.888]
  - [0.700, -0.039, 0.867]
  - [0.700, -0.063, 0.850]
  - [0.700, -0.086, 0.834]
  - [0.700, -0.101, 0.858]
  - [0.700, -0.106, 0.837]
  - [0.700, -0.136, 0.819]
  - [0.700, -0.115, 0.862]
  - [0.700, -0.140, 0.882]
  - [0.700, -0.150, 0.914]
  - [0.700, -0.116, 0.935]
  - [0.700, -0.152, 0.922]
  - [0.700, -0.160, 0.960]
  - [0.700, -0.184, 0.990]
  - [0.700, -0.206, 1.055]
  - [0.700, -0.144, 1.068]
  - [0.700, -0.093, 1.034]
  - [0.700, -0.060, 1.005]
  - [0.700, -0.009, 0.980]
  - [0.700, -0.006, 0.998]
  - [0.700, -0.004, 1.009]
  - [0.700, 0.000, 1.009]
