<?xml version="1.0"?>
<!--
  A small survey vehicle with a three-joint arm, made up for the study-file example
  (examples/survey_uvms_study.toml): not a real vehicle, and not shipped with the package.
  Body frame FRD at the CoG, world NED (gravity +z, set in survey_uvms.hydro.toml).
  Hydrodynamics and the eight thrusters are in the sidecar survey_uvms.hydro.toml.
-->
<robot name="survey_uvms">
  <link name="body">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="25.0"/>
      <inertia ixx="0.5" ixy="0" ixz="0" iyy="0.8" iyz="0" izz="0.8"/>
    </inertial>
  </link>

  <link name="shoulder">
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0012" iyz="0" izz="0.0012"/>
    </inertial>
  </link>
  <joint name="arm_yaw" type="revolute">
    <parent link="body"/>
    <child link="shoulder"/>
    <origin xyz="0.35 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="30" velocity="1.0"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0.175 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0006" ixy="0" ixz="0" iyy="0.0125" iyz="0" izz="0.0125"/>
    </inertial>
  </link>
  <joint name="arm_shoulder" type="revolute">
    <parent link="shoulder"/>
    <child link="upper_arm"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="30" velocity="1.0"/>
  </joint>

  <link name="forearm">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"/>
    </inertial>
  </link>
  <joint name="arm_elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="20" velocity="1.0"/>
  </joint>

  <link name="tool"/>
  <joint name="tool_mount" type="fixed">
    <parent link="forearm"/>
    <child link="tool"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
</robot>
