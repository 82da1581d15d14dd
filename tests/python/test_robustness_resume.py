"""Campaigns that lose nothing (issue 19): rows journaled as they finish, ``--resume`` to a
byte-identical ``cases.csv``, a run that raises is a row, and a Dask worker killed
mid-chunk has its chunk re-run elsewhere with nothing lost or duplicated."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pandas as pd
import pytest

from uvms_osc import robustness as rb
from uvms_osc.robustness import runner, store

#: a small campaign: 2 scales x 3 cases x 2 laws = 12 runs of 2 s, 3 chunks of 4
SMALL = {"cases": 3, "scales": (0.0, 1.0), "t_final": 2.0, "progress": False, "chunk_size": 4, "workers": 1}


def _read(path):
    with open(path, "rb") as f:
        return f.read()


def _journal(out):
    with open(os.path.join(out, "rows.jsonl")) as f:
        return [json.loads(line) for line in f if line.strip()]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("whole"))
    df = rb.Study(**SMALL).run(out=out)
    return out, df


def test_the_journal_has_every_row_with_its_seed_and_the_table_is_canonical(uninterrupted):
    out, df = uninterrupted
    rows = _journal(out)
    assert len(rows) == 12 == len(df)
    for r in rows:
        assert r["seed"] == rb.case_seed(0, r["case"])
    # the table is the journal in canonical order, floats exactly as journaled
    table = pd.read_csv(os.path.join(out, "cases.csv"))
    assert list(table["scale"]) == [0.0] * 6 + [1.0] * 6
    assert list(table["case"]) == [0, 0, 1, 1, 2, 2] * 2
    assert list(table["law"]) == ["pd", "gsta"] * 6
    by_key = {(r["scale"], r["case"], r["law"]): r for r in rows}
    for _, t in table.iterrows():
        j = by_key[(t["scale"], t["case"], t["law"])]
        for c in ("base_position_rms", "end_effector_attitude_rms", "max_abs_tau", "C_A"):
            assert float(t[c]) == j[c], c  # bitwise through the text
    with open(os.path.join(out, "campaign.json")) as f:
        meta = json.load(f)
    assert meta["settings"]["cases"] == 3 and meta["settings"]["t_final"] == 2.0
    assert meta["settings"]["controller_spec"] == json.loads(json.dumps(rb.Study().controller_spec))


def test_same_table_as_the_dataframe_written_by_pandas(uninterrupted):
    """The deterministic writer and pandas agree on every number (the old cases.csv)."""
    out, df = uninterrupted
    ours = pd.read_csv(os.path.join(out, "cases.csv"))
    theirs = pd.read_csv(__import__("io").StringIO(df.to_csv(index=False)))
    pd.testing.assert_frame_equal(ours, theirs, check_exact=True)


def _interrupt_at(monkeypatch, n):
    calls = {"n": 0}
    real = runner.run_chunk

    def interrupted(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == n:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(runner, "run_chunk", interrupted)
    return calls


def test_resume_after_ctrl_c_runs_only_the_rest_and_same_bytes(tmp_path, monkeypatch, uninterrupted):
    whole, _ = uninterrupted
    out = str(tmp_path / "c")
    _interrupt_at(monkeypatch, 2)
    study = rb.Study(**SMALL)
    partial = study.run(out=out)
    assert study.interrupted and len(partial) == 4 and len(_journal(out)) == 4
    # the partial table is written too, in canonical order
    assert len(pd.read_csv(os.path.join(out, "cases.csv"))) == 4
    monkeypatch.undo()
    seen = []
    real = runner.run_chunk

    def counting(ctx, runs, threads=1):
        seen.extend((r["scale"], r["case"], r["law"]) for r in runs)
        return real(ctx, runs, threads)

    monkeypatch.setattr(runner, "run_chunk", counting)
    study = rb.Study(**{**SMALL, "chunk_size": 3})  # the chunk size is not a setting of the rows
    df = study.run(out=out, resume=True)
    assert not study.interrupted and study.n_ran == 8 and len(seen) == 8
    done_before = {(r["scale"], r["case"], r["law"]) for r in _journal(out)[:4]}
    assert not done_before & set(seen)
    assert len(df) == 12 and len(_journal(out)) == 12
    assert _read(os.path.join(out, "cases.csv")) == _read(os.path.join(whole, "cases.csv"))


def test_a_last_line_cut_by_a_crash_is_dropped_and_run_again(tmp_path, uninterrupted):
    whole, _ = uninterrupted
    out = str(tmp_path / "t")
    os.makedirs(out)
    for name in ("campaign.json", "rows.jsonl"):
        with open(os.path.join(out, name), "wb") as f:
            f.write(_read(os.path.join(whole, name)))
    path = os.path.join(out, "rows.jsonl")
    lines = _read(path).splitlines(keepends=True)
    with open(path, "wb") as f:  # 7 whole rows and half of the 8th
        f.write(b"".join(lines[:7]) + lines[7][: len(lines[7]) // 2])
    study = rb.Study(**SMALL)
    study.run(out=out, resume=True)
    assert study.n_ran == 5
    assert _read(os.path.join(out, "cases.csv")) == _read(os.path.join(whole, "cases.csv"))
    assert len(_journal(out)) == 12  # the torn line is gone, not left in the middle


def test_a_mismatched_resume_names_the_setting(tmp_path, uninterrupted):
    whole, _ = uninterrupted
    with pytest.raises(ValueError, match="'t_final' differs: .* has 2.0, this campaign has 3.0"):
        rb.Study(**{**SMALL, "t_final": 3.0}).run(out=whole, resume=True)
    with pytest.raises(ValueError, match="'scales\\[1\\]' differs"):
        rb.Study(**{**SMALL, "scales": (0.0, 2.0)}).run(out=whole, resume=True)
    spec = rb.Study().controller_spec
    spec["links"][2]["mass"] *= 1.01
    with pytest.raises(ValueError, match="'controller_spec.links\\[2\\].mass' differs"):
        rb.Study(spec, **SMALL).run(out=whole, resume=True)
    with pytest.raises(ValueError, match="'families\\[0\\].name' differs"):
        rb.Study(**{**SMALL, "families": ("generic",)}).run(out=whole, resume=True)
    # and a directory that holds a campaign is never overwritten without --resume
    with pytest.raises(ValueError, match="already holds a campaign"):
        rb.Study(**SMALL).run(out=whole)
    with pytest.raises(ValueError, match="resume: needs out"):
        rb.Study(**SMALL).run(resume=True)


def test_rows_of_a_lost_chunk_are_run_again_on_resume(tmp_path, monkeypatch, uninterrupted):
    whole, _ = uninterrupted
    calls = {"n": 0}
    real = runner.run_chunk

    def second_chunk_lost(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise OSError("worker lost")
        return real(*args, **kwargs)

    monkeypatch.setattr(runner, "run_chunk", second_chunk_lost)
    out = str(tmp_path / "l")
    df = rb.Study(**SMALL).run(out=out)
    bad = df[df["status"] != "ok"]
    assert len(bad) == 4 and bad["status"].str.startswith(store.CHUNK_FAILED).all()
    monkeypatch.undo()
    study = rb.Study(**SMALL)
    study.run(out=out, resume=True)
    assert study.n_ran == 4
    assert _read(os.path.join(out, "cases.csv")) == _read(os.path.join(whole, "cases.csv"))


def test_a_run_that_raises_is_a_row_and_its_chunk_is_kept(monkeypatch, uninterrupted):
    """The native batch of a chunk raises; each of its runs is then run alone, and only
    the one that raises again is a row with the error: the others are the normal rows."""
    _, whole = uninterrupted
    real = runner._run_batch
    singles = {"n": 0}

    def second_run_raises(sims, threads):
        if len(sims) > 1:
            raise RuntimeError("internal error in the uvms_osc core (please report): boom")
        singles["n"] += 1
        if singles["n"] == 2:
            raise RuntimeError("internal error in the uvms_osc core (please report): boom")
        return real(sims, threads)

    monkeypatch.setattr(runner, "_run_batch", second_run_raises)
    df = rb.Study(**{**SMALL, "chunk_size": 12}).run()
    assert len(df) == 12
    bad = df[df["status"] != "ok"]
    assert len(bad) == 1
    row = bad.iloc[0]
    assert (row["scale"], row["case"], row["law"]) == (0.0, 0, "gsta")
    assert row["status"] == "error: RuntimeError: internal error in the uvms_osc core (please report): boom"
    assert np.isnan(row["base_position_rms"]) and row["steps"] == 0
    assert row["C_A"] == whole.iloc[1]["C_A"]  # its factors are still there
    good = df["status"] == "ok"
    pd.testing.assert_frame_equal(df[good], whole[good], check_exact=True)


def test_kept_runs_are_saved_before_their_rows_are_journaled(tmp_path, monkeypatch):
    out = str(tmp_path / "k")
    _interrupt_at(monkeypatch, 2)
    keep = [(0.0, 0, "pd"), (1.0, 2, "gsta")]
    rb.Study(**SMALL, keep_runs=keep).run(out=out)
    assert os.path.exists(os.path.join(out, "runs", "scale0_case0_pd.npz"))
    assert not os.path.exists(os.path.join(out, "runs", "scale1_case2_gsta.npz"))
    monkeypatch.undo()
    study = rb.Study(**SMALL, keep_runs=keep)
    df = study.run(out=out, resume=True)
    assert list(study.runs) == [(1.0, 2, "gsta")]
    from uvms_osc import SimulationResult

    res = SimulationResult.load(os.path.join(out, "runs", "scale1_case2_gsta"))
    row = df[(df["scale"] == 1.0) & (df["case"] == 2) & (df["law"] == "gsta")].iloc[0]
    assert float(np.max(np.abs(res.tau))) == row["max_abs_tau"]


# ------------------------------------------------------------------- a killed process
def test_cli_resume_after_ctrl_c_and_a_mismatch(tmp_path, monkeypatch):
    from uvms_osc.cli import main

    argv = ["robustness", "--cases", "3", "--scales", "0", "1", "--t-final", "2", "--no-progress"]
    argv += ["--no-figures", "--workers", "1", "--chunk-size", "4"]
    whole, out = str(tmp_path / "whole"), str(tmp_path / "cut")
    assert main([*argv, "--out", whole]) == 0
    _interrupt_at(monkeypatch, 3)
    assert main([*argv, "--out", out]) == 130
    monkeypatch.undo()
    assert len(_journal(out)) == 8
    assert main([*argv, "--out", out]) == 2  # no silent overwrite
    assert main([*argv, "--out", out, "--resume", "--t-final", "3"]) == 2
    assert len(_journal(out)) == 8
    assert main([*argv, "--out", out, "--resume"]) == 0
    assert _read(os.path.join(out, "cases.csv")) == _read(os.path.join(whole, "cases.csv"))
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    assert summary["n_runs"] == 12 and summary["n_runs_this_session"] == 4


def test_resume_after_the_process_is_killed(tmp_path, uninterrupted):
    """SIGKILL of the campaign's process: the journal keeps every row journaled before it,
    and a resume completes the same table. (The child stops itself while sampling case 2,
    after the rows of cases 0 and 1 are journaled, so the kill is mid-campaign whatever the
    machine's speed.)"""
    whole, _ = uninterrupted
    out, gate = str(tmp_path / "k"), str(tmp_path / "gate")
    script = f"""
import time
from uvms_osc import robustness as rb

real = rb.runner.sample_plant

def sample_plant(spec, families, scale, seed):
    if seed == rb.case_seed(0, 2) and scale == 0.0:
        open({gate!r}, "w").close()
        time.sleep(600)
    return real(spec, families, scale, seed)

rb.runner.sample_plant = sample_plant
rb.Study(cases=3, scales=(0.0, 1.0), t_final=2.0, progress=False, chunk_size=2, workers=1).run(out={out!r})
"""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    child = subprocess.Popen([sys.executable, "-c", script], env=env)
    try:
        deadline = time.monotonic() + 300
        while not os.path.exists(gate):
            assert child.poll() is None, "the campaign process ended before its gate"
            assert time.monotonic() < deadline, "the campaign process never reached its gate"
            time.sleep(0.05)
        child.send_signal(signal.SIGKILL)
    finally:
        child.wait()
    assert len(_journal(out)) == 4  # cases 0 and 1 of scale 0, both laws
    study = rb.Study(**SMALL)
    study.run(out=out, resume=True)
    assert study.n_ran == 8
    assert _read(os.path.join(out, "cases.csv")) == _read(os.path.join(whole, "cases.csv"))


# ------------------------------------------------------------- a Dask worker killed
def test_a_dask_worker_killed_mid_chunk_loses_and_duplicates_nothing(tmp_path, uninterrupted):
    """Two worker processes; the first worker to start a chunk stops inside it (a patched
    ``run_chunk`` in that worker process) and is killed with SIGKILL once the other has
    delivered rows. Dask re-runs its chunk elsewhere: the table is the threads scheduler's,
    byte for byte, and the journal has each row once."""
    distributed = pytest.importorskip("distributed")
    whole, _ = uninterrupted
    lock = str(tmp_path / "victim")
    out = str(tmp_path / "dask")

    def stall_first_chunk(lock):
        import os
        import time

        from uvms_osc.robustness import runner

        real = runner.run_chunk

        def run_chunk(context, runs, threads=1):
            try:
                fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                return real(context, runs, threads)
            os.close(fd)
            with open(lock + ".tmp", "w") as f:
                f.write(str(os.getpid()))
            os.replace(lock + ".tmp", lock + ".pid")
            time.sleep(600)  # mid-chunk until killed
            return real(context, runs, threads)

        runner.run_chunk = run_chunk
        return os.getpid()

    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        client.wait_for_workers(2)
        pids = set(client.run(stall_first_chunk, lock).values())
        study = rb.Study(**{**SMALL, "chunk_size": 2, "scheduler": cluster.scheduler_address})
        result = {}
        t = threading.Thread(target=lambda: result.update(df=study.run(out=out)))
        t.start()
        journal = os.path.join(out, "rows.jsonl")
        deadline = time.monotonic() + 300
        while not (os.path.exists(lock + ".pid") and os.path.exists(journal) and os.path.getsize(journal)):
            assert t.is_alive() and time.monotonic() < deadline, "no rows from the other worker"
            time.sleep(0.05)
        with open(lock + ".pid") as f:
            victim = int(f.read())
        assert victim in pids
        os.kill(victim, signal.SIGKILL)
        t.join(timeout=300)
        assert not t.is_alive()
        assert victim not in set(client.run(os.getpid).values())  # it really died
    rows = _journal(out)
    keys = [(r["scale"], r["case"], r["law"]) for r in rows]
    assert len(keys) == len(set(keys)) == 12
    assert (result["df"]["status"] == "ok").all()
    assert _read(os.path.join(out, "cases.csv")) == _read(os.path.join(whole, "cases.csv"))


def test_a_resume_ignores_what_never_changes_a_row(tmp_path, uninterrupted):
    """The study's figures or description may change between sessions; its tasks may not."""
    whole, _ = uninterrupted
    out = str(tmp_path / "p")
    os.makedirs(out)
    for name in ("campaign.json", "rows.jsonl"):
        with open(os.path.join(out, name), "wb") as f:
            f.write(_read(os.path.join(whole, name)))
    over = {"description": "another sentence", "figures": {"reach": 3.0}}
    study = rb.Study(**SMALL, overrides=over)
    study.run(out=out, resume=True)
    assert study.n_ran == 0
    assert _read(os.path.join(out, "cases.csv")) == _read(os.path.join(whole, "cases.csv"))
    with pytest.raises(ValueError, match="'study.run.rank_threshold' differs"):
        rb.Study(**SMALL, overrides={"run": {"rank_threshold": 1e-3}}).run(out=out, resume=True)
