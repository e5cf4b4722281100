"""SO(3) maths of C4: impedance about a reference orientation, task-space inertia, tool forces.

Frames: the base frame O (``spm_base``); the tool frame ``spm_tool`` is fixed to the
platform (config/robot.yaml ``tool``: the stylus tip at ``p = R p_0``, p_0 its position at
home).  ``R`` is the
platform rotation O_P R in the base frame (:func:`spm_control.kinematics.base_rotation`),
omega the platform's angular velocity in the base frame, ``omega = J_w phi_dot`` with
``J_w = Q T(phi)`` (eqs. 5 and 8; Q = O_O*R).  Torques are about O.

The rotation error is taken from the natural invariants of R_e = R_ref^T R (Carbonari,
Bruzzone and Callegari, ref. [12] of the paper; Caccavale, Natale, Siciliano and Villani's
angle/axis impedance): ``e = theta k``, theta the angle and k the unit axis of R_e.  R_e k = k,
so e has the same components in the reference frame and in the tool frame; in the base frame
it is ``R e``.  For small errors e is the rotation vector, so a stiffness K [N m/rad] per tool
axis is the usual one.

The damping comes from a damping ratio and the model's task-space inertia, not a unit mass:
Lambda = J_w^-T M J_w^-1 is the inertia seen by omega (kinetic energy 1/2 omega^T Lambda
omega); in the tool frame ``D = 2 zeta Lambda^1/2 (Lambda^-1/2 K Lambda^-1/2)^1/2 Lambda^1/2``
makes every mode of the linearised ``Lambda e'' + D e' + K e = 0`` damped with the ratio zeta
(modal decoupling: with y = Lambda^1/2 e, ``y'' + 2 zeta A^1/2 y' + A y = 0``).

Everything here is stateless numpy; C4 (spm_control.controllers.ImpedanceForce) holds the state.
"""
from __future__ import annotations

import math

import numpy as np

_EPS = 1e-12


def skew(v) -> np.ndarray:
    """Cross-product matrix [v]x, [v]x w = v x w (units of v)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def vee(m) -> np.ndarray:
    """Return the vector of the skew-symmetric part of m (the inverse of skew; units of m)."""
    return 0.5 * np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])


def natural_invariants(rot) -> tuple[float, np.ndarray]:
    """Angle theta in [0, pi] [rad] and unit axis k of a rotation matrix: R = exp(theta [k]x).

    theta = arccos((tr R - 1) / 2); k = vee(R) / sin(theta) away from 0 and pi; at theta = pi
    the axis is the dominant column of (R + I) / 2 = k k^T.  At theta = 0, k = (0, 0, 0).
    """
    c = min(max((rot[0, 0] + rot[1, 1] + rot[2, 2] - 1.0) / 2.0, -1.0), 1.0)
    theta = math.acos(c)
    v = vee(rot)
    s = math.sqrt(float(v @ v))
    if s > 1e-6:
        return theta, v / s
    if c > 0.0:                                       # theta ~ 0
        return theta, np.zeros(3) if s < _EPS else v / s
    b = 0.5 * (rot + np.eye(3))                       # theta ~ pi: k k^T
    i = int(np.argmax(np.diag(b)))
    k = b[:, i] / math.sqrt(max(b[i, i], _EPS))
    if float(k @ v) < 0.0:
        k = -k
    return theta, k


def rotation_error(rot_ref, rot) -> np.ndarray:
    """Rotation error e = theta k [rad] of R_e = R_ref^T R (tool = reference frame components).

    The natural invariants of ref. [12]; not a difference of Cardan angles.
    """
    theta, k = natural_invariants(np.asarray(rot_ref).T @ np.asarray(rot))
    return theta * k


def elastic_torque(stiffness, error) -> np.ndarray:
    """Elastic torque tau_K = -K e [N m] in the tool frame; K (3,) [N m/rad] per tool axis."""
    return -np.asarray(stiffness) * error


def angular_velocity_jacobian(phi, user_frame) -> np.ndarray:
    """J_w = Q T(phi): omega [rad/s, base frame] = J_w phi_dot, eqs. (5) and (8)."""
    sa, ca = math.sin(phi[0]), math.cos(phi[0])
    sb, cb = math.sin(phi[1]), math.cos(phi[1])
    t = np.array([[1.0, 0.0, sb], [0.0, ca, -sa * cb], [0.0, sa, ca * cb]])
    return np.asarray(user_frame) @ t


def task_inertia(mass_matrix, jw) -> np.ndarray:
    """Task-space inertia Lambda = J_w^-T M J_w^-1 [kg m^2] seen by omega (base frame)."""
    jinv = np.linalg.inv(jw)
    lam = jinv.T @ mass_matrix @ jinv
    return 0.5 * (lam + lam.T)


def _sqrtm_spd(a) -> np.ndarray:
    """Principal square root of a symmetric positive definite matrix."""
    w, v = np.linalg.eigh(a)
    return (v * np.sqrt(np.maximum(w, 0.0))) @ v.T


def damping_matrix(stiffness, inertia, zeta) -> np.ndarray:
    """D = 2 zeta Lambda^1/2 (Lambda^-1/2 K Lambda^-1/2)^1/2 Lambda^1/2 [N m s/rad].

    K = diag(stiffness) [N m/rad], Lambda [kg m^2] in the same (tool) frame: the linearised
    impedance Lambda e'' + D e' + K e = 0 has the damping ratio zeta in every mode.
    """
    w, v = np.linalg.eigh(inertia)
    if w[0] <= 0.0:
        raise ValueError(f'task-space inertia must be positive definite, eigenvalues {w}')
    lh = (v * np.sqrt(w)) @ v.T
    lih = (v / np.sqrt(w)) @ v.T
    a = lih @ (np.asarray(stiffness)[:, None] * lih)
    d = 2.0 * zeta * lh @ _sqrtm_spd(0.5 * (a + a.T)) @ lh
    return 0.5 * (d + d.T)


def normal_lever(tip, normal) -> np.ndarray:
    """Lever w = p x n [m]: the tip's speed along n is omega . w; a push f along -n: tau = -f w."""
    return np.cross(tip, normal)


def normal_mass(lever, inertia) -> float:
    """Effective mass m_n = 1 / (w^T Lambda^-1 w) [kg] of the tip along the normal."""
    den = float(lever @ np.linalg.solve(inertia, lever))
    return 1.0 / den if den > _EPS else math.inf


def quintic_ramp(s: float) -> float:
    """Smooth step 10 s^3 - 15 s^4 + 6 s^5 of s clipped to [0, 1] (force reference shape)."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def generalized_force(jw, torque_base) -> np.ndarray:
    """Generalised force Q = J_w^T tau [N m] of a torque tau about O (base frame), virtual work."""
    return np.asarray(jw).T @ torque_base
