"""Where each controller is stable against a plane: case C over a grid (no ROS).

A cell is one run of case study C (spm_sim.contact_case) at one environment stiffness
k_e [N/m] and, for C4, one stiffness K [N m/rad, every tool axis] and damping ratio zeta;
C3 (position control against the plane) is run once per k_e.  A cell is ``stable`` when the
run has finite signals, the force settles within +-5 % of the set force before the release
(and its mean over the last 0.2 s of the press is within 5 %), contact is never lost while
pressing, and the peak force stays within max_contact_force.  The runs are deterministic:
the same grid gives the same rows.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from spm_control.controllers import C3, C4
from spm_sim.contact_case import run_contact_case

#: the columns of map.csv, in order
COLUMNS = ('controller', 'env_stiffness', 'stiffness', 'damping_ratio', 'stable',
           'contact_force_overshoot', 'contact_settling_time', 'contact_force_error',
           'contact_losses', 'peak_contact_force', 'max_contact_force', 'reason')


@dataclasses.dataclass(frozen=True)
class Cell:
    """One run of the map: controller, k_e [N/m], K [N m/rad] and zeta (NaN for C3)."""

    controller: str
    env_stiffness: float
    stiffness: float = math.nan
    damping_ratio: float = math.nan


def grid(quick: bool) -> list[Cell]:
    """Return the cells: k_e 1e2 ... 1e6 N/m (log), C4's K and zeta, C3 once per k_e."""
    n_env = 5 if quick else 9
    env = [float(x) for x in np.logspace(2.0, 6.0, n_env)]
    ks = (200.0, 400.0, 800.0) if quick else (100.0, 200.0, 400.0, 800.0)
    zetas = (0.5, 1.0) if quick else (0.5, 0.7, 1.0, 1.5)
    cells = [Cell(C4, e, k, z) for e in env for k in ks for z in zetas]
    return cells + [Cell(C3, e) for e in env]


def run_cell(cell: Cell) -> dict:
    """Run one cell of the map; a failure of the run is an unstable row with its reason."""
    params = {}
    if cell.controller == C4:
        params = {f'{C4}.stiffness': [cell.stiffness] * 3,
                  f'{C4}.damping_ratio': cell.damping_ratio}
    row = {'controller': cell.controller, 'env_stiffness': cell.env_stiffness,
           'stiffness': cell.stiffness, 'damping_ratio': cell.damping_ratio}
    try:
        run = run_contact_case(cell.controller, cell.env_stiffness, params=params)
        m = run.metrics()
    except (ValueError, ArithmeticError) as exc:
        row.update({c: math.nan for c in COLUMNS if c not in row}, stable=False,
                   reason=f'{type(exc).__name__}: {exc}'.replace('\n', ' '))
        return row
    reasons = []
    if not (np.all(np.isfinite(run.phi)) and np.all(np.isfinite(run.f_abs))):
        reasons.append('non-finite signals')
    if not math.isfinite(m['contact_settling_time']):
        reasons.append('force never settled within 5 %')
    if not m['contact_force_error'] <= 0.05:
        reasons.append('steady force error above 5 %')
    if m['contact_losses']:
        reasons.append(f"{m['contact_losses']} contact losses")
    if m['peak_contact_force'] > m['max_contact_force']:
        reasons.append('peak above max_contact_force')
    row.update({c: m[c] for c in COLUMNS if c in m}, stable=not reasons,
               reason='; '.join(reasons))
    return row


def run_batch(cells) -> list[dict]:
    """Run cells in order (one Dask task)."""
    return [run_cell(c) for c in cells]
