<?xml version="1.0"?>
<!--
  A fully actuated 7-DoF serial arm (iiwa-like proportions) for the benchmarks: joints
  alternate vertical (z) and horizontal (y) axes; at q = 0 the arm stands straight up.
  Link inertias: solid cylinders (physically valid). Effort limits from a 7-DoF
  collaborative arm (320, 320, 176, 176, 110, 40, 40 N m); damping 0.1 N m s/rad.
  The end effector is the origin of "payload", 0.1 m beyond link 7 (0.5 kg).
  Each actuator has a motor with gear ratio 100 whose reflected inertia (gear ratio^2 x
  rotor inertia: 0.4, 0.4, 0.2, 0.2, 0.1, 0.05, 0.05 kg m^2) Drake adds to M(q), as in a
  real geared arm; without it the wrist's tiny link inertias make M(q) ill-conditioned.
-->
<robot name="arm_7dof" xmlns:drake="http://drake.mit.edu">
  <material name="link_orange"><color rgba="0.9 0.5 0.1 1"/></material>
  <material name="link_grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="payload_red"><color rgba="0.8 0.1 0.1 1"/></material>
  <link name="world"/>
  <link name="base">
    <visual><origin xyz="0 0 0.075" rpy="0 0 0"/><geometry><cylinder radius="0.08" length="0.15"/></geometry><material name="link_grey"/></visual>
  </link>
  <joint name="world_to_base" type="fixed"><parent link="world"/><child link="base"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>
  <link name="link1">
    <inertial><origin xyz="0 0 0.1000" rpy="0 0 0"/><mass value="4.0"/><inertia ixx="0.0169333" ixy="0" ixz="0" iyy="0.0169333" iyz="0" izz="0.0072"/></inertial>
    <visual><origin xyz="0 0 0.1000" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.2"/></geometry><material name="link_orange"/></visual>
  </link>
  <joint name="joint1" type="revolute"><parent link="base"/><child link="link1"/><origin xyz="0 0 0.15" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.9" upper="2.9" effort="320" velocity="2"/><dynamics damping="0.1"/></joint>
  <link name="link2">
    <inertial><origin xyz="0 0 0.1000" rpy="0 0 0"/><mass value="4.0"/><inertia ixx="0.0169333" ixy="0" ixz="0" iyy="0.0169333" iyz="0" izz="0.0072"/></inertial>
    <visual><origin xyz="0 0 0.1000" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.2"/></geometry><material name="link_grey"/></visual>
  </link>
  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit lower="-2.9" upper="2.9" effort="320" velocity="2"/><dynamics damping="0.1"/></joint>
  <link name="link3">
    <inertial><origin xyz="0 0 0.1000" rpy="0 0 0"/><mass value="3.0"/><inertia ixx="0.0122688" ixy="0" ixz="0" iyy="0.0122688" iyz="0" izz="0.0045375"/></inertial>
    <visual><origin xyz="0 0 0.1000" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.2"/></geometry><material name="link_orange"/></visual>
  </link>
  <joint name="joint3" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.9" upper="2.9" effort="176" velocity="2"/><dynamics damping="0.1"/></joint>
  <link name="link4">
    <inertial><origin xyz="0 0 0.1000" rpy="0 0 0"/><mass value="2.7"/><inertia ixx="0.0110419" ixy="0" ixz="0" iyy="0.0110419" iyz="0" izz="0.00408375"/></inertial>
    <visual><origin xyz="0 0 0.1000" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.2"/></geometry><material name="link_grey"/></visual>
  </link>
  <joint name="joint4" type="revolute"><parent link="link3"/><child link="link4"/><origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.9" upper="2.9" effort="176" velocity="2"/><dynamics damping="0.1"/></joint>
  <link name="link5">
    <inertial><origin xyz="0 0 0.1000" rpy="0 0 0"/><mass value="1.7"/><inertia ixx="0.00672917" ixy="0" ixz="0" iyy="0.00672917" iyz="0" izz="0.002125"/></inertial>
    <visual><origin xyz="0 0 0.1000" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.2"/></geometry><material name="link_orange"/></visual>
  </link>
  <joint name="joint5" type="revolute"><parent link="link4"/><child link="link5"/><origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.9" upper="2.9" effort="110" velocity="2"/><dynamics damping="0.1"/></joint>
  <link name="link6">
    <inertial><origin xyz="0 0 0.0400" rpy="0 0 0"/><mass value="1.8"/><inertia ixx="0.002085" ixy="0" ixz="0" iyy="0.002085" iyz="0" izz="0.00225"/></inertial>
    <visual><origin xyz="0 0 0.0400" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.08"/></geometry><material name="link_grey"/></visual>
  </link>
  <joint name="joint6" type="revolute"><parent link="link5"/><child link="link6"/><origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit lower="-2.9" upper="2.9" effort="40" velocity="2"/><dynamics damping="0.1"/></joint>
  <link name="link7">
    <inertial><origin xyz="0 0 0.0250" rpy="0 0 0"/><mass value="0.3"/><inertia ixx="0.0001825" ixy="0" ixz="0" iyy="0.0001825" iyz="0" izz="0.00024"/></inertial>
    <visual><origin xyz="0 0 0.0250" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.05"/></geometry><material name="link_orange"/></visual>
  </link>
  <joint name="joint7" type="revolute"><parent link="link6"/><child link="link7"/><origin xyz="0 0 0.08" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.9" upper="2.9" effort="40" velocity="2"/><dynamics damping="0.1"/></joint>
  <link name="payload">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.5"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.03"/></geometry><material name="payload_red"/></visual>
  </link>
  <joint name="link7_to_payload" type="fixed"><parent link="link7"/><child link="payload"/><origin xyz="0 0 0.1" rpy="0 0 0"/></joint>
  <transmission name="joint1_transmission"><type>transmission_interface/SimpleTransmission</type><joint name="joint1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint><actuator name="joint1_motor"><mechanicalReduction>1</mechanicalReduction><drake:rotor_inertia value="4e-05"/><drake:gear_ratio value="100"/></actuator></transmission>
  <transmission name="joint2_transmission"><type>transmission_interface/SimpleTransmission</type><joint name="joint2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint><actuator name="joint2_motor"><mechanicalReduction>1</mechanicalReduction><drake:rotor_inertia value="4e-05"/><drake:gear_ratio value="100"/></actuator></transmission>
  <transmission name="joint3_transmission"><type>transmission_interface/SimpleTransmission</type><joint name="joint3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint><actuator name="joint3_motor"><mechanicalReduction>1</mechanicalReduction><drake:rotor_inertia value="2e-05"/><drake:gear_ratio value="100"/></actuator></transmission>
  <transmission name="joint4_transmission"><type>transmission_interface/SimpleTransmission</type><joint name="joint4"><hardwareInterface>EffortJointInterface</hardwareInterface></joint><actuator name="joint4_motor"><mechanicalReduction>1</mechanicalReduction><drake:rotor_inertia value="2e-05"/><drake:gear_ratio value="100"/></actuator></transmission>
  <transmission name="joint5_transmission"><type>transmission_interface/SimpleTransmission</type><joint name="joint5"><hardwareInterface>EffortJointInterface</hardwareInterface></joint><actuator name="joint5_motor"><mechanicalReduction>1</mechanicalReduction><drake:rotor_inertia value="1e-05"/><drake:gear_ratio value="100"/></actuator></transmission>
  <transmission name="joint6_transmission"><type>transmission_interface/SimpleTransmission</type><joint name="joint6"><hardwareInterface>EffortJointInterface</hardwareInterface></joint><actuator name="joint6_motor"><mechanicalReduction>1</mechanicalReduction><drake:rotor_inertia value="5e-06"/><drake:gear_ratio value="100"/></actuator></transmission>
  <transmission name="joint7_transmission"><type>transmission_interface/SimpleTransmission</type><joint name="joint7"><hardwareInterface>EffortJointInterface</hardwareInterface></joint><actuator name="joint7_motor"><mechanicalReduction>1</mechanicalReduction><drake:rotor_inertia value="5e-06"/><drake:gear_ratio value="100"/></actuator></transmission>
</robot>
