"""tune: robust gains for C1, C2, C3 and C4, searched by Optuna, evaluated on the study engine.

Each trial is one set of gains (K_P, T_I, T_D, the same on every axis) for one controller,
evaluated as a small Monte Carlo over the study's perturbations (``spm_sim.tune``: the cost,
the constraints, the draws, the search ranges).  C4's trial is its impedance and force
loop (stiffness, damping_ratio, force_bandwidth, force_ti), evaluated on case C
(``spm_sim.contact_case``) over draws of the environment's stiffness and the perturbations;
``--cases`` applies to C1-C3 only.  Optuna's TPE sampler (seeded) asks for a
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

Exit codes: 0 done; 1 scheduler unreachable; 2 bad option or a worker that fails the check
(nothing written); 3 a task failed on a worker (penalised; results written).  A run that
fails by its physics (e.g. DPK finds no branch: the robot hit a joint stop) is a penalised
run of that trial, counted in trials.csv's ``failed``, not an error.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
import uuid
from pathlib import Path

import numpy as np

from spm_control.tools.cluster import (check_cluster, cluster_run, dask_client,
                                       interrupt_on_sigterm)
from spm_control.controllers import PID_CONTROLLERS
from spm_control.tools import study as study_tool
from spm_control.tools.study import _csv_list, check_cluster_and_out, provenance
from spm_sim import study as core
from spm_sim import tune as tcore

QUICK = {'trials': 8, 'batch': 4, 'draws': 2, 'contact_draws': 2, 'cases': 'A',
         'validation_draws': 3}
FULL = {'trials': 48, 'batch': 8, 'draws': 4, 'contact_draws': 16, 'cases': 'A,B',
        'validation_draws': 16}
EXIT_RUNS_FAILED = 3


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
    ap.add_argument('--workers', type=int, default=None,
                    help='worker processes of the embedded cluster (default: CPU count)')
    ap.add_argument('--scheduler', default=None,
                    help='address of an existing Dask scheduler, e.g. tcp://host:8786')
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
    ns.physics = physics
    return ns


# ---------------------------------------------------------------------------------------
# the search
# ---------------------------------------------------------------------------------------

def cases_of(ns, controller) -> list:
    """Cases a controller's trials run: C for C4, --cases for C1-C3."""
    if controller in tcore.CONTACT_CONTROLLERS:
        return [tcore.CONTACT_CASE]
    return list(ns.case_names)


#: row columns behind a trial's statistics: (settling, error, overshoot, peak, saturated)
STEP_COLUMNS = ('settling_time', 'believed_error_deg', 'overshoot', 'peak_force',
                'time_saturated')
CONTACT_COLUMNS = ('contact_settling_time', 'contact_force_error', 'contact_force_overshoot',
                   'peak_contact_force', None)


def _columns(controller):
    return CONTACT_COLUMNS if controller in tcore.CONTACT_CONTROLLERS else STEP_COLUMNS


class Runner:
    """Submit evaluations to Dask and gather them in submission order."""

    def __init__(self, client, workers, physics, duration):
        self.client, self.workers = client, workers
        self.physics, self.duration = physics, duration
        self.token = uuid.uuid4().hex[:12]
        self.count, self.runs, self.lost = 0, 0, []
        self.expect = core.environment()
        self._jobs = {}

    def submit(self, controller, gains, case, draws):
        """Submit one evaluation (a Dask future of its rows)."""
        self.count += 1
        fut = self.client.submit(
            tcore.evaluate, controller, gains, case, list(draws), self.physics,
            self.duration, self.expect, key=f'spm-tune-{self.token}-{self.count}',
            workers=self.workers, allow_other_workers=False, pure=False)
        self._jobs[fut.key] = (controller, case, list(draws))
        return fut

    def result(self, fut) -> list[dict]:
        """Return the rows of one evaluation.

        A task that failed (a worker, not a run) gives penalised rows with the reason and
        is counted in ``lost``.
        """
        controller, case, draws = self._jobs.pop(fut.key)
        try:
            rows = fut.result()
        except core.PROGRAMMING_ERRORS:  # a bug, not a lost worker: loudly
            raise
        except Exception as exc:          # the worker failed, not the run: recorded
            reason = f'worker failed: {type(exc).__name__}: {exc}'.replace('\n', ' ')
            rows = [{'case': case, 'controller': controller, 'draw': d, 'reason': reason,
                     'cost': 2.0 * tcore.PENALTY, 'feasible': False} for d in draws]
            self.lost.append(reason)
        fut.release()
        self.runs += len(rows)
        return rows

    def gather(self, futures):
        """Rows of each future, in the order given."""
        return [self.result(f) for f in futures]


def _suggest(trial, controller):
    """Ask the trial for each gain of the controller's search space (log-uniform)."""
    return {k: tcore.round_gain(trial.suggest_float(k, lo, hi, log=True))
            for k, (lo, hi) in tcore.SEARCH_SPACES[controller].items()}


def _trial_record(controller, number, gains, rows, table1):
    costs = [r['cost'] for r in rows]
    settle, err, over, peak, sat = _columns(controller)
    fin = [r for r in rows if math.isfinite(r.get(settle, math.nan))]

    def pct(key, q):
        if key is None:                   # no such column (C4 has no thrust limit time)
            return None
        v = [r[key] for r in fin]
        return float(np.percentile(v, q)) if v else math.nan
    return {'controller': controller, 'trial': number, **gains,
            'table1': gains == table1,
            'robust_cost': tcore.robust_cost(costs),
            'feasible_fraction': sum(r['feasible'] for r in rows) / len(rows),
            'settling_p50': pct(settle, 50), 'settling_p95': pct(settle, 95),
            'error_p95_deg': pct(err, 95),
            'overshoot_p95': pct(over, 95), 'peak_force_p50': pct(peak, 50),
            'saturated_p95': pct(sat, 95),
            'failed': sum(1 for r in rows if r['reason'] and not math.isfinite(
                r.get(settle, math.nan)))}


def search(runner, ns, log=print):
    """Tune every controller of ns.controllers, interleaved batch by batch.

    Returns {controller: [trial records in trial order]}.
    """
    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    studies, table1 = {}, {}
    for c in ns.controllers:
        sampler = optuna.samplers.TPESampler(seed=ns.seed, multivariate=True,
                                             n_startup_trials=min(10, max(ns.trials // 3, 1)))
        studies[c] = optuna.create_study(direction='minimize', sampler=sampler)
        table1[c] = tcore.table1_gains(c, ns.physics)
        studies[c].enqueue_trial(table1[c])

    def draws_of(c):
        return [tcore.draw_index(ns.seed, d) for d in range(_n_draws(ns, c))]
    records = {c: [] for c in ns.controllers}
    done = 0
    while done < ns.trials:
        n = min(ns.batch, ns.trials - done)
        asked = []
        for c in ns.controllers:
            for _ in range(n):
                trial = studies[c].ask()
                gains = _suggest(trial, c)
                futs = [runner.submit(c, gains, case, draws_of(c))
                        for case in cases_of(ns, c)]
                asked.append((c, trial, gains, futs))
        for c, trial, gains, futs in asked:               # told in submission order
            rows = [r for rs in runner.gather(futs) for r in rs]
            rec = _trial_record(c, trial.number, gains, rows, table1[c])
            studies[c].tell(trial, rec['robust_cost'])
            records[c].append(rec)
        done += n
        best = {c: min(r['robust_cost'] for r in records[c]) for c in ns.controllers}
        log(f'tune: {done}/{ns.trials} trials per controller; best robust cost '
            + ', '.join(f'{c} {v:.3f} s' for c, v in best.items()))
    return records, table1


def best_of(records):
    """Return the trial of lowest robust cost (the earliest of equal ones)."""
    return min(records, key=lambda r: (r['robust_cost'], r['trial']))


def validate(runner, ns, table1, best):
    """Table 1 against the tuned gains on fresh draws and the nominal robot, per case."""
    fresh = [tcore.VALIDATION_BASE + d for d in range(ns.validation_draws)]
    jobs = []
    for c in ns.controllers:
        tuned = {k: best[c][k] for k in tcore.SEARCH_SPACES[c]}
        for label, gains in (('Table 1', table1[c]), ('tuned', tuned)):
            for case in cases_of(ns, c):
                jobs.append((c, label, case, runner.submit(c, gains, case, [None] + fresh)))
    out = {}
    for c, label, case, fut in jobs:
        rows = runner.result(fut)
        nom, draws = rows[0], rows[1:]

        settle, err, over, peak, _ = _columns(c)

        def pct(key, q, draws=draws):
            v = [r.get(key, math.nan) for r in draws]
            v = [x for x in v if math.isfinite(x)]
            return float(np.percentile(v, q)) if v else None
        entry = out.setdefault(c, {}).setdefault(label, {'cases': {}, 'costs': []})
        entry['costs'] += [r['cost'] for r in draws]
        entry['cases'][case] = {
            'nominal': {'cost': nom['cost'], 'feasible': nom['feasible'],
                        'settling_time': nom.get(settle), 'error_deg': nom.get(err),
                        'overshoot': nom.get(over), 'peak_force': nom.get(peak)},
            'cost_p50': float(np.percentile([r['cost'] for r in draws], 50)),
            'cost_p95': tcore.robust_cost([r['cost'] for r in draws]),
            'settling_p50': pct(settle, 50), 'settling_p95': pct(settle, 95),
            'error_p95_deg': pct(err, 95), 'overshoot_p95': pct(over, 95),
            'feasible_fraction': sum(r['feasible'] for r in draws) / len(draws)}
    for c in out:
        for label, entry in out[c].items():
            entry['robust_cost'] = tcore.robust_cost(entry.pop('costs'))
    return out


# ---------------------------------------------------------------------------------------
# outputs
# ---------------------------------------------------------------------------------------

def _yaml_float(x: float) -> str:
    """Format a float that YAML and rcl both read as a double ('.' before any exponent)."""
    text = repr(float(x))
    if 'e' in text and '.' not in text.split('e')[0]:
        text = text.replace('e', '.0e')
    return text if ('.' in text or 'e' in text) else text + '.0'


def _plan(ns) -> str:
    """'C1: 4 draws x cases A,B; C4: 8 draws x cases C' for the controllers of ns."""
    return '; '.join(f'{c}: {_n_draws(ns, c)} draws x cases {",".join(cases_of(ns, c))}'
                     for c in ns.controllers)


def _n_draws(ns, c) -> int:
    return getattr(ns, 'contact_draws', ns.draws) if c in tcore.CONTACT_CONTROLLERS else ns.draws


def tuned_yaml(best, ns) -> str:
    """Return the --params-file of the controller node with the tuned controllers' gains."""
    lines = ['# Robust gains from `tune` (docs/tuning.md): seed '
             f'{ns.seed}, {ns.trials} trials in batches of {ns.batch}; {_plan(ns)}.',
             '# ros2 run spm_control controller --ros-args --params-file tuned.yaml',
             'spm_controller:', '  ros__parameters:']
    for c in ns.controllers:
        lines.append(f'    {c}:')
        for k in tcore.SEARCH_SPACES[c]:
            v = _yaml_float(best[c][k])
            lines.append(f'      {k}: [{v}, {v}, {v}]' if k in tcore.PER_AXIS
                         else f'      {k}: {v}')
    return '\n'.join(lines) + '\n'


#: columns of trials.csv: controller, trial, the gains of the tuned controllers (their
#: SEARCH_SPACES keys, first seen first), then these
TRIAL_COLUMNS = ('table1', 'robust_cost',
                 'feasible_fraction', 'settling_p50', 'settling_p95', 'error_p95_deg',
                 'overshoot_p95', 'peak_force_p50', 'saturated_p95', 'failed')


def write_trials(records, path: Path) -> None:
    """trials.csv: one row per trial (floats in full precision)."""
    with open(path, 'w', newline='', encoding='utf-8') as f:
        gains = [k for c in records for k in tcore.SEARCH_SPACES[c]]
        fields = ['controller', 'trial'] + list(dict.fromkeys(gains)) + list(TRIAL_COLUMNS)
        w = csv.DictWriter(f, fieldnames=fields, lineterminator='\n', extrasaction='ignore')
        w.writeheader()
        for c in records:
            for r in records[c]:
                w.writerow({k: repr(v) if isinstance(v, float) else v for k, v in r.items()})


def _f(x, digits=2, scale=1.0):
    return 'n/a' if x is None or not math.isfinite(x) else f'{x * scale:.{digits}f}'


def validation_table(val, table1, best) -> str:
    """Markdown: Table 1 against tuned on fresh draws, per controller and case."""
    if any(c in tcore.CONTACT_CONTROLLERS for c in val):
        head = ('| controller | gains | case | nominal settling [s] / error [deg; C: fraction '
                'of F_d] / overshoot [%] | settling p50 / p95 [s] | error p95 [deg; C: '
                'fraction] |')
    else:
        head = ('| controller | gains (K_P, T_I, T_D) | case | nominal settling [s] / error '
                '[deg] / overshoot [%] | settling p50 / p95 [s] | error p95 [deg] |')
    out = [head + ' cost p50 / p95 [s] | feasible |', '|---|---|---|---|---|---|---|---|']
    for c, by_label in val.items():
        for label, entry in by_label.items():
            g = table1[c] if label == 'Table 1' else best[c]
            space = tcore.SEARCH_SPACES[c]
            if label == 'Table 1' and c in tcore.CONTACT_CONTROLLERS:
                label = 'default'
            if c in tcore.CONTACT_CONTROLLERS:
                gains = f'{label}: ' + ', '.join(f'{k} {g[k]:.4g}' for k in space)
            else:
                gains = f'{label}: ' + ', '.join(f'{g[k]:.4g}' for k in space)
            for case, e in entry['cases'].items():
                n = e['nominal']
                out.append(f'| {c} | {gains} | {case} | {_f(n["settling_time"])} / '
                           f'{_f(n["error_deg"], 3)} / {_f(n["overshoot"], 1, 100)} | '
                           f'{_f(e["settling_p50"])} / {_f(e["settling_p95"])} | '
                           f'{_f(e["error_p95_deg"], 3)} | {_f(e["cost_p50"])} / '
                           f'{_f(e["cost_p95"])} | {100 * e["feasible_fraction"]:.0f} % |')
    out += ['', '| controller | robust cost (p95, all cases) Table 1 [s] | tuned [s] |',
            '|---|---|---|']
    for c, by_label in val.items():
        out.append(f'| {c} | {_f(by_label["Table 1"]["robust_cost"], 3)} | '
                   f'{_f(by_label["tuned"]["robust_cost"], 3)} |')
    return '\n'.join(out) + '\n'


COLOURS = study_tool.COLOURS


def plot_history(records, path: Path) -> None:
    """Robust cost of every trial (dots) and the best so far (line), per controller."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for c, recs in records.items():
        x = [r['trial'] for r in recs]
        y = [r['robust_cost'] for r in recs]
        col = COLOURS.get(c)
        ax.plot(x, y, 'o', color=col, alpha=0.4, ms=4)
        ax.plot(x, np.minimum.accumulate(y), '-', color=col, label=f'{c} best so far')
    ax.set_yscale('log')
    ax.set_xlabel('trial (0 = Table 1)')
    ax.set_ylabel(f'robust cost: p{tcore.ROBUST_PERCENTILE:.0f} over draws [s]')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_tradeoff(records, path: Path) -> None:
    """p50 settling time against p50 peak thrust and p95 time at the limit, every trial.

    Table 1 (star) and the tuned gains (diamond) marked; x: a trial with an infeasible draw.
    A step saturates every drive at once, so the peak is mostly the 184 N limit and the time
    spent there (right) is where trials differ.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8), sharey=True)
    for ax, key, label in ((axes[0], 'peak_force_p50', 'peak thrust, p50 over draws [N]'),
                           (axes[1], 'saturated_p95',
                            'time with a thrust at the limit, p95 over draws [s]')):
        for c, recs in records.items():
            col = COLOURS.get(c)
            ok = [r for r in recs if r['feasible_fraction'] == 1.0]
            bad = [r for r in recs if r['feasible_fraction'] < 1.0]
            ax.plot([r[key] for r in ok], [r['settling_p50'] for r in ok], 'o', color=col,
                    alpha=0.5, ms=4, label=f'{c} trials')
            ax.plot([r[key] for r in bad], [r['settling_p50'] for r in bad], 'x', color=col,
                    alpha=0.5, ms=4)
            t1 = [r for r in recs if r['table1']][:1]
            b = best_of(recs)
            ax.plot([r[key] for r in t1], [r['settling_p50'] for r in t1], '*', color=col,
                    ms=16, mec='k', label=f'{c} Table 1')
            ax.plot([b[key]], [b['settling_p50']], 'D', color=col, ms=9, mec='k',
                    label=f'{c} tuned')
        ax.set_xlabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel('settling time, p50 over draws [s]')
    axes[1].legend(fontsize=7)
    fig.suptitle('every trial (x: some draw infeasible)', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    """Entry point of ``tune``."""
    ns = parse_args(argv)
    where = ns.scheduler or f'a LocalCluster of {ns.workers} workers on 127.0.0.1'
    print(f'tune: {ns.trials} trials in batches of {ns.batch}; {_plan(ns)} per trial; '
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
    print(f'tune: done in {wall:.0f} s; results in {ns.out}', file=sys.stderr)
    if lost:
        print(f'tune: {len(lost)} tasks failed on a worker (penalised):\n  '
              + '\n  '.join(sorted(set(lost))[:5]), file=sys.stderr)
        return EXIT_RUNS_FAILED
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
