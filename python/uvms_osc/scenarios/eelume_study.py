"""The seed's simulation study (Sec. 5) on the Eelume vehicle: tasks, references, laws.

Tasks, highest priority first: the base (tail) pose, the end-effector (head tip) pose,
and the joint rates (damping only, ``a_3 = -10 theta_dot``).

The paper does not print its references (its Fig. 3), only what they do: the two pose
tasks are compatible from the S-shape start, then the end-effector is asked too far from
the base, so that ``m_2`` drops below 6 a little before ``t = 40 s``; 60 s in all. The
references below are designed to do that (``docs/study.md`` has the evidence). All are
:class:`~uvms_osc.trajectories.MinJerkWaypoints` (rest-to-rest quintic segments).

*Base* (:data:`BASE_WAYPOINTS`, inertial NED, rpy in rad), then at rest:

    t =  0 s   p = (0, 0, 0)          rpy = (0, 0, 0)
    t = 20 s   p = (1.5, 0.5, 0.5)    rpy = (0, 0, 0.3)    (forward, right, 0.5 m deeper, yaw)

*End-effector* (:func:`end_effector_waypoints`):

    t =  0 s   the S-shape head-tip pose (2.35 m from the base origin)
    t = 20 s   the same pose carried rigidly with the base reference (compatible tasks)
    t = 23.5 s (EE_PULL_START) the same, at rest
    t = 43.5 s (EE_PULL_END)   p_base + R_base (3.5, 0, 0) with the base attitude:
               0.2 m beyond the straight reach of 3.30 m (EE_FAR_DISTANCE = 3.5 m)

then at rest. With eps_i = 5e-3 (:data:`STUDY_RANK_THRESHOLD`) a controller that tracks
the references (GSTA on the perturbed plant, or either law with the perfect model) loses
the end-effector x direction at t = 38.5 s and roll at 38.9 s (m_2: 6 -> 5 -> 4).

The end-effector poses are built from the model's kinematics at the initial state, so
the initial errors are zero for either backend.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import quaternion as quat
from ..control.laws import GSTA, PD
from ..tasks import FrameTask, JointTask
from ..trajectories import JointReference, MinJerkWaypoints

__all__ = [
    "KP",
    "KD",
    "KD_JOINTS",
    "GSTA_GAINS",
    "STUDY_TRANSITION_WIDTHS",
    "STUDY_ALLOCATION_REGULARIZATION",
    "BASE_WAYPOINTS",
    "EE_PULL_START",
    "EE_PULL_END",
    "EE_FAR_DISTANCE",
    "STUDY_RANK_THRESHOLD",
    "Scenario",
    "study_tasks",
    "base_trajectory",
    "end_effector_waypoints",
    "pd_laws",
    "gsta_laws",
    "eelume_study",
]

#: eelume.md, "The paper's controller settings": PD gains of tasks 1 and 2
KP = (0.5, 0.5, 0.5, 1.0, 1.0, 1.0)
KD = (5.0, 5.0, 5.0, 3.0, 3.0, 3.0)
#: task 3, damping only
KD_JOINTS = 10.0
#: GSTA of tasks 1 and 2: A = B = I6, L = 1, Omega = I6 (not printed; the natural reading), eps
GSTA_GAINS = {"A": 1.0, "B": 1.0, "L": 1.0, "Omega": 1.0, "eps": 0.01}

#: (t [s], position [m], rpy [rad]) of the base reference
BASE_WAYPOINTS = (
    (0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
    (20.0, (1.5, 0.5, 0.5), (0.0, 0.0, 0.3)),
)
#: the end-effector leaves the S-shape pose at this time, s
EE_PULL_START = 23.5
#: and arrives at its too-far target at this time, s
EE_PULL_END = 43.5
#: distance of the too-far target from the base origin, along the base x-axis, m
EE_FAR_DISTANCE = 3.5
#: eigenvalue threshold eps_i for the study (see the controller docstring for units)
STUDY_RANK_THRESHOLD = 5e-3
#: widths of the smooth rank transition per task (``--rank-transition smooth``): base
#: 5e-3..1e-2 (its smallest eigenvalue stays above 1.04e-2, so it is never blended),
#: end-effector 5e-3..1.25e-2 (below its S-shape eigenvalues, >= 1.76e-2), joints
#: 5e-3..0.13 (below its eigenvalues >= 0.14). The joint task's band is wide because the
#: directions the end-effector task fades out reappear in ``Phi_3`` with eigenvalues that
#: rise from 0 as ``(1 - h_2) sigma``: a narrow band there would switch them in within a few
#: steps (docs/study.md, "Smooth rank transitions").
STUDY_TRANSITION_WIDTHS = (1.0, 1.5, 25.0)
#: Tikhonov weight of the study's allocation (N^-2 per unit command^2): it makes the
#: 15-actuator, 14-DoF allocation unique (and so continuous in time) at a cost of about
#: 1e-4 N in the residual of a reachable tau.
STUDY_ALLOCATION_REGULARIZATION = 1e-6


@dataclass
class Scenario:
    """Everything a run of the study needs except the plant, the controller and the laws."""

    tasks: list
    references: list
    xi0: np.ndarray
    zeta0: np.ndarray
    t_final: float
    dt: float
    rank_threshold: float
    waypoints: dict = field(default_factory=dict)

    def laws(self, kind: str) -> list:
        """Fresh task laws: ``"pd"`` or ``"gsta"`` (task 3 is always damping only)."""
        if kind == "pd":
            return pd_laws()
        if kind == "gsta":
            return gsta_laws()
        raise ValueError(f"kind: expected 'pd' or 'gsta', got {kind!r}")


def study_tasks() -> list:
    """Base pose, end-effector pose, joint damping (in priority order)."""
    return [FrameTask("base"), FrameTask("end_effector"), JointTask()]


def pd_laws() -> list:
    """Fresh PD laws of the study (eelume.md): ``KP``, ``KD`` (1/s^2, 1/s) on the base and
    end-effector poses, joint damping ``KD_JOINTS`` (1/s)."""
    return [PD(KP, KD), PD(KP, KD), PD(0.0, KD_JOINTS)]


def gsta_laws() -> list:
    """Fresh GSTA laws (``GSTA_GAINS``) on the base and end-effector poses, and the joint damping PD."""
    return [GSTA(**GSTA_GAINS), GSTA(**GSTA_GAINS), PD(0.0, KD_JOINTS)]


def base_trajectory(waypoints=BASE_WAYPOINTS) -> MinJerkWaypoints:
    """The base's minimum-jerk reference through ``waypoints`` (``(t [s], position [m], rpy [rad])`` each)."""
    t = [w[0] for w in waypoints]
    p = [w[1] for w in waypoints]
    rpy = [w[2] for w in waypoints]
    return MinJerkWaypoints(t, p, rpy)


def end_effector_waypoints(
    p_ee0,
    q_ee0,
    base: MinJerkWaypoints,
    pull_start=EE_PULL_START,
    pull_end=EE_PULL_END,
    far_distance=EE_FAR_DISTANCE,
):
    """Waypoint arrays ``(times, positions, quaternions)`` of the end-effector reference.

    ``p_ee0``, ``q_ee0``: the end-effector pose at the initial state, whose base pose is the
    first base waypoint. At every base waypoint time before ``pull_start``, and at
    ``pull_start``, the end-effector pose is the initial one carried rigidly with the base
    reference; at ``pull_end`` it is ``p_base + R_base (far_distance, 0, 0)`` with the base
    attitude (the pose of the head tip of a straight vehicle ``far_distance`` long).
    """
    if not base.times[0] < pull_start < pull_end:
        raise ValueError("expected first base waypoint time < pull_start < pull_end")
    R_b0 = quat.to_matrix(base.quaternions[0])
    p_rel = R_b0.T @ (np.asarray(p_ee0, dtype=float) - base.positions[0])  # tip in the base frame
    q_rel = quat.multiply(quat.conjugate(base.quaternions[0]), np.asarray(q_ee0, dtype=float))

    def carried(t, offset):
        """End-effector pose at ``offset`` (base frame) of the base reference at ``t``."""
        ref = base(t)
        return ref.position + quat.to_matrix(ref.quaternion) @ offset, ref.quaternion

    times = [t for t in base.times if t < pull_start] + [pull_start]
    positions, quaternions = [], []
    for t in times:
        p, q_b = carried(t, p_rel)
        positions.append(p)
        quaternions.append(quat.multiply(q_b, q_rel))
    p, q_b = carried(pull_end, np.array([far_distance, 0.0, 0.0]))
    times.append(pull_end)
    positions.append(p)
    quaternions.append(q_b)
    return np.array(times), np.array(positions), np.array(quaternions)


def eelume_study(
    model,
    t_final: float = 60.0,
    dt: float = 0.01,
    rank_threshold=STUDY_RANK_THRESHOLD,
    base_waypoints=BASE_WAYPOINTS,
    pull_start=EE_PULL_START,
    pull_end=EE_PULL_END,
    far_distance=EE_FAR_DISTANCE,
) -> Scenario:
    """The study scenario; ``model`` (either backend) supplies the initial end-effector pose."""
    from .. import eelume

    xi0, zeta0 = eelume.initial_state()
    base = base_trajectory(base_waypoints)
    if not (
        np.allclose(xi0[0:3], base.positions[0]) and np.allclose(np.abs(xi0[3:7] @ base.quaternions[0]), 1.0)
    ):
        raise ValueError("base_waypoints: the first waypoint must be the initial base pose")
    p_ee0, q_ee0 = model.frame_pose(xi0, "end_effector")
    t_ee, p_ee, q_ee = end_effector_waypoints(p_ee0, q_ee0, base, pull_start, pull_end, far_distance)
    ee = MinJerkWaypoints(t_ee, p_ee, q_ee)
    joints = JointReference(eelume.THETA0)  # only theta_dot_d = 0 matters (kp = 0)
    return Scenario(
        tasks=study_tasks(),
        references=[base, ee, joints],
        xi0=xi0,
        zeta0=zeta0,
        t_final=float(t_final),
        dt=float(dt),
        rank_threshold=rank_threshold,
        waypoints={"base": base.to_dict(), "end_effector": ee.to_dict()},
    )
