"""ROS-free closed loop: a controller of spm_control driving SpmPlant step by step.

For fast tests and tuning; the ROS graph (issue 5) runs the same core objects in separate
processes.  ``run_case('A', 'C1')`` reproduces case study A of the paper: the robot at rest
at home, held by the controller, the set point of eq. (16) applied as a step at t = 0.5 s.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from spm_control.config import CASES, STEP_TIME, case_set_point, node_parameters
from spm_control.controllers import RobotState, controller_from_params
from spm_control.metrics import step_metrics
from spm_control.trajectory import ReferenceSampler, Segment
from spm_sim.plant import SpmPlant

__all__ = ['CASES', 'STEP_TIME', 'Run', 'run_case', 'set_point']   # cases: config/cases.yaml


@dataclasses.dataclass
class Run:
    """Signals of one closed-loop run, sampled every dt (SI units)."""

    controller: str
    case: str
    phi_d: np.ndarray
    t: np.ndarray
    a: np.ndarray
    phi: np.ndarray
    a_d: np.ndarray
    thrust: np.ndarray
    command: np.ndarray
    gravity: np.ndarray
    integral: np.ndarray
    singularity: np.ndarray

    def metrics(self, step_time: float = STEP_TIME) -> dict:
        """step_metrics of this run."""
        return step_metrics(self.t, self.phi, self.phi_d, self.thrust, step_time)


def set_point(case: str) -> np.ndarray:
    """Set point phi_D [rad] of case 'A' or 'B' (config/cases.yaml)."""
    return case_set_point(case)


def run_case(case: str = 'A', controller: str = 'C1', duration: float = 3.0, dt: float = 1e-3,
             step_time: float = STEP_TIME, params: dict | None = None, profile: str = 'step',
             profile_duration: float = 0.0, plant: SpmPlant | None = None) -> Run:
    """Run one case study without ROS and return its signals."""
    p = dict(node_parameters('spm_controller'))
    p.update(params or {})
    ctrl = controller_from_params(p, controller)
    plant = plant or SpmPlant(force_limit=p['force_limit'])
    plant.reset()
    phi_d = set_point(case)
    sampler = ReferenceSampler()
    home = np.zeros(3)
    sampler.hold(home)
    sampler.set_segment(Segment(t0=step_time, duration=profile_duration, start=home,
                                goal=phi_d, profile=profile))
    n = int(math.ceil(duration / dt - 1e-9))
    rows = np.zeros((n, 20))
    a_meas, v_meas = plant.measured()
    ref = sampler.sample(0.0)
    ctrl.reset(RobotState(a_meas, v_meas, 0.0), ref)
    for k in range(n):
        t = plant.time
        a_meas, v_meas = plant.measured()
        ref = sampler.sample(t)
        out = ctrl.update(RobotState(a_meas, v_meas, t), ref, dt)
        plant.step(out.thrust, dt)
        rows[k] = np.concatenate([[plant.time], plant.a, plant.phi, ref.a, plant.applied_force,
                                  out.thrust, out.gravity, [out.singularity]])
    return Run(controller=controller, case=case, phi_d=phi_d, t=rows[:, 0], a=rows[:, 1:4],
               phi=rows[:, 4:7], a_d=rows[:, 7:10], thrust=rows[:, 10:13],
               command=rows[:, 13:16], gravity=rows[:, 16:19],
               integral=np.zeros((n, 3)), singularity=rows[:, 19])


def main(argv=None) -> int:
    """Print the metrics of every controller on both cases (``python -m spm_sim.closed_loop``)."""
    import argparse
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--duration', type=float, default=3.0)
    ns = ap.parse_args(argv)
    print(f'{"case":4} {"ctrl":4} {"settle[s]":>9} {"overshoot":>9} {"peakF[N]":>8} '
          f'{"final[deg]":>10} {"impulse[Ns]":>11}')
    for case in CASES:
        for name in ('C1', 'C2', 'C3'):
            m = run_case(case, name, duration=ns.duration).metrics()
            print(f'{case:4} {name:4} {m["settling_time"]:9.3f} {m["overshoot"]:9.3f} '
                  f'{m["peak_force"]:8.1f} {math.degrees(m["final_error"]):10.3f} '
                  f'{m["early_impulse"]:11.2f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
