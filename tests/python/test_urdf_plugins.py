"""Simulator plugin blocks in a URDF, against hand computations that follow each plugin's code.

- UUV Simulator (uuv_gazebo_plugins): ``HMFossen`` computes ``tau = -D(v) v - Ma a - Ca(v) v``
  with ``v = ToNED(velocity)`` and applies ``FromNED(tau)``; ``ToNED``/``FromNED`` negate y and
  z (HydrodynamicModel.cc). The forces below are computed that way, in the plugin's axes,
  with the plugin's signs, and compared with our ``M``, ``C zeta``, ``D zeta``, ``g``.
- ``HMCylinder``'s coefficients are written out from its formulas and drag table.
- The thruster matrix is built as uuv_thruster_manager builds its TAM (``thruster.py``):
  ``thrust = R(frame) axis``, ``torque = pos x thrust``, frames ordered by thruster ID.
- gz-sim's Hydrodynamics system: the force is ``+Ma a + (Cmat v) + (lin + quadAbs |v|) v``
  with SNAME tags (Hydrodynamics.cc, HydrodynamicsUtils.hh).

None of these tests uses urdf.py's own matrices to build its expectation.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

import uuv_fixtures as fx
import uvms_osc
from pin_bridge import rpy_matrix as rpy_test  # Rz Ry Rx, written independently of urdf.py
from uvms_osc import urdf

T = np.array([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])
G = 9.81


def S(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def to_ned(x):
    """HydrodynamicModel::ToNED on a 6-vector (both halves)."""
    return T * x


def spatial_inertia(m, c, I_c):
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[:3, 3:] = -m * S(c)
    M[3:, :3] = m * S(c)
    M[3:, 3:] = I_c - m * S(c) @ S(c)
    return M


def x_child_from_parent(R, p):
    X = np.zeros((6, 6))
    X[:3, :3] = R.T
    X[:3, 3:] = -R.T @ S(p)
    X[3:, 3:] = R.T
    return X


def from_spatial(M):
    m = M[0, 0]
    Sc = M[3:, :3] / m
    c = np.array([Sc[2, 1], Sc[0, 2], Sc[1, 0]])
    I_c = M[3:, 3:] + m * S(c) @ S(c)
    return m, c, 0.5 * (I_c + I_c.T)


def plugin_coriolis(Ma, v):
    """HMFossen::ComputeAddedCoriolisMatrix, then ``cor = -Ca v`` (the plugin's force)."""
    ab = Ma @ v
    Sa = -S(ab[:3])
    Ca = np.block([[np.zeros((3, 3)), Sa], [Sa, -S(ab[3:])]])
    return -Ca @ v


def plugin_damping_force(DLin, DNonLin, v):
    """HMFossen::ComputeDampingMatrix, then ``damping = -D v``."""
    D = -DLin.copy()
    for i in range(6):
        D[i, i] += -DNonLin[i] * abs(v[i])
    return -D @ v


def _write(tmp_path, text, name="rov.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _state(rng, n):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    xi = np.concatenate([rng.normal(size=3), q, rng.uniform(-1, 1, size=n)])
    zeta = rng.normal(size=6 + n) * 0.5
    return xi, zeta


def rel_close(a, b, rtol=1e-9):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(1.0, float(np.max(np.abs(b))))
    return float(np.max(np.abs(a - b))) <= rtol * scale


# --------------------------------------------------------------------------------------
# UUV Simulator: the hull alone (propellers welded, sensors locked), by the plugin's code
# --------------------------------------------------------------------------------------
@pytest.fixture
def hull_pair(backend, tmp_path):
    wet = backend.from_urdf(_write(tmp_path, fx.uuv_vehicle(arm=False)))
    dry = backend.from_urdf(_write(tmp_path, fx.uuv_vehicle(arm=False, plugins=False), "dry.urdf"))
    return wet, dry


def test_hull_added_mass_is_the_plugins_force_in_link_axes(hull_pair):
    wet, dry = hull_pair
    assert wet.nv == 6  # four propellers and two locked sensors welded: no joint left
    rng = np.random.default_rng(1)
    xi, _ = _state(rng, 0)
    M_A = wet.mass_matrix(xi) - dry.mass_matrix(xi)
    for _ in range(5):
        a = rng.normal(size=6)
        # The plugin's added-mass force on the link: FromNED(-Ma ToNED(a)).
        force = to_ned(-fx.HULL_MA @ to_ned(a))
        assert rel_close(-M_A @ a, force, 1e-12)
    # Without the flip, 16 coupling entries would have the wrong sign: the test above fails.
    assert not np.allclose(M_A, fx.HULL_MA, atol=1.0)
    assert np.sum(np.sign(M_A) != np.sign(fx.HULL_MA)) == 8  # the 8 nonzero flipped couplings


def test_hull_coriolis_damping_and_restoring_by_the_plugins_code(hull_pair):
    wet, dry = hull_pair
    rng = np.random.default_rng(2)
    for _ in range(5):
        xi, zeta = _state(rng, 0)
        nu = zeta[:6]
        v = to_ned(nu)
        # Added-mass Coriolis: ours is on the left-hand side, the plugin's force on the right.
        cor = to_ned(plugin_coriolis(fx.HULL_MA, v))
        assert rel_close(wet.coriolis_forces(xi, zeta) - dry.coriolis_forces(xi, zeta), -cor)
        damp = to_ned(plugin_damping_force(np.diag(fx.HULL_LIN), fx.HULL_QUAD, v))
        assert rel_close(wet.damping_forces(xi, zeta), -damp)
        assert float(damp @ nu) < 0.0  # dissipative
        # Buoyancy: (0, 0, V rho g) in the world, at center_of_buoyancy from the CoM
        # (AddForceAtRelativePosition); expressed in the body, about the body origin.
        q = xi[3:7]
        R = _quat_matrix(q)
        F = R.T @ np.array([0.0, 0.0, fx.HULL_VOLUME * fx.RHO * G])
        r = fx.HULL_COM + fx.HULL_COB
        wrench = np.concatenate([F, np.cross(r, F)])
        assert rel_close(wet.restoring_forces(xi) - dry.restoring_forces(xi), -wrench)


def _quat_matrix(q):
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_thruster_matrix_is_the_thruster_managers_tam(backend, tmp_path):
    path = _write(tmp_path, fx.uuv_vehicle(arm=True))
    model = backend.from_urdf(path)
    parsed = urdf.read_urdf(path)
    assert parsed.thruster_names == ["thruster_0", "thruster_1", "thruster_2", "thruster_3"]
    assert parsed.thruster_sources == ["uuv_simulator"] * 4
    # uuv_thruster_manager: frames thruster_0, thruster_1, ... looked up in the base frame;
    # thrust_body = R(frame) axis, torque_body = cross(pos, thrust_body).
    frames = {tid: (np.array(xyz), rpy_test(rpy)) for tid, xyz, rpy in fx.THRUSTERS}
    axis = np.array([1.0, 0.0, 0.0])
    tam = np.zeros((6, 4))
    for i in range(4):
        pos, R = frames[i]
        thrust = R @ axis
        tam[:, i] = np.concatenate([thrust, np.cross(pos, thrust)])
    rng = np.random.default_rng(3)
    xi, _ = _state(rng, model.n_joints)
    B = model.thruster_matrix(xi)
    assert rel_close(B[:6], tam, 1e-12)
    assert np.all(B[6:] == 0.0)  # base thrusters do not drive the arm joint
    # Limits through the conversion: Basic, k |x| x over the rotor clamp; thrustMin/Max;
    # LinearInterp saturating at its table. Lag: FirstOrder's timeConstant, ZeroOrder none.
    k = fx.ROTOR_CONSTANT * fx.CLAMP**2
    lower, upper = model.actuator_limits
    assert lower[:4].tolist() == pytest.approx([-k, -200.0, -k, -300.0], rel=1e-15)
    assert upper[:4].tolist() == pytest.approx([k, fx.THRUST_MAX_1, k, 400.0], rel=1e-15)
    assert model.actuator_time_constants[:4].tolist() == [0.05, 0.05, 0.05, 0.0]


def test_unbounded_thruster_warns(tmp_path):
    text = fx.uuv_vehicle(arm=False).replace(
        f"<clampMin>{-fx.CLAMP!r}</clampMin><clampMax>{fx.CLAMP!r}</clampMax>", "", 1
    )
    parsed = urdf.read_urdf(_write(tmp_path, text))
    assert any("thruster plugin 0" in w and "unlimited" in w for w in parsed.warnings)
    assert "f_min" not in parsed.spec["thrusters"][0] and "f_max" not in parsed.spec["thrusters"][0]
    with pytest.warns(UserWarning, match="unlimited"):
        uvms_osc.Model.from_urdf(_write(tmp_path, text))


@pytest.mark.parametrize(
    "dynamics, conversion, match",
    [
        ("<type>Yoerger</type><alpha>1</alpha><beta>2</beta>", None, r"thruster plugin 0.*Yoerger"),
        (None, "<type>Quadratic</type>", r"thruster plugin 0.*conversion.type: 'Quadratic'"),
    ],
)
def test_other_thruster_kinds_are_refused_by_name(dynamics, conversion, match, tmp_path):
    text = fx.uuv_vehicle(arm=False)
    first = "<dynamics><type>FirstOrder</type><timeConstant>0.05</timeConstant></dynamics>"
    basic = f"<conversion><type>Basic</type><rotorConstant>{fx.ROTOR_CONSTANT!r}</rotorConstant></conversion>"
    if dynamics is not None:
        text = text.replace(first, f"<dynamics>{dynamics}</dynamics>", 1)
    if conversion is not None:
        text = text.replace(basic, f"<conversion>{conversion}</conversion>", 1)
    with pytest.raises(uvms_osc.ModelError, match=match):
        urdf.read_urdf(_write(tmp_path, text))


# --------------------------------------------------------------------------------------
# The whole vehicle with an arm: against a schema dict built by hand from the plugin's code
# --------------------------------------------------------------------------------------
def hand_spec(flip=True):
    """The vehicle as we expect it, built here: lumping by 6x6 spatial inertias, the hull's
    added mass through the flip, the arm's cylinder model from HMCylinder's formulas."""
    members = [(np.eye(3), np.zeros(3), fx.HULL_MASS, fx.HULL_COM, fx.HULL_INERTIA)]
    members.append((rpy_test([0.0, math.pi / 2, 0.0]), fx.DVL_XYZ, fx.DVL_MASS, np.zeros(3), fx.DVL_INERTIA))
    tid, xyz, rpy = fx.THRUSTERS[0]
    members.append((rpy_test(rpy), np.array(xyz), fx.PROP_MASS, np.zeros(3), np.diag([1e-4] * 3)))
    M = sum(
        x_child_from_parent(R, p).T @ spatial_inertia(m, c, I) @ x_child_from_parent(R, p)
        for R, p, m, c, I in members
    )
    m, c, I_c = from_spatial(M)
    Ma = fx.HULL_MA
    added = (T[:, None] * Ma * T[None, :]) if flip else Ma
    # HMCylinder, axis i, at the build-time density 1028 (the plugin's fluid_density comes later)
    rho_b, r, L = 1028.0, fx.ARM_RADIUS, fx.ARM_LENGTH
    ratio = L / (2 * r)
    assert ratio == 4.0
    cd_circ, cd_len = 0.87, 0.74  # the table's entries for 2 < ratio <= 4 and 2 < ratio <= 5
    ma_len = rho_b * math.pi * r**2 * L
    ma_circ = rho_b * math.pi * r**2
    ma_torque = rho_b * math.pi * r**2 * L**3 / 12
    arm_added = np.diag([ma_circ, ma_len, ma_len, 0.0, ma_torque, ma_torque])
    arm_quad = [
        0.5 * cd_circ * math.pi * r**2 * rho_b,
        0.5 * cd_len * r * L * rho_b,
        0.5 * cd_len * r * L * rho_b,
        0,
        0,
        0,
    ]
    return {
        "gravity": [0.0, 0.0, -G],
        "fluid_density": fx.RHO,
        "links": [
            {
                "name": "rov/base_link",
                "mass": m,
                "com": c.tolist(),
                "inertia": I_c.tolist(),
                "volume": fx.HULL_VOLUME,
                # the Gazebo link of the hull is the hull alone (the DVL and the propellers
                # hang on joints), so the CoB is measured from the hull's own centre of mass
                "cob": (fx.HULL_COM + fx.HULL_COB).tolist(),
                "added_mass": added.tolist(),
                "damping": {
                    "kind": "diagonal",
                    "linear": (-fx.HULL_LIN).tolist(),
                    "quadratic": (-fx.HULL_QUAD).tolist(),
                },
            },
            {
                "name": "arm/link1",
                "parent": "rov/base_link",
                "joint": {
                    "axis": [0, 0, 1],
                    "xyz": fx.ARM_XYZ.tolist(),
                    "rpy": fx.ARM_RPY.tolist(),
                    "effort": 50.0,
                },
                "mass": fx.ARM_MASS,
                "com": fx.ARM_COM.tolist(),
                "inertia": fx.ARM_INERTIA.tolist(),
                "volume": fx.ARM_MASS / fx.RHO,  # neutrally_buoyant: buoyancy m g
                "cob": fx.ARM_COM.tolist(),
                "added_mass": arm_added.tolist(),
                "damping": {"kind": "diagonal", "linear": [0.0] * 6, "quadratic": arm_quad},
            },
        ],
    }


def test_vehicle_with_cylinder_arm_matches_the_hand_built_model(backend, tmp_path):
    model = backend.from_urdf(_write(tmp_path, fx.uuv_vehicle(arm=True)))
    hand = backend.from_dict(hand_spec())
    unflipped = backend.from_dict(hand_spec(flip=False))
    assert model.nv == hand.nv == 7
    rng = np.random.default_rng(4)
    for _ in range(5):
        xi, zeta = _state(rng, 1)
        assert rel_close(model.mass_matrix(xi), hand.mass_matrix(xi))
        assert rel_close(model.coriolis_forces(xi, zeta), hand.coriolis_forces(xi, zeta))
        assert rel_close(model.damping_forces(xi, zeta), hand.damping_forces(xi, zeta))
        assert rel_close(model.restoring_forces(xi), hand.restoring_forces(xi))
        assert rel_close(model.bias_forces(xi, zeta), hand.bias_forces(xi, zeta))
        assert not rel_close(model.mass_matrix(xi), unflipped.mass_matrix(xi), 1e-3)
    # The mount sits 1.5 m ahead: M is well conditioned once the sensors are welded.
    assert np.linalg.cond(model.mass_matrix(xi)) < 1e5


def test_read_urdf_reports_locked_propellers_and_sources(tmp_path):
    parsed = urdf.read_urdf(_write(tmp_path, fx.uuv_vehicle(arm=True)))
    assert parsed.locked == ["rov/dvl_joint", "rov/camera_joint"]
    assert set(parsed.propellers) == {f"rov/thruster_{i}_joint" for i in range(4)}
    assert parsed.joint_names == ["arm/joint1"]
    assert parsed.sources["rov/base_link"] == dict.fromkeys(
        ("volume", "cob", "added_mass", "damping"), "uuv_simulator"
    )
    assert parsed.merged["rov/dvl_link"] == "rov/base_link"
    assert "arm/link1" in parsed.ode_offsets and parsed.ode_offsets["arm/link1"][
        "com_offset"
    ] == pytest.approx(0.2)
    # Kept as joints, the massless camera link is a moving link without inertia.
    with pytest.raises(uvms_osc.ModelError, match=r"'rov/camera_link'.*no mass.*weld it"):
        urdf.read_urdf(_write(tmp_path, fx.uuv_vehicle(arm=True)), lock_zero_range=False)


def test_sidecar_and_uuv_block_merge_link_by_link(tmp_path):
    side = {"links": {"rov/base_link": {"volume": 2.0}}}
    parsed = urdf.read_urdf(_write(tmp_path, fx.uuv_vehicle(arm=True)), side)
    base = parsed.spec["links"][0]
    assert base["volume"] == 2.0
    assert np.allclose(base["added_mass"], T[:, None] * fx.HULL_MA * T[None, :], atol=1e-12)
    assert parsed.sources["rov/base_link"]["volume"] == "sidecar"
    assert parsed.sources["rov/base_link"]["added_mass"] == "uuv_simulator"
    assert parsed.sources["arm/link1"]["added_mass"] == "uuv_simulator"
    assert parsed.hydrodynamics_source == "sidecar+uuv_simulator"
    assert len(parsed.spec["thrusters"]) == 4  # the sidecar gave none: the plugins' stay
    assert any("sidecar's volume replaces" in w for w in parsed.warnings)


# --------------------------------------------------------------------------------------
# Neutral buoyancy on Gazebo's links
# --------------------------------------------------------------------------------------
def _neutral(body_xml, block_link):
    return f"""<robot name="r">{body_xml}
  <gazebo><plugin name="u" filename="libuuv_underwater_object_ros_plugin.so">
    <fluid_density>1025</fluid_density>
    <link name="{block_link}"><neutrally_buoyant>1</neutrally_buoyant></link>
  </plugin></gazebo></robot>"""


INERT = '<inertial><origin xyz="0 0 0.1"/><mass value="100"/><inertia ixx="10" iyy="10" izz="10"/></inertial>'


def test_massless_root_floats_on_the_fixed_hull(backend, tmp_path):
    text = _neutral(
        '<link name="root"/>'
        f'<link name="hull">{INERT}</link>'
        '<joint name="j" type="fixed"><parent link="root"/><child link="hull"/><origin xyz="0 0 '
        '0.2"/></joint>',
        "root",
    )
    parsed = urdf.read_urdf(_write(tmp_path, text))
    assert parsed.spec["links"][0]["volume"] == pytest.approx(100.0 / 1025.0, rel=1e-15)
    model = backend.from_urdf(_write(tmp_path, text))
    xi = np.array([0, 0, 0, 1.0, 0, 0, 0])
    # buoyed at the Gazebo link's centre of mass (0, 0, 0.3): no net force, no torque
    assert np.allclose(model.restoring_forces(xi), 0.0, atol=1e-9)


def test_hull_with_locked_sensor_floats_on_its_own_mass(backend, tmp_path):
    text = _neutral(
        f'<link name="hull">{INERT}</link>'
        '<link name="sensor"><inertial><mass value="2"/><inertia ixx="0.01" iyy="0.01" '
        'izz="0.01"/></inertial></link>'
        '<joint name="s" type="revolute"><parent link="hull"/><child link="sensor"/><origin xyz="0.5 0 0"/>'
        '<axis xyz="0 0 1"/><limit lower="0" upper="0" effort="0" velocity="0"/></joint>',
        "hull",
    )
    parsed = urdf.read_urdf(_write(tmp_path, text))
    assert parsed.spec["links"][0]["volume"] == pytest.approx(100.0 / 1025.0, rel=1e-15)
    model = backend.from_urdf(_write(tmp_path, text))
    xi = np.array([0, 0, 0, 1.0, 0, 0, 0])
    g = model.restoring_forces(xi)
    assert g[2] == pytest.approx(2.0 * G, rel=1e-12)  # the sensor's weight is not balanced
    assert g[4] == pytest.approx(-0.5 * 2.0 * G, rel=1e-12)  # about y: the sensor 0.5 m ahead


def test_mimic_joint_loads_independently_with_a_warning(tmp_path):
    text = f"""<robot name="g"><link name="base">{INERT}</link>
      <link name="a">{INERT}</link><link name="b">{INERT}</link>
      <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="jb" type="revolute"><parent link="base"/><child link="b"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/>
        <mimic joint="ja" multiplier="-1" offset="0.1"/></joint>
    </robot>"""
    parsed = urdf.read_urdf(_write(tmp_path, text))
    assert parsed.joint_names == ["ja", "jb"]
    assert parsed.mimic == {"jb": {"joint": "ja", "multiplier": -1.0, "offset": 0.1}}
    assert any("mimic" in w for w in parsed.warnings)
    from uvms_osc.inspection import format_report, inspect_description

    report = inspect_description(_write(tmp_path, text))
    assert [j["state"] for j in report["joints"]] == ["moving", "mimic"]
    assert "mimics ja x-1 + 0.1 (not enforced)" in format_report(report)


def test_zero_inertia_propeller_without_a_plugin_says_what_to_do(tmp_path):
    text = fx.uuv_vehicle(arm=False, thrusters=False)
    with pytest.raises(uvms_osc.ModelError, match=r"link 'rov/thruster_0'.*no mass.*weld it"):
        urdf.read_urdf(_write(tmp_path, text))


# --------------------------------------------------------------------------------------
# Model types and quirks
# --------------------------------------------------------------------------------------
def _fin_model(tmp_path, model_xml, extra_link=""):
    text = fx.uuv_vehicle(arm=True).replace(
        f"<type>cylinder</type><radius>{fx.ARM_RADIUS!r}</radius><length>{fx.ARM_LENGTH!r}</length>\n"
        f"          <axis>{fx.ARM_AXIS}</axis>",
        model_xml,
    )
    if extra_link:
        text = text.replace(
            "<neutrally_buoyant>1</neutrally_buoyant>",
            "<neutrally_buoyant>1</neutrally_buoyant>" + extra_link,
        )
    return urdf.read_urdf(_write(tmp_path, text))


def test_sphere_follows_hmsphere(tmp_path):
    parsed = _fin_model(tmp_path, "<type>sphere</type><radius>0.1</radius>")
    arm = parsed.spec["links"][1]
    ma = 2.0 / 3.0 * 1028.0 * math.pi * 0.1**3
    assert np.allclose(np.diag(arm["added_mass"]), [ma, ma, ma, 0, 0, 0], rtol=1e-15, atol=0)
    assert np.allclose(
        arm["damping"]["quadratic"], [0.5 * 1028.0 * 0.5 * math.pi * 0.01] * 3 + [0] * 3, rtol=1e-15
    )


def test_cylinder_axis_and_radius_from_the_box(tmp_path):
    # No radius, length or axis: the plugin takes min/max of the bounding box and the
    # longest side as the axis; <box> gives width -> x, length -> y, height -> z.
    parsed = _fin_model(
        tmp_path,
        "<type>cylinder</type>",
        "<box><width>0.1</width><length>0.3</length><height>0.1</height></box>",
    )
    arm = parsed.spec["links"][1]
    r, L = 0.1, 0.3  # min and max of the box (the plugin's radius is a full side)
    ma_len = 1028.0 * math.pi * r**2 * L
    assert np.diag(arm["added_mass"])[1] == pytest.approx(1028.0 * math.pi * r**2, rel=1e-15)  # along y
    assert np.diag(arm["added_mass"])[0] == pytest.approx(ma_len, rel=1e-15)
    assert np.diag(arm["added_mass"])[4] == 0.0  # no torque term about the axis (j)
    with pytest.raises(uvms_osc.ModelError, match=r"arm/link1.*no <radius>.*bounding box"):
        _fin_model(tmp_path, "<type>cylinder</type>")


def test_cylinder_beyond_its_table_is_refused(tmp_path):
    with pytest.raises(uvms_osc.ModelError, match=r"arm/link1.*above 7.*cdCirc"):
        _fin_model(tmp_path, "<type>cylinder</type><radius>0.01</radius><length>0.4</length><axis>i</axis>")


def test_box_drag_is_computed_but_never_applied(tmp_path):
    parsed = _fin_model(
        tmp_path, "<type>box</type><length>0.3</length><width>0.2</width><height>0.1</height>"
    )
    arm = parsed.spec["links"][1]
    assert "added_mass" not in arm and "damping" not in arm
    assert any("never applies" in w for w in parsed.warnings)


def test_spheroid_follows_hmspheroid(tmp_path):
    r, L = 0.1, 0.2
    parsed = _fin_model(tmp_path, f"<type>spheroid</type><radius>{r}</radius><length>{L}</length>")
    arm = parsed.spec["links"][1]
    e = math.sqrt(1 - (r / L) ** 2)
    ln = math.log((1 + e) / (1 - e))
    alpha = 2 * (1 - e * e) / e**3 * (0.5 * ln - e)
    beta = 1 / e**2 - (1 - e**2 / (2 * e**3)) * ln  # as HMSpheroid writes it
    bm, bp = r * r - L * L, r * r + L * L
    m44 = -0.2 * fx.ARM_MASS * bm**2 * (alpha - beta) / (2 * bm - bp * (alpha - beta))
    expected = [fx.ARM_MASS * alpha / (2 - alpha), fx.ARM_MASS * beta / (2 - beta)]
    expected = [expected[0], expected[1], expected[1], 0.0, m44, m44]
    assert np.allclose(np.diag(arm["added_mass"]), expected, rtol=1e-14, atol=0)
    # For a slender spheroid the plugin's beta goes negative: a negative added mass.
    with pytest.raises(uvms_osc.ModelError, match=r"arm/link1.*spheroid.*negative"):
        _fin_model(tmp_path, "<type>spheroid</type><radius>0.05</radius><length>0.2</length>")


def test_runtime_only_scaling_has_no_effect_and_warns(tmp_path):
    text = fx.uuv_vehicle(arm=False).replace(
        "<type>fossen</type>", "<type>fossen</type><scaling_added_mass>2.0</scaling_added_mass>"
    )
    parsed = urdf.read_urdf(_write(tmp_path, text))
    assert np.allclose(
        parsed.spec["links"][0]["added_mass"], T[:, None] * fx.HULL_MA * T[None, :], atol=1e-12
    )
    assert any("scaling_added_mass = 2 has no effect" in w for w in parsed.warnings)


# --------------------------------------------------------------------------------------
# gz-sim
# --------------------------------------------------------------------------------------
def test_gz_sim_tags_by_the_systems_code(backend, tmp_path):
    wet = backend.from_urdf(_write(tmp_path, fx.gz_vehicle(), "auv.urdf"))
    text = fx.gz_vehicle()
    dry_text = (
        text[: text.index('<plugin filename="gz-sim-hydrodynamics-system"')]
        + text[text.index("</plugin>") + 9 :]
    )
    dry = backend.from_urdf(_write(tmp_path, dry_text, "dry.urdf"))
    Ma = np.zeros((6, 6))
    lin = np.zeros(6)
    quad = np.zeros(6)
    for tag, v in fx.GZ_TAGS.items():
        if "Dot" in tag:
            Ma["xyzkmn".index(tag[0]), "UVWPQR".index(tag[4])] = v
        elif "abs" in tag:
            quad["xyzkmn".index(tag[0])] = v
        else:
            lin["xyzkmn".index(tag[0])] = v
    rng = np.random.default_rng(5)
    xi, zeta = _state(rng, 0)
    M_A = wet.mass_matrix(xi) - dry.mass_matrix(xi)
    a = rng.normal(size=6)
    # gz-sim >= 7: the force is -(-Ma a) = +Ma a, with Fossen's negative X_udot.
    assert rel_close(-M_A @ a, Ma @ a, 1e-12)
    nu = zeta[:6]
    # buildDampingMatrix: Dmat = -lin - quadAbs |v|; the force is -Dmat v.
    force = (lin + quad * np.abs(nu)) * nu
    assert rel_close(wet.damping_forces(xi, zeta), -force)
    # Coriolis: we keep Fossen's Kirchhoff form with the full M_A = -Ma.
    A = -Ma
    h = A @ nu
    # Fossen (2011) eq. 6.43: C_A(nu) nu = [-S(h1) w; -S(h1) v - S(h2) w], h = M_A nu
    fossen = np.concatenate([-np.cross(h[:3], nu[3:]), -np.cross(h[:3], nu[:3]) - np.cross(h[3:], nu[3:])])
    assert rel_close(wet.coriolis_forces(xi, zeta) - dry.coriolis_forces(xi, zeta), fossen)
    # Thruster: along the joint axis turned by the joint's rpy, at the joint origin.
    B = wet.thruster_matrix(xi)
    axis = rpy_test([0.0, 0.0, math.pi]) @ np.array([1.0, 0.0, 0.0])
    pos = np.array([-1.2, 0.0, 0.0])
    assert rel_close(B[:, 0], np.concatenate([axis, np.cross(pos, axis)]), 1e-12)
    lower, upper = wet.actuator_limits
    assert (lower[0], upper[0]) == (-40.0, 60.0)


def test_gz_sim_coriolis_has_the_opposite_sign_of_fossens(tmp_path):
    """gz-sim's buildCoriolisMatrix (main, 2026, after its C(0,5) and C(5,0) fixes) applies
    ``+C_A(v) v`` where Fossen's equation of motion applies ``-C_A(v) v``; it also keeps only
    the diagonal of the added mass. We keep Fossen's (docs/urdf.md); this test pins the
    difference on a diagonal added mass, so that the doc's claim stays true."""
    diag = {
        k: v for k, v in fx.GZ_TAGS.items() if not ("Dot" in k and k[0] != "xyzkmn"["UVWPQR".index(k[4])])
    }
    text = fx.gz_vehicle()
    for k in fx.GZ_TAGS:
        if k not in diag:
            text = text.replace(f"      <{k}>{fx.GZ_TAGS[k]!r}</{k}>\n", "")
    parsed = urdf.read_urdf(_write(tmp_path, text, "auv.urdf"))
    model = uvms_osc.reference.Model.from_dict(parsed.spec)
    dry_spec = dict(parsed.spec)
    dry_spec["links"] = [dict(parsed.spec["links"][0])]
    dry_spec["links"][0].pop("added_mass")
    dry = uvms_osc.reference.Model.from_dict(dry_spec)
    Ma = np.diag([diag[k] for k in ("xDotU", "yDotV", "zDotW", "kDotP", "mDotQ", "nDotR")])
    rng = np.random.default_rng(6)
    xi, zeta = _state(rng, 0)
    s = zeta[:6]
    C = np.zeros((6, 6))
    C[0, 4] = -Ma[2, 2] * s[2]
    C[0, 5] = Ma[1, 1] * s[1]
    C[1, 3] = Ma[2, 2] * s[2]
    C[1, 5] = -Ma[0, 0] * s[0]
    C[2, 3] = -Ma[1, 1] * s[1]
    C[2, 4] = Ma[0, 0] * s[0]
    C[3, 1] = -Ma[2, 2] * s[2]
    C[3, 2] = Ma[1, 1] * s[1]
    C[3, 4] = -Ma[5, 5] * s[5]
    C[3, 5] = Ma[4, 4] * s[4]
    C[4, 0] = Ma[2, 2] * s[2]
    C[4, 2] = -Ma[0, 0] * s[0]
    C[4, 3] = Ma[5, 5] * s[5]
    C[4, 5] = -Ma[3, 3] * s[3]
    C[5, 0] = -Ma[1, 1] * s[1]
    C[5, 1] = Ma[0, 0] * s[0]
    C[5, 3] = -Ma[4, 4] * s[4]
    C[5, 4] = Ma[3, 3] * s[3]
    force = C @ s  # the system adds -(-Cmat s) to the wrench it negates: +Cmat s
    ours = model.coriolis_forces(xi, zeta) - dry.coriolis_forces(xi, zeta)  # C_A nu, left-hand side
    assert rel_close(ours, force, 1e-12)  # gz-sim's applied force is +C_A nu: Fossen's is -C_A nu
    assert not rel_close(ours, -force, 1e-3)


@pytest.mark.parametrize(
    "tag, value, match",
    [
        ("xDotU", 5.0, r"ign-gazebo 6.*negate"),
        ("xUU", -1.0, r"<xUU>.*xUabsU"),
        ("xV", -1.0, r"linear cross terms"),
        ("xU", 2.0, r"must be negative"),
        ("xFoo", 1.0, r"<xFoo>: not a tag"),
    ],
)
def test_gz_sim_bad_tags(tag, value, match, tmp_path):
    text = fx.gz_vehicle()
    if tag in fx.GZ_TAGS:
        text = text.replace(f"<{tag}>{fx.GZ_TAGS[tag]!r}</{tag}>", f"<{tag}>{value!r}</{tag}>")
    else:
        text = text.replace(
            "<link_name>base_link</link_name>", f"<link_name>base_link</link_name><{tag}>{value}</{tag}>"
        )
    with pytest.raises(uvms_osc.ModelError, match=match):
        urdf.read_urdf(_write(tmp_path, text, "auv.urdf"))


# --------------------------------------------------------------------------------------
# xacro
# --------------------------------------------------------------------------------------
XACRO_MAIN = """<?xml version="1.0"?>
<robot name="rov" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="namespace" default="rov"/>
  <xacro:property name="ns" value="$(arg namespace)"/>
  <xacro:include filename="$(find my_parts)/parts.xacro"/>
  <link name="${ns}/base_link">
    <inertial><mass value="100"/><inertia ixx="10" iyy="10" izz="10"/></inertial>
  </link>
  <xacro:arm_link parent="${ns}/base_link" name="arm">
    <origin xyz="1.5 0 -0.5" rpy="0 0 0"/>
  </xacro:arm_link>
</robot>
"""
XACRO_PARTS = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="arm_link" params="parent name *origin">
    <link name="${name}"><inertial><mass value="2"/><inertia ixx="0.1" iyy="0.1" izz="0.1"/></inertial></link>
    <joint name="${name}_joint" type="revolute">
      <parent link="${parent}"/><child link="${name}"/>
      <INSERT name="origin"/>
      <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
    </joint>
  </xacro:macro>
</robot>
"""


@pytest.mark.parametrize("tag", ["xacro:insert_block", "insert_block"])
def test_xacro_with_find_and_args(tag, backend, tmp_path):
    pytest.importorskip("xacro")
    pkg = tmp_path / "src" / "my_parts"
    pkg.mkdir(parents=True)
    (pkg / "parts.xacro").write_text(XACRO_PARTS.replace("INSERT", tag))
    main = _write(tmp_path, XACRO_MAIN, "rov.urdf.xacro")
    parsed = urdf.read_urdf(main, xacro_args={"namespace": "alpha"}, packages={"my_parts": pkg})
    assert parsed.spec["links"][0]["name"] == "alpha/base_link"
    # the arm's mount origin arrived: a misplaced block would put it at the vehicle's origin
    assert parsed.spec["links"][1]["joint"]["xyz"] == [1.5, 0.0, -0.5]
    if tag == "insert_block":
        assert any("<insert_block> without the xacro: prefix" in w for w in parsed.warnings)
    model = backend.from_urdf(main, xacro_args={"namespace": "alpha"}, packages={"my_parts": pkg})
    assert model.nv == 7


def test_xacro_find_from_ros_package_path_and_missing_package(tmp_path, monkeypatch):
    pytest.importorskip("xacro")
    pkg = tmp_path / "ws" / "anything"
    pkg.mkdir(parents=True)
    (pkg / "package.xml").write_text("<package><name>my_parts</name></package>")
    (pkg / "parts.xacro").write_text(XACRO_PARTS.replace("INSERT", "xacro:insert_block"))
    main = _write(tmp_path, XACRO_MAIN, "rov.xacro")
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ws"))
    assert urdf.read_urdf(main).spec["links"][1]["name"] == "arm"
    monkeypatch.setenv("ROS_PACKAGE_PATH", "")
    monkeypatch.setenv("AMENT_PREFIX_PATH", "")
    with pytest.raises(uvms_osc.ModelError, match=r"\$\(find my_parts\): package 'my_parts' not found"):
        urdf.read_urdf(main)


def test_xacro_missing_extra_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "xacro", None)
    with pytest.raises(uvms_osc.ModelError, match=r"pip install 'uvms-osc\[urdf\]'"):
        urdf.read_urdf(_write(tmp_path, XACRO_MAIN, "rov.xacro"))


# --------------------------------------------------------------------------------------
# uvms-osc inspect
# --------------------------------------------------------------------------------------
def test_inspect_json_and_text(tmp_path, capsys):
    import json

    from uvms_osc.cli import main

    path = _write(tmp_path, fx.uuv_vehicle(arm=True))
    assert main(["inspect", str(path), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert [t["name"] for t in r["thrusters"]] == ["thruster_0", "thruster_1", "thruster_2", "thruster_3"]
    assert r["thrusters"][3]["time_constant"] == 0.0 and r["thrusters"][0]["time_constant"] == 0.05
    assert {j["name"] for j in r["joints"] if j["state"] == "locked"} == {"rov/dvl_joint", "rov/camera_joint"}
    assert {j["name"] for j in r["joints"] if j["state"] == "moving"} == {"arm/joint1"}
    mass = fx.HULL_MASS + fx.DVL_MASS + fx.PROP_MASS + fx.ARM_MASS
    assert r["weight"] == pytest.approx(mass * G, rel=1e-12)
    assert r["buoyancy"] == pytest.approx((fx.HULL_VOLUME * fx.RHO + fx.ARM_MASS) * G, rel=1e-12)
    model = uvms_osc.Model.from_urdf(path)
    xi = np.zeros(model.nq)
    xi[3] = 1.0
    assert r["cond_M_at_rest"] == pytest.approx(np.linalg.cond(model.mass_matrix(xi)), rel=1e-9)
    assert r["links"][0]["hydrodynamics"]["rov/base_link"]["added_mass"] == "uuv_simulator"
    assert set(r["ode_offsets"]) == {"rov/base_link", "arm/link1"}
    assert main(["inspect", str(path)]) == 0
    text = capsys.readouterr().out
    assert "rov/dvl_joint (locked" in text and "cond(M) at rest" in text and "ODE's reading" in text


def test_inspect_gz_and_mimic_and_errors(tmp_path, capsys):
    from uvms_osc.cli import main

    assert main(["inspect", str(_write(tmp_path, fx.gz_vehicle(), "auv.urdf"))]) == 0
    text = capsys.readouterr().out
    assert "propeller_joint (propeller" in text and "[-40, 60] N" in text and "gz_sim" in text
    bad = _write(
        tmp_path, "<robot name='r'><link name='a'/><joint name='j' type='prismatic'/></robot>", "bad.urdf"
    )
    assert main(["inspect", str(bad)]) == 2
    assert "uvms-osc: error:" in capsys.readouterr().err
