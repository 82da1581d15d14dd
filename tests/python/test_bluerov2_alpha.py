"""The shipped BlueROV2 Heavy + Reach Alpha 5-class vehicle, against its sources by hand."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import uvms_osc
from helpers import assert_same_numbers
from uvms_osc import reference, urdf
from uvms_osc.vehicles import bluerov2_alpha as b

G = 9.82
RHO = 1000.0
ARM_MASSES = {"arm_base": 0.341, "shoulder": 0.194, "upper_arm": 0.429, "elbow": 0.115, "wrist": 0.333}
JAW = 0.05
FOAM = 2 * 0.12


def test_eelume_alias():
    import uvms_osc.vehicles.eelume as aliased

    from uvms_osc import vehicles

    assert aliased is uvms_osc.eelume and vehicles.eelume is uvms_osc.eelume


def test_shipped_sidecar_is_the_nominal_one():
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    with open(b.hydrodynamics_path(), encoding="utf-8") as fh:
        shipped = fh.read()
    generated = b.sidecar_toml(b.NOMINAL)
    # the comments and key order are the generator's, line for line
    strip = [line.split("=")[0] for line in shipped.splitlines()]
    assert strip == [line.split("=")[0] for line in generated.splitlines()]
    assert_same_numbers(tomllib.loads(shipped), tomllib.loads(generated))


def test_ulp_comparison_fails_on_a_real_difference():
    with pytest.raises(AssertionError):
        assert_same_numbers({"a": [0.00026]}, {"a": [0.00026 * (1 + 1e-12)]})
    assert_same_numbers({"a": [0.00026]}, {"a": [0.00026000000000000003]})


def test_structure_and_masses():
    parsed = b.read()
    spec = parsed.spec
    assert [link["name"] for link in spec["links"]] == [
        "base_link",
        "shoulder",
        "upper_arm",
        "elbow",
        "wrist",
    ]
    assert parsed.joint_names == list(b.JOINT_NAMES)
    assert parsed.merged == {
        "foam_port": "base_link",
        "foam_starboard": "base_link",
        "arm_base": "base_link",
        "gripper": "wrist",
        "end_effector": "wrist",
    }
    masses = [link["mass"] for link in spec["links"]]
    assert masses[0] == pytest.approx(13.5 + FOAM + 0.341, abs=1e-12)
    assert masses[4] == pytest.approx(0.333 + JAW, abs=1e-12)
    assert sum(masses) == pytest.approx(13.5 + FOAM + sum(ARM_MASSES.values()) + JAW, abs=1e-12)
    volume = sum(link["volume"] for link in spec["links"])
    assert volume == pytest.approx(
        0.0134 + 2 * 0.0006 + (0.202 + 0.018 + 0.203 + 0.025 + 0.115 + 0.02) * 1e-3
    )
    # Close to neutral with the trim foam: weight minus buoyancy under 0.5 N.
    assert abs(sum(masses) - RHO * volume) * G < 0.5
    assert spec["gravity"] == [0.0, 0.0, G] and spec["fluid_density"] == RHO
    assert parsed.joint_limits["arm_wrist"]["effort"] == 0.6
    assert parsed.thruster_limits == [(-40.0, 40.0)] * 8


def test_vehicle_rows_by_hand():
    """With the arm's hydrodynamics and masses removed, the base block of M and the base
    damping are Table A1's numbers exactly."""
    side = b.sidecar()
    side["links"] = {"base_link": side["links"]["base_link"]}
    text = open(b.urdf_path(), encoding="utf-8").read()
    vehicle_only = text.split('<link name="foam_port">')[0] + "</robot>"
    model = uvms_osc.Model.from_dict(urdf.parse_urdf(vehicle_only, side).spec)
    xi = np.array([0, 0, 0, 1.0, 0, 0, 0])
    M = model.mass_matrix(xi)
    expected = np.diag([13.5, 13.5, 13.5, 0.26, 0.23, 0.37]) + np.diag(
        [6.36, 7.12, 18.68, 0.189, 0.135, 0.222]
    )
    assert np.allclose(M, expected, atol=1e-13, rtol=0)
    nu = np.array([0.2, -0.1, 0.3, 0.1, -0.2, 0.3])
    lin = np.array([13.7, 0, 33.0, 0, 0.8, 0])
    quad = np.array([141.0, 217.0, 190.0, 1.19, 0.47, 1.5])
    assert np.allclose(model.damping_forces(xi, nu), lin * nu + quad * np.abs(nu) * nu, atol=1e-12, rtol=0)
    # Restoring at level trim: W - B along z, and the CoB 0.01 m above gives no moment level.
    g = model.restoring_forces(xi)
    assert g[2] == pytest.approx(-(13.5 * G - RHO * 0.0134 * G), abs=1e-12)
    # Rolled by 0.1 rad: the righting moment of a CoB 0.01 m above the CoG, B r sin(phi).
    phi = 0.1
    g = model.restoring_forces(np.array([0, 0, 0, np.cos(phi / 2), np.sin(phi / 2), 0, 0]))
    assert g[3] == pytest.approx(RHO * 0.0134 * G * 0.01 * np.sin(phi), abs=1e-12)


def test_thrusters_match_the_allocation_matrix():
    """Yaw, roll and pitch arms of von Benzon et al.'s thrust allocation matrix."""
    model = b.model()
    xi, _ = b.initial_state()
    B = model.thruster_matrix(xi)[:6]
    s = np.sqrt(0.5)
    assert np.allclose(B[0, :4], [s, s, -s, -s]) and np.allclose(B[1, :4], [-s, s, -s, s])
    assert np.allclose(B[5, :4], [-0.1888, 0.1888, 0.1888, -0.1888], atol=1e-4)
    assert np.allclose(B[2, 4:], -1.0)
    assert np.allclose(B[3, 4:], [0.218, 0.218, -0.218, -0.218], atol=1e-12)
    assert np.allclose(B[4, 4:], [0.12, -0.12, 0.12, -0.12], atol=1e-12)
    assert np.linalg.matrix_rank(B) == 6  # fully actuated
    assert np.allclose(model.thruster_matrix(xi)[6:], 0.0)


def test_perturbed_scales_only_the_hydrodynamics():
    nom, per = b.spec(b.NOMINAL), b.spec(b.PERTURBED)
    for a, c in zip(nom["links"], per["links"]):
        assert a["mass"] == c["mass"] and a["volume"] == c["volume"] and a["inertia"] == c["inertia"]
    base_n, base_p = np.array(nom["links"][0]["added_mass"]), np.array(per["links"][0]["added_mass"])
    # The translational added mass of the base (the vehicle's and the arm base's, merged
    # at the base origin: the translational block is moved unchanged) is scaled by the
    # factor of its degree of freedom; the rotational block also collects the arm base's
    # translational terms through the lever arm, so no single ratio holds there.
    ratio = np.diag(base_p)[:3] / np.diag(base_n)[:3]
    assert np.allclose(ratio, b.PERTURBED.added_mass[:3], rtol=1e-12, atol=0)
    lin_n = np.array(nom["links"][0]["damping"]["linear"])
    lin_p = np.array(per["links"][0]["damping"]["linear"])
    assert np.allclose(lin_p, lin_n * np.array(b.PERTURBED.linear_damping))
    quad_n = np.array(nom["links"][2]["damping"]["quadratic"])
    quad_p = np.array(per["links"][2]["damping"]["quadratic"])
    assert np.allclose(quad_p, quad_n * np.array(b.PERTURBED.quadratic_damping))
    for link in per["links"]:
        if "added_mass" in link:
            assert np.linalg.eigvalsh(np.array(link["added_mass"]))[0] > -1e-12


def test_point_drag_rotational_coefficients_by_hand():
    """Upper arm: K's drag (0.3, 1.6, 1.6) rho at the CoB (0.073, 0, -0.002). A pitch rate q
    moves the CoB at q x r: along z by 0.073 q (and x by 0.002 q), so the moment is
    c_z 0.073^3 q|q| + c_x 0.002^3 q|q|."""
    quad = np.array(b.spec()["links"][2]["damping"]["quadratic"])
    c = np.array([0.3, 1.6, 1.6]) * RHO
    assert np.allclose(quad[:3], c)
    assert quad[4] == pytest.approx(c[2] * 0.073**3 + c[0] * 0.002**3, rel=1e-12)
    assert quad[5] == pytest.approx(c[1] * 0.073**3, rel=1e-12)
    assert quad[3] == pytest.approx(c[1] * 0.002**3, rel=1e-12)


def test_the_files_load_with_from_urdf_on_both_backends():
    xi, zeta = b.initial_state()
    zeta = np.linspace(-0.3, 0.3, 10)
    core = uvms_osc.Model.from_urdf(b.urdf_path(), b.hydrodynamics_path())
    ref = reference.Model.from_urdf(b.urdf_path(), b.hydrodynamics_path())
    built = b.model()
    for m in (core, ref):
        assert np.allclose(m.mass_matrix(xi), built.mass_matrix(xi), atol=1e-12, rtol=0)
        assert np.allclose(m.bias_forces(xi, zeta), built.bias_forces(xi, zeta), atol=1e-10, rtol=0)


def test_geometry_reach():
    """The jaw tip: 0.41 m from the shoulder axis with the arm straight; the stowed pose
    is 0.289 m behind and 0.079 m below it."""
    model = b.model()
    xi, _ = b.initial_state()
    shoulder = model.frame_pose(xi, "upper_arm")[0]
    assert np.allclose(shoulder, [0.21 + 0.020, 0.0, 0.12 + 0.046], atol=1e-15)
    tip = model.frame_pose(xi, "end_effector")[0]
    assert np.allclose(tip - shoulder, [-0.289, 0.0, 0.079], atol=1e-3)
    straight = xi.copy()
    straight[7:] = 0.0
    assert np.allclose(model.frame_pose(straight, "end_effector")[0] - shoulder, [0.41, 0, 0], atol=1e-15)


def test_rigid_urdf_vs_pinocchio():
    """Pinocchio's own URDF parser on the shipped file (rigid part, its fixed joints merged
    by Pinocchio) against our dry from_urdf."""
    text = open(b.urdf_path(), encoding="utf-8").read()
    parsed = urdf.parse_urdf(text)
    ours = uvms_osc.Model.from_dict(parsed.spec)
    pm = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
    pm.gravity = pin.Motion(np.array(parsed.spec["gravity"]), np.zeros(3))
    assert [pm.names[i] for i in range(2, pm.njoints)] == parsed.joint_names
    pd = pm.createData()
    rng = np.random.default_rng(5)
    for _ in range(3):
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        xi = np.concatenate([rng.normal(size=3), quat, rng.uniform(-2, 2, 4)])
        zeta = rng.normal(size=10)
        q = np.concatenate([xi[:3], quat[1:], quat[:1], xi[7:]])
        M = pin.crba(pm, pd, q)
        M = np.triu(M) + np.triu(M, 1).T
        assert np.max(np.abs(ours.mass_matrix(xi) - M)) < 1e-12
        assert np.max(np.abs(ours.bias_forces(xi, zeta) - pin.rnea(pm, pd, q, zeta, np.zeros(10)))) < 1e-10
