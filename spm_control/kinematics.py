"""Position and differential kinematics of the 3-CPU SPM (Callegari et al. 2013, Sect. 2).

Frames and conventions:

* base frame O: cylindrical axis i has the unit direction ``e_i`` (column i of
  ``Geometry.axes``; nominally ``e_1 = x``, ``e_2 = y``, ``e_3 = z``) through the centre of the
  spherical motion O;
* the universal-joint centre of leg i is fixed in the platform at ``p_i = R p_i0`` (column i
  of ``Geometry.u_joints``; nominally ``p_10 = -d y``, ``p_20 = -d z``, ``p_30 = -d x``); the
  stroke is ``a_i = c + e_i . p_i`` (eq. 3, read with the lengths of Table 3 swapped: c the
  home stroke, d the U-joint radius), the prismatic stroke ``b_i`` is the distance of ``p_i``
  from axis i;
* user frame O* (Sect. 2.3): ``O_P R = Q R*(phi) Q^T`` with ``Q = O_O*R`` (columns x*, y*, z*
  in O) and ``R*(phi) = Rx(phi_x) Ry(phi_y) Rz(phi_z)`` (eq. 9).

All lengths in metres, angles in radians.  ``phi`` is always the user-frame Cardan vector.

Every equation is a scalar kernel (``_jit.kernel``: compiled by numba when it is there); the
public functions check their input and call the kernels.  A geometry is handed to the kernels
as one float vector (:func:`geometry_vector`, cached per Geometry).  The file is in sections
by subject - primitives, the geometry vector, rotations, position and differential
kinematics, workspace, DPK - each with its kernels first, then the public functions on them.
Naming (docs/architecture.md): a public function is named for what it returns; the kernel
that does its job is that name with ``_of`` (``_map_<name>``: the kernel over a stack):

===========================  ======================================  ===================
public (checks, geometry)    kernel (geometry vector)                eq.
===========================  ======================================  ===================
cardan_rotation              cardan_rotation_of                      (2), (9)
cardan_angles                cardan_angles_of                        (9) inverted
base_rotation                base_rotation_of                        (8)
rotation_angle               rotation_angle_of                       angle of R
rate_matrix                  rate_matrix_of                          (5)
universal_joint_centres      universal_joint_centres_of              p_i = R p_i0
actuator_strokes             actuator_strokes_of                     (3)
ipk                          actuator_strokes_of(base_rotation_of)   (8) then (3)
prismatic_strokes            prismatic_strokes_of                    b_i
joint_angles                 joint_angles_of                         theta_i, psi_i
base_geometric_jacobian      base_geometric_jacobian_of              (7)
geometric_jacobian           base_geometric_jacobian_of              (6)-(7)
analytic_jacobian            strokes_and_jacobian                    (4)
dpk_branch_rotations         dpk_branch_rotations_of                 closed form
polish_rotations             polish_rotations_of                     Newton on SO(3)
dpk_all, dpk_solutions       dpk_branches                            all 8 branches
dpk                          dpk_select (dpk_track, dpk_branches)    tracked branch
===========================  ======================================  ===================

A kernel with a name of its own (``strokes_and_jacobian``, ``dpk_branches``, ``dpk_select``,
``dpk_track``) does more than one public function: it is the shared step of several.

``stop_margins`` and ``branch_feasible`` (workspace kernels) serve the plant and the DPK.

Direct kinematics of the nominal structure is solved in closed form: with ``u, v, w`` the
columns of ``O_P R``, eq. (3) fixes ``v_x = k1``, ``w_y = k2``, ``u_z = k3`` (``k = (c - a)/d``)
and orthonormality leaves ``v_y^2`` and ``w_x^2`` as the two roots of one quadratic,
``X^2 - B X + K^2 = 0`` with ``K = k1 k2 - k3``, ``B = (1-k1^2)(1-k2^2) + K^2 - 2 k1 k2 K``.
Which root goes where and two signs give the 2 x 2 x 2 = 8 branches of Innocenti &
Parenti-Castelli; each is polished by Newton's method on the rotation group, on the actual
geometry (for a non-nominal one the nominal closed form is only the set of starting points).
"""
from __future__ import annotations

import functools
import math

import numpy as np

from ._jit import kernel
from .config import Geometry, default_geometry

#: Newton tolerance on the stroke residual [m].
STROKE_TOL = 1e-12
#: largest move [rad] of a warm-started DPK before the closed form is consulted (branch jump).
DPK_MAX_STEP = 0.2
#: Newton iterations polishing a closed-form DPK branch (nominal, non-nominal geometry).
POLISH_ITERATIONS = (3, 12)

# layout of the geometry vector (geometry_vector): scalars, then 3 x 3 blocks (row-major)
_C, _D, _TH, _PS, _SIGN, _NOMINAL, _BMIN, _BMAX = range(8)
_LO, _HI, _R2 = 8, 11, 14                    # per-leg stroke bounds [m], |p_i0|^2 [m^2]
_Q, _E, _P0, _F0, _G0 = 17, 26, 35, 44, 53   # user frame, axes, U joints, their unit dirs, normals
_SIZE = 62


class WorkspaceError(ValueError):
    """Strokes or an orientation outside the workspace (the message names the limit)."""


class SingularityError(ValueError):
    """A Jacobian is singular (or nearly) where an inverse is needed."""


# ---------------------------------------------------------------------------------------
# linear-algebra primitives (loops for numba, numpy without it)
# ---------------------------------------------------------------------------------------

@kernel(python=np.matmul, inline=True)
def mat_mul(a, b):
    """Return a @ b for small dense matrices (numba's @ calls BLAS: slow for 3 x 3)."""
    n, k = a.shape
    m = b.shape[1]
    out = np.full((n, m), 0.0 * (a[0, 0] * b[0, 0]))        # the promoted dtype
    for i in range(n):
        for j in range(m):
            acc = out[i, j]
            for r in range(k):
                acc += a[i, r] * b[r, j]
            out[i, j] = acc
    return out


@kernel(python=np.matmul, inline=True)
def mat_vec(a, x):
    """Return a @ x for a small matrix and vector."""
    n, k = a.shape
    out = np.full(n, 0.0 * (a[0, 0] * x[0]))
    for i in range(n):
        acc = out[i]
        for r in range(k):
            acc += a[i, r] * x[r]
        out[i] = acc
    return out


@kernel(inline=True)
def cross3(a0, a1, a2, b0, b1, b2):
    """Return the cross product a x b of two 3-vectors given by components, as a tuple."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@kernel(inline=True)
def cross(a, b):
    """Return the cross product a x b of two 3-vectors."""
    return np.array(cross3(a[0], a[1], a[2], b[0], b[1], b[2]))


@kernel
def det3(m):
    """Return the determinant of a 3 x 3 matrix."""
    return (m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1])
            - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
            + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]))


@kernel(inline=True)
def _block(gv, offset):
    return gv[offset:offset + 9].reshape((3, 3))


# ---------------------------------------------------------------------------------------
# input checks and the geometry vector
# ---------------------------------------------------------------------------------------

def finite3(v) -> bool:
    """Return True when the 3 values of v are finite (cheaper than numpy on 3 values)."""
    return math.isfinite(v[0]) and math.isfinite(v[1]) and math.isfinite(v[2])


def as_vector3(value, name: str, *, finite: bool = True, broadcast: bool = False,
               error: type[ValueError] = ValueError) -> np.ndarray:
    """Return ``value`` as a float array of shape (3,) or raise ``error`` (a ValueError).

    The one check of a 3-vector: 3 numbers (one, repeated, with ``broadcast``), finite
    unless ``finite=False`` (a PID's T_I may be inf).
    """
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise error(f'{name} must be 3 numbers, got {value!r}') from exc
    if broadcast and arr.size == 1:
        arr = np.repeat(arr, 3)
    if arr.shape != (3,):
        raise error(f'{name} must have 3 elements (one per axis), got {arr.size}')
    if finite and not finite3(arr):
        raise error(f'{name} must be finite, got {arr.tolist()}')
    return arr


def _geom(geom: Geometry | None) -> Geometry:
    return default_geometry() if geom is None else geom


@functools.lru_cache(maxsize=64)
def geometry_vector(geom: Geometry) -> np.ndarray:
    """Pack a Geometry into the read-only float vector the kernels take (cached)."""
    gv = np.zeros(_SIZE)
    gv[[_C, _D, _TH, _PS, _BMIN, _BMAX]] = (geom.c, geom.d, geom.theta_max, geom.psi_max,
                                            geom.b_min, geom.b_max)
    gv[_NOMINAL] = float(geom.is_nominal)
    lo, hi = geom.stroke_bounds
    gv[_LO:_LO + 3], gv[_HI:_HI + 3] = lo, hi
    p0, axes = geom.u_joints, geom.axes
    gv[_R2:_R2 + 3] = np.sum(p0**2, axis=0)
    f0 = -p0 / np.sqrt(gv[_R2:_R2 + 3])                 # platform axis held by U joint i
    g0 = np.cross(axes.T, f0.T).T                        # normal of leg plane i at home
    g0 = g0 / np.linalg.norm(g0, axis=0)
    for offset, block in ((_Q, geom.user_frame), (_E, axes), (_P0, p0), (_F0, f0), (_G0, g0)):
        gv[offset:offset + 9] = block.reshape(-1)
    gv[_SIGN] = 1.0
    gv[_SIGN] = math.copysign(1.0, det3(base_geometric_jacobian_of(np.eye(3), gv)))
    gv.setflags(write=False)
    return gv


def _gv(geom: Geometry | None) -> np.ndarray:
    return _default_gv() if geom is None else geometry_vector(geom)


@functools.lru_cache(maxsize=1)
def _default_gv() -> np.ndarray:
    return geometry_vector(default_geometry())


_HOME = np.zeros(3)
_HOME.setflags(write=False)


# ---------------------------------------------------------------------------------------
# rotations, eqs. (2), (5), (8), (9): kernels, then the public functions
# ---------------------------------------------------------------------------------------

@kernel(inline=True)
def cardan_rotation_of(phi):
    """Rx(phi_x) Ry(phi_y) Rz(phi_z), eqs. (2) and (9); phi [rad], real or complex (3,)."""
    sa, ca = np.sin(phi[0]), np.cos(phi[0])
    sb, cb = np.sin(phi[1]), np.cos(phi[1])
    sg, cg = np.sin(phi[2]), np.cos(phi[2])
    r = np.empty((3, 3), phi.dtype)
    r[0, 0], r[0, 1], r[0, 2] = cb * cg, -cb * sg, sb
    r[1, 0], r[1, 1], r[1, 2] = sa * sb * cg + ca * sg, -sa * sb * sg + ca * cg, -sa * cb
    r[2, 0], r[2, 1], r[2, 2] = -ca * sb * cg + sa * sg, ca * sb * sg + sa * cg, ca * cb
    return r


@kernel(inline=True)
def rate_matrix_of(phi):
    """T(phi) of eq. (5): omega* = T phi_dot in the fixed user frame O*; phi real or complex."""
    sa, ca = np.sin(phi[0]), np.cos(phi[0])
    sb, cb = np.sin(phi[1]), np.cos(phi[1])
    t = np.zeros((3, 3), phi.dtype)
    t[0, 0], t[0, 2] = 1.0, sb
    t[1, 1], t[1, 2] = ca, -sa * cb
    t[2, 1], t[2, 2] = sa, ca * cb
    return t


@kernel(inline=True)
def base_rotation_of(phi, gv):
    """O_P R = Q R*(phi) Q^T, eq. (8): platform rotation in the base frame."""
    q = _block(gv, _Q)
    return mat_mul(mat_mul(q, cardan_rotation_of(phi)), q.T)


@kernel
def cardan_angles_of(rot):
    """Cardan angles [rad] of R = Rx Ry Rz, inverse of eq. (9), |phi_y| <= pi/2."""
    return np.array((np.arctan2(-rot[1, 2], rot[2, 2]),
                     np.arcsin(min(max(rot[0, 2], -1.0), 1.0)),
                     np.arctan2(-rot[0, 1], rot[0, 0])))


@kernel
def rotation_angle_of(rot):
    """Angle [rad] of a rotation matrix (geodesic distance from the identity)."""
    return np.arccos(min(max((rot[0, 0] + rot[1, 1] + rot[2, 2] - 1.0) / 2.0, -1.0), 1.0))


@kernel
def rotation_vector_exp(w):
    """exp([w]x) by Rodrigues' formula for a rotation vector w [rad]."""
    th = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    k = np.zeros((3, 3))
    k[0, 1], k[0, 2], k[1, 2] = -w[2], w[1], -w[0]
    k[1, 0], k[2, 0], k[2, 1] = w[2], -w[1], w[0]
    if th < 1e-8:
        s, c = 1.0 - th * th / 6.0, 0.5 - th * th / 24.0
    else:
        s, c = np.sin(th) / th, (1.0 - np.cos(th)) / (th * th)
    return np.eye(3) + s * k + c * mat_mul(k, k)


def cardan_rotation(phi) -> np.ndarray:
    """Rotation matrix Rx(phi_x) Ry(phi_y) Rz(phi_z), eqs. (2) and (9).

    Parameters
    ----------
    phi : array_like, shape (3,)
        Cardan angles [rad], real or complex (complex-step derivatives).

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        The rotation matrix.

    Examples
    --------
    >>> import numpy as np
    >>> r = cardan_rotation([0.0, 0.0, np.pi / 2])
    >>> print(np.round(r, 6) + 0.0)
    [[ 0. -1.  0.]
     [ 1.  0.  0.]
     [ 0.  0.  1.]]
    """
    phi = np.asarray(phi)
    return cardan_rotation_of(phi if np.iscomplexobj(phi) else phi.astype(float))


def cardan_angles(rot) -> np.ndarray:
    """Cardan angles phi [rad] of a rotation R = Rx Ry Rz, inverse of eq. (9), |phi_y| <= pi/2.

    Parameters
    ----------
    rot : array_like, shape (3, 3) or (..., 3, 3)
        One rotation matrix or a stack.

    Returns
    -------
    numpy.ndarray, shape (3,) or (..., 3)
        The angles [rad].

    Examples
    --------
    >>> import numpy as np
    >>> phi = np.radians([10.0, 20.0, 30.0])
    >>> print(np.round(np.degrees(cardan_angles(cardan_rotation(phi))), 6))
    [10. 20. 30.]
    """
    r = np.asarray(rot, dtype=float)
    flat = r.reshape(-1, 3, 3)
    return np.array([cardan_angles_of(m) for m in flat]).reshape(r.shape[:-2] + (3,))


def base_rotation(phi, geom: Geometry | None = None) -> np.ndarray:
    """Platform rotation O_P R in the base frame from the user-frame angles, eq. (8).

    Parameters
    ----------
    phi : array_like, shape (3,)
        The platform's user-frame Cardan angles [rad].
    geom : Geometry, optional
        Whose user frame Q (columns x*, y*, z*) is used; default robot.yaml's.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        O_P R = Q R*(phi) Q^T.

    Examples
    --------
    >>> import numpy as np
    >>> bool(np.allclose(base_rotation(np.zeros(3)), np.eye(3)))
    True
    """
    return base_rotation_of(np.asarray(phi, dtype=float), _gv(geom))


def user_rotation(rot, geom: Geometry | None = None) -> np.ndarray:
    """User-frame rotation O*_P* R = Q^T O_P R Q, eq. (8); accepts a stack (..., 3, 3)."""
    q = _geom(geom).user_frame
    return q.T @ np.asarray(rot) @ q


def rotation_angle(rot) -> np.ndarray:
    """Angle [rad] of a rotation matrix (geodesic distance from the identity); (..., 3, 3)."""
    r = np.asarray(rot)
    cos = (np.trace(r, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))


def rate_matrix(phi) -> np.ndarray:
    """T(phi) of eq. (5): omega* = T phi_dot, angular velocity in the fixed user frame O*.

    Parameters
    ----------
    phi : array_like, shape (3,)
        Cardan angles [rad], real or complex.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        T(phi) [1].

    Examples
    --------
    >>> import numpy as np
    >>> print(rate_matrix(np.zeros(3)) + 0.0)
    [[1. 0. 0.]
     [0. 1. 0.]
     [0. 0. 1.]]
    """
    phi = np.asarray(phi)
    return rate_matrix_of(phi if np.iscomplexobj(phi) else phi.astype(float))


# ---------------------------------------------------------------------------------------
# position and differential kinematics, eqs. (3)-(7): kernels, then the public functions
# ---------------------------------------------------------------------------------------

@kernel(inline=True)
def universal_joint_centres_of(rot, gv):
    """U-joint centres p_i = R p_i0 [m] in the base frame, as columns (eq. 3)."""
    return mat_mul(rot, _block(gv, _P0))


@kernel
def actuator_strokes_of(rot, gv):
    """Actuator strokes a_i = c + e_i . R p_i0 [m], eq. (3); rot real or complex."""
    p = universal_joint_centres_of(rot, gv)
    e = _block(gv, _E)
    a = np.empty(3, rot.dtype)
    for i in range(3):
        a[i] = gv[_C] + e[0, i] * p[0, i] + e[1, i] * p[1, i] + e[2, i] * p[2, i]
    return a


@kernel
def _map_actuator_strokes(rots, gv):
    out = np.empty((rots.shape[0], 3))
    for n in range(rots.shape[0]):
        out[n] = actuator_strokes_of(rots[n], gv)
    return out


@kernel
def base_geometric_jacobian_of(rot, gv):
    """Jacobian d a / d omega, omega in the base frame [m/rad]: rows (p_i x e_i)^T, eq. (7)."""
    p = universal_joint_centres_of(rot, gv)
    e = _block(gv, _E)
    j = np.empty((3, 3), rot.dtype)
    for i in range(3):
        j[i, 0] = p[1, i] * e[2, i] - p[2, i] * e[1, i]
        j[i, 1] = p[2, i] * e[0, i] - p[0, i] * e[2, i]
        j[i, 2] = p[0, i] * e[1, i] - p[1, i] * e[0, i]
    return j


@kernel
def strokes_and_jacobian(phi, gv):
    """Strokes a [m] (eq. 3) and J_A = J_G T = (d a / d omega) Q T [m/rad] (eqs. 4-7) at phi."""
    rot = base_rotation_of(phi, gv)
    jac = mat_mul(mat_mul(base_geometric_jacobian_of(rot, gv), _block(gv, _Q)),
                  rate_matrix_of(phi))
    return actuator_strokes_of(rot, gv), jac


@kernel
def prismatic_strokes_of(a, gv):
    """Prismatic strokes b_i = sqrt(|p_i0|^2 - (a_i - c)^2) [m] (distance of p_i from axis i)."""
    b = np.empty(3)
    for i in range(3):
        x = a[i] - gv[_C]
        b[i] = np.sqrt(max(gv[_R2 + i] - x * x, 0.0))
    return b


@kernel
def joint_angles_of(rot, gv):
    """Passive joint angles (theta, psi) [rad] of the three legs, 0 at home.

    theta_i: rotation of link 1 about the cylindrical axis e_i (leg plane against home);
    psi_i: spin of the platform in the U joint of leg i about its axis m_i = R f_i.
    """
    e, f = _block(gv, _E), _block(gv, _F0)
    m = mat_mul(rot, f)
    gr = mat_mul(rot, _block(gv, _G0))
    theta, psi = np.empty(3), np.empty(3)
    for i in range(3):                          # components as scalars: no temporaries
        e0, e1, e2, f0, f1, f2 = e[0, i], e[1, i], e[2, i], f[0, i], f[1, i], f[2, i]
        m0, m1, m2, g0, g1, g2 = m[0, i], m[1, i], m[2, i], gr[0, i], gr[1, i], gr[2, i]
        fm0, fm1, fm2 = cross3(f0, f1, f2, m0, m1, m2)
        ef = e0 * f0 + e1 * f1 + e2 * f2
        em = e0 * m0 + e1 * m1 + e2 * m2
        theta[i] = np.arctan2(e0 * fm0 + e1 * fm1 + e2 * fm2,
                              f0 * m0 + f1 * m1 + f2 * m2 - ef * em)
        h0, h1, h2 = cross3(e0, e1, e2, m0, m1, m2)
        nh = np.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
        h0, h1, h2 = h0 / nh, h1 / nh, h2 / nh
        x0, x1, x2 = cross3(h0, h1, h2, g0, g1, g2)
        psi[i] = np.arctan2(m0 * x0 + m1 * x1 + m2 * x2, h0 * g0 + h1 * g1 + h2 * g2)
    return theta, psi


def universal_joint_centres(rot, geom: Geometry | None = None) -> np.ndarray:
    """Rows p_i = O_P R p_i0 [m]: the U-joint centres in the base frame."""
    return universal_joint_centres_of(np.asarray(rot, dtype=float), _gv(geom)).T


def actuator_strokes(rot, geom: Geometry | None = None) -> np.ndarray:
    """Actuator strokes a_i = c + e_i . R p_i0 [m], eq. (3).

    Parameters
    ----------
    rot : array_like, shape (3, 3) or (..., 3, 3)
        Platform rotation(s) O_P R in the base frame.
    geom : Geometry, optional
        The robot's geometry (default: config/robot.yaml's).

    Returns
    -------
    numpy.ndarray, shape (3,) or (..., 3)
        The strokes [m].

    Examples
    --------
    >>> import numpy as np
    >>> print(np.round(actuator_strokes(np.eye(3)), 4))
    [0.49 0.49 0.49]
    """
    r = np.asarray(rot, dtype=float)
    return _map_actuator_strokes(np.ascontiguousarray(r.reshape(-1, 3, 3)),
                                 _gv(geom)).reshape(r.shape[:-2] + (3,))


def ipk(phi, geom: Geometry | None = None) -> np.ndarray:
    """Inverse position kinematics: strokes a [m] at angles phi [rad], eqs. (2), (3), (8).

    The one solution of eq. (3) for the rotation of eq. (8).

    Parameters
    ----------
    phi : array_like, shape (3,)
        The orientation to reach [rad], user-frame Cardan angles.
    geom : Geometry, optional
        The legs' geometry (c, d, e_i, p_i0); default robot.yaml's.

    Returns
    -------
    numpy.ndarray, shape (3,)
        The strokes [m].

    Examples
    --------
    Case study A's set point, eq. (16):

    >>> import numpy as np
    >>> print(np.round(ipk(np.radians([-15.0, -15.0, -15.0])) * 1e3, 1))
    [516.5 430.6 445.6]
    """
    gv = _gv(geom)
    return actuator_strokes_of(base_rotation_of(np.asarray(phi, dtype=float), gv), gv)


def prismatic_strokes(a, geom: Geometry | None = None) -> np.ndarray:
    """Prismatic strokes b_i = sqrt(|p_i0|^2 - (a_i - c)^2) [m] (distance of p_i from axis i)."""
    return prismatic_strokes_of(np.asarray(a, dtype=float), _gv(geom))


def joint_angles(rot, geom: Geometry | None = None):
    """Passive joint angles [rad] of the three legs: (theta, psi), each (3,), 0 at home."""
    return joint_angles_of(np.asarray(rot, dtype=float), _gv(geom))


def base_geometric_jacobian(rot, geom: Geometry | None = None) -> np.ndarray:
    """Jacobian d a / d omega, omega in the base frame [m/rad]: rows (p_i x e_i)^T, eq. (7)."""
    return base_geometric_jacobian_of(np.asarray(rot, dtype=float), _gv(geom))


def geometric_jacobian(phi, geom: Geometry | None = None) -> np.ndarray:
    """Geometric Jacobian J_G = d a / d omega*, omega* in the user frame [m/rad], eqs. (6)-(7)."""
    gv = _gv(geom)
    rot = base_rotation_of(np.asarray(phi, dtype=float), gv)
    return mat_mul(base_geometric_jacobian_of(rot, gv), _geom(geom).user_frame)


def analytic_jacobian(phi, geom: Geometry | None = None) -> np.ndarray:
    """Analytic Jacobian J_A = d a / d phi [m/rad], eq. (4) in the user frame: J_A = J_G T.

    Parameters
    ----------
    phi : array_like, shape (3,)
        The pose at which J_A is taken [rad].
    geom : Geometry, optional
        Default robot.yaml's.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        J_A [m/rad].

    Examples
    --------
    >>> import numpy as np
    >>> phi, h = np.radians([5.0, -3.0, 2.0]), 1e-7
    >>> numeric = (ipk(phi + [h, 0.0, 0.0]) - ipk(phi - [h, 0.0, 0.0])) / (2 * h)
    >>> bool(np.allclose(analytic_jacobian(phi)[:, 0], numeric, atol=1e-8))
    True
    """
    return strokes_and_jacobian(np.asarray(phi, dtype=float), _gv(geom))[1]


def singularity_measure(phi, geom: Geometry | None = None) -> float:
    """Condition number of J_A (1 is isotropic, inf is singular)."""
    jac = analytic_jacobian(phi, geom)
    if not np.all(np.isfinite(jac)):
        return math.inf
    return float(np.linalg.cond(jac))


def home_assembly_sign(geom: Geometry | None = None) -> float:
    """Sign of det(d a / d omega) at home: the assembly mode of the real robot."""
    return float(_gv(geom)[_SIGN])


# ---------------------------------------------------------------------------------------
# workspace: kernels, then the public functions
# ---------------------------------------------------------------------------------------

@kernel
def stop_margins(phi, gv):
    """Hard-stop margins (12,) [m, rad], positive when violated.

    Order: a_i - a_hi_i, a_lo_i - a_i, |theta_i| - theta_max, |psi_i| - psi_max (i = 1..3).
    """
    rot = base_rotation_of(phi, gv)
    a = actuator_strokes_of(rot, gv)
    theta, psi = joint_angles_of(rot, gv)
    out = np.empty(12)
    for i in range(3):
        out[i] = a[i] - gv[_HI + i]
        out[3 + i] = gv[_LO + i] - a[i]
        out[6 + i] = abs(theta[i]) - gv[_TH]
        out[9 + i] = abs(psi[i]) - gv[_PS]
    return out


@kernel
def branch_feasible(rot, gv):
    """Inside the passive-joint stops and in the assembly mode of home (sign of det J)."""
    theta, psi = joint_angles_of(rot, gv)
    for i in range(3):
        if abs(theta[i]) > gv[_TH] or abs(psi[i]) > gv[_PS]:
            return False
    return det3(base_geometric_jacobian_of(rot, gv)) * gv[_SIGN] > 0.0


def stroke_violations(a, geom: Geometry | None = None) -> list[str]:
    """Human-readable list of the stroke and prismatic-stroke limits that ``a`` [m] violates."""
    g = _geom(geom)
    a = np.asarray(a, dtype=float)
    out = []
    for i, ai in enumerate(a):
        if not g.a_min <= ai <= g.a_max:
            out.append(f'stroke a{i + 1} = {float(ai) * 1e3:.2f} mm outside '
                       f'[{g.a_min * 1e3:.1f}, {g.a_max * 1e3:.1f}] mm')
    b = prismatic_strokes(a, g)
    for i, bi in enumerate(b):
        if not g.b_min <= bi <= g.b_max + 1e-12:
            out.append(f'prismatic stroke b{i + 1} = {float(bi) * 1e3:.2f} mm outside '
                       f'[{g.b_min * 1e3:.1f}, {g.b_max * 1e3:.1f}] mm')
    return out


def check_strokes(a, geom: Geometry | None = None) -> np.ndarray:
    """Return ``a`` as a (3,) array, or raise WorkspaceError naming the violated limit."""
    a = as_vector3(a, 'strokes a')
    bad = stroke_violations(a, geom)
    if bad:
        raise WorkspaceError('; '.join(bad))
    return a


def rotation_violations(rot, geom: Geometry | None = None) -> list[str]:
    """Joint-mobility and assembly-mode limits (robot.yaml) that a rotation O_P R violates."""
    g = _geom(geom)
    rot = np.asarray(rot, dtype=float)
    out = []
    theta, psi = joint_angles(rot, g)
    for i in range(3):
        if abs(theta[i]) > g.theta_max:
            out.append(f'link-1 rotation theta{i + 1} = {math.degrees(theta[i]):.1f} deg '
                       f'beyond +-{math.degrees(g.theta_max):.1f} deg')
        if abs(psi[i]) > g.psi_max:
            out.append(f'U-joint spin psi{i + 1} = {math.degrees(psi[i]):.1f} deg '
                       f'beyond +-{math.degrees(g.psi_max):.1f} deg')
    det = det3(base_geometric_jacobian(rot, g))
    if det * home_assembly_sign(g) <= 0.0:
        out.append(f'other assembly mode (det J = {det:.3e} m^3, sign differs from home)')
    return out


def workspace_violations(phi, geom: Geometry | None = None) -> list[str]:
    """Every limit (strokes, prismatic strokes, joint mobility, assembly mode) phi violates."""
    g = _geom(geom)
    phi = as_vector3(phi, 'phi')
    out = [f'phi_{n} = {v:.6g} rad outside [-{lim:.4f}, {lim:.4f}] (principal Cardan range)'
           for n, v, lim in zip('xyz', phi, (math.pi, math.pi / 2, math.pi)) if abs(v) > lim]
    if out:
        return out
    rot = base_rotation(phi, g)
    return stroke_violations(actuator_strokes(rot, g), g) + rotation_violations(rot, g)


def in_workspace(phi, geom: Geometry | None = None) -> bool:
    """Tell whether phi [rad] respects every limit of :func:`workspace_violations`."""
    return not workspace_violations(phi, geom)


# ---------------------------------------------------------------------------------------
# direct position kinematics: kernels, then the public functions
# ---------------------------------------------------------------------------------------

@kernel
def dpk_branch_rotations_of(a, gv):
    """Return the 8 closed-form branches (nominal structure) for strokes a [m]: (rot, real)."""
    k1, k2, k3 = (gv[_C] - a[0]) / gv[_D], (gv[_C] - a[1]) / gv[_D], (gv[_C] - a[2]) / gv[_D]
    kk = k1 * k2 - k3
    bb = (1.0 - k1 * k1) * (1.0 - k2 * k2) + kk * kk - 2.0 * k1 * k2 * kk
    disc = bb * bb - 4.0 * kk * kk
    rots = np.zeros((8, 3, 3))
    real = np.zeros(8, np.bool_)
    if disc < -1e-12:
        return rots, real
    root = np.sqrt(max((bb + np.sqrt(max(disc, 0.0))) / 2.0, 0.0))
    other = kk / root if root > 0.0 else 0.0        # the second root's square root, signed
    n = 0
    for big_is_vy in (True, False):
        for s1 in (1.0, -1.0):
            vy, wx = (s1 * root, s1 * other) if big_is_vy else (s1 * other, s1 * root)
            vz2, wz2 = 1.0 - k1 * k1 - vy * vy, 1.0 - k2 * k2 - wx * wx
            pc = -(k1 * wx + k2 * vy)
            for s2 in (1.0, -1.0):
                if vz2 >= -1e-9 and wz2 >= -1e-9:
                    if vz2 >= wz2:
                        vz = s2 * np.sqrt(max(vz2, 0.0))
                        wz = pc / vz if vz != 0.0 else 0.0
                    else:
                        wz = s2 * np.sqrt(max(wz2, 0.0))
                        vz = pc / wz if wz != 0.0 else 0.0
                    r = rots[n]
                    r[0, 1], r[1, 1], r[2, 1] = k1, vy, vz
                    r[0, 2], r[1, 2], r[2, 2] = wx, k2, wz
                    r[0, 0], r[1, 0], r[2, 0] = vy * wz - vz * k2, vz * wx - k1 * wz, \
                        k1 * k2 - vy * wx
                    real[n] = True
                n += 1
    return rots, real


@kernel
def polish_rotations_of(rot, a, gv, iterations):
    """Newton's method on SO(3) for eq. (3): the rotation near ``rot`` giving strokes a [m]."""
    r = rot.copy()
    for _ in range(iterations):
        jac = base_geometric_jacobian_of(r, gv)
        res = actuator_strokes_of(r, gv) - a
        lhs = mat_mul(jac.T, jac) + 1e-18 * np.eye(3)
        r = mat_mul(rotation_vector_exp(-np.linalg.solve(lhs, mat_vec(jac.T, res))), r)
        u = r[:, 0] / np.sqrt(r[0, 0] ** 2 + r[1, 0] ** 2 + r[2, 0] ** 2)   # Gram-Schmidt
        v = r[:, 1] - (u[0] * r[0, 1] + u[1] * r[1, 1] + u[2] * r[2, 1]) * u
        v = v / np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        r[:, 0], r[:, 1], r[:, 2] = u, v, cross(u, v)
    return r


@kernel
def dpk_branches(a, gv):
    """All real DPK solutions for strokes a [m], polished on the actual geometry.

    Returns (phi (8, 3), real (8,), feasible (8,), angle (8,)): user-frame Cardan angles,
    which rows are distinct real solutions, which are feasible (:func:`branch_feasible`),
    and each rotation's angle from home.
    """
    cand, ok = dpk_branch_rotations_of(a, gv)
    iterations = POLISH_ITERATIONS[0] if gv[_NOMINAL] > 0.0 else POLISH_ITERATIONS[1]
    q = _block(gv, _Q)
    phis = np.zeros((8, 3))
    real = np.zeros(8, np.bool_)
    feas = np.zeros(8, np.bool_)
    ang = np.full(8, np.inf)
    for n in range(8):
        if not ok[n]:
            continue
        r = polish_rotations_of(cand[n], a, gv, iterations)
        if np.abs(actuator_strokes_of(r, gv) - a).max() >= 1e-9:
            continue
        dup = False
        for j in range(n):
            if real[j] and np.abs(cand[j] - r).max() < 1e-7:
                dup = True
        if dup:
            continue
        cand[n] = r
        real[n] = True
        phis[n] = cardan_angles_of(mat_mul(mat_mul(q.T, r), q))
        ang[n] = rotation_angle_of(r)
        feas[n] = branch_feasible(r, gv)
    return phis, real, feas, ang


@kernel
def dpk_track(a, phi0, gv, max_iter, tol):
    """Warm-started Newton on eq. (3) in phi: (phi, converged, feasible) for strokes a [m]."""
    phi = phi0.copy()
    for _ in range(max_iter):
        res, ja = strokes_and_jacobian(phi, gv)
        res = res - a
        if np.abs(res).max() < tol:
            feasible = abs(phi[1]) < np.pi / 2 and branch_feasible(base_rotation_of(phi, gv), gv)
            return phi, True, feasible
        det = det3(ja)
        if not np.isfinite(det) or abs(det) < 1e-12:
            return phi, False, False
        phi = phi - np.linalg.solve(ja, res)
        if not np.all(np.isfinite(phi)):
            return phi, False, False
    return phi, False, False


#: dpk_select's status: found, strokes out of range (or not finite), hint not finite, no branch
DPK_FOUND, DPK_STROKES, DPK_HINT, DPK_NONE = 0, 1, 2, 3


@kernel
def dpk_select(a, hint, has_hint, gv, max_step):
    """Return the feasible DPK branch nearest ``hint`` (home without one): (phi, status).

    A warm-started Newton from the hint is taken when it converges to a feasible pose
    within ``max_step`` [rad] of it; otherwise every branch is solved and compared.  Status
    DPK_FOUND, or why not: DPK_STROKES (a outside the per-leg stroke range), DPK_HINT,
    DPK_NONE (no feasible branch).
    """
    for i in range(3):
        if not gv[_LO + i] <= a[i] <= gv[_HI + i]:     # NaN fails too
            return np.zeros(3), DPK_STROKES
    if has_hint:
        if not np.all(np.isfinite(hint)):
            return np.zeros(3), DPK_HINT
        phi, ok, feasible = dpk_track(a, hint, gv, 8, STROKE_TOL)
        if ok and feasible and np.abs(phi - hint).max() <= max_step:
            return phi, DPK_FOUND
    phis, real, feas, _ = dpk_branches(a, gv)
    r_hint = base_rotation_of(hint, gv) if has_hint else np.eye(3)
    best, best_angle = -1, np.inf
    for n in range(8):
        if real[n] and feas[n]:
            angle = rotation_angle_of(mat_mul(base_rotation_of(phis[n], gv), r_hint.T))
            if angle < best_angle:
                best, best_angle = n, angle
    if best < 0:
        return np.zeros(3), DPK_NONE
    return phis[best], DPK_FOUND


@kernel
def _map_branch_rotations(a, gv):
    rots = np.empty((a.shape[0], 8, 3, 3))
    real = np.empty((a.shape[0], 8), np.bool_)
    for n in range(a.shape[0]):
        rots[n], real[n] = dpk_branch_rotations_of(a[n], gv)
    return rots, real


@kernel
def _map_polish_rotations(rots, a, gv, iterations):
    out = np.empty_like(rots)
    for n in range(rots.shape[0]):
        out[n] = polish_rotations_of(rots[n], a[n], gv, iterations)
    return out


def dpk_branch_rotations(a, geom: Geometry | None = None):
    """Return the 8 closed-form candidate rotations for strokes ``a`` (..., 3) [m], unpolished.

    Returns ``(rot, real)``: ``rot`` (..., 8, 3, 3) and a mask (..., 8) of real candidates.
    """
    a = np.asarray(a, dtype=float)
    rots, real = _map_branch_rotations(np.ascontiguousarray(a.reshape(-1, 3)), _gv(geom))
    return rots.reshape(a.shape[:-1] + (8, 3, 3)), real.reshape(a.shape[:-1] + (8,))


def polish_rotations(rot, a, geom: Geometry | None = None, iterations: int = 3) -> np.ndarray:
    """Newton's method on SO(3) for eq. (3): rotations (..., 3, 3) that give strokes a [m].

    ``a`` must broadcast against ``rot.shape[:-1]`` (e.g. (N, 1, 3) for rotations (N, 8, 3, 3)).
    """
    rot = np.asarray(rot, dtype=float)
    a = np.broadcast_to(np.asarray(a, dtype=float), rot.shape[:-1])
    out = _map_polish_rotations(np.ascontiguousarray(rot.reshape(-1, 3, 3)),
                                np.ascontiguousarray(a.reshape(-1, 3)), _gv(geom), int(iterations))
    return out.reshape(rot.shape)


def _branches(a, geom):
    """Real DPK solutions (phi (k, 3), feasible (k,)): feasible first, then nearest home."""
    phis, real, feasible, angle = dpk_branches(as_vector3(a, 'strokes a'), _gv(geom))
    order = np.lexsort((angle[real], ~feasible[real]))
    return phis[real][order], feasible[real][order]


def dpk_all(a, geom: Geometry | None = None) -> np.ndarray:
    """Every real DPK solution phi (k, 3) [rad], k <= 8: feasible first, then nearest home.

    Raises ValueError when ``a`` is not 3 finite numbers.  Strokes outside the limits still
    get their (infeasible) solutions; :func:`dpk` is the checked entry point.
    """
    return _branches(a, geom)[0]


def dpk_rotations(a, geom: Geometry | None = None) -> list[np.ndarray]:
    """Every real solution O_P R of the direct kinematics for strokes a [m] (at most 8)."""
    return [base_rotation(phi, geom) for phi in dpk_all(a, geom)]


def dpk_solutions(a, geom: Geometry | None = None) -> list[tuple[np.ndarray, list[str]]]:
    """Every real DPK solution with the limits it violates: [(phi, reasons)], feasible first."""
    g = _geom(geom)
    a = as_vector3(a, 'strokes a')
    strokes_bad = stroke_violations(a, g)
    return [(phi, strokes_bad + rotation_violations(base_rotation(phi, g), g))
            for phi in dpk_all(a, g)]


def dpk(a, hint=None, geom: Geometry | None = None, max_step: float = DPK_MAX_STEP) -> np.ndarray:
    """Direct position kinematics: the feasible branch nearest ``hint`` (home when None).

    a: strokes [m]; hint: user-frame angles [rad] of the previous solution.  With a hint,
    a warm-started Newton (2-3 iterations in tracking use) is tried first; the full closed
    form is used when it fails to converge, moves more than ``max_step`` [rad] (a possible
    branch jump) or lands outside the workspace.

    Parameters
    ----------
    a : array_like, shape (3,)
        Actuator strokes [m].
    hint : array_like, shape (3,), optional
        User-frame angles [rad] of the previous solution.
    geom : Geometry, optional
        The robot's geometry (default: config/robot.yaml's).
    max_step : float
        The largest move [rad] from the hint a warm-started solution may make.

    Returns
    -------
    numpy.ndarray, shape (3,)
        User-frame Cardan angles phi [rad].

    Raises
    ------
    WorkspaceError
        Naming the limit, when the strokes are out of range or no feasible branch exists.

    Examples
    --------
    The inverse of :func:`ipk` on the feasible branch:

    >>> import numpy as np
    >>> phi = np.radians([-15.0, -15.0, -15.0])
    >>> print(np.round(np.degrees(dpk(ipk(phi))), 6))
    [-15. -15. -15.]
    """
    gv = _default_gv() if geom is None else geometry_vector(geom)
    arr = np.asarray(a, dtype=float) if not isinstance(a, str) else None
    if arr is None or arr.shape != (3,):
        arr = check_strokes(a, geom)                  # raises with the reason
    h = _HOME if hint is None else np.asarray(hint, dtype=float)
    if h.shape != (3,):
        h = as_vector3(hint, 'hint')                  # raises with the reason
    phi, status = dpk_select(arr, h, hint is not None, gv, float(max_step))
    if status == DPK_FOUND:
        return phi
    if status == DPK_HINT:
        as_vector3(hint, 'hint')                      # raises: not finite
    a = check_strokes(arr, geom)                      # raises with the limit named
    sols = dpk_solutions(a, geom)
    if not sols:
        raise WorkspaceError(f'strokes {np.round(a * 1e3, 3).tolist()} mm have no real '
                             'direct-kinematics solution')
    raise WorkspaceError(f'no feasible branch for strokes {np.round(a * 1e3, 3).tolist()} '
                         'mm: ' + ' | '.join('; '.join(bad) for _, bad in sols[:2]))
