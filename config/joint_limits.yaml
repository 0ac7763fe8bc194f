# Named joint velocity / acceleration limit sets of the 9-DOF arm.
#
# Position limits are not repeated here: they come from urdf/toas_9dof.urdf
# (Eq. 40: +-pi for joints 1, 3, 5, 7, 9 and +-pi/2 for joints 2, 4, 6, 8).
# URDF has no acceleration field, hence this file. Each list has one value
# per joint, in the order of joint_names; limits are symmetric (|qd| <= v).
joint_names: [joint1, joint2, joint3, joint4, joint5, joint6, joint7, joint8, joint9]

sets:
  # Paper Section 4, Eq. (40): the simulation limits.
  simulation:
    velocity: [0.8, 0.8, 0.9, 0.9, 0.9, 0.9, 1.0, 1.0, 1.0]          # rad/s
    acceleration: [2.0, 2.0, 3.0, 3.0, 3.0, 3.0, 5.0, 5.0, 5.0]      # rad/s^2
  # Paper Section 5: the experiment's safety limits, the same on every joint.
  experiment:
    velocity: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]          # rad/s
    acceleration: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]      # rad/s^2
