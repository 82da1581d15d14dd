"""The scripts in ``examples/`` run, briefly, and print sensible numbers (so they never rot).

Each script runs in a fresh interpreter, as a user would start it, with a short horizon.
"""

from __future__ import annotations

import csv
import math
import re
import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _run(script: str, *args: str) -> str:
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, f"{script} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


def _number(text: str, label: str) -> float:
    m = re.search(rf"{re.escape(label)}:?\s*([-+0-9.eE]+)", text)
    assert m, f"{label!r} not in the output:\n{text}"
    return float(m.group(1))


def test_own_vehicle_from_toml_settles_towards_upright():
    out = _run("own_vehicle_from_toml.py", "--t-final", "3")
    assert "links: ['body', 'upper_arm', 'forearm']" in out
    assert _number(out, "smallest eigenvalue of M") > 0.0  # M is SPD
    rolls = [float(r) for r in re.findall(r"roll = ([-+0-9.]+) rad", out)]
    assert len(rolls) >= 3 and all(math.isfinite(r) for r in rolls)
    assert rolls[0] == 0.3
    # Gravity below buoyancy rights the body; the damping keeps it from swinging back.
    assert abs(_number(out, "final roll")) < 0.1 * rolls[0]


def test_custom_task_and_law_tracks_the_depth():
    out = _run("custom_task_and_law.py", "--t-final", "8")
    assert "status: ok" in out
    errors = [float(e) for e in re.findall(r"depth error = ([-+0-9.eE]+) m", out)]
    assert errors[0] == -1.0  # starts 1 m above the desired depth
    final = _number(out, "final depth error")
    assert math.isfinite(final) and abs(final) < 0.05 * abs(errors[0])
    assert all(abs(b) <= abs(a) for a, b in zip(errors, errors[1:]))  # the error decreases
    assert _number(out, "final joint error") < 1e-3


def test_gain_sweep_batch_errors_fall_with_the_gain(tmp_path):
    path = tmp_path / "sweep.csv"
    out = _run(
        "gain_sweep_batch.py", "--t-final", "6", "--gains", "0.5,1,2", "--threads", "2", "--csv", str(path)
    )
    assert "status: ['ok']" in out
    with open(path) as f:
        rows = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    assert [r["kp"] for r in rows] == [0.5, 1.0, 2.0]
    for r in rows:
        assert all(math.isfinite(v) for v in r.values())
        assert r["final_error_m"] < r["initial_error_m"]
    # A stiffer critically damped PD converges faster: smaller final and RMS error.
    finals = [r["final_error_m"] for r in rows]
    rms = [r["rms_error_m"] for r in rows]
    assert finals == sorted(finals, reverse=True) and rms == sorted(rms, reverse=True)


def test_own_vehicle_from_urdf_reaches_and_plays_back(tmp_path):
    gif = tmp_path / "reach.gif"
    out = _run("own_vehicle_from_urdf.py", "--t-final", "4", "--gif", str(gif))
    assert "links: ['base_link', 'shoulder', 'upper_arm', 'elbow', 'wrist']" in out
    assert "status: ok" in out
    assert _number(out, "largest end-effector error") < 1e-3  # a 0.2 m move, tracked to < 1 mm
    assert _number(out, "largest base position error") < 1e-9
    from PIL import Image

    with Image.open(gif) as im:
        assert im.n_frames == int(_number(out, "frames"))


def _reproduce(out, *args: str) -> dict:
    import json

    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "uvms_osc.cli",
            "reproduce",
            "--study",
            str(EXAMPLES / "survey_uvms_study.toml"),
            "--out",
            str(out),
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, f"reproduce failed:\n{proc.stdout}\n{proc.stderr}"
    return json.loads((out / "summary.json").read_text())


def test_study_file_of_an_unshipped_vehicle_runs_every_pipeline(tmp_path):
    """examples/survey_uvms_study.toml (a URDF vehicle with eight thrusters and a 3-joint arm
    that the package does not ship) runs through `uvms-osc reproduce` as written, then with
    --actuators and with --rank-transition smooth, with no Python written."""
    s = _reproduce(tmp_path / "plain", "--no-figures")
    assert set(s["runs"]) == {"pd", "gsta", "pd_perfect", "gsta_perfect"}
    for name, run in s["runs"].items():
        assert run["status"] == "ok", name
        # full rank while the reach is inside the workspace, lost in the far reach (t > 24 s)
        assert 24.0 < run["t_m2_below_3"] < 34.0, name
    # x_ddot = a with the perfect model: the reachable part is tracked closely, the base holds
    assert s["runs"]["gsta_perfect"]["end_effector"]["position_m"]["reachable_part"]["max"] < 5e-3
    assert s["runs"]["pd_perfect"]["base"]["position_m"]["all"]["max"] < 1e-6
    # on the generic family's plant GSTA holds the base far better than PD
    assert s["gsta"]["base"]["position_m"]["all"]["rms"] < 0.05 * s["pd"]["base"]["position_m"]["all"]["rms"]
    # the vehicle's own limits, from its URDF and sidecar
    assert s["gsta"]["joint_effort_limits_Nm"] == [30.0, 30.0, 20.0]
    assert s["gsta"]["thrust_limit_N"] == 50.0

    a = _reproduce(tmp_path / "act", "--no-figures", "--actuators", "--runs", "gsta")
    act = a["runs"]["gsta_actuated"]
    assert act["status"] == "ok" and act["actuators"]["limits_respected"]
    assert act["actuators"]["max_abs_u"]["thrusters_N"] <= 50.0

    t = _reproduce(tmp_path / "smooth", "--rank-transition", "smooth", "--runs", "gsta", "--animate")
    assert t["rank_transition"] == "smooth" and set(t["runs"]) == {"gsta", "gsta_hard"}
    assert t["transition_comparison"]["gsta"]["t_transition_hard"] > 24.0
    for fig in ("fig3_references.png", "fig5_end_effector_errors.png", "ranks.png", "gsta.gif"):
        assert (tmp_path / "smooth" / fig).stat().st_size > 1000, fig
