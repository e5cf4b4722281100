"""The simulated 3-CPU SPM: rigid-body dynamics, saturating linear motors, friction, end stops.

Integration: classical fourth-order Runge-Kutta with a fixed step (at most ``max_substep``,
1 ms by default) and a zero-order hold of the thrust over ``step``'s ``dt``.  RK4 because the
model is smooth between contacts (the Coulomb term is regularised by tanh), the step is
fixed by the 1 kHz control loop, and RK4's local error O(h^5) keeps free motion energy
drift far below the 1 mJ acceptance bound (test_plant.py); a symplectic method would not
help once damping is on, and an adaptive one would break lockstep determinism.

End stops are hard: the strokes (stroke and prismatic limits of Table 3) and the passive
joints (link-1 rotation and U-joint spin, +-40 deg, an assumption in robot.yaml) have stops.
After every sub-step a state beyond a stop is projected back onto it (Newton in the metric of
the mass matrix) and its velocity into the stop removed by an inelastic impulse, so a stop
can never be passed, whatever the thrust.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from spm_control import contact_law as cl
from spm_control import kinematics as kin
from spm_control._jit import kernel
from spm_control.config import RobotModel, default_robot
from spm_control.dynamics import NO_ENVIRONMENT, RigidBodyModel, mass_matrix_of, rk4_step
from spm_control.kinematics import stop_margins, strokes_and_jacobian
from spm_sim.contact import Environment, ForceSensor, contact_substep, robot_tool, sensor_frame


@kernel
def substeps_in(phi, v, applied, h, n, gv, mv, fric, ev):
    """Up to n RK4 sub-steps of h [s] in environment ``ev``; stops after a hard stop is passed.

    Returns (phi, v, done, violated): ``done`` sub-steps were taken; when ``violated`` the
    caller projects the state onto the stops and continues.
    """
    for k in range(n):
        phi, v = rk4_step(phi, v, applied, h, gv, mv, fric, ev)
        if stop_margins(phi, gv).max() > 0.0:
            return phi, v, k + 1, True
    return phi, v, n, False


@kernel
def substeps(phi, v, applied, h, n, gv, mv, fric):
    """Substeps_in in free space (no environment): the robot of the paper."""
    return substeps_in(phi, v, applied, h, n, gv, mv, fric, NO_ENVIRONMENT)


@kernel
def stop_margins_many(phis, gv):
    """kinematics.stop_margins of every row of phis (n, 3): margins (n, 12), one call."""
    out = np.empty((phis.shape[0], 12))
    for k in range(phis.shape[0]):
        out[k] = stop_margins(phis[k], gv)
    return out


@kernel
def encoder_reading(phi, phi_dot, gv, offsets, noise, resolution):
    """Return the encoders' (a, a_dot) [m, m/s]: eq. (3) + offsets + noise, quantised; J_A phi_dot.

    resolution [m]: the quantum (0: none), a rounded half to even as numpy rounds.
    """
    a, ja = strokes_and_jacobian(phi, gv)
    a = a + offsets + noise
    if resolution > 0.0:
        a = np.round(a / resolution) * resolution
    return a, ja @ phi_dot


_ZERO3 = np.zeros(3)      # (writable like every array the kernels get: one compiled signature)


@dataclasses.dataclass(frozen=True)
class PlantState:
    """The plant's motion and encoders, as SpmPlant.state gives them.

    phi [rad], phi_dot [rad/s], time [s], the applied thrust [N], the noise on the current
    measurement [m] and the noise generator's state.
    """

    phi: np.ndarray
    phi_dot: np.ndarray
    time: float
    applied_force: np.ndarray
    encoder_error: np.ndarray
    noise_state: dict


class SpmPlant:
    """Simulated robot; state is the platform orientation, exposed as strokes a, a_dot [m, m/s].

    Parameters (all optional; defaults from ``config/robot.yaml``):

    robot: the *true* robot (masses, geometry) - may differ from the controller's nominal one.
    damping: viscous damping per actuator [N s/m]; 0 switches it off.
    friction: Coulomb friction per actuator [N]; 0 switches it off.
    force_limit: thrust saturation [N].
    mass_scale: every mass and inertia of the true robot multiplied by this (mismatch studies).
    stroke_offsets: encoder calibration offsets [m] added to the measured strokes.
    encoder_resolution: quantum of the measured strokes [m] (0: ideal).
    encoder_noise: standard deviation of white noise on the measured strokes [m].
    seed: seed of the encoder-noise generator (deterministic runs), and of the F/T sensor's.
    max_substep: longest RK4 step [s].
    environment: what the tool tip touches (spm_sim.contact.Environment; config default).
    sensor: the F/T sensor's noise and bias (spm_sim.contact.ForceSensor; config default).
    """

    def __init__(self, robot: RobotModel | None = None, *, damping: float | None = None,
                 friction: float | None = None, force_limit: float | None = None,
                 mass_scale: float = 1.0, stroke_offsets=(0.0, 0.0, 0.0),
                 encoder_resolution: float = 0.0, encoder_noise: float = 0.0, seed: int = 0,
                 max_substep: float = 1e-3, environment: Environment | None = None,
                 sensor: ForceSensor | None = None):
        robot = default_robot() if robot is None else robot
        if mass_scale != 1.0:
            robot = dataclasses.replace(robot, masses=robot.masses.scaled(mass_scale))
        self.robot = robot
        self.geometry = robot.geometry
        self.model = RigidBodyModel(robot)
        fr = robot.friction
        self.damping = _check_nonneg('damping', fr.viscous if damping is None else damping)
        self.friction = _check_nonneg('friction', fr.coulomb if friction is None else friction)
        self.force_limit = _check_pos('force_limit',
                                      robot.motors.force_limit if force_limit is None
                                      else force_limit)
        self.stroke_offsets = kin.as_vector3(stroke_offsets, 'stroke_offsets')
        self.encoder_resolution = _check_nonneg('encoder_resolution', encoder_resolution)
        self.encoder_noise = _check_nonneg('encoder_noise', encoder_noise)
        self.max_substep = _check_pos('max_substep', max_substep)
        self._fric = np.array([self.damping, self.friction, fr.coulomb_velocity])
        self._gv, self._mv = self.model.gv, self.model.mv
        self._rng = np.random.default_rng(seed)
        self._seed = seed
        self.tool = robot_tool(robot)
        self._sensor_axes, self._sensor_arm = sensor_frame(self.tool, self.geometry.user_frame)
        self.set_environment(Environment.from_config() if environment is None
                             else environment)
        self.set_sensor(ForceSensor.from_config() if sensor is None else sensor)
        _warm_kernels(self)
        self.phi = np.zeros(3)
        self.phi_dot = np.zeros(3)
        self.time = 0.0
        self.applied_force = np.zeros(3)
        self.stop_active = np.zeros(3, dtype=bool)
        self._resting = False                 # on a stop at the end of the last sub-step
        self._noise = np.zeros(3)
        self._sensor_rng = np.random.default_rng([seed, 21])
        self._wrench_noise = np.zeros(6)
        self._contact = (np.zeros(3), 0.0)     # force on the tip [N], depth [m]

    # ------------------------------------------------------------------ environment
    def set_environment(self, env: Environment) -> None:
        """Validate ``env`` (InvalidEnvironment) and use it from the next step on."""
        env.validate(self.tool, self.geometry.user_frame)
        self.environment = env
        self._ev = env.vector(self.tool, self.geometry.user_frame)
        if env.active:
            _warm_contact_kernels(self)
        if hasattr(self, 'phi'):
            self._update_contact()

    def warm_contact(self) -> None:
        """Load the contact's compiled kernels now (once per process), not at the first plane.

        What a node calls before its loop: an environment set live then costs no pause.
        """
        _warm_contact_kernels(self)

    def set_sensor(self, sensor: ForceSensor) -> None:
        """Validate ``sensor`` (InvalidEnvironment) and use its noise and bias from now on."""
        self.sensor = sensor.validate()
        self._sensor_noise = np.asarray(sensor.noise, dtype=float)
        self._sensor_noisy = bool(self._sensor_noise.any())
        self._sensor_bias = np.asarray(sensor.bias, dtype=float)

    @property
    def contact_force(self) -> np.ndarray:
        """Force [N] the environment exerts on the tool tip, base frame (zeros when clear)."""
        return self._contact[0].copy()

    @property
    def contact_depth(self) -> float:
        """Penetration of the tip into the plane [m] (>= 0)."""
        return float(self._contact[1])

    @property
    def in_contact(self) -> bool:
        """Tell whether the tip is in the plane."""
        return self._contact[1] > 0.0

    def tool_tip(self) -> np.ndarray:
        """Tool-tip position [m], base frame."""
        return cl.tip_and_jacobian_of(self.phi, self._gv, self._ev[cl.EV_TIP:cl.EV_TIP + 3])[0]

    def tool_wrench(self):
        """(force (3,), torque (3,)) [N, N m] the F/T sensor reads, frame spm_tool.

        The contact's wrench at the flange in the sensor frame, plus bias and noise (drawn
        once per step, seeded).
        """
        w = self._sensor_bias + self._wrench_noise
        if self._contact[1] > 0.0:
            w = cl.sensor_wrench_of(self.phi, self._gv, self._contact[0], self._sensor_axes,
                                    self._sensor_arm) + w
        return w[:3], w[3:]

    def _update_contact(self) -> None:
        if self._ev[cl.EV_KIND] == cl.KIND_NONE:
            self._contact = (np.zeros(3), 0.0)
            return
        force, depth, _, _ = cl.contact_state(self.phi, self.phi_dot, self._gv, self._ev)
        self._contact = (force, float(depth))

    # ------------------------------------------------------------------ state
    @property
    def a(self) -> np.ndarray:
        """True actuator strokes [m]."""
        return self.strokes_and_rates()[0]

    @property
    def a_dot(self) -> np.ndarray:
        """True actuator velocities [m/s]."""
        return self.strokes_and_rates()[1]

    def strokes_and_rates(self):
        """Return the true (a, a_dot = J_A phi_dot) [m, m/s] in one evaluation."""
        return encoder_reading(self.phi, self.phi_dot, self._gv, _ZERO3, _ZERO3, 0.0)

    def measured(self):
        """Return (a, a_dot) as the encoders report them: offsets, quantisation, noise.

        The noise is drawn once per step, so repeated calls between steps agree.
        """
        return encoder_reading(self.phi, self.phi_dot, self._gv, self.stroke_offsets,
                               self._noise, self.encoder_resolution)

    def energy(self) -> float:
        """Kinetic plus gravitational potential plus contact-spring energy [J]."""
        e = self.model.kinetic_energy(self.phi, self.phi_dot) \
            + self.model.potential_energy(self.phi)
        if self._ev[cl.EV_KIND] != cl.KIND_NONE:
            e += float(cl.contact_potential(self.phi, self._gv, self._ev))
        return e

    @property
    def kernel_arrays(self) -> tuple:
        """(geometry, masses, friction) vectors of the robot, as the compiled kernels take them."""
        return self._gv, self._mv, self._fric

    @property
    def resting(self) -> bool:
        """True when the last step ended at rest on an end stop."""
        return self._resting

    def state(self) -> PlantState:
        """Return a copy of the motion and the encoders: a PlantState."""
        return PlantState(self.phi.copy(), self.phi_dot.copy(), float(self.time),
                          self.applied_force.copy(), self._noise.copy(),
                          self._rng.bit_generator.state)

    def set_state(self, s: PlantState) -> None:
        """Take a state (a caller that stepped the same kernels, e.g. the closed loop's)."""
        self.phi, self.phi_dot, self.time = s.phi.copy(), s.phi_dot.copy(), float(s.time)
        self.applied_force = s.applied_force.copy()
        self._noise = np.array(s.encoder_error, dtype=float)
        self._rng.bit_generator.state = s.noise_state

    @property
    def noise_generator(self) -> np.random.Generator:
        """The random generator of the encoder noise (the plant's own: drawing advances it)."""
        return self._rng

    @property
    def encoder_error(self) -> np.ndarray:
        """(3,) noise on the current measurement [m] (what :meth:`measured` adds)."""
        return self._noise

    def reset(self, a=None, a_dot=None) -> None:
        """Place the robot at strokes ``a`` [m] (home when None) moving at ``a_dot`` [m/s].

        Raises WorkspaceError when ``a`` is outside the workspace, SingularityError when
        ``a_dot`` cannot be realised because J_A is singular there.
        """
        a = np.full(3, self.geometry.c) if a is None else kin.check_strokes(a, self.geometry)
        phi = kin.dpk(a, geom=self.geometry)
        v = np.zeros(3) if a_dot is None else kin.as_vector3(a_dot, 'a_dot')
        ja = kin.analytic_jacobian(phi, self.geometry)
        if np.linalg.cond(ja) > 1e8:
            raise kin.SingularityError(f'J_A is singular at a = {a.tolist()} m')
        self.reset_orientation(phi, np.linalg.solve(ja, v))

    def reset_orientation(self, phi, phi_dot=None) -> None:
        """Place the robot at user-frame angles phi [rad] with rates phi_dot [rad/s]."""
        self.phi = kin.as_vector3(phi, 'phi').copy()
        self.phi_dot = np.zeros(3) if phi_dot is None else kin.as_vector3(phi_dot, 'phi_dot')
        self.time = 0.0
        self.applied_force = np.zeros(3)
        self.stop_active[:] = False
        self._resting = False
        self._rng = np.random.default_rng(self._seed)
        self._sensor_rng = np.random.default_rng([self._seed, 21])
        self._draw_noise()
        self._update_contact()

    def _draw_noise(self) -> None:
        if self.encoder_noise > 0:
            self._noise = self._rng.normal(0.0, self.encoder_noise, 3)
        if self._sensor_noisy:
            self._wrench_noise = self._sensor_rng.normal(0.0, 1.0, 6) * self._sensor_noise

    # ------------------------------------------------------------------ stepping
    def saturate(self, force) -> np.ndarray:
        """Thrust after the actuator limit [N] (the model of the drive)."""
        lim = self.force_limit
        if isinstance(force, np.ndarray) and force.shape == (3,):    # three scalars, cheaply
            return np.array([min(max(float(f), -lim), lim) for f in force])
        return np.clip(force, -lim, lim)

    def step(self, force, dt: float) -> None:
        """Advance ``dt`` [s] under thrust command ``force`` [N] (zero-order hold).

        Raises ValueError for a non-finite or wrongly sized command or a dt that is not a
        positive finite number; the state is then unchanged.
        """
        f = force if isinstance(force, np.ndarray) and force.shape == (3,) \
            and force.dtype == np.float64 else kin.as_vector3(force, 'force')
        f0, f1, f2 = f
        if not (math.isfinite(f0) and math.isfinite(f1) and math.isfinite(f2)):
            kin.as_vector3(f, 'force')                     # raises with the values
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f'dt must be a positive finite number of seconds, got {dt!r}')
        lim = self.force_limit
        applied = np.array([min(max(f0, -lim), lim), min(max(f1, -lim), lim),
                            min(max(f2, -lim), lim)])
        phi, v = self.phi, self.phi_dot
        h_max = self.max_substep
        ev = self._ev
        contact = ev[cl.EV_KIND] != cl.KIND_NONE
        if contact:
            h_max = min(h_max, contact_substep(phi, v, dt, ev, self._gv, self._mv,
                                               self.environment.substep_fraction))
        n = 1 if dt <= h_max else int(math.ceil(dt / h_max - 1e-9))
        h = dt / n
        left = n
        while left:              # all sub-steps compiled, Python only at a stop
            if contact:
                phi, v, done, hit = substeps_in(phi, v, applied, h, left, self._gv,
                                                self._mv, self._fric, ev)
            else:
                phi, v, done, hit = substeps(phi, v, applied, h, left, self._gv, self._mv,
                                             self._fric)
            left -= done
            if hit or self._resting:
                phi, v = self._end_stops(phi, v)
        if not math.isfinite(phi[0] + phi[1] + phi[2] + v[0] + v[1] + v[2]):
            raise FloatingPointError(f'integration diverged at t = {self.time:.4f} s')
        self.phi, self.phi_dot = phi, v
        self.applied_force = applied
        self.time += dt
        self._draw_noise()
        if contact:
            self._update_contact()

    def hold(self, dt: float) -> None:
        """Brakes engaged for ``dt`` [s]: the strokes held at rest, no thrust; time advances."""
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f'dt must be a positive finite number of seconds, got {dt!r}')
        self.phi_dot = np.zeros(3)
        self.applied_force = np.zeros(3)
        self.time += dt
        self._draw_noise()
        self._update_contact()

    def limit_values(self, phi=None) -> np.ndarray:
        """Hard-stop margins (12,) [m, rad], positive when violated (kinematics.stop_margins)."""
        phi = self.phi if phi is None else np.asarray(phi, dtype=float)
        return stop_margins(phi, self._gv)

    def limit_values_many(self, phis) -> np.ndarray:
        """Hard-stop margins (n, 12) of every orientation in phis (n, 3), as limit_values."""
        phis = np.ascontiguousarray(phis, dtype=float).reshape(-1, 3)
        return stop_margins_many(phis, self._gv)

    def _mass_matrix(self, phi):
        return mass_matrix_of(phi, self._gv, self._mv)

    def _limit_jacobian(self, phi, rows, h=1e-7):
        cols = [(self.limit_values(phi + h * e)[rows] - self.limit_values(phi - h * e)[rows])
                / (2 * h) for e in np.eye(3)]
        return np.column_stack(cols)

    def _end_stops(self, phi, v):
        """Hard stops: project a state beyond a limit back onto it; inelastic impact.

        Limits: strokes [a_lo, a_hi] (stroke and prismatic limits of Table 3) and the
        passive-joint stops |theta_i|, |psi_i| (robot.yaml).  Position: Newton steps in the
        metric of M onto the violated limits; velocity: the component into the touched
        limits is removed by the impulse that conserves the rest of the momentum.
        """
        vals = self.limit_values(phi)
        if vals.max() <= 0.0:
            self.stop_active = vals[:6].reshape(2, 3).max(axis=0) > -1e-9
            self._resting = bool(vals.max() > -1e-9)
            return phi, v
        mass = self._mass_matrix(phi)
        touched = vals > 0.0
        for _ in range(6):
            act = np.flatnonzero(vals > 0.0)
            if act.size == 0:
                break
            touched[act] = True
            jac = self._limit_jacobian(phi, act)
            minv_jt = np.linalg.solve(mass, jac.T)
            phi = phi - minv_jt @ np.linalg.lstsq(jac @ minv_jt, vals[act] + 1e-12,
                                                  rcond=None)[0]
            vals = self.limit_values(phi)
        touch = np.flatnonzero(touched | (vals > -1e-6))
        jac = self._limit_jacobian(phi, touch)
        for _ in range(4):                     # impulses until nothing moves into a stop
            into = jac @ v > 1e-12
            if not np.any(into):
                break
            jc = jac[into]
            minv_jt = np.linalg.solve(mass, jc.T)
            v = v - minv_jt @ np.linalg.lstsq(jc @ minv_jt, jc @ v, rcond=None)[0]
        self.stop_active = vals[:6].reshape(2, 3).max(axis=0) > -1e-9
        self._resting = bool(vals.max() > -1e-9)
        return phi, v


def _check_nonneg(name, value):
    value = float(value)
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f'{name} must be a non-negative finite number, got {value!r}')
    return value


def _check_pos(name, value):
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f'{name} must be a positive finite number, got {value!r}')
    return value


_WARM = []


def _warm_kernels(plant: SpmPlant) -> None:
    """Call every kernel a plant calls, once per process, so that none loads mid-run."""
    if _WARM:
        return
    _WARM.append(True)
    phi = np.zeros(3)
    strokes_and_jacobian(phi, plant._gv)
    encoder_reading(phi, phi, plant._gv, phi, phi, 0.0)
    stop_margins(phi, plant._gv)
    stop_margins_many(np.zeros((1, 3)), plant._gv)
    mass_matrix_of(phi, plant._gv, plant._mv)
    substeps(phi, phi.copy(), phi.copy(), 1e-4, 1, plant._gv, plant._mv, plant._fric)
    plant.model.kinetic_energy(phi, phi)
    plant.model.potential_energy(phi)
    kin.dpk(kin.check_strokes(np.full(3, plant.geometry.c), plant.geometry), geom=plant.geometry)


_WARM_CONTACT = []


def _warm_contact_kernels(plant: SpmPlant) -> None:
    """Call the contact's kernels once per process, when an environment is first active.

    Free space loads none of them at construction (a plant of the ROS-free loop stays as
    short to build as without a tool); the plant node loads them before its loop
    (:meth:`SpmPlant.warm_contact`), so that a plane set live never stalls it.
    """
    if _WARM_CONTACT:
        return
    _WARM_CONTACT.append(True)
    phi = np.zeros(3)
    ev = plant.environment.replace(kind='plane').vector(plant.tool,
                                                        plant.geometry.user_frame)
    substeps_in(phi, phi.copy(), phi.copy(), 1e-4, 1, plant._gv, plant._mv, plant._fric, ev)
    cl.contact_state(phi, phi, plant._gv, ev)
    cl.contact_potential(phi, plant._gv, ev)
    cl.tip_and_jacobian_of(phi, plant._gv, ev[cl.EV_TIP:cl.EV_TIP + 3])
    cl.sensor_wrench_of(phi, plant._gv, phi, plant._sensor_axes, plant._sensor_arm)
    contact_substep(phi, phi.copy(), 1e-3, ev, plant._gv, plant._mv, 0.02)


def warm_up() -> bool:
    """Compile (and cache) the simulator's kernels: one step of the default plant."""
    plant = SpmPlant()
    plant.reset()
    plant.step(np.zeros(3), 1e-3)
    plant.measured()
    plant.limit_values()
    _warm_contact_kernels(plant)
    return True


if __name__ == '__main__':
    warm_up()
    print('plant kernels compiled')
