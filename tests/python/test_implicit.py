"""The linearly implicit integrator (``integrator="implicit"``, docs/design.md "Integration").

- the damping derivative ``H = d(D zeta)/d zeta`` against central differences of the damping
  forces on random trees, every damping form, with and without a current (both the Rust
  core and the NumPy reference), and the two against each other;
- the step itself against its defining equation ``(M + h H) (zeta+ - zeta) = h (tau - n)``;
- the stiffness claim: a light link with 10x added mass and 100x the Eelume's quadratic
  drag stays finite at 10 ms with ``implicit`` and matches RK4 at 0.1 ms to 1 %, where
  explicit Euler at 10 ms diverges;
- UUV Simulator's added-mass instability (its issue #181) does not happen here: the
  explicit added-mass force from the previous step's acceleration diverges once the added
  mass exceeds the rigid mass, while holding the added mass inside ``M`` stays stable.
"""

from __future__ import annotations

import numpy as np
import pytest

from helpers import assert_close
from random_models import random_model_dict, random_state
from uvms_osc import _core, eelume
from uvms_osc import reference as ref

CASES = [
    ("chain3-slender", 3, dict(tree=False, damping="slender_cylinder")),
    ("tree5-diag", 5, dict(damping="diagonal")),
    ("tree7-mixed", 7, dict(damping="mixed")),
    ("dfs8-mixed-noadded", 8, dict(dfs=True, damping="mixed", added_mass=False)),
]
CURRENTS = [None, np.array([0.3, -0.2, 0.1])]


def _model(seed, n_links, kwargs):
    rng = np.random.default_rng(900 + seed)
    d = random_model_dict(rng, n_links, **kwargs)
    return d, [random_state(rng, n_links - 1, speed=1.0) for _ in range(2)]


def _damping_forces(m: ref.Model, xi, zeta, v_c):
    """``sum_L J_L^T d_L(J_L zeta - nu_c,L)`` from the reference's link pieces."""
    kin = m._kinematics(m._xi(xi))
    out = np.zeros(m.nv)
    for L, link in enumerate(m._links):
        if link.damping is None and not link.attached:
            continue
        nu = kin.J[L] @ zeta
        if v_c is not None:
            nu = nu - np.concatenate([kin.R_IL[L].T @ v_c, np.zeros(3)])
        out += kin.J[L].T @ m._link_damping(link, nu)
    return out


@pytest.mark.parametrize("current", CURRENTS, ids=["still", "current"])
@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_damping_derivative_is_the_jacobian_of_the_damping_forces(case, current):
    seed = [c[0] for c in CASES].index(case[0])
    d, states = _model(seed, case[1], case[2])
    ours, theirs = _core.Model.from_dict(d), ref.Model.from_dict(d)
    for xi, zeta in states:
        H = ours.damping_derivative(xi, zeta, current)
        H_ref = theirs.damping_derivative(xi, zeta, current)
        assert_close(H, H_ref, tol=1e-10, unit=100.0, what="H: Rust vs reference")
        assert np.allclose(H, H.T, rtol=0, atol=1e-12 * np.abs(H).max())
        assert np.linalg.eigvalsh(0.5 * (H + H.T)).min() >= -1e-10 * np.abs(H).max()
        h = 1e-6
        fd = np.empty_like(H)
        for j in range(ours.nv):
            e = np.zeros(ours.nv)
            e[j] = h
            fd[:, j] = (
                _damping_forces(theirs, xi, zeta + e, current)
                - _damping_forces(theirs, xi, zeta - e, current)
            ) / (2 * h)
        scale = np.abs(fd).max()
        assert scale > 0.0
        err = np.abs(H - fd).max() / scale
        assert err < 1e-6, f"H vs central differences: relative error {err:.2e}"
        if current is None:  # the damping alone is also a public term of the Rust core
            fd2 = np.empty_like(H)
            for j in range(ours.nv):
                e = np.zeros(ours.nv)
                e[j] = h
                fd2[:, j] = (ours.damping_forces(xi, zeta + e) - ours.damping_forces(xi, zeta - e)) / (2 * h)
            assert np.abs(H - fd2).max() / scale < 1e-6


def test_implicit_step_solves_its_defining_equation():
    m = eelume.model()
    xi, zeta = eelume.initial_state()
    rng = np.random.default_rng(3)
    zeta = zeta + 0.4 * rng.normal(size=14)
    tau = 20.0 * rng.normal(size=14)
    h = 0.01
    v_c = np.array([0.2, 0.1, 0.0])
    xi1, zeta1 = m.step(xi, zeta, tau, h, "implicit", current=v_c)
    M = m.mass_matrix(xi)
    H = m.damping_derivative(xi, zeta, v_c)
    n = m.bias_forces(xi, zeta, current=v_c)
    assert_close((M + h * H) @ (zeta1 - zeta), h * (tau - n), tol=1e-10, unit=100.0, what="residual")
    # The configuration moves by the exponential map with the new velocity (euler_exp's
    # update, which moves with the old one).
    xe, _ = m.step(xi, zeta1, np.zeros(14), h, "euler_exp", current=v_c)
    assert_close(xi1, xe, tol=1e-14, unit=1.0, what="configuration update")


# --------------------------------------------------------------------------------------
# stiffness
# --------------------------------------------------------------------------------------
def _stiff_link_model(added_over_rigid=10.0, drag_factor=100.0):
    """A neutrally buoyant base plus one light link (0.5 kg) whose added mass is
    ``added_over_rigid`` times its mass and whose quadratic drag is ``drag_factor`` times
    the Eelume's (a slender cylinder's crossflow and axial drag coefficients scaled)."""
    p = eelume.NOMINAL
    link_mass = 0.5
    base_mass = 20.0
    cyl = {
        "kind": "slender_cylinder",
        "radius": 0.05,
        "length": 0.4,
        "C_d1": drag_factor * p.C_d1,
        "C_d4": drag_factor * p.C_d4,
        "C_dC": drag_factor * p.C_dC,
        "C_dL": 0.0,
        "beta": 0.0,
        "gamma": 0.0,
        "segments": 10,
    }
    added = np.diag([0.1, 1.0, 1.0, 0.01, 0.01, 0.01]) * link_mass * added_over_rigid
    I_base = np.diag([0.4, 0.8, 0.8])
    rho = 1000.0
    return {
        "gravity": [0.0, 0.0, 9.81],
        "fluid_density": rho,
        "links": [
            {
                "name": "base",
                "parent": None,
                "joint": None,
                "mass": base_mass,
                "com": [0.0, 0.0, 0.0],
                "inertia": I_base.tolist(),
                "volume": base_mass / rho,
                "cob": [0.0, 0.0, 0.0],
                "damping": {"kind": "diagonal", "linear": [5.0] * 6, "quadratic": [10.0] * 6},
            },
            {
                "name": "light",
                "parent": "base",
                "joint": {"axis": [0.0, 0.0, 1.0], "xyz": [0.5, 0.0, 0.0], "rpy": [0.0, 0.0, 0.0]},
                "mass": link_mass,
                "com": [0.2, 0.0, 0.0],
                "inertia": np.diag([1e-4, 7e-3, 7e-3]).tolist(),
                "volume": link_mass / rho,
                "cob": [0.2, 0.0, 0.0],
                "added_mass": added.tolist(),
                "damping": cyl,
            },
        ],
        "frames": [],
        "thrusters": [],
    }


def _run(m, integrator, dt, t_final, xi, zeta, tau):
    for _ in range(int(round(t_final / dt))):
        xi, zeta = m.step(xi, zeta, tau, dt, integrator)
        if not (np.all(np.isfinite(xi)) and np.all(np.isfinite(zeta))) or np.abs(zeta).max() > 1e6:
            return xi, zeta, False
    return xi, zeta, True


def test_stiff_light_link_implicit_is_stable_where_euler_diverges():
    d = _stiff_link_model()
    m = _core.Model.from_dict(d)
    xi = np.array([0, 0, 0, 1, 0, 0, 0, 0.3], dtype=float)
    zeta = np.array([0.5, 0.2, 0.0, 0.0, 0.0, 0.3, 2.0])
    tau = np.array([10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.5])  # a steady surge push and joint torque
    T = 2.0
    x_ref, z_ref, ok = _run(m, "rk4", 1e-4, T, xi, zeta, tau)
    assert ok
    x_imp, z_imp, ok = _run(m, "implicit", 0.01, T, xi, zeta, tau)
    assert ok, "implicit at 10 ms went non-finite"
    rel = np.linalg.norm(z_imp - z_ref) / np.linalg.norm(z_ref)
    assert rel < 0.01, f"implicit at 10 ms vs RK4 at 0.1 ms: {rel:.2%} apart in zeta"
    rel_x = np.linalg.norm(x_imp - x_ref) / np.linalg.norm(x_ref)
    assert rel_x < 0.01, f"... and {rel_x:.2%} in xi"
    _, _, ok = _run(m, "euler", 0.01, T, xi, zeta, tau)
    assert not ok, "explicit Euler at 10 ms was expected to diverge on this link"


# --------------------------------------------------------------------------------------
# UUV Simulator's added-mass instability (github.com/uuvsimulator/uuv_simulator, issue 181)
# --------------------------------------------------------------------------------------
def _body(added_over_rigid):
    """One neutrally buoyant rigid body (10 kg) in still water with surge/sway/heave added
    mass ``added_over_rigid`` times its mass, no damping and no gravity moment."""
    m = 10.0
    return {
        "gravity": [0.0, 0.0, 9.81],
        "fluid_density": 1000.0,
        "links": [
            {
                "name": "base",
                "parent": None,
                "joint": None,
                "mass": m,
                "com": [0.0, 0.0, 0.0],
                "inertia": np.diag([0.5, 0.5, 0.5]).tolist(),
                "volume": m / 1000.0,
                "cob": [0.0, 0.0, 0.0],
                "added_mass": np.diag([added_over_rigid * m] * 3 + [0.1] * 3).tolist(),
            }
        ],
        "frames": [],
        "thrusters": [],
    }


def _uuv_simulator_scheme(d, tau, dt, n):
    """The plant as UUV Simulator integrates it: the rigid body alone in the integrator, and
    the added-mass force ``-M_A a`` applied as an external force with the acceleration ``a``
    of the previous step. Returns the largest |acceleration| seen and the last one."""
    rigid = dict(d, links=[{k: v for k, v in d["links"][0].items() if k != "added_mass"}])
    plant = _core.Model.from_dict(rigid)
    M_A = np.asarray(d["links"][0]["added_mass"])
    xi, zeta = np.array([0, 0, 0, 1, 0, 0, 0], dtype=float), np.zeros(6)
    a_prev = np.zeros(6)
    worst = 0.0
    for _ in range(n):
        f = tau - M_A @ a_prev
        a_prev = plant.forward_dynamics(xi, zeta, f)
        xi, zeta = plant.step(xi, zeta, f, dt, "euler")
        worst = max(worst, float(np.abs(a_prev).max()))
        if not np.isfinite(worst) or worst > 1e12:
            break
    return worst, a_prev


@pytest.mark.parametrize("ratio", [0.5, 2.0])
def test_added_mass_inside_M_is_stable_where_the_explicit_added_mass_force_diverges(ratio):
    d = _body(ratio)
    tau = np.array([20.0, 0, 0, 0, 0, 0])
    dt, n = 0.01, 200
    a_true = 20.0 / (10.0 * (1.0 + ratio))  # (m + m_A) u_dot = X
    # Ours: the added mass is part of M, one solve with M_RB + M_A every step.
    m = _core.Model.from_dict(d)
    xi, zeta = np.array([0, 0, 0, 1, 0, 0, 0], dtype=float), np.zeros(6)
    for integrator in ("euler", "implicit"):
        x, z = xi, zeta
        for _ in range(n):
            a = m.forward_dynamics(x, z, tau)
            x, z = m.step(x, z, tau, dt, integrator)
            assert abs(a[0] - a_true) < 1e-9 * a_true
        assert abs(z[0] - a_true * n * dt) < 1e-9 * a_true * n * dt
    worst, last = _uuv_simulator_scheme(d, tau, dt, n)
    if ratio < 1.0:
        # Below the rigid mass the lagged force converges (geometrically, factor -m_A/m).
        assert abs(last[0] - a_true) < 1e-6 * a_true
    else:
        # Above it the iteration a_k = (X - m_A a_{k-1}) / m has the factor -m_A/m < -1.
        assert worst > 1e6 * a_true, f"expected divergence, largest |a| = {worst:.3g}"


@pytest.mark.parametrize("current", CURRENTS, ids=["still", "current"])
def test_damping_derivative_with_attached_bodies(current):
    """Attached bodies (api.md ``links[i].attached``) enter H by the congruence of their
    wrench, ``X^T K(X nu) X``; also on a link whose only damping is an attached body's."""
    rng = np.random.default_rng(77)
    d = random_model_dict(rng, 4, tree=False, damping="diagonal")
    cyl = {
        "kind": "slender_cylinder",
        "radius": 0.08,
        "length": 0.6,
        "C_d1": 0.2,
        "C_d4": 0.1,
        "C_dC": 1.1,
        "C_dL": 0.05,
        "beta": 0.1,
        "gamma": 0.2,
        "segments": 7,
    }
    d["links"][1]["attached"] = [
        {"name": "fin", "xyz": [0.3, -0.1, 0.2], "rpy": [0.3, -0.5, 1.1], "damping": cyl}
    ]
    d["links"][2].pop("damping")
    d["links"][2]["attached"] = [
        {"name": "pod", "xyz": [0.0, 0.2, 0.0], "rpy": [0.0, 0.4, 0.0], "damping": d["links"][3]["damping"]}
    ]
    ours, theirs = _core.Model.from_dict(d), ref.Model.from_dict(d)
    xi, zeta = random_state(rng, 3, speed=1.0)
    H = ours.damping_derivative(xi, zeta, current)
    assert_close(H, theirs.damping_derivative(xi, zeta, current), tol=1e-10, unit=100.0, what="H")
    h = 1e-6
    fd = np.empty_like(H)
    for j in range(ours.nv):
        e = np.zeros(ours.nv)
        e[j] = h
        fd[:, j] = (
            _damping_forces(theirs, xi, zeta + e, current) - _damping_forces(theirs, xi, zeta - e, current)
        ) / (2 * h)
    assert np.abs(H - fd).max() / np.abs(fd).max() < 1e-6
    x1, z1 = ours.step(xi, zeta, np.zeros(ours.nv), 0.01, "implicit", current=current)
    x2, z2 = theirs.step(xi, zeta, np.zeros(ours.nv), 0.01, "implicit", current=current)
    assert_close(z1, z2, tol=1e-10, unit=100.0, what="implicit step")
