<?xml version="1.0"?>
<!--
  Mitsubishi PA10-7C, 7 axes, for pa10drake.

  Sources of the numbers:
  * Lengths, joint order and types, software limits, maximum speeds:
    PA10 RMRC module functional specification (2010), table 2-1, which quotes
    the MHI PA10 series manual p. 2-2: base surface to S2 axis 317 mm, S2 to E1
    450 mm, E1 to W1 480 mm, W1 to mechanical interface 80 mm; software limits
    (deg) 177 94 174 137 255 165 255; speeds (rad/s) 1 1 1 2 2pi 2pi 2pi.
  * Link masses (kg): the Choreonoid PA10 sample model: base 3.04, links
    9.78 8.41 3.52 4.31 3.45 1.46 0.24.
  * Inertias: our own estimate, a solid cylinder of the link's mass with the
    radius r and length h of its visual (Ixx = Iyy = m(3r^2 + h^2)/12,
    Izz = m r^2 / 2), centre of mass at the cylinder's middle.
  * Reflected motor inertia (kg m^2): MHI data 0.75 0.75 0.2125 0.2125
    0.00575 0.00575 0.00575 at gear ratio 50, written as Drake's rotor
    inertia (reflected / 50^2) and gear ratio.
  * Effort limits (N m): 232 232 100 100 14.5 14.5 14.5, the values commonly
    quoted for the PA10-7C in the research literature; not vendor-verified.
  * Where joints sit along their axes (S1 at 115 mm, S3 200 mm above S2, E2
    200 mm above E1, W2 40 mm above W1) is our choice for the visuals; it does
    not change the kinematics.
  At q = 0 the arm points straight up, every link frame is parallel to the
  base frame and the flange is at z = 1327 mm.
-->
<robot name="pa10" xmlns:drake="http://drake.mit.edu">
  <material name="pa10_white"><color rgba="0.92 0.92 0.90 1"/></material>
  <material name="pa10_blue"><color rgba="0.10 0.30 0.75 1"/></material>
  <material name="pa10_dark"><color rgba="0.20 0.20 0.22 1"/></material>

  <link name="base">
    <inertial>
      <origin xyz="0 0 0.0575"/>
      <mass value="3.04"/>
      <inertia ixx="0.0095063" iyy="0.0095063" izz="0.012312" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.01"/>
      <geometry><box size="0.22 0.22 0.02"/></geometry>
      <material name="pa10_dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.0675"/>
      <geometry><cylinder radius="0.09" length="0.095"/></geometry>
      <material name="pa10_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0675"/>
      <geometry><capsule radius="0.1000" length="0.0078"/></geometry>
    </collision>
  </link>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.101"/>
      <mass value="9.78"/>
      <inertia ixx="0.048903" iyy="0.048903" izz="0.031296" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.101"/>
      <geometry><cylinder radius="0.08" length="0.202"/></geometry>
      <material name="pa10_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.101"/>
      <geometry><capsule radius="0.0900" length="0.1195"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.202" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.085" length="0.2"/></geometry>
      <material name="pa10_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.202" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.0950" length="0.1151"/></geometry>
    </collision>
  </link>

  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.1"/>
      <mass value="8.41"/>
      <inertia ixx="0.036916" iyy="0.036916" izz="0.017766" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1"/>
      <geometry><cylinder radius="0.065" length="0.2"/></geometry>
      <material name="pa10_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1"/>
      <geometry><capsule radius="0.0750" length="0.1252"/></geometry>
    </collision>
  </link>

  <link name="link3">
    <inertial>
      <origin xyz="0 0 0.125"/>
      <mass value="3.52"/>
      <inertia ixx="0.021501" iyy="0.021501" izz="0.006336" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.125"/>
      <geometry><cylinder radius="0.06" length="0.25"/></geometry>
      <material name="pa10_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.125"/>
      <geometry><capsule radius="0.0700" length="0.1779"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.25" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.07" length="0.16"/></geometry>
      <material name="pa10_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.25" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.0800" length="0.0825"/></geometry>
    </collision>
  </link>

  <link name="link4">
    <inertial>
      <origin xyz="0 0 0.1"/>
      <mass value="4.31"/>
      <inertia ixx="0.017626" iyy="0.017626" izz="0.0065189" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1"/>
      <geometry><cylinder radius="0.055" length="0.2"/></geometry>
      <material name="pa10_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1"/>
      <geometry><capsule radius="0.0650" length="0.1307"/></geometry>
    </collision>
  </link>

  <link name="link5">
    <inertial>
      <origin xyz="0 0 0.14"/>
      <mass value="3.45"/>
      <inertia ixx="0.024696" iyy="0.024696" izz="0.0043125" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.14"/>
      <geometry><cylinder radius="0.05" length="0.28"/></geometry>
      <material name="pa10_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.14"/>
      <geometry><capsule radius="0.0600" length="0.2137"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.28" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.055" length="0.12"/></geometry>
      <material name="pa10_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.28" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.0650" length="0.0507"/></geometry>
    </collision>
  </link>

  <link name="link6">
    <inertial>
      <origin xyz="0 0 0.02"/>
      <mass value="1.46"/>
      <inertia ixx="0.00093379" iyy="0.00093379" izz="0.0014782" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.02"/>
      <geometry><cylinder radius="0.045" length="0.04"/></geometry>
      <material name="pa10_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.02"/>
      <geometry><sphere radius="0.0550"/></geometry>
    </collision>
  </link>

  <link name="link7">
    <inertial>
      <origin xyz="0 0 0.02"/>
      <mass value="0.24"/>
      <inertia ixx="0.000128" iyy="0.000128" izz="0.000192" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.02"/>
      <geometry><cylinder radius="0.04" length="0.04"/></geometry>
      <material name="pa10_dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.02"/>
      <geometry><sphere radius="0.0500"/></geometry>
    </collision>
  </link>

  <!-- The mechanical interface: 80 mm above the W1 axis. -->
  <link name="flange"/>

  <joint name="S1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.115"/><axis xyz="0 0 1"/>
    <limit lower="-3.0892327760299634" upper="3.0892327760299634" velocity="1.0" effort="232"/>
  </joint>
  <joint name="S2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.202"/><axis xyz="0 1 0"/>
    <limit lower="-1.6406094968746698" upper="1.6406094968746698" velocity="1.0" effort="232"/>
  </joint>
  <joint name="S3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-3.036872898470133" upper="3.036872898470133" velocity="1.0" effort="100"/>
  </joint>
  <joint name="E1" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0 0 0.25"/><axis xyz="0 1 0"/>
    <limit lower="-2.3911010752322315" upper="2.3911010752322315" velocity="2.0" effort="100"/>
  </joint>
  <joint name="E2" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-4.4505895925855405" upper="4.4505895925855405" velocity="6.283185307179586" effort="14.5"/>
  </joint>
  <joint name="W1" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0 0 0.28"/><axis xyz="0 1 0"/>
    <limit lower="-2.8797932657906435" upper="2.8797932657906435" velocity="6.283185307179586" effort="14.5"/>
  </joint>
  <joint name="W2" type="revolute">
    <parent link="link6"/><child link="link7"/>
    <origin xyz="0 0 0.04"/><axis xyz="0 0 1"/>
    <limit lower="-4.4505895925855405" upper="4.4505895925855405" velocity="6.283185307179586" effort="14.5"/>
  </joint>
  <joint name="flange_weld" type="fixed">
    <parent link="link7"/><child link="flange"/>
    <origin xyz="0 0 0.04"/>
  </joint>
  <transmission type="SimpleTransmission" name="S1_transmission">
    <joint name="S1"/>
    <actuator name="S1_motor">
      <drake:rotor_inertia value="0.0003"/>
      <drake:gear_ratio value="50"/>
    </actuator>
  </transmission>
  <transmission type="SimpleTransmission" name="S2_transmission">
    <joint name="S2"/>
    <actuator name="S2_motor">
      <drake:rotor_inertia value="0.0003"/>
      <drake:gear_ratio value="50"/>
    </actuator>
  </transmission>
  <transmission type="SimpleTransmission" name="S3_transmission">
    <joint name="S3"/>
    <actuator name="S3_motor">
      <drake:rotor_inertia value="8.5e-05"/>
      <drake:gear_ratio value="50"/>
    </actuator>
  </transmission>
  <transmission type="SimpleTransmission" name="E1_transmission">
    <joint name="E1"/>
    <actuator name="E1_motor">
      <drake:rotor_inertia value="8.5e-05"/>
      <drake:gear_ratio value="50"/>
    </actuator>
  </transmission>
  <transmission type="SimpleTransmission" name="E2_transmission">
    <joint name="E2"/>
    <actuator name="E2_motor">
      <drake:rotor_inertia value="2.3e-06"/>
      <drake:gear_ratio value="50"/>
    </actuator>
  </transmission>
  <transmission type="SimpleTransmission" name="W1_transmission">
    <joint name="W1"/>
    <actuator name="W1_motor">
      <drake:rotor_inertia value="2.3e-06"/>
      <drake:gear_ratio value="50"/>
    </actuator>
  </transmission>
  <transmission type="SimpleTransmission" name="W2_transmission">
    <joint name="W2"/>
    <actuator name="W2_motor">
      <drake:rotor_inertia value="2.3e-06"/>
      <drake:gear_ratio value="50"/>
    </actuator>
  </transmission>
</robot>
