"""``uvms-osc inspect FILE``: what a robot description became (docs/urdf.md).

:func:`inspect_description` reads a URDF or xacro file (and an optional sidecar) with
:func:`uvms_osc.urdf.read_urdf`, builds the model, and returns a plain dict: links with mass,
volume and net buoyancy; moving, welded, locked, propeller and mimic joints; frames;
thrusters with position, axis, limits and lag; where each hydrodynamic quantity came from;
total weight against buoyancy; the condition number of ``M`` at rest; how far ODE's reading
of the plugins' force point departs from ours; and every warning. :func:`format_report`
prints it for a person; ``--json`` prints the dict.
"""

from __future__ import annotations

import json
import math
import os
import warnings as _warnings
from typing import Any

import numpy as np

__all__ = ["inspect_description", "format_report", "add_parser", "run"]


def inspect_description(
    path: str | os.PathLike,
    hydrodynamics: Any = None,
    *,
    base_link: str | None = None,
    lock_zero_range: bool = True,
    xacro_args: dict | None = None,
    packages: dict | None = None,
) -> dict:
    """The inspection report of one description, as a JSON-ready dict."""
    from . import Model
    from .urdf import read_urdf

    parsed = read_urdf(
        path,
        hydrodynamics,
        base_link,
        lock_zero_range=lock_zero_range,
        xacro_args=xacro_args,
        packages=packages,
    )
    spec = parsed.spec
    with _warnings.catch_warnings():
        _warnings.simplefilter("ignore")
        model = Model.from_dict(spec)
    g_vec = np.asarray(spec["gravity"], dtype=float)
    g = float(np.linalg.norm(g_vec))
    rho = float(spec["fluid_density"])
    members: dict[str, list[str]] = {}
    for name, rep in parsed.merged.items():
        members.setdefault(rep, []).append(name)
    links = []
    weight = buoyancy = 0.0
    for link in spec["links"]:
        w = float(link["mass"]) * g
        b = rho * float(link.get("volume", 0.0)) * g
        weight += w
        buoyancy += b
        links.append(
            {
                "name": link["name"],
                "parent": link.get("parent"),
                "mass": float(link["mass"]),
                "volume": float(link.get("volume", 0.0)),
                "net_buoyancy": b - w,
                "merged": members.get(link["name"], []),
                # per URDF link welded into this one (itself first), per quantity, its source
                "hydrodynamics": {
                    n: dict(parsed.sources[n])
                    for n in [link["name"], *members.get(link["name"], [])]
                    if parsed.sources.get(n)
                },
                "added_mass": "added_mass" in link,
                "attached": [a.get("name") for a in link.get("attached", [])],
                "damping": (link.get("damping") or {}).get("kind"),
            }
        )
    joints = []
    for name, link in zip(parsed.joint_names, spec["links"][1:]):
        joints.append(
            {
                "name": name,
                "state": "mimic" if name in parsed.mimic else "moving",
                "child": link["name"],
                "parent": link["parent"],
                "axis": list(link["joint"]["axis"]),
                "mimic": parsed.mimic.get(name),
            }
        )
    welded_names = set(parsed.locked) | set(parsed.propellers)
    for name in parsed.locked:
        joints.append({"name": name, "state": "locked"})
    for name, prop in parsed.propellers.items():
        joints.append({"name": name, "state": "propeller", "child": prop})
    thrusters = []
    for k, t in enumerate(spec.get("thrusters", [])):
        thrusters.append(
            {
                "name": parsed.thruster_names[k] if k < len(parsed.thruster_names) else None,
                "link": t["link"],
                "xyz": [float(x) for x in t.get("xyz", [0, 0, 0])],
                "axis": [float(x) for x in t["direction"]],
                "f_min": t.get("f_min"),  # None: unlimited
                "f_max": t.get("f_max"),
                "time_constant": t.get("time_constant", 0.0),
                "source": parsed.thruster_sources[k] if k < len(parsed.thruster_sources) else None,
            }
        )
    xi = np.zeros(model.nq)
    xi[3] = 1.0
    cond = float(np.linalg.cond(model.mass_matrix(xi)))
    return {
        "file": os.fspath(path),
        "hydrodynamics_source": parsed.hydrodynamics_source,
        "fluid_density": rho,
        "gravity": g_vec.tolist(),
        "links": links,
        "joints": joints,
        "welded_joints": sorted(welded_names),
        "frames": [{"name": f["name"], "link": f["link"]} for f in spec.get("frames", [])],
        "thrusters": thrusters,
        "sources": parsed.sources,
        "weight": weight,
        "buoyancy": buoyancy,
        "net_buoyancy": buoyancy - weight,
        "cond_M_at_rest": cond,
        "ode_offsets": parsed.ode_offsets,
        "joint_limits": parsed.joint_limits,
        "warnings": list(parsed.warnings),
    }


def _num(x: float) -> str:
    if isinstance(x, float) and math.isinf(x):
        return "-inf" if x < 0 else "inf"
    return f"{x:.6g}"


def format_report(r: dict) -> str:
    """The report for a person: one section per kind of thing."""
    out = [
        f"{r['file']}  (hydrodynamics: {r['hydrodynamics_source'] or 'none, dry'}; rho = "
        f"{_num(r['fluid_density'])})"
    ]
    out.append("")
    out.append(f"links ({len(r['links'])}):  mass [kg]  volume [m^3]  net buoyancy [N]  hydrodynamics")
    for link in r["links"]:
        src = "; ".join(_sources(n, d) for n, d in link["hydrodynamics"].items()) or "-"
        out.append(
            f"  {link['name']}: {_num(link['mass'])}  {_num(link['volume'])}  {_num(link['net_buoyancy'])} "
            f" {src}"
        )
        if link["merged"]:
            out.append(f"      welded in: {', '.join(link['merged'])}")
        if link["attached"]:
            out.append(
                f"      damping kept at their own frames (attached): {', '.join(map(str, link['attached']))}"
            )
    out.append("")
    out.append(f"joints ({len(r['joints'])}):")
    for j in r["joints"]:
        if j["state"] in ("moving", "mimic"):
            line = f"  {j['name']} ({j['state']}): {j['parent']} -> {j['child']}, axis {_vec(j['axis'])}"
            lim = r["joint_limits"].get(j["name"])
            if lim:
                line += ", limits " + ", ".join(f"{k} {_num(v)}" for k, v in lim.items())
            if j.get("mimic"):
                m = j["mimic"]
                line += f"; mimics {m['joint']} x{_num(m['multiplier'])} + {_num(m['offset'])} (not enforced)"
            out.append(line)
        elif j["state"] == "locked":
            out.append(f"  {j['name']} (locked: lower == upper, welded)")
        else:
            out.append(f"  {j['name']} (propeller {j['child']}: welded, thrust applied on its parent)")
    out.append("")
    out.append(
        f"frames ({len(r['frames'])}): " + ", ".join(f"{f['name']} (on {f['link']})" for f in r["frames"])
    )
    out.append("")
    out.append(f"thrusters ({len(r['thrusters'])}):")
    for t in r["thrusters"]:
        out.append(
            f"  {t['name'] or '-'} on {t['link']} at {_vec(t['xyz'])} along {_vec(t['axis'])}: "
            f"[{_lim(t['f_min'], '-inf')}, {_lim(t['f_max'], 'inf')}] N, lag {_num(t['time_constant'])} s "
            f"({t['source']})"
        )
    out.append("")
    out.append(
        f"weight {_num(r['weight'])} N, buoyancy {_num(r['buoyancy'])} N, net buoyancy "
        f"{_num(r['net_buoyancy'])} N"
    )
    out.append(f"cond(M) at rest: {_num(r['cond_M_at_rest'])}")
    if r["ode_offsets"]:
        out.append("")
        out.append(
            "ODE's reading (force at the centre of mass, velocity at the origin) vs ours (at the origin):"
        )
        for name, d in r["ode_offsets"].items():
            out.append(
                f"  {name}: centre of mass {_num(d['com_offset'])} m off the origin, added mass differs by "
                f"{d['added_mass_difference']:.1%}"
            )
    out.append("")
    out.append(f"warnings ({len(r['warnings'])}):")
    out.extend(f"  - {w}" for w in r["warnings"])
    return "\n".join(out)


def _sources(name: str, d: dict) -> str:
    by: dict[str, list[str]] = {}
    for k, v in d.items():
        by.setdefault(v, []).append(k)
    return f"{name}: " + ", ".join(f"{'/'.join(ks)} <- {v}" for v, ks in by.items())


def _lim(x, unlimited: str) -> str:
    return unlimited if x is None else _num(x)


def _vec(v) -> str:
    return "(" + ", ".join(f"{x:.4g}" for x in v) + ")"


def _pairs(items, flag: str) -> dict:
    out = {}
    for item in items or []:
        if "=" not in item:
            raise ValueError(f"{flag} {item!r}: expected NAME=VALUE")
        k, v = item.split("=", 1)
        out[k] = v
    return out


def add_parser(sub) -> None:
    """The ``inspect`` subcommand on an argparse subparsers object."""
    i = sub.add_parser("inspect", help="print what a URDF/xacro description becomes as a model")
    i.add_argument("file", help="URDF or xacro file")
    i.add_argument("--hydrodynamics", default=None, help="TOML sidecar (docs/urdf.md)")
    i.add_argument("--json", action="store_true", help="print the report as JSON")
    i.add_argument("--base-link", default=None, help="the floating base (default: the root link)")
    i.add_argument("--keep-locked", action="store_true", help="keep revolute joints with lower == upper")
    i.add_argument("--xacro-arg", action="append", metavar="NAME=VALUE", help="a xacro argument (repeatable)")
    i.add_argument(
        "--package", action="append", metavar="NAME=PATH", help="where $(find NAME) is (repeatable)"
    )


def run(args) -> int:
    """Run ``inspect``; errors print as ``uvms-osc: error: ...`` with exit code 2."""
    from ._core import ModelError

    try:
        report = inspect_description(
            args.file,
            args.hydrodynamics,
            base_link=args.base_link,
            lock_zero_range=not args.keep_locked,
            xacro_args=_pairs(args.xacro_arg, "--xacro-arg") or None,
            packages=_pairs(args.package, "--package") or None,
        )
    except (ModelError, ValueError, OSError) as exc:
        import sys

        print(f"uvms-osc: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(report, indent=2, default=_json_default))
    else:
        print(format_report(report))
    return 0


def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(type(x).__name__)
