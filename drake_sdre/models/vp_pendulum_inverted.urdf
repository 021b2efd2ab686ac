<?xml version="1.0"?>
<!--
  The VP rotor pendulum of docs/method.md §10 read as the source's introduction calls it,
  a propeller-type inverted pendulum: the centre of mass above the pivot, so that
    (m r_c^2 + I_yy) theta'' - m g r_c sin(theta) + D_f theta' = tau,
  theta = 0 upright (unstable); positive theta about +y. Otherwise vp_pendulum.urdf:
  m = 0.870 kg, I_yy = 9.354e-3 kg m^2 (about the CoM), D_f = 0.25 N m s/rad, r_c = 0.29 m;
  drake_sdre.dynamics.vp_pendulum_inertia(r_c, upright=True) sets another r_c.
-->
<robot name="vp_pendulum_inverted">
  <material name="base_grey"><color rgba="0.4 0.4 0.4 1"/></material>
  <material name="arm_blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <material name="rotor_red"><color rgba="0.8 0.1 0.1 1"/></material>

  <link name="world"/>
  <link name="base">
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.02" length="0.06"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>
  <joint name="world_to_base" type="fixed">
    <parent link="world"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="pendulum">
    <inertial>
      <origin xyz="0 0 0.29" rpy="0 0 0"/>
      <mass value="0.870"/>
      <inertia ixx="0.009354" ixy="0" ixz="0" iyy="0.009354" iyz="0" izz="0.0001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.145" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.29"/></geometry>
      <material name="arm_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.29" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.01"/></geometry>
      <material name="rotor_red"/>
    </visual>
  </link>
  <joint name="pivot" type="revolute">
    <parent link="base"/>
    <child link="pendulum"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="100" velocity="100"/>
    <dynamics damping="0.25"/>
  </joint>

  <!-- The end effector (for metrics) is the CoM point on the rod, frame "tip". -->
  <link name="tip"/>
  <joint name="pendulum_to_tip" type="fixed">
    <parent link="pendulum"/>
    <child link="tip"/>
    <origin xyz="0 0 0.29" rpy="0 0 0"/>
  </joint>

  <transmission name="pivot_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="pivot"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="pivot_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
</robot>
