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

Every equation is a kernel (``_jit.kernel``: compiled by numba when it is there), called by
C4 in one compiled pass (:func:`impedance_terms`, itself called by
``spm_control.controllers.impedance_pose_terms``); the public functions take any array-like.
C4 (spm_control.controllers.ImpedanceForce) holds the state.
"""
from __future__ import annotations

import numpy as np

from ._jit import kernel
from .kinematics import _Q, _block, cross, mat_mul, mat_vec, base_rotation_of, rate_matrix_of

_EPS = 1e-12
#: |w|^2 [m^2] below which the normal passes through the tip's lever: no force control
LEVER_MIN_SQUARED = 1e-12


@kernel(inline=True)
def skew(v):
    """Cross-product matrix [v]x, [v]x w = v x w (units of v)."""
    m = np.zeros((3, 3))
    m[0, 1], m[0, 2], m[1, 2] = -v[2], v[1], -v[0]
    m[1, 0], m[2, 0], m[2, 1] = v[2], -v[1], v[0]
    return m


@kernel(inline=True)
def vee(m):
    """Return the vector of the skew-symmetric part of m (the inverse of skew; units of m)."""
    return 0.5 * np.array((m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]))


@kernel
def natural_invariants_of(rot):
    """Angle theta in [0, pi] [rad] and unit axis k of a rotation matrix: R = exp(theta [k]x).

    theta = arccos((tr R - 1) / 2); k = vee(R) / sin(theta) away from 0 and pi; at theta = pi
    the axis is the dominant column of (R + I) / 2 = k k^T.  At theta = 0, k = (0, 0, 0).
    """
    c = min(max((rot[0, 0] + rot[1, 1] + rot[2, 2] - 1.0) / 2.0, -1.0), 1.0)
    theta = np.arccos(c)
    v = vee(rot)
    s = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if s > 1e-6:
        return theta, v / s
    if c > 0.0:                                       # theta ~ 0
        if s < _EPS:
            return theta, np.zeros(3)
        return theta, v / s
    i = 0                                             # theta ~ pi: (R + I) / 2 = k k^T
    for j in range(1, 3):
        if rot[j, j] > rot[i, i]:
            i = j
    k = np.empty(3)
    bii = max(0.5 * (rot[i, i] + 1.0), _EPS)
    for j in range(3):
        k[j] = 0.5 * (rot[j, i] + (1.0 if j == i else 0.0)) / np.sqrt(bii)
    if k[0] * v[0] + k[1] * v[1] + k[2] * v[2] < 0.0:
        k = -k
    return theta, k


def natural_invariants(rot) -> tuple[float, np.ndarray]:
    """Angle theta in [0, pi] [rad] and unit axis k of a rotation matrix."""
    theta, k = natural_invariants_of(np.ascontiguousarray(rot, dtype=float))
    return float(theta), k


@kernel
def rotation_error_of(rot_ref, rot):
    """Rotation error e = theta k [rad] of R_e = R_ref^T R (tool = reference frame components)."""
    theta, k = natural_invariants_of(mat_mul(rot_ref.T, rot))
    return theta * k


def rotation_error(rot_ref, rot) -> np.ndarray:
    """Rotation error e = theta k [rad] of R_e = R_ref^T R (tool = reference frame components).

    The natural invariants of ref. [12]; not a difference of Cardan angles.

    Parameters
    ----------
    rot_ref, rot : array_like, shape (3, 3)
        The reference and the actual rotation.

    Returns
    -------
    numpy.ndarray, shape (3,)
        theta k [rad]: the angle times the unit axis of R_ref^T R.

    Examples
    --------
    >>> import numpy as np
    >>> from spm_control.kinematics import cardan_rotation
    >>> print(np.round(rotation_error(np.eye(3), cardan_rotation([0.1, 0.0, 0.0])), 6) + 0.0)
    [0.1 0.  0. ]
    """
    return rotation_error_of(np.ascontiguousarray(rot_ref, dtype=float),
                             np.ascontiguousarray(rot, dtype=float))


@kernel(inline=True)
def elastic_torque_of(stiffness, error):
    """Elastic torque tau_K = -K e [N m] in the tool frame; K (3,) [N m/rad] per tool axis."""
    return -stiffness * error


def elastic_torque(stiffness, error) -> np.ndarray:
    """Elastic torque tau_K = -K e [N m] in the tool frame; K (3,) [N m/rad] per tool axis."""
    return elastic_torque_of(np.asarray(stiffness, dtype=float), np.asarray(error, dtype=float))


@kernel(inline=True)
def angular_velocity_jacobian_of(phi, q):
    """J_w = Q T(phi): omega [rad/s, base frame] = J_w phi_dot, eqs. (5) and (8)."""
    return mat_mul(q, rate_matrix_of(phi))


def angular_velocity_jacobian(phi, user_frame) -> np.ndarray:
    """J_w = Q T(phi): omega [rad/s, base frame] = J_w phi_dot, eqs. (5) and (8)."""
    return angular_velocity_jacobian_of(np.asarray(phi, dtype=float),
                                        np.ascontiguousarray(user_frame, dtype=float))


@kernel
def task_inertia_of(mass_matrix, jw):
    """Task-space inertia Lambda = J_w^-T M J_w^-1 [kg m^2] seen by omega (base frame)."""
    jinv = np.linalg.inv(jw)
    lam = mat_mul(mat_mul(jinv.T, mass_matrix), jinv)
    return 0.5 * (lam + lam.T)


def task_inertia(mass_matrix, jw) -> np.ndarray:
    """Task-space inertia Lambda = J_w^-T M J_w^-1 [kg m^2] seen by omega (base frame)."""
    return task_inertia_of(np.ascontiguousarray(mass_matrix, dtype=float),
                           np.ascontiguousarray(jw, dtype=float))


@kernel
def damping_matrix_of(stiffness, inertia, zeta):
    """D = 2 zeta Lambda^1/2 (Lambda^-1/2 K Lambda^-1/2)^1/2 Lambda^1/2 [N m s/rad].

    K = diag(stiffness) [N m/rad], Lambda [kg m^2] positive definite, in the same frame.
    """
    w, v = np.linalg.eigh(inertia)
    lh = mat_mul(v * np.sqrt(w), v.T)
    lih = mat_mul(v / np.sqrt(w), v.T)
    a = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            a[i, j] = lih[i, j] * stiffness[j]
    a = mat_mul(a, lih)
    wa, va = np.linalg.eigh(0.5 * (a + a.T))
    root = mat_mul(va * np.sqrt(np.maximum(wa, 0.0)), va.T)
    d = 2.0 * zeta * mat_mul(mat_mul(lh, root), lh)
    return 0.5 * (d + d.T)


def damping_matrix(stiffness, inertia, zeta) -> np.ndarray:
    """D = 2 zeta Lambda^1/2 (Lambda^-1/2 K Lambda^-1/2)^1/2 Lambda^1/2 [N m s/rad].

    K = diag(stiffness) [N m/rad], Lambda [kg m^2] in the same (tool) frame: the linearised
    impedance Lambda e'' + D e' + K e = 0 has the damping ratio zeta in every mode.
    """
    inertia = np.ascontiguousarray(inertia, dtype=float)
    w = np.linalg.eigvalsh(inertia)
    if w[0] <= 0.0:
        raise ValueError(f'task-space inertia must be positive definite, eigenvalues {w}')
    return damping_matrix_of(np.asarray(stiffness, dtype=float), inertia, float(zeta))


@kernel(inline=True)
def normal_lever_of(tip, normal):
    """Lever w = p x n [m]: the tip's speed along n is omega . w; a push f along -n: tau = -f w."""
    return cross(tip, normal)


def normal_lever(tip, normal) -> np.ndarray:
    """Lever w = p x n [m]: the tip's speed along n is omega . w; a push f along -n: tau = -f w."""
    return normal_lever_of(np.asarray(tip, dtype=float), np.asarray(normal, dtype=float))


@kernel
def normal_mass_of(lever, inertia):
    """Effective mass m_n = 1 / (w^T Lambda^-1 w) [kg] of the tip along the normal."""
    x = np.linalg.solve(inertia, lever)
    den = lever[0] * x[0] + lever[1] * x[1] + lever[2] * x[2]
    return 1.0 / den if den > _EPS else np.inf


def normal_mass(lever, inertia) -> float:
    """Effective mass m_n = 1 / (w^T Lambda^-1 w) [kg] of the tip along the normal."""
    return float(normal_mass_of(np.asarray(lever, dtype=float),
                                np.ascontiguousarray(inertia, dtype=float)))


def quintic_ramp(s: float) -> float:
    """Smooth step 10 s^3 - 15 s^4 + 6 s^5 of s clipped to [0, 1] (force reference shape)."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


@kernel(inline=True)
def generalized_force_of(jw, torque_base):
    """Generalised force Q = J_w^T tau [N m] of a torque tau about O (base frame), virtual work."""
    return mat_vec(np.ascontiguousarray(jw.T), torque_base)


def generalized_force(jw, torque_base) -> np.ndarray:
    """Generalised force Q = J_w^T tau [N m] of a torque tau about O (base frame), virtual work."""
    return np.asarray(jw, dtype=float).T @ np.asarray(torque_base, dtype=float)


@kernel
def impedance_terms(phi, phi_dot, phi_d, phi_d_dot, mass, gv, stiffness, zeta):
    """One C4 impedance evaluation at the measured pose (steps 1-4 of docs/c4.md).

    Returns (tau [N m] base frame, e [rad] tool frame, R, J_w, Lambda [kg m^2] base frame,
    omega [rad/s] base frame); ``mass`` is M(phi).
    """
    q = _block(gv, _Q)
    rot = base_rotation_of(phi, gv)
    rot_d = base_rotation_of(phi_d, gv)
    jw = angular_velocity_jacobian_of(phi, q)
    lam = task_inertia_of(mass, jw)
    lam_t = mat_mul(mat_mul(rot.T, lam), rot)
    d_t = damping_matrix_of(stiffness, 0.5 * (lam_t + lam_t.T), zeta)
    e = rotation_error_of(rot_d, rot)
    omega = mat_vec(jw, phi_dot)
    omega_rel = omega - mat_vec(angular_velocity_jacobian_of(phi_d, q), phi_d_dot)
    omega_t = mat_vec(np.ascontiguousarray(rot.T), omega_rel)
    tau_t = elastic_torque_of(stiffness, e) - mat_vec(d_t, omega_t)
    return mat_vec(rot, tau_t), e, rot, jw, lam, omega


@kernel
def normal_terms(rot, tip_home, sensor_home, normal, force_s, lam, omega, tau):
    """Return the force loop's geometry at one pose (docs/c4.md, "The force loop").

    Returns (F_n [N] = n . (R S_0 F_s), n . p [m], w = p x n [m], |w|^2, m_n [kg],
    v_push = -omega . w [m/s], tau . w / |w| [N m]); F_s the sensor force (spm_tool).
    """
    tip = mat_vec(rot, tip_home)
    f_b = mat_vec(rot, mat_vec(sensor_home, force_s))
    f_n = normal[0] * f_b[0] + normal[1] * f_b[1] + normal[2] * f_b[2]
    s_tip = normal[0] * tip[0] + normal[1] * tip[1] + normal[2] * tip[2]
    w = normal_lever_of(tip, normal)
    w2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    if w2 < LEVER_MIN_SQUARED:
        return f_n, s_tip, w, w2, np.inf, 0.0, 0.0
    m_n = normal_mass_of(w, lam)
    v_push = -(omega[0] * w[0] + omega[1] * w[1] + omega[2] * w[2])
    tau_w = (tau[0] * w[0] + tau[1] * w[1] + tau[2] * w[2]) / np.sqrt(w2)
    return f_n, s_tip, w, w2, m_n, v_push, tau_w


@kernel
def thrust_of(jinv_t, jw, tau, grav):
    """Thrusts f = J_A^-T (J_w^T tau + G) [N] (step 5 of docs/c4.md)."""
    return mat_vec(jinv_t, generalized_force_of(jw, tau) + grav)
