"""URDF hydrodynamics (UUV Simulator block, sidecar) against hand-computed values, and the
errors of every unsupported URDF feature."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import uvms_osc
from uvms_osc import reference, urdf

# A 6x6 added mass with couplings (positive definite), row-major as UUV Simulator wants it.
M_A_BASE = np.array(
    [
        [6.0, 0.0, 0.3, 0.0, 0.2, 0.0],
        [0.0, 7.0, 0.0, -0.1, 0.0, 0.0],
        [0.3, 0.0, 18.0, 0.0, 0.0, 0.0],
        [0.0, -0.1, 0.0, 0.2, 0.0, 0.0],
        [0.2, 0.0, 0.0, 0.0, 0.15, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.25],
    ]
)
UUV_LIN = np.array([-5.0, -6.0, -7.0, -0.5, -0.6, -0.7])  # UUV's sign: negative
UUV_QUAD = np.array([-50.0, -60.0, -70.0, -5.0, -6.0, -7.0])


def _nums(a) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(a))


def uuv_urdf(
    base_extra: str = "", fin_model: str = "<type>fossen</type><added_mass>{fin}</added_mass>"
) -> str:
    fin = _nums(np.diag([0.1, 0.2, 0.3, 0.01, 0.02, 0.05]).ravel())
    return f"""<?xml version="1.0"?>
<robot name="rov">
  <link name="base_link">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="10"/>
      <inertia ixx="0.5" ixy="0" ixz="0" iyy="0.6" iyz="0" izz="0.7"/></inertial>
  </link>
  <link name="fin">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.02"/></inertial>
  </link>
  <joint name="fin_joint" type="revolute">
    <parent link="base_link"/><child link="fin"/><origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>
    <limit effort="5" lower="-1" upper="1" velocity="2"/>
  </joint>
  <gazebo>
    <plugin name="uuv_plugin" filename="libuuv_underwater_object_ros_plugin.so">
      <fluid_density>1028.0</fluid_density>
      <flow_velocity_topic>hydrodynamics/current_velocity</flow_velocity_topic>
      <debug>0</debug>
      <link name="base_link">
        <neutrally_buoyant>0</neutrally_buoyant>
        <volume>0.0102</volume>
        <box><width>0.3</width><length>0.4</length><height>0.2</height></box>
        <center_of_buoyancy>0 0 0.02</center_of_buoyancy>
        <hydrodynamic_model>
          <type>fossen</type>
          <added_mass>{_nums(M_A_BASE.ravel())}</added_mass>
          <linear_damping>{_nums(UUV_LIN)}</linear_damping>
          <quadratic_damping>{_nums(UUV_QUAD)}</quadratic_damping>
          {base_extra}
        </hydrodynamic_model>
      </link>
      <link name="fin">
        <neutrally_buoyant>1</neutrally_buoyant>
        <hydrodynamic_model>{fin_model.format(fin=fin)}</hydrodynamic_model>
      </link>
    </plugin>
  </gazebo>
</robot>
"""


def _write(tmp_path, text, name="robot.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_uuv_block_shows_up_in_M_D_and_g_as_documented(backend, tmp_path):
    path = _write(tmp_path, uuv_urdf())
    wet = backend.from_urdf(path)
    parsed = urdf.read_urdf(path)
    assert parsed.hydrodynamics_source == "uuv_simulator"
    assert parsed.joint_limits["fin_joint"] == {"effort": 5.0, "lower": -1.0, "upper": 1.0, "velocity": 2.0}
    dry = backend.from_urdf(_write(tmp_path, uuv_urdf().split("<gazebo>")[0] + "</robot>", "dry.urdf"))
    xi = np.concatenate([[0.1, -0.2, 0.3], [1.0, 0.0, 0.0, 0.0], [0.0]])

    # Added mass, by hand: the base's M_A as given, plus the fin's at (0.3, 0, 0):
    # X^T M_A X with X = [[I, -S(p)], [0, I]] (fin velocity from the base's), and N_rdot in
    # the joint's diagonal entry.
    fin = np.diag([0.1, 0.2, 0.3, 0.01, 0.02, 0.05])
    p = np.array([0.3, 0.0, 0.0])
    Sp = np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
    X = np.block([[np.eye(3), -Sp], [np.zeros((3, 3)), np.eye(3)]])
    # The plugin's 36 numbers act in axes with y and z flipped (HydrodynamicModel.cc, ToNED and
    # FromNED), so in link axes the base's added mass is T M_A T, T = diag(1, -1, -1, 1, -1, -1):
    # the surge-heave coupling 0.3 becomes -0.3.
    T = np.diag([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])
    dM = wet.mass_matrix(xi) - dry.mass_matrix(xi)
    assert np.allclose(dM[:6, :6], T @ M_A_BASE @ T + X.T @ fin @ X, atol=1e-12, rtol=0)
    assert dM[0, 2] == pytest.approx(-0.3, abs=1e-12)
    assert dM[6, 6] == pytest.approx(0.05, abs=1e-13)
    assert np.allclose(dM[:6, 6], (X.T @ fin)[:, 5], atol=1e-13, rtol=0)
    # The fin's own joint inertia: I_zz + N_rdot.
    assert wet.mass_matrix(xi)[6, 6] == pytest.approx(0.02 + 0.05, abs=1e-13)

    # Damping, by hand: UUV's force is (lin + quad |v|) v with negative coefficients,
    # ours D(nu) nu = (-lin) nu + (-quad) |nu| nu, a force *opposing* the motion.
    nu = np.array([0.1, -0.2, 0.3, 0.01, -0.02, 0.03])
    zeta = np.concatenate([nu, [0.0]])
    expected = -UUV_LIN * nu - UUV_QUAD * np.abs(nu) * nu
    D = wet.damping_forces(xi, zeta)
    assert np.allclose(D[:6], expected, atol=1e-13, rtol=0)
    assert D[6] == 0.0  # the fin has no damping
    assert np.all(D[:6] * nu > 0)  # dissipative: D zeta . zeta > 0

    # Restoring, by hand, z-up world: weight 11 g down; buoyancy rho (V + m_fin/rho) g up
    # (the fin is neutrally buoyant).
    g = 9.81
    buoyancy = 1028.0 * 0.0102 * g + 1.0 * g
    assert wet.restoring_forces(xi)[2] == pytest.approx(11.0 * g - buoyancy, abs=1e-12)
    assert dry.restoring_forces(xi)[2] == pytest.approx(11.0 * g, abs=1e-12)


@pytest.mark.parametrize(
    "extra, fin_model, match",
    [
        (
            "",
            "<type>ellipsoid</type><radius>0.1</radius>",
            r"uuv plugin link 'fin'.*'ellipsoid' is not a UUV",
        ),
        ("", "<type>fossen</type><added_mass>1 2 3 4 5 6</added_mass>", r"'fin'.*added_mass.*exactly 36"),
        (
            "<linear_damping_forward_speed>1 2 3 4 5 6</linear_damping_forward_speed>",
            None,
            r"'base_link'.*linear_damping_forward_speed",
        ),
        ("<bogus>1</bogus>", None, r"'base_link'.*bogus"),
    ],
)
def test_uuv_unsupported(extra, fin_model, match, tmp_path):
    kwargs = {"base_extra": extra}
    if fin_model is not None:
        kwargs["fin_model"] = fin_model
    with pytest.raises(uvms_osc.ModelError, match=match):
        uvms_osc.Model.from_urdf(_write(tmp_path, uuv_urdf(**kwargs)))


def test_uuv_sign_mistakes_are_caught(tmp_path):
    text = uuv_urdf().replace(_nums(UUV_LIN), _nums(-UUV_LIN))
    with pytest.raises(uvms_osc.ModelError, match=r"'base_link'.*linear_damping.*negative"):
        uvms_osc.Model.from_urdf(_write(tmp_path, text))
    text = uuv_urdf().replace(_nums(M_A_BASE.ravel()), _nums(-M_A_BASE.ravel()))
    with pytest.raises(uvms_osc.ModelError, match=r"'base_link'.*added_mass.*negate"):
        uvms_osc.Model.from_urdf(_write(tmp_path, text))


# --------------------------------------------------------------------------------------
# The sidecar
# --------------------------------------------------------------------------------------
ARM = """<robot name="arm">
  <link name="base"><inertial><mass value="2"/><inertia ixx="0.1" iyy="0.1" izz="0.1"/></inertial></link>
  <link name="arm"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.02"/></inertial></link>
  <link name="gripper"/>
  <joint name="j1" type="continuous"><parent link="base"/><child link="arm"/>
    <origin xyz="0.2 0 0" rpy="0 0 0.5"/><axis xyz="0 1 0"/></joint>
  <joint name="tool" type="fixed"><parent link="arm"/><child link="gripper"/>
    <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/></joint>
</robot>"""


def test_sidecar_diagonal_added_mass_thruster_on_a_merged_link(tmp_path):
    side = {
        "fluid_density": 1025.0,
        "gravity": [0.0, 0.0, 9.81],
        "links": {
            "base": {"volume": 0.002, "cob": [0, 0, -0.01], "added_mass": [1, 2, 3, 0.1, 0.2, 0.3]},
            "arm": {"damping": {"linear": [1, 1, 1, 0, 0, 0], "quadratic": [2, 2, 2, 0, 0, 0]}},
        },
        "thrusters": [{"link": "gripper", "xyz": [0, 0, 0.05], "direction": [0, 0, 1], "limits": [-10, 20]}],
    }
    parsed = urdf.parse_urdf(ARM, side)
    spec = parsed.spec
    assert spec["fluid_density"] == 1025.0 and spec["gravity"] == [0.0, 0.0, 9.81]
    assert np.array_equal(np.array(spec["links"][0]["added_mass"]), np.diag([1, 2, 3, 0.1, 0.2, 0.3]))
    assert parsed.thruster_limits == [(-10.0, 20.0)]
    # The gripper is rotated by +90 deg about y at (0.25, 0, 0): its z is the arm's x, and the
    # point (0, 0, 0.05) of the gripper is (0.25 + 0.05, 0, 0) in the arm.
    t = spec["thrusters"][0]
    assert t["link"] == "arm"
    assert np.allclose(t["xyz"], [0.30, 0.0, 0.0], atol=1e-15)
    assert np.allclose(t["direction"], [1.0, 0.0, 0.0], atol=1e-15)
    model = uvms_osc.Model.from_dict(spec)
    assert "gripper" in model.frame_names
    assert parsed.merged == {"gripper": "arm"}


def test_links_without_hydrodynamics_are_dry():
    spec = urdf.parse_urdf(ARM).spec
    for link in spec["links"]:
        assert link["volume"] == 0.0 and "added_mass" not in link and "damping" not in link
    assert spec["gravity"] == list(urdf.DEFAULT_GRAVITY) and spec["thrusters"] == []


# --------------------------------------------------------------------------------------
# Unsupported features: ModelError naming the joint or link
# --------------------------------------------------------------------------------------
INERT = '<inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1"/></inertial>'


def robot(body: str) -> str:
    return f'<robot name="r"><link name="base">{INERT}</link>{body}</robot>'


def link(name, inertial=INERT):
    return f'<link name="{name}">{inertial}</link>'


def joint(name, parent, child, jtype="revolute", extra=""):
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<axis xyz="0 0 1"/>{extra}</joint>'
    )


BAD = {
    "prismatic": (robot(link("a") + joint("slide", "base", "a", "prismatic")), r"joint 'slide'.*'prismatic'"),
    "planar": (robot(link("a") + joint("plane", "base", "a", "planar")), r"joint 'plane'.*'planar'"),
    "floating": (
        f'<robot name="r"><link name="world"/><link name="base">{INERT}</link>'
        + joint("float", "world", "base", "floating")
        + "</robot>",
        r"joint 'float'.*'floating'.*floating base",
    ),
    "unknown type": (robot(link("a") + joint("j", "base", "a", "screw")), r"joint 'j'.*unknown type 'screw'"),
    "second root": (robot(link("other")), r"2 root links \('base', 'other'\)"),
    "closed chain": (
        robot(
            link("a") + link("b") + link("c") + joint("ja", "base", "a") + joint("jb", "base", "b")
        ).replace("</robot>", joint("jc1", "a", "c") + joint("jc2", "b", "c") + "</robot>"),
        r"joint 'jc2'.*link 'c'.*child of joint 'jc1'.*kinematic loop",
    ),
    "detached loop": (
        robot(link("a") + link("b") + joint("ab", "a", "b") + joint("ba", "b", "a")),
        r"link 'a'.*not connected.*kinematic loop",
    ),
    "missing parent": (
        robot(link("a") + joint("j", "ghost", "a")),
        r"joint 'j': parent link 'ghost' is not defined",
    ),
    "missing child": (robot(joint("j", "base", "ghost")), r"joint 'j': child link 'ghost' is not defined"),
    "mimic of a missing joint": (
        robot(link("a") + joint("j", "base", "a", extra='<mimic joint="k"/>')),
        r"joint 'j'.mimic: no joint 'k'",
    ),
    "massless moving link": (robot(link("a", "") + joint("j", "base", "a")), r"link 'a'.*no mass.*weld it"),
    "unprefixed xacro tag": (
        robot(link("a") + joint("j", "base", "a").replace("<axis", '<insert_block name="origin"/><axis')),
        r"<insert_block> is a xacro tag without the xacro: prefix",
    ),
    "bad inertia": (
        robot(
            link("a", '<inertial><mass value="1"/><inertia ixx="1" iyy="0.1" izz="0.1"/></inertial>')
        ).replace("</robot>", joint("j", "base", "a") + "</robot>"),
        r"link 'a'.*triangle inequality",
    ),
    "zero axis": (
        robot(link("a") + joint("j", "base", "a").replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>')),
        r"joint 'j': axis has zero length",
    ),
    "xacro element": (
        '<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:property name="m" value="1"/>'
        f'<link name="base">{INERT}</link></robot>',
        r"xacro.*run xacro first",
    ),
    "xacro prefix undeclared": (
        f'<robot name="r"><xacro:macro name="m"/><link name="base">{INERT}</link></robot>',
        r"xacro.*run xacro first",
    ),
    "xacro expression": (
        '<robot name="r"><link name="base"><inertial><mass value="${m}"/></inertial></link></robot>',
        r"link 'base'.*xacro",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_unsupported_urdf_raises_model_error_naming_where(backend, case, tmp_path):
    text, match = BAD[case]
    path = _write(tmp_path, text)
    with pytest.raises(uvms_osc.ModelError, match=match):
        backend.from_urdf(path)


def test_xacro_file_without_the_extra_names_the_pip_line(tmp_path, monkeypatch):
    path = _write(tmp_path, robot(""), "robot.urdf.xacro")
    monkeypatch.setitem(sys.modules, "xacro", None)  # as if the optional package were absent
    with pytest.raises(
        uvms_osc.ModelError,
        match=r"robot\.urdf\.xacro: xacro files need the optional xacro package: pip install",
    ):
        uvms_osc.Model.from_urdf(path)


@pytest.mark.parametrize(
    "side, match",
    [
        ({"links": {"ghost": {"volume": 0.1}}}, r"links\.ghost: no link 'ghost' in the URDF"),
        ({"links": {"arm": {"mass": 1.0}}}, r"links\.arm\.mass: unknown field"),
        ({"links": {"arm": {"damping": {"linear": [-1, 0, 0, 0, 0, 0]}}}}, r"links\.arm\.damping\.linear"),
        (
            {"thrusters": [{"link": "ghost", "direction": [1, 0, 0]}]},
            r"thrusters\[0\]\.link: no link 'ghost'",
        ),
        ({"wind": 3}, r"hydrodynamics\.wind: unknown field"),
        # found by the fuzzer: a key with a newline made the message unreadable
        # ("hydrodynamics.\n: unknown field"); a key that is not a bare key is quoted
        ({"\n": 3}, r'^hydrodynamics\."\\n": unknown field'),
        ({"links": {"a b": {"volume": 0.1}}}, r'^hydrodynamics\.links\."a b": no link'),
        # found by the fuzzer (tests/python/fuzz): a ragged added mass reached numpy's own
        # ValueError, which named no path
        ({"links": {"arm": {"added_mass": [[1.0] * 6, [1.0]]}}}, r"links\.arm\.added_mass"),
        ({"links": {"arm": {"added_mass": [1.0, [2.0, 3.0]]}}}, r"links\.arm\.added_mass"),
    ],
)
def test_bad_sidecar(side, match):
    with pytest.raises(uvms_osc.ModelError, match=match):
        urdf.parse_urdf(ARM, side)


def test_sidecar_file_errors_name_the_file(tmp_path):
    path = tmp_path / "hydro.toml"
    path.write_text("[links.ghost]\nvolume = 0.1\n")
    with pytest.raises(uvms_osc.ModelError, match=r"hydro\.toml\.links\.ghost"):
        urdf.parse_urdf(ARM, path)


def test_base_link(tmp_path):
    # The gripper welded to the arm cannot be the base: the arm moves relative to the root.
    with pytest.raises(uvms_osc.ModelError, match=r"base_link: 'gripper' is moved by joint 'j1'"):
        urdf.parse_urdf(ARM, base_link="gripper")
    with pytest.raises(uvms_osc.ModelError, match=r"base_link: no link 'nope'"):
        urdf.parse_urdf(ARM, base_link="nope")
    # A link welded to the root can be: the root becomes its frame.
    text = ARM.replace('<link name="gripper"/>', '<link name="gripper"/><link name="mount"/>').replace(
        "</robot>",
        '<joint name="m" type="fixed"><parent link="base"/><child link="mount"/>'
        '<origin xyz="0 0 0.1" rpy="0.3 0 0"/></joint></robot>',
    )
    a = uvms_osc.Model.from_dict(urdf.parse_urdf(text).spec)
    b = uvms_osc.Model.from_dict(urdf.parse_urdf(text, base_link="mount").spec)
    assert b.link_names[0] == "mount" and "base" in b.frame_names
    # Same vehicle, other base frame: the mass matrix is congruent, the joint block equal.
    xi = np.array([0, 0, 0, 1.0, 0, 0, 0, 0.4])
    assert a.mass_matrix(xi)[6, 6] == pytest.approx(b.mass_matrix(xi)[6, 6], abs=1e-14)
    assert np.linalg.eigvalsh(a.mass_matrix(xi)[:6, :6])[0] > 0


@pytest.mark.parametrize("side", [3.0, 7, [1, 2], True], ids=["float", "int", "list", "bool"])
def test_sidecar_of_the_wrong_type_names_the_argument(side):
    """Found by the fuzzer (tests/python/fuzz): a sidecar that is neither a path, a dict nor
    None reached os.fspath, whose TypeError did not name the argument."""
    with pytest.raises(TypeError, match=r"^hydrodynamics: expected a path, a dict or None"):
        urdf.parse_urdf(ARM, side)


@pytest.mark.parametrize("backend", [uvms_osc.Model, reference.Model], ids=["rust", "reference"])
def test_urdf_file_not_utf8_is_a_model_error(tmp_path, backend):
    """Found by the fuzzer (tests/python/fuzz): a URDF file with bytes that are not UTF-8
    raised UnicodeDecodeError; it is a bad document, a ModelError naming the file."""
    path = tmp_path / "robot.urdf"
    path.write_bytes(b'<robot name="r"><link name="\xff"/></robot>')
    with pytest.raises(uvms_osc.ModelError, match=r"^robot\.urdf: not valid UTF-8"):
        backend.from_urdf(path)


@pytest.mark.parametrize("rho", ["0", "-1000"])
def test_neutrally_buoyant_link_needs_a_positive_fluid_density(tmp_path, rho):
    """Found by the fuzzer (tests/python/fuzz): a UUV block with fluid_density 0 and a
    neutrally buoyant link divided by zero (ZeroDivisionError from volume = m / rho)."""
    text = uuv_urdf().replace(
        "<fluid_density>1028.0</fluid_density>", f"<fluid_density>{rho}</fluid_density>"
    )
    with pytest.raises(
        uvms_osc.ModelError, match=r"^link 'fin': neutrally_buoyant needs a positive fluid_density"
    ):
        uvms_osc.Model.from_urdf(_write(tmp_path, text))


def test_sidecar_path_with_a_null_byte_names_the_argument():
    """Found by the fuzzer (tests/python/fuzz): open() refused the path with its own
    ValueError "embedded null byte", which named no argument."""
    with pytest.raises(ValueError, match=r"^hydrodynamics: .*null byte"):
        urdf.parse_urdf(ARM, "side\x00car.toml")


def test_sidecar_file_not_utf8_is_a_model_error(tmp_path):
    """As the URDF file itself: a sidecar that is not UTF-8 is a bad document."""
    path = tmp_path / "hydro.toml"
    path.write_bytes(b"fluid_density = 1000.0\n# \xff\n")
    with pytest.raises(uvms_osc.ModelError, match=r"^hydro\.toml: not valid UTF-8"):
        urdf.parse_urdf(ARM, path)


@pytest.mark.parametrize("backend", [uvms_osc.Model, reference.Model], ids=["rust", "reference"])
def test_added_mass_that_overflows_when_links_merge_names_the_link(backend):
    """Found by the fuzzer: a sidecar added mass of 1e308 on the BlueROV2's base_link is
    finite, but moving the merged links' added masses to the base (foam, arm base) overflows
    to inf and NaN, and numpy's eigvalsh raised LinAlgError "Eigenvalues did not converge"."""
    from uvms_osc.vehicles import bluerov2_alpha

    side = bluerov2_alpha.sidecar()
    side["links"]["base_link"]["added_mass"] = [6.36, 1e308, 18.68, 0.189, 0.135, 0.222]
    with pytest.raises(
        uvms_osc.ModelError, match=r"^link 'base_link' \(with .*merged in\): added mass is not finite"
    ):
        backend.from_urdf(bluerov2_alpha.urdf_path(), side)


@pytest.mark.parametrize("name", ["missing.toml", "a" * 1000], ids=["missing", "name-too-long"])
def test_a_sidecar_path_that_cannot_be_opened_is_an_oserror_naming_it(name, tmp_path):
    """Found by the fuzzer: a sidecar path of 1000 characters is open()'s OSError ENAMETOOLONG,
    like a missing file's FileNotFoundError: the I/O error of that path, which names it."""
    with pytest.raises(OSError) as info:
        urdf.parse_urdf(ARM, str(tmp_path / name))
    assert info.value.filename is not None and name in str(info.value.filename)
