"""Robust gain tuning: search spaces, the draws, the cost of one run and of one trial.

No ROS, no Dask, no optimiser here: ``spm_control.tools.tune`` asks Optuna for gains, sends
:func:`evaluate` to Dask and tells Optuna the :func:`robust_cost`.  A trial is a set of gains
for one controller (K_P, T_I, T_D, the same on every axis, as in Table 1), evaluated on the
same Monte Carlo draws as every other trial (common random numbers): each draw perturbs the
plant's robot by every factor of :data:`TUNE_FACTORS` at once, with the draw machinery of
``spm_sim.study`` (:func:`spm_sim.study.combined_perturbation`, seeds by
:func:`spm_sim.study.seed_of`).

Cost of one run [s]: ``settling_time + W_ERROR * believed_error_deg + W_OVERSHOOT *
overshoot``, or :data:`PENALTY` plus the violation when a constraint fails (not stable, a
hard stop touched, the thrust saturated longer than :data:`MAX_SATURATED_FRACTION` of the
time after the step, or the run failed).  Robust cost of a trial: the
:data:`ROBUST_PERCENTILE` th percentile of its runs' costs over draws and cases.
"""
from __future__ import annotations

import math

import numpy as np

from spm_sim import study

#: the search space of each controller: gain -> (low, high), sampled log-uniformly; the
#: same value on all three axes.  Adding a controller's gains is one entry (docs/tuning.md
#: justifies the ranges).  C1/C2: K_P [N/m]; C3: K'_P [N m/rad]; T_I, T_D [s].
SEARCH_SPACES = {
    'C1': {'kp': (5e3, 2e5), 'ti': (0.05, 500.0), 'td': (0.005, 1.5)},
    'C2': {'kp': (5e3, 2e5), 'ti': (0.05, 500.0), 'td': (0.005, 1.0)},
    'C3': {'kp': (1e2, 2e4), 'ti': (0.05, 500.0), 'td': (0.005, 1.0)},
}

#: factors of a draw (each at its full scale, spm_sim.study.FACTORS): the errors that gains
#: can act on.  encoder_offset, geometry and axes are left out: they move the final pose by
#: the same amount whatever the controller and its gains (README, sensitivity study), and no
#: joint-space gain can see them.
TUNE_FACTORS = ('mass', 'friction', 'gains', 'encoder_noise', 'quantisation')

W_ERROR = 10.0              # [s/deg]: 0.1 deg of final error costs as much as 1 s of settling
W_OVERSHOOT = 10.0          # [s]: 10 % overshoot costs 1 s
PENALTY = 100.0             # [s] added to a run that violates a constraint
MAX_SATURATED_FRACTION = 0.25   # of the time after the step with a thrust at the limit
ROBUST_PERCENTILE = 95.0
#: draw index of the first validation draw: the tuner's draws are 0 .. 99999 + seed offset
VALIDATION_BASE = 10**9
SIGNIFICANT = 4             # gains are rounded to this many significant digits


class TuneError(ValueError):
    """A tuning option (controller, trials, draws) makes no sense."""


def round_gain(x: float) -> float:
    """Round a gain to SIGNIFICANT digits (what is evaluated, written and validated)."""
    return float(f'{float(x):.{SIGNIFICANT - 1}e}')


def table1_gains(controller: str, physics: study.Physics) -> dict:
    """Return the controller's nominal gains (spm.yaml, Table 1) as scalars {kp, ti, td}."""
    nominal = physics.params[controller]
    out = {}
    for k in SEARCH_SPACES[controller]:
        values = [float(v) for v in nominal[k]]
        if len(set(values)) != 1:
            raise TuneError(f'{controller}.{k} differs per axis ({values}); the search uses '
                            'one value for all three')
        out[k] = values[0]
    return out


def draw_index(seed: int, draw: int) -> int:
    """Index of the tuner's draw ``draw`` for ``seed`` (below VALIDATION_BASE)."""
    if not (0 <= seed < 10_000 and 0 <= draw < 100_000):
        raise TuneError(f'seed must be in 0..9999 and draw in 0..99999, got {seed}, {draw}')
    return seed * 100_000 + draw


def draw_factors(index: int) -> list:
    """[(factor, level [SI], seed)] of draw ``index``: every TUNE_FACTOR at full scale."""
    out = []
    for name in TUNE_FACTORS:
        f = study.FACTORS[name]
        out.append((name, f.full_scale, study.seed_of(name, f.full_scale, index)))
    return out


def run_cost(row: dict, duration: float, step_time: float) -> tuple[float, bool]:
    """Cost [s] of one run's row and whether it met the constraints (module docstring)."""
    keys = ('settling_time', 'believed_error_deg', 'overshoot', 'time_saturated')
    values = [row.get(k, math.nan) for k in keys]
    if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
        return PENALTY * 2.0, False
    settle, err, over, sat = values
    cost = settle + W_ERROR * err + W_OVERSHOOT * over
    window = duration - step_time
    excess = max(0.0, sat / window - MAX_SATURATED_FRACTION)
    feasible = bool(row.get('stable')) and bool(row.get('off_stops')) and excess == 0.0
    if not feasible:
        cost += PENALTY + PENALTY * excess
    return float(cost), feasible


def robust_cost(costs) -> float:
    """Return the ROBUST_PERCENTILE th percentile of the runs' costs (linear interpolation)."""
    return float(np.percentile(np.asarray(costs, dtype=float), ROBUST_PERCENTILE))


def evaluate(controller: str, gains: dict, case: str, draws, physics: study.Physics,
             duration: float, expect: dict | None = None) -> list[dict]:
    """Run ``controller`` with ``gains`` ({kp, ti, td} scalars) on each draw of ``draws``.

    A draw index of None is the nominal robot.  Returns one row per draw, in order: the
    study's measured columns plus ``draw``, ``cost`` and ``feasible``.  expect: the client's
    environment (spm_sim.study.check_environment).
    """
    study.check_environment(expect)
    phys = physics.with_gains(controller, {k: [float(v)] * 3 for k, v in gains.items()})
    rows = []
    for index in draws:
        row = {'case': case, 'controller': controller, 'draw': index, 'reason': ''}
        try:
            p = study.combined_perturbation([] if index is None else draw_factors(index),
                                            controller, phys)
            row.update(study.measure(case, controller, p, phys, duration))
        except Exception as exc:          # a failing run is data: penalised, never raised
            row['reason'] = f'{type(exc).__name__}: {exc}'.replace('\n', ' ')
        row['cost'], row['feasible'] = run_cost(row, duration, physics.step_time)
        rows.append(row)
    return rows
