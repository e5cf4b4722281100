"""Position and differential kinematics of the 3-CPU SPM (Callegari et al. 2013, Sect. 2).

Frames and conventions (FACTS.md, Sect. 1):

* base frame O: the three cylindrical-joint axes are ``e_1 = x``, ``e_2 = y``, ``e_3 = z``
  through the centre of the spherical motion O;
* the universal-joint centre of leg i is fixed in the platform at ``p_i = R p_i0`` with
  ``p_10 = -d y``, ``p_20 = -d z``, ``p_30 = -d x``; the stroke is ``a_i = c + e_i . p_i``
  (eq. 3 with the lengths of Table 3 swapped), the prismatic stroke is the distance of
  ``p_i`` from axis i;
* user frame O* (Sect. 2.3): ``O_P R = Q R*(phi) Q^T`` with ``Q = O_O*R`` (columns x*, y*, z*
  in O) and ``R*(phi) = Rx(phi_x) Ry(phi_y) Rz(phi_z)`` (eq. 9).

All lengths in metres, angles in radians.  ``phi`` is always the user-frame Cardan vector.

Direct kinematics is solved in closed form: with ``u, v, w`` the columns of ``O_P R``, eq. (3)
fixes ``v_x = k1``, ``w_y = k2``, ``u_z = k3`` (``k = (c - a) / d``), and orthonormality
leaves ``v_y^2`` and ``w_x^2`` as the two roots of one quadratic,
``X^2 - B X + K^2 = 0`` with ``K = k1 k2 - k3``, ``B = (1-k1^2)(1-k2^2) + K^2 - 2 k1 k2 K``.
The choice of which root goes where and two signs give the 2 x 2 x 2 = 8 branches of
Innocenti & Parenti-Castelli; each is polished by Newton's method on the rotation group.
"""
from __future__ import annotations

import math

import numpy as np

from .config import Geometry, default_geometry

# Leg i: cylindrical axis e_i; its U joint carries the platform axis f_i (p_i0 = -d f_i);
# g_i is the platform axis that is perpendicular to the leg plane at home (for psi_i).
_F_IDX = (1, 2, 0)      # f_1 = y, f_2 = z, f_3 = x
_G_IDX = (2, 0, 1)      # g_1 = z, g_2 = x, g_3 = y
_EYE = np.eye(3)
_EYE.setflags(write=False)
_ROWS = np.arange(3)
_F = np.asarray(_F_IDX)
_G = np.asarray(_G_IDX)

#: Newton tolerance on the stroke residual [m].
STROKE_TOL = 1e-12


class WorkspaceError(ValueError):
    """Strokes or an orientation outside the workspace (the message names the limit)."""


class SingularityError(ValueError):
    """A Jacobian is singular (or nearly) where an inverse is needed."""


# ---------------------------------------------------------------------------------------
# input checks
# ---------------------------------------------------------------------------------------

def as_vector3(value, name: str) -> np.ndarray:
    """Return ``value`` as a finite float array of shape (3,) or raise ValueError."""
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f'{name} must be 3 numbers, got {value!r}') from exc
    if arr.shape != (3,):
        raise ValueError(f'{name} must have 3 elements, got {arr.size}')
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name} must be finite, got {arr.tolist()}')
    return arr


def _geom(geom: Geometry | None) -> Geometry:
    return default_geometry() if geom is None else geom


# ---------------------------------------------------------------------------------------
# rotations
# ---------------------------------------------------------------------------------------

def cardan_rotation(phi) -> np.ndarray:
    """Rotation matrix Rx(phi_x) Ry(phi_y) Rz(phi_z), eqs. (2) and (9) (phi [rad])."""
    sa, sb, sg = np.sin(phi[0]), np.sin(phi[1]), np.sin(phi[2])
    ca, cb, cg = np.cos(phi[0]), np.cos(phi[1]), np.cos(phi[2])
    return np.array([
        [cb * cg, -cb * sg, sb],
        [sa * sb * cg + ca * sg, -sa * sb * sg + ca * cg, -sa * cb],
        [-ca * sb * cg + sa * sg, ca * sb * sg + sa * cg, ca * cb]])


def cardan_angles(rot) -> np.ndarray:
    """Cardan angles phi [rad] of a rotation R = Rx Ry Rz, inverse of eq. (9), |phi_y| <= pi/2.

    Accepts one matrix (3, 3) or a stack (..., 3, 3).
    """
    r = np.asarray(rot)
    phi_y = np.arcsin(np.clip(r[..., 0, 2], -1.0, 1.0))
    phi_x = np.arctan2(-r[..., 1, 2], r[..., 2, 2])
    phi_z = np.arctan2(-r[..., 0, 1], r[..., 0, 0])
    return np.stack([phi_x, phi_y, phi_z], axis=-1)


def base_rotation(phi, geom: Geometry | None = None) -> np.ndarray:
    """Platform rotation O_P R in the base frame from the user-frame angles, eq. (8)."""
    q = _geom(geom).user_frame
    return q @ cardan_rotation(phi) @ q.T


def user_rotation(rot, geom: Geometry | None = None) -> np.ndarray:
    """User-frame rotation O*_P* R = Q^T O_P R Q, eq. (8); accepts a stack (..., 3, 3)."""
    q = _geom(geom).user_frame
    return q.T @ np.asarray(rot) @ q


def rotation_angle(rot) -> np.ndarray:
    """Angle [rad] of a rotation matrix (geodesic distance from the identity)."""
    r = np.asarray(rot)
    cos = (np.trace(r, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))


def rotation_exp(delta) -> np.ndarray:
    """exp([delta]x) by Rodrigues' formula for a stack of rotation vectors (..., 3) [rad]."""
    delta = np.asarray(delta, dtype=float)
    theta = np.linalg.norm(delta, axis=-1)[..., None, None]
    k = np.zeros(delta.shape[:-1] + (3, 3))
    k[..., 0, 1], k[..., 0, 2], k[..., 1, 2] = -delta[..., 2], delta[..., 1], -delta[..., 0]
    k[..., 1, 0], k[..., 2, 0], k[..., 2, 1] = delta[..., 2], -delta[..., 1], delta[..., 0]
    small = theta < 1e-8
    safe = np.where(small, 1.0, theta)
    s = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    c = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    return _EYE + s * k + c * (k @ k)


# ---------------------------------------------------------------------------------------
# position kinematics
# ---------------------------------------------------------------------------------------

def platform_axes(rot) -> np.ndarray:
    """Rows m_i = O_P R f_i: the platform axis held by the U joint of leg i (unit vectors)."""
    return np.swapaxes(np.asarray(rot)[..., :, _F], -1, -2)


def universal_joint_centres(rot, geom: Geometry | None = None) -> np.ndarray:
    """Rows p_i = O_P R p_i0 [m]: the U-joint centres in the base frame (FACTS.md)."""
    return -_geom(geom).d * platform_axes(rot)


def strokes_from_rotation(rot, geom: Geometry | None = None) -> np.ndarray:
    """Actuator strokes a_i = c - d r_ij [m], eq. (3) as reconciled; accepts (..., 3, 3)."""
    g = _geom(geom)
    r = np.asarray(rot)
    return g.c - g.d * r[..., _ROWS, _F]


def ipk(phi, geom: Geometry | None = None) -> np.ndarray:
    """Inverse position kinematics: strokes a [m] at angles phi [rad], eqs. (2), (3), (8).

    The one solution of eq. (3) for the rotation of eq. (8).
    """
    return strokes_from_rotation(base_rotation(phi, geom), geom)


def prismatic_strokes(a, geom: Geometry | None = None) -> np.ndarray:
    """Prismatic strokes b_i = sqrt(d^2 - (a_i - c)^2) [m] (distance of p_i from axis i)."""
    g = _geom(geom)
    x = np.asarray(a, dtype=float) - g.c
    with np.errstate(over='ignore', invalid='ignore'):
        return np.sqrt(np.maximum(g.d**2 - x**2, 0.0))


def joint_angles(rot):
    """Passive joint angles [rad] of the three legs: (theta, psi), each (3,), 0 at home.

    ``theta_i``: rotation of link 1 about the cylindrical axis e_i (leg plane vs. home).
    ``psi_i``: spin of the platform in the U joint of leg i, about its axis m_i.
    """
    r = np.asarray(rot)
    m = platform_axes(r)                                   # (3, 3) rows m_i
    f = _EYE[_F]                                           # home values of m_i
    gref = np.swapaxes(r[..., :, _G], -1, -2)              # rows R g_i
    e = _EYE
    theta = np.arctan2(np.einsum('ij,ij->i', e, np.cross(f, m)), np.einsum('ij,ij->i', f, m))
    h = np.cross(e, m)                                     # -h_i, unnormalised
    hn = h / np.linalg.norm(h, axis=-1, keepdims=True)
    psi = np.arctan2(np.einsum('ij,ij->i', m, np.cross(hn, gref)),
                     np.einsum('ij,ij->i', hn, gref))
    return theta, psi


# ---------------------------------------------------------------------------------------
# differential kinematics
# ---------------------------------------------------------------------------------------

def rate_matrix(phi) -> np.ndarray:
    """T(phi) of eq. (5): omega* = T phi_dot, angular velocity in the fixed user frame O*."""
    sa, ca = np.sin(phi[0]), np.cos(phi[0])
    sb, cb = np.sin(phi[1]), np.cos(phi[1])
    zero, one = 0.0 * sa, 1.0 + 0.0 * sa
    return np.array([[one, zero, sb],
                     [zero, ca, -sa * cb],
                     [zero, sa, ca * cb]])


def base_geometric_jacobian(rot, geom: Geometry | None = None) -> np.ndarray:
    """Jacobian d a / d omega, omega in the base frame [m/rad]: rows (p_i x e_i)^T, eq. (7)."""
    return np.cross(universal_joint_centres(rot, geom), _EYE)


def geometric_jacobian(phi, geom: Geometry | None = None) -> np.ndarray:
    """Geometric Jacobian J_G = d a / d omega*, omega* in the user frame [m/rad], eqs. (6)-(7)."""
    g = _geom(geom)
    return base_geometric_jacobian(base_rotation(phi, g), g) @ g.user_frame


def analytic_jacobian(phi, geom: Geometry | None = None) -> np.ndarray:
    """Analytic Jacobian J_A = d a / d phi [m/rad], eq. (4) in the user frame: J_A = J_G T."""
    return geometric_jacobian(phi, geom) @ rate_matrix(phi)


def singularity_measure(phi, geom: Geometry | None = None) -> float:
    """Condition number of J_A (1 is isotropic, inf is singular)."""
    jac = analytic_jacobian(phi, geom)
    if not np.all(np.isfinite(jac)):
        return math.inf
    return float(np.linalg.cond(jac))


def home_assembly_sign(geom: Geometry | None = None) -> float:
    """Sign of det(d a / d omega) at home: the assembly mode of the real robot."""
    return float(np.sign(np.linalg.det(base_geometric_jacobian(_EYE, geom))))


# ---------------------------------------------------------------------------------------
# workspace
# ---------------------------------------------------------------------------------------

def stroke_violations(a, geom: Geometry | None = None) -> list[str]:
    """Human-readable list of the stroke and prismatic-stroke limits that ``a`` [m] violates."""
    g = _geom(geom)
    a = np.asarray(a, dtype=float)
    out = []
    for i, ai in enumerate(a):
        if not g.a_min <= ai <= g.a_max:
            out.append(f'stroke a{i + 1} = {ai * 1e3:.2f} mm outside '
                       f'[{g.a_min * 1e3:.1f}, {g.a_max * 1e3:.1f}] mm')
    b = prismatic_strokes(a, g)
    for i, bi in enumerate(b):
        if not g.b_min <= bi <= g.b_max + 1e-12:
            out.append(f'prismatic stroke b{i + 1} = {bi * 1e3:.2f} mm outside '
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
    out = []
    theta, psi = joint_angles(rot)
    for i in range(3):
        if abs(theta[i]) > g.theta_max:
            out.append(f'link-1 rotation theta{i + 1} = {math.degrees(theta[i]):.1f} deg '
                       f'beyond +-{math.degrees(g.theta_max):.1f} deg')
        if abs(psi[i]) > g.psi_max:
            out.append(f'U-joint spin psi{i + 1} = {math.degrees(psi[i]):.1f} deg '
                       f'beyond +-{math.degrees(g.psi_max):.1f} deg')
    det = np.linalg.det(base_geometric_jacobian(rot, g))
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
    return stroke_violations(strokes_from_rotation(rot, g), g) + rotation_violations(rot, g)


def in_workspace(phi, geom: Geometry | None = None) -> bool:
    """Tell whether phi [rad] respects every limit of :func:`workspace_violations`."""
    return not workspace_violations(phi, geom)


# ---------------------------------------------------------------------------------------
# direct position kinematics
# ---------------------------------------------------------------------------------------

def dpk_branch_rotations(a, geom: Geometry | None = None):
    """Return the 8 closed-form candidate rotations for strokes ``a`` (..., 3) [m], unpolished.

    Returns ``(rot, real)``: ``rot`` (..., 8, 3, 3) and a mask (..., 8) of real candidates.
    """
    g = _geom(geom)
    k = (g.c - np.asarray(a, dtype=float)) / g.d
    k1, k2, k3 = k[..., 0], k[..., 1], k[..., 2]
    kk = k1 * k2 - k3
    bb = (1.0 - k1**2) * (1.0 - k2**2) + kk**2 - 2.0 * k1 * k2 * kk
    disc = bb**2 - 4.0 * kk**2
    sd = np.sqrt(np.maximum(disc, 0.0))
    x_big = (bb + sd) / 2.0
    root = np.sqrt(np.maximum(x_big, 0.0))
    root_safe = np.where(root > 0.0, root, 1.0)
    other = np.where(root > 0.0, kk / root_safe, 0.0)    # the second root's square root, signed
    rots, real = [], []
    rho_v2, rho_w2 = 1.0 - k1**2, 1.0 - k2**2
    for big_is_vy in (True, False):
        for s1 in (1.0, -1.0):
            if big_is_vy:
                vy, wx = s1 * root, s1 * other
            else:
                wx, vy = s1 * root, s1 * other
            vz2, wz2 = rho_v2 - vy**2, rho_w2 - wx**2
            p_const = -(k1 * wx + k2 * vy)
            use_v = vz2 >= wz2
            big2 = np.where(use_v, vz2, wz2)
            for s2 in (1.0, -1.0):
                big = s2 * np.sqrt(np.maximum(big2, 0.0))
                small = np.where(big != 0.0, p_const / np.where(big != 0.0, big, 1.0), 0.0)
                vz = np.where(use_v, big, small)
                wz = np.where(use_v, small, big)
                v = np.stack([k1, vy, vz], axis=-1)
                w = np.stack([wx, k2, wz], axis=-1)
                u = np.cross(v, w)
                rots.append(np.stack([u, v, w], axis=-1))
                real.append((disc >= -1e-12) & (vz2 >= -1e-9) & (wz2 >= -1e-9))
    return np.stack(rots, axis=-3), np.stack(real, axis=-1)


def polish_rotations(rot, a, geom: Geometry | None = None, iterations: int = 4) -> np.ndarray:
    """Newton's method on SO(3) for eq. (3): rotations (..., 3, 3) that give strokes a [m].

    ``a`` must broadcast against ``rot.shape[:-1]`` (e.g. (N, 1, 3) for rotations (N, 8, 3, 3)).
    """
    g = _geom(geom)
    a = np.asarray(a, dtype=float)
    rot = np.array(rot, dtype=float)
    for _ in range(iterations):
        # re-orthonormalise (SVD) so that rounding of the closed form does not accumulate
        uu, _, vt = np.linalg.svd(rot)
        rot = uu @ vt
        res = strokes_from_rotation(rot, g) - a
        jac = base_geometric_jacobian(rot, g)              # d a / d omega (base)
        jt = np.swapaxes(jac, -1, -2)
        lhs = jt @ jac + 1e-18 * _EYE
        delta = -np.linalg.solve(lhs, (jt @ res[..., None]))[..., 0]
        rot = rotation_exp(delta) @ rot
    return rot


def _unique_rotations(rots: np.ndarray, tol: float = 1e-7) -> list[np.ndarray]:
    out: list[np.ndarray] = []
    for r in rots:
        if all(np.abs(r - o).max() > tol for o in out):
            out.append(r)
    return out


def dpk_rotations(a, geom: Geometry | None = None) -> list[np.ndarray]:
    """Every real solution O_P R of the direct kinematics for strokes a [m] (at most 8)."""
    g = _geom(geom)
    a = as_vector3(a, 'strokes a')
    cand, real = dpk_branch_rotations(a, g)
    cand = cand[real]
    if cand.shape[0] == 0:
        return []
    pol = polish_rotations(cand, a, g)
    res = np.abs(strokes_from_rotation(pol, g) - a).max(axis=-1)
    return _unique_rotations(pol[res < 1e-9])


def dpk_all(a, geom: Geometry | None = None) -> np.ndarray:
    """Every real DPK solution phi (k, 3) [rad], k <= 8: feasible first, then nearest home.

    Raises ValueError when ``a`` is not 3 finite numbers.  Strokes outside the limits still
    get their (infeasible) solutions; :func:`dpk` is the checked entry point.
    """
    g = _geom(geom)
    fast = _compiled_limits(g)
    if fast is not None:
        from . import _fastdyn
        phis, real, feasible, angle = _fastdyn.dpk_all(as_vector3(a, 'strokes a'), fast, 3)
        order = np.lexsort((angle[real], ~feasible[real]))
        return phis[real][order]
    rots = dpk_rotations(a, g)
    if not rots:
        return np.zeros((0, 3))
    key = [(bool(rotation_violations(r, g)), float(rotation_angle(r))) for r in rots]
    order = sorted(range(len(rots)), key=lambda i: key[i])
    return np.array([cardan_angles(user_rotation(rots[i], g)) for i in order])


def dpk_solutions(a, geom: Geometry | None = None) -> list[tuple[np.ndarray, list[str]]]:
    """Every real DPK solution with the limits it violates: [(phi, reasons)], feasible first."""
    g = _geom(geom)
    a = as_vector3(a, 'strokes a')
    strokes_bad = stroke_violations(a, g)
    return [(phi, strokes_bad + rotation_violations(base_rotation(phi, g), g))
            for phi in dpk_all(a, g)]


def dpk_newton(a, phi0, geom: Geometry | None = None, max_iter: int = 8):
    """Warm-started Newton on eq. (3) in phi: returns (phi, converged). a [m], phi0 [rad]."""
    g = _geom(geom)
    phi = np.array(phi0, dtype=float)
    for _ in range(max_iter):
        res = ipk(phi, g) - a
        if np.abs(res).max() < STROKE_TOL:
            return phi, True
        jac = analytic_jacobian(phi, g)
        try:
            phi = phi - np.linalg.solve(jac, res)
        except np.linalg.LinAlgError:
            return phi, False
        if not np.all(np.isfinite(phi)):
            return phi, False
    return phi, bool(np.abs(ipk(phi, g) - a).max() < STROKE_TOL)


_LIMITS_CACHE: dict = {}


def _compiled_limits(geom: Geometry):
    """Packed limits for the compiled tracking path, or None without numba."""
    key = id(geom)
    if key not in _LIMITS_CACHE:
        try:
            from . import _fastdyn
        except ImportError:                                    # pragma: no cover
            _LIMITS_CACHE[key] = (geom, None)
        else:
            _LIMITS_CACHE[key] = (geom, _fastdyn.pack_limits(geom) if _fastdyn.AVAILABLE
                                  else None)
    return _LIMITS_CACHE[key][1]


def dpk(a, hint=None, geom: Geometry | None = None, max_step: float = 0.2) -> np.ndarray:
    """Direct position kinematics: the feasible branch nearest ``hint`` (home when None).

    a: strokes [m]; hint: user-frame angles [rad] of the previous solution.  With a hint,
    a warm-started Newton (2-3 iterations in tracking use) is tried first; the full closed
    form is used when it fails to converge, moves more than ``max_step`` [rad] (a possible
    branch jump) or lands outside the workspace.  Raises WorkspaceError naming the limit
    when the strokes are out of range or no feasible branch exists.
    """
    g = _geom(geom)
    arr = np.asarray(a, dtype=float) if not isinstance(a, str) else None
    if arr is not None and arr.shape == (3,) and g.a_lo <= arr[0] <= g.a_hi \
            and g.a_lo <= arr[1] <= g.a_hi and g.a_lo <= arr[2] <= g.a_hi:
        a = arr               # within both stroke and prismatic limits (NaN fails the test)
    else:
        a = check_strokes(a, g)                   # raises with the limit named
    if hint is not None:
        hint = np.asarray(hint, dtype=float)
        if hint.shape != (3,) or not np.all(np.isfinite(hint)):
            hint = as_vector3(hint, 'hint')
        fast = _compiled_limits(g)
        if fast is not None:
            from . import _fastdyn
            phi, ok, feasible = _fastdyn.dpk_track(a, hint, fast, 8, STROKE_TOL)
            ok = ok and feasible
        else:
            phi, ok = dpk_newton(a, hint, g)
            ok = ok and not rotation_violations(base_rotation(phi, g), g)
        if ok and np.abs(phi - hint).max() <= max_step:
            return phi
    fast = _compiled_limits(g)
    if fast is not None:
        from . import _fastdyn
        phis, real, ok, _ = _fastdyn.dpk_all(a, fast, 3)
        feasible = list(phis[real & ok])
    else:
        feasible = [phi for phi, bad in dpk_solutions(a, g) if not bad]
    if not feasible:
        sols = dpk_solutions(a, g)
        if not sols:
            raise WorkspaceError(f'strokes {np.round(a * 1e3, 3).tolist()} mm have no real '
                                 'direct-kinematics solution')
        raise WorkspaceError(f'no feasible branch for strokes {np.round(a * 1e3, 3).tolist()} '
                             'mm: ' + ' | '.join('; '.join(bad) for _, bad in sols[:2]))
    r_hint = _EYE if hint is None else base_rotation(hint, g)
    dist = [float(rotation_angle(base_rotation(p, g) @ r_hint.T)) for p in feasible]
    return feasible[int(np.argmin(dist))]
