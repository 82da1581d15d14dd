"""Structural properties of any correct model of eq. (1), on random trees with added mass,
damping and buoyancy: the Rust core and the NumPy reference alike (the ``backend`` fixture).

The few tests at the end that need the reference's extra methods (``coriolis_matrix``,
``body_jacobian``) or its spatial algebra run on the reference only.
"""

import numpy as np
import pytest

from random_models import random_model_dict, random_state
from uvms_osc.reference import Model as ReferenceModel
from uvms_osc.reference.spatial import crf, crm, quat_conjugate, quat_multiply

SEEDS = range(6)


def make(backend, seed, n_links=5, **kwargs):
    rng = np.random.default_rng(seed)
    model = backend.from_dict(random_model_dict(rng, n_links, **kwargs))
    xi, zeta = random_state(rng, model.n_joints)
    return rng, model, xi, zeta


def advance(model, xi, zeta, h):
    """``xi + h xi_dot`` along the velocity ``zeta`` (first order; fine for central differences)."""
    return xi + h * model.configuration_rate(xi, zeta)


# --------------------------------------------------------------------------------------
# inertia and Coriolis
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", SEEDS)
def test_mass_matrix_symmetric_positive_definite(backend, seed):
    _, model, xi, _ = make(backend, seed, 6)
    M = model.mass_matrix(xi)
    np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-12)
    assert np.linalg.eigvalsh(M)[0] > 0.0
    np.linalg.cholesky(M)


@pytest.mark.parametrize("seed", SEEDS)
def test_mass_matrix_depends_on_theta_only(backend, seed):
    rng, model, xi, _ = make(backend, seed)
    other = xi.copy()
    other[:3] = rng.normal(size=3)
    q = rng.normal(size=4)
    other[3:7] = q / np.linalg.norm(q)
    np.testing.assert_allclose(model.mass_matrix(xi), model.mass_matrix(other), atol=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_mass_matrix_rate_is_twice_the_coriolis_power(backend, seed):
    """``zeta^T (dM/dt) zeta = 2 zeta^T C zeta`` (the passivity property; ``C zeta`` is
    ``coriolis_forces``), with ``dM/dt`` by central differences along ``zeta``."""
    _, model, xi, zeta = make(backend, seed, 6)
    h = 1e-6
    dM = (
        model.mass_matrix(advance(model, xi, zeta, h)) - model.mass_matrix(advance(model, xi, zeta, -h))
    ) / (2 * h)
    scale = max(1.0, np.abs(dM).max())
    assert abs(zeta @ dM @ zeta - 2.0 * zeta @ model.coriolis_forces(xi, zeta)) < 1e-6 * scale


@pytest.mark.parametrize("seed", SEEDS)
def test_coriolis_is_quadratic_in_zeta(backend, seed):
    _, model, xi, zeta = make(backend, seed)
    np.testing.assert_allclose(
        model.coriolis_forces(xi, 2.5 * zeta), 6.25 * model.coriolis_forces(xi, zeta), atol=1e-10
    )


# --------------------------------------------------------------------------------------
# dynamics
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", SEEDS)
def test_forward_inverse_dynamics_round_trip(backend, seed):
    rng, model, xi, zeta = make(backend, seed, 6)
    a = rng.normal(size=model.nv)
    tau = model.inverse_dynamics(xi, zeta, a)
    np.testing.assert_allclose(model.forward_dynamics(xi, zeta, tau), a, rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        tau, model.mass_matrix(xi) @ a + model.bias_forces(xi, zeta), rtol=0, atol=1e-10
    )


@pytest.mark.parametrize("seed", SEEDS)
def test_bias_is_the_sum_of_its_terms(backend, seed):
    _, model, xi, zeta = make(backend, seed)
    np.testing.assert_allclose(
        model.bias_forces(xi, zeta),
        model.coriolis_forces(xi, zeta) + model.damping_forces(xi, zeta) + model.restoring_forces(xi),
        rtol=0,
        atol=1e-12,
    )


@pytest.mark.parametrize("seed", range(3))
def test_kinetic_energy_conserved_rk4(backend, seed):
    """Damping, gravity, buoyancy and control off: the energy 1/2 zeta^T M zeta (with added
    mass) is a constant of motion of the Kirchhoff equations."""
    rng = np.random.default_rng(seed)
    d = random_model_dict(rng, 4, damping="none", buoyancy=False, gravity=(0.0, 0.0, 0.0))
    model = backend.from_dict(d)
    xi, zeta = random_state(rng, model.n_joints, speed=0.5)
    E0 = model.kinetic_energy(xi, zeta)
    tau = np.zeros(model.nv)
    for _ in range(100):
        xi, zeta = model.step(xi, zeta, tau, 0.005, integrator="rk4")
    assert abs(model.kinetic_energy(xi, zeta) - E0) < 1e-9 * E0
    assert abs(np.linalg.norm(xi[3:7]) - 1.0) < 1e-15


def test_kinetic_energy_is_half_zeta_M_zeta(backend):
    _, model, xi, zeta = make(backend, 3)
    assert model.kinetic_energy(xi, zeta) == pytest.approx(
        0.5 * zeta @ model.mass_matrix(xi) @ zeta, rel=1e-14
    )


@pytest.mark.parametrize("seed", SEEDS)
def test_damping_dissipates(backend, seed):
    rng = np.random.default_rng(seed)
    model = backend.from_dict(random_model_dict(rng, 5, damping="mixed"))
    for _ in range(5):
        xi, zeta = random_state(rng, model.n_joints)
        assert zeta @ model.damping_forces(xi, zeta) > 0.0
    for kind in ("slender_cylinder", "diagonal"):
        model = backend.from_dict(random_model_dict(rng, 4, damping=kind))
        xi, zeta = random_state(rng, model.n_joints)
        assert zeta @ model.damping_forces(xi, zeta) > 0.0
    np.testing.assert_array_equal(model.damping_forces(xi, 0 * zeta), np.zeros(model.nv))


@pytest.mark.parametrize("seed", SEEDS)
def test_restoring_is_the_gradient_of_the_potential(backend, seed):
    """``g(xi)^T zeta = dU/dt`` with ``U = sum_L (-m g^T p_G + rho V g^T p_B)`` (inertial)."""
    rng, model, xi, zeta = make(backend, seed, 5)
    d = model.to_dict()
    gravity, rho = np.array(d["gravity"]), d["fluid_density"]

    def potential(x):
        U = 0.0
        for link in d["links"]:
            p, q = model.frame_pose(x, link["name"])
            R = quat_to_R(q)
            U -= link["mass"] * gravity @ (p + R @ np.array(link["com"]))
            U += rho * link["volume"] * gravity @ (p + R @ np.array(link["cob"]))
        return U

    h = 1e-6
    dU = (potential(advance(model, xi, zeta, h)) - potential(advance(model, xi, zeta, -h))) / (2 * h)
    assert model.restoring_forces(xi) @ zeta == pytest.approx(dU, rel=1e-7, abs=1e-7)


def quat_to_R(q):
    eta, e = q[0], q[1:]
    Se = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])
    return np.eye(3) + 2 * eta * Se + 2 * Se @ Se


# --------------------------------------------------------------------------------------
# kinematics
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", SEEDS)
def test_frame_jacobian_vs_finite_differences(backend, seed):
    """Position rows against dp/dt; angular rows against ``w^I = 2 (q_dot ⊗ q*)_vec``."""
    _, model, xi, zeta = make(backend, seed, 5)
    h = 1e-6
    for name in model.frame_names:
        J = model.frame_jacobian(xi, name)
        p_plus, q_plus = model.frame_pose(advance(model, xi, zeta, h), name)
        p_minus, q_minus = model.frame_pose(advance(model, xi, zeta, -h), name)
        _, q = model.frame_pose(xi, name)
        q_plus, q_minus = np.sign(q_plus @ q) * q_plus, np.sign(q_minus @ q) * q_minus
        p_dot = (p_plus - p_minus) / (2 * h)
        q_dot = (q_plus - q_minus) / (2 * h)
        w_inertial = 2.0 * quat_multiply(q_dot, quat_conjugate(q))[1:]
        np.testing.assert_allclose(J[:3] @ zeta, p_dot, rtol=0, atol=1e-7, err_msg=name)
        np.testing.assert_allclose(J[3:] @ zeta, w_inertial, rtol=0, atol=1e-7, err_msg=name)


@pytest.mark.parametrize("seed", SEEDS)
def test_frame_bias_acceleration_vs_finite_differences(backend, seed):
    """``J_dot zeta = d/dt (J(xi(t)) zeta)`` along the motion with ``zeta`` held constant."""
    _, model, xi, zeta = make(backend, seed, 5)
    h = 1e-6
    for name in model.frame_names:
        Jp = model.frame_jacobian(advance(model, xi, zeta, h), name)
        Jm = model.frame_jacobian(advance(model, xi, zeta, -h), name)
        expected = (Jp - Jm) @ zeta / (2 * h)
        np.testing.assert_allclose(
            model.frame_bias_acceleration(xi, zeta, name),
            expected,
            rtol=0,
            atol=1e-6,
            err_msg=name,
        )


@pytest.mark.parametrize("seed", SEEDS)
def test_thruster_matrix_by_virtual_power(backend, seed):
    """``zeta^T B e_j`` is the power of a unit thrust: ``d_j^I . p_dot_j^I``."""
    rng, model, xi, zeta = make(backend, seed, 5, n_thrusters=4)
    d = model.to_dict()
    # Put an extra frame at every thruster and read its velocity from frame_jacobian.
    d["frames"] = [
        {"name": f"thruster_{j}", "link": t["link"], "xyz": t["xyz"], "rpy": [0, 0, 0]}
        for j, t in enumerate(d["thrusters"])
    ]
    with_frames = backend.from_dict(d)
    B = model.thruster_matrix(xi)
    assert B.shape == (model.nv, model.n_thrusters) == (model.nv, 4)
    for j, t in enumerate(d["thrusters"]):
        _, q = with_frames.frame_pose(xi, t["link"])
        d_inertial = quat_to_R(q) @ np.array(t["direction"])
        p_dot = with_frames.frame_jacobian(xi, f"thruster_{j}")[:3] @ zeta
        assert zeta @ B[:, j] == pytest.approx(d_inertial @ p_dot, rel=1e-12, abs=1e-12)


def test_a_long_thruster_list_is_its_columns_repeated(backend):
    """A document of 2,000 thrusters (4 distinct ones, 500 times over) builds, keeps them all
    through its dict form, and its thruster matrix is the 4-thruster one tiled. (The fuzzer's
    one "hang" was such a list grown to 512,000 entries: a cost linear in its size.)"""
    rng, model, xi, _ = make(backend, 0, 5, n_thrusters=4)
    d = model.to_dict()
    d["thrusters"] = d["thrusters"] * 500
    big = backend.from_dict(d)
    assert big.n_thrusters == 2000
    assert big.to_dict()["thrusters"] == d["thrusters"]
    np.testing.assert_array_equal(big.thruster_matrix(xi), np.tile(model.thruster_matrix(xi), (1, 500)))


@pytest.mark.parametrize("seed", SEEDS)
def test_configuration_rate_layout(backend, seed):
    _, model, xi, zeta = make(backend, seed)
    xi_dot = model.configuration_rate(xi, zeta)
    assert xi_dot.shape == (model.nq,)
    np.testing.assert_array_equal(xi_dot[7:], zeta[6:])
    # The base frame's Jacobian: p_dot = R v, w^I = R w.
    J = model.frame_jacobian(xi, "base")
    np.testing.assert_allclose(xi_dot[:3], J[:3] @ zeta, atol=1e-14)
    assert abs(xi_dot[3:7] @ xi[3:7]) < 1e-14  # unit norm preserved to first order


@pytest.mark.parametrize("seed", SEEDS)
def test_base_frame_pose_is_the_state(backend, seed):
    """The base pose is ``(p, q)`` of xi, with q's sign fixed to a nonnegative scalar part."""
    _, model, xi, _ = make(backend, seed)
    p, q = model.frame_pose(xi, "base")
    np.testing.assert_array_equal(p, xi[:3])
    np.testing.assert_allclose(q, np.sign(xi[3]) * xi[3:7], atol=1e-15)
    for name in model.frame_names:
        _, q = model.frame_pose(xi, name)
        assert q[0] >= 0.0 and abs(np.linalg.norm(q) - 1.0) < 1e-15


# --------------------------------------------------------------------------------------
# integrators
# --------------------------------------------------------------------------------------
def test_euler_step_by_hand(backend):
    rng, model, xi, zeta = make(backend, 4)
    tau = rng.normal(size=model.nv)
    dt = 0.01
    xi_new, zeta_new = model.step(xi, zeta, tau, dt)
    expected = xi + dt * model.configuration_rate(xi, zeta)
    expected[3:7] /= np.linalg.norm(expected[3:7])
    np.testing.assert_allclose(xi_new, expected, atol=1e-15)
    np.testing.assert_allclose(zeta_new, zeta + dt * model.forward_dynamics(xi, zeta, tau), atol=1e-15)


def test_integrators_converge_at_their_order(backend):
    # No damping: the random light links with strong damping make a stiff system.
    rng = np.random.default_rng(11)
    model = backend.from_dict(random_model_dict(rng, 3, damping="none"))
    xi0, zeta0 = random_state(rng, model.n_joints, speed=0.5)
    tau = rng.normal(size=model.nv)
    T = 0.2

    def run(integrator, steps):
        xi, zeta = xi0, zeta0
        for _ in range(steps):
            xi, zeta = model.step(xi, zeta, tau, T / steps, integrator=integrator)
        return np.concatenate([xi, zeta])

    exact = run("rk4", 128)
    for integrator, order in (("euler", 1), ("euler_exp", 1), ("rk4", 4)):
        e1 = np.abs(run(integrator, 8) - exact).max()
        e2 = np.abs(run(integrator, 16) - exact).max()
        assert e1 / e2 == pytest.approx(2.0**order, rel=0.2), integrator


# --------------------------------------------------------------------------------------
# schema round trips
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", SEEDS)
def test_to_dict_round_trips(backend, seed):
    rng = np.random.default_rng(seed)
    d = random_model_dict(rng, 5)
    model = backend.from_dict(d)
    again = backend.from_dict(model.to_dict())
    assert again.to_dict() == model.to_dict()
    assert again.link_names == model.link_names
    assert again.frame_names == model.frame_names
    xi, zeta = random_state(rng, model.n_joints)
    np.testing.assert_array_equal(again.mass_matrix(xi), model.mass_matrix(xi))
    np.testing.assert_array_equal(again.bias_forces(xi, zeta), model.bias_forces(xi, zeta))


def test_attributes(backend):
    rng = np.random.default_rng(0)
    d = random_model_dict(rng, 4, n_frames=2, n_thrusters=3)
    model = backend.from_dict(d)
    assert (model.n_joints, model.nq, model.nv, model.n_thrusters) == (3, 10, 9, 3)
    assert model.link_names == ["base", "link_1", "link_2", "link_3"]
    assert model.frame_names == model.link_names + ["frame_0", "frame_1"]


def _toml_value(v):
    if isinstance(v, str):
        return '"' + v + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items() if x is not None) + "}"
    raise TypeError(v)


def to_toml(d):
    """A minimal TOML writer for the schema (inline tables for joint and damping)."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in d.items() if not isinstance(v, list) or k == "gravity"]
    for table in ("links", "frames", "thrusters"):
        for entry in d.get(table, []):
            lines.append(f"\n[[{table}]]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in entry.items() if v is not None]
    return "\n".join(lines) + "\n"


def test_from_toml(backend, tmp_path):
    rng = np.random.default_rng(5)
    d = random_model_dict(rng, 4)
    path = tmp_path / "model.toml"
    path.write_text(to_toml(d))
    from_toml = backend.from_toml(path)
    assert from_toml.to_dict() == backend.from_dict(d).to_dict()
    assert backend.from_toml(str(path)).link_names == from_toml.link_names


# --------------------------------------------------------------------------------------
# the reference's own methods (coriolis_matrix, body_jacobian) and its spatial algebra
# --------------------------------------------------------------------------------------
def test_kirchhoff_bracket_is_skew_symmetric():
    rng = np.random.default_rng(0)
    for _ in range(10):
        V = rng.normal(size=6)
        A = rng.normal(size=(6, 6))
        M = A @ A.T
        B = crf(V) @ M + M @ crm(V)
        np.testing.assert_allclose(B, -B.T, rtol=0, atol=1e-12)
        np.testing.assert_allclose(crf(V), -crm(V).T, rtol=0, atol=0)


@pytest.mark.parametrize("seed", SEEDS)
def test_coriolis_matrix_times_zeta(seed):
    _, model, xi, zeta = make(ReferenceModel, seed, 6)
    C = model.coriolis_matrix(xi, zeta)
    np.testing.assert_allclose(C @ zeta, model.coriolis_forces(xi, zeta), rtol=0, atol=1e-11)


@pytest.mark.parametrize("seed", SEEDS)
def test_mass_matrix_rate_equals_C_plus_CT(seed):
    """``dM/dt = C + C^T`` (the passivity property), by central differences along zeta."""
    _, model, xi, zeta = make(ReferenceModel, seed, 6)
    h = 1e-6
    dM = (
        model.mass_matrix(advance(model, xi, zeta, h)) - model.mass_matrix(advance(model, xi, zeta, -h))
    ) / (2 * h)
    C = model.coriolis_matrix(xi, zeta)
    scale = max(1.0, np.abs(dM).max())
    np.testing.assert_allclose(C + C.T, dM, rtol=0, atol=1e-7 * scale)
    # and so zeta^T (dM/dt - 2C) zeta = 0
    assert abs(zeta @ (dM - 2 * C) @ zeta) < 1e-6 * scale


@pytest.mark.parametrize("seed", SEEDS)
def test_body_jacobian_of_links(seed):
    """For a link frame, ``J_F = diag(R_IL, R_IL) J_L``; the base's body Jacobian is [I 0]."""
    _, model, xi, _ = make(ReferenceModel, seed, 5)
    for name in model.link_names:
        _, q = model.frame_pose(xi, name)
        R = quat_to_R(q)
        J_L = model.body_jacobian(xi, name)
        J_F = model.frame_jacobian(xi, name)
        np.testing.assert_allclose(J_F[:3], R @ J_L[:3], atol=1e-12)
        np.testing.assert_allclose(J_F[3:], R @ J_L[3:], atol=1e-12)
    J_B = model.body_jacobian(xi, "base")
    np.testing.assert_array_equal(J_B, np.hstack([np.eye(6), np.zeros((6, model.n_joints))]))
    np.testing.assert_array_equal(model.body_jacobian(xi, 0), J_B)


@pytest.mark.parametrize("seed", SEEDS)
def test_mass_matrix_is_sum_over_body_jacobians(seed):
    """``M = sum_L J_L^T M_L J_L``, with M_L rebuilt here from the dict."""
    _, model, xi, _ = make(ReferenceModel, seed, 4)
    d = model.to_dict()
    M = np.zeros((model.nv, model.nv))
    for link in d["links"]:
        m, c, I_c = link["mass"], np.array(link["com"]), np.array(link["inertia"])
        Sc = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
        M_L = np.block([[m * np.eye(3), -m * Sc], [m * Sc, I_c - m * Sc @ Sc]])
        M_L = M_L + np.array(link["added_mass"])
        J = model.body_jacobian(xi, link["name"])
        M += J.T @ M_L @ J
    np.testing.assert_allclose(model.mass_matrix(xi), M, atol=1e-12)
