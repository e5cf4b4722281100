"""Markdown tables of the metrics: steps and presses (what ``plot`` prints)."""
from __future__ import annotations

import math


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """Markdown table of ``rows`` (lists of cells) under ``header``."""
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    return '\n'.join(lines + ['| ' + ' | '.join(r) + ' |' for r in rows]) + '\n'


def metric_cells(m: dict, keys) -> list[str]:
    """Return the cells of metrics ``m`` at ``keys``: floats to 4 significant digits."""
    return [f'{m[k]:.4g}' if isinstance(m[k], float) else str(m[k]) for k in keys]


#: the contact metrics of a press, as plot prints them
PRESS_KEYS = ('force_setpoint', 'press_time', 'release_time', 'contact_force_overshoot',
              'contact_settling_time', 'contact_force_error', 'contact_losses',
              'peak_contact_force')


def press_table(presses: dict) -> str:
    """Markdown table of the contact metrics of {label: press metrics}, one row per press."""
    return markdown_table(['press', 'set force [N]', 'from [s]', 'until [s]', 'overshoot',
                           'settling [s]', 'force error', 'losses', 'peak [N]'],
                          [[label] + metric_cells(m, PRESS_KEYS) for label, m in
                           presses.items()])


def metrics_table(metrics: dict) -> str:
    """Markdown table of {label: metrics}."""
    head = ('| run | settling time [s] | overshoot [%] | peak force [N] | final error [deg] '
            '| impulse 0.1 s [N s] |\n|---|---|---|---|---|---|\n')
    rows = [f"| {k} | {m['settling_time']:.3f} | {100 * m['overshoot']:.1f} | "
            f"{m['peak_force']:.1f} | {math.degrees(m['final_error']):.3f} | "
            f"{m['early_impulse']:.1f} |" for k, m in metrics.items()]
    return head + '\n'.join(rows) + '\n'
