"""study: the Monte Carlo sensitivity study of C1, C2, C3 and C5 to calibration and model errors.

Every run is the ROS-free closed loop (``spm_sim.closed_loop.run_case``, the controller
classes the nodes run): the controller on the nominal robot, the plant on a perturbed one
(factors in ``spm_sim.study``).  The runs go to Dask: an embedded ``LocalCluster`` on
127.0.0.1 by default, or an existing cluster with ``--scheduler tcp://HOST:PORT`` (its
workers need this package importable).  Writes into ``--out``:

  runs.csv       one row per run (a failing run is a row with stable=False and its reason)
  summary.json   percentiles per case/controller/factor/level and the sensitivity at full
                 scale; byte-identical for the same options (no timings, whatever the
                 number of workers)
  table.md       the sensitivity tables of docs/study.md
  timing.json    wall time, workers and throughput of this invocation
  <factor>.png   true and believed final error against the factor's size, per controller
  overview.png   increase of the true error at full scale, every factor and controller

    study --quick --out /tmp/study          # every factor at 0 and full scale: < 1 min idle
    study                                   # the full default (make study)
    study --factors encoder_offset,mass --levels 0,0.5,1 --draws 4 --cases A --controllers C1,C3
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import sys
import time
import uuid
from pathlib import Path

from spm_control import exit_codes
from spm_control.controllers import CONTROLLER_NAMES, PID_CONTROLLERS, POSITION_CONTROLLERS
from spm_control.tools import results_page
from spm_control.tools.cluster import (add_cluster_options, check_cluster, cluster_run,
                                       dask_client, interrupt_on_sigterm)
from spm_control.tools.plots import save_png
from spm_sim import study as core

QUICK = {'levels': '0,1', 'draws': 2}
FULL = {'levels': '0,0.25,0.5,1', 'draws': 6}
SCHEDULER_RE = re.compile(r'^(tcp|tls)://[A-Za-z0-9_.\-\[\]:]+:\d{1,5}$')


def _csv_list(text: str) -> list[str]:
    return [t.strip() for t in text.split(',') if t.strip()]


def parse_args(argv=None):
    """Options and the planned runs; exits 2 with the reason when an option makes no sense."""
    ap = argparse.ArgumentParser(prog='study', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--quick', action='store_true',
                    help=f'levels {QUICK["levels"]}, {QUICK["draws"]} draws (options given '
                         'explicitly still win)')
    ap.add_argument('--factors', default='all',
                    help='comma list of ' + ', '.join(core.FACTORS) + ' or "all" (the ones '
                         'this core models)')
    ap.add_argument('--levels', default=None,
                    help=f'comma list of fractions of each factor\'s full scale '
                         f'(default {FULL["levels"]})')
    ap.add_argument('--draws', type=int, default=None,
                    help=f'random draws per level (default {FULL["draws"]})')
    ap.add_argument('--cases', default='A,B', help='comma list of A, B')
    ap.add_argument('--controllers', default=','.join(PID_CONTROLLERS),
                    help=f'comma list of {", ".join(POSITION_CONTROLLERS)} (default the '
                         "paper's three)")
    ap.add_argument('--duration', type=float, default=4.0, help='simulated time per run [s]')
    ap.add_argument('--out', default='results/study', help='output folder')
    add_cluster_options(ap)
    ap.add_argument('--no-progress', action='store_true', help='no progress bar')
    results_page.add_option(ap)
    ns = ap.parse_args(argv)
    results_page.check_option(ap, ns, 'study')
    preset = QUICK if ns.quick else FULL
    levels = ns.levels if ns.levels is not None else preset['levels']
    ns.draws = ns.draws if ns.draws is not None else preset['draws']
    try:
        ns.level_fractions = [float(v) for v in _csv_list(levels)]
    except ValueError:
        ap.error(f'--levels must be a comma list of numbers, got {levels!r}')
    ns.factor_names = core.available_factors() if ns.factors == 'all' \
        else _csv_list(ns.factors)
    ns.case_names, ns.controller_names = _csv_list(ns.cases), _csv_list(ns.controllers)
    try:
        ns.specs = core.plan(ns.factor_names, ns.level_fractions, ns.draws, ns.case_names,
                             ns.controller_names, duration=ns.duration)
    except core.StudyError as exc:
        ap.error(str(exc))
    check_cluster_and_out(ap, ns)
    return ns


def check_cluster_and_out(ap, ns) -> None:
    """Check --scheduler / --workers (set ns.workers) and make --out; ap.error with the reason."""
    if ns.scheduler is not None:
        if not SCHEDULER_RE.match(ns.scheduler):
            ap.error(f'--scheduler must look like tcp://HOST:PORT, got {ns.scheduler!r}')
        if ns.workers is not None:
            ap.error('--workers applies to the embedded cluster only, not with --scheduler')
    ns.workers = ns.workers if ns.workers is not None else (os.cpu_count() or 1)
    if ns.workers < 1:
        ap.error(f'--workers must be >= 1, got {ns.workers}')
    ns.out = Path(ns.out)
    try:
        ns.out.mkdir(parents=True, exist_ok=True)
        probe = ns.out / '.study_write_test'
        probe.write_text('')
        probe.unlink()
    except OSError as exc:
        ap.error(f'--out {str(ns.out)!r} is not a writable folder: {exc}')


# ---------------------------------------------------------------------------------------
# running on Dask
# ---------------------------------------------------------------------------------------

class Progress:
    """A one-line text progress bar on stderr (a line per 10 % when stderr is no terminal)."""

    def __init__(self, total: int, enabled: bool = True, stream=sys.stderr):
        self.total, self.done, self.unstable = total, 0, 0
        self.enabled, self.stream = enabled, stream
        self.tty = stream.isatty()
        self.t0 = time.monotonic()
        self._last_decile = -1

    def update(self, row: dict) -> None:
        """Count one finished run."""
        self.done += 1
        self.unstable += not row['stable']
        if not self.enabled:
            return
        decile = 10 * self.done // self.total
        if not self.tty and decile == self._last_decile and self.done != self.total:
            return
        self._last_decile = decile
        elapsed = time.monotonic() - self.t0
        left = elapsed / self.done * (self.total - self.done)
        bar = '#' * (30 * self.done // self.total)
        text = (f'[{bar:<30}] {self.done}/{self.total} runs, {self.unstable} unstable, '
                f'{elapsed:.0f} s, ~{left:.0f} s left')
        self.stream.write(('\r' + text) if self.tty else text + '\n')
        if self.tty and self.done == self.total:
            self.stream.write('\n')
        self.stream.flush()


#: exit code when some runs failed (their rows, with the reason, are written)
EXIT_RUNS_FAILED = exit_codes.INCOMPLETE.code

#: runs per Dask task at most (a run is ~0.1-0.2 s: fewer round trips to the scheduler)
BATCH = 4


def batch_size(runs: int, cores: int) -> int:
    """Return the runs per task: up to BATCH, at least 8 tasks per core (no idle tail)."""
    return max(1, min(BATCH, runs // (8 * max(cores, 1))))


def run_all(specs, scheduler=None, workers=1, progress=True, physics=None):
    """Run every distinct spec once on Dask, after checking every worker (check_cluster).

    physics: the robot, cases and gains sent with every task (default: this machine's
    config/).  Returns (rows, timing): one row per spec in the order of ``specs``; the
    seconds to start the cluster (``cluster_start_s``), to check it (``check_s``) and from
    the first submission to the last result (``runs_wall_s``).  Raises ClusterError before
    any run when a worker differs.
    """
    from distributed import as_completed
    unique = {}
    for s in specs:
        unique.setdefault(s.identity(), s)
    reps = list(unique.values())
    results = {}
    bar = Progress(len(reps), progress)
    timing = {}
    t0 = time.monotonic()
    physics = physics or core.physics_from_config()
    with dask_client(scheduler, workers) as client:
        timing['cluster_start_s'] = time.monotonic() - t0
        t1 = time.monotonic()
        checked = check_cluster(client)
        timing['check_s'] = time.monotonic() - t1
        t1 = time.monotonic()
        token = uuid.uuid4().hex[:12]          # keys unique on a shared scheduler
        nthreads = client.nthreads()
        size = batch_size(len(reps), sum(nthreads.get(w, 0) for w in checked) or workers)
        batches = [reps[i:i + size] for i in range(0, len(reps), size)]
        keys = [f'spm-study-{token}-{i}' for i in range(len(batches))]
        futures = client.map(core.run_batch, batches, key=keys, physics=physics,
                             expect=core.environment(), workers=checked,
                             allow_other_workers=False, pure=False)
        which = {f.key: b for f, b in zip(futures, batches)}
        for fut in as_completed(futures):
            batch = which[fut.key]
            try:
                rows = fut.result()
            except core.PROGRAMMING_ERRORS:  # a bug, not a lost worker: loudly
                raise
            except Exception as exc:       # the worker died: still rows, with the reason
                rows = [_lost_row(spec, exc) for spec in batch]
            for spec, row in zip(batch, rows):
                results[spec.identity()] = row
                bar.update(row)
            fut.release()
        timing['runs_per_task'] = size
        timing['runs_wall_s'] = time.monotonic() - t1
    rows = []
    for s in specs:
        row = dict(results[s.identity()])
        row.update(factor=s.factor, level=s.level, unit=core.FACTORS[s.factor].unit,
                   draw=s.draw, seed=s.seed)
        rows.append(row)
    return rows, timing


def _lost_row(spec, exc) -> dict:
    """Row of a run whose worker failed (the run itself never raises)."""
    row = {c: math.nan for c in core.COLUMNS}
    row.update(case=spec.case, controller=spec.controller, factor=spec.factor,
               level=spec.level, unit=core.FACTORS[spec.factor].unit, draw=spec.draw,
               seed=spec.seed, settled=False, off_stops=False, stable=False,
               reason=f'worker failed: {type(exc).__name__}: {exc}'.replace('\n', ' '))
    return row


# ---------------------------------------------------------------------------------------
# outputs
# ---------------------------------------------------------------------------------------

def write_csv(rows, path: Path) -> None:
    """runs.csv: COLUMNS, floats in full precision (repr), sorted by case/controller/factor."""
    with open(path, 'w', newline='', encoding='utf-8') as f:
        w = csv.DictWriter(f, fieldnames=core.COLUMNS, lineterminator='\n')
        w.writeheader()
        for r in sorted(rows, key=core.row_order):
            w.writerow({k: repr(v) if isinstance(v, float) else v for k, v in r.items()
                        if k in core.COLUMNS})


def sensitivity_table(summary: dict) -> str:
    """Markdown: per factor and case, the shift of the real final pose at full scale."""
    sens = summary['sensitivity']
    ctrls = list(dict.fromkeys(g['controller'] for g in summary['groups']))
    head = ('| factor (full scale) | case | '
            + ' | '.join(f'{c} shift p50 / p95 [deg]' for c in ctrls)
            + ' | most sensitive |\n|' + '---|' * (3 + len(ctrls)) + '\n')
    lines = []
    for factor, by_case in sens.items():
        mult, unit = core.FACTORS[factor].display
        for case, e in by_case.items():
            cells = []
            for c in ctrls:
                v = e['controllers'].get(c)
                cells.append('-' if v is None else
                             f'{_fmt(v["shift_p50_deg"])} / {_fmt(v["shift_p95_deg"])}'
                             + ('' if v['stable_fraction'] == 1 else
                                f' ({100 * v["stable_fraction"]:.0f} % stable)'))
            lines.append(f'| {factor} ({e["level"] * mult:.3g} {unit}) | {case} | '
                         + ' | '.join(cells) + f' | {e["most_sensitive"]} |')
    return head + '\n'.join(lines) + '\n'


def response_table(summary: dict) -> str:
    """Markdown: nominal response, then p95 settling time, overshoot, ripple at full scale."""
    ctrls = list(dict.fromkeys(g['controller'] for g in summary['groups']))
    out = ['| nominal | true error [deg] | settling [s] | overshoot [%] | peak thrust [N] |',
           '|---|---|---|---|---|']
    for key, n in summary['nominal'].items():
        out.append(f'| {key} | {_fmt(n["true_error_deg"])} | {_fmt(n["settling_time"], 2)} | '
                   f'{_fmt(n["overshoot"], 1, 100)} | {_fmt(n["peak_force"], 0)} |')
    out += ['', '| factor (full scale) | case | '
            + ' | '.join(f'{c} settling [s] / overshoot [%] / ripple [N]' for c in ctrls)
            + ' |', '|' + '---|' * (2 + len(ctrls))]
    for factor, by_case in summary['sensitivity'].items():
        mult, unit = core.FACTORS[factor].display
        for case, e in by_case.items():
            cells = []
            for c in ctrls:
                v = e['controllers'].get(c)
                cells.append('-' if v is None else
                             f'{_fmt(v["settling_p95_s"], 2)} / '
                             f'{_fmt(v["overshoot_p95"], 1, 100)} / '
                             f'{_fmt(v["ripple_p95_N"], 2)}')
            out.append(f'| {factor} ({e["level"] * mult:.3g} {unit}) | {case} | '
                       + ' | '.join(cells) + ' |')
    return '\n'.join(out) + '\n'


def _fmt(x, digits: int = 3, scale: float = 1.0) -> str:
    """``x * scale`` with ``digits`` decimals; 'n/a' for None (no finite value: failed runs)."""
    return 'n/a' if x is None else f'{x * scale:.{digits}f}'


COLOURS = dict(zip(CONTROLLER_NAMES,
                   ('tab:blue', 'tab:orange', 'tab:green', 'tab:red', 'tab:purple')))


def plot_factor(summary: dict, factor: str, path: Path) -> None:
    """Against the factor's size, per case and controller (median, p5-p95 band).

    Top: the true final error (believed error dashed); bottom: the shift of the real final
    pose from the controller's nominal one.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    mult, unit = core.FACTORS[factor].display
    groups = [g for g in summary['groups'] if g['factor'] == factor]
    cases = list(dict.fromkeys(g['case'] for g in groups))
    fig, axes = plt.subplots(2, len(cases), figsize=(5.5 * len(cases), 7.5), squeeze=False)
    for j, case in enumerate(cases):
        for ctrl in dict.fromkeys(g['controller'] for g in groups):
            gs = sorted((g for g in groups if g['case'] == case and g['controller'] == ctrl),
                        key=lambda g: g['level'])
            x = [g['level'] * mult for g in gs]

            def col(key, q, gs=gs):
                return [g[key][q] if g[key][q] is not None else math.nan for g in gs]
            c = COLOURS.get(ctrl)
            for ax, key in zip(axes[:, j], ('true_error_deg', 'shift_deg')):
                ax.fill_between(x, col(key, 'p5'), col(key, 'p95'), color=c, alpha=0.2)
                ax.plot(x, col(key, 'p50'), '-o', color=c, label=ctrl)
            axes[0, j].plot(x, col('believed_error_deg', 'p50'), '--', color=c,
                            label=f'{ctrl} believed')
        for ax, what in zip(axes[:, j], ('final error to the set point',
                                         'shift from the nominal final pose')):
            ax.set_xlabel(f'{factor} [{unit}]')
            ax.set_ylabel(f'{what} [deg]')
            ax.set_title(f'case {case}: {what}', fontsize=9)
            ax.grid(True, which='both', alpha=0.3)
            ax.legend(fontsize=7)
        axes[0, j].set_yscale('log')
    fig.suptitle(f'{factor}: median, p5-p95 band over the draws; dashed: believed',
                 fontsize=9)
    save_png(fig, path)


def plot_overview(summary: dict, path: Path) -> None:
    """Bars: p95 shift of the real final pose at full scale per factor and controller."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    sens = summary['sensitivity']
    factors = list(sens)
    cases = list(dict.fromkeys(c for f in sens.values() for c in f))
    ctrls = list(dict.fromkeys(g['controller'] for g in summary['groups']))
    fig, axes = plt.subplots(len(cases), 1, figsize=(10, 3.6 * len(cases)), squeeze=False)
    width = 0.8 / max(len(ctrls), 1)
    for ax, case in zip(axes[:, 0], cases):
        for j, ctrl in enumerate(ctrls):
            vals = [(sens[f][case]['controllers'].get(ctrl) or {}).get('shift_p95_deg')
                    for f in factors]
            ax.bar([i + (j - (len(ctrls) - 1) / 2) * width for i in range(len(factors))],
                   [v or 0.0 for v in vals], width, color=COLOURS.get(ctrl), label=ctrl)
        ax.set_yscale('symlog', linthresh=1e-3)
        ax.set_xticks(range(len(factors)))
        ax.set_xticklabels(factors, fontsize=8)
        ax.set_ylabel('p95 shift of the real final pose [deg]')
        ax.set_title(f'case {case}: each factor at full scale, against the nominal run')
        ax.grid(True, axis='y', alpha=0.3)
        ax.legend()
    save_png(fig, path)


def provenance(physics) -> dict:
    """Return what the numbers depend on besides the options: package version, physics."""
    return {'package_version': core.package_version(), 'physics_sha256': physics.digest()}


def report_tables(summary: dict, level: str = '##') -> str:
    """Return table.md: the sensitivity and response tables under headings of ``level``."""
    return (f'{level} Shift of the real final pose from the nominal one, at full scale (p95 '
            f'over draws)\n\n' + sensitivity_table(summary)
            + f'\n{level} Response at full scale (p95 over draws)\n\n' + response_table(summary))


def write_outputs(rows, ns, wall: float, run_timing: dict, physics=None) -> dict:
    """runs.csv, summary.json, table.md, timing.json and the figures into ``ns.out``."""
    options = {'factors': ns.factor_names, 'level_fractions': ns.level_fractions,
               'draws': ns.draws, 'cases': ns.case_names, 'controllers': ns.controller_names,
               'duration': ns.duration, 'dt': core.RunSpec.dt}
    summary = core.summarise(rows, options)
    summary['provenance'] = provenance(physics or core.physics_from_config())
    write_csv(rows, ns.out / 'runs.csv')
    (ns.out / 'summary.json').write_text(json.dumps(summary, indent=1) + '\n')
    (ns.out / 'table.md').write_text(report_tables(summary))
    distinct = len({s.identity() for s in ns.specs})
    sim = distinct * ns.duration
    workers = ns.workers if ns.scheduler is None else None
    runs_wall = run_timing['runs_wall_s']
    timing = {'wall_s': round(wall, 2), 'cluster_start_s': round(run_timing['cluster_start_s'], 2),
              'check_s': round(run_timing.get('check_s', 0.0), 2),
              'runs_wall_s': round(runs_wall, 2), 'runs': len(rows), 'distinct_runs': distinct,
              'runs_per_task': run_timing.get('runs_per_task'),
              'workers': workers, 'scheduler': ns.scheduler or 'embedded LocalCluster',
              'simulated_s': sim, 'sim_s_per_wall_s': round(sim / runs_wall, 2),
              'sim_s_per_wall_s_per_core':
                  round(sim / runs_wall / workers, 2) if workers else None,
              'load_average_1min_at_end': round(os.getloadavg()[0], 2)}
    (ns.out / 'timing.json').write_text(json.dumps(timing, indent=1) + '\n')
    for factor in ns.factor_names:
        plot_factor(summary, factor, ns.out / f'{factor}.png')
    plot_overview(summary, ns.out / 'overview.png')
    return timing


def main(argv=None) -> int:
    """Entry point of ``study``."""
    measurement = results_page.Measurement(command=results_page.command_line(argv, 'study'))
    ns = parse_args(argv)
    distinct = len({s.identity() for s in ns.specs})
    where = ns.scheduler or f'a LocalCluster of {ns.workers} workers on 127.0.0.1'
    print(f'study: {len(ns.specs)} rows, {distinct} distinct runs of {ns.duration} s '
          f'on {where}', file=sys.stderr)

    interrupt_on_sigterm()
    t0 = time.monotonic()
    physics = core.physics_from_config()
    with cluster_run('study') as run:
        rows, run_timing = run_all(ns.specs, ns.scheduler, ns.workers, not ns.no_progress,
                                   physics)
    if run.exit_code is not None:
        return run.exit_code
    timing = write_outputs(rows, ns, time.monotonic() - t0, run_timing, physics)
    summary = json.loads((ns.out / 'summary.json').read_text())
    print(sensitivity_table(summary), end='')
    print(f'study: {timing["runs"]} rows in {timing["wall_s"]} s, '
          f'{timing["sim_s_per_wall_s"]} simulated s per wall s; results in {ns.out}',
          file=sys.stderr)
    if ns.results_page:
        measurement.write(ns.results_page, 'study', 'make study',
                          f'{timing["runs"]} rows ({timing["distinct_runs"]} distinct runs of '
                          f'{ns.duration} s), {timing["runs_wall_s"]} s of runs on '
                          + (f'{ns.workers} workers' if ns.scheduler is None
                             else ns.scheduler) + '; every row in '
                          f'`{ns.out}/runs.csv`.\n\n' + report_tables(summary, '###'))
    if summary['failed']:
        reasons = sorted({r['reason'][:160] for r in rows
                          if not math.isfinite(r['true_error_deg'])})
        print(f'study: {summary["failed"]} of {summary["runs"]} runs failed (rows with their '
              'reason in runs.csv):\n  ' + '\n  '.join(reasons[:5]), file=sys.stderr)
        return EXIT_RUNS_FAILED
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
