"""The GSTA under a 100 Hz control period: what makes the BlueROV2-Alpha far reach cycle.

The numbers behind docs/bluerov2_alpha.md ("At 100 Hz") and docs/design.md ("Control period").

    PYTHONPATH=python python benches/gsta_sampled.py scalar      # the discretisations on 1 DoF
    PYTHONPATH=python python benches/gsta_sampled.py far-reach   # the study's far reach, 10 ms

``scalar``: the study's end-effector GSTA (A = B = 8, L = 1, eps = 0.01) on a double
integrator held over each period, explicit (the package's :class:`uvms_osc.control.GSTA`)
against the implicit discretisation of the super-twisting law (Acary & Brogliato 2010;
Brogliato, Polyakov & Efimov 2020). That law is a prototype here, not part of the package.

``far-reach``: the perfect-model GSTA run at ``control_dt = 10 ms`` (implicit plant step at
2 ms), one change at a time (a law, a study setting, or a rank hysteresis in the
controller). It reports the jaw-tip rank flips after 30 s, the largest ``|tau|``, the
largest GSTA integrator ``|v|`` and the final jaw-tip error.

Nothing here is a test: it prints numbers.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from uvms_osc import studies
from uvms_osc.control.laws import GSTA
from uvms_osc.simulation import simulate
from uvms_osc.studies import build, engine


def implicit_sigma(z, h, A, B, L):
    """``s = z - h A phi1(s) - h^2 B phi2(s)`` with the set-valued sign: ``(s, Sgn(s))``.

    With ``r = |s|^(1/2)``: ``(1 + hAL + h^2 B L^2) r^2 + (hA + 3/2 h^2 B L) r + h^2 B / 2 = |z|``
    if ``|z| > h^2 B / 2``, else ``s = 0`` and ``Sgn(s) = z / (h^2 B / 2)``.
    """
    c0 = 0.5 * h * h * B
    a2 = 1.0 + h * A * L + h * h * B * L * L
    a1 = h * A + 1.5 * h * h * B * L
    rhs = np.maximum(np.abs(z) - c0, 0.0)
    r = 2.0 * rhs / (a1 + np.sqrt(a1 * a1 + 4.0 * a2 * rhs))
    s = np.sign(z) * r * r
    sg = np.where(rhs > 0.0, np.sign(z), z / np.where(c0 > 0.0, c0, 1.0))
    return s, sg


class ImplicitGSTA(GSTA):
    """The GSTA with ``phi1``, ``phi2`` at the predicted ``sigma_{k+1}`` (sample time ``h``)."""

    def __init__(self, h, **gains):
        super().__init__(**gains)
        self.h = float(h)

    def command(self, t, error, error_rate, x_ddot_d):
        error, error_rate = np.asarray(error, float), np.asarray(error_rate, float)
        self._ensure_state(error.size)
        self.sigma = error_rate + self.Omega * error
        sp, sg = implicit_sigma(self.sigma + self.h * self.v, self.h, self.A, self.B, self.L)
        sq = np.sign(sp) * np.sqrt(np.abs(sp))
        self.v_dot = -self.B * (0.5 * sg + 1.5 * self.L * sq + self.L * self.L * sp)
        a = -self.A * (sq + self.L * sp) + self.v + self.h * self.v_dot
        return a + x_ddot_d - self.Omega * error_rate


class ReentryResetGSTA(GSTA):
    """The GSTA with ``v`` zeroed along directions that come back into the controllable basis."""

    def advance(self, dt, controllable_basis=None, weights=None):
        before = self._frozen
        super().advance(dt, controllable_basis, weights)
        if controllable_basis is None or before is None:
            return
        U = np.asarray(controllable_basis, float).reshape(self.v.size, -1)
        if U.shape[1] > before.shape[1]:
            w, V = np.linalg.eigh(U @ U.T - before @ before.T)
            new = V[:, w > 0.5]
            self.v = self.v - new @ (new.T @ self.v)


class Hysteresis:
    """A rank hysteresis from two Rust controllers: the jaw tip's radial direction is dropped
    below ``lo``'s threshold and re-admitted only above ``hi``'s (by the last update's rank)."""

    def __init__(self, lo, hi):
        self.lo, self.hi, self.rank = lo, hi, None

    def __getattr__(self, name):
        return getattr(self.lo, name)

    def compute(self, xi, zeta, accelerations):
        c = self.lo if self.rank is None or self.rank >= 3 else self.hi
        out = c.compute(xi, zeta, accelerations)
        self.rank = out.ranks[1]
        return out


def double_integrator(law, h, t_final=5.0, x0=0.5, xd0=0.0, d=0.0):
    """``x'' = a + d`` with ``a`` held over each ``h``; the law's ``sigma`` of the last 2 s."""
    x, xd, sig = x0, xd0, []
    for k in range(int(round(t_final / h))):
        a = law.command(k * h, np.array([x]), np.array([xd]), np.array([0.0]))[0]
        law.advance(h)
        acc = a + d
        x, xd = x + h * xd + 0.5 * h * h * acc, xd + h * acc
        sig.append(float(law.sigma[0]))
    tail = np.abs(sig[-int(round(2.0 / h)) :])
    return {"sigma_max_last_2s": float(tail.max()), "sigma_final": sig[-1], "v_final": float(law.v[0])}


def scalar() -> dict:
    gains = {"A": 8.0, "B": 8.0, "L": 1.0, "eps": 0.01}
    out = {}
    for h in (0.01, 0.05):
        for name, make in (("explicit", lambda h, **g: GSTA(**g)), ("implicit", ImplicitGSTA)):
            out[f"{name}, h = {h * 1e3:g} ms, Omega = 1, from x = 0.5"] = double_integrator(
                make(h, Omega=1.0, **gains), h
            )
            out[f"{name}, h = {h * 1e3:g} ms, Omega = 0, constant disturbance 0.3"] = double_integrator(
                make(h, Omega=0.0, **gains), h, x0=0.0, xd0=0.5, d=0.3
            )
    return out


def _metrics(res) -> dict:
    far = res.t >= 30.0
    ok = far & np.isfinite(res.tau).all(axis=1)
    ee = res.tasks[1]
    return {
        "status": res.status,
        "rank_flips": int(np.count_nonzero(np.diff(ee.rank[far]))),
        "max_tau": float(np.abs(res.tau[ok]).max()),
        "max_v": float(np.linalg.norm(ee.v[ok], axis=1).max()) if ee.v is not None else 0.0,
        "final_ee_error_m": float(np.linalg.norm(ee.error[-1])),
    }


def far_reach(run="gsta_perfect") -> dict:
    base = {"dt": 0.002, "integrator": "implicit", "control_dt": 0.01}
    ee = {"kind": "gsta", "A": 8.0, "B": 8.0, "L": 1.0, "Omega": 1.0, "eps": 0.01}
    cases = {
        "the study (jaw-tip threshold 0.1)": ({}, None, None),
        "eps = 0.05": ({}, {"gsta": {"end_effector": dict(ee, eps=0.05)}}, None),
        "eps = 0.2": ({}, {"gsta": {"end_effector": dict(ee, eps=0.2)}}, None),
        "B = 0 (no integrator)": ({}, {"gsta": {"end_effector": dict(ee, B=0.0)}}, None),
        "implicit super-twisting discretisation": ({}, None, ImplicitGSTA),
        "v reset on re-entry": ({}, None, ReentryResetGSTA),
        "rank hysteresis: drop at 0.1, re-admit above 0.4": ({}, None, Hysteresis),
        "smooth transition, widths (1, 3, 1)": (
            {"rank_transition": "smooth", "transition_width": [1.0, 3.0, 1.0]},
            None,
            None,
        ),
        "jaw-tip threshold 0.3": ({"rank_threshold": [5e-3, 0.3, 5e-3]}, None, None),
        "jaw-tip threshold 0.4": ({"rank_threshold": [5e-3, 0.4, 5e-3]}, None, None),
    }
    out = {}
    for label, (run_over, laws_over, law_cls) in cases.items():
        over: dict = {"run": dict(base, **run_over)}
        if laws_over:
            over["laws"] = laws_over
        spec = studies.load("bluerov2-alpha", over)
        if law_cls is None:
            res = engine.run_case(spec, run, diagnostics_every=0)
        else:  # a user law: the Python loop
            law, _ = engine.parse_run(spec, run)
            est, plant, _ = engine._models(spec, "rust")
            sc = build.scenario(spec, est)
            controller = engine._controller("rust", est, sc.tasks, spec.run)
            if law_cls is Hysteresis:
                laws = sc.laws(law)
                hi = spec.run.replace(rank_threshold=(5e-3, 0.4, 5e-3))
                controller = Hysteresis(controller, engine._controller("rust", est, sc.tasks, hi))
            else:
                laws = [
                    (ImplicitGSTA(0.01, **_gains(g)) if law_cls is ImplicitGSTA else law_cls(**_gains(g)))
                    if type(g) is GSTA
                    else g
                    for g in sc.laws(law)
                ]
            pl = est if run.endswith("_perfect") else plant
            res = simulate(
                pl, controller, laws, sc.references, sc.xi0, sc.zeta0, options=spec.run, tasks=sc.tasks
            )
        out[label] = _metrics(res)
        print(label, json.dumps(out[label]), flush=True)
    return out


def _gains(g: GSTA) -> dict:
    return {"A": g.A, "B": g.B, "L": g.L, "Omega": g.Omega, "eps": g.eps}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("what", choices=("scalar", "far-reach"))
    p.add_argument("--run", default="gsta_perfect")
    a = p.parse_args(argv)
    out = scalar() if a.what == "scalar" else far_reach(a.run)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
