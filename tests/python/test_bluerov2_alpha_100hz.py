"""The BlueROV2-Alpha study with its controller at 100 Hz (docs/bluerov2_alpha.md, "At 100 Hz").

With the control period at 10 ms, the jaw-tip rank threshold tuned at 500 Hz (0.1) lets the
sampled loop cycle through the stretched-arm singularity in the far reach; the 100 Hz
threshold (0.4) parks the arm at the reach as the 500 Hz loop does, and changes nothing
while the target is reachable. The plant step is the implicit one at 10 ms (one step per
control update), so these runs are quick.
"""

from __future__ import annotations

import numpy as np
import pytest

from uvms_osc import studies
from uvms_osc.vehicles import bluerov2_alpha as vehicle

RUNS = ("pd", "gsta", "pd_perfect", "gsta_perfect")
#: the jaw-tip rank threshold of the study file (tuned at 500 Hz) and the one for 100 Hz
THRESHOLDS = {"500 Hz": 0.1, "100 Hz": 0.4}
SPEC = studies.load("bluerov2-alpha")
T_FAR = SPEC.references["end_effector"]["times"][4]  # the start of the far reach
REACH = 0.41  # shoulder axis to jaw tip, m
JOINT_EFFORT = 10.0  # the Alpha's shoulder and elbow limits, N m (docs/bluerov2_alpha.md)


def _spec(threshold):
    run = {"dt": 0.01, "integrator": "implicit", "control_dt": 0.01}
    run["rank_threshold"] = [5e-3, threshold, 5e-3]  # base, jaw tip, joints
    return studies.load("bluerov2-alpha", {"run": run})


@pytest.fixture(scope="module")
def runs():
    out = {}
    for label, thr in THRESHOLDS.items():
        spec = _spec(thr)
        out[label] = {name: studies.run_case(spec, name, diagnostics_every=0) for name in RUNS}
    return out


def _far(res):
    return res.t >= T_FAR


def _switches(res):
    rank = res.tasks[1].rank[_far(res)]
    return int(np.count_nonzero(np.diff(rank)))


def _shoulder_to_tip(res):
    model = vehicle.model()
    x = res.xi[-1]
    return float(np.linalg.norm(model.frame_pose(x, "end_effector")[0] - model.frame_pose(x, "upper_arm")[0]))


def test_the_500hz_threshold_cycles_through_the_singularity_at_100hz(runs):
    res = runs["500 Hz"]["gsta_perfect"]
    assert res.status == "ok"  # the implicit step survives it; RK4 at 0.5 ms does not
    assert _switches(res) > 20  # m_2 flips between 3 and 2 for the whole far reach
    # on a perfect model the GSTA integrator has nothing to compensate: this is windup,
    # gathered each time the radial direction comes back
    assert np.linalg.norm(res.tasks[1].v[_far(res)], axis=1).max() > 20.0
    assert np.abs(res.tau[_far(res)][:, 6:]).max() > 10 * JOINT_EFFORT
    assert _switches(runs["500 Hz"]["pd_perfect"]) > 10  # PD cycles too, with no integrator


def test_the_100hz_threshold_parks_the_arm_at_the_reach(runs):
    for name, res in runs["100 Hz"].items():
        assert res.status == "ok", name
        assert _switches(res) <= 5, name
        assert res.tasks[1].rank[-1] == 2, name  # the radial direction is dropped at the end
        assert _shoulder_to_tip(res) == pytest.approx(REACH, abs=0.015), name  # stretched, not folded
        assert np.abs(res.tau[_far(res)][:, 6:]).max() < JOINT_EFFORT, name
    v = runs["100 Hz"]["gsta_perfect"].tasks[1].v
    assert np.linalg.norm(v, axis=1).max() < 5.0  # no windup on the perfect model


def test_the_threshold_does_not_touch_the_reachable_part(runs):
    for name in RUNS:
        a, b = runs["500 Hz"][name], runs["100 Hz"][name]
        early = a.t < T_FAR
        assert a.tasks[1].rank[early].min() == 3, name  # the jaw-tip eigenvalues stay above 0.4
        np.testing.assert_array_equal(a.xi[early], b.xi[early], err_msg=name)
