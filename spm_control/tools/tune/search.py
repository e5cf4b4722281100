"""The search: Optuna's trials per controller, batch by batch, and the validation."""
from __future__ import annotations

import math

import numpy as np

from spm_sim import tune as tcore

from .runner import cases_of, columns_of, n_draws


def _suggest(trial, controller):
    """Ask the trial for each gain of the controller's search space (log-uniform)."""
    return {k: tcore.round_gain(trial.suggest_float(k, lo, hi, log=True))
            for k, (lo, hi) in tcore.SEARCH_SPACES[controller].items()}


def _trial_record(controller, number, gains, rows, table1):
    costs = [r['cost'] for r in rows]
    settle, err, over, peak, sat = columns_of(controller)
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
        return [tcore.draw_index(ns.seed, d) for d in range(n_draws(ns, c))]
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

        settle, err, over, peak, _ = columns_of(c)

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
