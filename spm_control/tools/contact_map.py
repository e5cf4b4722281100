"""contact_map: where C4 (and C3) are stable against a plane, on Dask like ``study``.

Every cell is case study C without ROS (``spm_sim.contact_case``) at one environment
stiffness (1e2 ... 1e6 N/m, log) and, for C4, one stiffness K and damping ratio; cells go to
Dask (an embedded LocalCluster on 127.0.0.1, or ``--scheduler tcp://HOST:PORT``; the cluster
helper is study's).  Writes into ``--out``:

  map.csv        one row per cell (spm_sim.contact_map.COLUMNS), in grid order, floats in full
                 precision: byte-identical for the same command, whatever the workers
  map.png        the stable region: k_e against K, one panel per damping ratio (C3's row on top)

    contact_map --quick --out /tmp/map
"""
from __future__ import annotations

import argparse
import csv
import os
import uuid
from pathlib import Path

from spm_control.controllers import C3, C4
from spm_control.tools.cluster import add_cluster_options
from spm_control.tools.study import SCHEDULER_RE, dask_client
from spm_control.tools.plots import save_png
from spm_sim import contact_map as core


def parse_args(argv=None):
    """Parse the command line."""
    ap = argparse.ArgumentParser(prog='contact_map', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--quick', action='store_true', help='a coarse grid (5 x 3 x 2 + C3)')
    ap.add_argument('--out', type=Path, default=Path('contact_map'))
    add_cluster_options(ap)
    ns = ap.parse_args(argv)
    if ns.scheduler is not None and not SCHEDULER_RE.match(ns.scheduler):
        ap.error(f'--scheduler must look like tcp://HOST:PORT, got {ns.scheduler!r}')
    if ns.workers is not None and ns.workers < 1:
        ap.error(f'--workers must be >= 1, got {ns.workers}')
    return ns


def run_cells(cells, scheduler=None, workers=1) -> list[dict]:
    """Run every cell on Dask (one cell per task); rows in the order of ``cells``."""
    with dask_client(scheduler, workers) as client:
        token = uuid.uuid4().hex[:12]
        futures = client.map(core.run_batch, [[c] for c in cells],
                             key=[f'spm-contact-map-{token}-{i}' for i in range(len(cells))])
        rows = [r for f in futures for r in f.result()]
    return rows


def write_csv(rows, path: Path) -> None:
    """map.csv: COLUMNS, floats as repr (full precision), in grid order."""
    with open(path, 'w', newline='', encoding='utf-8') as f:
        w = csv.DictWriter(f, fieldnames=core.COLUMNS, lineterminator='\n')
        w.writeheader()
        for r in rows:
            w.writerow({k: repr(float(v)) if isinstance(v, float) else v
                        for k, v in r.items() if k in core.COLUMNS})


def plot_map(rows, path: Path) -> None:
    """Stable (green) and unstable (red) cells: K against k_e per damping ratio; C3 on top."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    c4 = [r for r in rows if r['controller'] == C4]
    zetas = sorted({r['damping_ratio'] for r in c4})
    fig, axes = plt.subplots(1, len(zetas), figsize=(4.5 * len(zetas), 4.0), squeeze=False,
                             sharey=True)
    for ax, z in zip(axes[0], zetas):
        for r in (r for r in c4 if r['damping_ratio'] == z):
            ax.scatter(r['env_stiffness'], r['stiffness'], s=120, marker='s',
                       color='tab:green' if r['stable'] else 'tab:red')
        for r in (r for r in rows if r['controller'] == C3):
            ax.scatter(r['env_stiffness'], max(x['stiffness'] for x in c4) * 2.0, s=60,
                       marker='o', color='tab:green' if r['stable'] else 'tab:red')
        ax.set_xscale('log')
        ax.set_yscale('log')
        ax.set_xlabel('environment stiffness k_e [N/m]')
        ax.set_title(f'C4, damping ratio {z:g} (circles: C3)')
    axes[0][0].set_ylabel('C4 stiffness K [N m/rad]')
    fig.suptitle('case C: stable (green) / unstable (red)')
    save_png(fig, path)


def main(argv=None) -> int:
    """Entry point of ``contact_map``."""
    ns = parse_args(argv)
    ns.out.mkdir(parents=True, exist_ok=True)
    cells = core.grid(ns.quick)
    workers = ns.workers or os.cpu_count() or 1
    rows = run_cells(cells, ns.scheduler, workers)
    write_csv(rows, ns.out / 'map.csv')
    plot_map(rows, ns.out / 'map.png')
    stable = sum(bool(r['stable']) for r in rows)
    print(f'{len(rows)} cells, {stable} stable: {ns.out / "map.csv"}, {ns.out / "map.png"}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
