"""The study package: the registry of kinds (``from_spec`` inverts ``native_spec``), the
loader's overrides and defaults, and the engine on a study that is not shipped."""

from __future__ import annotations

import json

import numpy as np
import pytest

import uvms_osc
from uvms_osc import GSTA, PD, FrameTask, JointTask, PositionTask, studies
from uvms_osc.currents import ConstantCurrent, SinusoidalCurrent
from uvms_osc.studies import from_spec, register, registered
from uvms_osc.trajectories import JointReference, MinJerkWaypoints, PoseReference


def _pieces():
    return [
        ("task", FrameTask("end_effector")),
        ("task", PositionTask("tool")),
        ("task", JointTask()),
        ("law", PD([1.0, 2.0, 3.0], 0.5)),
        ("law", GSTA(A=2.0, B=[1.0, 2.0, 3.0], L=0.5, Omega=1.5, eps=0.02, v0=[0.1, 0.2, 0.3])),
        ("reference", PoseReference([1.0, 2.0, 3.0], [0.0, 1.0, 0.0, 0.0], velocity=[0.1, 0.0, 0.0])),
        ("reference", JointReference([0.1, 0.2], [0.0, 1.0])),
        ("reference", MinJerkWaypoints([0.0, 2.0, 5.0], np.eye(3), [[0, 0, 0], [0, 0, 0.5], [0.2, 0, 0]])),
        ("current", ConstantCurrent([0.1, 0.0, -0.2])),
        ("current", SinusoidalCurrent([0.1, 0, 0], [0, 0.2, 0], 8.0, 0.3)),
    ]


@pytest.mark.parametrize(
    "category,obj", _pieces(), ids=lambda x: type(x).__name__ if not isinstance(x, str) else x
)
def test_from_spec_inverts_native_spec(category, obj):
    spec = obj.native_spec()
    again = from_spec(category, spec)
    assert type(again) is type(obj)
    assert again.native_spec() == spec  # the same piece, as far as the native core can tell


def test_a_file_style_table_builds_a_law():
    law = from_spec("law", {"kind": "gsta", "A": 1.0, "B": 1.0, "L": 1.0, "Omega": 1.0, "eps": 0.01})
    assert isinstance(law, GSTA) and law.eps == 0.01
    with pytest.raises(ValueError, match=r"law\.kind: unknown law kind 'lqr'"):
        from_spec("law", {"kind": "lqr"})
    with pytest.raises(ValueError, match=r"law\.K: unknown key"):
        from_spec("law", {"kind": "pd", "kp": 1.0, "kd": 1.0, "K": 2.0})
    with pytest.raises(ValueError, match=r"law\.kd: required"):
        from_spec("law", {"kind": "pd", "kp": 1.0})


class Slower(PD):
    """A user law: PD with half the acceleration (no native_spec of its own)."""

    def command(self, t, error, error_rate, x_ddot_d):
        return 0.5 * super().command(t, error, error_rate, x_ddot_d)


def test_user_kinds_register_and_keep_the_exact_class_rule():
    register("law", "slower_pd", Slower, replace=True)
    assert "slower_pd" in registered("law")
    law = from_spec("law", {"kind": "slower_pd", "kp": 2.0, "kd": 1.0})
    assert type(law) is Slower
    assert law.native_spec() is None  # a subclass runs through uvms_osc.simulate, never mirrored
    with pytest.raises(ValueError, match="already registered"):
        register("law", "pd", Slower)


def test_overrides_layer_over_the_file_and_defaults_fill_in():
    base = studies.load("eelume")
    assert base.run.dt == 0.01 and base.allocation["enabled"] is False
    s = studies.load(
        "eelume", [{"run": {"t_final": 0.0}}, "run.rank_threshold=0.0", {"tasks[2]": {"dim": 8}}]
    )
    assert s.run.t_final == 0.0 and s.run.rank_threshold == 0.0  # falsy values honoured
    assert s.tasks[2]["dim"] == 8
    assert s.metrics["t_settle"] == studies.DEFAULTS["metrics"]["t_settle"]
    again = studies.StudySpec.from_dict(s.to_dict())
    assert again.to_dict() == s.to_dict()  # plain data round-trips
    json.dumps(s.to_dict())  # and is JSON


def test_runs_carry_their_models_and_study():
    spec = studies.load("eelume", {"run": {"t_final": 0.2}})
    res = studies.run_case(spec, "gsta", diagnostics_every=0)
    m = res.metadata
    plant = uvms_osc.Model.from_dict(m["plant_model"])
    assert plant.to_dict() == uvms_osc.eelume.model(uvms_osc.eelume.PERTURBED).to_dict()
    assert uvms_osc.Model.from_dict(m["estimate_model"]).to_dict() == uvms_osc.eelume.model().to_dict()
    assert studies.StudySpec.from_dict(m["study"]).roles == ["base", "end_effector", "posture"]
    assert m["run"] == "gsta" and m["law"] == "gsta"


def test_variants_a_study_lacks_are_refused_with_the_reason(tmp_path):
    spec = studies.load("eelume", {"run": {"t_final": 0.1}})
    with pytest.raises(ValueError, match="unknown run 'lqr'"):
        studies.run(spec, runs=["lqr"], verbose=False)
    with pytest.raises(ValueError, match="jobs"):
        studies.run(spec, runs=["pd"], jobs=0, verbose=False)
