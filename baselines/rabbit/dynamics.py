"""RABBIT's rigid-body dynamics for the controller and the gait design ([Morris06], Sec. 2).

Coordinates (those of ``assets/rabbit.xml``): ``q = (x, z, pitch, hip_1, knee_1, hip_2, knee_2)``
with the hip as the floating base; q_b = (hip_st, knee_st, hip_sw, knee_sw) are the actuated
body coordinates of eq. (9) after *relabeling* (the stance leg first, eq. (6)), and the
torso pitch is the unactuated absolute orientation (q_5 of the paper). ``theta_s = C_THETA . q``
is the absolute angle of the line from the stance foot to the hip (femur and tibia are equally
long), the phase variable of the stance constraints (Sec. 3.3).

:class:`RabbitDynamics` is a contact-free copy of the MuJoCo model compiled with the
environment's keywords (:func:`legged_envs.rabbit_run.build_rabbit_model`): it supplies the
mass matrix, bias forces, Jacobians, the stance and flight input-output linearizations and
the rigid impact map (eq. 5).
"""

from __future__ import annotations

import mujoco
import numpy as np

from legged_envs.rabbit_run import build_rabbit_model

#: theta_s = C_THETA . q (stance coordinates, stance leg first)
C_THETA = np.array([0.0, 0.0, 1.0, 1.0, 0.5, 0.0, 0.0])
#: permutation that swaps the legs in q (and in the 4-vector of joint torques: SWAP_U)
SWAP_Q = np.array([0, 1, 2, 5, 6, 3, 4])
SWAP_U = np.array([2, 3, 0, 1])


class RabbitDynamics:
    """The controller's own copy of the MuJoCo model (contacts off): M, bias, Jacobians.

    All methods work in *model* coordinates of the copy, where leg 1 plays the stance leg
    (the caller relabels with SWAP_Q / SWAP_U; the legs are identical).
    """

    def __init__(
        self, model_path: str, torso_mass: float = 12.0, rotor_inertia: bool = True, joint_friction: bool = False
    ):
        self.model = build_rabbit_model(model_path, torso_mass, rotor_inertia, joint_friction)
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.nv = m.nv
        self.foot_site = [m.site("foot_1").id, m.site("foot_2").id]
        self.tibia_body = [m.body("tibia_1").id, m.body("tibia_2").id]
        self.torso = m.body("torso").id
        self.mass = float(m.body_subtreemass[self.torso])
        self.gravity = float(-m.opt.gravity[2])
        self.foot_radius = float(m.geom("foot_1").size[0])
        self.static_friction = np.array(
            [m.dof_frictionloss[m.joint(n).dofadr[0]] for n in ("hip_1", "knee_1", "hip_2", "knee_2")]
        )
        self.M = np.zeros((self.nv, self.nv))
        self._jp = np.zeros((3, self.nv))
        self._jd = np.zeros((3, self.nv))
        self._jc = np.zeros((3, self.nv))
        n = self.nv
        self._A_stance = np.zeros((n + 6, n + 6))
        self._A_stance[3:n, n : n + 4] = -np.eye(4)
        self._A_stance[n + 2 :, 3:n] = np.eye(4)

    def set_position(self, q: np.ndarray) -> None:
        d = self.data
        d.qpos[:] = q
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)

    def forward(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mass matrix and ``bias - passive`` forces at (q, qd)."""
        d = self.data
        d.qpos[:] = q
        d.qvel[:] = qd
        d.qacc_warmstart[:] = 0
        mujoco.mj_forward(self.model, d)
        mujoco.mj_fullM(self.model, d, self.M)
        # viscous joint friction is in qfrc_passive; static friction (frictionloss) is not
        # modelled by the controller
        return self.M, d.qfrc_bias - d.qfrc_passive

    def foot_pos(self, leg: int) -> np.ndarray:
        return self.data.site_xpos[self.foot_site[leg]][[0, 2]].copy()

    def foot_jac(self, leg: int) -> np.ndarray:
        mujoco.mj_jacSite(self.model, self.data, self._jp, None, self.foot_site[leg])
        return self._jp[[0, 2]].copy()

    def foot_jacdot_qd(self, leg: int, qd: np.ndarray) -> np.ndarray:
        """J_dot * qd of the foot point (needs forward() at the same state)."""
        mujoco.mj_jacDot(
            self.model, self.data, self._jd, None, self.data.site_xpos[self.foot_site[leg]], self.tibia_body[leg]
        )
        return self._jd[[0, 2]] @ qd

    def com(self) -> np.ndarray:
        return self.data.subtree_com[self.torso][[0, 2]].copy()

    def com_jac(self) -> np.ndarray:
        mujoco.mj_jacSubtreeCom(self.model, self.data, self._jc, self.torso)
        return self._jc[[0, 2]].copy()

    def angular_momentum_about(self, point: np.ndarray, qd: np.ndarray) -> float:
        """Angular momentum about the y axis through ``point`` (x, z); needs forward()."""
        mujoco.mj_subtreeVel(self.model, self.data)
        d = self.data
        l_com = d.subtree_angmom[self.torso][1]
        r = self.com() - point
        v = d.subtree_linvel[self.torso][[0, 2]]
        # L_y = L_com,y + (r x m v)_y with (r x v)_y = r_z v_x - r_x v_z
        return float(l_com + self.mass * (r[1] * v[0] - r[0] * v[1]))

    # ------------------------------------------------------------ computed torque
    def stance_solve(self, q, qd, v_out, hd, dhd, ddhd, stab=(0.0, 0.0), foot_ref=None):
        """Input-output linearization in stance (foot 1 of the copy held as a holonomic constraint).

        Solves M qdd + b = S u + J' lam, J qdd = -Jdot qd (- Baumgarte terms), and
        ``y'' = q_b'' - h' theta'' - h'' theta'^2 = v_out`` for (qdd, u, lam).
        """
        M, b = self.forward(q, qd)
        J = self.foot_jac(0)
        jdqd = self.foot_jacdot_qd(0, qd)
        th_dot = C_THETA @ qd
        n = self.nv
        A = self._A_stance.copy()
        A[:n, :n] = M
        A[:n, n + 4 :] = -J.T
        A[n : n + 2, :n] = J
        A[n + 2 :, :n] -= np.outer(dhd, C_THETA)
        acc = -jdqd
        if foot_ref is not None:
            acc = acc - stab[0] * (self.foot_pos(0) - foot_ref) - stab[1] * (J @ qd)
        rhs = np.concatenate([-b, acc, v_out + ddhd * (th_dot * th_dot)])
        z = np.linalg.solve(A, rhs)
        return z[:n], z[n : n + 4], z[n + 4 :]

    def flight_solve(self, q, qd, qb_dd_des):
        """Input-output linearization in flight: M qdd + b = S u with q_b'' prescribed."""
        M, b = self.forward(q, qd)
        n = self.nv
        # unactuated rows (x, z, pitch): M_uu qdd_u = -b_u - M_ua qb_dd
        Muu = M[:3, :3]
        Mua = M[:3, 3:]
        qdd_u = np.linalg.solve(Muu, -b[:3] - Mua @ qb_dd_des)
        qdd = np.concatenate([qdd_u, qb_dd_des])
        u = M[3:n] @ qdd + b[3:n]
        return qdd, u

    def impact(self, q, qd_minus, leg: int):
        """Rigid impact map (eq. 5): post-impact velocity and impulse with foot ``leg`` landing."""
        M, _ = self.forward(q, qd_minus)
        J = self.foot_jac(leg)
        n = self.nv
        A = np.zeros((n + 2, n + 2))
        A[:n, :n] = M
        A[:n, n:] = -J.T
        A[n:, :n] = J
        rhs = np.concatenate([M @ qd_minus, np.zeros(2)])
        z = np.linalg.solve(A, rhs)
        return z[:n], z[n:]
