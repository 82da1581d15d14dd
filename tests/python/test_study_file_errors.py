"""Every bad study file gets an error that names the key's path (issue 16).

Each row layers one mistake over the shipped Eelume study (``uvms_osc.studies.load(NAME,
overrides)``) and expects a ValueError or TypeError whose message names where the mistake is.
"""

from __future__ import annotations

import json
import re

import pytest

from uvms_osc import studies
from uvms_osc.studies.spec import StudySpec

PD = {"kind": "pd", "kp": 1.0, "kd": 1.0}

#: (overrides, the path the message must name, a word of the reason)
ERRORS = [
    ({"frobnicate": 1}, "frobnicate", "unknown key"),
    # found by the fuzzer: a key with a newline made the message start with it ("\n: unknown
    # key"); a key that is not a bare TOML key is quoted in every path
    ({"\n": 1}, '"\\n"', "unknown key"),
    ({"vehicle": {"a b": 1}}, 'vehicle."a b"', "unknown key"),
    ({"run": {"d\tt": 0.1}}, 'run."d\\tt"', "unknown run option"),
    ({"run": {3: 0.1}}, "run.3", "unknown run option"),
    ({"tasks[x]": {"frame": "x"}}, "override tasks[x]", "not an integer"),
    ({"laws": {"pd": {"base": {"k\np": 1.0}}}}, 'laws.pd.base."k\\np"', "unknown key"),
    ({"laws": {"p d": {"base": PD}}}, 'laws."p d".end_effector', "a law for every task"),
    ({"name": 3}, "name", "expected a string"),
    ({"tasks[2]": {"frme": "x"}}, "tasks[2].frme", "unknown key"),
    ({"tasks[1]": {"frame": "nose"}}, "tasks[1].frame", "no frame 'nose'"),
    ({"tasks[0]": {"kind": "pose6"}}, "tasks[0].kind", "unknown task kind"),
    ({"tasks[1]": {"role": "base"}}, "tasks[1].role", "used by another task"),
    ({"tasks[0]": {"dim": 3}}, "tasks[0].dim", "dimension 6"),
    ({"laws": {"pd": {"base": {"ki": 2.0}}}}, "laws.pd.base.ki", "unknown key"),
    ({"laws": {"pd": {"arm": PD}}}, "laws.pd.arm", "no task with this role"),
    ({"laws": {"gsta": {"base": {"kind": "lqr"}}}}, "laws.gsta.base.kind", "unknown law kind"),
    ({"laws": {"pd": {"base": {"kp": [1.0, 2.0]}}}}, "laws.pd.base.kp", "has 2 entries"),
    ({"laws": {"mpc": {"base": PD}}}, "laws.mpc.end_effector", "a law for every task"),
    ({"references": {"end_effector": {"base": "tail"}}}, "references.end_effector.base", "no task with role"),
    ({"references": {"base": {"kind": "spline"}}}, "references.base.kind", "unknown reference kind"),
    ({"references": {"base": {"speed": 1.0}}}, "references.base.speed", "unknown key"),
    ({"references": {"arm": {"kind": "hold"}}}, "references.arm", "no task with this role"),
    (
        {"references": {"end_effector": {"pull_start": 50.0}}},
        "references.end_effector",
        "pull_start < pull_end",
    ),
    ({"run": {"dt": 0.0}}, "run", "dt"),
    ({"run": {"dtt": 0.1}}, "run.dtt", "unknown run option"),
    ({"run": {"integrator": "rk5"}}, "run", "integrator"),
    ({"vehicle": {"model": "nope.toml"}}, "vehicle.model", "no such file"),
    # found by the fuzzer: "" (or any directory) passed the exists() check, then open() raised
    # IsADirectoryError naming no key
    ({"vehicle": {"model": ""}}, "vehicle.model", "is a directory, not a file"),
    ({"plant": {"model": "."}}, "plant.model", "is a directory, not a file"),
    ({"vehicle": {"colour": "red"}}, "vehicle.colour", "unknown key"),
    ({"vehicle": {"hydrodynamics": "x.toml"}}, "vehicle.hydrodynamics", "only with urdf"),
    ({"plant": {"seed": "x"}}, "plant.seed", "integer"),
    ({"plant": {"family": "generic"}}, "plant", "not both"),
    ({"initial_state": {"joints": [0.0, 0.0, 0.0]}}, "initial_state.joints", "8 joints"),
    ({"initial_state": {"rpy": [0.0, 0.0, 0.0]}}, "initial_state", "quaternion or rpy"),
    ({"initial_state": {"position": [0.0, 0.0]}}, "initial_state.position", "3 numbers"),
    ({"metrics": {"rank_task": "arm"}}, "metrics.rank_task", "no task with role"),
    ({"metrics": {"windows": {"reach": [30.0, 10.0]}}}, "metrics.windows.reach", "start < end"),
    ({"metrics": {"settle": 5.0}}, "metrics.settle", "unknown key"),
    ({"figures": {"reach_from": "shoulder"}}, "figures.reach_from", "no frame"),
    ({"animation": {"fps": 0}}, "animation.fps", "integer >= 1"),
    ({"outputs": {"diagnostics_every": -1}}, "outputs.diagnostics_every", "integer >= 0"),
    ({"allocation": {"regularization": -1.0}}, "allocation.regularization", ">= 0"),
    # a NaN passed every unbounded number (the i19 fuzz report: metrics.oscillation_end)
    ({"metrics": {"oscillation_end": float("nan")}}, "metrics.oscillation_end", "got nan"),
    ({"allocation": {"weights": [1.0, float("nan")]}}, "allocation.weights[1]", "got nan"),
    ({"initial_state": {"position": [0.0, float("nan"), 0.0]}}, "initial_state.position[1]", "got nan"),
    ({"summary": {"notes": 3}}, "summary.notes", "expected a table"),
    # summary notes are copied into summary.json: only what TOML and JSON both hold
    ({"summary": {"notes": {"when": object()}}}, "summary.notes.when", "got object"),
    ({"summary": {"notes": {"n": [1, None]}}}, "summary.notes.n[1]", "got NoneType"),
    ({"summary": {"notes": {"a b": {"x": float("nan")}}}}, 'summary.notes."a b".x', "finite"),
    ({"summary": {"notes": {"big": 2**64}}}, "summary.notes.big", "out of range"),
    ({"summary": {"notes": {"t": {3: "x"}}}}, "summary.notes.t", "string keys"),
    ({"summary": {"actuator_notes": {"layout": {1.5j: 1}}}}, "summary.actuator_notes.layout", "string keys"),
    ({"summary": {"actuator_notes": {"layout": b"x"}}}, "summary.actuator_notes.layout", "got bytes"),
    ({"vehicle": {"label": 3}}, "vehicle.label", "expected a string"),
    ({"plant": {"base_link": ["x"]}}, "plant.base_link", "expected a string"),
    ({"animation": {"title": object()}}, "animation.title", "expected a string"),
    # per-DOF table1 factors reached numpy (the fuzzer's ragged list: "inhomogeneous shape")
    ({"robustness": {"table1": {"added_mass": [1.0, [2.0]]}}}, "table1.added_mass[1]", "expected a number"),
    ({"robustness": {"table1": {"added_mass": [2.0] * 3}}}, "table1.added_mass", "one factor or six"),
    ({"robustness": {"table1": {"linear_damping": "2.0"}}}, "table1.linear_damping", "expected a number"),
    ({"robustness": {"table1": {"quadratic_damping": [True] * 6}}}, "table1.quadratic_damping[0]", "number"),
]


@pytest.mark.parametrize("overrides,path,reason", ERRORS, ids=[e[1] for e in ERRORS])
def test_bad_study_names_its_path(overrides, path, reason):
    with pytest.raises((ValueError, TypeError)) as info:
        studies.load("eelume", overrides)
    msg = str(info.value)
    assert msg.startswith(path) or f" {path}" in msg or f"{path}:" in msg, msg
    assert re.search(re.escape(reason), msg), msg


def test_there_are_at_least_twenty_kinds():
    assert len({path for _, path, _ in ERRORS}) >= 20


def test_bad_toml_and_unknown_study(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(ValueError, match="bad.toml: not valid TOML"):
        studies.load(bad)
    with pytest.raises(ValueError, match="neither a file nor a shipped study"):
        studies.load("no-such-study")


def test_unknown_family_is_named(tmp_path):
    text = open(studies.shipped("eelume")).read()
    plant = text[text.index("[plant]") : text.index("[initial_state]")]
    path = tmp_path / "s.toml"
    path.write_text(text.replace(plant, '[plant]\nfamily = ["generic", "table2"]\n\n'))
    with pytest.raises(ValueError, match=re.escape("plant.family[1]: unknown family 'table2'")):
        studies.load(path)


def test_dotted_string_overrides_are_errors_by_path_too():
    with pytest.raises(ValueError, match=re.escape("run.t_finall: unknown run option")):
        studies.load("eelume", "run.t_finall=3")
    assert studies.load("eelume", ["run.t_final=3", "tasks[2].kind=joint"]).run.t_final == 3.0


def test_a_date_in_the_notes_is_named(tmp_path):
    """TOML has dates, JSON has none: a date in ``[summary.notes]`` could not be written to
    summary.json (it used to be written as its repr), so loading the file says where it is."""
    text = open(studies.shipped("eelume")).read()
    path = tmp_path / "s.toml"
    path.write_text(text.replace("notes = {", "notes = { when = [2026-12-17, 1], ", 1))
    with pytest.raises(TypeError, match=re.escape("summary.notes.when[0]: expected a string, a number")):
        studies.load(path)


def test_plain_notes_survive_toml_json_and_the_dict_form(tmp_path):
    """Notes of every allowed kind come back equal from the TOML file, through JSON (strict,
    no NaN) and through ``to_dict``/``from_dict``; a tuple given in a dict becomes a list."""
    notes = {"s": "ünï", "i": -(2**63), "f": 1.5e-300, "b": False, "l": [1, [2.0, "x"]], "t": {"u": {"v": 1}}}
    text = open(studies.shipped("eelume")).read()
    path = tmp_path / "s.toml"
    inline = json.dumps(notes["t"]).replace(":", " =").replace('"u"', "u").replace('"v"', "v")
    toml_notes = (
        f'notes = {{ s = "ünï", i = {-(2**63)}, f = 1.5e-300, b = false, l = [1, [2.0, "x"]], t = {inline} }}'
    )
    start = text.index("notes = {")
    path.write_text(text[:start] + toml_notes + text[text.index("\n", start) :], encoding="utf-8")
    spec = studies.load(path)
    assert spec.summary["notes"] == notes
    assert json.loads(json.dumps(spec.summary, allow_nan=False)) == spec.summary
    assert StudySpec.from_dict(spec.to_dict(), check=False).summary == spec.summary
    as_tuple = studies.load("eelume", {"summary": {"notes": {"pair": (1, 2.0)}}})
    assert as_tuple.summary["notes"]["pair"] == [1, 2.0]


def test_a_note_cannot_replace_what_the_engine_writes():
    """``summary.notes`` is merged into summary.json: every key the engine itself writes there
    (short runs of the Eelume study, ideal and actuated, read back) is refused as a note, by
    path, except the ``*_definition`` prose a study may reword; a new key is accepted."""
    short = ["run.t_final=0.2"]
    ideal = studies.run(studies.load("eelume", short), runs=["pd"], figures=False, verbose=False)
    act = studies.run(
        studies.load("eelume", short), runs=["pd"], actuators=True, figures=False, verbose=False
    )
    shipped = studies.load("eelume").summary  # the study's own notes are in the summary too
    written = {
        "notes": set(ideal) | set(act) - set(shipped["notes"]),
        "actuator_notes": set(act["actuators"]) - set(shipped["actuator_notes"]),
    }
    assert "runs" in written["notes"] and "pd" in written["notes"]
    for table, keys in written.items():
        for key in sorted(keys):
            note = {"summary": {table: {key: "x"}}}
            if key.endswith("_definition"):
                assert studies.load("eelume", note).summary[table][key] == "x"
                continue
            with pytest.raises(ValueError, match=re.escape(f"summary.{table}.{key}: would replace")):
                studies.load("eelume", note)
    assert (
        studies.load("eelume", {"summary": {"notes": {"operator": "x"}}}).summary["notes"]["operator"] == "x"
    )
