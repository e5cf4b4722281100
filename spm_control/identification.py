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
from .dynamics import inverse_dynamics_many, mass_vector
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
        raise IdentificationError(f'{wb.shape[0]} equations for {nb} base parameters: too few')
    scale = np.linalg.norm(wb, axis=0)
    s = np.linalg.svd(wb / np.where(scale > 0, scale, 1.0), compute_uv=False)
    if scale.min() == 0.0 or s[-1] < rank_tol * s[0]:
        # which base parameters: those whose columns the others explain
        ws = wb / np.where(scale > 0, scale, 1.0)
        rr = np.abs(np.diag(np.linalg.qr(ws, mode='r')))
        unseen = [base.names[j] for j in range(nb) if scale[j] == 0.0 or rr[j] < rank_tol]
        raise RankDeficient(unseen or [base.names[int(np.argmin(rr))]])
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


def condition_number(w: np.ndarray, base: BaseParameters) -> float:
    """Condition number of the column-scaled base regressor (the excitation's criterion)."""
    wb = base.columns(w)
    sc = np.linalg.norm(wb, axis=0)
    if np.any(sc == 0.0):
        return math.inf
    return float(np.linalg.cond(wb / sc))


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
    tight = 1.0 / (1e-9 * np.maximum(np.abs(est.value[held]), 1e-12))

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


# ------------------------------------------------------------------ signals -> regressor
def derivatives(t: np.ndarray, phi: np.ndarray, cutoff: float, order: int = 4):
    """Zero-phase low-pass of phi (Butterworth, filtfilt) and its first two derivatives.

    t [s] evenly sampled; cutoff [Hz].  Central differences of the filtered signal.
    Returns (phi_f, phi_dot, phi_ddot).
    """
    from scipy.signal import butter, filtfilt
    dt = float(np.median(np.diff(t)))
    b, a = butter(order, cutoff * 2.0 * dt)
    pf = filtfilt(b, a, phi, axis=0)
    v = np.gradient(pf, dt, axis=0)
    return pf, v, np.gradient(v, dt, axis=0)


def lowpass(t: np.ndarray, x: np.ndarray, cutoff: float, order: int = 4) -> np.ndarray:
    """Apply the zero-phase low-pass of :func:`derivatives` applied to x (parallel filtering)."""
    from scipy.signal import butter, filtfilt
    dt = float(np.median(np.diff(t)))
    b, a = butter(order, cutoff * 2.0 * dt)
    return filtfilt(b, a, x, axis=0)
