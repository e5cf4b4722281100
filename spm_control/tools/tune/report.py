"""What tune writes: tuned.yaml, trials.csv, the validation table and the figures."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from spm_control.controllers import PID_CONTROLLERS
from spm_control.tools import study as study_tool
from spm_control.tools.plots import save_png
from spm_sim import tune as tcore

from .runner import cases_of, n_draws
from .search import best_of


def _yaml_float(x: float) -> str:
    """Format a float that YAML and rcl both read as a double ('.' before any exponent)."""
    text = repr(float(x))
    if 'e' in text and '.' not in text.split('e')[0]:
        text = text.replace('e', '.0e')
    return text if ('.' in text or 'e' in text) else text + '.0'


def plan_text(ns) -> str:
    """'C1: 4 draws x cases A,B; C4: 8 draws x cases C' for the controllers of ns."""
    return '; '.join(f'{c}: {n_draws(ns, c)} draws x cases {",".join(cases_of(ns, c))}'
                     for c in ns.controllers)


def tuned_yaml(best, ns) -> str:
    """Return the --params-file of the controller node with the tuned controllers' gains."""
    lines = ['# Robust gains from `tune` (docs/tuning.md): seed '
             f'{ns.seed}, {ns.trials} trials in batches of {ns.batch}; {plan_text(ns)}.',
             '# ros2 run spm_control controller --ros-args --params-file tuned.yaml',
             'spm_controller:', '  ros__parameters:']
    for c in ns.controllers:
        lines.append(f'    {c}:')
        for k in tcore.SEARCH_SPACES[c]:
            v = _yaml_float(best[c][k])
            lines.append(f'      {k}: [{v}, {v}, {v}]' if tcore.per_axis(c, k, ns.physics)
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
    named = any(c not in PID_CONTROLLERS for c in val)      # gains other than K_P, T_I, T_D
    if any(c in tcore.CONTACT_CONTROLLERS for c in val):
        head = ('| controller | gains | case | nominal settling [s] / error [deg; C: fraction '
                'of F_d] / overshoot [%] | settling p50 / p95 [s] | error p95 [deg; C: '
                'fraction] |')
    elif named:
        head = ('| controller | gains | case | nominal settling [s] / error '
                '[deg] / overshoot [%] | settling p50 / p95 [s] | error p95 [deg] |')
    else:
        head = ('| controller | gains (K_P, T_I, T_D) | case | nominal settling [s] / error '
                '[deg] / overshoot [%] | settling p50 / p95 [s] | error p95 [deg] |')
    out = [head + ' cost p50 / p95 [s] | feasible |', '|---|---|---|---|---|---|---|---|']
    for c, by_label in val.items():
        for label, entry in by_label.items():
            g = table1[c] if label == 'Table 1' else best[c]
            space = tcore.SEARCH_SPACES[c]
            if label == 'Table 1' and c not in PID_CONTROLLERS:      # C4, C5: not the paper's
                label = 'default'
            if named:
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
    save_png(fig, path)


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
    save_png(fig, path)
