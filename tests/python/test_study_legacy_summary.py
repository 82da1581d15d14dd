"""The shipped studies' summary.json numbers must not move (issue 16).

The Eelume and BlueROV2-Alpha studies were Python modules; they are now study files run by
the one study engine (``uvms_osc.studies.run``). The files in ``tests/python/data/`` are the
summary.json of the three published configurations, written by the *legacy* modules on main
before the port (``uvms-osc reproduce``, ``--actuators --rank-transition smooth`` and
``--scenario bluerov2-alpha``, with ``--no-figures``), with the timing, version and commit
entries removed. They are not copied from the code under test: they guard a published
result against the port and against later changes. Every number of the legacy layout must be
found at the same key within 1e-12 relative (parsed numbers, not text); the engine may add
keys beside them.
"""

import json
import math
import os

import pytest

from uvms_osc import studies

DATA = os.path.join(os.path.dirname(__file__), "data")
RTOL = 1e-12


def _compare(legacy, new, path=""):
    """Every entry of ``legacy`` in ``new``: numbers within RTOL, other values equal."""
    if isinstance(legacy, dict):
        assert isinstance(new, dict), path
        for k, v in legacy.items():
            assert k in new, f"{path}.{k}: missing"
            _compare(v, new[k], f"{path}.{k}")
    elif isinstance(legacy, list):
        assert isinstance(new, list) and len(new) == len(legacy), path
        for i, (a, b) in enumerate(zip(legacy, new)):
            _compare(a, b, f"{path}[{i}]")
    elif isinstance(legacy, bool) or legacy is None or isinstance(legacy, str):
        assert new == legacy, f"{path}: {new!r} != {legacy!r}"
    else:
        assert isinstance(new, int | float) and not isinstance(new, bool), path
        assert math.isclose(new, legacy, rel_tol=RTOL, abs_tol=0.0) or new == legacy, (
            f"{path}: {new!r} != {legacy!r}"
        )


CASES = {
    "eelume": ("eelume", {}),
    "eelume_act_smooth": ("eelume", {"actuators": True, "rank_transition": "smooth"}),
    "bluerov2": ("bluerov2-alpha", {}),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_engine_reproduces_the_legacy_summary(case, tmp_path):
    name, kwargs = CASES[case]
    studies.run(name, out=tmp_path, figures=False, verbose=False, **kwargs)
    with open(tmp_path / "summary.json") as f:
        new = json.load(f)
    with open(os.path.join(DATA, f"legacy_summary_{case}.json")) as f:
        legacy = json.load(f)
    _compare(legacy, new)
    # the new keys beside the legacy ones name the study and its tasks by role
    assert new["study"] == name.replace("-", "_")
    assert [t["role"] for t in new["tasks"]] == ["base", "end_effector", "posture"]
    assert (
        new["runs"]["pd"]["end_effector"]["t_rank_drop"]
        == new["runs"]["pd"][f"t_m2_below_{new['tasks'][1]['dim']}"]
    )
