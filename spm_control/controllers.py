"""The paper's three position controllers behind one interface, ``update(state, ref, dt)``.

* **C1**, joint-resolved PID, eqs. (11)-(12): ``f = PID(a_D - a)``, a_D = IPK(phi_D).
* **C2**, C1 plus gravity compensation, eq. (13): ``f = PID(a_D - a) + f_g(phi_D)``.
  f_g is evaluated at the **desired** pose: C2 is a joint-space scheme and needs no direct
  kinematics (the paper names DPK as the extra cost of C3 only); at rest on the set point the
  desired and measured poses coincide, so the compensation is exact there, and during a step
  it is a constant feed-forward.
* **C3**, task-space PID plus gravity compensation, eq. (14):
  ``f = J_A^-T (PID'(phi_D - phi) + G(phi))`` with phi = DPK(a) (warm-started) and
  J_A, G at the **measured** pose: eq. (14) maps generalised forces to thrusts through the
  Jacobian of the actual configuration.  Near a singularity the inverse is damped:
  ``J_A^-T ~ (J_A J_A^T + lambda^2 I)^-1 J_A`` with lambda^2 = (1 - (s_min/s_0)^2) s_0^2 when
  the smallest singular value s_min of J_A falls below s_0 = d / singular_cond (robot.yaml),
  exact inverse otherwise; the singularity measure cond(J_A) is reported.

Every controller knows the thrust limit: its anti-windup sees the saturated thrust and its
output never exceeds the limit.  G(phi) = -sum m_i J_i^T g is the generalised gravity force,
so that f_g = J_A^-T G (eq. 13).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import kinematics as kin
from ._jit import kernel
from .config import Geometry
from .dynamics import RigidBodyModel, default_model
from .pid import Pid, PidConfig, PidGains
from .trajectory import Reference

CONTROLLER_NAMES = ('C1', 'C2', 'C3')
_EYE = np.eye(3)


@dataclasses.dataclass(frozen=True)
class RobotState:
    """Measured joint state: strokes a [m], velocities a_dot [m/s], sim time t [s]."""

    a: np.ndarray
    a_dot: np.ndarray
    t: float = 0.0


@dataclasses.dataclass
class ControlOutput:
    """Everything a controller computed in one update (for the thrust and the state topics)."""

    thrust: np.ndarray           # command sent, saturated [N]
    thrust_unsat: np.ndarray     # before saturation [N]
    gravity: np.ndarray          # gravity component f_g [N] (0 for C1)
    joint_error: np.ndarray      # a_D - a [m]
    task_error: np.ndarray       # phi_D - phi [rad] (NaN where phi is not computed)
    phi: np.ndarray              # measured orientation [rad] (NaN where not computed)
    integral: np.ndarray         # PID integral term, in the PID's own units
    saturated: np.ndarray        # thrust at the limit, per actuator
    singularity: float           # cond(J_A) at the pose used (NaN where not computed)
    ok: bool = True              # False: the update could not be computed, output held
    reason: str = ''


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


class Controller:
    """Common machinery: one PID, the thrust limit, a fresh start from a measured state."""

    name = ''

    def __init__(self, pid_config: PidConfig, force_limit: float,
                 model: RigidBodyModel | None = None, geom: Geometry | None = None):
        if not (math.isfinite(force_limit) and force_limit > 0.0):
            raise ValueError(f'force_limit must be finite and > 0 N, got {force_limit}')
        self.pid = Pid(pid_config)
        self.force_limit = float(force_limit)
        self.model = model or default_model()
        self.geom = geom or self.model.robot.geometry
        self.last: ControlOutput | None = None

    def saturate(self, f: np.ndarray) -> np.ndarray:
        """Actuator model: the thrust limit [N]."""
        return np.minimum(np.maximum(f, -self.force_limit), self.force_limit)

    def set_pid_config(self, config: PidConfig) -> None:
        """Change gains or options, without a jump of the integral term."""
        self.pid.set_config(config)

    def update(self, state: RobotState, ref: Reference, dt: float) -> ControlOutput:
        """Thrust command [N] for one sample."""
        raise NotImplementedError

    def reset(self, state: RobotState, ref: Reference) -> None:
        """Start from the measured state with no integral and no derivative kick."""
        raise NotImplementedError

    def _hold(self, reason: str) -> ControlOutput:
        last = self.last
        if last is None:
            z = np.zeros(3)
            nan = np.full(3, np.nan)
            last = ControlOutput(z, z, z, z, nan, nan, z, np.zeros(3, bool), math.nan)
        return dataclasses.replace(last, ok=False, reason=reason)


class JointPid(Controller):
    """C1: joint-resolved PID, eqs. (11)-(12)."""

    name = 'C1'

    def gravity_term(self, state: RobotState, ref: Reference) -> np.ndarray:
        """Gravity feed-forward [N]: none for C1."""
        return np.zeros(3)

    def update(self, state, ref, dt):
        """Thrust for one sample: PID on a_D - a (+ f_g(phi_D) for C2), saturated."""
        e = ref.a - state.a
        fg = self.gravity_term(state, ref)
        u = self.pid.update_affine(e, dt, _EYE, fg, _EYE, self.force_limit, measurement=state.a)
        nan = np.full(3, np.nan)
        out = ControlOutput(
            thrust=self.saturate(u + fg), thrust_unsat=self.pid.output_unsat + fg, gravity=fg,
            joint_error=e, task_error=nan, phi=nan, integral=self.pid.integral.copy(),
            saturated=np.abs(self.pid.output_unsat + fg) >= self.force_limit,
            singularity=math.nan)
        self.last = out
        return out

    def reset(self, state, ref):
        """Start from the measured state with no integral and no derivative kick."""
        fg = self.gravity_term(state, ref)
        self.pid.reset(error=ref.a - state.a, measurement=state.a,
                       saturate=lambda v: self.saturate(v + fg) - fg)
        self.last = None


class JointPidGravity(JointPid):
    """C2: joint-resolved PID plus gravity compensation at the desired pose, eq. (13)."""

    name = 'C2'

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._fg_cache = (None, np.zeros(3))

    def gravity_term(self, state, ref):
        """f_g(phi_D) [N], eq. (13), cached while phi_D does not change."""
        key = ref.phi.tobytes()
        if self._fg_cache[0] != key:
            self._fg_cache = (key, self.model.gravity_forces(ref.phi))
        return self._fg_cache[1]


class TaskPidGravity(Controller):
    """C3: task-space PID plus gravity compensation, eq. (14), damped J_A^-T."""

    name = 'C3'

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.sigma0 = self.geom.d / self.geom.singular_cond
        self.phi = None                       # last DPK solution (warm start)

    def _pose(self, state):
        self.phi = kin.dpk(state.a, hint=self.phi, geom=self.geom)
        grav, ja = self.model.statics(self.phi)
        jinv_t, cond = damped_inverse_transpose(ja, self.sigma0)
        return self.phi, ja, jinv_t, grav, cond

    def update(self, state, ref, dt):
        """Thrust for one sample: J_A^-T (PID'(phi_D - phi) + G(phi)), saturated."""
        try:
            phi, ja, jinv_t, grav, cond = self._pose(state)
        except ValueError as exc:
            self.phi = None
            return self._hold(f'DPK failed: {exc}')
        e = ref.phi - phi
        self.pid.update_affine(e, dt, jinv_t, grav, np.ascontiguousarray(ja.T),
                               self.force_limit)
        f_unsat = jinv_t @ (self.pid.output_unsat + grav)
        out = ControlOutput(
            thrust=self.saturate(f_unsat), thrust_unsat=f_unsat, gravity=jinv_t @ grav,
            joint_error=ref.a - state.a, task_error=e, phi=phi.copy(),
            integral=self.pid.integral.copy(),
            saturated=np.abs(f_unsat) >= self.force_limit, singularity=cond)
        self.last = out
        return out

    def reset(self, state, ref):
        """Start from the measured pose with no integral and no derivative kick."""
        self.phi = None
        try:
            phi, ja, jinv_t, grav, _ = self._pose(state)
        except ValueError:
            self.pid.reset(error=np.zeros(3))
        else:
            def sat(tau):
                f = jinv_t @ (tau + grav)
                return tau + ja.T @ (self.saturate(f) - f)
            self.pid.reset(error=ref.phi - phi, saturate=sat)
        self.last = None


CONTROLLER_CLASSES = {'C1': JointPid, 'C2': JointPidGravity, 'C3': TaskPidGravity}


def make_controller(name: str, pid_config: PidConfig, force_limit: float,
                    model: RigidBodyModel | None = None) -> Controller:
    """Build C1, C2 or C3; ValueError for another name."""
    if name not in CONTROLLER_CLASSES:
        raise ValueError(f'controller must be one of {CONTROLLER_NAMES}, got {name!r}')
    return CONTROLLER_CLASSES[name](pid_config, force_limit, model)


def pid_config_from_params(params: dict, name: str) -> PidConfig:
    """Build the PID configuration of ``name`` from ``spm_controller`` parameters (spm.yaml).

    ``params`` holds nested ``{name: {kp, ti, td}}`` or flat ``'C1.kp'`` keys, plus
    ``derivative_filter_n``, ``antiwindup``, ``tracking_time`` (0: automatic) and
    ``derivative_on``: every one given (the defaults are merged at the edges, e.g.
    ``config.controller_parameters()``).  ValueError with the reason when a value makes no
    sense, KeyError when one is missing.
    """
    def get(key):
        if f'{name}.{key}' in params:
            return params[f'{name}.{key}']
        return params[name][key]

    gains = PidGains(kp=get('kp'), ti=get('ti'), td=get('td'), n=params['derivative_filter_n'])
    tt = float(params['tracking_time'])
    if not math.isfinite(tt) or tt < 0.0:
        raise ValueError(f'tracking_time must be >= 0 s (0: automatic), got {tt}')
    return PidConfig(gains=gains, antiwindup=params['antiwindup'],
                     tracking_time=tt if tt > 0.0 else None, derivative=params['derivative_on'])


def controller_from_params(params: dict, name: str | None = None,
                           model: RigidBodyModel | None = None) -> Controller:
    """Build the controller ``name`` (default ``params['controller']``) from parameters.

    ``params``: complete, as :func:`pid_config_from_params` takes them, plus ``force_limit``.
    """
    name = params['controller'] if name is None else name
    return make_controller(name, pid_config_from_params(params, name),
                           float(params['force_limit']), model)
