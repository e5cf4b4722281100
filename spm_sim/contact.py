"""The world the tool touches: an environment (none or a plane), the contact, the F/T sensor.

The equations (tool tip, Hunt-Crossley / Kelvin-Voigt contact, regularised Coulomb friction,
the generalised force J_t^T F of eq. 13) are the kernels of :mod:`spm_control.contact_law`;
this module holds the validated parameter objects and the public functions.  Defaults and
their assumptions: the ``tool`` and ``environment`` sections of ``config/robot.yaml``.

Sub-stepping (:func:`contact_substep`): the plant is stepped at the control period (1 ms)
but a contact of stiffness k against the effective mass m at the tip oscillates with a
period 2 pi sqrt(m / k) (6 ms at 1e6 N/m): while the tip is in or near contact, the RK4
sub-step is ``h <= f sqrt(m / k')`` and ``h <= 10 f m / c'`` (``f = substep_fraction``, k' the
local stiffness, c' the local contact and friction damping), m the smallest effective mass
at the tip, all evaluated at the state at the start of the step, so the step is a function
of the state alone (deterministic, lockstep-safe).
"""
from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from spm_control import contact_law as cl
from spm_control import kinematics as kin
from spm_control._jit import kernel
from spm_control.config import ConfigError, RobotModel, Tool, default_robot, load_yaml
from spm_control.dynamics import mass_matrix_of

__all__ = ['Environment', 'ForceSensor', 'InvalidEnvironment', 'contact_force', 'tool_tip',
           'tip_jacobian', 'contact_substep', 'sensor_wrench', 'default_tool']

KINDS = ('none', 'plane')
MODELS = ('hunt_crossley', 'kelvin_voigt')
MAX_SUBSTEPS = 10000            # per step: h >= dt / 10000 whatever the stiffness


class InvalidEnvironment(ValueError):
    """An environment or sensor parameter is outside its physical range."""


@functools.lru_cache(maxsize=None)
def _config() -> dict:
    return dict(load_yaml('robot.yaml')['environment'])


def default_tool() -> Tool:
    """Return the tool of ``config/robot.yaml``."""
    tool = default_robot().tool
    if tool is None:
        raise ConfigError('robot.yaml has no tool section')
    return tool


def _vec3(name, value) -> tuple:
    return tuple(float(x) for x in kin.as_vector3(value, name, error=InvalidEnvironment))


def _finite_at_least(name, value, bound, strict=False):
    value = float(value)
    bad = not math.isfinite(value) or value < bound or (strict and value == bound)
    if bad:
        rel = '>' if strict else '>='
        raise InvalidEnvironment(f'{name} must be finite and {rel} {bound}, got {value!r}')
    return value


@dataclasses.dataclass(frozen=True)
class Environment:
    """What the tool tip can touch: ``none`` (free space) or a ``plane`` [SI units].

    point, normal: a point of the plane and its unit normal towards the free side, base
    frame [m]; stiffness k [N/m^e]; damping lambda [N s/m^(e+1)] (``hunt_crossley``: lambda
    delta^e delta_dot) or [N s/m] (``kelvin_voigt``: lambda delta_dot); exponent e [-];
    friction mu [-] and slip_velocity v_s [m/s] of the regularised Coulomb law;
    substep_fraction f [-] of the sub-step rule; min_plane_distance [m] the closest a plane
    may pass to O.  Build with :meth:`plane`, :meth:`none`, :meth:`from_config`; check with
    :meth:`validate`.
    """

    kind: str = 'none'
    point: tuple = (0.0, 0.0, 0.0)
    normal: tuple = (0.0, 0.0, 1.0)
    stiffness: float = 1e4
    damping: float = 0.0
    exponent: float = 1.0
    model: str = 'hunt_crossley'
    friction: float = 0.0
    slip_velocity: float = 0.005
    substep_fraction: float = 0.05
    min_plane_distance: float = 0.005

    @classmethod
    def from_config(cls, **changes) -> 'Environment':
        """Return the environment of ``config/robot.yaml`` with ``changes`` (not validated)."""
        c = _config()
        fields = dict(kind=str(c['kind']), point=_vec3('plane_point', c['plane_point']),
                      normal=_vec3('plane_normal', c['plane_normal']),
                      stiffness=float(c['stiffness']), damping=float(c['damping']),
                      exponent=float(c['exponent']), model=str(c['model']),
                      friction=float(c['friction']), slip_velocity=float(c['slip_velocity']),
                      substep_fraction=float(c['substep_fraction']),
                      min_plane_distance=float(c['min_plane_distance']))
        fields.update(changes)
        return cls(**fields)

    @classmethod
    def none(cls) -> 'Environment':
        """Return free space (the contact parameters of the config, unused)."""
        return cls.from_config(kind='none')

    @classmethod
    def plane(cls, point=None, normal=None, **params) -> 'Environment':
        """Return a validated plane through ``point`` with unit ``normal`` (config defaults).

        ``params``: any field of Environment; ``mu`` is accepted for ``friction``.
        """
        if 'mu' in params:
            params['friction'] = params.pop('mu')
        changes = dict(params, kind='plane')
        if point is not None:
            changes['point'] = _vec3('plane_point', point)
        if normal is not None:
            changes['normal'] = _vec3('plane_normal', normal)
        return cls.from_config(**changes).validate()

    @property
    def active(self) -> bool:
        """Tell whether there is anything to touch."""
        return self.kind == 'plane'

    def validate(self, tool: Tool | None = None, user_frame=None) -> 'Environment':
        """Return self when physically meaningful, else raise InvalidEnvironment.

        Refused: an unknown kind or model; a non-finite value; negative stiffness, damping,
        friction; an exponent outside [1, 3] (below 1 the stiffness is infinite at touch);
        a non-positive slip velocity; a sub-step fraction outside (0, 1]; for a plane a
        zero or non-unit normal, a plane nearer O than min_plane_distance (it cuts the
        mechanism, which surrounds O, and half of the tip's sphere), and a plane that the
        tip penetrates at home (every run starts there: the plant would start inside the
        material with a force k delta^e no controller asked for).
        """
        if self.kind not in KINDS:
            raise InvalidEnvironment(f'environment must be one of {KINDS}, got {self.kind!r}')
        if self.model not in MODELS:
            raise InvalidEnvironment(f'contact model must be one of {MODELS}, '
                                     f'got {self.model!r}')
        _finite_at_least('env_stiffness', self.stiffness, 0.0)
        _finite_at_least('env_damping', self.damping, 0.0)
        _finite_at_least('env_friction', self.friction, 0.0)
        e = _finite_at_least('env_exponent', self.exponent, 1.0)
        if e > 3.0:
            raise InvalidEnvironment(f'env_exponent must be in [1, 3], got {e!r}')
        _finite_at_least('slip_velocity', self.slip_velocity, 0.0, strict=True)
        f = _finite_at_least('substep_fraction', self.substep_fraction, 0.0, strict=True)
        if f > 1.0:
            raise InvalidEnvironment(f'substep_fraction must be in (0, 1], got {f!r}')
        _finite_at_least('min_plane_distance', self.min_plane_distance, 0.0)
        p, n = np.array(self.point, dtype=float), np.array(self.normal, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InvalidEnvironment(f'plane_point must be 3 finite numbers [m], '
                                     f'got {list(self.point)}')
        if n.shape != (3,) or not np.all(np.isfinite(n)):
            raise InvalidEnvironment(f'plane_normal must be 3 finite numbers, '
                                     f'got {list(self.normal)}')
        if not self.active:
            return self
        norm = float(np.linalg.norm(n))
        if abs(norm - 1.0) > 1e-6:
            raise InvalidEnvironment(f'plane_normal must be a unit vector (|n| = 1 within '
                                     f'1e-6), got |n| = {norm!r} for {list(self.normal)}')
        dist = abs(float(n @ p))
        if dist < self.min_plane_distance:
            raise InvalidEnvironment(
                f'the plane passes {dist:.6g} m from O, less than min_plane_distance = '
                f'{self.min_plane_distance} m: it would cut the mechanism around O')
        tool = default_tool() if tool is None else tool
        q = default_robot().geometry.user_frame if user_frame is None else user_frame
        gap = float(n @ (tool.tip_home(q) - p))
        if gap <= 0.0:
            raise InvalidEnvironment(
                f'the tool tip penetrates the plane at home by {-gap:.6g} m (the gap must be '
                f'> 0 m): every run starts at home, inside the material')
        return self

    def vector(self, tool: Tool | None = None, user_frame=None) -> np.ndarray:
        """Pack this environment for the kernels (layout: contact_law.EV_*), read-only."""
        tool = default_tool() if tool is None else tool
        q = default_robot().geometry.user_frame if user_frame is None else user_frame
        ev = np.zeros(cl.EV_SIZE)
        ev[cl.EV_KIND] = cl.KIND_PLANE if self.active else cl.KIND_NONE
        ev[cl.EV_K], ev[cl.EV_LAM], ev[cl.EV_EXP] = self.stiffness, self.damping, self.exponent
        ev[cl.EV_MODEL] = (cl.MODEL_KELVIN_VOIGT if self.model == 'kelvin_voigt'
                           else cl.MODEL_HUNT_CROSSLEY)
        ev[cl.EV_MU], ev[cl.EV_VS] = self.friction, self.slip_velocity
        ev[cl.EV_POINT:cl.EV_POINT + 3] = self.point
        ev[cl.EV_NORMAL:cl.EV_NORMAL + 3] = self.normal
        ev[cl.EV_TIP:cl.EV_TIP + 3] = tool.tip_home(q)
        ev.setflags(write=False)
        return ev

    def replace(self, **changes) -> 'Environment':
        """Return a copy with some fields changed (not validated)."""
        return dataclasses.replace(self, **changes)


@dataclasses.dataclass(frozen=True)
class ForceSensor:
    """The F/T sensor at the flange: noise std and bias on [Fx Fy Fz Tx Ty Tz] [N, N m]."""

    noise: tuple = (0.0,) * 6
    bias: tuple = (0.0,) * 6

    @classmethod
    def from_config(cls, **changes) -> 'ForceSensor':
        """Return the sensor of ``config/robot.yaml`` with ``changes`` (validated)."""
        c = _config()
        fields = dict(noise=tuple(c['sensor_noise']), bias=tuple(c['sensor_bias']))
        fields.update(changes)
        return cls(**fields).validate()

    def validate(self) -> 'ForceSensor':
        """Return self, or raise InvalidEnvironment for a noise < 0 or a non-finite value."""
        for name, v in (('sensor_noise', self.noise), ('sensor_bias', self.bias)):
            a = np.asarray(v, dtype=float).reshape(-1)
            if a.shape != (6,) or not np.all(np.isfinite(a)):
                raise InvalidEnvironment(f'{name} must be 6 finite numbers [N, N m], '
                                         f'got {list(a)}')
        if min(self.noise) < 0.0:
            raise InvalidEnvironment(f'sensor_noise must be >= 0 (standard deviations), '
                                     f'got {list(self.noise)}')
        return self


def _geometry(geom):
    return default_robot().geometry if geom is None else geom


def tip_and_jacobian(phi, geom=None, tool: Tool | None = None):
    """(r_t [m], J_t [m/rad]): the tool tip, base frame, and d r_t / d phi at phi [rad]."""
    geom = _geometry(geom)
    tool = default_tool() if tool is None else tool
    phi = kin.as_vector3(phi, 'phi')
    return cl.tip_and_jacobian_of(phi, kin.geometry_vector(geom), tool.tip_home(geom.user_frame))


def tool_tip(phi, geom=None, tool: Tool | None = None) -> np.ndarray:
    """Tool-tip position [m], base frame, at user-frame Cardan angles phi [rad]."""
    return tip_and_jacobian(phi, geom, tool)[0]


def tip_jacobian(phi, geom=None, tool: Tool | None = None) -> np.ndarray:
    """J_t = d r_t / d phi [m/rad] (3 x 3, rank 2): r_t_dot = J_t phi_dot, Q = J_t^T F."""
    return tip_and_jacobian(phi, geom, tool)[1]


def contact_force(phi, phi_dot, env: Environment, geom=None,
                  tool: Tool | None = None) -> np.ndarray:
    """Force [N] the environment exerts on the tip at (phi, phi_dot), base frame.

    The contact law of spm_control/contact_law.py (docs/interaction.md): zero off the plane.

    Parameters
    ----------
    phi, phi_dot : array_like, shape (3,)
        User-frame Cardan angles [rad] and their rates [rad/s].
    env : Environment
        The plane and its law.
    geom : Geometry, optional
        The robot's geometry (default: config/robot.yaml's).
    tool : Tool, optional
        The tool (default: robot.yaml's).

    Returns
    -------
    numpy.ndarray, shape (3,)
        The force [N] in the base frame.

    Examples
    --------
    >>> import numpy as np
    >>> print(contact_force(np.zeros(3), np.zeros(3), Environment()) + 0.0)
    [0. 0. 0.]
    """
    geom = _geometry(geom)
    ev = env.vector(tool, geom.user_frame)
    return cl.contact_state(kin.as_vector3(phi, 'phi'), kin.as_vector3(phi_dot, 'phi_dot'),
                            kin.geometry_vector(geom), ev)[0]


def contact_substep(phi, v, dt, ev, gv, mv, fraction) -> float:
    """Longest RK4 sub-step [s] the contact allows over a step of dt [s] from (phi, v).

    dt itself when the environment is none or the tip is farther from the plane than it can
    travel in 2 dt (plus 0.1 mm); else ``min(f sqrt(m / k'), 10 f m / c')`` (f = fraction)
    with m the smallest effective mass at the tip, 1 / lambda_max(J_t M^-1 J_t^T) [kg], k' = e k
    delta_r^(e-1) [N/m], c' the contact damping at delta_r plus the friction's mu F_n / v_s
    [N s/m], delta_r = delta + |v_n| dt + 0.1 mm the depth the step can reach.
    """
    return float(contact_substep_of(phi, v, float(dt), ev, gv, mv, float(fraction)))


@kernel
def contact_substep_of(phi, v, dt, ev, gv, mv, fraction):
    """Kernel of :func:`contact_substep`."""
    if ev[cl.EV_KIND] != cl.KIND_PLANE:
        return dt
    force, depth, tip, jt = cl.contact_state(phi, v, gv, ev)
    n = ev[cl.EV_NORMAL:cl.EV_NORMAL + 3]
    vt = jt @ v
    gap = 0.0
    for i in range(3):
        gap += n[i] * (tip[i] - ev[cl.EV_POINT + i])
    speed = np.sqrt(vt @ vt)
    if gap > 2.0 * speed * dt + 1e-4:
        return dt
    mass = mass_matrix_of(phi, gv, mv)
    minv_jt = np.linalg.solve(mass, np.ascontiguousarray(jt.T))
    mobility = jt @ minv_jt
    mobility = 0.5 * (mobility + mobility.T)
    m_eff = 1.0 / max(np.linalg.eigvalsh(mobility)[-1], 1e-300)
    k, lam, e = ev[cl.EV_K], ev[cl.EV_LAM], ev[cl.EV_EXP]
    delta_r = depth + abs(n @ vt) * dt + 1e-4
    stiff = e * k * delta_r ** (e - 1.0)
    damp = lam if ev[cl.EV_MODEL] == cl.MODEL_KELVIN_VOIGT else lam * delta_r ** e
    fn = max(n @ force, 0.0) + stiff * (delta_r - depth)
    damp += ev[cl.EV_MU] * fn / ev[cl.EV_VS]
    h = dt
    if stiff > 0.0:
        h = min(h, fraction * np.sqrt(m_eff / stiff))
    if damp > 0.0:                     # RK4 is stable to h c / m = 2.78: 10 f = 0.2 keeps 14x
        h = min(h, 10.0 * fraction * m_eff / damp)
    return max(h, dt / MAX_SUBSTEPS)


def sensor_frame(tool: Tool, user_frame):
    """(S_0 (3, 3) the sensor axes at home, a_0 (3,) flange -> tip at home), base frame."""
    axes = np.ascontiguousarray(tool.sensor_axes(user_frame))
    return axes, tool.tip_home(user_frame) - tool.flange_home(user_frame)


def sensor_wrench(phi, force, geom=None, tool: Tool | None = None):
    """(F, T) [N, N m] of the tip force ``force`` (base frame) at the flange, sensor frame.

    The sensor frame ``spm_tool`` is fixed to the platform (tool.sensor_axes at home); the
    torque is about the flange: T = S^T ((r_t - r_f) x F), F_s = S^T F, S = R(phi) S_0.
    The sensor is ideal here (gravity-compensated for the tool's weight); noise and bias
    are added by the plant.
    """
    geom = _geometry(geom)
    tool = default_tool() if tool is None else tool
    axes0, arm0 = sensor_frame(tool, geom.user_frame)
    w = cl.sensor_wrench_of(kin.as_vector3(phi, 'phi'), kin.geometry_vector(geom),
                            kin.as_vector3(force, 'force'), axes0, arm0)
    return w[:3], w[3:]


def robot_tool(robot: RobotModel) -> Tool:
    """Return the tool of ``robot``, or of the config when the robot has none."""
    return robot.tool if robot.tool is not None else default_tool()
