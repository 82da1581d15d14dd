"""Robustness campaigns (``uvms_osc.robustness``): the plant families, the table, the
schedulers (bitwise the same on threads, any thread count or chunk size, and a Dask
LocalCluster of two worker processes), diverging plants, Ctrl-C, the command line."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pandas as pd
import pytest

from random_models import random_model_dict
from uvms_osc import Model, eelume
from uvms_osc import robustness as rb
from uvms_osc.robustness import runner
from uvms_osc.study import run_study_case, summarize

NOMINAL_SPEC = eelume.spec(eelume.NOMINAL)


class _Ones:
    """A stand-in generator whose every uniform draw is the upper end: u = 1."""

    def uniform(self, low=0.0, high=1.0, size=None):
        return np.full(size, float(high)) if size is not None else float(high)


# ----------------------------------------------------------------------------- sampling
def test_scale_zero_is_the_nominal_model_exactly():
    for fams in (["table1"], ["restoring"], ["generic"], ["table1", "restoring", "current"]):
        s = rb.sample_plant(NOMINAL_SPEC, fams, 0.0, rb.case_seed(3, 7))
        assert json.dumps(s.spec) == json.dumps(NOMINAL_SPEC), fams
        if "current" in fams:
            assert s.current == [0.0, 0.0, 0.0]


def test_table1_corner_u_equals_one_is_the_papers_perturbed_plant():
    s = rb.PlantSample(spec=json.loads(json.dumps(NOMINAL_SPEC)))
    rb.Table1().apply(s, _Ones(), 1.0)
    want = eelume.spec(eelume.PERTURBED)
    for got_l, want_l in zip(s.spec["links"], want["links"]):
        np.testing.assert_allclose(got_l["added_mass"], want_l["added_mass"], rtol=1e-13, atol=0)
        for k, v in want_l["damping"].items():
            if isinstance(v, float):
                assert got_l["damping"][k] == pytest.approx(v, rel=1e-13), k
    for c in rb.TABLE1_COEFFICIENTS:
        assert s.factors[c] == pytest.approx(getattr(eelume.PERTURBED, c), rel=1e-13)


def test_table1_draws_are_log_uniform_between_the_ratios():
    ratios = {c: getattr(eelume.PERTURBED, c) / getattr(eelume.NOMINAL, c) for c in rb.TABLE1_COEFFICIENTS}
    scale = 1.5
    us = {c: [] for c in ratios}
    for case in range(600):
        f = rb.sample_plant(NOMINAL_SPEC, ["table1"], scale, rb.case_seed(11, case)).factors
        for c, r in ratios.items():
            us[c].append(math.log(f[c] / getattr(eelume.NOMINAL, c)) / (scale * math.log(r)))
    for c, u in us.items():
        u = np.array(u)
        assert u.min() >= -1.0 - 1e-12 and u.max() <= 1.0 + 1e-12, c
        # U(-1, 1): mean 0, variance 1/3 (600 draws: standard errors 0.024 and 0.012)
        assert abs(u.mean()) < 0.1 and abs(u.var() - 1 / 3) < 0.05, c
    # independent per coefficient
    assert abs(np.corrcoef(us["C_A"], us["C_dC"])[0, 1]) < 0.15


def test_restoring_and_current_bounds():
    scale = 2.0
    speeds, headings = [], []
    for case in range(200):
        s = rb.sample_plant(NOMINAL_SPEC, ["restoring", "current"], scale, rb.case_seed(5, case))
        for nom, got in zip(NOMINAL_SPEC["links"], s.spec["links"]):
            assert abs(got["volume"] / nom["volume"] - 1.0) <= 0.03 * scale + 1e-15
            assert abs(got["com"][0] - nom["com"][0]) <= 0.010 * scale + 1e-15
            assert abs(got["com"][2] - nom["com"][2]) <= 0.010 * scale + 1e-15
            assert got["com"][1] == nom["com"][1] and got["mass"] == nom["mass"]
        v = np.array(s.current)
        assert v[2] == 0.0
        speeds.append(np.linalg.norm(v))
        headings.append(math.atan2(v[1], v[0]))
        assert s.factors["current_speed"] == pytest.approx(np.linalg.norm(v), rel=1e-12)
    assert max(speeds) <= 0.3 * scale and max(speeds) > 0.5 * 0.3 * scale
    # a random horizontal direction: every quadrant gets some
    assert len({int((h + math.pi) // (math.pi / 2)) for h in headings}) == 4


def test_custom_amplitudes_and_reproducibility():
    fam = rb.Restoring(volume_fraction=0.1, cog_shift=0.0)
    a = rb.sample_plant(NOMINAL_SPEC, [fam], 1.0, 123)
    b = rb.sample_plant(NOMINAL_SPEC, [fam], 1.0, 123)
    c = rb.sample_plant(NOMINAL_SPEC, [fam], 1.0, 124)
    assert a == b and a != c
    assert any(
        abs(x["volume"] / n["volume"] - 1) > 0.03 for x, n in zip(a.spec["links"], NOMINAL_SPEC["links"])
    )
    assert all(x["com"] == n["com"] for x, n in zip(a.spec["links"], NOMINAL_SPEC["links"]))
    # a family's draws do not depend on the other families
    t1 = rb.sample_plant(NOMINAL_SPEC, ["table1"], 1.0, 99).factors
    t2 = rb.sample_plant(NOMINAL_SPEC, ["restoring", "table1", "current"], 1.0, 99).factors
    assert all(t1[c] == t2[c] for c in rb.TABLE1_COEFFICIENTS)


def test_generic_family_on_another_vehicle():
    spec = random_model_dict(np.random.default_rng(4), 5, damping="mixed")
    for case in range(20):
        s = rb.sample_plant(spec, ["generic"], 1.0, rb.case_seed(0, case))
        Model.from_dict(s.spec)  # still a valid model
        for nom, got in zip(spec["links"], s.spec["links"]):
            n = nom["name"]
            f_a = s.factors[f"{n}_added_mass_factor"]
            assert 1 / 3 - 1e-12 <= f_a <= 3 + 1e-12
            np.testing.assert_allclose(got["added_mass"], np.array(nom["added_mass"]) * f_a, rtol=1e-14)
            assert got["volume"] == pytest.approx(nom["volume"] * s.factors[f"{n}_volume_factor"], rel=1e-14)
            np.testing.assert_allclose(got["com"], np.array(nom["com"]) * s.factors[f"{n}_com_factor"])
            f_m = s.factors[f"{n}_mass_factor"]
            assert 1 / 1.05 - 1e-12 <= f_m <= 1.05 + 1e-12
            assert got["mass"] == pytest.approx(nom["mass"] * f_m, rel=1e-14)
            np.testing.assert_allclose(got["inertia"], np.array(nom["inertia"]) * f_m, rtol=1e-14)
    # the mass factors differ per link and case (they are drawn, not fixed)
    f = [rb.sample_plant(spec, ["generic"], 1.0, rb.case_seed(0, c)).factors for c in range(5)]
    assert len({round(x[f"{spec['links'][0]['name']}_mass_factor"], 12) for x in f}) == 5
    # mass = 1 leaves the rigid body as it was, and the other draws do not move
    plain = rb.sample_plant(spec, [rb.SpecPerturbation(mass=1.0)], 1.0, 7)
    full = rb.sample_plant(spec, ["generic"], 1.0, 7)
    for nom, a, b in zip(spec["links"], plain.spec["links"], full.spec["links"]):
        assert a["mass"] == nom["mass"] and a["inertia"] == nom["inertia"]
        assert a["added_mass"] == b["added_mass"] and a["volume"] == b["volume"]
    with pytest.raises(ValueError, match="table1"):
        rb.sample_plant(spec, ["table1"], 1.0, 0)
    with pytest.raises(ValueError, match="unknown 'nope'"):
        rb.sample_plant(spec, ["nope"], 1.0, 0)


# ----------------------------------------------------------------------------- the table
@pytest.fixture(scope="module")
def small_table():
    study = rb.Study(cases=2, scales=(0.0, 1.0), t_final=4.0, progress=False, workers=2, chunk_size=3)
    return study.run()


def test_table_shape_and_columns(small_table):
    df = small_table
    assert list(df.columns[: len(rb.COLUMNS)]) == list(rb.COLUMNS)
    assert len(df) == 2 * 2 * 2
    assert list(df["law"]) == ["pd", "gsta"] * 4
    assert list(df["case"]) == [0, 0, 1, 1] * 2
    assert set(rb.TABLE1_COEFFICIENTS) <= set(df.columns)
    assert (df["status"] == "ok").all() and (df["steps"] == 400).all()
    # the two laws of a case see the same plant
    assert (df.groupby(["scale", "case"])["C_A"].nunique() == 1).all()


def test_bitwise_identical_across_threads_and_chunks(small_table):
    for workers, chunk in ((1, 1), (2, 8)):
        other = rb.Study(
            cases=2, scales=(0.0, 1.0), t_final=4.0, progress=False, workers=workers, chunk_size=chunk
        ).run()
        assert other.to_csv(index=False) == small_table.to_csv(index=False), (workers, chunk)


def test_dask_local_cluster_of_two_processes_gives_the_same_table(small_table):
    study = rb.Study(
        cases=2, scales=(0.0, 1.0), t_final=4.0, progress=False, scheduler="dask", workers=2, chunk_size=2
    )
    df = study.run()
    assert df.to_csv(index=False) == small_table.to_csv(index=False)
    assert not study.interrupted


def test_scale_zero_tracks_as_the_perfect_model_study():
    """Scale 0 rows are the study's perfect-model runs, number for number."""
    df = rb.Study(cases=1, scales=(0.0,), t_final=45.0, progress=False).run()
    for law in ("pd", "gsta"):
        s = summarize(run_study_case(law, "NOMINAL", t_final=45.0, diagnostics_every=0))
        row = df[df["law"] == law].iloc[0]
        for task in ("base", "end_effector"):
            assert row[f"{task}_position_rms"] == s[task]["position_m"]["m2_full"]["rms"]
            assert row[f"{task}_attitude_rms"] == s[task]["attitude_rad"]["m2_full"]["rms"]
        assert row["t_rank_drop"] == s["t_m2_below_6"]
        assert row["base_position_rms"] < 1e-3 and row["end_effector_position_rms"] < 1e-3


def test_keep_runs_gives_the_full_run_behind_a_row():
    study = rb.Study(cases=2, scales=(1.0,), t_final=3.0, progress=False, keep_runs=[(1.0, 1, "gsta")])
    df = study.run()
    assert list(study.runs) == [(1.0, 1, "gsta")]
    res = study.runs[(1.0, 1, "gsta")]
    row = df[(df["case"] == 1) & (df["law"] == "gsta")].iloc[0]
    assert res.t.size == row["steps"] == 300
    assert float(np.max(np.abs(res.tau))) == row["max_abs_tau"]
    s = summarize(res)
    assert row["base_position_rms"] == s["base"]["position_m"]["m2_full"]["rms"]


def test_a_diverging_plant_is_a_row_with_its_status():
    """With eps = 1e-9 a law that tracks drives the vehicle into the singularity and the run
    goes non-finite near 39 s (docs/study.md). It is a row, with its status and the errors
    up to where it stopped; the other rows are unaffected."""
    study = rb.Study(
        cases=1, scales=(0.0,), t_final=40.0, progress=False, scenario_kwargs={"rank_threshold": 1e-9}
    )
    df = study.run()
    assert list(df["law"]) == ["pd", "gsta"]
    for _, row in df.iterrows():
        assert "non-finite" in row["status"] and row["steps"] < 4000, row["law"]
        assert 38.0 < float(row["status"].split("t=")[1]) < 40.0
        assert np.isfinite(row["base_position_rms"])


class _Broken:
    """A family that makes an invalid plant (negative mass)."""

    name = "broken"

    def apply(self, sample, rng, scale):
        sample.spec["links"][2]["mass"] = -1.0


def test_a_plant_that_cannot_be_built_is_a_row_too():
    df = rb.Study(cases=1, scales=(1.0,), t_final=1.0, progress=False, families=("table1", _Broken())).run()
    assert len(df) == 2
    assert df["status"].str.contains("links\\[2\\].mass").all()
    assert df["base_position_rms"].isna().all()


def test_ctrl_c_keeps_the_finished_rows(monkeypatch):
    calls = {"n": 0}
    real = runner.run_chunk

    def interrupted_after_one(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(runner, "run_chunk", interrupted_after_one)
    study = rb.Study(cases=3, scales=(0.0, 1.0), t_final=1.0, progress=False, chunk_size=4)
    df = study.run()
    assert study.interrupted
    assert len(df) == 4 and (df["status"] == "ok").all()


def test_a_failing_chunk_becomes_rows_with_its_status(monkeypatch):
    calls = {"n": 0}
    real = runner.run_chunk

    def second_chunk_fails(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise RuntimeError("worker lost")
        return real(*args, **kwargs)

    monkeypatch.setattr(runner, "run_chunk", second_chunk_fails)
    df = rb.Study(cases=3, scales=(0.0,), t_final=1.0, progress=False, chunk_size=4).run()
    assert len(df) == 6
    bad = df[df["status"] != "ok"]
    assert len(bad) == 2 and bad["status"].str.contains("chunk failed: RuntimeError: worker lost").all()
    assert list(bad["case"]) == [2, 2]


def test_progress_bar_counts_runs(capsys):
    rb.Study(cases=1, scales=(0.0,), t_final=1.0, progress=True).run()
    err = capsys.readouterr().err
    assert "2/2" in err and "run" in err


def test_bad_arguments_say_what():
    with pytest.raises(ValueError, match="laws"):
        rb.Study(laws=("lqr",))
    with pytest.raises(ValueError, match="scales"):
        rb.Study(scales=(-1.0,))
    with pytest.raises(ValueError, match="scheduler"):
        rb.Study(scheduler="mpi")
    with pytest.raises(ValueError, match="cases"):
        rb.Study(cases=0)


# ----------------------------------------------------------------------------- the CLI
def test_cli_writes_table_summary_and_figure(tmp_path):
    from uvms_osc.cli import main

    out = str(tmp_path / "r")
    argv = ["robustness", "--cases", "3", "--scales", "0", "1", "--t-final", "40", "--seed", "2"]
    assert main([*argv, "--out", out, "--no-progress", "--keep", "1", "0", "pd"]) == 0
    df = pd.read_csv(os.path.join(out, "cases.csv"))
    assert len(df) == 12
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    assert summary["settings"]["cases"] == 3 and summary["package_version"]
    assert os.path.getsize(os.path.join(out, "robustness.png")) > 10_000
    assert os.path.exists(os.path.join(out, "runs", "scale1_case0_pd.npz"))
    # summary.json's statistics, recomputed independently from the table
    for (scale, law), g in df.groupby(["scale", "law"]):
        entry = summary["scales"][repr(float(scale))][law]
        assert entry["fraction_not_ok"] == pytest.approx(float((g["status"] != "ok").mean()))
        for m in rb.METRICS:
            x = g.loc[g["status"] == "ok", m]
            assert entry[m]["median"] == pytest.approx(x.median(), rel=1e-12)
            assert entry[m]["p10"] == pytest.approx(x.quantile(0.1), rel=1e-12)
            assert entry[m]["p90"] == pytest.approx(x.quantile(0.9), rel=1e-12)
    # at scale 1 GSTA's median base and end-effector position errors are below PD's
    s1 = summary["scales"]["1.0"]
    for m in ("base_position_rms", "end_effector_position_rms"):
        assert s1["gsta"][m]["median"] < s1["pd"][m]["median"], m
    assert main([*argv, "--out", out, "--scheduler", "mpi"]) == 2


def test_current_family_runs_the_plant_in_its_current():
    """A row of the ``current`` family is the native loop with that constant current (the
    controller's model does not know it), and a stronger current hurts tracking more."""
    from uvms_osc import Simulator, TaskPriorityController
    from uvms_osc.scenarios.eelume_study import eelume_study
    from uvms_osc.study import tracking_rms

    study = rb.Study(
        cases=2, scales=(0.0, 2.0), laws=("pd",), t_final=8.0, families=("current",), progress=False
    )
    df = study.run()
    assert (df["status"] == "ok").all()
    at0, at2 = df[df["scale"] == 0.0], df[df["scale"] == 2.0]
    assert (at0["current_speed"] == 0.0).all() and (at2["current_speed"] > 0.0).all()
    assert (at2["base_position_rms"].to_numpy() > 2 * at0["base_position_rms"].to_numpy()).all()
    row = at2.iloc[1]
    v_c = [row["current_x"], row["current_y"], 0.0]
    est = Model.from_dict(NOMINAL_SPEC)
    sc = eelume_study(est, t_final=8.0)
    ctrl = TaskPriorityController(est, sc.tasks, rank_threshold=sc.rank_threshold)
    sim = Simulator(est, ctrl, sc.laws("pd"), sc.references, sc.xi0, sc.zeta0, 8.0, sc.dt, current=v_c)
    sim.run()
    res = sim.result()
    want = tracking_rms(res.tasks[0].error, res.tasks[1].error, res.tasks[1].rank)
    for m in rb.METRICS:
        assert row[m] == want[m], m


# ------------------------------------------------------------------- any study
def test_a_studys_own_table1_coefficients_reach_its_perturbed_plant_at_the_corner():
    """The BlueROV2-Alpha study names bluerov2_alpha.PERTURBED's factors as its Table-1-style
    coefficients; at scale 1 and u = 1 the plant is that perturbed vehicle (every link that
    is its own body exactly; the base, into which the URDF's fixed arm mount is merged, within
    1 % on the diagonal: the factors scale the merged matrix, not each part before merging)."""
    from uvms_osc.studies import build
    from uvms_osc.vehicles import bluerov2_alpha

    study = rb.Study(study="bluerov2-alpha", cases=1, scales=(1.0,), t_final=1.0, progress=False)
    (fam,) = study.families
    assert isinstance(fam, rb.DofFactors)
    s = rb.PlantSample(spec=build.model_dict(study.spec.vehicle, "vehicle"))
    fam.apply(s, _Ones(), 1.0)
    want = bluerov2_alpha.spec(bluerov2_alpha.PERTURBED)
    for got, w in zip(s.spec["links"], want["links"]):
        a, b = np.asarray(got["added_mass"]), np.asarray(w["added_mass"])
        if got["name"] == "base_link":  # 0.6 % off in q (the merged arm mount's offset)
            np.testing.assert_allclose(np.diag(a), np.diag(b), rtol=0.01)
            np.testing.assert_allclose(np.diag(a)[[0, 1, 2, 3, 5]], np.diag(b)[[0, 1, 2, 3, 5]], rtol=1e-12)
        else:
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=0, err_msg=got["name"])
        if w.get("damping"):
            for k in ("linear", "quadratic"):
                np.testing.assert_allclose(
                    got["damping"][k], w["damping"][k], rtol=1e-12, err_msg=got["name"]
                )
    assert s.factors["added_mass_u"] == 7.5 and s.factors["quadratic_damping_p"] == 7.0
    # draws are log-uniform within the factors either way, per coefficient
    for case in range(50):
        f = rb.sample_plant(study.controller_spec, study.families, 0.5, rb.case_seed(1, case)).factors
        assert 7.5**-0.5 - 1e-12 <= f["added_mass_u"] <= 7.5**0.5 + 1e-12
        assert 8.0**-0.5 - 1e-12 <= f["linear_damping_v"] <= 8.0**0.5 + 1e-12


def test_columns_by_role_and_families_by_study():
    blue = rb.Study(study="bluerov2-alpha", cases=1, scales=(0.0,), t_final=1.0, progress=False)
    # a 3-D end-effector task: a position column, no attitude; the rank task is m_2 = 3
    assert blue.metrics == ("base_position_rms", "base_attitude_rms", "end_effector_position_rms")
    assert blue.rank_label == "m_2 = 3" and blue.laws == ("pd", "gsta")
    df = blue.run()
    assert list(df.columns[: len(blue.columns)]) == list(blue.columns)
    assert (df["status"] == "ok").all() and df["t_rank_drop"].isna().all()
    # the Eelume keeps its columns and Table 1
    eel = rb.Study(cases=1, scales=(0.0,), t_final=1.0, progress=False)
    assert eel.columns == rb.COLUMNS and isinstance(eel.families[0], rb.Table1)
    assert eel.rank_label == "m_2 = 6"
    # a vehicle whose study names no Table-1 coefficients: generic, and table1 says why not
    generic = rb.Study(study="bluerov2-alpha", overrides={"robustness": {"table1": None}}, cases=1)
    assert [f.name for f in generic.families] == ["generic"]
    with pytest.raises(ValueError, match="names no Table-1-style coefficients"):
        rb.Study(study="bluerov2-alpha", overrides={"robustness": {"table1": None}}, families=("table1",))
    with pytest.raises(ValueError, match="laws: unknown law 'lqr'; study 'bluerov2_alpha' has pd, gsta"):
        rb.Study(study="bluerov2-alpha", laws=("lqr",))


def test_a_law_that_is_not_native_runs_through_the_python_loop(monkeypatch):
    """A user's law kind without a native spec (a PD subclass): its rows come from
    uvms_osc.simulate, and, the arithmetic being PD's, they are the native PD rows."""
    from uvms_osc import PD, studies

    class PythonPD(PD):
        def command(self, t, error, error_rate, x_ddot_d):
            return super().command(t, error, error_rate, x_ddot_d)

    studies.register("law", "python_pd", PythonPD, replace=True)
    pd_set = studies.load("bluerov2-alpha").laws["pd"]
    python_set = {
        role: {**law, "kind": "python_pd"} if law["kind"] == "pd" else law for role, law in pd_set.items()
    }
    kw = {"study": "bluerov2-alpha", "cases": 2, "scales": (1.0,), "t_final": 1.0, "progress": False}
    over = {"laws": {"python": python_set}}
    seen = []
    real = runner._python_row
    monkeypatch.setattr(runner, "_python_row", lambda run, *a: seen.append(run["law"]) or real(run, *a))
    study = rb.Study(**kw, overrides=over, laws=("pd", "python"), keep_runs=[(1.0, 1, "python")])
    df = study.run()
    assert (df["status"] == "ok").all()
    assert seen == ["python", "python"]  # only the non-native law took the Python loop
    kept = study.runs[(1.0, 1, "python")]
    row = df[(df["case"] == 1) & (df["law"] == "python")].iloc[0]
    assert float(np.max(np.abs(kept.tau))) == row["max_abs_tau"] and kept.t.size == row["steps"]
    assert kept.metadata["plant_model"] != kept.metadata["estimate_model"]
    for case in (0, 1):
        a = df[(df["case"] == case) & (df["law"] == "pd")].iloc[0]
        b = df[(df["case"] == case) & (df["law"] == "python")].iloc[0]
        for m in (*study.metrics, "max_abs_tau", "steps"):
            assert b[m] == pytest.approx(a[m], rel=1e-12, abs=0), (case, m)
