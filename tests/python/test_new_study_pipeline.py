"""A vehicle that is not shipped, through every pipeline from one generated study file, with
no Python written (issue 16): ``new-study`` on the Heron example ROV (8 thrusters, a 3-joint
arm, z up), then ``reproduce`` (as written, ``--actuators``, ``--rank-transition smooth``),
``robustness`` on threads and on Dask (byte-identical ``cases.csv``), a row re-run alone,
``animate`` of a run by its file name; and a user study from an entry point on Dask workers."""

from __future__ import annotations

import json
import math
import os
import re
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import uvms_osc
from uvms_osc import studies
from uvms_osc.cli import main
from uvms_osc.studies import new_study

HERON = Path(__file__).resolve().parents[2] / "examples" / "heron_rov"
URDF, HYDRO = str(HERON / "heron_rov.urdf"), str(HERON / "heron_rov.hydro.toml")


def _summary(out):
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    d = tmp_path_factory.mktemp("heron")
    path = str(d / "study.toml")
    assert main(["new-study", "--urdf", URDF, "--hydrodynamics", HYDRO, "--out", path]) == 0
    return d, path


def test_new_study_writes_a_study_derived_from_the_model(generated):
    _, path = generated
    spec = studies.load(path)
    model = uvms_osc.Model.from_urdf(URDF, hydrodynamics=HYDRO)
    assert spec.roles == ["base", "end_effector", "posture"]
    # the base task on the root link; the deepest frame (the tool tip), as a position task:
    # three joints cannot also hold its attitude
    assert [t["frame"] for t in spec.tasks[:2]] == ["hull", "tool"]
    assert spec.tasks[1]["kind"] == "position" and spec.tasks[2]["kind"] == "joint"
    # the start is within the URDF's joint limits (+-2.6 rad)
    theta0 = np.array(spec.initial_state["joints"])
    assert theta0.shape == (3,) and np.all(np.abs(theta0) < 2.6)
    # gains: kp = 0.1 x thruster capacity / mass-matrix diagonal, recomputed here
    xi0 = np.concatenate([np.zeros(3), [1.0, 0, 0, 0], theta0])
    B = model.thruster_matrix(xi0)[:6]
    cap = np.abs(B) @ np.full(B.shape[1], 50.0)  # the sidecar's +-50 N
    want = np.clip(0.1 * cap / np.diag(model.mass_matrix(xi0))[:6], 0.05, 4.0)
    pd_base = spec.laws["pd"]["base"]
    np.testing.assert_allclose(pd_base["kp"], want, rtol=0.02)  # written to 2 digits
    np.testing.assert_allclose(pd_base["kd"], 2.0 * np.sqrt(pd_base["kp"]), rtol=0.01)
    # the thrusters give an allocation; the step is one the search tried
    assert spec.allocation["enabled"] and model.n_thrusters == 8
    assert spec.run.dt in new_study.DT_CANDIDATES
    # thresholds below the start's eigenvalues, so the start has full rank
    ctrl = uvms_osc.TaskPriorityController(
        model, studies.build.tasks(spec, model), rank_threshold=[1e-12] * 3
    )
    ev = ctrl.compute(xi0, np.zeros(model.nv), [np.zeros(6), np.zeros(3), np.zeros(3)]).eigenvalues
    for i in (0, 1):
        assert spec.run.rank_threshold[i] < np.min(ev[i])


def test_reproduce_as_written_then_actuated_and_smooth(generated):
    d, path = generated
    out = str(d / "rep")
    assert main(["reproduce", "--study", path, "--out", out]) == 0
    s = _summary(out)
    runs = s["runs"]
    assert set(runs) >= {"pd", "gsta", "pd_perfect", "gsta_perfect", "pd_actuated", "gsta_actuated"}
    assert all(r["status"] == "ok" for r in runs.values())
    ee = {k: r["end_effector"]["position_m"]["all"]["rms"] for k, r in runs.items()}
    # the reach is inside the workspace: the perfect model gets there (sub-mm RMS)
    assert ee["pd_perfect"] < 1e-3 and ee["gsta_perfect"] < 1e-3
    # and on the perturbed plant GSTA tracks better than PD (the paper's point)
    assert ee["gsta"] < ee["pd"]
    assert os.path.getsize(os.path.join(out, "fig5_end_effector_errors.png")) > 10_000
    smooth = str(d / "smooth")
    argv = ["reproduce", "--study", path, "--out", smooth, "--no-figures", "--t-final", "6"]
    assert main([*argv, "--actuators", "--rank-transition", "smooth", "--runs", "pd,gsta"]) == 0
    runs = _summary(smooth)["runs"]
    assert {"pd", "gsta", "pd_hard", "gsta_hard", "pd_actuated", "gsta_actuated"} <= set(runs)
    assert all(r["status"] == "ok" for r in runs.values())


def test_animate_a_run_by_its_file_name(generated):
    from PIL import Image

    d, _ = generated
    run = d / "rep" / "runs" / "gsta.npz"
    if not run.exists():
        pytest.skip("needs test_reproduce_as_written_then_actuated_and_smooth's runs")
    gif = str(d / "gsta.gif")
    assert main(["animate", str(run), "--out", gif, "--every", "100"]) == 0
    with Image.open(gif) as im:
        assert im.n_frames == math.ceil(uvms_osc.SimulationResult.load(str(run)[:-4]).t.size / 100)


def test_robustness_threads_and_dask_give_the_same_bytes_and_a_row_reruns(generated):
    pytest.importorskip("distributed")
    d, path = generated
    argv = ["robustness", "--study", path, "--family", "generic", "--cases", "2", "--scales", "0", "1"]
    argv += ["--t-final", "3", "--no-progress", "--no-figures"]
    threads, dask = str(d / "rt"), str(d / "rd")
    assert main([*argv, "--out", threads]) == 0
    assert main([*argv, "--out", dask, "--scheduler", "dask", "--workers", "2"]) == 0
    with (
        open(os.path.join(threads, "cases.csv"), "rb") as a,
        open(os.path.join(dask, "cases.csv"), "rb") as b,
    ):
        assert a.read() == b.read()
    df = pd.read_csv(os.path.join(threads, "cases.csv"))
    # columns by role: the base pose, the end-effector position (a 3-D task: no attitude)
    assert list(df.columns[5:8]) == ["base_position_rms", "base_attitude_rms", "end_effector_position_rms"]
    assert "hull_mass_factor" in df.columns and (df["status"] == "ok").all()
    assert (df[df["scale"] == 0.0]["end_effector_position_rms"] < 1e-3).all()
    s = _summary(threads)
    assert s["study"] == "heron_rov" and s["rank_task"] == "end_effector"
    # a row re-run alone, from the campaign directory (its study and the case's seed)
    assert main(["robustness", "--out", threads, "--rerun", "1", "1", "gsta"]) == 0
    res = uvms_osc.SimulationResult.load(os.path.join(threads, "runs", "scale1_case1_gsta"))
    row = df[(df["scale"] == 1.0) & (df["case"] == 1) & (df["law"] == "gsta")].iloc[0]
    assert float(np.max(np.abs(res.tau))) == row["max_abs_tau"]
    full = res.tasks[1].rank == 3
    e = np.linalg.norm(res.tasks[1].error[full], axis=1)
    assert float(np.sqrt(np.mean(e**2))) == row["end_effector_position_rms"]
    assert res.metadata["plant_model"] != res.metadata["estimate_model"]  # a perturbed plant


_PLUGIN = '''
import os
from uvms_osc import studies
from uvms_osc.studies import new_study
from uvms_osc.control.laws import PD

def critically_damped(kp):
    """A PD law given by its stiffness alone: kd = 2 sqrt(kp)."""
    import numpy as np
    kp = np.asarray(kp, dtype=float)
    return PD(kp, 2.0 * np.sqrt(kp))

def study():
    studies.register("law", "critically_damped", critically_damped, replace=True)
    return os.path.join(os.path.dirname(__file__), "heron_plugin.toml")
'''


def test_a_user_study_from_an_entry_point_runs_on_dask_workers(tmp_path, monkeypatch):
    """An installed package registers a study and a law kind under the entry-point group
    ``uvms_osc.studies``; the campaign finds the study by name, and the Dask worker processes
    build the law from the same entry point (the table is the threads scheduler's)."""
    pytest.importorskip("distributed")
    from uvms_osc import robustness as rb
    from uvms_osc.studies import plugins

    site = tmp_path / "site"
    site.mkdir()
    (site / "heron_plugin.py").write_text(_PLUGIN)
    study_file = site / "heron_plugin.toml"
    new_study.new_study(URDF, str(study_file), HYDRO, name="heron_plugin", check_dt=False)
    text, n = re.subn(
        r'end_effector = \{ kind = "pd", kp = ([^,]+), kd = [^ ]+ \}',
        r'end_effector = { kind = "critically_damped", kp = \1 }',
        study_file.read_text(),
    )
    assert n == 1
    study_file.write_text(text)
    dist = site / "heron_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: heron-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[uvms_osc.studies]\nheron_plugin = heron_plugin:study\n")
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(site), *sys.path]))
    assert "heron_plugin" in plugins.entry_points()
    kw = {"cases": 1, "scales": (1.0,), "t_final": 2.0, "progress": False, "study": "heron_plugin"}
    threads = rb.Study(**kw).run()
    assert threads["status"].eq("ok").all() and len(threads) == 2
    dask = rb.Study(**kw, scheduler="dask", workers=2, chunk_size=1).run()
    assert dask.to_csv(index=False) == threads.to_csv(index=False)
    # reproduce finds it by name too
    out = str(tmp_path / "rep")
    argv = [
        "reproduce",
        "--study",
        "heron_plugin",
        "--runs",
        "gsta_perfect",
        "--no-figures",
        "--t-final",
        "1",
    ]
    assert main([*argv, "--out", out]) == 0
    assert _summary(out)["study"] == "heron_plugin"
    # the law is the plug-in's: a critically damped PD (kd = 2 sqrt(kp))
    law = studies.from_spec("law", {"kind": "critically_damped", "kp": 4.0})
    assert isinstance(law, uvms_osc.PD) and float(np.ravel(law.kd)[0]) == 4.0


def test_the_shipped_example_is_what_new_study_writes(generated):
    """examples/heron_rov/heron_rov.toml is new-study's output (numbers parsed, to a few ulp;
    only the relative paths to the URDF differ)."""
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+

    from helpers import assert_same_numbers

    _, path = generated
    with open(path, "rb") as f:
        fresh = tomllib.load(f)
    with open(HERON / "heron_rov.toml", "rb") as f:
        shipped = tomllib.load(f)
    for d in (fresh, shipped):
        d["vehicle"]["urdf"] = os.path.basename(d["vehicle"]["urdf"])
        d["vehicle"]["hydrodynamics"] = os.path.basename(d["vehicle"]["hydrodynamics"])
    assert_same_numbers(fresh, shipped)
