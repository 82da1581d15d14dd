"""3-D playback, headless: the file is written, playable, and has the frames asked for."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from PIL import Image

import uvms_osc
from uvms_osc import animation, cli
from uvms_osc.scenarios.bluerov2_alpha import bluerov2_alpha_scenario
from uvms_osc.vehicles import bluerov2_alpha


@pytest.fixture(scope="module")
def short_run():
    """1 s of the BlueROV2-Alpha scenario (GSTA, perturbed plant), natively."""
    estimate = bluerov2_alpha.model()
    plant = bluerov2_alpha.model(bluerov2_alpha.PERTURBED)
    sc = bluerov2_alpha_scenario(estimate, t_final=1.0)
    ctrl = uvms_osc.TaskPriorityController(estimate, sc.tasks, rank_threshold=sc.rank_threshold)
    sim = uvms_osc.Simulator(plant, ctrl, sc.laws("gsta"), sc.references, sc.xi0, sc.zeta0, 1.0, sc.dt)
    sim.run()
    return sim.result(), estimate


def test_gif_has_the_frames_asked_for(short_run, tmp_path):
    res, model = short_run
    path = tmp_path / "run.gif"
    n = animation.animate(res, model, path, fps=10, every=40, base_box=cli.BLUEROV2_BOX)
    assert n == int(np.ceil(res.t.size / 40)) == 13
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == n
        assert im.info["duration"] == pytest.approx(100, abs=1)  # 10 fps


def test_mp4_through_imageio_ffmpeg(short_run, tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")  # the test extra has it
    res, model = short_run
    path = tmp_path / "run.mp4"
    n = animation.animate(res, model, path, fps=25, every=50)
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(path))
    assert frames == n == 10 and seconds == pytest.approx(0.4, abs=0.05)


def test_a_missing_mp4_writer_names_the_extra(short_run, tmp_path, monkeypatch):
    res, model = short_run
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails
    with pytest.raises(animation.MissingWriterError, match=r"imageio-ffmpeg.*uvms-osc\[animation\]"):
        animation.animate(res, model, tmp_path / "x.mp4")
    with pytest.raises(ValueError, match=r"\.gif or \.mp4"):
        animation.animate(res, model, tmp_path / "x.avi")


def test_cli_animate_a_saved_run_by_its_prefix_or_its_file_name(short_run, tmp_path, capsys):
    """The model comes from the run (its plant_model), the prefix and the .npz both work."""
    res, model = short_run
    res.metadata["plant_model"] = bluerov2_alpha.model(bluerov2_alpha.PERTURBED).to_dict()
    res.metadata["study"] = {
        "name": "bluerov2_alpha",
        "tasks": [{"role": "base", "frame": "base_link"}, {"role": "end_effector", "frame": "end_effector"}],
        "animation": {"box": list(cli.BLUEROV2_BOX), "title": "BlueROV2-Alpha"},
    }
    res.save(str(tmp_path / "runs" / "gsta"))
    for i, run in enumerate((tmp_path / "runs" / "gsta", tmp_path / "runs" / "gsta.npz")):
        out = tmp_path / f"gsta{i}.gif"
        argv = ["animate", str(run), "--out", str(out), "--every", "100", "--fps", "5"]
        assert cli.main(argv) == 0
        with Image.open(out) as im:
            assert im.n_frames == 5
        assert "5 frames" in capsys.readouterr().out
    assert not (tmp_path / "runs" / "gsta.npz.npz").exists()
    # the rebuilt model is the stored one, number for number
    loaded = uvms_osc.SimulationResult.load(str(tmp_path / "runs" / "gsta"))
    assert animation.model_of(loaded).to_dict() == res.metadata["plant_model"]


def test_cli_animate_an_old_run_without_its_model_says_how_to_rerun(short_run, tmp_path, capsys):
    res, _ = short_run
    res.metadata.pop("plant_model", None)
    res.metadata.update({"vehicle": "bluerov2_alpha", "run": "gsta"})
    res.save(str(tmp_path / "old"))
    assert cli.main(["animate", str(tmp_path / "old.npz"), "--out", str(tmp_path / "x.gif")]) == 2
    err = capsys.readouterr().err
    assert "no plant model in its metadata" in err
    assert "uvms-osc reproduce --study bluerov2-alpha --runs gsta" in err
    assert not (tmp_path / "x.gif").exists()


def test_segments_follow_the_tree():
    pairs = animation.link_segments(bluerov2_alpha.model())
    assert ("base_link", "shoulder") in pairs and ("upper_arm", "elbow") in pairs
    assert ("wrist", "end_effector") in pairs  # the jaw tip, merged into the wrist
