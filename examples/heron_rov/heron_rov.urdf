<?xml version="1.0"?>
<!--
  Heron: a small work-class ROV with a 3-joint arm, written for the uvms-osc examples (a
  vehicle that is not shipped in the package). All numbers are made up but physical: a
  0.6 x 0.45 x 0.3 m box body of 20 kg, a turret (yaw) and two pitch joints carrying 0.35 m
  and 0.30 m links, a tool frame at the forearm's tip. z up, gravity -z (REP 103, the URDF
  default). Hydrodynamics and the eight thrusters are in heron_rov.hydro.toml.
-->
<robot name="heron_rov">
  <link name="hull">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="20"/>
      <inertia ixx="0.4875" ixy="0" ixz="0" iyy="0.75" iyz="0" izz="0.9375"/>
    </inertial>
  </link>
  <link name="turret">
    <inertial>
      <origin xyz="0.04 0 0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.00048" ixy="0" ixz="0" iyy="0.00056" iyz="0" izz="0.00056"/>
    </inertial>
  </link>
  <joint name="turret_yaw" type="revolute">
    <parent link="hull"/>
    <child link="turret"/>
    <origin xyz="0.32 0 -0.12" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="25" lower="-2.6" upper="2.6" velocity="1.0"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.000735" ixy="0" ixz="0" iyy="0.0126175" iyz="0" izz="0.0126175"/>
    </inertial>
  </link>
  <joint name="shoulder_pitch" type="revolute">
    <parent link="turret"/>
    <child link="upper_arm"/>
    <origin xyz="0.08 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="25" lower="-2.6" upper="2.6" velocity="1.0"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.00036" ixy="0" ixz="0" iyy="0.00618" iyz="0" izz="0.00618"/>
    </inertial>
  </link>
  <joint name="elbow_pitch" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="25" lower="-2.6" upper="2.6" velocity="1.0"/>
  </joint>
  <link name="tool"/>
  <joint name="tool_mount" type="fixed">
    <parent link="forearm"/>
    <child link="tool"/>
    <origin xyz="0.30 0 0" rpy="0 0 0"/>
  </joint>
</robot>
