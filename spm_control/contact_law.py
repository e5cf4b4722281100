"""Kernels of the tool-environment contact: the tool tip, its Jacobian, the contact law.

The tool is rigid on the platform; its tip sits at ``r_t = O_P R(phi) r_t0`` (base frame,
``r_t0`` the tip at home), so ``r_t_dot = J_t phi_dot`` with the columns of ``J_t`` the
rates of a platform point, ``(J_w)_k x r_t`` (omega = J_w phi_dot, eqs. 5, 8).

A plane (point ``p``, unit normal ``n`` towards the free side, base frame) resists with

    delta = max(0, -n . (r_t - p)),   delta_dot = -n . r_t_dot,
    F_n = max(0, k delta^e + lambda delta^e delta_dot)   (Hunt-Crossley; e the exponent),
    F_n = max(0, k delta^e + lambda delta_dot)           (Kelvin-Voigt, spring exponent e),
    F_t = -mu F_n v_t / sqrt(|v_t|^2 + v_s^2)            (regularised Coulomb),

``v_t`` the tip's velocity along the plane, and the force on the tip ``F = F_n n + F_t``
enters eq. (13) as the generalised force ``J_t^T F`` (virtual work).  The potential of the
spring is ``k delta^(e+1) / (e+1)``.  The environment travels to the kernels packed in one
float vector (layout below; built by ``spm_sim.contact.Environment.vector``).
"""
from __future__ import annotations

import numpy as np

from ._jit import kernel
from .kinematics import _block, _Q, mat_mul, mat_vec, base_rotation_of, rate_matrix_of

# layout of the environment vector
EV_KIND, EV_K, EV_LAM, EV_EXP, EV_MODEL, EV_MU, EV_VS = range(7)
EV_POINT, EV_NORMAL, EV_TIP = 7, 10, 13
EV_SIZE = 16
KIND_NONE, KIND_PLANE = 0.0, 1.0
MODEL_HUNT_CROSSLEY, MODEL_KELVIN_VOIGT = 0.0, 1.0


@kernel(inline=True)
def tip_and_jacobian_of(phi, gv, tip0):
    """Tip r_t = R(phi) r_t0 [m] and J_t = d r_t / d phi [m/rad] (columns (J_w)_k x r_t)."""
    rot = base_rotation_of(phi, gv)
    jw = mat_mul(_block(gv, _Q), rate_matrix_of(phi))
    r = mat_vec(rot, tip0)
    jt = np.empty((3, 3), r.dtype)
    for k in range(3):
        jt[0, k] = jw[1, k] * r[2] - jw[2, k] * r[1]
        jt[1, k] = jw[2, k] * r[0] - jw[0, k] * r[2]
        jt[2, k] = jw[0, k] * r[1] - jw[1, k] * r[0]
    return r, jt


@kernel(inline=True)
def normal_force(delta, delta_dot, ev):
    """Contact law F_n [N] >= 0 at depth delta [m] >= 0, rate delta_dot [m/s] (HC or KV)."""
    if delta <= 0.0:
        return 0.0
    de = delta ** ev[EV_EXP]
    if ev[EV_MODEL] == MODEL_KELVIN_VOIGT:
        f = ev[EV_K] * de + ev[EV_LAM] * delta_dot
    else:
        f = ev[EV_K] * de + ev[EV_LAM] * de * delta_dot
    return max(f, 0.0)


@kernel
def contact_state(phi, v, gv, ev):
    """(F (3,) on the tip [N], depth [m], tip [m], J_t [m/rad]) at one state; base frame.

    F is zero when the environment is none or the tip is clear of the plane.
    """
    r, jt = tip_and_jacobian_of(phi, gv, ev[EV_TIP:EV_TIP + 3])
    force = np.zeros(3)
    if ev[EV_KIND] != KIND_PLANE:
        return force, 0.0, r, jt
    n0, n1, n2 = ev[EV_NORMAL], ev[EV_NORMAL + 1], ev[EV_NORMAL + 2]
    gap = (n0 * (r[0] - ev[EV_POINT]) + n1 * (r[1] - ev[EV_POINT + 1])
           + n2 * (r[2] - ev[EV_POINT + 2]))
    if gap >= 0.0:
        return force, 0.0, r, jt
    vt = mat_vec(jt, v)
    vn = n0 * vt[0] + n1 * vt[1] + n2 * vt[2]
    fn = normal_force(-gap, -vn, ev)
    t0, t1, t2 = vt[0] - vn * n0, vt[1] - vn * n1, vt[2] - vn * n2
    scale = ev[EV_MU] * fn / np.sqrt(t0 * t0 + t1 * t1 + t2 * t2 + ev[EV_VS] * ev[EV_VS])
    force[0] = fn * n0 - scale * t0
    force[1] = fn * n1 - scale * t1
    force[2] = fn * n2 - scale * t2
    return force, -gap, r, jt


@kernel
def contact_generalised_force(phi, v, gv, ev):
    """Generalised force J_t^T F [N m] of the contact on the tip (eq. 13's extra term)."""
    force, _, _, jt = contact_state(phi, v, gv, ev)
    return mat_vec(jt.T, force)


@kernel
def contact_potential(phi, gv, ev):
    """Potential of the contact spring k delta^(e+1) / (e+1) [J] (0 when clear or none)."""
    if ev[EV_KIND] != KIND_PLANE:
        return 0.0
    _, depth, _, _ = contact_state(phi, np.zeros(3), gv, ev)
    return ev[EV_K] * depth ** (ev[EV_EXP] + 1.0) / (ev[EV_EXP] + 1.0)


@kernel
def sensor_wrench_of(phi, gv, force, axes0, arm0):
    """[F_s, T_s] (6,) [N, N m] at the flange, sensor frame, of a tip force (base frame).

    S = R(phi) S_0 (``axes0``: the sensor axes at home, columns), a = R(phi) a_0 (``arm0``:
    flange -> tip at home): F_s = S^T F, T_s = S^T (a x F).
    """
    rot = base_rotation_of(phi, gv)
    axes = mat_mul(rot, axes0)
    arm = mat_vec(rot, arm0)
    t0 = arm[1] * force[2] - arm[2] * force[1]
    t1 = arm[2] * force[0] - arm[0] * force[2]
    t2 = arm[0] * force[1] - arm[1] * force[0]
    out = np.empty(6)
    for k in range(3):
        out[k] = axes[0, k] * force[0] + axes[1, k] * force[1] + axes[2, k] * force[2]
        out[3 + k] = axes[0, k] * t0 + axes[1, k] * t1 + axes[2, k] * t2
    return out
