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

One module per job (docs/architecture.md, "Rooms of one job"): ``physics`` (what a run
depends on, sent with every task), ``factors``, ``runs``, ``summary``; the worker's
fingerprint is :mod:`spm_sim.fingerprint`.  This package offers their public names.
"""
from spm_control.controllers import PID_CONTROLLERS
from spm_sim.fingerprint import (CHECKED_PACKAGES, EnvironmentMismatch, check_environment,
                                 environment, environment_differences, package_version)

from .factors import (FACTORS, Factor, Perturbation, available_factors, combined_perturbation,
                      core_models_axes, perturbation, seed_of)
from .physics import Physics, physics_from_config
from .runs import (COLUMNS, PHYSICS_FAILURES, PROGRAMMING_ERRORS, STEADY_WINDOW, RunSpec,
                   StudyError, first_stop_time, measure, plan, run_batch, run_one)
from .summary import (PERCENTILES, TIE_DEG, TIE_FRACTION, group_rows, most_sensitive, row_order,
                      summarise)

__all__ = [
    'PID_CONTROLLERS',
    'CHECKED_PACKAGES', 'EnvironmentMismatch', 'check_environment', 'environment',
    'environment_differences', 'package_version',
    'FACTORS', 'Factor', 'Perturbation', 'available_factors', 'combined_perturbation',
    'core_models_axes', 'perturbation', 'seed_of',
    'Physics', 'physics_from_config',
    'COLUMNS', 'PHYSICS_FAILURES', 'PROGRAMMING_ERRORS', 'STEADY_WINDOW', 'RunSpec',
    'StudyError', 'first_stop_time', 'measure', 'plan', 'run_batch', 'run_one',
    'PERCENTILES', 'TIE_DEG', 'TIE_FRACTION', 'group_rows', 'most_sensitive', 'row_order',
    'summarise',
]
