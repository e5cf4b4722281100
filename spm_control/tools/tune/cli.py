"""tune: robust gains for C1-C5, searched by Optuna, evaluated on the study engine.

Each trial is one set of gains (K_P, T_I, T_D, the same on every axis; C5's natural_frequency
and damping_ratio, the same on every axis) for one controller,
evaluated as a small Monte Carlo over the study's perturbations (``spm_sim.tune``: the cost,
the constraints, the draws, the search ranges).  C4's trial is its impedance and force
loop (stiffness, damping_ratio, force_bandwidth, force_ti), evaluated on case C
(``spm_sim.contact_case``) over draws of the environment's stiffness and the perturbations;
``--cases`` applies to C1-C3 and C5.  Optuna's TPE sampler (seeded) asks for a
batch of trials; the batch runs on dask.distributed (an embedded ``LocalCluster`` on
127.0.0.1, or ``--scheduler tcp://HOST:PORT``, every worker checked first); the results are
gathered in submission order and told in that order, so the trials, ``tuned.yaml`` and
every table are the same for the same seed and batch size whatever the number of workers.
The first trial of each controller is Table 1's gains.  Then Table 1 and the tuned gains are
validated on fresh draws the tuner never saw.  Writes into ``--out``:

  tuned.yaml       a --params-file of the controller node (spm_controller, C1.kp, ...)
  trials.csv       every trial: gains, robust cost, feasible fraction, percentiles
  validation.md    Table 1 against tuned on fresh draws: nominal, p50 / p95, per case
  summary.json     options, provenance, best trial and validation (no timings)
  history.png      robust cost of every trial and the best so far, per controller
  tradeoff.png     p50 settling time against p50 peak thrust of every trial, Table 1 marked
  timing.json      wall time, workers, load

    tune --controller C1 --quick --out /tmp/tune      # a short one (about a minute)
    tune --out results/tune                           # C1, C2, C3 in full (make tune)
    tune --controller C4 --out results/tune-c4        # C4 on case C
    tune --controller C3,C5 --quick --out /tmp/tune   # C5 beside C3

Exit codes: 0 done; 1 scheduler unreachable; 2 bad option or a worker that fails the check
(nothing written); 3 a task failed on a worker (penalised; results written).  A run that
fails by its physics (e.g. DPK finds no branch: the robot hit a joint stop) is a penalised
run of that trial, counted in trials.csv's ``failed``, not an error.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

from spm_control import exit_codes
from spm_control.controllers import PID_CONTROLLERS
from spm_control.tools import results_page
from spm_control.tools.cluster import (add_cluster_options, check_cluster, cluster_run,
                                       dask_client, interrupt_on_sigterm)
from spm_control.tools.study import _csv_list, check_cluster_and_out, provenance
from spm_sim import study as core
from spm_sim import tune as tcore

from .report import (plan_text, plot_history, plot_tradeoff, tuned_yaml, validation_table,
                     write_trials)
from .runner import Runner
from .search import best_of, search, validate

QUICK = {'trials': 8, 'batch': 4, 'draws': 2, 'contact_draws': 2, 'cases': 'A',
         'validation_draws': 3}
FULL = {'trials': 48, 'batch': 8, 'draws': 4, 'contact_draws': 16, 'cases': 'A,B',
        'validation_draws': 16}
EXIT_RUNS_FAILED = exit_codes.INCOMPLETE.code


def parse_args(argv=None):
    """Options; exits 2 with the reason when an option makes no sense."""
    ap = argparse.ArgumentParser(prog='tune', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--controller', default=','.join(PID_CONTROLLERS),
                    help='comma list of ' + ', '.join(tcore.SEARCH_SPACES)
                    + f' ({",".join(PID_CONTROLLERS)})')
    ap.add_argument('--quick', action='store_true',
                    help=f'{QUICK} (options given explicitly still win)')
    ap.add_argument('--trials', type=int, default=None, help=f'per controller ({FULL["trials"]})')
    ap.add_argument('--batch', type=int, default=None,
                    help=f'trials asked and evaluated together ({FULL["batch"]})')
    ap.add_argument('--draws', type=int, default=None,
                    help=f'perturbed robots per trial and case ({FULL["draws"]})')
    ap.add_argument('--contact-draws', type=int, default=None,
                    help='draws (plane stiffness and perturbations) per trial of C4 on case C '
                    f'({FULL["contact_draws"]}; docs/tuning.md says why)')
    ap.add_argument('--validation-draws', type=int, default=None,
                    help=f'fresh draws per case of the validation ({FULL["validation_draws"]})')
    ap.add_argument('--cases', default=None,
                    help=f'comma list of A, B ({FULL["cases"]}); C4 always runs case C')
    ap.add_argument('--duration', type=float, default=4.0, help='simulated time per run [s]')
    ap.add_argument('--seed', type=int, default=0, help='seed of the sampler and the draws')
    ap.add_argument('--out', default='results/tune', help='output folder')
    add_cluster_options(ap)
    results_page.add_option(ap)
    ns = ap.parse_args(argv)
    preset = QUICK if ns.quick else FULL
    for key in ('trials', 'batch', 'draws', 'contact_draws', 'validation_draws', 'cases'):
        if getattr(ns, key) is None:
            setattr(ns, key, preset[key])
    ns.controllers = _csv_list(ns.controller)
    ns.case_names = _csv_list(ns.cases)
    physics = core.physics_from_config()
    for c in ns.controllers:
        if c not in tcore.SEARCH_SPACES:
            ap.error(f'unknown controller {c!r}; tunable: {", ".join(tcore.SEARCH_SPACES)}')
    if not ns.controllers or len(set(ns.controllers)) != len(ns.controllers):
        ap.error(f'--controller needs distinct names, got {ns.controller!r}')
    for c in ns.case_names:
        if c not in physics.cases:
            ap.error(f'unknown case {c!r}; known: {", ".join(sorted(physics.cases))}')
    if not ns.case_names:
        ap.error('--cases must not be empty')
    for key in ('trials', 'batch', 'draws', 'contact_draws', 'validation_draws'):
        if getattr(ns, key) < 1:
            ap.error(f'--{key.replace("_", "-")} must be >= 1, got {getattr(ns, key)}')
    if not 0 <= ns.seed < 10_000:
        ap.error(f'--seed must be in 0..9999, got {ns.seed}')
    if not (math.isfinite(ns.duration) and ns.duration > physics.step_time
            + core.STEADY_WINDOW):
        ap.error(f'--duration must exceed {physics.step_time + core.STEADY_WINDOW} s')
    check_cluster_and_out(ap, ns)
    ns.section = 'tune-c4' if any(c in tcore.CONTACT_CONTROLLERS for c in ns.controllers) \
        else 'tune'
    results_page.check_option(ap, ns, ns.section)
    ns.physics = physics
    return ns


def main(argv=None) -> int:
    """Entry point of ``tune``."""
    ns = parse_args(argv)
    measurement = results_page.Measurement(command=results_page.command_line(argv, 'tune'))
    where = ns.scheduler or f'a LocalCluster of {ns.workers} workers on 127.0.0.1'
    print(f'tune: {ns.trials} trials in batches of {ns.batch}; {plan_text(ns)} per trial; '
          f'on {where}', file=sys.stderr)

    interrupt_on_sigterm()
    t0 = time.monotonic()
    with cluster_run('tune') as run, dask_client(ns.scheduler, ns.workers) as client:
        checked = check_cluster(client)
        runner = Runner(client, checked, ns.physics, ns.duration)
        records, table1 = search(runner, ns,
                                 log=lambda m: print(m, file=sys.stderr, flush=True))
        best = {c: best_of(records[c]) for c in ns.controllers}
        val = validate(runner, ns, table1, best)
        runs, lost = runner.runs, runner.lost
    if run.exit_code is not None:
        return run.exit_code
    wall = time.monotonic() - t0
    (ns.out / 'tuned.yaml').write_text(tuned_yaml(best, ns))
    write_trials(records, ns.out / 'trials.csv')
    table = validation_table(val, table1, best)
    (ns.out / 'validation.md').write_text(
        '## Table 1 against tuned gains on fresh draws (never seen by the tuner)\n\n' + table)
    options = {k: getattr(ns, k) for k in ('controllers', 'trials', 'batch', 'draws',
                                           'contact_draws', 'validation_draws', 'case_names',
                                           'duration', 'seed')}
    options['factors'] = list(tcore.TUNE_FACTORS)
    if any(c in tcore.CONTACT_CONTROLLERS for c in ns.controllers):
        options['contact_factors'] = list(tcore.CONTACT_FACTORS)
        options['env_stiffness_range'] = list(tcore.ENV_STIFFNESS_RANGE)
    summary = {'options': options, 'provenance': provenance(ns.physics),
               'cost': {'w_error_s_per_deg': tcore.W_ERROR, 'w_overshoot_s': tcore.W_OVERSHOOT,
                        'penalty_s': tcore.PENALTY,
                        'max_saturated_fraction': tcore.MAX_SATURATED_FRACTION,
                        'percentile': tcore.ROBUST_PERCENTILE,
                        'w_force_error_s': tcore.W_FORCE_ERROR,
                        'w_force_overshoot_s': tcore.W_FORCE_OVERSHOOT},
               'search_spaces': tcore.SEARCH_SPACES, 'table1': table1, 'best': best,
               'validation': val}
    (ns.out / 'summary.json').write_text(json.dumps(summary, indent=1, sort_keys=True) + '\n')
    plot_history(records, ns.out / 'history.png')
    plot_tradeoff(records, ns.out / 'tradeoff.png')
    timing = {'wall_s': round(wall, 1), 'runs': runs, 'simulated_s': runs * ns.duration,
              'workers': ns.workers if ns.scheduler is None else None,
              'scheduler': ns.scheduler or 'embedded LocalCluster',
              'load_average_1min_at_end': round(os.getloadavg()[0], 2)}
    (ns.out / 'timing.json').write_text(json.dumps(timing, indent=1) + '\n')
    print(table, end='')
    if ns.results_page:
        title = 'tune --controller C4' if ns.section == 'tune-c4' else 'make tune'
        measurement.write(ns.results_page, ns.section, title,
                          f'`{" ".join(ns.controllers)}`: {runs} runs of {ns.duration} s in '
                          f'{wall:.0f} s on '
                          + (f'{ns.workers} workers' if ns.scheduler is None else ns.scheduler)
                          + '; trials.csv and summary.json in the output folder.\n\n'
                          + 'tuned.yaml:\n\n```yaml\n' + tuned_yaml(best, ns).strip('\n')
                          + '\n```\n\n### Table 1 against tuned gains on fresh draws '
                          '(never seen by the tuner)\n\n' + table)
    print(f'tune: done in {wall:.0f} s; results in {ns.out}', file=sys.stderr)
    if lost:
        print(f'tune: {len(lost)} tasks failed on a worker (penalised):\n  '
              + '\n  '.join(sorted(set(lost))[:5]), file=sys.stderr)
        return EXIT_RUNS_FAILED
    return 0
