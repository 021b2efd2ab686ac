<?xml version="1.0"?>
<!--
  3-DoF spherical (RRR articulated) manipulator of docs/method.md §10.
  Frames, signs and the inertia story: see models/README.md.
  Link inertias are those of solid cylinders of radius 0.025 m (physically valid);
  the source's literal table is applied in the Context by
  drake_sdre.dynamics.literal_spherical_arm_inertias().
-->
<robot name="spherical_3dof">
  <material name="base_grey"><color rgba="0.4 0.4 0.4 1"/></material>
  <material name="link_blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <material name="link_orange"><color rgba="0.9 0.5 0.1 1"/></material>
  <material name="payload_red"><color rgba="0.8 0.1 0.1 1"/></material>

  <link name="world"/>

  <link name="base">
    <visual>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.05"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>
  <joint name="world_to_base" type="fixed">
    <parent link="world"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- Link 1: vertical, length d1 = 0.6 m, CoM d_c1 = 0.3 m above joint 1. -->
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.3" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0603125" ixy="0" ixz="0" iyy="0.0603125" iyz="0" izz="0.000625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.3" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.6"/></geometry>
      <material name="link_blue"/>
    </visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="1000" velocity="100"/>
    <dynamics damping="0.025"/>
  </joint>

  <!-- Link 2: along its x axis, length a2 = 0.5 m, CoM a_c2 = 0.25 m. -->
  <link name="link2">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.000625" ixy="0" ixz="0" iyy="0.0419791666666667" iyz="0" izz="0.0419791666666667"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.5"/></geometry>
      <material name="link_orange"/>
    </visual>
  </link>
  <!-- Axis -y: a positive q2 raises link 2 above the horizontal. -->
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.6" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="1000" velocity="100"/>
    <dynamics damping="0.025"/>
  </joint>

  <!-- Link 3: along its x axis, length a3 = 0.4 m, CoM a_c3 = 0.2 m. -->
  <link name="link3">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.000625" ixy="0" ixz="0" iyy="0.0269791666666667" iyz="0" izz="0.0269791666666667"/>
    </inertial>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.4"/></geometry>
      <material name="link_blue"/>
    </visual>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="1000" velocity="100"/>
    <dynamics damping="0.025"/>
  </joint>

  <!-- Payload: a point mass m_p = 0.25 kg at the tip of link 3 (the end effector). -->
  <link name="payload">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="payload_red"/>
    </visual>
  </link>
  <joint name="link3_to_payload" type="fixed">
    <parent link="link3"/>
    <child link="payload"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
  </joint>

  <transmission name="joint1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint1_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint2_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint2_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="joint3_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint3_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
</robot>
