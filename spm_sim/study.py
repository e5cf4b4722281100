"""Monte Carlo sensitivity study: factor definitions and one closed-loop run -> one row.

No ROS and no Dask here: ``spm_control.tools.study`` plans the runs, sends :func:`run_one`
to a Dask cluster and writes the results.  Each run is the ROS-free closed loop
``spm_sim.closed_loop.run_case`` (the controller classes the nodes run) with the
**controller on the nominal robot** (``config/robot.yaml``, Table 1 gains) and the **plant
on a perturbed one**: the plant is what the robot really is, the controller what we believe
it is.

A factor has a *level* in SI units (0 = no error) and, for a random factor, seeded *draws*:
each draw picks the error uniformly within +-level (per axis, per body, per gain), so the
level is the largest error of that draw.  Deterministic runs (level 0, quantisation) have a
single draw.  The seed of a draw depends on (factor, level, draw) only, not on the case or
the controller: every controller and both cases face the same perturbed robots (common
random numbers), so their differences are the controllers', not the dice's.

Measures (columns of :data:`COLUMNS`): the **true** final orientation error (the plant's
real pose ``plant.phi`` against the set point), what the controller **believes** (nominal
DPK of the measured strokes against the set point), the step metrics of
``spm_control.metrics`` on the true pose, the time at the thrust limit, whether the run
touched a stop and whether it stayed stable.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import sys
from importlib import metadata
from pathlib import Path
from typing import Callable

import numpy as np

from spm_control import kinematics as kin
from spm_control.config import RobotModel, case_studies, controller_parameters, default_robot
from spm_control.controllers import PID_CONTROLLERS, at_limit_of
from spm_control.dynamics import RigidBodyModel
from spm_control.metrics import SETTLING_BAND
from spm_sim.closed_loop import CASES, STEP_TIME, run_case
from spm_sim.plant import SpmPlant

#: a run is stable when, over its last STEADY_WINDOW [s], every axis moves by less than
#: the settling band (spm_control.metrics.SETTLING_BAND) of the largest step
STEADY_WINDOW = 0.5


class StudyError(ValueError):
    """A study option (factor, level, draw count, case, controller) makes no sense."""


# ---------------------------------------------------------------------------------------
# the physics a run depends on, sent with every task (a worker never reads its config/)
# ---------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True, eq=False)
class Physics:
    """The nominal robot, the cases and the controller parameters of a study, as data.

    Read once where the study starts (:func:`physics_from_config`) and sent with every task,
    so every worker simulates the same robot whatever its own ``config/`` holds.  ``cases``:
    {name: phi_D [deg] (3,)}; ``step_time`` [s]; ``params``: the ``spm_controller``
    parameters (spm.yaml) with the thrust limit ``force_limit`` [N] of robot.yaml.
    """

    robot: RobotModel
    cases: dict
    step_time: float
    params: dict

    def set_point(self, case: str) -> np.ndarray:
        """Set point phi_D [rad] of ``case``."""
        if case not in self.cases:
            raise ValueError(f'case must be one of {sorted(self.cases)}, got {case!r}')
        return np.radians(np.asarray(self.cases[case], dtype=float))

    def with_gains(self, controller: str, gains: dict) -> 'Physics':
        """Return a copy whose ``controller`` has the gains {kp, ti, td: (3,)} instead."""
        params = dict(self.params)
        params[controller] = {k: [float(x) for x in gains[k]] for k in ('kp', 'ti', 'td')}
        return dataclasses.replace(self, params=params)

    def as_plain(self) -> dict:
        """Return everything as JSON-ready lists, numbers and strings (the hashed content)."""
        return {'robot': _plain(self.robot), 'cases': _plain(self.cases),
                'step_time': float(self.step_time), 'params': _plain(self.params)}

    def digest(self) -> str:
        """SHA-256 of :meth:`as_plain` (floats in full precision, keys sorted)."""
        text = json.dumps(self.as_plain(), sort_keys=True, separators=(',', ':'))
        return hashlib.sha256(text.encode()).hexdigest()


def _plain(x):
    """Dataclasses, arrays, tuples, dicts as plain JSON values (floats exact)."""
    if dataclasses.is_dataclass(x):
        return {f.name: _plain(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (bool, str)) or x is None:
        return x
    if isinstance(x, (int, np.integer)):
        return int(x)
    return float(x)


def physics_from_config() -> Physics:
    """Return the physics of ``config/`` (robot.yaml, cases.yaml, spm.yaml's controller)."""
    robot = default_robot()
    cases, step_time = case_studies()
    params = controller_parameters()
    return Physics(robot=robot, cases=dict(cases), step_time=float(step_time), params=params)


#: packages whose versions must be the same wherever a study runs (besides dask's own)
CHECKED_PACKAGES = ('spm_control', 'numpy', 'numba', 'llvmlite', 'scipy')


def package_version() -> str | None:
    """Version of the installed spm_control distribution (None when it is not installed)."""
    try:
        return metadata.version('spm_control')
    except metadata.PackageNotFoundError:
        return None


@functools.lru_cache(maxsize=None)
def environment() -> dict:
    """Return what a result may depend on here: Python, package versions, the code.

    ``code``: SHA-256 of the source files of spm_control and spm_sim (relative path and
    bytes, sorted), so two installs of one version with different code differ too.
    """
    import spm_control
    import spm_sim
    versions = {}
    for name in CHECKED_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    h = hashlib.sha256()
    for pkg in (spm_control, spm_sim):
        root = Path(pkg.__file__).resolve().parent
        for f in sorted(root.rglob('*.py')):
            h.update(f'{pkg.__name__}/{f.relative_to(root).as_posix()}\n'.encode())
            h.update(f.read_bytes())
    return {'python': '.'.join(map(str, sys.version_info[:3])), 'packages': versions,
            'code': h.hexdigest()}


#: what a run's physics can fail with (no DPK branch, a singularity, the workspace, a diverged
#: integration): a penalised run, a row with its reason.  Anything else (TypeError,
#: NameError, AttributeError, ...) is a programming error: raised, with its traceback.
PHYSICS_FAILURES = (ValueError, ArithmeticError)
#: programming errors: never a run's data, nor a lost worker's (the tools re-raise them)
PROGRAMMING_ERRORS = (TypeError, NameError, AttributeError, LookupError, ImportError,
                      AssertionError, SyntaxError, NotImplementedError)


class EnvironmentMismatch(RuntimeError):
    """A worker's Python, packages or code differ from the client's."""


def environment_differences(mine: dict, theirs: dict) -> list[str]:
    """Return 'what: theirs != mine' for every item of ``theirs`` that differs from ``mine``."""
    out = []
    if theirs.get('python') != mine.get('python'):
        out.append(f'python {theirs.get("python")} (client: {mine.get("python")})')
    for name, v in mine.get('packages', {}).items():
        w = theirs.get('packages', {}).get(name)
        if w != v:
            out.append(f'{name} {w or "missing"} (client: {v or "missing"})')
    if theirs.get('code') != mine.get('code'):
        out.append(f'code sha256 {str(theirs.get("code"))[:12]} (client: '
                   f'{str(mine.get("code"))[:12]}): another version of spm_control/spm_sim')
    return out


# ---------------------------------------------------------------------------------------
# factors: what each one changes between the nominal robot and the plant's robot
# ---------------------------------------------------------------------------------------

@dataclasses.dataclass
class Perturbation:
    """What one draw changes: the plant's robot and keyword arguments, the gains."""

    robot: RobotModel
    plant: dict = dataclasses.field(default_factory=dict)
    params: dict = dataclasses.field(default_factory=dict)
    nominal_params: dict = dataclasses.field(default_factory=dict)   # the controllers'


def _uniform(rng, level, n=3):
    return level * rng.uniform(-1.0, 1.0, n)


def _encoder_offset(p: Perturbation, rng, level, controller):
    p.plant['stroke_offsets'] = _uniform(rng, level)


def _geometry(p: Perturbation, rng, level, controller):
    dc, dd = _uniform(rng, level, 2)
    g = p.robot.geometry
    # b_max is the prismatic stroke at home (= d, robot.yaml): it moves with d
    geom = g.replace(c=g.c + dc, d=g.d + dd, b_max=g.b_max + max(dd, 0.0))
    p.robot = dataclasses.replace(p.robot, geometry=geom)


def _tilted(axis, angle, beta):
    """Return the unit vector at ``angle`` [rad] from ``axis``, towards ``beta`` around it."""
    u = np.cross(axis, [0.0, 0.0, 1.0] if abs(axis[2]) < 0.9 else [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    return math.cos(angle) * axis + math.sin(angle) * (math.cos(beta) * u + math.sin(beta) * v)


def _axes(p: Perturbation, rng, level, controller):
    g = p.robot.geometry
    beta = rng.uniform(0.0, 2.0 * math.pi, 3)
    tilt = level * rng.uniform(0.0, 1.0, 3)
    axes = np.column_stack([_tilted(np.asarray(g.axes)[:, i], tilt[i], beta[i])
                            for i in range(3)])
    p.robot = dataclasses.replace(p.robot, geometry=g.replace(axes=axes))


def _masses(p: Perturbation, rng, level, controller):
    m = p.robot.masses
    names = ('slider_mass', 'link1_mass', 'link2_mass', 'platform_mass', 'link1_cg_radius',
             'link1_inertia', 'link2_cg_offset', 'link2_inertia', 'platform_cg_distance')
    scale = 1.0 + _uniform(rng, level, len(names) + 3)
    changes = {n: getattr(m, n) * s for n, s in zip(names, scale)}
    changes['platform_inertia'] = tuple(float(v) for v in
                                        np.asarray(m.platform_inertia) * scale[-3:])
    p.robot = dataclasses.replace(p.robot, masses=dataclasses.replace(m, **changes))


def _friction(p: Perturbation, rng, level, controller):
    fr = p.robot.friction
    s_visc, s_coul = 2.0 ** _uniform(rng, level, 2)
    p.plant['damping'] = fr.viscous * s_visc
    p.plant['friction'] = fr.coulomb * s_coul


def _gains(p: Perturbation, rng, level, controller):
    nominal = p.nominal_params[controller]
    p.params[controller] = {k: (np.asarray(nominal[k], dtype=float)
                                * (1.0 + _uniform(rng, level))).tolist()
                            for k in ('kp', 'ti', 'td')}


def _noise(p: Perturbation, rng, level, controller):
    p.plant['encoder_noise'] = level
    p.plant['seed'] = int(rng.integers(2**31))


def _quantisation(p: Perturbation, rng, level, controller):
    p.plant['encoder_resolution'] = level


@dataclasses.dataclass(frozen=True)
class Factor:
    """One source of error: its unit, full scale and how a draw is applied."""

    name: str
    unit: str                  # SI unit of the level
    full_scale: float          # the largest default level [unit]
    display: tuple             # (multiplier, unit) for tables and figures
    random: bool               # draws differ (False: one draw per level)
    description: str
    apply: Callable = dataclasses.field(repr=False, compare=False)

    def available(self) -> bool:
        """Tell whether the core models this factor (tilted axes: see core_models_axes)."""
        return core_models_axes() if self.name == 'axes' else True


@functools.lru_cache(maxsize=None)
def core_models_axes() -> bool:
    """Tell whether kinematics and dynamics honour ``Geometry.axes`` (tilted cylinder axes).

    Checked by behaviour, not by the field's presence: a 0.5 deg tilt must change the strokes
    (IPK) and the gravity thrusts at a test pose.
    """
    robot = default_robot()
    if 'axes' not in {f.name for f in dataclasses.fields(robot.geometry)}:
        return False
    g = robot.geometry
    axes = np.column_stack([_tilted(np.asarray(g.axes)[:, i], math.radians(0.5), 1.0)
                            for i in range(3)])
    tilted = dataclasses.replace(robot, geometry=g.replace(axes=axes))
    phi = np.radians([5.0, -5.0, 5.0])
    moved = np.abs(kin.ipk(phi, tilted.geometry) - kin.ipk(phi, g)).max() > 1e-6
    weighs = np.abs(RigidBodyModel(tilted).gravity_forces(phi)
                    - RigidBodyModel(robot).gravity_forces(phi)).max() > 1e-6
    return bool(moved and weighs)


FACTORS = {f.name: f for f in (
    Factor('encoder_offset', 'm', 1e-3, (1e3, 'mm'), True,
           'encoder calibration offset, each axis uniform in +-level', _encoder_offset),
    Factor('geometry', 'm', 1e-3, (1e3, 'mm'), True,
           'home stroke c and U-joint radius d, each uniform in +-level', _geometry),
    Factor('axes', 'rad', math.radians(0.5), (180.0 / math.pi, 'deg'), True,
           'cylindrical axes tilted by up to level, each in a random direction', _axes),
    Factor('mass', '1', 0.2, (100.0, '%'), True,
           'every mass, inertia and centre-of-gravity distance scaled by 1 +- level',
           _masses),
    Factor('friction', 'log2', 1.0, (1.0, 'log2 ratio'), True,
           'viscous damping and Coulomb friction scaled by 2**(+-level)', _friction),
    Factor('gains', '1', 0.2, (100.0, '%'), True,
           'each Table 1 gain (K_P, T_I, T_D per axis) scaled by 1 +- level', _gains),
    Factor('encoder_noise', 'm', 10e-6, (1e6, 'um'), True,
           'white noise of standard deviation level on the measured strokes', _noise),
    Factor('quantisation', 'm', 10e-6, (1e6, 'um'), False,
           'measured strokes quantised to level', _quantisation),
)}


def available_factors() -> list[str]:
    """Names of the factors the core can model, in table order."""
    return [n for n, f in FACTORS.items() if f.available()]


def seed_of(factor: str, level: float, draw: int) -> int:
    """Deterministic 63-bit seed of one draw (the same on every machine and Python)."""
    text = f'{factor}/{float(level)!r}/{int(draw)}'
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], 'big') >> 1


def perturbation(factor: str, level: float, seed: int, controller: str,
                 physics: Physics | None = None) -> Perturbation:
    """Return the perturbed robot, plant arguments and gains of one draw (level 0: nominal).

    physics: the nominal robot and gains (default :func:`physics_from_config`).
    """
    return combined_perturbation([(factor, level, seed)], controller, physics)


def combined_perturbation(draws, controller: str, physics: Physics | None = None
                          ) -> Perturbation:
    """Apply several factors' draws, ``[(factor, level, seed), ...]`` in order, to one robot."""
    physics = physics or physics_from_config()
    p = Perturbation(robot=physics.robot, nominal_params=physics.params)
    for factor, level, seed in draws:
        if level != 0.0:
            FACTORS[factor].apply(p, np.random.default_rng(seed), float(level), controller)
    return p


# ---------------------------------------------------------------------------------------
# runs
# ---------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One run: which case, controller, factor, level [SI] and draw."""

    case: str
    controller: str
    factor: str
    level: float
    draw: int
    duration: float = 4.0
    dt: float = 1e-3

    @property
    def seed(self) -> int:
        """Seed of this run's draw, see :func:`seed_of`."""
        return seed_of(self.factor, self.level, self.draw)

    def identity(self) -> tuple:
        """Return what the result depends on: the level-0 runs of a case and controller are one."""
        if self.level == 0.0:
            return (self.case, self.controller, 'nominal', 0.0, 0, self.duration, self.dt)
        return (self.case, self.controller, self.factor, self.level, self.draw,
                self.duration, self.dt)


def plan(factors, levels, draws: int, cases, controllers, duration: float = 4.0,
         dt: float = 1e-3) -> list[RunSpec]:
    """Every run of a study; ``levels`` are fractions (0..) of each factor's full scale.

    Raises StudyError naming the bad option and value.
    """
    factors, cases, controllers = list(factors), list(cases), list(controllers)
    known = available_factors()
    for name in factors:
        if name not in FACTORS:
            raise StudyError(f'unknown factor {name!r}; known: {", ".join(known)}')
        if name not in known:
            raise StudyError(f'factor {name!r} is not modelled by this core '
                             f'(the kinematics and dynamics ignore Geometry.axes); '
                             f'available: {", ".join(known)}')
    for case in cases:
        if case not in CASES:
            raise StudyError(f'unknown case {case!r}; known: {", ".join(sorted(CASES))}')
    for ctrl in controllers:
        if ctrl not in PID_CONTROLLERS:       # C4's map against a plane: contact_map
            raise StudyError(f'unknown controller {ctrl!r}; known: {", ".join(PID_CONTROLLERS)}')
    levels = [float(v) for v in levels]
    for v in levels:
        if not (math.isfinite(v) and 0.0 <= v <= 10.0):
            raise StudyError(f'a level must be a fraction of full scale in [0, 10], got {v}')
    for name, seq in (('factors', factors), ('levels', levels), ('cases', cases),
                      ('controllers', controllers)):
        if not seq:
            raise StudyError(f'{name} must not be empty')
        if len(set(seq)) != len(seq):
            raise StudyError(f'{name} has a repeated value: {seq}')
    if int(draws) != draws or draws < 1:
        raise StudyError(f'draws must be an integer >= 1, got {draws}')
    if not (math.isfinite(duration) and duration > STEP_TIME + STEADY_WINDOW):
        raise StudyError(f'duration must exceed {STEP_TIME + STEADY_WINDOW} s '
                         f'(step at {STEP_TIME} s, then the steady window), got {duration}')
    specs = []
    for case in cases:
        for ctrl in controllers:
            for name in factors:
                f = FACTORS[name]
                for frac in sorted(levels):
                    level = float(frac * f.full_scale)
                    n = int(draws) if (f.random and level != 0.0) else 1
                    specs += [RunSpec(case, ctrl, name, level, k, duration, dt)
                              for k in range(n)]
    return specs


def first_stop_time(plant: SpmPlant, t, phi) -> float | None:
    """Time [s] of the first sample at which the plant rests on a hard stop, None if never.

    Stops: strokes and prismatic strokes, link-1 rotations, U-joint spins (SpmPlant).  The
    plant projects a state that reaches a stop onto it, so a contact shows in the samples.
    """
    touching = np.flatnonzero(plant.limit_values_many(phi).max(axis=1) > -1e-9)
    return float(t[touching[0]]) if touching.size else None


def _angle_deg(phi, phi_d) -> float:
    """Geodesic angle [deg] between the orientations phi and phi_d (user frame).

    atan2(|axial part|, trace part) of R_d^T R: exact also for tiny angles, where the
    arccos of the trace loses half the digits.
    """
    r = kin.cardan_rotation(phi_d).T @ kin.cardan_rotation(phi)
    sin = 0.5 * math.sqrt((r[2, 1] - r[1, 2])**2 + (r[0, 2] - r[2, 0])**2
                          + (r[1, 0] - r[0, 1])**2)
    return math.degrees(math.atan2(sin, 0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0)))


COLUMNS = ('case', 'controller', 'factor', 'level', 'unit', 'draw', 'seed',
           'true_error_deg', 'believed_error_deg', 'invisible_error_deg', 'final_error_deg',
           'phi_x', 'phi_y', 'phi_z', 'settling_time',
           'overshoot', 'peak_force', 'time_saturated', 'thrust_ripple', 'settled',
           'off_stops', 'stable', 'reason')


def run_one(spec: RunSpec, physics: Physics | None = None) -> dict:
    """Run one spec and return its row (COLUMNS); a failure is a row with its reason.

    ``true_error_deg``: angle between the plant's real final pose and the set point;
    ``believed_error_deg``: the same for the pose the controller infers (nominal DPK of the
    measured strokes); ``invisible_error_deg``: angle between the real and the believed
    pose (what no joint-sensor controller can see); ``final_error_deg``: worst Cardan-axis
    error of the real pose (the ``final_error`` of step_metrics); ``phi_x, phi_y, phi_z``:
    the real final pose [rad]; settling_time [s], overshoot [1] and peak_force [N] of
    step_metrics on the real pose; time_saturated [s] with any thrust at the limit after the
    step; thrust_ripple [N]: largest standard deviation of an applied thrust over the last
    STEADY_WINDOW (what noise and quantisation cost the drives); off_stops: no hard stop
    touched; stable: finished, off the stops and at rest (every axis within
    SETTLING_BAND of the step over the last STEADY_WINDOW).  physics: the nominal robot,
    cases and gains (default :func:`physics_from_config`, i.e. this machine's config/).
    """
    row = {'case': spec.case, 'controller': spec.controller, 'factor': spec.factor,
           'level': spec.level, 'unit': FACTORS[spec.factor].unit, 'draw': spec.draw,
           'seed': spec.seed}
    row.update({c: math.nan for c in COLUMNS if c not in row})
    row.update(settled=False, off_stops=False, stable=False, reason='')
    try:
        physics = physics or physics_from_config()
        p = perturbation(spec.factor, spec.level, spec.seed, spec.controller, physics)
        row.update(measure(spec.case, spec.controller, p, physics, spec.duration, spec.dt))
    except PHYSICS_FAILURES as exc:   # a failing run is data: recorded, never raised
        row['reason'] = f'{type(exc).__name__}: {exc}'.replace('\n', ' ')
    return row


@functools.lru_cache(maxsize=8)
def _model(robot: RobotModel) -> RigidBodyModel:
    """Return the controllers' rigid-body model of the nominal robot (once per robot)."""
    return RigidBodyModel(robot)


def check_environment(expect: dict | None) -> None:
    """Raise EnvironmentMismatch when this process differs from ``expect`` (environment())."""
    if expect is not None:
        diff = environment_differences(expect, environment())
        if diff:
            raise EnvironmentMismatch('this worker differs from the client: ' + '; '.join(diff))


def run_batch(specs, physics: Physics | None = None, expect: dict | None = None) -> list[dict]:
    """Run several specs in one task (fewer, longer Dask tasks): their rows, in order.

    expect: the client's :func:`environment`; a worker that differs raises
    EnvironmentMismatch before any run (its numbers would not be the client's).
    """
    check_environment(expect)
    return [run_one(spec, physics) for spec in specs]


def measure(case: str, controller: str, p: Perturbation, physics: Physics, duration: float,
            dt: float = 1e-3) -> dict:
    """Run ``controller`` (nominal model, gains p.params over physics') on the plant p.robot.

    Returns the measured columns of :data:`COLUMNS` (see :func:`run_one`).
    """
    plant = SpmPlant(robot=p.robot, **p.plant)       # the thrust limit: the robot's
    phi_d = physics.set_point(case)
    params = {**physics.params, **p.params}
    run = run_case(case, controller, duration=duration, dt=dt, step_time=physics.step_time,
                   params=params, plant=plant, model=_model(physics.robot), phi_d=phi_d)
    m = run.metrics(physics.step_time)
    a_meas, _ = plant.measured()
    believed = kin.dpk(a_meas, geom=physics.robot.geometry, hint=phi_d)   # the nominal view
    after = run.t >= physics.step_time
    sat = np.any(at_limit_of(run.thrust[after], plant.force_limit * (1.0 - 1e-12)), axis=1)
    late = run.t >= run.t[-1] - STEADY_WINDOW
    window = run.phi[late]
    step = float(np.abs(phi_d).max())
    resting = bool(np.all(np.ptp(window, axis=0) <= SETTLING_BAND * step))
    reasons = []
    stop = first_stop_time(plant, run.t, run.phi)
    if stop is not None:
        reasons.append(f'hard stop touched at t = {stop:.3f} s')
    if not resting:
        reasons.append(f'still moving: {math.degrees(float(np.ptp(window, axis=0).max())):.3f}'
                       f' deg peak to peak in the last {STEADY_WINDOW} s')
    return {'true_error_deg': _angle_deg(run.phi[-1], phi_d),
            'believed_error_deg': _angle_deg(believed, phi_d),
            'invisible_error_deg': _angle_deg(run.phi[-1], believed),
            'final_error_deg': math.degrees(m['final_error']),
            'phi_x': float(run.phi[-1, 0]), 'phi_y': float(run.phi[-1, 1]),
            'phi_z': float(run.phi[-1, 2]),
            'settling_time': m['settling_time'], 'overshoot': m['overshoot'],
            'peak_force': m['peak_force'], 'time_saturated': float(sat.sum() * dt),
            'thrust_ripple': float(run.thrust[late].std(axis=0).max()),
            'settled': m['settled'], 'off_stops': stop is None,
            'stable': not reasons, 'reason': '; '.join(reasons)}


# ---------------------------------------------------------------------------------------
# summary: percentiles per (case, controller, factor, level), sensitivity at full scale
# ---------------------------------------------------------------------------------------

PERCENTILES = (5, 50, 95)


def _num(x):
    """Return a float for JSON: 6 significant digits, at most 9 decimals; None for NaN."""
    x = float(x)
    return float(f'{round(x, 9):.6g}') if math.isfinite(x) else None


def _stats(values) -> dict:
    """p5, p50, p95 and max of the finite values (None when there are none)."""
    v = np.asarray([x for x in values if math.isfinite(x)], dtype=float)
    if v.size == 0:
        return {**{f'p{q}': None for q in PERCENTILES}, 'max': None}
    return {**{f'p{q}': _num(np.percentile(v, q)) for q in PERCENTILES}, 'max': _num(v.max())}


def group_rows(rows) -> dict:
    """Rows by (case, controller, factor, level), each list in draw order."""
    groups = {}
    for r in sorted(rows, key=row_order):
        groups.setdefault((r['case'], r['controller'], r['factor'], r['level']), []).append(r)
    return groups


def row_order(r) -> tuple:
    """Sort key of a row: case, controller, factor (table order), level, draw."""
    return (r['case'], r['controller'], list(FACTORS).index(r['factor']), r['level'],
            r['draw'])


#: controllers whose p95 shifts differ by less than this (fraction, or TIE_DEG) are tied
TIE_FRACTION = 0.1
TIE_DEG = 0.005


def most_sensitive(p95: dict) -> str:
    """Name the controller with the largest p95 shift, or the tied ones joined by '='.

    Tied (e.g. 'C1=C3'): within TIE_FRACTION of the largest or TIE_DEG [deg] of it.
    """
    vals = {c: (v if v is not None else math.inf) for c, v in p95.items()}
    top = max(vals.values())
    near = [c for c, v in vals.items() if top - v <= max(TIE_FRACTION * top, TIE_DEG)]
    return '='.join(sorted(near))


def _shift(row, pose) -> float:
    """Angle [deg] between a row's real final pose and ``pose`` (NaN when either is)."""
    phi = [row[k] for k in ('phi_x', 'phi_y', 'phi_z')]
    if not all(math.isfinite(v) for v in phi + list(pose)):
        return math.nan
    return _angle_deg(np.array(phi), np.array(pose))


def summarise(rows, options: dict) -> dict:
    """Summarise the rows (JSON-ready, deterministic for the same rows and options).

    ``groups``: per (case, controller, factor, level) the count, stable count, percentiles
    of the true, believed and invisible errors, of the *shift* (the angle between the real
    final pose and the same controller's nominal final pose: how far the factor moves
    where the robot really ends up), of the increase of the true error over the nominal
    run, and of the step metrics.  ``sensitivity``: per factor and case, at the largest
    level, the p50/p95 shift per controller and which controller moves most.
    """
    groups = group_rows(rows)
    nominal = {}
    for (case, ctrl, _, level), rs in groups.items():
        if level == 0.0:
            nominal[(case, ctrl)] = rs[0]
    out_groups = []
    for (case, ctrl, factor, level), rs in groups.items():
        nom = nominal.get((case, ctrl), {})
        base = nom.get('true_error_deg', math.nan)
        pose = [nom.get(k, math.nan) for k in ('phi_x', 'phi_y', 'phi_z')]
        out_groups.append({
            'case': case, 'controller': ctrl, 'factor': factor, 'level': _num(level),
            'runs': len(rs), 'stable': sum(bool(r['stable']) for r in rs),
            'off_stops': sum(bool(r['off_stops']) for r in rs),
            'true_error_deg': _stats(r['true_error_deg'] for r in rs),
            'believed_error_deg': _stats(r['believed_error_deg'] for r in rs),
            'invisible_error_deg': _stats(r['invisible_error_deg'] for r in rs),
            'shift_deg': _stats(_shift(r, pose) for r in rs),
            'increase_deg': _stats(r['true_error_deg'] - base for r in rs),
            'settling_time': _stats(r['settling_time'] for r in rs),
            'overshoot': _stats(r['overshoot'] for r in rs),
            'peak_force': _stats(r['peak_force'] for r in rs),
            'time_saturated': _stats(r['time_saturated'] for r in rs),
            'thrust_ripple': _stats(r['thrust_ripple'] for r in rs),
            'reasons': sorted({r['reason'].split(':')[0] for r in rs if r['reason']}),
        })
    sensitivity = {}
    for factor in dict.fromkeys(g['factor'] for g in out_groups):
        for case in dict.fromkeys(g['case'] for g in out_groups):
            mine = [g for g in out_groups if g['factor'] == factor and g['case'] == case]
            top = max(g['level'] for g in mine)
            at = {g['controller']: g for g in mine if g['level'] == top}
            entry = {'level': top, 'controllers': {
                c: {'shift_p50_deg': g['shift_deg']['p50'],
                    'shift_p95_deg': g['shift_deg']['p95'],
                    'increase_p95_deg': g['increase_deg']['p95'],
                    'true_error_p95_deg': g['true_error_deg']['p95'],
                    'believed_error_p95_deg': g['believed_error_deg']['p95'],
                    'invisible_p95_deg': g['invisible_error_deg']['p95'],
                    'settling_p95_s': g['settling_time']['p95'],
                    'overshoot_p95': g['overshoot']['p95'],
                    'ripple_p95_N': g['thrust_ripple']['p95'],
                    'stable_fraction': _num(g['stable'] / g['runs'])}
                for c, g in at.items()}}
            entry['most_sensitive'] = most_sensitive(
                {c: g['shift_deg']['p95'] for c, g in at.items()}) if top > 0 else None
            sensitivity.setdefault(factor, {})[case] = entry
    return {
        'options': options,
        'factors': {n: {'unit': FACTORS[n].unit, 'full_scale': FACTORS[n].full_scale,
                        'random': FACTORS[n].random, 'description': FACTORS[n].description}
                    for n in dict.fromkeys(r['factor'] for r in rows)},
        'runs': len(rows),
        'failed': sum(1 for r in rows if not math.isfinite(r['true_error_deg'])),
        'unstable': sum(1 for r in rows if not r['stable']),
        'nominal': {f'{case} {ctrl}': {k: _num(r[k]) for k in
                                       ('true_error_deg', 'believed_error_deg',
                                        'settling_time', 'overshoot', 'peak_force')}
                    for (case, ctrl), r in sorted(nominal.items())},
        'groups': out_groups,
        'sensitivity': sensitivity,
    }
