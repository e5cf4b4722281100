"""The contact model's numbers (docs/interaction.md): accuracy, sub-steps and cost per stiffness.

``python benchmarks/contact.py`` (no ROS needed) prints one JSON object:

* ``bounce``: thrown at the default wall from home at 1 rad/s about x*, gravity thrusts held,
  0.4 s (0.9 s at 1e3 N/m): energy drift with lambda = mu = 0 [J], peak force |F| [N], and the
  change of the force history when the sub-step fraction is halved (lambda = 0.3 k, mu =
  0.3), as a fraction of the peak;
* ``pressed``: the tip held 2 mm deep by a PD about the pose (2 s), then 1000 steps timed:
  sub-steps per 1 ms step, plant step [us], F_n against k delta [N];
* ``free_step_us``: the same PD at home with the environment none;
* ``wrench_us``: ``SpmPlant.tool_wrench`` plus its CDR bytes, in contact.
"""
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from spm_control import dynamics as dyn  # noqa: E402
from spm_control import kinematics as kin  # noqa: E402
from spm_control.nodes.wire import encode_wrench_stamped  # noqa: E402
from spm_sim.contact import Environment, contact_substep, default_tool  # noqa: E402
from spm_sim.plant import SpmPlant  # noqa: E402

DT = 1e-3


def bounce(k, lam=0.0, mu=0.0, fraction=0.02, steps=400):
    """Energy (minus the thrust's work) and forces of a throw at the wall."""
    env = Environment.plane(stiffness=k, damping=lam, friction=mu, substep_fraction=fraction)
    plant = SpmPlant(damping=0.0, friction=0.0, environment=env)
    plant.reset_orientation(np.zeros(3), [1.0, 0.0, 0.0])
    fg = dyn.gravity_forces(np.zeros(3))
    a0, e0 = plant.a, plant.energy()
    drift, forces = 0.0, []
    for _ in range(steps):
        plant.step(fg, DT)
        drift = max(drift, abs(plant.energy() - fg @ (plant.a - a0) - e0))
        forces.append(plant.contact_force)
    return drift, np.array(forces)


def peak_force(forces) -> float:
    """Largest magnitude |F| [N] of a force history (n, 3), not its largest component."""
    return float(np.linalg.norm(np.asarray(forces, dtype=float), axis=1).max())


def pose_at_depth(depth):
    """Cardan angles (alpha, 0, 0) with the tip ``depth`` [m] into the default wall."""
    env = Environment.plane()
    w = -float(np.dot(env.normal, env.point))
    return np.array([math.asin((w + depth) / default_tool().tip_distance), 0.0, 0.0])


def held(env, phi):
    """Plant held at phi by gravity thrusts plus a PD; returns (plant, one step as a callable)."""
    plant = SpmPlant(environment=env)
    plant.reset_orientation(phi)
    a_c, hold = kin.ipk(phi), dyn.gravity_forces(phi)

    def step():
        a, v = plant.strokes_and_rates()
        plant.step(hold + 2e4 * (a_c - a) - 400.0 * v, DT)
    for _ in range(2000):
        step()
    return plant, step


def timed(fun, n=1000):
    """Mean wall time of fun() [us] over n calls."""
    t0 = time.perf_counter()
    for _ in range(n):
        fun()
    return (time.perf_counter() - t0) / n * 1e6


def main() -> int:
    """Print the numbers as JSON."""
    out = {'bounce': {}, 'pressed': {}}
    for k in (1e3, 1e4, 1e5, 1e6):
        steps = 900 if k < 1e4 else 400
        drift, f = bounce(k, steps=steps)
        _, f1 = bounce(k, 0.3 * k, 0.3, 0.02, steps)
        _, f2 = bounce(k, 0.3 * k, 0.3, 0.01, steps)
        out['bounce'][f'{k:g}'] = {
            'energy_drift_J': drift, 'peak_N': peak_force(f),
            'halved_substep_change': float(np.linalg.norm(f1 - f2, axis=1).max()
                                           / peak_force(f2))}
    depth = 0.002
    phi = pose_at_depth(depth)
    for k in (1e2, 1e3, 1e4, 1e5, 1e6):
        env = Environment.plane(stiffness=k, damping=0.3 * k)
        plant, step = held(env, phi)
        h = contact_substep(plant.phi, plant.phi_dot, DT, plant._ev, plant._gv, plant._mv,
                            env.substep_fraction)
        us = timed(step)
        out['pressed'][f'{k:g}'] = {
            'substeps_per_step': int(math.ceil(DT / h - 1e-9)), 'step_us': us,
            'F_n_N': float(plant.contact_force @ np.asarray(env.normal)),
            'depth_mm': plant.contact_depth * 1e3}
    free, step = held(Environment.none(), np.zeros(3))
    out['free_step_us'] = timed(step)
    plant, _ = held(Environment.plane(), phi)

    def wrench():
        f, t = plant.tool_wrench()
        encode_wrench_stamped(1, 2, 'spm_tool', f.tolist(), t.tolist())
    out['wrench_us'] = timed(wrench, 5000)
    print(json.dumps(out, indent=1))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
