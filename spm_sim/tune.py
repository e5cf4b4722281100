"""Robust gain tuning: search spaces, the draws, the cost of one run and of one trial.

No ROS, no Dask, no optimiser here: ``spm_control.tools.tune`` asks Optuna for gains, sends
:func:`evaluate` to Dask and tells Optuna the :func:`robust_cost`.  A trial is a set of gains
for one controller (K_P, T_I, T_D, the same on every axis, as in Table 1; C5's natural
frequency and damping ratio, the same on every axis), evaluated on the
same Monte Carlo draws as every other trial (common random numbers): each draw perturbs the
plant's robot by every factor of :data:`TUNE_FACTORS` at once, with the draw machinery of
``spm_sim.study`` (:func:`spm_sim.study.combined_perturbation`, seeds by
:func:`spm_sim.study.seed_of`).

C4 (impedance with a force loop) is tuned on case C (``spm_sim.contact_case``): its draws
add the environment's stiffness, log-uniform in :data:`ENV_STIFFNESS_RANGE`, to the factors
of :data:`CONTACT_FACTORS`; the cost of one run is :func:`contact_run_cost`.

Cost of one run [s] (C1-C3, C5): ``settling_time + W_ERROR * believed_error_deg + W_OVERSHOOT *
overshoot``, or :data:`PENALTY` plus the violation when a constraint fails (not stable, a
hard stop touched, the thrust saturated longer than :data:`MAX_SATURATED_FRACTION` of the
time after the step, or the run failed).  Robust cost of a trial: the
:data:`ROBUST_PERCENTILE` th percentile of its runs' costs over draws and cases.
"""
from __future__ import annotations

import math

import numpy as np

from spm_control.controllers import C1, C2, C3, C4, C5, CONTACT_CONTROLLERS  # noqa: F401 (tune's)
from spm_sim import study

#: the search space of each controller: gain -> (low, high), sampled log-uniformly; the
#: same value on all three axes.  Adding a controller's gains is one entry (docs/tuning.md
#: justifies the ranges).  C1/C2: K_P [N/m]; C3: K'_P [N m/rad]; T_I, T_D [s].
SEARCH_SPACES = {
    C1: {'kp': (5e3, 2e5), 'ti': (0.05, 500.0), 'td': (0.005, 1.5)},
    C2: {'kp': (5e3, 2e5), 'ti': (0.05, 500.0), 'td': (0.005, 1.0)},
    C3: {'kp': (1e2, 2e4), 'ti': (0.05, 500.0), 'td': (0.005, 1.0)},
    # C4 (spm.yaml C4:): stiffness K [N m/rad] per tool axis (one value on all three),
    # damping_ratio [1], force_bandwidth [rad/s], force_ti [s]
    C4: {'stiffness': (100.0, 2000.0), 'damping_ratio': (0.5, 2.0),
         'force_bandwidth': (15.0, 200.0), 'force_ti': (0.03, 3.0)},
    # C5 (spm.yaml C5:): natural frequency omega_n [rad/s] and damping ratio zeta [1] of the
    # error dynamics with the exact model, one value on all three axes
    C5: {'natural_frequency': (8.0, 160.0), 'damping_ratio': (0.4, 2.5)},
}
#: CONTACT_CONTROLLERS (spm_control.controllers) are evaluated on case C, not on A and B

#: factors of a draw (each at its full scale, spm_sim.study.FACTORS): the errors that gains
#: can act on.  encoder_offset, geometry and axes are left out: they move the final pose by
#: the same amount whatever the controller and its gains (README, sensitivity study), and no
#: joint-space gain can see them.
TUNE_FACTORS = ('mass', 'friction', 'gains', 'encoder_noise', 'quantisation')

#: factors of a draw of case C: the gains factor scales PID gains (C4 has none), the rest
#: as TUNE_FACTORS; the environment's stiffness is drawn besides (ENV_STIFFNESS_RANGE)
CONTACT_FACTORS = ('mass', 'friction', 'encoder_noise', 'quantisation')
ENV_STIFFNESS_RANGE = (1e3, 1e5)    # [N/m], log-uniform: case C's soft to stiff plane
CONTACT_CASE = 'C'

W_ERROR = 10.0              # [s/deg]: 0.1 deg of final error costs as much as 1 s of settling
W_OVERSHOOT = 10.0          # [s]: 10 % overshoot costs 1 s
PENALTY = 100.0             # [s] added to a run that violates a constraint
MAX_SATURATED_FRACTION = 0.25   # of the time after the step with a thrust at the limit
W_FORCE_ERROR = 10.0        # [s]: 1 % steady force error costs 0.1 s of settling
W_FORCE_OVERSHOOT = 1.0     # [s]: 10 % force overshoot costs 0.1 s
ROBUST_PERCENTILE = 95.0
#: draw index of the first validation draw: the tuner's draws are 0 .. 99999 + seed offset
VALIDATION_BASE = 10**9
SIGNIFICANT = 4             # gains are rounded to this many significant digits


class TuneError(ValueError):
    """A tuning option (controller, trials, draws) makes no sense."""


def round_gain(x: float) -> float:
    """Round a gain to SIGNIFICANT digits (what is evaluated, written and validated)."""
    return float(f'{float(x):.{SIGNIFICANT - 1}e}')


def per_axis(controller: str, key: str, physics: study.Physics) -> bool:
    """Tell whether the controller node reads ``controller.key`` as a list of three.

    It does when the parameter's value in ``physics`` (spm.yaml's schema) is a list: C1-C3's
    kp, ti, td, C4's stiffness, C5's natural_frequency and damping_ratio (C4's
    damping_ratio is one number).
    """
    return isinstance(physics.params[controller][key], (list, tuple))


def node_gains(controller: str, gains: dict, physics: study.Physics) -> dict:
    """Return a trial's scalar gains as the controller node takes them (lists of three)."""
    return {k: [float(v)] * 3 if per_axis(controller, k, physics) else float(v)
            for k, v in gains.items()}


def table1_gains(controller: str, physics: study.Physics) -> dict:
    """Return the controller's nominal gains (spm.yaml: Table 1, C4:, C5:) as scalars."""
    nominal = physics.params[controller]
    out = {}
    for k in SEARCH_SPACES[controller]:
        if not per_axis(controller, k, physics):
            out[k] = float(nominal[k])
            continue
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


def draw_factors(index: int, factors=TUNE_FACTORS) -> list:
    """[(factor, level [SI], seed)] of draw ``index``: every one of factors at full scale."""
    out = []
    for name in factors:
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


def env_stiffness_of(index: int | None) -> float | None:
    """Environment stiffness [N/m] of draw ``index``, log-uniform in ENV_STIFFNESS_RANGE.

    None (the nominal draw): robot.yaml's.  Seeded by :func:`spm_sim.study.seed_of`.
    """
    if index is None:
        return None
    lo, hi = (math.log(x) for x in ENV_STIFFNESS_RANGE)
    rng = np.random.default_rng(study.seed_of('env_stiffness', 1.0, index))
    return float(math.exp(rng.uniform(lo, hi)))


def contact_run_cost(row: dict) -> tuple[float, bool]:
    """Cost [s] of one run of case C and whether it met the constraints.

    ``contact_settling_time + W_FORCE_ERROR * contact_force_error + W_FORCE_OVERSHOOT *
    contact_force_overshoot``; PENALTY plus the violation when the contact was lost, the
    peak force exceeded max_contact_force (plus the excess as a fraction of it), the run
    never settled or touched a hard stop, or it failed.
    """
    keys = ('contact_settling_time', 'contact_force_error', 'contact_force_overshoot',
            'peak_contact_force', 'max_contact_force')
    values = [row.get(k, math.nan) for k in keys]
    if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
        return PENALTY * 2.0, False
    settle, err, over, peak, limit = values
    cost = settle + W_FORCE_ERROR * err + W_FORCE_OVERSHOOT * over
    excess = max(0.0, peak - limit) / limit
    feasible = (bool(row.get('stable')) and row.get('contact_losses', 1) == 0
                and excess == 0.0)
    if not feasible:
        cost += PENALTY + PENALTY * excess
    return float(cost), feasible


def robust_cost(costs) -> float:
    """Return the ROBUST_PERCENTILE th percentile of the runs' costs (linear interpolation)."""
    return float(np.percentile(np.asarray(costs, dtype=float), ROBUST_PERCENTILE))


def evaluate(controller: str, gains: dict, case: str, draws, physics: study.Physics,
             duration: float, expect: dict | None = None) -> list[dict]:
    """Run ``controller`` with ``gains`` (SEARCH_SPACES[controller] scalars) on each draw.

    A draw index of None is the nominal robot.  Returns one row per draw, in order: the
    study's measured columns plus ``draw``, ``cost`` and ``feasible``.  expect: the client's
    environment (spm_sim.study.check_environment).
    """
    study.check_environment(expect)
    if controller in CONTACT_CONTROLLERS:
        return evaluate_contact(controller, gains, draws, physics)
    phys = physics.with_gains(controller, node_gains(controller, gains, physics))
    rows = []
    for index in draws:
        row = {'case': case, 'controller': controller, 'draw': index, 'reason': ''}
        try:
            p = study.combined_perturbation([] if index is None else draw_factors(index),
                                            controller, phys)
            row.update(study.measure(case, controller, p, phys, duration))
        except study.PHYSICS_FAILURES as exc:     # a physics failure: penalised
            row['reason'] = f'{type(exc).__name__}: {exc}'.replace('\n', ' ')
        row['cost'], row['feasible'] = run_cost(row, duration, physics.step_time)
        rows.append(row)
    return rows


def measure_contact(controller: str, params: dict, p: study.Perturbation,
                    env_stiffness: float | None) -> dict:
    """Run case C with ``params`` (spm_controller) on the plant of draw ``p``: its metrics.

    ``stable``: no hard stop touched and the force settled during the press.
    """
    from spm_sim.contact_case import case_environment, run_contact_case
    from spm_sim.plant import SpmPlant
    env = case_environment(env_stiffness)
    plant = SpmPlant(robot=p.robot, environment=env, **p.plant)
    run = run_contact_case(controller, params=params, plant=plant, case=CONTACT_CASE)
    m = run.metrics()
    stop = study.first_stop_time(plant, run.t, run.phi)
    reasons = []
    if stop is not None:
        reasons.append(f'hard stop touched at t = {stop:.3f} s')
    if not math.isfinite(m['contact_settling_time']):
        reasons.append('the force never settled during the press')
    return {**m, 'env_stiffness': float(env.stiffness), 'off_stops': stop is None,
            'stable': not reasons, 'reason': '; '.join(reasons)}


def evaluate_contact(controller: str, gains: dict, draws, physics: study.Physics
                     ) -> list[dict]:
    """Run case C with ``gains`` (SEARCH_SPACES[controller] scalars) on each draw.

    A draw perturbs the plant by CONTACT_FACTORS and sets the environment's stiffness
    (:func:`env_stiffness_of`); None is the nominal robot and plane.  Rows as
    :func:`evaluate`'s, with contact_metrics' columns.
    """
    own = dict(physics.params[controller])
    own.update(node_gains(controller, gains, physics))
    params = {**physics.params, controller: own}
    rows = []
    for index in draws:
        row = {'case': CONTACT_CASE, 'controller': controller, 'draw': index, 'reason': ''}
        try:
            factors = [] if index is None else draw_factors(index, CONTACT_FACTORS)
            p = study.combined_perturbation(factors, controller, physics)
            row.update(measure_contact(controller, {**params, **p.params}, p,
                                       env_stiffness_of(index)))
        except study.PHYSICS_FAILURES as exc:     # a physics failure: penalised
            row['reason'] = f'{type(exc).__name__}: {exc}'.replace('\n', ' ')
        row['cost'], row['feasible'] = contact_run_cost(row)
        rows.append(row)
    return rows
