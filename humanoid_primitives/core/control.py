"""Joint-space feedback that is safe to run in torque mode at the simulator's time step.

Torque-mode PD is integrated explicitly by the physics: a damping gain above about
``I_eff / dt`` (``I_eff`` the inertia a joint's torque meets with everything else free, see
:meth:`RigidBodyDynamics.effective_joint_inertia`) makes the joint oscillate at the step rate
and blow up. The human-like segment inertias of this robot are small where two joints meet
on a light link (toes 2·10⁻⁴ kg·m², trunk pitch about 0.03 kg·m²), so gains are always
passed through :func:`bounded_gains` before use.
"""

from __future__ import annotations

import fnmatch

import numpy as np

from humanoid_primitives.core.dynamics import RigidBodyDynamics
from humanoid_primitives.core.robot_model import SIDES, RobotModel

# Nominal holding gains by joint-name pattern (first match wins): kp N·m/rad, kd N·m·s/rad.
DEFAULT_HOLD_GAINS: tuple[tuple[str, float, float], ...] = (
    ("*_hip_z", 300.0, 10.0),
    ("*_hip_*", 1000.0, 30.0),
    ("*_knee", 1000.0, 30.0),
    ("*_ankle_*", 1500.0, 40.0),
    ("*_toe", 20.0, 0.5),
    ("lumbar_*", 600.0, 20.0),
    ("thoracolumbar_*", 600.0, 20.0),
    ("midthoracic_*", 600.0, 20.0),
    ("neck_*", 100.0, 5.0),
    ("*_shoulder_*", 150.0, 5.0),
    ("*_elbow", 60.0, 2.0),
    ("*_wrist", 10.0, 0.5),
)
DAMPING_STABILITY_FRACTION = 0.5  # kd ≤ fraction · I_eff / dt
STIFFNESS_STABILITY_FRACTION = 0.25  # kp ≤ fraction · I_eff / dt²  (ω·dt ≤ 0.5)


def gains_by_pattern(
    model: RobotModel, table: tuple[tuple[str, float, float], ...] = DEFAULT_HOLD_GAINS
) -> tuple[np.ndarray, np.ndarray]:
    """(kp, kd), each (n_joints,), from a table of (joint-name glob, kp, kd)."""
    kp, kd = np.zeros(model.n_joints), np.zeros(model.n_joints)
    for i, name in enumerate(model.joint_names):
        for pattern, p_gain, d_gain in table:
            if fnmatch.fnmatchcase(name, pattern):
                kp[i], kd[i] = p_gain, d_gain
                break
        else:
            raise ValueError(f"no gain pattern matches joint {name}")
    return kp, kd


def bounded_gains(
    kp: np.ndarray, kd: np.ndarray, effective_inertia: np.ndarray, time_step: float
) -> tuple[np.ndarray, np.ndarray]:
    """Clip (kp, kd) to what explicit integration at ``time_step`` keeps stable for a joint
    whose torque meets ``effective_inertia`` (all (n,), SI units)."""
    kd_max = DAMPING_STABILITY_FRACTION * effective_inertia / time_step
    kp_max = STIFFNESS_STABILITY_FRACTION * effective_inertia / time_step**2
    return np.minimum(kp, kp_max), np.minimum(kd, kd_max)


class PostureController:
    """Hold (or track) a posture on the supporting feet: PD about the reference plus the
    static-equilibrium (gravity and foot contact) torques of the current configuration.

    Gains start from a nominal table and are bounded for explicit stability per support
    set (:meth:`gains`), computed at ``q_ref`` once per support set.
    """

    def __init__(
        self,
        dynamics: RigidBodyDynamics,
        q_ref: np.ndarray,
        time_step: float,
        table: tuple[tuple[str, float, float], ...] = DEFAULT_HOLD_GAINS,
        support: tuple[str, ...] = SIDES,
    ) -> None:
        self.dynamics = dynamics
        self.q_ref = np.asarray(q_ref, float).copy()
        self.time_step = time_step
        self.support = tuple(support)
        self.nominal_kp, self.nominal_kd = gains_by_pattern(dynamics.model, table)
        self._gains: dict[tuple[str, ...], tuple[np.ndarray, np.ndarray]] = {}

    def gains(self, support: tuple[str, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(kp, kd), each (n,), bounded for the given support feet (default: ``self.support``).

        The stiffness bound uses the joints' effective inertia with those feet held on the
        ground; the damping bound that with every foot free, because a foot on soft,
        unilateral contact can always tip or lift, and damping above its own inertia's bound
        then makes it chatter (seen in the simulator).
        """
        support = self.support if support is None else tuple(support)
        if support not in self._gains:
            pose = ((0, 0, 0.9), (0, 0, 0, 1))
            held = self.dynamics.effective_joint_inertia(self.q_ref, *pose, support)
            free = self.dynamics.effective_joint_inertia(self.q_ref, *pose, ())
            kp, _ = bounded_gains(self.nominal_kp, self.nominal_kd, held, self.time_step)
            _, kd = bounded_gains(self.nominal_kp, self.nominal_kd, free, self.time_step)
            self._gains[support] = (kp, kd)
        return self._gains[support]

    def torques(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        base_position,
        base_orientation,
        q_ref: np.ndarray | None = None,
        dq_ref: np.ndarray | None = None,
        support: tuple[str, ...] | None = None,
    ) -> np.ndarray:
        """(n,) N·m for joint state ``q`` (rad), ``dq`` (rad/s) and the pelvis pose.

        By default the posture ``self.q_ref`` is held on ``self.support``; pass ``q_ref``,
        ``dq_ref`` (rad/s) and ``support`` to track a moving reference instead.
        """
        q_ref = self.q_ref if q_ref is None else q_ref
        support = self.support if support is None else tuple(support)
        kp, kd = self.gains(support)
        hold, _ = self.dynamics.standing_torques(q, base_position, base_orientation, support)
        velocity_error = -dq if dq_ref is None else dq_ref - dq
        return hold + kp * (q_ref - q) + kd * velocity_error
