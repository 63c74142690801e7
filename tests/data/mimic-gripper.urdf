<?xml version="1.0"?>
<!-- A small test robot written for zfd (not a real arm): a 3-joint arm (yaw,
     pitch, pitch), a fixed wrist and a 2-finger parallel gripper whose second
     finger mimics the first: q(finger_right_joint) = -1 * q(finger_left_joint)
     + 0.005 m. Both fingers slide along the hand's y axis, so the fingers
     close and open together, the right one with a 5 mm offset.
     Every link has a positive definite inertia that meets the triangle
     inequality with margin; origins carry rpy so that no axis is trivially
     aligned. Reference data: tests/data/dynamics-mimic-gripper*.json, made by
     tools/gen_pinocchio_reference.py (Pinocchio 4.1.0, mimic=True).
     Units: m, kg, kg*m^2, rad, N*m, N, m/s, rad/s. -->
<robot name="mimic-gripper">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/>
    </inertial>
  </link>

  <joint name="j1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.15" rpy="0 0 0.3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="60" velocity="2.0"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0.01 0.05" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.010" ixy="0.0005" ixz="-0.0003" iyy="0.012" iyz="0.0002" izz="0.008"/>
    </inertial>
  </link>

  <joint name="j2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0.05 0.1" rpy="0.1 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="60" velocity="2.0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.15 0 0.02" rpy="0 0.2 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.004" ixy="0.0001" ixz="0.0002" iyy="0.020" iyz="-0.0001" izz="0.019"/>
    </inertial>
  </link>

  <joint name="j3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.3 0 0" rpy="0 0.2 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="30" velocity="3.0"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.1 0 0.005" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0015" ixy="0" ixz="0.0001" iyy="0.006" iyz="0" izz="0.0058"/>
    </inertial>
  </link>

  <joint name="wrist_fixed" type="fixed">
    <parent link="link3"/>
    <child link="hand"/>
    <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <link name="hand">
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0006" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0007"/>
    </inertial>
  </link>

  <joint name="finger_left_joint" type="prismatic">
    <parent link="hand"/>
    <child link="finger_left"/>
    <origin xyz="0 0.01 0.07" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.04" effort="20" velocity="0.2"/>
  </joint>
  <link name="finger_left">
    <inertial>
      <origin xyz="0 0.005 0.02" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="2.0e-5" ixy="0" ixz="0" iyy="1.5e-5" iyz="1.0e-6" izz="1.2e-5"/>
    </inertial>
  </link>

  <joint name="finger_right_joint" type="prismatic">
    <parent link="hand"/>
    <child link="finger_right"/>
    <origin xyz="0 -0.01 0.07" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.035" upper="0.005" effort="20" velocity="0.2"/>
    <mimic joint="finger_left_joint" multiplier="-1" offset="0.005"/>
  </joint>
  <link name="finger_right">
    <inertial>
      <origin xyz="0 -0.005 0.02" rpy="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="2.2e-5" ixy="0" ixz="0" iyy="1.6e-5" iyz="-1.0e-6" izz="1.3e-5"/>
    </inertial>
  </link>
</robot>
