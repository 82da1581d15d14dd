"""Prioritized thruster allocation (``ThrusterAllocator(model, priority="tasks")``, the
lexicographic bounded least squares of rust/actuators/lexls.rs) against an independent solver
run level by level: ``quadprog`` (Goldfarb-Idnani dual active set), with the earlier levels'
optima (its own) as equality constraints and the limits as inequalities, on random Eelume and
BlueROV2-Alpha problems at random states, with the study controllers' task Jacobians and
``M^-1`` (where the earlier levels leave a single point, a vertex quadprog cannot take, that
is shown by linear programming instead). Each level's optimum agrees to 1e-9 relative; the
limits hold; a ``tau`` the flat allocation realizes gives its ``u`` unchanged; task 1's miss
never exceeds the flat one's.
"""

from __future__ import annotations

import numpy as np
import pytest
import quadprog
from scipy.optimize import linprog

import uvms_osc
from random_models import random_state
from uvms_osc import eelume
from uvms_osc.scenarios.bluerov2_alpha import bluerov2_alpha_scenario
from uvms_osc.scenarios.eelume_study import STUDY_RANK_THRESHOLD, eelume_study
from uvms_osc.vehicles import bluerov2_alpha


def level_rows(A, tau, J, Minv, weights, reg):
    """The levels' ``(G_k, g_k)``: ``J_i M^-1 A``, ``J_i M^-1 tau`` per task, then the flat cost."""
    out = [(Ji @ Minv @ A, Ji @ Minv @ tau) for Ji in J]
    sw = np.sqrt(weights)
    G, g = sw[:, None] * A, sw * tau
    if reg > 0.0:
        G = np.vstack([G, np.sqrt(reg) * np.eye(A.shape[1])])
        g = np.concatenate([g, np.zeros(A.shape[1])])
    out.append((G, g))
    return out


def qp_level(G, g, E, e, lower, upper):
    """``min ||G u - g||^2`` s.t. ``E u = e``, ``lower <= u <= upper`` by quadprog, as proximal
    point iterations (each a strictly convex QP; the fixed point is an exact minimiser). The
    bounds are widened by 1e-14 of their span (more if quadprog still fails) so that round-off
    in ``e`` (the earlier levels' optimum, clipped into the box, often at a vertex of it) cannot
    make the constraints inconsistent."""
    n = G.shape[1]
    for widen in (1e-14, 1e-13, 1e-12, 1e-11, 1e-10, 1e-9):
        try:
            return _qp_level(G, g, E, e, lower, upper, widen)
        except ValueError:  # quadprog: "constraints are inconsistent" (round-off at a vertex)
            continue
    # quadprog cannot take a degenerate vertex (more active constraints than unknowns). Then
    # the earlier levels leave a single point: check that by linear programming (the range of
    # every u_j over the feasible set, HiGHS) and take it.
    u0 = np.linalg.lstsq(E, e, rcond=None)[0] if E.shape[0] else None
    assert u0 is not None, "quadprog failed on a level without equalities"
    span = []
    for j in range(n):
        c = np.zeros(n)
        c[j] = 1.0
        lo_j = linprog(c, A_eq=E, b_eq=e, bounds=list(zip(lower, upper)), method="highs")
        hi_j = linprog(-c, A_eq=E, b_eq=e, bounds=list(zip(lower, upper)), method="highs")
        assert lo_j.status == 0 and hi_j.status == 0, (lo_j.message, hi_j.message)
        span.append(hi_j.x[j] - lo_j.x[j])
    assert max(span) <= 1e-7 * float(np.max(upper - lower)), span
    return _POINT


def _qp_level(G, g, E, e, lower, upper, widen):
    n = G.shape[1]
    pad = widen * (upper - lower)
    lo, hi = lower - pad, upper + pad
    H = G.T @ G
    delta = 1e-7 * max(1.0, np.abs(H).max())
    C = np.hstack([E.T, np.eye(n), -np.eye(n)])
    b = np.concatenate([e, lo, -hi])
    u = np.clip(np.zeros(n), lower, upper)
    for _ in range(500):
        prev = u
        u = quadprog.solve_qp(H + delta * np.eye(n), G.T @ g + delta * prev, C, b, E.shape[0])[0]
        if np.max(np.abs(u - prev)) <= 1e-14 * (1.0 + np.max(np.abs(u))):
            break
    return np.clip(u, lower, upper)  # the next level's equalities hold at a point of the box


_POINT = object()  # qp_level: the feasible set is the previous level's point


def reference_levels(levels, lower, upper):
    """Each level's optimal cost, the earlier levels' ``G_j u = G_j u_j`` as equalities (an
    orthonormal basis of their rows, rank at 1e-10 relative, so quadprog sees independent rows)."""
    costs, u = [], None
    rows = np.zeros((0, levels[0][0].shape[1]))
    for G, g in levels:
        if rows.shape[0]:
            U, s, Vt = np.linalg.svd(rows, full_matrices=False)
            keep = s > 1e-10 * s[0]
            E = Vt[keep]
        else:
            E = rows
        e = E @ u if u is not None else np.zeros(0)
        got = qp_level(G, g, E, e, lower, upper)
        u = u if got is _POINT else got
        r = G @ u - g
        costs.append(float(r @ r))
        rows = np.vstack([rows, G])
    return costs


def eelume_problem_set():
    m = eelume.model()
    sc = eelume_study(m, t_final=1.0, dt=0.01, rank_threshold=STUDY_RANK_THRESHOLD)
    ctrl = uvms_osc.TaskPriorityController(m, sc.tasks, rank_threshold=sc.rank_threshold)
    return m, ctrl, 8


def bluerov_problem_set():
    m = bluerov2_alpha.model(bluerov2_alpha.NOMINAL)
    sc = bluerov2_alpha_scenario(m)
    ctrl = uvms_osc.TaskPriorityController(m, sc.tasks, rank_threshold=sc.rank_threshold)
    return m, ctrl, m.nv - 6


def problems(which, n, seed, feasible):
    m, ctrl, nj = eelume_problem_set() if which == "eelume" else bluerov_problem_set()
    rng = np.random.default_rng(seed)
    lower, upper = m.actuator_limits
    out = []
    for _ in range(n):
        xi, zeta = random_state(rng, nj)
        xi[7:] *= rng.choice([0.05, 1.0])
        acc = [rng.normal(0.0, 0.5, d) for d in ctrl.dims]
        f = ctrl.compute(xi, zeta * 0.1, acc)._factors
        A = m.actuation_matrix(xi)
        if feasible:
            tau = A @ rng.uniform(lower, upper)
        else:
            tau = A @ rng.uniform(lower, upper) * rng.choice([3.0, 10.0]) + rng.normal(0.0, 30.0, m.nv)
        out.append((xi, tau, f.jacobians(), f.mass_inverse(), A))
    return m, out


CASES = [(w, feas) for w in ("eelume", "bluerov2_alpha") for feas in (False, True)]


@pytest.mark.parametrize(
    "which,feasible", CASES, ids=[f"{w}-{'feasible' if f else 'infeasible'}" for w, f in CASES]
)
@pytest.mark.parametrize("reg", [0.0, 1e-6], ids=["plain", "reg"])
def test_each_level_matches_a_level_by_level_qp(which, feasible, reg):
    m, cases = problems(which, 12, 1 + int(feasible) + 10 * len(which), feasible)
    lower, upper = (np.asarray(x, float) for x in m.actuator_limits)
    alloc = uvms_osc.ThrusterAllocator(m, regularization=reg, priority="tasks")
    flat = uvms_osc.ThrusterAllocator(m, regularization=reg)
    traded = 0
    for xi, tau, J, Minv, A in cases:
        res = alloc.allocate(xi, tau, jacobians=J, mass_inverse=Minv)
        f = flat.allocate(xi, tau)
        assert res.converged
        assert np.all(res.u >= lower) and np.all(res.u <= upper)
        levels = level_rows(A, tau, J, Minv, np.ones(m.nv), reg)
        mine = [float(np.sum((G @ res.u - g) ** 2)) for G, g in levels]
        np.testing.assert_allclose(res.level_costs, mine, rtol=1e-9, atol=1e-12 * max(1.0, max(mine)))
        if realized(f, tau):  # nothing to trade against the limits: the flat answer, unchanged
            np.testing.assert_array_equal(res.u, f.u)
            continue
        traded += 1
        ref = reference_levels(levels, lower, upper)
        for k, ((_, g), a, b) in enumerate(zip(levels, mine, ref)):
            scale = max(b, 1e-12 * float(g @ g), 1e-300)
            assert abs(a - b) <= 1e-9 * scale, (k, a, b)
        # priority never costs task 1 (within round-off)
        G1, g1 = levels[0]
        flat1 = float(np.sum((G1 @ f.u - g1) ** 2))
        assert mine[0] <= flat1 * (1 + 1e-9) + 1e-12 * float(g1 @ g1)
    if not feasible:
        assert traded >= len(cases) // 2


def realized(alloc, tau) -> bool:
    """The loop's saturation test (``uvms_osc.simulation.saturated_allocation``), negated."""
    return not uvms_osc.simulation.saturated_allocation(alloc, tau)


@pytest.mark.parametrize("which", ["eelume", "bluerov2_alpha"])
def test_reachable_tau_is_the_flat_allocation(which):
    m, cases = problems(which, 10, 7, feasible=True)
    for reg in (0.0, 1e-6):
        pri = uvms_osc.ThrusterAllocator(m, regularization=reg, priority="tasks")
        flat = uvms_osc.ThrusterAllocator(m, regularization=reg)
        for xi, tau, J, Minv, _ in cases:
            a = pri.allocate(xi, tau, jacobians=J, mass_inverse=Minv)
            b = flat.allocate(xi, tau)
            np.testing.assert_allclose(a.u, b.u, rtol=0, atol=1e-12 * max(1.0, np.abs(b.u).max()))


def test_prioritized_needs_the_controller_output_and_checks_arguments():
    m, cases = problems("eelume", 1, 3, feasible=False)
    xi, tau, J, Minv, _ = cases[0]
    alloc = uvms_osc.ThrusterAllocator(m, priority="tasks")
    with pytest.raises(ValueError, match="jacobians"):
        alloc.allocate(xi, tau)
    with pytest.raises(ValueError, match="mass_inverse"):
        alloc.allocate(xi, tau, jacobians=J, mass_inverse=np.eye(3))
    with pytest.raises(ValueError, match="priority"):
        uvms_osc.ThrusterAllocator(m, priority="lexicographic")
    lo, hi = m.actuator_limits
    with pytest.raises(ValueError, match="limits"):
        alloc.allocate(xi, tau, jacobians=J, mass_inverse=Minv, limits=(hi, lo))
    assert alloc.priority == "tasks" and "tasks" in repr(alloc)


def test_limits_override_holds_a_dead_thruster_at_zero():
    m, cases = problems("eelume", 6, 5, feasible=False)
    lo, hi = (np.array(x, float) for x in m.actuator_limits)
    lo[3] = hi[3] = 0.0
    for priority in ("flat", "tasks"):
        alloc = uvms_osc.ThrusterAllocator(m, priority=priority)
        for xi, tau, J, Minv, _ in cases:
            res = alloc.allocate(xi, tau, jacobians=J, mass_inverse=Minv, limits=(lo, hi))
            assert res.u[3] == 0.0 and np.all(res.u >= lo) and np.all(res.u <= hi)


def test_pickle_keeps_the_priority():
    import pickle

    m = eelume.model()
    a = pickle.loads(pickle.dumps(uvms_osc.ThrusterAllocator(m, regularization=1e-6, priority="tasks")))
    assert a.priority == "tasks" and a.regularization == 1e-6
