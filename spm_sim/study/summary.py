"""The summary: percentiles per (case, controller, factor, level), sensitivity at full scale."""
from __future__ import annotations

import math

import numpy as np

from .factors import FACTORS
from .runs import _angle_deg

PERCENTILES = (5, 50, 95)


def _num(x):
    """Return a float for JSON: 6 significant digits, at most 9 decimals; None for NaN."""
    x = float(x)
    return float(f'{round(x, 9):.6g}') if math.isfinite(x) else None


def _stats(values) -> dict:
    """p5, p50, p95 and max of the finite values (None when there are none)."""
    v = np.asarray([x for x in values if math.isfinite(x)], dtype=float)
    if v.size == 0:
        return {**{f'p{q}': None for q in PERCENTILES}, 'max': None}
    return {**{f'p{q}': _num(np.percentile(v, q)) for q in PERCENTILES}, 'max': _num(v.max())}


def group_rows(rows) -> dict:
    """Rows by (case, controller, factor, level), each list in draw order."""
    groups = {}
    for r in sorted(rows, key=row_order):
        groups.setdefault((r['case'], r['controller'], r['factor'], r['level']), []).append(r)
    return groups


def row_order(r) -> tuple:
    """Sort key of a row: case, controller, factor (table order), level, draw."""
    return (r['case'], r['controller'], list(FACTORS).index(r['factor']), r['level'],
            r['draw'])


#: controllers whose p95 shifts differ by less than this (fraction, or TIE_DEG) are tied
TIE_FRACTION = 0.1
TIE_DEG = 0.005


def most_sensitive(p95: dict) -> str:
    """Name the controller with the largest p95 shift, or the tied ones joined by '='.

    Tied (e.g. 'C1=C3'): within TIE_FRACTION of the largest or TIE_DEG [deg] of it.
    """
    vals = {c: (v if v is not None else math.inf) for c, v in p95.items()}
    top = max(vals.values())
    near = [c for c, v in vals.items() if top - v <= max(TIE_FRACTION * top, TIE_DEG)]
    return '='.join(sorted(near))


def _shift(row, pose) -> float:
    """Angle [deg] between a row's real final pose and ``pose`` (NaN when either is)."""
    phi = [row[k] for k in ('phi_x', 'phi_y', 'phi_z')]
    if not all(math.isfinite(v) for v in phi + list(pose)):
        return math.nan
    return _angle_deg(np.array(phi), np.array(pose))


def summarise(rows, options: dict) -> dict:
    """Summarise the rows (JSON-ready, deterministic for the same rows and options).

    ``groups``: per (case, controller, factor, level) the count, stable count, percentiles
    of the true, believed and invisible errors, of the *shift* (the angle between the real
    final pose and the same controller's nominal final pose: how far the factor moves
    where the robot really ends up), of the increase of the true error over the nominal
    run, and of the step metrics.  ``sensitivity``: per factor and case, at the largest
    level, the p50/p95 shift per controller and which controller moves most.
    """
    groups = group_rows(rows)
    nominal = {}
    for (case, ctrl, _, level), rs in groups.items():
        if level == 0.0:
            nominal[(case, ctrl)] = rs[0]
    out_groups = []
    for (case, ctrl, factor, level), rs in groups.items():
        nom = nominal.get((case, ctrl), {})
        base = nom.get('true_error_deg', math.nan)
        pose = [nom.get(k, math.nan) for k in ('phi_x', 'phi_y', 'phi_z')]
        out_groups.append({
            'case': case, 'controller': ctrl, 'factor': factor, 'level': _num(level),
            'runs': len(rs), 'stable': sum(bool(r['stable']) for r in rs),
            'off_stops': sum(bool(r['off_stops']) for r in rs),
            'true_error_deg': _stats(r['true_error_deg'] for r in rs),
            'believed_error_deg': _stats(r['believed_error_deg'] for r in rs),
            'invisible_error_deg': _stats(r['invisible_error_deg'] for r in rs),
            'shift_deg': _stats(_shift(r, pose) for r in rs),
            'increase_deg': _stats(r['true_error_deg'] - base for r in rs),
            'settling_time': _stats(r['settling_time'] for r in rs),
            'overshoot': _stats(r['overshoot'] for r in rs),
            'peak_force': _stats(r['peak_force'] for r in rs),
            'time_saturated': _stats(r['time_saturated'] for r in rs),
            'thrust_ripple': _stats(r['thrust_ripple'] for r in rs),
            'reasons': sorted({r['reason'].split(':')[0] for r in rs if r['reason']}),
        })
    sensitivity = {}
    for factor in dict.fromkeys(g['factor'] for g in out_groups):
        for case in dict.fromkeys(g['case'] for g in out_groups):
            mine = [g for g in out_groups if g['factor'] == factor and g['case'] == case]
            top = max(g['level'] for g in mine)
            at = {g['controller']: g for g in mine if g['level'] == top}
            entry = {'level': top, 'controllers': {
                c: {'shift_p50_deg': g['shift_deg']['p50'],
                    'shift_p95_deg': g['shift_deg']['p95'],
                    'increase_p95_deg': g['increase_deg']['p95'],
                    'true_error_p95_deg': g['true_error_deg']['p95'],
                    'believed_error_p95_deg': g['believed_error_deg']['p95'],
                    'invisible_p95_deg': g['invisible_error_deg']['p95'],
                    'settling_p95_s': g['settling_time']['p95'],
                    'overshoot_p95': g['overshoot']['p95'],
                    'ripple_p95_N': g['thrust_ripple']['p95'],
                    'stable_fraction': _num(g['stable'] / g['runs'])}
                for c, g in at.items()}}
            entry['most_sensitive'] = most_sensitive(
                {c: g['shift_deg']['p95'] for c, g in at.items()}) if top > 0 else None
            sensitivity.setdefault(factor, {})[case] = entry
    return {
        'options': options,
        'factors': {n: {'unit': FACTORS[n].unit, 'full_scale': FACTORS[n].full_scale,
                        'random': FACTORS[n].random, 'description': FACTORS[n].description}
                    for n in dict.fromkeys(r['factor'] for r in rows)},
        'runs': len(rows),
        'failed': sum(1 for r in rows if not math.isfinite(r['true_error_deg'])),
        'unstable': sum(1 for r in rows if not r['stable']),
        'nominal': {f'{case} {ctrl}': {k: _num(r[k]) for k in
                                       ('true_error_deg', 'believed_error_deg',
                                        'settling_time', 'overshoot', 'peak_force')}
                    for (case, ctrl), r in sorted(nominal.items())},
        'groups': out_groups,
        'sensitivity': sensitivity,
    }
