"""Compiled mirror of :meth:`RigidBodyModel.evaluate` and an RK4 step (numba, optional).

The same equations as ``dynamics.py``, written as scalar loops so that numba compiles them;
``test_dynamics.py`` checks that both give the same M, c, G, J_A.  Without numba,
``AVAILABLE`` is False and callers use the numpy reference.
"""
from __future__ import annotations

import numpy as np

try:                                                   # pragma: no cover - depends on install
    from numba import njit
    AVAILABLE = True
except ImportError:                                    # pragma: no cover
    AVAILABLE = False

    def njit(*args, **kwargs):
        """Stand-in decorator when numba is missing (functions then run as Python)."""
        def wrap(fun):
            return fun
        return wrap(args[0]) if args and callable(args[0]) else wrap

_H = 1e-30


@njit(cache=True)
def _mm(a, b):
    """Small dense product a @ b by loops (numba's @ calls BLAS: slow for 3 x 3)."""
    n, k = a.shape
    m = b.shape[1]
    out = np.zeros((n, m)) + 0.0 * (a[0, 0] * b[0, 0])      # the promoted dtype
    for i in range(n):
        for j in range(m):
            acc = out[i, j]
            for r in range(k):
                acc += a[i, r] * b[r, j]
            out[i, j] = acc
    return out


@njit(cache=True)
def _mv(a, x):
    """Small matrix-vector product a @ x by loops."""
    n, k = a.shape
    out = np.zeros(n) + 0.0 * (a[0, 0] * x[0])
    for i in range(n):
        acc = out[i]
        for r in range(k):
            acc += a[i, r] * x[r]
        out[i] = acc
    return out


@njit(cache=True)
def _cardan(sa, ca, sb, cb, sg, cg):
    """Rx Ry Rz of eq. (2)/(9) from the sines and cosines (real or complex)."""
    z = 0.0 * sa
    rs = np.empty((3, 3)) + z
    rs[0, 0] = cb * cg
    rs[0, 1] = -cb * sg
    rs[0, 2] = sb
    rs[1, 0] = sa * sb * cg + ca * sg
    rs[1, 1] = -sa * sb * sg + ca * cg
    rs[1, 2] = -sa * cb
    rs[2, 0] = -ca * sb * cg + sa * sg
    rs[2, 1] = ca * sb * sg + sa * cg
    rs[2, 2] = ca * cb
    return rs


@njit(cache=True)
def _rates(sa, ca, sb, cb):
    """T of eq. (5) from the sines and cosines (real or complex)."""
    tm = np.zeros((3, 3)) + 0.0 * sa
    tm[0, 0] = 1.0
    tm[0, 2] = sb
    tm[1, 1] = ca
    tm[1, 2] = -sa * cb
    tm[2, 1] = sa
    tm[2, 2] = ca * cb
    return tm


@njit(cache=True)
def _mtm(a, b):
    """a.T @ b."""
    return _mm(np.ascontiguousarray(a.T), b)


@njit(cache=True)
def _mtv(a, x):
    """a.T @ x."""
    return _mv(np.ascontiguousarray(a.T), x)


def pack_params(model) -> np.ndarray:
    """Flatten a RigidBodyModel into the float64 vector the compiled code reads."""
    return np.concatenate([
        [model.d, model.r1, model.l2, model.m_slider, model.m_link1, model.m_link2,
         model.m_platform, model.i_links],
        model.q.reshape(-1), model.gravity, model.r_p0, model.i_o.reshape(-1)]).astype(float)


@njit(cache=True)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True)
def evaluate(phi, v, prm):
    """Compute M, c, G and J_A as RigidBodyModel.evaluate does (SI units)."""
    d, r1, l2 = prm[0], prm[1], prm[2]
    ms, m1, m2, mp, il = prm[3], prm[4], prm[5], prm[6], prm[7]
    q = prm[8:17].reshape((3, 3))
    grav = prm[17:20]
    rp0 = prm[20:23]
    io = prm[23:32].reshape((3, 3))
    a = phi[0] + 1j * _H * v[0]
    b = phi[1] + 1j * _H * v[1]
    g = phi[2] + 1j * _H * v[2]
    sa, ca, sb, cb, sg, cg = np.sin(a), np.cos(a), np.sin(b), np.cos(b), np.sin(g), np.cos(g)
    rs = _cardan(sa, ca, sb, cb, sg, cg)
    tm = _rates(sa, ca, sb, cb)
    qc = q.astype(np.complex128)
    rot = _mm(_mm(qc, rs), qc.T.copy())
    jw = _mm(qc, tm)
    fidx = (1, 2, 0)
    # per leg: p, P (d p / d phi), n, n_j, j_th, and the three CoG Jacobians
    js = np.zeros((3, 3, 3), np.complex128)
    j1 = np.zeros((3, 3, 3), np.complex128)
    j2 = np.zeros((3, 3, 3), np.complex128)
    jth = np.zeros((3, 3), np.complex128)
    ja = np.zeros((3, 3), np.complex128)
    for i in range(3):
        p = -d * rot[:, fidx[i]]
        pj = np.empty((3, 3), np.complex128)
        for k in range(3):
            c0, c1, c2 = _cross(jw[0, k], jw[1, k], jw[2, k], p[0], p[1], p[2])
            pj[0, k], pj[1, k], pj[2, k] = c0, c1, c2
        rho = p.copy()
        rho[i] = 0.0
        rho_j = pj.copy()
        rho_j[i, :] = 0.0
        bb = np.sqrt(rho[0] * rho[0] + rho[1] * rho[1] + rho[2] * rho[2])
        n = rho / bb
        en = np.empty(3, np.complex128)
        e = np.zeros(3)
        e[i] = 1.0
        en[0], en[1], en[2] = _cross(e[0], e[1], e[2], n[0], n[1], n[2])
        for k in range(3):
            ja[i, k] = pj[i, k]
            bj = n[0] * rho_j[0, k] + n[1] * rho_j[1, k] + n[2] * rho_j[2, k]
            th = 0.0 + 0.0j
            for r in range(3):
                nj = (rho_j[r, k] - n[r] * bj) / bb
                th += en[r] * nj
                js[i, r, k] = e[r] * pj[i, k]
                j1[i, r, k] = e[r] * pj[i, k] + r1 * nj
                j2[i, r, k] = pj[r, k] - l2 * nj
            jth[i, k] = th
    rp = _mv(rot, rp0.astype(np.complex128))
    jp = np.empty((3, 3), np.complex128)
    for k in range(3):
        c0, c1, c2 = _cross(jw[0, k], jw[1, k], jw[2, k], rp[0], rp[1], rp[2])
        jp[0, k], jp[1, k], jp[2, k] = c0, c1, c2
    # real parts: M, G; imaginary parts / h: J_dot
    mass = np.zeros((3, 3))
    grav_t = np.zeros(3)
    c = np.zeros(3)
    for i in range(3):
        jsr = np.ascontiguousarray(js[i].real)
        j1r = np.ascontiguousarray(j1[i].real)
        j2r = np.ascontiguousarray(j2[i].real)
        mass += ms * _mtm(jsr, jsr) + m1 * _mtm(j1r, j1r) + m2 * _mtm(j2r, j2r)
        grav_t -= ms * _mtv(jsr, grav) + m1 * _mtv(j1r, grav) + m2 * _mtv(j2r, grav)
        c += ms * _mtv(jsr, _mv(js[i].imag / _H, v)) \
            + m1 * _mtv(j1r, _mv(j1[i].imag / _H, v)) \
            + m2 * _mtv(j2r, _mv(j2[i].imag / _H, v))
    jthr = np.ascontiguousarray(jth.real)
    mass += il * _mtm(jthr, jthr)
    c += il * _mtv(jthr, _mv(jth.imag / _H, v))
    rotr, jwr = np.ascontiguousarray(rot.real), np.ascontiguousarray(jw.real)
    iw = _mm(_mm(rotr, io), rotr.T.copy())
    mass += _mtm(jwr, _mm(iw, jwr))
    om = _mv(jwr, v)
    iom = _mv(iw, om)
    cx0, cx1, cx2 = _cross(om[0], om[1], om[2], iom[0], iom[1], iom[2])
    wdot = _mv(iw, _mv(jw.imag / _H, v))
    wdot[0] += cx0
    wdot[1] += cx1
    wdot[2] += cx2
    c += _mtv(jwr, wdot)
    grav_t -= mp * _mtv(np.ascontiguousarray(jp.real), grav)
    return mass, c, grav_t, np.ascontiguousarray(ja.real)


@njit(cache=True)
def _solve3(m, r):
    """Solve the symmetric positive definite 3x3 system m x = r by Cholesky."""
    l00 = np.sqrt(m[0, 0])
    l10 = m[1, 0] / l00
    l20 = m[2, 0] / l00
    l11 = np.sqrt(m[1, 1] - l10 * l10)
    l21 = (m[2, 1] - l20 * l10) / l11
    l22 = np.sqrt(m[2, 2] - l20 * l20 - l21 * l21)
    y0 = r[0] / l00
    y1 = (r[1] - l10 * y0) / l11
    y2 = (r[2] - l20 * y0 - l21 * y1) / l22
    x = np.empty(3)
    x[2] = y2 / l22
    x[1] = (y1 - l21 * x[2]) / l11
    x[0] = (y0 - l10 * x[1] - l20 * x[2]) / l00
    return x


@njit(cache=True)
def acceleration(phi, v, thrust, prm, fric):
    """Return phi_ddot [rad/s^2] under thrust [N], friction fric = (viscous, coulomb, v_eps)."""
    mass, c, grav_t, ja = evaluate(phi, v, prm)
    adot = _mv(ja, v)
    net = thrust - fric[0] * adot - fric[1] * np.tanh(adot / fric[2])
    return _solve3(mass, _mtv(ja, net) - c - grav_t)


@njit(cache=True)
def rk4_step(phi, v, thrust, h, prm, fric):
    """One classical Runge-Kutta step of length h [s] with a zero-order-hold thrust."""
    k1p = v
    k1v = acceleration(phi, v, thrust, prm, fric)
    k2p = v + 0.5 * h * k1v
    k2v = acceleration(phi + 0.5 * h * k1p, k2p, thrust, prm, fric)
    k3p = v + 0.5 * h * k2v
    k3v = acceleration(phi + 0.5 * h * k2p, k3p, thrust, prm, fric)
    k4p = v + h * k3v
    k4v = acceleration(phi + h * k3p, k4p, thrust, prm, fric)
    phi_n = phi + h / 6.0 * (k1p + 2.0 * k2p + 2.0 * k3p + k4p)
    v_n = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    return phi_n, v_n


def pack_limits(geom) -> np.ndarray:
    """Flatten the geometry's hard limits into the vector :func:`limit_values` reads."""
    return np.concatenate([[geom.c, geom.d, geom.a_lo, geom.a_hi, geom.theta_max,
                            geom.psi_max], geom.user_frame.reshape(-1)]).astype(float)


@njit(cache=True)
def limit_values(phi, lim):
    """Hard-stop margins (12,), positive when violated: strokes high/low, |theta|, |psi|.

    Order: a_i - a_hi, a_lo - a_i, |theta_i| - theta_max, |psi_i| - psi_max (i = 1..3).
    """
    c, d, a_lo, a_hi, th_max, ps_max = lim[0], lim[1], lim[2], lim[3], lim[4], lim[5]
    q = lim[6:15].reshape((3, 3))
    sa, ca, sb, cb = np.sin(phi[0]), np.cos(phi[0]), np.sin(phi[1]), np.cos(phi[1])
    sg, cg = np.sin(phi[2]), np.cos(phi[2])
    rs = _cardan(sa, ca, sb, cb, sg, cg)
    rot = _mm(_mm(q, rs), q.T.copy())
    out = np.empty(12)
    fidx = (1, 2, 0)
    gidx = (2, 0, 1)
    for i in range(3):
        m = rot[:, fidx[i]]
        gr = rot[:, gidx[i]]
        a = c - d * rot[i, fidx[i]]
        out[i] = a - a_hi
        out[3 + i] = a_lo - a
        e = np.zeros(3)
        e[i] = 1.0
        f = np.zeros(3)
        f[fidx[i]] = 1.0
        fm0, fm1, fm2 = _cross(f[0], f[1], f[2], m[0], m[1], m[2])
        theta = np.arctan2(e[0] * fm0 + e[1] * fm1 + e[2] * fm2,
                           f[0] * m[0] + f[1] * m[1] + f[2] * m[2])
        h0, h1, h2 = _cross(e[0], e[1], e[2], m[0], m[1], m[2])
        hn = np.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
        h0, h1, h2 = h0 / hn, h1 / hn, h2 / hn
        x0, x1, x2 = _cross(h0, h1, h2, gr[0], gr[1], gr[2])
        psi = np.arctan2(m[0] * x0 + m[1] * x1 + m[2] * x2, h0 * gr[0] + h1 * gr[1] + h2 * gr[2])
        out[6 + i] = abs(theta) - th_max
        out[9 + i] = abs(psi) - ps_max
    return out


@njit(cache=True)
def strokes_and_rates(phi, v, lim):
    """Strokes a = c - d r_ij (eq. 3) and a_dot = J_A phi_dot for the published state."""
    c, d = lim[0], lim[1]
    q = lim[6:15].reshape((3, 3))
    h = 1e-30
    # complex step along v: Re gives a, Im / h gives J_A v
    pa = phi[0] + 1j * h * v[0]
    pb = phi[1] + 1j * h * v[1]
    pg = phi[2] + 1j * h * v[2]
    sa, ca, sb, cb, sg, cg = np.sin(pa), np.cos(pa), np.sin(pb), np.cos(pb), np.sin(pg), np.cos(pg)
    rs = _cardan(sa, ca, sb, cb, sg, cg)
    qc = q.astype(np.complex128)
    rot = _mm(_mm(qc, rs), qc.T.copy())
    a = np.empty(3)
    adot = np.empty(3)
    fidx = (1, 2, 0)
    for i in range(3):
        val = c - d * rot[i, fidx[i]]
        a[i] = val.real
        adot[i] = val.imag / h
    return a, adot


@njit(cache=True)
def _strokes_and_jacobian(phi, lim):
    """Strokes (eq. 3) and J_A = J_G T (eqs. 5-7) at phi, from one real rotation."""
    c, d = lim[0], lim[1]
    q = lim[6:15].reshape((3, 3))
    sa, ca, sb, cb = np.sin(phi[0]), np.cos(phi[0]), np.sin(phi[1]), np.cos(phi[1])
    sg, cg = np.sin(phi[2]), np.cos(phi[2])
    rs = _cardan(sa, ca, sb, cb, sg, cg)
    rot = _mm(_mm(q, rs), q.T.copy())
    tm = _rates(sa, ca, sb, cb)
    jb = np.empty((3, 3))
    a = np.empty(3)
    fidx = (1, 2, 0)
    for i in range(3):
        m = rot[:, fidx[i]]
        a[i] = c - d * m[i]
        e = np.zeros(3)
        e[i] = 1.0
        jb[i, 0], jb[i, 1], jb[i, 2] = _cross(-d * m[0], -d * m[1], -d * m[2], e[0], e[1], e[2])
    return a, _mm(_mm(jb, q), tm)


@njit(cache=True)
def dpk_track(a, phi0, lim, max_iter, tol):
    """Warm-started Newton on eq. (3): (phi, converged, feasible) for strokes a [m].

    J_A by complex step of eq. (3); ``feasible``: inside the passive-joint stops and in the
    assembly mode of home (det J_A > 0, as d^3 det Q > 0 at home).
    """
    phi = phi0.copy()
    ja = np.empty((3, 3))
    converged = False
    for _ in range(max_iter):
        res, ja = _strokes_and_jacobian(phi, lim)
        res = res - a
        if np.abs(res).max() < tol:
            converged = True
            break
        det = (ja[0, 0] * (ja[1, 1] * ja[2, 2] - ja[1, 2] * ja[2, 1])
               - ja[0, 1] * (ja[1, 0] * ja[2, 2] - ja[1, 2] * ja[2, 0])
               + ja[0, 2] * (ja[1, 0] * ja[2, 1] - ja[1, 1] * ja[2, 0]))
        if not np.isfinite(det) or abs(det) < 1e-12:
            return phi, False, False
        step = np.linalg.solve(ja, res)
        phi = phi - step
        if not np.all(np.isfinite(phi)):
            return phi, False, False
    if not converged:
        return phi, False, False
    det = (ja[0, 0] * (ja[1, 1] * ja[2, 2] - ja[1, 2] * ja[2, 1])
           - ja[0, 1] * (ja[1, 0] * ja[2, 2] - ja[1, 2] * ja[2, 0])
           + ja[0, 2] * (ja[1, 0] * ja[2, 1] - ja[1, 1] * ja[2, 0]))
    margins = limit_values(phi, lim)
    feasible = det > 0.0 and margins[6:].max() <= 0.0 and abs(phi[1]) < np.pi / 2
    return phi, True, feasible


@njit(cache=True)
def _rodrigues(w0, w1, w2):
    th = np.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    k = np.zeros((3, 3))
    k[0, 1], k[0, 2], k[1, 2] = -w2, w1, -w0
    k[1, 0], k[2, 0], k[2, 1] = w2, -w1, w0
    if th < 1e-8:
        s, c = 1.0 - th * th / 6.0, 0.5 - th * th / 24.0
    else:
        s, c = np.sin(th) / th, (1.0 - np.cos(th)) / (th * th)
    return np.eye(3) + s * k + c * (k @ k)


@njit(cache=True)
def dpk_all(a, lim, iterations):
    """All real DPK solutions in closed form (kinematics.dpk_branch_rotations), polished.

    Returns (phi (8, 3), real (8,), feasible (8,), angle (8,)): user-frame Cardan angles,
    which rows are real solutions, which respect the passive-joint stops and the assembly
    mode of home, and each rotation's angle from home.  Duplicates are marked not real.
    """
    c, d = lim[0], lim[1]
    q = lim[6:15].reshape((3, 3))
    k1, k2, k3 = (c - a[0]) / d, (c - a[1]) / d, (c - a[2]) / d
    kk = k1 * k2 - k3
    bb = (1.0 - k1 * k1) * (1.0 - k2 * k2) + kk * kk - 2.0 * k1 * k2 * kk
    disc = bb * bb - 4.0 * kk * kk
    phis = np.zeros((8, 3))
    real = np.zeros(8, np.bool_)
    feas = np.zeros(8, np.bool_)
    ang = np.full(8, np.inf)
    if disc < -1e-12:
        return phis, real, feas, ang
    sd = np.sqrt(max(disc, 0.0))
    root = np.sqrt(max((bb + sd) / 2.0, 0.0))
    other = kk / root if root > 0.0 else 0.0
    rv2, rw2 = 1.0 - k1 * k1, 1.0 - k2 * k2
    rots = np.zeros((8, 3, 3))
    n = 0
    fidx = (1, 2, 0)
    for big_is_vy in (True, False):
        for s1 in (1.0, -1.0):
            if big_is_vy:
                vy, wx = s1 * root, s1 * other
            else:
                wx, vy = s1 * root, s1 * other
            vz2, wz2 = rv2 - vy * vy, rw2 - wx * wx
            pc = -(k1 * wx + k2 * vy)
            for s2 in (1.0, -1.0):
                if vz2 < -1e-9 or wz2 < -1e-9:
                    n += 1
                    continue
                if vz2 >= wz2:
                    vz = s2 * np.sqrt(max(vz2, 0.0))
                    wz = pc / vz if vz != 0.0 else 0.0
                else:
                    wz = s2 * np.sqrt(max(wz2, 0.0))
                    vz = pc / wz if wz != 0.0 else 0.0
                r = np.empty((3, 3))
                r[:, 1] = (k1, vy, vz)
                r[:, 2] = (wx, k2, wz)
                r[0, 0] = vy * wz - vz * k2
                r[1, 0] = vz * wx - k1 * wz
                r[2, 0] = k1 * k2 - vy * wx
                # Newton on SO(3): residual of eq. (3), Jacobian rows (m_i x e_i)
                for _ in range(iterations):
                    res = np.empty(3)
                    jac = np.empty((3, 3))
                    for i in range(3):
                        m = r[:, fidx[i]]
                        res[i] = c - d * r[i, fidx[i]] - a[i]
                        e = np.zeros(3)
                        e[i] = 1.0
                        jac[i, 0], jac[i, 1], jac[i, 2] = _cross(-d * m[0], -d * m[1],
                                                                 -d * m[2], e[0], e[1], e[2])
                    lhs = jac.T @ jac + 1e-18 * np.eye(3)
                    delta = -np.linalg.solve(lhs, jac.T @ res)
                    r = _rodrigues(delta[0], delta[1], delta[2]) @ r
                    # re-orthonormalise (Gram-Schmidt on the columns)
                    u = r[:, 0].copy()
                    u = u / np.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
                    v = r[:, 1].copy()
                    v = v - (u[0] * v[0] + u[1] * v[1] + u[2] * v[2]) * u
                    v = v / np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
                    w0, w1, w2 = _cross(u[0], u[1], u[2], v[0], v[1], v[2])
                    r[:, 0], r[:, 1] = u, v
                    r[0, 2], r[1, 2], r[2, 2] = w0, w1, w2
                err = 0.0
                for i in range(3):
                    err = max(err, abs(c - d * r[i, fidx[i]] - a[i]))
                dup = False
                for j in range(n):
                    if real[j] and np.abs(rots[j] - r).max() < 1e-7:
                        dup = True
                if err < 1e-9 and not dup:
                    rots[n] = r
                    real[n] = True
                    rs = q.T @ r @ q
                    phis[n, 1] = np.arcsin(min(max(rs[0, 2], -1.0), 1.0))
                    phis[n, 0] = np.arctan2(-rs[1, 2], rs[2, 2])
                    phis[n, 2] = np.arctan2(-rs[0, 1], rs[0, 0])
                    ang[n] = np.arccos(min(max((r[0, 0] + r[1, 1] + r[2, 2] - 1.0) / 2.0,
                                               -1.0), 1.0))
                    jg = np.empty((3, 3))
                    for i in range(3):
                        m = r[:, fidx[i]]
                        e = np.zeros(3)
                        e[i] = 1.0
                        jg[i, 0], jg[i, 1], jg[i, 2] = _cross(-d * m[0], -d * m[1], -d * m[2],
                                                              e[0], e[1], e[2])
                    margins = limit_values(phis[n], lim)
                    feas[n] = np.linalg.det(jg) > 0.0 and margins[6:].max() <= 0.0
                n += 1
    return phis, real, feas, ang


@njit(cache=True)
def substeps(phi, v, applied, h, n, prm, fric, lim):
    """Up to n RK4 sub-steps of h [s]; stops after the first that violates a hard stop.

    Returns (phi, v, done, violated): ``done`` sub-steps were taken; when ``violated`` the
    caller projects the state onto the stops and continues.
    """
    for k in range(n):
        phi, v = rk4_step(phi, v, applied, h, prm, fric)
        if limit_values(phi, lim).max() > 0.0:
            return phi, v, k + 1, True
    return phi, v, n, False
