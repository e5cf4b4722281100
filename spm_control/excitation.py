"""Excitation trajectories for identification: a finite Fourier series per Cardan angle.

Swevers et al. (1997): each user-frame Cardan angle follows

    phi_k(t) = c_k + sum_{l=1..H} a_kl sin(l w t) + b_kl cos(l w t),   w = 2 pi / T,

periodic with period T.  It starts and ends (after whole periods) at rest at home:
phi(0) = 0 (c_k = -sum_l b_kl), phi_dot(0) = 0 (sum_l l a_kl = 0) and phi_ddot(0) = 0
(sum_l l^2 b_kl = 0), so a reference that holds home before it and after it never jumps.
:func:`design` draws seeded candidates in the subspace of these constraints, scales each to
the largest amplitude that stays inside the workspace (a margin from every hard stop, below
the singularity threshold of J_A) and within a fraction of the thrust limit (nominal model
with friction), and keeps the one whose base regressor is best conditioned.
ROS-free: numpy only (and the core model).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from .config import RobotModel, default_robot
from . import identification as idn
from .kinematics import geometry_vector, stop_margins, strokes_and_jacobian


@dataclasses.dataclass(frozen=True)
class Excitation:
    """Fourier coefficients a, b (3, H) [rad] with period T [s], repeated ``periods`` times."""

    period: float
    a: np.ndarray
    b: np.ndarray
    periods: int = 1
    condition: float = math.nan        # of the base regressor along it (nominal model)
    seed: int = 0

    @property
    def duration(self) -> float:
        """Length of the whole excitation [s]."""
        return self.period * self.periods

    @property
    def harmonics(self) -> int:
        """Number of harmonics H."""
        return self.a.shape[1]

    def to_array(self) -> np.ndarray:
        """[T, H, a (3 H), b (3 H)]: the coefficients of a reference segment."""
        return np.concatenate([[self.period, self.harmonics], self.a.ravel(), self.b.ravel()])

    @classmethod
    def from_array(cls, data, periods: int = 1) -> 'Excitation':
        """Inverse of :meth:`to_array`; ValueError when malformed."""
        arr = np.asarray(data, dtype=float).reshape(-1)
        if arr.size < 2 or not np.all(np.isfinite(arr)):
            raise ValueError('excitation coefficients must be finite: [T, H, a, b]')
        h = int(arr[1])
        if h < 1 or arr.size != 2 + 6 * h or not arr[0] > 0.0:
            raise ValueError(f'excitation coefficients: [T > 0, H >= 1, 3 H a, 3 H b], got '
                             f'{arr.size} values')
        return cls(float(arr[0]), arr[2:2 + 3 * h].reshape(3, h),
                   arr[2 + 3 * h:].reshape(3, h), periods)

    def sample(self, t):
        """(phi, phi_dot, phi_ddot) at times t [s] from the start, (n, 3) each; rest outside."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        w = 2.0 * math.pi / self.period
        lw = w * np.arange(1, self.harmonics + 1)
        inside = (t > 0.0) & (t < self.duration)
        tt = np.where(inside, t, 0.0)[:, None] * lw
        s, c = np.sin(tt), np.cos(tt)
        phi = s @ self.a.T + c @ self.b.T - self.b.sum(axis=1)
        dphi = (c * lw) @ self.a.T - (s * lw) @ self.b.T
        ddphi = -(s * lw ** 2) @ self.a.T - (c * lw ** 2) @ self.b.T
        out = [phi, dphi, ddphi]
        for x in out:
            x[~inside] = 0.0
        return tuple(out)


def _null_basis(h: int, power: int) -> np.ndarray:
    """Orthonormal basis (h, h-1) of {x : sum_l l^power x_l = 0}."""
    c = np.arange(1, h + 1, dtype=float) ** power
    _, _, vt = np.linalg.svd(c[None, :])
    return vt[1:].T


def feasibility(exc: Excitation, robot: RobotModel, thrust_fraction: float,
                stop_margin: float, samples: int = 200):
    """(worst stop margin [m or rad] (< -stop_margin to pass), max cond J_A, max |f| [N]).

    Thrusts predicted with the nominal model and its friction.
    """
    t = np.linspace(0.0, exc.duration, samples * exc.periods, endpoint=False)
    phi, v, acc = exc.sample(t)
    gv = geometry_vector(robot.geometry)
    margins = max(float(stop_margins(p, gv).max()) for p in phi)
    conds = max(float(np.linalg.cond(strokes_and_jacobian(p, gv)[1])) for p in phi)
    f = idn.model_thrust(phi, v, acc, robot)
    return margins, conds, float(np.abs(f).max())


def design(seed: int = 0, period: float = 4.0, harmonics: int = 4, periods: int = 2,
           candidates: int = 8, robot: RobotModel | None = None,
           thrust_fraction: float = 0.45, stop_margin: float = 0.05, max_amplitude: float = 0.35,
           cond_limit: float | None = None) -> Excitation:
    """Return the best conditioned of ``candidates`` seeded excitations, each as large as allowed.

    Limits: every hard-stop margin below -stop_margin [m, rad] (0.05 rad = 2.9 deg from the
    passive joints' stops), cond(J_A) below ``cond_limit`` (default 0.75 of robot.yaml's
    singular_cond), |f| below ``thrust_fraction`` of the force limit (room for a robot heavier
    than the nominal one, and for the feedback), |phi_k| below ``max_amplitude`` [rad].
    """
    robot = default_robot() if robot is None else robot
    cond_limit = 0.75 * robot.geometry.singular_cond if cond_limit is None else cond_limit
    f_max = thrust_fraction * robot.motors.force_limit
    base = idn.base_parameters(robot)
    rng = np.random.default_rng(seed)
    na, nb = _null_basis(harmonics, 1), _null_basis(harmonics, 2)
    decay = 1.0 / np.arange(1, harmonics + 1)           # lower harmonics carry more
    best = None
    t_c = np.linspace(0.0, period, 200, endpoint=False)
    for _ in range(candidates):
        # weights first, then the projection onto the constraints (rest at both ends)
        a = (rng.standard_normal((3, harmonics)) * decay) @ (na @ na.T)
        b = (rng.standard_normal((3, harmonics)) * decay) @ (nb @ nb.T)
        unit = Excitation(period, a, b, periods)
        peak = np.abs(unit.sample(t_c)[0]).max()
        a, b = a / peak, b / peak

        def ok(s):
            exc = Excitation(period, s * a, s * b, periods)
            m, c, f = feasibility(exc, robot, thrust_fraction, stop_margin, 100)
            return m < -stop_margin and c < cond_limit and f < f_max
        lo, hi = 0.0, max_amplitude
        if ok(hi):
            lo = hi
        else:
            for _ in range(8):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if ok(mid) else (lo, mid)
        if lo <= 0.0:
            continue
        exc = Excitation(period, lo * a, lo * b, periods, seed=seed)
        phi, v, acc = exc.sample(t_c)
        cond = idn.condition_number(idn.regressor(phi, v, acc, robot), base)
        if best is None or cond < best.condition:
            best = dataclasses.replace(exc, condition=cond)
    if best is None:
        raise ValueError('no feasible excitation: loosen the limits')
    return best
