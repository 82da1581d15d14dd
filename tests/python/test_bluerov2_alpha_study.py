"""The BlueROV2-Alpha scenario and study: what docs/bluerov2_alpha.md claims, as checks."""

from __future__ import annotations

import json

import numpy as np
import pytest

from uvms_osc import cli, studies
from uvms_osc.studies.metrics import summarize
from uvms_osc.vehicles import bluerov2_alpha as vehicle

SPEC = studies.load("bluerov2-alpha")
#: the start of the far reach (the study's fifth end-effector waypoint)
T_FAR = SPEC.references["end_effector"]["times"][4]
#: the reach from the shoulder-pitch axis to the jaw tip (m)
REACH = 0.41


@pytest.fixture(scope="module")
def runs():
    return {name: studies.run_case(SPEC, name, diagnostics_every=0) for name in studies.default_runs(SPEC)}


def shoulder_to_tip(res):
    model = vehicle.model()
    return np.array(
        [
            np.linalg.norm(model.frame_pose(x, "end_effector")[0] - model.frame_pose(x, "upper_arm")[0])
            for x in res.xi
        ]
    )


def test_perfect_model_tracks_until_the_far_reach(runs):
    for name in ("pd_perfect", "gsta_perfect"):
        res = runs[name]
        early = res.t < T_FAR
        assert res.status == "ok"
        assert np.max(np.abs(res.tasks[1].error[early])) < 2e-3  # x_ddot = a: the reference is followed
        assert np.max(np.abs(res.tasks[0].error[:, :3])) < 1e-9  # the base holds station exactly


def test_rank_loss_only_beyond_the_reach(runs):
    for name, res in runs.items():
        rank = res.tasks[1].rank
        assert rank[res.t < T_FAR].min() == 3, name  # full rank while reachable
        assert rank[-1] == 2, name  # the radial direction is lost at the end
        d = shoulder_to_tip(res)[-1]
        assert d == pytest.approx(REACH, abs=5e-3), name  # stretched out, not folded


def test_gsta_beats_pd_on_the_perturbed_plant(runs):
    s_pd, s_gsta = summarize(runs["pd"]), summarize(runs["gsta"])
    pd_ee = s_pd["end_effector"]["position_m"]["reachable_part"]["rms"]
    gsta_ee = s_gsta["end_effector"]["position_m"]["reachable_part"]["rms"]
    assert gsta_ee < pd_ee / 4
    assert s_gsta["base"]["position_m"]["all"]["rms"] < s_pd["base"]["position_m"]["all"]["rms"]


def test_cli_reproduce_writes_the_summary_and_figures(tmp_path):
    out = tmp_path / "b"
    code = cli.main(
        [
            "reproduce",
            "--scenario",
            "bluerov2-alpha",
            "--out",
            str(out),
            "--t-final",
            "1",
            "--runs",
            "pd,gsta",
        ]
    )
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "bluerov2-alpha" and set(summary["runs"]) == {"pd", "gsta"}
    assert summary["dt"] == pytest.approx(SPEC.run.dt)
    for fig in ("fig3_references.png", "fig4_base_errors.png", "fig5_end_effector_errors.png", "ranks.png"):
        assert (out / fig).stat().st_size > 0
    assert (out / "runs" / "gsta.npz").exists()
