"""The controllers' compiled kernels (spm_control/_jit.py): each step of a law, written once.

The damped J_A^-T of eq. (14), the actuator model (saturation, at the limit), C3's whole
sample in one call and C4's terms at the measured pose and its thrusts.
"""
from __future__ import annotations

import numpy as np

from .. import impedance as imp
from .. import kinematics as kin
from .._jit import kernel
from ..dynamics import gravity_and_jacobian, mass_matrix_of
from ..kinematics import mat_vec
from ..pid import pid_step_affine


@kernel
def damped_inverse_t(ja, s0):
    """J_A^-T, damped below the singular value s0 [m/rad]: (matrix, cond(J_A)), eq. (14)."""
    u, s, vt = np.linalg.svd(ja)
    s_min = s[-1]
    cond = s[0] / s_min if s_min > 0 else np.inf
    lam2 = 0.0 if s_min >= s0 else (1.0 - (s_min / s0) ** 2) * s0**2
    # J^-T = U diag(1/s) V^T ; damped: U diag(s / (s^2 + lam^2)) V^T
    return (u * (s / (s**2 + lam2))) @ vt, cond


def damped_inverse_transpose(ja: np.ndarray, s0: float):
    """J_A^-T, damped below the singular value s0 [m/rad]: returns (matrix, cond(J_A))."""
    inv, cond = damped_inverse_t(np.ascontiguousarray(ja, dtype=float), float(s0))
    return inv, float(cond)


@kernel(inline=True)
def saturation_of(f, limit):
    """Actuator model: each thrust f [N] clipped to [-limit, limit] [N]."""
    return np.minimum(np.maximum(f, -limit), limit)


@kernel(inline=True)
def at_limit_of(f, limit):
    """Which thrusts f [N] are at (or beyond) the thrust limit [N]."""
    return np.abs(f) >= limit


@kernel
def task_pid_gravity_step(a, hint, has_hint, phi_d, a_d, dt, kp, ti, td, tf, tt, mode,
                          integral, derivative, x_prev, gv_dpk, gv, mv, s0, limit, max_step,
                          on_measurement):
    """C3 for one sample, eq. (14): DPK, G and J_A, damped J_A^-T, PID (12)-(15), thrust [N].

    The kernels of each step called in one compiled call (a 1 kHz loop pays one dispatch):
    (status of dpk_select, phi, cond(J_A), J_A^-T G, e, a_D - a, P, I, D, v, u, the PID's
    saturated, f unsat, f saturated, saturated per motor, the derivative's input x).
    x_prev: the derivative's last input, NaN before the first sample (then x); x = e, or
    -phi with ``on_measurement`` (derivative on measurement: no set-point kick); gv_dpk: the
    geometry DPK is solved on, gv and mv: the model's.
    """
    phi, status = kin.dpk_select(a, hint, has_hint, gv_dpk, max_step)
    z = np.zeros(3)
    no = np.zeros(3, np.bool_)
    if status != kin.DPK_FOUND:
        return status, phi, np.inf, z, z, z, z, z, z, z, z, no, z, z, no, z
    grav, ja = gravity_and_jacobian(phi, gv, mv)
    jinv_t, cond = damped_inverse_t(ja, s0)
    e = phi_d - phi
    x = -phi if on_measurement else e
    prev = x if np.isnan(x_prev[0]) else x_prev
    p, i, d, v, u, pid_sat = pid_step_affine(e, x, prev, dt, kp, ti, td, tf, tt, mode,
                                             integral, derivative, jinv_t, grav,
                                             np.ascontiguousarray(ja.T), limit)
    f_unsat = jinv_t @ (v + grav)
    return (status, phi, cond, jinv_t @ grav, e, a_d - a, p, i, d, v, u, pid_sat, f_unsat,
            saturation_of(f_unsat, limit), at_limit_of(f_unsat, limit), x)


@kernel
def impedance_pose_terms(phi, a_dot, phi_d, phi_d_dot, gv, mv, stiffness, zeta, s0,
                         tip_home, sensor_home, normal, force_s):
    """C4's terms at the measured pose, one compiled pass (eqs. 13-14, docs/c4.md steps 1-4).

    Calls gravity_and_jacobian, damped_inverse_t, mass_matrix_of, impedance_terms and
    normal_terms; phi_dot = J_A^-1 a_dot [rad/s].  Returns (tau [N m] base frame, e [rad],
    J_w, J_A^-T, G [N m], cond(J_A), F_n [N], n . p [m], w [m], |w|^2, m_n [kg],
    v_push [m/s], tau . w / |w| [N m]).
    """
    grav, ja = gravity_and_jacobian(phi, gv, mv)
    jinv_t, cond = damped_inverse_t(ja, s0)
    phi_dot = mat_vec(np.ascontiguousarray(jinv_t.T), a_dot)
    tau, e, rot, jw, lam, omega = imp.impedance_terms(
        phi, phi_dot, phi_d, phi_d_dot, mass_matrix_of(phi, gv, mv), gv, stiffness, zeta)
    f_n, s_tip, w, w2, m_n, v_push, tau_w = imp.normal_terms(
        rot, tip_home, sensor_home, normal, force_s, lam, omega, tau)
    return tau, e, jw, jinv_t, grav, cond, f_n, s_tip, w, w2, m_n, v_push, tau_w


@kernel
def impedance_thrust(jinv_t, jw, tau, lever, push_torque, grav, limit):
    """Thrusts of the torque tau - push_torque w [N m] (docs/c4.md step 5), saturated at limit.

    Returns (f [N] saturated, f unsaturated [N], at the limit (3,), any at the limit,
    f_g = J_A^-T G [N]).
    """
    f_unsat = imp.thrust_of(jinv_t, jw, tau - lever * push_torque, grav)
    at_limit = at_limit_of(f_unsat, limit)
    return (saturation_of(f_unsat, limit), f_unsat, at_limit, at_limit.any(),
            mat_vec(jinv_t, grav))
