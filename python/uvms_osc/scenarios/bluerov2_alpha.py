"""The BlueROV2-Alpha scenario: hold station, reach, come back, reach too far.

Tasks, in priority order: (1) the base pose (``FrameTask("base_link")``, hold station at
the origin, level); (2) the jaw-tip position (``PositionTask("end_effector")``, dim 3: a
4-joint arm with the base held cannot also hold the jaw's attitude); (3) joint damping
(``a_3 = -KD_JOINTS theta_dot``, as the Eelume study).

End-effector reference (minimum jerk between waypoints, inertial = vehicle frame at the
start, NED):

    t =  0 s   p0, the stowed jaw tip (0.289 m behind, 0.079 m below the shoulder axis)
    t = 10 s   p0 + (0.4, 0, 0.2): 0.4 m ahead and 0.2 m down    (0.30 m from the shoulder)
    t = 15 s   the same, held
    t = 25 s   p0, back
    t = 30 s   p0, held
    t = 40 s   p0 + (0.75, 0, 0.35): beyond the reach            (0.63 m; the reach is 0.41 m)
    t = 50 s   end

The shoulder reaches 0.41 m (``bluerov2_alpha``) and no closer than 0.11 m (the elbow
folded). The stowed pose and the first target are 0.30 m from the shoulder axis, and the
straight path between them passes 0.20 m from it: the reach stays away from both workspace
boundaries; so does the path to the second target (0.19 m from the axis at its closest),
which is outside the workspace, so the arm straightens, the task Jacobian loses
its radial direction and ``m_2`` drops from 3 to 2 (the rank-loss path of eqs. 11-18).

Gains: the base task keeps the Eelume study's (eelume.md). The end-effector task's are
faster, because the Eelume's ``kp = 0.5`` puts a pole at 0.1 rad/s, too slow for a 0.4 m
arm. Both laws get the same derivative gain: ``PD(kp=16, kd=8)`` and ``GSTA(A=B=8, L=1,
Omega=1)`` (linear part: ``kd = kp = A L = 8``, plus the integral). Step ``DT = 0.002 s``:
Kolano et al.'s drag on links of 0.1-0.4 kg makes the perturbed arm stiff, and explicit
Euler at the paper's 0.01 s diverges there (docs/bluerov2_alpha.md). Rank thresholds
(``RANK_THRESHOLD``) are per task: ``5e-3`` for the base as in the Eelume study (its
smallest ``Phi`` eigenvalue is ``1/35 kg``), ``0.1 /kg`` for the jaw tip (whose ``Phi``
eigenvalues are 0.5-4.5 /kg away from singularities), ``5e-3`` for the joints.
"""

from __future__ import annotations

import numpy as np

from ..control import GSTA, PD
from ..tasks import FrameTask, JointTask, PositionTask
from ..trajectories import JointReference, MinJerkWaypoints
from .eelume_study import GSTA_GAINS, KD, KD_JOINTS, KP, Scenario

__all__ = [
    "BASE",
    "END_EFFECTOR",
    "REACH_OFFSET",
    "FAR_OFFSET",
    "EE_TIMES",
    "T_FINAL",
    "DT",
    "RANK_THRESHOLD",
    "EE_KP",
    "EE_KD",
    "EE_GSTA_GAINS",
    "BlueROV2AlphaScenario",
    "bluerov2_alpha_scenario",
    "pd_laws",
    "gsta_laws",
]

BASE = "base_link"
END_EFFECTOR = "end_effector"
#: the reachable target, from the stowed jaw tip (vehicle frame, FRD), m
REACH_OFFSET = (0.4, 0.0, 0.2)
#: the unreachable target, from the stowed jaw tip, m
FAR_OFFSET = (0.75, 0.0, 0.35)
#: waypoint times of the end-effector reference, s, and which offset each one has
EE_TIMES = (0.0, 10.0, 15.0, 25.0, 30.0, 40.0)
_EE_OFFSETS = (None, REACH_OFFSET, REACH_OFFSET, None, None, FAR_OFFSET)
T_FINAL = 50.0
DT = 0.002
#: eps_i of Phi_i = J_i M^-1 N_i J_i^T per task (base, jaw tip, joints); see the docstring
RANK_THRESHOLD = (5e-3, 0.1, 5e-3)
#: end-effector task gains
EE_KP, EE_KD = 16.0, 8.0
EE_GSTA_GAINS = {"A": 8.0, "B": 8.0, "L": 1.0, "Omega": 1.0, "eps": 0.01}


def pd_laws() -> list:
    """Fresh PD laws: ``KP``, ``KD`` on the base pose, ``EE_KP``, ``EE_KD`` on the jaw tip, joint damping."""
    return [PD(KP, KD), PD(EE_KP, EE_KD), PD(0.0, KD_JOINTS)]


def gsta_laws() -> list:
    """Fresh GSTA laws: ``GSTA_GAINS`` on the base, ``EE_GSTA_GAINS`` on the jaw tip, joint damping PD."""
    return [GSTA(**GSTA_GAINS), GSTA(**EE_GSTA_GAINS), PD(0.0, KD_JOINTS)]


class BlueROV2AlphaScenario(Scenario):
    """A :class:`~uvms_osc.scenarios.Scenario` whose laws fit a 3-D end-effector task."""

    def laws(self, kind: str) -> list:
        """Fresh task laws: ``"pd"`` or ``"gsta"`` (the joint task is always damping only)."""
        if kind == "pd":
            return pd_laws()
        if kind == "gsta":
            return gsta_laws()
        raise ValueError(f"kind: expected 'pd' or 'gsta', got {kind!r}")


def bluerov2_alpha_scenario(
    model, t_final: float = T_FINAL, dt: float = DT, rank_threshold=RANK_THRESHOLD
) -> BlueROV2AlphaScenario:
    """The scenario; ``model`` (either backend) gives the stowed jaw-tip position."""
    from ..vehicles import bluerov2_alpha

    xi0, zeta0 = bluerov2_alpha.initial_state()
    p_base, q_base = model.frame_pose(xi0, BASE)
    base = MinJerkWaypoints([0.0, float(t_final)], [p_base, p_base], [q_base, q_base])
    p0 = model.frame_pose(xi0, END_EFFECTOR)[0]
    positions = [p0 if off is None else p0 + np.asarray(off) for off in _EE_OFFSETS]
    ee = MinJerkWaypoints(list(EE_TIMES), positions)
    return BlueROV2AlphaScenario(
        tasks=[FrameTask(BASE), PositionTask(END_EFFECTOR), JointTask()],
        references=[base, ee, JointReference(bluerov2_alpha.THETA0)],
        xi0=xi0,
        zeta0=zeta0,
        t_final=float(t_final),
        dt=float(dt),
        rank_threshold=rank_threshold,
        waypoints={"base": base.to_dict(), "end_effector": ee.to_dict()},
    )
