"""Rigid-body dynamics of the 3-CPU SPM: mass matrix, velocity terms, gravity (eq. 13).

Generalised coordinates are the user-frame Cardan angles ``phi`` [rad]: the platform
rotation fixes every joint of the mechanism (strokes a_i, link rotations theta_i, prismatic
strokes b_i) uniquely, whereas the strokes fix it only up to the 8 DPK branches.  The motor
thrusts ``f`` [N] act on the strokes, so by virtual work their generalised force is
``J_A^T f``.  The equations of motion are

    M(phi) phi_ddot + c(phi, phi_dot) + G(phi) = J_A(phi)^T f_net,

``f_net`` being the thrust after saturation minus friction.  Bodies (Table 3 masses, the rest
assumptions in ``config/robot.yaml``), per leg i with axis e_i, U-joint centre p_i, leg
direction n_i = (p_i - (e_i . p_i) e_i) / b_i:

* slider: translates along e_i, CoG at (e_i . p_i) e_i (+ a constant);
* link 1: translates with the slider, turns about e_i (rate theta_dot_i), CoG at
  (e_i . p_i) e_i + r_1 n_i;
* link 2: slides along n_i, turns with link 1, CoG at p_i - l_2 n_i;
* platform: spherical motion about O, CoG at R r_p0, inertia about O.

The velocity terms are derived from the same kinetic energy: ``velocity_terms`` by the
Christoffel symbols of M (exact complex-step derivatives of M), ``evaluate`` by projecting the
bodies' velocity-product accelerations J_dot phi_dot (one complex-step evaluation along
phi_dot); the two agree to rounding (test_dynamics.py).
"""
from __future__ import annotations

import functools

import numpy as np

from .config import RobotModel, default_robot
from .kinematics import SingularityError, cardan_rotation, rate_matrix

_E = np.eye(3)
_F = np.array([1, 2, 0])
_OFF = 1.0 - np.eye(3)          # zeroes the axial component of leg i's vector i
_ROWS = np.arange(3)
_H = 1e-30                      # complex-step size [rad]


class RigidBodyModel:
    """Mass, inertia and gravity of the SPM for one :class:`RobotModel` (SI units)."""

    def __init__(self, robot: RobotModel | None = None):
        self.robot = robot = default_robot() if robot is None else robot
        g, ms = robot.geometry, robot.masses
        self.q = g.user_frame
        self.d = g.d
        self.m_slider, self.m_link1, self.m_link2 = ms.slider_mass, ms.link1_mass, ms.link2_mass
        self.m_platform = ms.platform_mass
        self.r1, self.l2 = ms.link1_cg_radius, ms.link2_cg_offset
        self.i_links = ms.link1_inertia + ms.link2_inertia
        self.gravity = ms.gravity * self.q[:, 2]                 # g along +z* [m/s^2]
        self.r_p0 = -ms.platform_cg_distance * self.q[:, 2]      # platform CoG at home [m]
        i_cg = self.q @ np.diag(ms.platform_inertia) @ self.q.T  # about CoG, base axes
        r0 = self.r_p0
        self.i_o = i_cg + ms.platform_mass * (r0 @ r0 * np.eye(3) - np.outer(r0, r0))
        self._packed = None

    # ---------------------------------------------------------------- body kinematics
    def bodies(self, phi):
        """Positions and velocity Jacobians (d/d phi_dot) of every body; complex phi allowed.

        Returns a dict: ``rot`` O_P R; ``jw`` (3, 3) platform omega = jw phi_dot (base frame);
        ``ja`` (3, 3) J_A; per leg (first index) ``r_s, r_1, r_2`` CoG positions (3, 3) and
        ``j_s, j_1, j_2`` (3, 3, 3) their Jacobians; ``j_th`` (3, 3) link rotation rates;
        ``r_p`` (3,) and ``j_p`` (3, 3) for the platform CoG.
        """
        q = self.q
        rot = q @ cardan_rotation(phi) @ q.T
        jw = q @ rate_matrix(phi)
        p = -self.d * rot[:, _F].T                             # rows p_i
        # P[i, :, k] = d p_i / d phi_k = jw[:, k] x p_i
        pj = np.cross(jw.T[None, :, :], p[:, None, :]).transpose(0, 2, 1)
        ja = pj[_ROWS, _ROWS, :]                               # d a_i / d phi = e_i^T P_i
        x = p[_ROWS, _ROWS]
        rho = p * _OFF
        rho_j = pj * _OFF[:, :, None]
        b = np.sqrt(np.sum(rho * rho, axis=1))
        n = rho / b[:, None]
        b_j = np.einsum('ij,ijk->ik', n, rho_j)
        n_j = (rho_j - n[:, :, None] * b_j[:, None, :]) / b[:, None, None]
        j_th = np.einsum('ij,ijk->ik', np.cross(_E, n), n_j)
        j_s = _E[:, :, None] * ja[:, None, :]
        r_s = _E * x[:, None]
        r_p = rot @ self.r_p0
        return {
            'rot': rot, 'jw': jw, 'ja': ja, 'j_th': j_th,
            'r_s': r_s, 'j_s': j_s,
            'r_1': r_s + self.r1 * n, 'j_1': j_s + self.r1 * n_j,
            'r_2': p - self.l2 * n, 'j_2': pj - self.l2 * n_j,
            'r_p': r_p, 'j_p': np.cross(jw.T, r_p).T,
        }

    # ---------------------------------------------------------------- energies
    def _mass_matrix(self, bd):
        rot, jw = bd['rot'], bd['jw']
        m = (self.m_slider * np.einsum('lik,lij->kj', bd['j_s'], bd['j_s'])
             + self.m_link1 * np.einsum('lik,lij->kj', bd['j_1'], bd['j_1'])
             + self.m_link2 * np.einsum('lik,lij->kj', bd['j_2'], bd['j_2'])
             + self.i_links * bd['j_th'].T @ bd['j_th'])
        return m + jw.T @ (rot @ self.i_o @ rot.T) @ jw

    def _gravity_torques(self, bd):
        g = self.gravity
        return -(self.m_slider * np.einsum('lik,i->k', bd['j_s'], g)
                 + self.m_link1 * np.einsum('lik,i->k', bd['j_1'], g)
                 + self.m_link2 * np.einsum('lik,i->k', bd['j_2'], g)
                 + self.m_platform * bd['j_p'].T @ g)

    def mass_matrix(self, phi) -> np.ndarray:
        """Mass matrix M(phi) [kg m^2]: kinetic energy T = 1/2 phi_dot^T M phi_dot."""
        return self._mass_matrix(self.bodies(phi))

    def potential_energy(self, phi) -> float:
        """Gravitational potential V(phi) = -sum m g . r_cg [J] (zero level through O)."""
        bd = self.bodies(phi)
        g = self.gravity
        return float(-(self.m_slider * np.sum(bd['r_s'] @ g) + self.m_link1 * np.sum(bd['r_1'] @ g)
                       + self.m_link2 * np.sum(bd['r_2'] @ g) + self.m_platform * bd['r_p'] @ g))

    def kinetic_energy(self, phi, phi_dot) -> float:
        """Kinetic energy 1/2 phi_dot^T M phi_dot [J]."""
        phi_dot = np.asarray(phi_dot, dtype=float)
        return float(0.5 * phi_dot @ self.mass_matrix(phi) @ phi_dot)

    def gravity_torques(self, phi) -> np.ndarray:
        """Generalised gravity force G = dV/dphi = -sum m J_i^T g [N m].

        J_i = d r_cg / d phi_dot is the Jacobian of the centre of gravity of member i.
        """
        return self._gravity_torques(self.bodies(phi))

    def gravity_forces(self, phi) -> np.ndarray:
        """Return the thrusts [N] that hold the robot still at phi, eq. (13).

        f_g = -J_A^-T sum m_i J_i^T g; SingularityError where J_A is singular.
        """
        bd = self.bodies(np.asarray(phi, dtype=float))
        return _solve_transpose(bd['ja'], self._gravity_torques(bd))

    # ---------------------------------------------------------------- velocity terms
    def mass_matrix_derivatives(self, phi) -> np.ndarray:
        """dM/dphi_k stacked as (3, 3, 3), index k first, by exact complex-step derivatives."""
        phi = np.asarray(phi, dtype=float)
        return np.array([self.mass_matrix(phi + 1j * _H * e).imag / _H for e in _E])

    def velocity_terms(self, phi, phi_dot) -> np.ndarray:
        """Coriolis and centrifugal forces [N m] from the Christoffel symbols of M.

        c_k = sum_ij Gamma_kij phi_dot_i phi_dot_j.
        """
        dm = self.mass_matrix_derivatives(phi)                 # dm[k, i, j] = dM_ij / dphi_k
        v = np.asarray(phi_dot, dtype=float)
        # Gamma_kij = 1/2 (dM_kj/dphi_i + dM_ki/dphi_j - dM_ij/dphi_k)
        gamma = 0.5 * (np.transpose(dm, (1, 0, 2)) + np.transpose(dm, (1, 2, 0)) - dm)
        return np.einsum('kij,i,j->k', gamma, v, v)

    def evaluate(self, phi, phi_dot):
        """(M, c, G, J_A) at one state in a single complex-step pass (the integrator's call).

        c = sum m J^T (J_dot phi_dot) + I_l J_th^T (J_th_dot phi_dot)
            + J_w^T (I_w J_w_dot phi_dot + omega x I_w omega), J_dot phi_dot from
        Im(J(phi + i h phi_dot)) / h.
        """
        phi = np.asarray(phi, dtype=float)
        v = np.asarray(phi_dot, dtype=float)
        bc = self.bodies(phi + 1j * _H * v)
        bd = {k: val.real for k, val in bc.items()}
        acc = {k: val.imag / _H for k, val in bc.items() if k.startswith('j')}   # J_dot
        mass = self._mass_matrix(bd)
        c = np.zeros(3)
        for key, m in (('j_s', self.m_slider), ('j_1', self.m_link1), ('j_2', self.m_link2)):
            c += m * np.einsum('lik,li->k', bd[key], acc[key] @ v)
        c += self.i_links * bd['j_th'].T @ (acc['j_th'] @ v)
        rot, jw = bd['rot'], bd['jw']
        i_w = rot @ self.i_o @ rot.T
        omega = jw @ v
        c += jw.T @ (i_w @ (acc['jw'] @ v) + np.cross(omega, i_w @ omega))
        return mass, c, self._gravity_torques(bd), bd['ja']

    def statics(self, phi):
        """Return (G, J_A) at phi: gravity torques [N m] and J_A [m/rad], compiled if possible."""
        from . import _fastdyn
        phi = np.asarray(phi, dtype=float)
        if _fastdyn.AVAILABLE:
            if self._packed is None:
                self._packed = _fastdyn.pack_params(self)
            _, _, grav, ja = _fastdyn.evaluate(phi, np.zeros(3), self._packed)
            return grav, ja
        bd = self.bodies(phi)
        return self._gravity_torques(bd), bd['ja']

    def forward_dynamics(self, phi, phi_dot, thrust) -> np.ndarray:
        """Angular acceleration phi_ddot [rad/s^2] under net actuator thrusts ``thrust`` [N]."""
        mass, c, grav, ja = self.evaluate(phi, phi_dot)
        return np.linalg.solve(mass, ja.T @ np.asarray(thrust, dtype=float) - c - grav)


def _solve_transpose(ja: np.ndarray, torque: np.ndarray) -> np.ndarray:
    try:
        out = np.linalg.solve(ja.T, torque)
    except np.linalg.LinAlgError as exc:
        raise SingularityError('J_A is singular: gravity thrusts are undefined here') from exc
    if not np.all(np.isfinite(out)):
        raise SingularityError('J_A is singular: gravity thrusts are undefined here')
    return out


@functools.lru_cache(maxsize=None)
def default_model() -> RigidBodyModel:
    """Return the rigid-body model of ``config/robot.yaml`` (built once)."""
    return RigidBodyModel()


def gravity_forces(phi, model: RigidBodyModel | None = None) -> np.ndarray:
    """Actuator thrusts [N] that hold the robot still at phi [rad], eq. (13)."""
    return (model or default_model()).gravity_forces(phi)


def mass_matrix(phi, model: RigidBodyModel | None = None) -> np.ndarray:
    """Mass matrix M(phi) [kg m^2] in the user-frame Cardan angles."""
    return (model or default_model()).mass_matrix(phi)


def potential_energy(phi, model: RigidBodyModel | None = None) -> float:
    """Gravitational potential energy [J] at phi."""
    return (model or default_model()).potential_energy(phi)


def velocity_terms(phi, phi_dot, model: RigidBodyModel | None = None) -> np.ndarray:
    """Coriolis and centrifugal generalised forces [N m] (Christoffel symbols of M)."""
    return (model or default_model()).velocity_terms(phi, phi_dot)
