"""The factors: what each one changes between the nominal robot and the plant's robot.

A factor has a *level* in SI units (0 = no error) and, for a random factor, seeded *draws*
(:func:`seed_of`: by factor, level and draw only, common random numbers).
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
from typing import Callable

import numpy as np

from spm_control import kinematics as kin
from spm_control.config import RobotModel, default_robot
from spm_control.dynamics import RigidBodyModel

from .physics import Physics, physics_from_config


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
    # every gain of the controller's: kp, ti, td of a PID; C5's natural_frequency, damping_ratio
    p.params[controller] = {k: (np.asarray(nominal[k], dtype=float)
                                * (1.0 + _uniform(rng, level))).tolist()
                            for k in nominal}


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
           'each gain of the controller per axis (Table 1 K_P, T_I, T_D; C5 omega_n, zeta) '
           'scaled by 1 +- level', _gains),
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
