"""UUV Simulator-style and gz-sim-style robot descriptions, written for these tests.

They follow the structure of the public vehicles (a hull with a coupled added mass, propellers
on continuous joints driven by thruster plugins, sensors on locked revolute joints, an arm
link with the plugin's ``cylinder`` model), with numbers of our own. No third-party file is
copied.
"""

from __future__ import annotations

import numpy as np

# Hull: positive-definite added mass with surge-heave, surge-pitch, sway-roll and sway-yaw
# couplings, given in the plugin's own (y, z flipped) axes, row by row.
HULL_MA = np.array(
    [
        [780.0, 0.0, -100.0, 0.0, -160.0, 0.0],
        [0.0, 1220.0, 0.0, 400.0, 0.0, 60.0],
        [-100.0, 0.0, 3660.0, 0.0, -380.0, 0.0],
        [0.0, 400.0, 0.0, 530.0, 0.0, 20.0],
        [-160.0, 0.0, -380.0, 0.0, 840.0, 0.0],
        [0.0, 60.0, 0.0, 20.0, 0.0, 220.0],
    ]
)
HULL_LIN = np.array([-74.8, -69.5, -728.4, -268.8, -309.8, -105.0])
HULL_QUAD = np.array([-748.2, -992.5, -1821.0, -672.0, -774.4, -523.3])
HULL_MASS = 1800.0
HULL_COM = np.array([0.05, 0.0, -0.02])
HULL_INERTIA = np.diag([525.0, 794.0, 691.0])
HULL_VOLUME = 1.8
HULL_COB = np.array([0.0, 0.0, 0.3])  # from the centre of mass, as Gazebo applies it
RHO = 1025.0

DVL_XYZ = np.array([-0.6, 0.0, -0.4])
DVL_MASS = 0.5
DVL_INERTIA = np.diag([0.002, 0.002, 0.003])

# Thrusters: (thrusterID, xyz, rpy) of the propeller joint; the axis is x of the joint frame.
THRUSTERS = [
    (2, [0.89, 0.33, 0.53], [0.0, -1.84, 0.93]),
    (0, [-0.89, 0.33, 0.53], [0.0, -1.30, -0.93]),
    (3, [0.89, -0.33, 0.53], [0.0, -1.84, -0.93]),
    (1, [-0.41, -0.51, 0.13], [0.0, 0.0, -0.785]),
]
PROP_MASS = 0.2  # the first propeller has a mass (lumped into the hull); the others none
ROTOR_CONSTANT = 0.00031
CLAMP = 1500.0  # rotor command clamp of thrusters 0 and 2 -> |f| <= k * 1500^2
THRUST_MAX_1 = 500.0

ARM_XYZ = np.array([1.5, 0.0, -0.5])
ARM_RPY = np.array([0.0, 0.0, 0.3])
ARM_MASS = 6.0
ARM_COM = np.array([0.2, 0.0, 0.0])
ARM_INERTIA = np.diag([0.01, 0.09, 0.09])
ARM_RADIUS = 0.05
ARM_LENGTH = 0.4  # length / (2 radius) = 4: cdCirc 0.87, cdLength 0.74
ARM_AXIS = "i"


def _nums(a) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(a))


def _inertial(mass, com, inertia) -> str:
    I = np.asarray(inertia, dtype=float).tolist()
    return (
        f'<inertial><origin xyz="{_nums(com)}" rpy="0 0 0"/><mass value="{float(mass)!r}"/>'
        f'<inertia ixx="{I[0][0]!r}" ixy="{I[0][1]!r}" ixz="{I[0][2]!r}" iyy="{I[1][1]!r}" '
        f'iyz="{I[1][2]!r}" izz="{I[2][2]!r}"/></inertial>'
    )


def thruster_block(tid: int, dynamics: str, conversion: str, extra: str = "") -> str:
    return f"""
  <gazebo>
    <plugin name="rov_thruster_{tid}_thruster_model" filename="libuuv_thruster_ros_plugin.so">
      <linkName>rov/thruster_{tid}</linkName>
      <jointName>rov/thruster_{tid}_joint</jointName>
      <thrusterID>{tid}</thrusterID>
      <dynamics>{dynamics}</dynamics>
      <conversion>{conversion}</conversion>
      {extra}
    </plugin>
  </gazebo>"""


def uuv_vehicle(arm: bool = True, plugins: bool = True, thrusters: bool = True) -> str:
    """A RexROV-like vehicle: hull, a DVL on a locked joint, four propellers, an arm link."""
    parts = ['<?xml version="1.0"?>', '<robot name="rov">']
    parts.append(f'<link name="rov/base_link">{_inertial(HULL_MASS, HULL_COM, HULL_INERTIA)}</link>')
    parts.append(f'<link name="rov/dvl_link">{_inertial(DVL_MASS, [0, 0, 0], DVL_INERTIA)}</link>')
    parts.append(
        '<joint name="rov/dvl_joint" type="revolute"><parent link="rov/base_link"/><child '
        'link="rov/dvl_link"/>'
        f'<origin xyz="{_nums(DVL_XYZ)}" rpy="0 1.5707963267948966 0"/><axis xyz="0 0 1"/>'
        '<limit effort="0" lower="0" upper="0" velocity="0"/></joint>'
    )
    # A massless camera frame on a locked joint too.
    parts.append('<link name="rov/camera_link"/>')
    parts.append(
        '<joint name="rov/camera_joint" type="revolute"><parent link="rov/base_link"/>'
        '<child link="rov/camera_link"/><origin xyz="1.1 0.2 0.1" rpy="0 0.5 0"/><axis xyz="0 1 0"/>'
        '<limit effort="0" lower="0" upper="0" velocity="0"/></joint>'
    )
    for k, (tid, xyz, rpy) in enumerate(THRUSTERS):
        inertial = _inertial(PROP_MASS, [0, 0, 0], np.diag([1e-4, 1e-4, 1e-4])) if k == 0 else ""
        parts.append(f'<link name="rov/thruster_{tid}">{inertial}</link>')
        parts.append(
            f'<joint name="rov/thruster_{tid}_joint" type="continuous"><parent link="rov/base_link"/>'
            f'<child link="rov/thruster_{tid}"/><origin xyz="{_nums(xyz)}" rpy="{_nums(rpy)}"/>'
            '<axis xyz="1 0 0"/></joint>'
        )
    if arm:
        parts.append(f'<link name="arm/link1">{_inertial(ARM_MASS, ARM_COM, ARM_INERTIA)}</link>')
        parts.append(
            '<joint name="arm/joint1" type="revolute"><parent link="rov/base_link"/><child link="arm/link1"/>'
            f'<origin xyz="{_nums(ARM_XYZ)}" rpy="{_nums(ARM_RPY)}"/><axis xyz="0 0 1"/>'
            '<limit effort="50" lower="-1.5" upper="1.5" velocity="1"/></joint>'
        )
    if plugins:
        arm_block = (
            f"""
      <link name="arm/link1">
        <neutrally_buoyant>1</neutrally_buoyant>
        <hydrodynamic_model>
          <type>cylinder</type><radius>{ARM_RADIUS!r}</radius><length>{ARM_LENGTH!r}</length>
          <axis>{ARM_AXIS}</axis>
        </hydrodynamic_model>
      </link>"""
            if arm
            else ""
        )
        parts.append(
            f"""
  <gazebo>
    <plugin name="rov_uuv_plugin" filename="libuuv_underwater_object_ros_plugin.so">
      <fluid_density>{RHO!r}</fluid_density>
      <flow_velocity_topic>hydrodynamics/current_velocity</flow_velocity_topic>
      <debug>0</debug>
      <link name="rov/base_link">
        <neutrally_buoyant>0</neutrally_buoyant>
        <volume>{HULL_VOLUME!r}</volume>
        <box><width>1.5</width><length>2.6</length><height>1.6</height></box>
        <center_of_buoyancy>{_nums(HULL_COB)}</center_of_buoyancy>
        <hydrodynamic_model>
          <type>fossen</type>
          <added_mass>{_nums(HULL_MA)}</added_mass>
          <linear_damping>{_nums(HULL_LIN)}</linear_damping>
          <quadratic_damping>{_nums(HULL_QUAD)}</quadratic_damping>
        </hydrodynamic_model>
      </link>{arm_block}
    </plugin>
  </gazebo>"""
        )
    if thrusters:
        first = "<type>FirstOrder</type><timeConstant>0.05</timeConstant>"
        basic = f"<type>Basic</type><rotorConstant>{ROTOR_CONSTANT!r}</rotorConstant>"
        parts.append(
            thruster_block(0, first, basic, f"<clampMin>{-CLAMP!r}</clampMin><clampMax>{CLAMP!r}</clampMax>")
        )
        parts.append(
            thruster_block(2, first, basic, f"<clampMin>{-CLAMP!r}</clampMin><clampMax>{CLAMP!r}</clampMax>")
        )
        parts.append(
            thruster_block(
                1, first, basic, f"<thrustMin>-200</thrustMin><thrustMax>{THRUST_MAX_1!r}</thrustMax>"
            )
        )
        interp = (
            "<type>LinearInterp</type><inputValues>-10 0 10</inputValues>"
            "<outputValues>-300 0 400</outputValues>"
        )
        parts.append(thruster_block(3, "<type>ZeroOrder</type>", interp))
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


# gz-sim: SNAME tags, gz-sim >= 7 signs (added mass negative, damping negative).
GZ_TAGS = {
    "xDotU": -5.0,
    "yDotV": -12.0,
    "zDotW": -14.0,
    "kDotP": -0.3,
    "mDotQ": -1.1,
    "nDotR": -0.9,
    "xDotQ": -0.4,
    "mDotU": -0.4,
    "yDotR": 0.2,
    "nDotV": 0.2,
    "xU": -2.0,
    "yV": -6.0,
    "zW": -6.5,
    "kP": -0.1,
    "mQ": -0.7,
    "nR": -0.6,
    "xUabsU": -6.2,
    "yVabsV": -60.0,
    "zWabsW": -61.0,
    "kPabsP": -0.2,
    "mQabsQ": -6.3,
    "nRabsR": -6.1,
}
GZ_MASS = 147.0
GZ_INERTIA = np.diag([3.0, 41.9, 41.9])


def gz_vehicle() -> str:
    tags = "\n".join(f"      <{k}>{v!r}</{k}>" for k, v in GZ_TAGS.items())
    return f"""<?xml version="1.0"?>
<robot name="auv">
  <link name="base_link">{_inertial(GZ_MASS, [0, 0, 0], GZ_INERTIA)}</link>
  <link name="propeller"/>
  <joint name="propeller_joint" type="continuous">
    <parent link="base_link"/><child link="propeller"/>
    <origin xyz="-1.2 0 0" rpy="0 0 3.141592653589793"/><axis xyz="1 0 0"/>
  </joint>
  <gazebo>
    <plugin filename="gz-sim-hydrodynamics-system" name="gz::sim::systems::Hydrodynamics">
      <link_name>base_link</link_name>
{tags}
    </plugin>
    <plugin filename="gz-sim-thruster-system" name="gz::sim::systems::Thruster">
      <namespace>auv</namespace>
      <joint_name>propeller_joint</joint_name>
      <thrust_coefficient>0.004422</thrust_coefficient>
      <fluid_density>1000</fluid_density>
      <propeller_diameter>0.2</propeller_diameter>
      <max_thrust_cmd>60</max_thrust_cmd>
      <min_thrust_cmd>-40</min_thrust_cmd>
    </plugin>
  </gazebo>
</robot>
"""
