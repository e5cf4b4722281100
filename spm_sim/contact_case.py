"""ROS-free case study C: the tool approaches the plane, presses with a set force, releases.

``run_contact_case('C4', env_stiffness=1e4)`` steps a controller of spm_control and SpmPlant
with the plane of robot.yaml (``environment``) through the timeline of cases.yaml
(``contact_case: C``); the controller reads the simulated F/T sensor each step, as the ROS
graph does.  Every controller runs on the Python path (the compiled loop of closed_loop is
for free space).  ``python -m spm_sim.contact_case`` prints the metrics of C3 and C4 at
1e3, 1e4 and 1e5 N/m.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from spm_control import kinematics as kin
from spm_control.config import contact_cases, controller_parameters, default_robot
from spm_control.controllers import C3, C4, RobotState, controller_from_params, tool_geometry
from spm_control.metrics import contact_metrics
from spm_control.trajectory import ReferenceSampler, Segment
from spm_sim.contact import Environment
from spm_sim.plant import SpmPlant

#: columns of a run's rows: t, phi (3), thrust (3), F_n sensed, |F| sensed, depth, F_d, push,
#: guard
_T, _PHI, _THR, _FN, _FABS, _DEPTH, _FD, _PUSH, _GUARD, _NCOL = 0, 1, 4, 7, 8, 9, 10, 11, 12, 13


@dataclasses.dataclass
class ContactRun:
    """Signals of one run of case C, sampled every dt (SI units, base frame)."""

    controller: str
    env_stiffness: float
    force_setpoint: float
    spec: dict
    max_contact_force: float
    t: np.ndarray
    phi: np.ndarray
    thrust: np.ndarray
    f_normal: np.ndarray       # sensed force along the plane's normal [N]
    f_abs: np.ndarray          # |F| sensed [N]
    depth: np.ndarray          # true penetration [m]
    f_demand: np.ndarray       # the set force in effect [N]
    push: np.ndarray           # C4's normal force demand [N] (NaN for C1-C3)
    guard: np.ndarray          # the contact guard held (C1-C3) or saturated (C4)

    def metrics(self) -> dict:
        """contact_metrics of this run (the sensed force)."""
        return contact_metrics(self.t, self.f_normal, self.f_abs, self.force_setpoint,
                               self.spec['press_time'], self.spec['release_time'],
                               self.max_contact_force)


def pose_at_gap(gap: float, point, normal, tip_home, geom=None) -> np.ndarray:
    """Return the pose phi [rad] whose tip is ``gap`` [m] from the plane (< 0: past it).

    The rotation is about a = p_0 x (-n) (the tip moves towards the plane), n . (p - point)
    = gap solved by bisection within 40 deg.
    """
    n = np.asarray(normal, dtype=float)
    p0 = np.asarray(tip_home, dtype=float)
    axis = np.cross(p0, -n)
    axis /= np.linalg.norm(axis)
    q = (geom or default_robot().geometry).user_frame

    def height(alpha):
        return float(n @ (kin.rotation_vector_exp(alpha * axis) @ p0 - point)) - gap

    lo, hi = 0.0, math.radians(40.0)
    if height(lo) < 0.0 or height(hi) > 0.0:
        raise ValueError(f'no rotation within 40 deg about {axis} brings the tip to {gap} m '
                         'from the plane')
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if height(mid) > 0.0 else (lo, mid)
    rot = kin.rotation_vector_exp(0.5 * (lo + hi) * axis)
    return kin.cardan_angles(np.asarray(q).T @ rot @ np.asarray(q))


def case_environment(env_stiffness: float | None = None) -> Environment:
    """Return the plane of robot.yaml (kind plane), its stiffness replaced when given [N/m]."""
    changes = {'kind': 'plane'}
    if env_stiffness is not None:
        changes['stiffness'] = float(env_stiffness)
    return Environment.from_config(**changes)


def case_poses(spec: dict, env: Environment, geom=None) -> tuple[np.ndarray, np.ndarray]:
    """(approach pose: tip ``gap`` short of the plane, press pose: ``position_depth`` past it)."""
    tip = tool_geometry()['tip']
    point, normal = np.asarray(env.point, float), np.asarray(env.normal, float)
    return (pose_at_gap(spec['gap'], point, normal, tip, geom),
            pose_at_gap(-spec['position_depth'], point, normal, tip, geom))


def run_contact_case(controller: str = C4, env_stiffness: float | None = None,
                     force_setpoint: float | None = None, params: dict | None = None,
                     dt: float = 1e-3, case: str = 'C', plant: SpmPlant | None = None
                     ) -> ContactRun:
    """Run case C without ROS and return its signals (see the module docstring)."""
    spec = dict(contact_cases()[case])
    f_d = spec['force_setpoint'] if force_setpoint is None else float(force_setpoint)
    p = controller_parameters(params)
    ctrl = controller_from_params(p, controller)
    env = case_environment(env_stiffness)
    plant = plant or SpmPlant(force_limit=p['force_limit'], environment=env)
    plant.reset()
    approach, press = case_poses(spec, env, ctrl.geom)
    sampler = ReferenceSampler(ctrl.geom)
    home = np.zeros(3)
    sampler.hold(home)
    sampler.set_segment(Segment(t0=spec['approach_time'], duration=spec['approach_duration'],
                                start=home, goal=approach, profile='quintic'))
    force_loop = hasattr(ctrl, 'set_force_setpoint')
    n = int(math.ceil(spec['duration'] / dt - 1e-9))
    rows = np.zeros((n, _NCOL))
    phase = 'approach'
    normal = np.asarray(env.normal, dtype=float)
    s0 = tool_geometry()['sensor']
    a, v = plant.measured()
    ctrl.reset(RobotState(a, v, plant.time, _wrench(plant)), sampler.sample(plant.time))
    for k in range(n):
        t = plant.time
        if phase == 'approach' and t >= spec['press_time'] - 1e-9:
            phase = 'press'
            if force_loop:
                ctrl.set_force_setpoint(f_d)
            else:
                sampler.set_segment(Segment(t0=t, duration=0.0, start=approach, goal=press,
                                            profile='step'), t)
        elif phase == 'press' and t >= spec['release_time'] - 1e-9:
            phase = 'release'
            if force_loop:
                ctrl.set_force_setpoint(0.0)
            else:
                sampler.set_segment(Segment(t0=t, duration=0.0, start=press, goal=approach,
                                            profile='step'), t)
        a, v = plant.measured()
        w = _wrench(plant)
        out = ctrl.update(RobotState(a, v, t, w), sampler.sample(t), dt)
        plant.step(out.thrust, dt)
        w = _wrench(plant)
        f_base = kin.base_rotation(plant.phi, ctrl.geom) @ (s0 @ w[:3])
        r = rows[k]
        r[_T], r[_PHI:_PHI + 3], r[_THR:_THR + 3] = plant.time, plant.phi, plant.applied_force
        r[_FN], r[_FABS], r[_DEPTH] = normal @ f_base, np.linalg.norm(w[:3]), plant.contact_depth
        r[_FD] = f_d if phase == 'press' else 0.0
        r[_PUSH], r[_GUARD] = out.force_demand, out.guard
    return ContactRun(controller=controller, env_stiffness=float(env.stiffness),
                      force_setpoint=f_d, spec=spec, max_contact_force=ctrl.max_contact_force,
                      t=rows[:, _T], phi=rows[:, _PHI:_PHI + 3], thrust=rows[:, _THR:_THR + 3],
                      f_normal=rows[:, _FN], f_abs=rows[:, _FABS], depth=rows[:, _DEPTH],
                      f_demand=rows[:, _FD], push=rows[:, _PUSH], guard=rows[:, _GUARD] > 0.5)


def _wrench(plant: SpmPlant) -> np.ndarray:
    """Return the F/T sensor reading (6,) [N, N m], frame spm_tool."""
    f, m = plant.tool_wrench()
    return np.concatenate([f, m])


def main(argv=None) -> int:
    """Print case C's metrics for C3 and C4 at three stiffnesses."""
    import argparse
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--stiffness', type=float, nargs='*', default=[1e3, 1e4, 1e5])
    ap.add_argument('--controllers', nargs='*', default=[C3, C4])
    ns = ap.parse_args(argv)
    print(f'{"ctrl":4} {"k[N/m]":>8} {"overshoot":>9} {"settle[s]":>9} {"error":>7} '
          f'{"losses":>6} {"peak[N]":>8}')
    for name in ns.controllers:
        for k in ns.stiffness:
            m = run_contact_case(name, k).metrics()
            print(f'{name:4} {k:8.0e} {m["contact_force_overshoot"]:9.3f} '
                  f'{m["contact_settling_time"]:9.3f} {m["contact_force_error"]:7.4f} '
                  f'{m["contact_losses"]:6d} {m["peak_contact_force"]:8.1f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
