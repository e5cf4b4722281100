"""Compile (and cache) the numba kernels once, so that no node pays for it in its loop.

``make setup`` runs ``python -m spm_control.warmup``; the nodes also call :func:`warm_up` at
start-up (a cache hit then costs milliseconds).
"""
from __future__ import annotations

import numpy as np


def warm_up() -> bool:
    """Run every compiled kernel once; returns False when numba is not installed."""
    from . import _fastdyn
    from . import kinematics as kin
    from .dynamics import default_model
    if not _fastdyn.AVAILABLE:
        return False
    model = default_model()
    a = kin.ipk(np.radians([-5.0, 3.0, 2.0]))
    kin.dpk(a, hint=np.zeros(3))
    kin.dpk_all(a)
    model.statics(np.zeros(3))
    from spm_sim.plant import SpmPlant
    plant = SpmPlant()
    plant.reset(a)
    plant.step(np.zeros(3), 1e-3)
    plant.measured()
    plant.limit_values()
    return True


if __name__ == '__main__':
    print('numba kernels compiled' if warm_up() else 'numba not installed: numpy paths')
