"""Dynamic identification of the SPM: regressor, base parameters, weighted least squares.

The inverse dynamics of eq. (13) with the friction of the plant,

    f = J_A^-T (M(phi) phi_ddot + c(phi, phi_dot) + G(phi)) + b a_dot + F_c tanh(a_dot / v_eps),

is linear in the *standard parameters* of :data:`STANDARD` (the inverse dynamic identification
model, IDIM, of Gautier and Khalil; Briot and Gautier for parallel robots):
``f = W(phi, phi_dot, phi_ddot) theta``.  The regressor W comes from the core model itself
(:func:`spm_control.dynamics.inverse_dynamics_many`): each column is the inverse dynamics of a
mass vector holding one standard parameter (a CoG offset r enters the core model as
m, m r, m r^2: three evaluations at r = 0, +1, -1 give the three columns exactly).  One
source: the plant integrates the same kernels.  Linearity is checked by
``test_identification.py`` (W theta(robot) equals the core model's thrust).

Not every standard parameter acts on its own: the slider and link 1 translate together (their
masses only as a sum), the U-joint end of link 2 moves with the platform, so its mass joins
the platform's inertia and first moment.  :func:`base_parameters` finds the independent
combinations numerically (QR of W on random states, Gautier 1990), in the order of
:data:`STANDARD`: a column that earlier ones explain is regrouped into them.

:func:`estimate` is IDIM-WLS: ordinary least squares, then every actuator's rows weighted by
the inverse of its residual standard deviation, with the covariance of the estimate
sigma^2 (W^T W)^-1.  :func:`fit_overlay` turns base parameters into the keys of
``config/robot.yaml`` (what is not identifiable is kept at its nominal value).
ROS-free: numpy and scipy.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.linalg

from .config import RobotModel, default_robot
from .dynamics import _GRAV, _IL, _IO, _L2, _M1, _M2, _MP, _MS, _R1, _RP0, _SIZE
from .dynamics import RigidBodyModel, inverse_dynamics_many, mass_vector
from .kinematics import geometry_vector

#: the standard parameters: name, unit, meaning (base frame for the platform's vectors)
STANDARD = (
    ('fv1', 'N s/m', 'viscous friction of actuator 1'),
    ('fv2', 'N s/m', 'viscous friction of actuator 2'),
    ('fv3', 'N s/m', 'viscous friction of actuator 3'),
    ('fc1', 'N', 'Coulomb friction of actuator 1'),
    ('fc2', 'N', 'Coulomb friction of actuator 2'),
    ('fc3', 'N', 'Coulomb friction of actuator 3'),
    ('IOxx', 'kg m^2', 'platform inertia about O, xx (base frame)'),
    ('IOxy', 'kg m^2', 'platform inertia about O, xy'),
    ('IOxz', 'kg m^2', 'platform inertia about O, xz'),
    ('IOyy', 'kg m^2', 'platform inertia about O, yy'),
    ('IOyz', 'kg m^2', 'platform inertia about O, yz'),
    ('IOzz', 'kg m^2', 'platform inertia about O, zz'),
    ('MXp', 'kg m', 'platform first moment m_p r_p, x (base frame)'),
    ('MYp', 'kg m', 'platform first moment m_p r_p, y'),
    ('MZp', 'kg m', 'platform first moment m_p r_p, z'),
    ('ms', 'kg', 'slider mass'),
    ('m1r1', 'kg m', 'link-1 first moment m_1 r_1'),
    ('IL', 'kg m^2', 'link 1 + link 2 inertia about their CoGs (axis e_i)'),
    ('m2l2', 'kg m', 'link-2 first moment m_2 l_2'),
    ('m1', 'kg', 'link-1 mass'),
    ('m1r1sq', 'kg m^2', 'm_1 r_1^2'),
    ('m2', 'kg', 'link-2 mass'),
    ('m2l2sq', 'kg m^2', 'm_2 l_2^2'),
)
NAMES = tuple(s[0] for s in STANDARD)
N_FRICTION = 6
_IO_ENTRIES = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


class IdentificationError(ValueError):
    """The data cannot give an estimate (rank deficient, NaN, too short)."""


class NotFinite(IdentificationError):
    """The data hold NaN or inf."""


class TooShort(IdentificationError):
    """Too few usable samples (a bag too short, or cut by its gaps into pieces too short)."""


class Inconsistent(IdentificationError):
    """The estimate is physically impossible beyond its uncertainty."""


def standard_parameters(robot: RobotModel) -> np.ndarray:
    """Return the standard parameter vector theta (:data:`STANDARD`) of a robot model."""
    mv = mass_vector(robot)
    io = mv[_IO:_IO + 9].reshape(3, 3)
    fr = robot.friction
    r1, l2, m1, m2 = mv[_R1], mv[_L2], mv[_M1], mv[_M2]
    return np.array([fr.viscous] * 3 + [fr.coulomb] * 3
                    + [io[i, j] for i, j in _IO_ENTRIES]
                    + list(mv[_MP] * mv[_RP0:_RP0 + 3])
                    + [mv[_MS], m1 * r1, mv[_IL], m2 * l2, m1, m1 * r1 ** 2, m2, m2 * l2 ** 2])


def _unit_mass_vectors(gravity: np.ndarray) -> list:
    """Return the mass vectors whose inverse dynamics give W's rigid-body columns."""
    def mv(**set_):
        v = np.zeros(_SIZE)
        v[_GRAV:_GRAV + 3] = gravity
        for k, val in set_.items():
            idx, x = val
            v[idx] = x
        return v
    out = {}
    for n, (i, j) in zip(NAMES[6:12], _IO_ENTRIES):
        v = mv()
        v[_IO + 3 * i + j] = v[_IO + 3 * j + i] = 1.0
        out[n] = [(1.0, v)]
    for n, k in zip(('MXp', 'MYp', 'MZp'), range(3)):
        v = mv(mp=(_MP, 1.0))
        v[_RP0 + k] = 1.0
        out[n] = [(1.0, v)]
    out['ms'] = [(1.0, mv(m=(_MS, 1.0)))]
    out['IL'] = [(1.0, mv(i=(_IL, 1.0)))]
    for m, r, mname, fm, sq in ((_M1, _R1, 'm1', 'm1r1', 'm1r1sq'),
                                (_M2, _L2, 'm2', 'm2l2', 'm2l2sq')):
        zero, plus, minus = (mv(m=(m, 1.0), r=(r, x)) for x in (0.0, 1.0, -1.0))
        out[mname] = [(1.0, zero)]
        out[fm] = [(0.5, plus), (-0.5, minus)]                      # odd part: m r
        out[sq] = [(0.5, plus), (0.5, minus), (-1.0, zero)]         # even part: m r^2
    return out


def regressor(phi, phi_dot, phi_ddot, robot: RobotModel | None = None) -> np.ndarray:
    """Regressor W (3 n, P) of the thrusts [N] at n states, rows actuator-major per sample.

    ``f[k] = W[3k:3k+3] @ theta``; the friction is that of the plant (tanh with the robot's
    ``coulomb_velocity``).  Geometry and gravity from ``robot`` (default robot.yaml).
    """
    robot = default_robot() if robot is None else robot
    phi, phi_dot, phi_ddot = (np.ascontiguousarray(x, dtype=float).reshape(-1, 3)
                              for x in (phi, phi_dot, phi_ddot))
    n = phi.shape[0]
    gv = geometry_vector(robot.geometry)
    gravity = robot.masses.gravity * robot.geometry.user_frame[:, 2]
    units = _unit_mass_vectors(gravity)
    w = np.zeros((n, 3, len(NAMES)))
    ja = None
    for col, name in enumerate(NAMES[6:], start=6):
        tau = 0.0
        for coef, mv in units[name]:
            t, ja = inverse_dynamics_many(phi, phi_dot, phi_ddot, gv, mv)
            tau = tau + coef * t
        w[:, :, col] = tau
    if ja is None:
        ja = inverse_dynamics_many(phi, phi_dot, phi_ddot, gv, np.zeros(_SIZE))[1]
    # f = J_A^-T tau: solve J_A^T f = tau for every column at once
    w[:, :, 6:] = np.linalg.solve(np.transpose(ja, (0, 2, 1)), w[:, :, 6:])
    a_dot = np.einsum('kij,kj->ki', ja, phi_dot)
    eps = robot.friction.coulomb_velocity
    for i in range(3):
        w[:, i, i] = a_dot[:, i]
        w[:, i, 3 + i] = np.tanh(a_dot[:, i] / eps)
    return w.reshape(3 * n, len(NAMES))


def model_thrust(phi, phi_dot, phi_ddot, robot: RobotModel | None = None) -> np.ndarray:
    """Thrusts (3 n,) [N] of ``robot`` at n states, eq. (13) + friction: W theta in one pass.

    The same inverse dynamics as :func:`regressor` times :func:`standard_parameters`, with the
    robot's own mass vector (one kernel call instead of one per standard parameter).
    """
    model = RigidBodyModel(default_robot() if robot is None else robot)
    phi, phi_dot, phi_ddot = (np.ascontiguousarray(x, dtype=float).reshape(-1, 3)
                              for x in (phi, phi_dot, phi_ddot))
    tau, ja = inverse_dynamics_many(phi, phi_dot, phi_ddot, model.gv, model.mv)
    f = np.linalg.solve(np.transpose(ja, (0, 2, 1)), tau[:, :, None])[:, :, 0]
    a_dot = np.einsum('kij,kj->ki', ja, phi_dot)
    f += np.array([model.friction_thrust(v) for v in a_dot])
    return f.reshape(-1)


@dataclasses.dataclass(frozen=True)
class BaseParameters:
    """Independent combinations: base = K @ theta; ``independent`` the columns kept."""

    independent: tuple          # indices into STANDARD
    matrix: np.ndarray          # K (b, P)
    names: tuple                # readable combinations, e.g. 'ms + 1 m1'
    unidentifiable: tuple       # standard parameters that appear in no base parameter

    def __len__(self) -> int:
        return len(self.independent)

    def columns(self, w: np.ndarray) -> np.ndarray:
        """Return the base regressor: the independent columns of W (W theta = W_b (K theta))."""
        return w[:, list(self.independent)]


def _qr_base(w: np.ndarray, tol: float):
    """Column selection in order (QR without pivoting) and the regrouping coefficients."""
    scale = np.linalg.norm(w, axis=0)
    ws = w / np.where(scale > 0.0, scale, 1.0)
    r = np.linalg.qr(ws, mode='r')
    diag = np.abs(np.diag(r))
    keep = [j for j in range(w.shape[1]) if scale[j] > 0.0 and diag[j] > tol]
    drop = [j for j in range(w.shape[1]) if j not in keep]
    # regroup: W[:, drop] = W[:, keep] @ beta (exactly, up to round-off)
    beta = (np.linalg.lstsq(w[:, keep], w[:, drop], rcond=None)[0] if drop
            else np.zeros((len(keep), 0)))
    k = np.zeros((len(keep), w.shape[1]))
    for a, j in enumerate(keep):
        k[a, j] = 1.0
    for b, j in enumerate(drop):
        k[:, j] = beta[:, b]
    k[np.abs(k) < 1e-9] = 0.0
    return keep, k


def base_parameters(robot: RobotModel | None = None, samples: int = 400, seed: int = 0,
                    tol: float = 1e-8) -> BaseParameters:
    """Find the base parameters of the robot's geometry, from W on random states (Gautier 1990).

    States: orientations uniform within +-15 deg per Cardan angle, rates and accelerations
    uniform in +-1 rad/s, +-10 rad/s^2 (the structure, not the data, decides the rank).
    """
    rng = np.random.default_rng(seed)
    phi = rng.uniform(-0.26, 0.26, (samples, 3))
    w = regressor(phi, rng.uniform(-1, 1, (samples, 3)), rng.uniform(-10, 10, (samples, 3)),
                  robot)
    keep, k = _qr_base(w, tol)
    names = []
    for a, j in enumerate(keep):
        terms = [NAMES[j]] + [f'{k[a, c]:+.6g} {NAMES[c]}' for c in range(len(NAMES))
                              if c != j and k[a, c] != 0.0]
        names.append(' '.join(terms))
    used = np.any(k != 0.0, axis=0)
    return BaseParameters(tuple(keep), k, tuple(names),
                          tuple(NAMES[j] for j in range(len(NAMES)) if not used[j]))


@dataclasses.dataclass
class Estimate:
    """IDIM-WLS result: base parameters with standard deviations, residuals, conditioning."""

    base: BaseParameters
    value: np.ndarray           # (b,)
    std: np.ndarray             # (b,)
    covariance: np.ndarray
    sigma: np.ndarray           # residual std per actuator [N]
    residual_rms: float         # [N], unweighted
    condition: float            # of the weighted, column-scaled regressor
    samples: int
    fixed: tuple = ()           # base parameters held at a given value (std 0), by index

    @property
    def relative_std(self) -> np.ndarray:
        """Return std / |value| (inf where the value is 0)."""
        with np.errstate(divide='ignore'):
            return self.std / np.abs(self.value)

    def predict(self, w: np.ndarray) -> np.ndarray:
        """Thrusts [N] the estimate predicts from a regressor of :func:`regressor`."""
        return self.base.columns(w) @ self.value


class RankDeficient(IdentificationError):
    """The excitation leaves base parameters unseen (``unseen`` names them)."""

    def __init__(self, unseen):
        self.unseen = tuple(unseen)
        super().__init__('too little excitation: the data do not determine '
                         + ', '.join(self.unseen))


def estimate(w: np.ndarray, f: np.ndarray, base: BaseParameters,
             rank_tol: float = 1e-6, fixed: dict | None = None) -> Estimate:
    """IDIM-WLS: W (3n, P) and thrusts f (3n,) [N] -> base parameters with std.

    Rows are weighted by 1/sigma_i of their actuator (sigma_i from an OLS residual); the
    covariance is (W_b^T Sigma^-1 W_b)^-1 scaled by the weighted residual variance.
    ``fixed`` {base index: value}: those are not estimated (their thrust is taken off f).
    RankDeficient names the base parameters the data cannot see; NaN is refused.
    """
    w, f = np.asarray(w, dtype=float), np.asarray(f, dtype=float).reshape(-1)
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(f))):
        raise NotFinite('the data hold NaN or inf: nothing estimated')
    fixed = dict(fixed or {})
    if fixed:
        wall = base.columns(w)
        free = [j for j in range(len(base)) if j not in fixed]
        f = f - wall[:, list(fixed)] @ np.array(list(fixed.values()))
        sub = BaseParameters(tuple(base.independent[j] for j in free), base.matrix[free],
                             tuple(base.names[j] for j in free), base.unidentifiable)
        est = estimate(w, f, sub, rank_tol)
        value, std = np.empty(len(base)), np.zeros(len(base))
        cov = np.zeros((len(base), len(base)))
        value[free], std[free] = est.value, est.std
        cov[np.ix_(free, free)] = est.covariance
        for j, v in fixed.items():
            value[j] = v
        f_all = f + wall[:, list(fixed)] @ np.array(list(fixed.values()))
        res = f_all - wall @ value
        return Estimate(base, value, std, cov, est.sigma, float(np.sqrt(np.mean(res ** 2))),
                        est.condition, est.samples, tuple(sorted(fixed)))
    wb = base.columns(w)
    nb = wb.shape[1]
    if wb.shape[0] < 2 * nb:
        raise TooShort(f'{wb.shape[0]} equations for {nb} base parameters: too few')
    scale = np.linalg.norm(wb, axis=0)
    s = np.linalg.svd(wb / np.where(scale > 0, scale, 1.0), compute_uv=False)
    if scale.min() == 0.0 or s[-1] < rank_tol * s[0]:
        raise RankDeficient(undetermined(wb, base.names, rank_tol))
    theta = np.linalg.lstsq(wb, f, rcond=None)[0]
    res = (f - wb @ theta).reshape(-1, 3)
    sigma = np.sqrt(np.sum(res ** 2, axis=0) / max(res.shape[0] - nb / 3.0, 1.0))
    sigma = np.where(sigma > 0.0, sigma, 1e-12)
    wt = np.tile(1.0 / sigma, wb.shape[0] // 3)
    ww, fw = wb * wt[:, None], f * wt
    theta = np.linalg.lstsq(ww, fw, rcond=None)[0]
    rw = fw - ww @ theta
    var = float(rw @ rw) / (len(fw) - nb)
    cov = var * np.linalg.inv(ww.T @ ww)
    sc = np.linalg.norm(ww, axis=0)
    cond = float(np.linalg.cond(ww / sc))
    res = (f - wb @ theta)
    return Estimate(base, theta, np.sqrt(np.diag(cov)), cov, sigma,
                    float(np.sqrt(np.mean(res ** 2))), cond, len(f) // 3)


def undetermined(wb: np.ndarray, names, rank_tol: float = 1e-6) -> list[str]:
    """Return every parameter the columns wb (rows, b) leave undetermined, in order.

    A parameter is undetermined when its column is zero or when it takes part in a
    combination the data cannot see: a right singular vector of the column-scaled wb whose
    singular value is below ``rank_tol`` x the largest (the null space) has a component on it.
    """
    scale = np.linalg.norm(wb, axis=0)
    zero = scale == 0.0
    live = np.flatnonzero(~zero)
    out = set(np.flatnonzero(zero).tolist())
    if len(live):
        _, s, vt = np.linalg.svd(wb[:, live] / scale[live], full_matrices=True)
        s = np.concatenate([s, np.zeros(len(live) - len(s))])
        null = vt[s < rank_tol * s[0]] if s[0] > 0.0 else vt
        out |= {int(live[j]) for j in np.flatnonzero(np.abs(null).max(axis=0) > 1e-3)} \
            if len(null) else set()
    return [names[j] for j in sorted(out)]


def condition_number(w: np.ndarray, base: BaseParameters) -> float:
    """Condition number of the column-scaled base regressor (the excitation's criterion)."""
    wb = base.columns(w)
    sc = np.linalg.norm(wb, axis=0)
    if np.any(sc == 0.0):
        return math.inf
    return float(np.linalg.cond(wb / sc))


# ------------------------------------------------------------------ excitation quality
#: above this condition number of the excitation (every base parameter's column, scaled,
#: weighted) a warning; robot.yaml's geometry alone keeps it near 3000-4000 on a good
#: excitation (m1r1 and m2l2 act through nearly opposite columns)
CONDITION_WARNING = 1.0e4
#: a base parameter whose relative std is below this is precisely determined
PRECISE = 0.05
#: fewer precisely determined base parameters than this: a warning (case E's excitation
#: determines 14-16 of 19, a case A bag without excitation 3, a lone 15 deg quintic 11)
MIN_PRECISE = 13


def quality(est: Estimate, condition: float | None = None) -> tuple[bool, str]:
    """Return (good, verdict) of the excitation behind an estimate.

    ``condition``: that of the excitation with every base parameter estimated (default the
    estimate's own).  Good when it is at most :data:`CONDITION_WARNING` and at least
    :data:`MIN_PRECISE` base parameters have a relative std below :data:`PRECISE`; the
    verdict says which criterion fails and names the weakly determined parameters.
    """
    condition = est.condition if condition is None else condition
    weak = [est.base.names[j] for j, r in enumerate(est.relative_std)
            if j not in est.fixed and not r < PRECISE]
    precise = len(est.value) - len(weak) - len(est.fixed)
    fails = ([f'condition number {condition:.4g} > {CONDITION_WARNING:g}']
             if not condition <= CONDITION_WARNING else []) \
        + ([f'{precise} base parameters with relative std < {PRECISE:.0%}, fewer than '
            f'{MIN_PRECISE}'] if precise < MIN_PRECISE else [])
    text = ('a poor excitation (' + '; '.join(fails) + '): the estimate is not to be trusted'
            if fails else f'a good excitation (condition number {condition:.4g} <= '
            f'{CONDITION_WARNING:g}, {precise} of {len(est.value)} base parameters with '
            f'relative std < {PRECISE:.0%})')
    if weak:
        text += f'; weakly determined (relative std >= {PRECISE:.0%}): {", ".join(weak)}'
    return not fails, text


# ------------------------------------------------------------------ physical consistency
def inconsistent(est: Estimate) -> list[int]:
    """Return the base parameters (indices) that fail :func:`consistency`'s scalar checks."""
    out = []
    for a, j in enumerate(est.base.independent):
        n = NAMES[j]
        if (n in ('fv1', 'fv2', 'fv3', 'fc1', 'fc2', 'fc3') and est.value[a] < 0.0) or \
                (n in ('ms', 'IL') and est.value[a] <= 0.0):
            out.append(a)
    return out


def consistency(est: Estimate) -> list[str]:
    """Physical checks of the base parameters; the list of what fails (empty: consistent).

    Friction >= 0, the slider + link-1 mass > 0, the link inertia > 0, the platform's inertia
    about O (with its regrouped terms) positive definite.
    """
    out = []
    idx = {NAMES[j]: a for a, j in enumerate(est.base.independent)}
    for n in ('fv1', 'fv2', 'fv3', 'fc1', 'fc2', 'fc3'):
        if n in idx and est.value[idx[n]] < 0.0:
            out.append(f'{n} = {est.value[idx[n]]:.4g} < 0')
    for n in ('ms', 'IL'):
        if n in idx and est.value[idx[n]] <= 0.0:
            out.append(f'{est.base.names[idx[n]]} = {est.value[idx[n]]:.4g} <= 0')
    io = np.zeros((3, 3))
    for n, (i, j) in zip(NAMES[6:12], _IO_ENTRIES):
        if n in idx:
            io[i, j] = io[j, i] = est.value[idx[n]]
    if np.any(io) and np.linalg.eigvalsh(io).min() <= 0.0:
        out.append(f'platform inertia about O not positive definite (eigenvalues '
                   f'{np.round(np.linalg.eigvalsh(io), 5).tolist()})')
    return out


# ------------------------------------------------------------------ robot.yaml overlay
#: robot.yaml keys the overlay fits (the rest keep their nominal values)
FITTED = ('slider_mass', 'link1_cg_radius', 'link2_cg_offset', 'link2_inertia',
          'platform_cg_distance', 'platform_inertia_x', 'platform_inertia_y',
          'platform_inertia_z', 'viscous', 'coulomb')
#: robot.yaml keys the data cannot separate from the fitted ones: kept nominal
KEPT = ('link1_mass', 'link2_mass', 'platform_mass', 'link1_inertia')


def robot_with(robot: RobotModel, keys: dict) -> RobotModel:
    """``robot`` with robot.yaml keys of :data:`FITTED` replaced (dynamics and friction)."""
    m = {k: v for k, v in keys.items() if not k.startswith('platform_inertia_')
         and k not in ('viscous', 'coulomb')}
    pi = list(robot.masses.platform_inertia)
    for i, ax in enumerate('xyz'):
        pi[i] = keys.get(f'platform_inertia_{ax}', pi[i])
    masses = dataclasses.replace(robot.masses, platform_inertia=tuple(pi), **m)
    fr = dataclasses.replace(robot.friction, **{k: keys[k] for k in ('viscous', 'coulomb')
                                                if k in keys})
    return dataclasses.replace(robot, masses=masses, friction=fr)


#: a base parameter held fixed enters the overlay's fit as a residual of this relative size:
#: tight enough to be an equality (1e-6 of its value), loose enough to leave the fit well
#: conditioned (at 1e-9 the solver ends 6-8 std short on the first moments)
HELD_TOLERANCE = 1e-6


def fit_overlay(est: Estimate, nominal: RobotModel | None = None):
    """robot.yaml keys (:data:`FITTED`) whose base parameters are nearest the estimate.

    Nearest in the estimate's own metric: the Mahalanobis distance with its covariance (the
    thrusts the overlay predicts on the data are then those of the estimate, as near as the
    keys allow), a base parameter held fixed as an equality.  Nonlinear least squares from
    the nominal values, bounded to physical values (masses, lengths, inertias, friction > 0).
    Returns (keys, the misfit of each base parameter in its std, the keys held at a bound).
    """
    from scipy.optimize import least_squares
    nominal = default_robot() if nominal is None else nominal
    x0 = np.array([_key(nominal, k) for k in FITTED])
    k_mat = est.base.matrix
    free = np.array([j for j in range(len(est.value)) if j not in est.fixed], dtype=int)
    held = np.array(est.fixed, dtype=int)
    # r^T C^-1 r = |L^-1 r|^2 with C = L L^T: whitening by the covariance's Cholesky factor
    chol = np.linalg.cholesky(est.covariance[np.ix_(free, free)])
    tight = 1.0 / (HELD_TOLERANCE * np.maximum(np.abs(est.value[held]), 1e-12))

    def distance(x):
        r = k_mat @ standard_parameters(robot_with(nominal, dict(zip(FITTED, x)))) - est.value
        return np.concatenate([scipy.linalg.solve_triangular(chol, r[free], lower=True),
                               r[held] * tight])
    lo = np.full(len(x0), 1e-9)
    sol = least_squares(distance, np.maximum(x0, 1e-6), bounds=(lo, np.inf), x_scale=x0,
                        xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=2000)
    at_bound = [k for k, v in zip(FITTED, sol.x) if v <= 1e-8]
    th = standard_parameters(robot_with(nominal, dict(zip(FITTED, sol.x))))
    std = np.maximum(est.std, 1e-9 * np.maximum(np.abs(est.value), 1e-12))
    return dict(zip(FITTED, (float(v) for v in sol.x))), (k_mat @ th - est.value) / std, at_bound


def _key(robot: RobotModel, name: str) -> float:
    if name in ('viscous', 'coulomb'):
        return float(getattr(robot.friction, name))
    if name.startswith('platform_inertia_'):
        return float(robot.masses.platform_inertia['xyz'.index(name[-1])])
    return float(getattr(robot.masses, name))


def overlay_text(keys: dict, nominal: RobotModel, header: str) -> str:
    """identified.yaml: robot.yaml's ``dynamics`` and ``friction`` keys, commented."""
    def num(x):                         # a YAML float: 1e-09 would read as a string
        text = repr(float(f'{x:.8g}'))
        mant, _, exp = text.partition('e')
        return (mant if '.' in mant else mant + '.0') + ('e' + exp if exp else '')
    m = nominal.masses
    lines = [f'# {line}' if line else '#' for line in header.splitlines()]
    lines += ['dynamics:']
    for k in KEPT:
        lines.append(f'  {k}: {num(getattr(m, k))}    # kept (nominal): not separable from '
                     'the fitted keys')
    comments = {
        'slider_mass': 'fitted: the sum slider + link 1 is identified, link1_mass kept',
        'link1_cg_radius': 'fitted: m_1 r_1 identified, link1_mass kept',
        'link2_cg_offset': 'fitted: m_2 l_2 identified, link2_mass kept',
        'link2_inertia': 'fitted: I_1 + I_2 + m_1 r_1^2 + m_2 l_2^2 identified, '
                         'link1_inertia kept',
        'platform_cg_distance': 'fitted: m_p r_p (+ link 2) identified, platform_mass kept',
    }
    for k in FITTED[:5]:
        lines.append(f'  {k}: {num(keys[k])}    # {comments[k]}')
    pi = [num(keys[f'platform_inertia_{a}']) for a in 'xyz']
    lines.append(f'  platform_inertia: [{", ".join(pi)}]    # fitted: the inertia about O '
                 '(+ link 2, platform mass x CoG^2) identified')
    lines += ['friction:',
              f'  viscous: {num(keys["viscous"])}    # fitted: mean of the three actuators',
              f'  coulomb: {num(keys["coulomb"])}    # fitted: mean of the three actuators',
              f'  coulomb_velocity: {num(nominal.friction.coulomb_velocity)}    # kept '
              '(nominal): the tanh smoothing is a model choice']
    return '\n'.join(lines) + '\n'


# ------------------------------------------------------------------ the time axis
#: a step this many nominal steps long or longer between two stamps is a gap
GAP_STEPS = 1.5
#: a grid point this far [in steps] from every recorded stamp has no state of its own
STAMP_TOLERANCE = 0.25


@dataclasses.dataclass(frozen=True)
class GridSegment:
    """A stretch of a bag on an even time grid.

    t (m,) [s], strokes a (m, 3) [m], effort (m, 3) [N], and ``filled`` (m,): the grid points
    no recorded state is at (interpolated).
    """

    t: np.ndarray
    a: np.ndarray
    effort: np.ndarray
    filled: np.ndarray


@dataclasses.dataclass(frozen=True)
class TimeAxis:
    """What :func:`even_grid` found in a bag's stamps and did with them."""

    states: int                 # recorded states
    step: float                 # the grid's step [s] (the median of the stamps' steps)
    duplicates: int             # states with a stamp seen before: dropped
    gaps: int                   # steps longer than GAP_STEPS x step
    longest_gap: float          # [s], the longest step between two stamps
    interpolated: int           # grid points filled inside gaps up to max_gap
    splits: int                 # gaps longer than max_gap: the bag is cut there
    dropped: int                # recorded states in pieces shorter than min_length: unused
    segments: int               # pieces used

    def merge(self, other: 'TimeAxis') -> 'TimeAxis':
        """Return the sums of two bags' counts (step and longest gap: the larger)."""
        return TimeAxis(self.states + other.states, max(self.step, other.step),
                        self.duplicates + other.duplicates, self.gaps + other.gaps,
                        max(self.longest_gap, other.longest_gap),
                        self.interpolated + other.interpolated, self.splits + other.splits,
                        self.dropped + other.dropped, self.segments + other.segments)


def held_effort(t: np.ndarray, effort: np.ndarray, grid: np.ndarray, step: float) -> np.ndarray:
    """Return the effort [N] held over each grid step (grid[j] - step, grid[j]].

    A joint_states effort is the thrust applied over the step that ended at its stamp; a
    plant that falls behind the wall clock takes several steps with one command and publishes
    the last: the effort after a gap was held over the whole gap.  So each grid point takes
    the effort of the first state stamped at it or after it.
    """
    k = np.searchsorted(t, grid - STAMP_TOLERANCE * step, side='left')
    return effort[np.minimum(k, len(t) - 1)]


def even_grid(t, a, effort, max_gap: float = 0.05, min_length: float = 1.0,
              step: float | None = None):
    """Put a bag's states on an even time grid: ([GridSegment], TimeAxis).

    Stamps t (n,) [s] in any order (sorted here; a re-sent stamp counted once), strokes a
    (n, 3) [m], efforts (n, 3) [N].  The grid step is the median step of the stamps.  A gap up
    to ``max_gap`` [s] is filled: strokes by a cubic spline through the recorded states (on
    their true stamps), efforts by :func:`held_effort`; a longer gap cuts the bag into pieces
    (a filter must not run across it), and a piece shorter than ``min_length`` [s] is
    dropped.  Stamps off the grid (jitter) are resampled by the same spline.
    """
    from scipy.interpolate import CubicSpline
    t = np.asarray(t, dtype=float).reshape(-1)
    a = np.asarray(a, dtype=float).reshape(len(t), 3)
    effort = np.asarray(effort, dtype=float).reshape(len(t), 3)
    n = len(t)
    if n < 4:
        raise TooShort(f'{n} states: too few to put on a time grid')
    order = np.argsort(t, kind='stable')
    t, a, effort = t[order], a[order], effort[order]
    keep = np.concatenate([[True], np.diff(t) > 0.0])
    t, a, effort = t[keep], a[keep], effort[keep]
    duplicates = n - len(t)
    dt = np.diff(t)
    step = float(np.median(dt)) if step is None else float(step)
    if not step > 0.0:
        raise TooShort('the stamps do not advance: no time axis')
    gap = dt > GAP_STEPS * step
    cuts = np.flatnonzero(dt > max_gap) + 1
    segments, filled_total, dropped = [], 0, 0
    for lo, hi in zip(np.concatenate([[0], cuts]), np.concatenate([cuts, [len(t)]])):
        ts, as_, es = t[lo:hi], a[lo:hi], effort[lo:hi]
        if ts[-1] - ts[0] < min_length or len(ts) < 4:
            dropped += len(ts)
            continue
        m = int(round((ts[-1] - ts[0]) / step)) + 1
        grid = ts[0] + step * np.arange(m)
        near = np.searchsorted(ts, grid)
        dist = np.minimum(np.abs(ts[np.minimum(near, len(ts) - 1)] - grid),
                          np.abs(ts[np.maximum(near - 1, 0)] - grid))
        filled = dist > STAMP_TOLERANCE * step
        on_stamp = np.all(np.abs(ts - (ts[0] + step * np.round((ts - ts[0]) / step)))
                          <= 1e-9 * max(1.0, abs(ts[-1])))
        if on_stamp:                    # the recorded states as they are, the gaps filled
            idx = np.round((ts - ts[0]) / step).astype(int)
            a_grid = np.empty((m, 3))
            a_grid[idx] = as_
            if filled.any():
                a_grid[filled] = CubicSpline(ts, as_, axis=0)(grid[filled])
        else:
            a_grid = CubicSpline(ts, as_, axis=0)(grid)
        segments.append(GridSegment(grid, a_grid, held_effort(ts, es, grid, step), filled))
        filled_total += int(filled.sum())
    longest = float(dt.max()) if len(dt) else 0.0
    return segments, TimeAxis(n, step, duplicates, int(gap.sum()), longest, filled_total,
                              len(cuts), dropped, len(segments))


def _even_step(t: np.ndarray) -> float:
    """Return the step [s] of an even time axis; ValueError when it is not even."""
    t = np.asarray(t, dtype=float)
    dt = np.diff(t)
    step = float(np.median(dt)) if len(dt) else 0.0
    if not step > 0.0 or np.abs(dt - step).max() > 1e-6 * step + 1e-12:
        raise ValueError(
            f'stamps not evenly spaced (steps {dt.min() if len(dt) else 0:.6g} to '
            f'{dt.max() if len(dt) else 0:.6g} s): put them on a grid first (even_grid)')
    return step


# ------------------------------------------------------------------ signals -> regressor
def derivatives(t: np.ndarray, phi: np.ndarray, cutoff: float, order: int = 4):
    """Zero-phase low-pass of phi (Butterworth, filtfilt) and its first two derivatives.

    t [s] an even time axis (:func:`even_grid`; ValueError otherwise); cutoff [Hz].
    Central differences of the filtered signal on t.  Returns (phi_f, phi_dot, phi_ddot).
    """
    pf = lowpass(t, phi, cutoff, order)
    v = np.gradient(pf, t, axis=0)
    return pf, v, np.gradient(v, t, axis=0)


def lowpass(t: np.ndarray, x: np.ndarray, cutoff: float, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth low-pass [cutoff Hz] of x sampled on the even time axis t."""
    from scipy.signal import butter, filtfilt
    b, a = butter(order, cutoff * 2.0 * _even_step(t))
    return filtfilt(b, a, x, axis=0)
