"""The campaign runner with actuators: the ``thruster_fault`` family's drawn faults reach the
loop (native and the Python fallback alike), and the fallback keeps the study's control
period and recording.

- an actuated law name (``gsta_actuated``) runs through the study's allocator; the drawn
  dead thruster delivers exactly 0 from its drawn time on, and not before;
- the Python fallback (the native ``Simulator`` refused, as for a user's law) gives the same
  row and the same thrusts as the native run;
- with ``run.control_dt = 2 dt`` both paths record one row per control update;
- a name that is neither a law nor an actuated variant is refused by name.
"""

import numpy as np
import pytest

import uvms_osc._core as core
from uvms_osc import robustness as rb
from uvms_osc.robustness.sampling import ThrusterFaultFamily

FAMILY = ThrusterFaultFamily(t_min=0.4, t_max=0.8)


def _campaign(monkeypatch=None, **kw):
    study = rb.Study(
        cases=1,
        scales=(1.0,),
        laws=("gsta_actuated",),
        families=(FAMILY,),
        t_final=1.5,
        progress=False,
        workers=1,
        keep_runs=lambda s, c, law: True,
        **kw,
    )
    if monkeypatch is not None:

        def refuse(*a, **k):
            raise TypeError("a piece without a native spec (test)")

        monkeypatch.setattr(core, "Simulator", refuse)
    df = study.run()
    return df, study.runs[(1.0, 0, "gsta_actuated")]


@pytest.fixture(scope="module")
def native():
    return _campaign()


def test_the_drawn_dead_thruster_delivers_nothing_from_its_time_on(native):
    df, res = native
    row = df.iloc[0]
    assert row["status"] == "ok"
    j, t_fault = int(row["fault_thruster"]), float(row["fault_time"])
    assert 0.4 <= t_fault <= 0.8 and row["fault_severity"] == 1.0
    assert res.u_actual is not None, "the run went through the actuators"
    after = res.t >= t_fault + res.metadata.get("dt", 0.01) - 1e-12
    assert after.sum() > 10
    assert np.all(res.u_actual[after, j] == 0.0)
    # before the fault the thruster works (the run is not simply unactuated on it)
    assert np.abs(res.u_actual[res.t < t_fault, j]).max() > 1e-3
    # the other thrusters stay within their limits
    lo, hi = core.Model.from_dict(res.metadata["plant_model"]).actuator_limits
    assert np.all(res.u_actual >= np.asarray(lo) - 1e-12) and np.all(res.u_actual <= np.asarray(hi) + 1e-12)


def test_the_python_fallback_gives_the_native_row(native, monkeypatch):
    df, res = native
    df_py, res_py = _campaign(monkeypatch)
    assert df_py.iloc[0]["status"] == "ok"
    np.testing.assert_allclose(res_py.u_actual, res.u_actual, rtol=1e-9, atol=1e-9)
    for col in df.columns:
        a, b = df.iloc[0][col], df_py.iloc[0][col]
        if isinstance(a, float | np.floating):
            assert (np.isnan(a) and np.isnan(b)) or abs(a - b) <= 1e-9 * max(1.0, abs(a)), col
        else:
            assert a == b, col


def test_the_python_fallback_keeps_the_control_period(monkeypatch):
    over = {"run": {"control_dt": 0.02}}
    df, res = _campaign(overrides=over)
    df_py, res_py = _campaign(monkeypatch, overrides=over)
    assert res.t.size == res_py.t.size == 75  # one row per control update of 1.5 s
    assert df.iloc[0]["steps"] == df_py.iloc[0]["steps"]
    np.testing.assert_allclose(res_py.u_actual, res.u_actual, rtol=1e-9, atol=1e-9)


def test_an_unknown_law_name_is_refused():
    with pytest.raises(ValueError, match="unknown law 'gsta_sideways'"):
        rb.Study(laws=("gsta_sideways",), progress=False)
    with pytest.raises(ValueError, match="unknown law 'gsta_perfect'"):
        rb.Study(laws=("gsta_perfect",), progress=False)
