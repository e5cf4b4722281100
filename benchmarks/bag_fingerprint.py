"""Fingerprints of lockstep case-study runs: what a deterministic run repeats, one line per run.

    python benchmarks/bag_fingerprint.py results/caseA_C3 results/caseC_k1e4/caseC_C4 ...

Each argument is a run directory of ``case_study`` (its ``bag/`` and ``metrics.json``).  A line
holds the run, the SHA-256 of the bag's messages (``case_study.bag_digest``: per topic, in
order, re-sends and wall-clock fields left out) and of the metrics but for the wall-clock
ones.  Two code versions give the same lines when their lockstep runs are identical;
``--compare FILE`` checks the lines against a file written earlier (exit 1 on a difference).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

#: what metrics.json holds about the wall clock and the transport (re-sends, counts)
WALL_METRICS = ('wall_time', 'wall_per_sim_s', 'bag_counts', 'recorder_counts',
                'plant_published', 'plant_missed_fraction')


def fingerprint(run: Path) -> str:
    """One line: the run's name, the bag's digest and the simulated metrics' digest."""
    from spm_control.tools.case_study import bag_digest
    bag = bag_digest(run / 'bag')
    metrics = json.loads((run / 'metrics.json').read_text())
    sim = {k: v for k, v in metrics.items() if k not in WALL_METRICS}
    bag_sha = hashlib.sha256(json.dumps(bag, sort_keys=True).encode()).hexdigest()
    met_sha = hashlib.sha256(json.dumps(sim, sort_keys=True).encode()).hexdigest()
    count = sum(t['count'] for t in bag.values())
    return f'{run.name} messages {count} bag {bag_sha} metrics {met_sha}'


def closed_loop_fingerprints() -> list[str]:
    """One line per ROS-free run (spm_sim): cases A and B with C1-C3, case C with C3 and C4."""
    import dataclasses

    import numpy as np

    from spm_control.controllers import PID_CONTROLLERS
    from spm_sim.closed_loop import run_case
    from spm_sim.contact_case import run_contact_case

    def digest(run) -> str:
        h = hashlib.sha256()
        for f in dataclasses.fields(run):
            value = getattr(run, f.name)
            h.update(f.name.encode())
            h.update(np.ascontiguousarray(value).tobytes() if isinstance(value, np.ndarray)
                     else repr(value).encode())
        return h.hexdigest()
    lines = [f'closed_loop {case} {c} {digest(run_case(case, c, duration=1.5))}'
             for case in ('A', 'B') for c in PID_CONTROLLERS]
    lines += [f'contact_case C {c} {digest(run_contact_case(c, 1e4))}'
              for c in ('C3', 'C4')]
    return lines


def main(argv=None) -> int:
    """Print the fingerprints; with --compare, check them against a file."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('runs', nargs='*', type=Path)
    ap.add_argument('--closed-loop', action='store_true',
                    help='also the ROS-free runs of spm_sim (closed_loop, contact_case)')
    ap.add_argument('--compare', type=Path, default=None,
                    help='a file of lines printed earlier: exit 1 when a line differs')
    ns = ap.parse_args(argv)
    lines = [fingerprint(r) for r in ns.runs]
    lines += closed_loop_fingerprints() if ns.closed_loop else []
    print('\n'.join(lines))
    if ns.compare is None:
        return 0
    before = [ln for ln in ns.compare.read_text().splitlines() if ln and not ln.startswith('#')]
    same = before == lines
    print('identical' if same else f'DIFFERENT from {ns.compare}')
    return 0 if same else 1


if __name__ == '__main__':
    sys.exit(main())
