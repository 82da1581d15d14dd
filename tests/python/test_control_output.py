"""The Rust controller's ``CoreControlOutput``: a :class:`ControlOutput` whose fields other than
``tau`` and ``ranks`` are converted on first access (``projectors`` formed then, from the
factors of the solve). It must behave as the dataclass does: same attributes, eq. (18) between
its fields, pickling and copying as a plain ``ControlOutput``, and ``dataclasses.replace``."""

from __future__ import annotations

import copy
import dataclasses
import pickle

import numpy as np

from uvms_osc import _core, eelume
from uvms_osc.control import ControlOutput
from uvms_osc.control.output import CoreControlOutput
from uvms_osc.scenarios.eelume_study import STUDY_RANK_THRESHOLD, eelume_study, study_tasks

FIELDS = (
    "task_torques",
    "projectors",
    "task_inertias",
    "controllable_bases",
    "eigenvalues",
    "transition_weights",
)


def _output():
    model = eelume.model(eelume.NOMINAL)
    sc = eelume_study(model, t_final=0.5)
    ctrl = _core.TaskPriorityController(model, study_tasks(), STUDY_RANK_THRESHOLD)
    rng = np.random.default_rng(21)
    zeta = rng.uniform(-0.3, 0.3, model.nv)
    a = [rng.uniform(-1.0, 1.0, d) for d in ctrl.dims]
    return model, np.asarray(sc.xi0, float), zeta, ctrl.compute(sc.xi0, zeta, a)


def test_core_output_is_a_control_output_with_every_documented_field():
    _, _, _, out = _output()
    assert isinstance(out, ControlOutput) and type(out) is CoreControlOutput
    assert [f.name for f in dataclasses.fields(out)] == [f.name for f in dataclasses.fields(ControlOutput)]
    assert out.n_tasks == 3 and out.ranks == [6, 6, 2]
    nv = out.tau.size
    for name in FIELDS:
        value = getattr(out, name)
        assert isinstance(value, list) and len(value) == 3, name
        assert getattr(out, name) is value, f"{name} is converted once and kept"
    assert [p.shape for p in out.projectors] == [(nv, nv)] * 3
    assert [b.shape for b in out.controllable_bases] == [(6, 6), (6, 6), (8, 2)]
    assert [w.shape for w in out.transition_weights] == [(6,), (6,), (2,)]


def test_tau_is_eq_18_of_the_lazily_formed_projectors():
    """``tau`` comes from the factor-by-factor ``N_i tau_i`` of the solve, ``projectors`` are
    formed afterwards: ``sum_i N_i tau_i + n`` with them gives ``tau`` back, and ``N_2, N_3``
    annihilate the higher tasks' ``J_i M^-1`` (dynamic consistency, eq. 9)."""
    model, xi, zeta, out = _output()
    n = model.bias_forces(xi, zeta)
    tau = sum(out.projected_torques()) + n
    np.testing.assert_allclose(tau, out.tau, rtol=0, atol=1e-10 * np.abs(out.tau).max())
    np.testing.assert_array_equal(out.projectors[0], np.eye(out.tau.size))
    M_inv = np.linalg.inv(model.mass_matrix(xi))
    for i, f in enumerate(("base", "end_effector")):
        J = model.frame_jacobian(xi, f)
        for j in range(i + 1, 3):
            X = J @ M_inv @ out.projectors[j]
            assert np.abs(X).max() < 1e-10 * np.abs(J).max() * np.abs(M_inv).max(), (i, j)


def test_core_output_pickles_copies_and_replaces_as_a_control_output():
    _, _, _, out = _output()
    for other in (pickle.loads(pickle.dumps(out)), copy.deepcopy(out), copy.copy(out)):
        assert type(other) is ControlOutput
        np.testing.assert_array_equal(other.tau, out.tau)
        assert other.ranks == out.ranks
        for name in FIELDS:
            for x, y in zip(getattr(other, name), getattr(out, name)):
                np.testing.assert_array_equal(x, y)
    tau2 = out.tau + 1.0
    r = dataclasses.replace(out, tau=tau2)
    np.testing.assert_array_equal(r.tau, tau2)
    for x, y in zip(r.projectors, out.projectors):
        np.testing.assert_array_equal(x, y)
