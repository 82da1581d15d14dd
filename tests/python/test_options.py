"""The run-options record: validation, the legacy keyword layering, plain data."""

from __future__ import annotations

import numpy as np
import pytest

import uvms_osc
from uvms_osc import RunOptions, eelume
from uvms_osc.options import _UNSET, resolve


def test_defaults_and_derived_counts():
    o = RunOptions(dt=0.01, t_final=60)
    assert (o.integrator, o.control_dt, o.record) == ("euler", None, "control")
    assert o.n_steps == 6000 and o.control_every == 1 and o.control_period == 0.01
    # a decimal period that is not an exact binary multiple still counts as one
    p = RunOptions(dt=0.1, t_final=3.0, control_dt=0.3)
    assert 0.3 / 0.1 != 3 and p.control_every == 3 and p.n_steps == 30


@pytest.mark.parametrize(
    ("kwargs", "kind", "match"),
    [
        ({"dt": 0.0, "t_final": 1.0}, ValueError, r"RunOptions\.dt"),
        ({"dt": float("nan"), "t_final": 1.0}, ValueError, r"RunOptions\.dt"),
        ({"dt": "0.01", "t_final": 1.0}, TypeError, r"RunOptions\.dt"),
        ({"dt": True, "t_final": 1.0}, TypeError, r"RunOptions\.dt"),
        ({"dt": 0.01, "t_final": -1.0}, ValueError, r"RunOptions\.t_final"),
        ({"dt": 0.01, "t_final": float("inf")}, ValueError, r"RunOptions\.t_final"),
        ({"dt": 0.01, "t_final": 1.0, "integrator": "leapfrog"}, ValueError, r"RunOptions\.integrator"),
        ({"dt": 0.01, "t_final": 1.0, "control_dt": 0.015}, ValueError, r"integer multiple of dt"),
        ({"dt": 0.01, "t_final": 1.0, "control_dt": 0.005}, ValueError, r"integer multiple of dt"),
        ({"dt": 0.01, "t_final": 1.0, "control_dt": -0.02}, ValueError, r"RunOptions\.control_dt"),
        ({"dt": 0.01, "t_final": 1.0, "record": "all"}, ValueError, r"RunOptions\.record"),
        ({"dt": 0.01, "t_final": 1.0, "rank_transition": "soft"}, ValueError, r"rank_transition"),
        ({"dt": 0.01, "t_final": 1.0, "rank_threshold": ["a"]}, TypeError, r"rank_threshold"),
    ],
)
def test_bad_values_name_the_field(kwargs, kind, match):
    with pytest.raises(kind, match=match):
        RunOptions(**kwargs)


def test_legacy_keywords_layer_over_the_record_and_falsy_values_are_honoured():
    base = RunOptions(dt=0.01, t_final=60.0, integrator="rk4")
    assert resolve(base) is base
    assert resolve(base, t_final=0.0).t_final == 0.0  # not replaced by the default
    assert resolve(base, t_final=_UNSET, dt=_UNSET) == base
    assert resolve(None, t_final=2.0, dt=0.5).n_steps == 4
    with pytest.raises(ValueError, match=r"RunOptions\.dt"):
        resolve(base, dt=0)
    with pytest.raises(TypeError, match="missing t_final and dt"):
        resolve(None)
    with pytest.raises(TypeError, match="options: expected a uvms_osc.RunOptions"):
        resolve({"dt": 0.01})
    with pytest.raises(TypeError, match="no field wobble"):
        base.replace(wobble=1)


def test_plain_data_round_trip_and_unknown_keys():
    o = RunOptions(
        dt=0.01,
        t_final=5.0,
        control_dt=0.05,
        record="step",
        current=[0.1, 0.0, 0.0],
        rank_threshold=[5e-3, 1e-3, 1e-6],
        rank_transition="smooth",
        transition_width=0.5,
    )
    d = o.to_dict()
    assert d["rank_threshold"] == [5e-3, 1e-3, 1e-6] and "allocator" not in d
    assert RunOptions.from_dict(d) == o
    with pytest.raises(ValueError, match=r"study\.run\.ddt: unknown run option"):
        RunOptions.from_dict({"dt": 0.01, "t_final": 1.0, "ddt": 1}, path="study.run")
    with pytest.raises(ValueError, match=r"options\.t_final: required"):
        RunOptions.from_dict({"dt": 0.01})
    with pytest.raises(ValueError, match=r"options: RunOptions\.control_dt"):
        RunOptions.from_dict({"dt": 0.01, "t_final": 1.0, "control_dt": 0.011})
    alloc = uvms_osc.ThrusterAllocator(eelume.model(eelume.NOMINAL))
    with pytest.raises(TypeError, match="not plain data"):
        RunOptions(dt=0.01, t_final=1.0, allocator=alloc).to_dict()


def test_controller_settings_build_and_check_a_controller():
    o = RunOptions(dt=0.01, t_final=1.0, rank_threshold=5e-3, rank_transition="smooth", transition_width=0.25)
    tasks = [uvms_osc.FrameTask("base"), uvms_osc.FrameTask("end_effector"), uvms_osc.JointTask()]
    ctrl = uvms_osc.TaskPriorityController(eelume.model(eelume.NOMINAL), tasks, **o.controller_settings())
    assert ctrl.rank_transition == "smooth"
    assert np.allclose(ctrl.rank_thresholds, 5e-3) and np.allclose(ctrl.transition_widths, 0.25)
    o.check_controller(ctrl)  # agrees
    RunOptions(dt=0.01, t_final=1.0).check_controller(ctrl)  # nothing set: nothing to disagree with
    with pytest.raises(ValueError, match="rank_transition is 'hard'"):
        o.replace(rank_transition="hard").check_controller(ctrl)
    with pytest.raises(ValueError, match="rank_threshold"):
        o.replace(rank_threshold=1e-6).check_controller(ctrl)
    with pytest.raises(ValueError, match="transition_width"):
        o.replace(transition_width=0.5).check_controller(ctrl)
    hard = uvms_osc.TaskPriorityController(eelume.model(eelume.NOMINAL), tasks, rank_threshold=5e-3)
    # a hard transition has no width, so a width set in the options cannot disagree with it
    RunOptions(dt=0.01, t_final=1.0, rank_threshold=5e-3, transition_width=0.5).check_controller(hard)
