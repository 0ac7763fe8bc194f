# Diamond-shaped NURBS path of the paper's Figure 4 (Table A1, Appendix B of
# "Time-Optimal Asymmetric S-Curve Trajectory Planning of Redundant
# Manipulators under Kinematic Constraints", Sensors 2023).
# Units: metres, robot base frame; parameter u in [0, 1].
#
# Discrepancy in the paper: Table A1 lists 12 knots and 9 weights (and labels
# the control points "d_9x3") but prints only 8 control points. A degree-2
# curve with 12 knots needs 12 - 2 - 1 = 9 control points; the ninth closes
# the curve at the first point, (0.70, -0.15, 1.00). With it the curve is a
# closed, tangent-continuous diamond with rounded corners (weight 10 pulls the
# curve towards each corner point; curvature up to 150 1/m, radius 6.7 mm, at
# the corners). Length (adaptive Simpson to 1e-9 m, confirmed by scipy quad):
# 1.3865 m.
name: diamond
degree: 2
knots: [0.0, 0.0, 0.0, 0.25, 0.25, 0.50, 0.50, 0.75, 0.75, 1.00, 1.00, 1.00]
weights: [1.0, 10.0, 1.0, 10.0, 1.0, 10.0, 1.0, 10.0, 1.0]
control_points:
  - [0.70, -0.15, 1.00]
  - [0.70, 0.00, 1.10]
  - [0.70, 0.15, 1.00]
  - [0.70, 0.30, 0.90]
  - [0.70, 0.15, 0.80]
  - [0.70, 0.00, 0.70]
  - [0.70, -0.15, 0.80]
  - [0.70, -0.30, 0.90]
  - [0.70, -0.15, 1.00]  # not printed in Table A1: closes the curve
