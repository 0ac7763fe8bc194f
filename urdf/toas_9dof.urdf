<?xml version="1.0"?>
<!--
  toas_9dof: the 9-DOF redundant manipulator of Wang et al., "Time-Optimal
  Asymmetric S-Curve Trajectory Planning of Redundant Manipulators under
  Kinematic Constraints", Sensors 2023 (Section 4, Table 1, Eq. 40).

  Reconstruction of Table 1 (its screw-axis column was lost from the text):
  all nine joints are revolute; in the zero configuration the arm is a
  vertical column along the base z axis and the tool frame is
      M0 = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, d], [0, 0, 0, 1]],
      d = d1 + d2 + d3 + d4 + d5 = 1.4853 m,
  with d1..d5 = 0.2878, 0.3498, 0.3187, 0.2940, 0.2350 m (Table 1).
  Space-frame screw axes S_i = (omega_i, v_i), v_i = -omega_i x r_i:
      joint 1, 3, 5, 7, 9 ("vertical", about the link z axis, limits +-pi):
          omega = (0, 0, 1), r on the z axis, v = (0, 0, 0)
      joint 2 ("horizontal", about y, limits +-pi/2) at height h2 = d1:
          omega = (0, 1, 0), r = (0, 0, h2), v = (-h2, 0, 0)
      joint 4 at h4 = d1 + d2, joint 6 at h6 = d1 + d2 + d3,
      joint 8 at h8 = d1 + d2 + d3 + d4: likewise v = (-h, 0, 0).
  The height of a vertical joint along the z axis does not change the
  kinematics (its axis is the same line); they are placed mid-link
  (joint 1 at the base, joint 2k+1 half way between joints 2k and 2k+2,
  joint 9 half way between joint 8 and the tool) to give plausible links.
  Tool frame tool0: z = d above the base, identity orientation at q = 0.

  Position limits and velocity limits are Eq. (40) (q_lim; qd_lim of the
  "simulation" set). URDF has no acceleration field: the named sets live in
  config/joint_limits.yaml. Efforts, masses and inertias are plausible
  values (aluminium-tube links, solid-cylinder inertia about the link
  centre), not data from the paper; geometry is simple cylinders.
-->
<robot name="toas_9dof">
  <material name="odd"><color rgba="0.20 0.45 0.80 1"/></material>
  <material name="even"><color rgba="0.85 0.85 0.85 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.0625" ixy="0" ixz="0" iyy="0.0625" iyz="0" izz="0.1125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.15" length="0.04"/></geometry>
      <material name="even"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.15" length="0.04"/></geometry>
    </collision>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.14390" rpy="0 0 0"/>
      <mass value="6.0"/>
      <inertia ixx="0.0487644" ixy="0" ixz="0" iyy="0.0487644" iyz="0" izz="0.0147"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.14390" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2878"/></geometry>
      <material name="odd"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.14390" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2878"/></geometry>
    </collision>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.08745" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.00862292" ixy="0" ixz="0" iyy="0.00862292" iyz="0" izz="0.0045"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.08745" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.1749"/></geometry>
      <material name="even"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.08745" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.1749"/></geometry>
    </collision>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0 0 0.08745" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.00862292" ixy="0" ixz="0" iyy="0.00862292" iyz="0" izz="0.0045"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.08745" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.1749"/></geometry>
      <material name="odd"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.08745" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.1749"/></geometry>
    </collision>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0 0 0.07967" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.00574457" ixy="0" ixz="0" iyy="0.00574457" iyz="0" izz="0.003025"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07967" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.1593"/></geometry>
      <material name="even"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.07967" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.1593"/></geometry>
    </collision>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0 0 0.07967" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.00574457" ixy="0" ixz="0" iyy="0.00574457" iyz="0" izz="0.003025"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07967" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.1593"/></geometry>
      <material name="odd"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.07967" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.1593"/></geometry>
    </collision>
  </link>
  <link name="link6">
    <inertial>
      <origin xyz="0 0 0.07350" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.00363862" ixy="0" ixz="0" iyy="0.00363862" iyz="0" izz="0.001875"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07350" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.1470"/></geometry>
      <material name="even"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.07350" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.1470"/></geometry>
    </collision>
  </link>
  <link name="link7">
    <inertial>
      <origin xyz="0 0 0.07350" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.00363862" ixy="0" ixz="0" iyy="0.00363862" iyz="0" izz="0.001875"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07350" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.1470"/></geometry>
      <material name="odd"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.07350" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.1470"/></geometry>
    </collision>
  </link>
  <link name="link8">
    <inertial>
      <origin xyz="0 0 0.05875" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.00124042" ixy="0" ixz="0" iyy="0.00124042" iyz="0" izz="0.00064"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1175"/></geometry>
      <material name="even"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1175"/></geometry>
    </collision>
  </link>
  <link name="link9">
    <inertial>
      <origin xyz="0 0 0.05875" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.000930312" ixy="0" ixz="0" iyy="0.000930312" iyz="0" izz="0.00048"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1175"/></geometry>
      <material name="odd"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1175"/></geometry>
    </collision>
  </link>
  <link name="tool0"/>
  <!-- joint 1: vertical, about z -->
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="0.8" effort="200"/>
  </joint>
  <!-- joint 2: horizontal, about y -->
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.2878" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" velocity="0.8" effort="200"/>
  </joint>
  <!-- joint 3: vertical, about z -->
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.1749" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="0.9" effort="120"/>
  </joint>
  <!-- joint 4: horizontal, about y -->
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0 0.1749" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" velocity="0.9" effort="120"/>
  </joint>
  <!-- joint 5: vertical, about z -->
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.15935" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="0.9" effort="60"/>
  </joint>
  <!-- joint 6: horizontal, about y -->
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0.15935" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" velocity="0.9" effort="60"/>
  </joint>
  <!-- joint 7: vertical, about z -->
  <joint name="joint7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0 0 0.147" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="1.0" effort="30"/>
  </joint>
  <!-- joint 8: horizontal, about y -->
  <joint name="joint8" type="revolute">
    <parent link="link7"/>
    <child link="link8"/>
    <origin xyz="0 0 0.147" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" velocity="1.0" effort="30"/>
  </joint>
  <!-- joint 9: vertical, about z -->
  <joint name="joint9" type="revolute">
    <parent link="link8"/>
    <child link="link9"/>
    <origin xyz="0 0 0.1175" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="1.0" effort="15"/>
  </joint>
  <!-- tool frame: z = d5 / 2 above joint 9, so d above the base at q = 0 -->
  <joint name="tool0_joint" type="fixed">
    <parent link="link9"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.1175" rpy="0 0 0"/>
  </joint>
</robot>
