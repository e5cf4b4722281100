"""Compile (and cache) the core's numba kernels once, so that no node pays for it in its loop.

``make setup`` runs ``python -m spm_control.warmup``; the nodes also call :func:`warm_up` at
start-up (a cache hit then costs milliseconds).  The simulator warms its own kernels
(``python -m spm_sim.plant``).
"""
from __future__ import annotations

import numpy as np

from ._jit import ENABLED


def warm_up() -> bool:
    """Run every core kernel once; returns False when numba is off (plain Python)."""
    from . import kinematics as kin
    from .config import controller_parameters
    from .controllers import CONTROLLER_NAMES, RobotState, controller_from_params
    from .dynamics import default_model
    from .trajectory import ReferenceSampler
    if not ENABLED:
        return False
    model = default_model()
    phi = np.radians([-5.0, 3.0, 2.0])
    a = kin.ipk(phi)
    kin.dpk(a, hint=np.zeros(3))
    kin.dpk(a)
    kin.dpk_solutions(a)                  # dpk_all, stroke and rotation checks
    kin.workspace_violations(phi)
    kin.singularity_measure(phi)
    kin.geometric_jacobian(phi)
    kin.rate_matrix(phi)
    kin.cardan_angles(kin.cardan_rotation(phi))
    kin.actuator_strokes(kin.base_rotation(phi)[None])
    model.evaluate(phi, np.zeros(3))
    model.mass_matrix(phi)
    model.potential_energy(phi)
    model.gravity_forces(phi)
    params = controller_parameters()
    state = RobotState(a, np.zeros(3), 0.0)
    ref = ReferenceSampler().hold(np.zeros(3))
    for name in CONTROLLER_NAMES:
        ctrl = controller_from_params(params, name)
        ctrl.reset(state, ref)
        ctrl.update(state, ref, 1e-3)
        if ctrl.pid is not None:                  # C4 has no PID
            ctrl.pid.update(np.zeros(3), 1e-3, saturate=np.negative)
    return True


def warm_up_tools() -> None:
    """Run the kernels only the tools use (identify's regressor: eq. (13) batched) once."""
    from .identification import regressor
    if ENABLED:
        zeros = np.zeros((1, 3))
        regressor(zeros, zeros, zeros)


if __name__ == '__main__':
    print('numba kernels compiled' if warm_up() else 'numba off: plain Python kernels')
    warm_up_tools()
