"""What TF costs the composed graph: its CPU with the kinematics node's TF on and off, one run.

``python benchmarks/tf_cost.py [--seconds 10] [--rounds 5]``: the graph of ``make bench``'s
loop measurement (``run._realtime_graph``: plant, kinematics, controller C3, commander in one
process, realtime, 1 kHz) with ``tf_publish:=tf`` (the default: /tf at 100 Hz of sim time)
and ``tf_publish:=none``, alternated round by round so that both see the same minutes of the
machine; prints each run and the medians [cores] (docs/results.md).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import run as bench


def _with_params(extra):
    plain = bench.start

    def start(exe, *args, **kw):
        return plain(exe, *args, *extra, **kw)
    return plain, start


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--seconds', type=float, default=10.0)
    ap.add_argument('--rounds', type=int, default=5)
    ns = ap.parse_args(argv)
    cores = {'tf': [], 'none': []}
    for k in range(ns.rounds):
        for mode in ('tf', 'none'):
            plain, bench.start = _with_params(['-p', f'tf_publish:={mode}'])
            try:
                r = bench._realtime_graph(ns.seconds)
            except KeyError as exc:          # no plant_status in time (a loaded machine)
                print(f'round {k + 1}/{ns.rounds} tf_publish={mode}: no reading ({exc})',
                      flush=True)
                continue
            finally:
                bench.start = plain
            cores[mode].append(r['cpu_us_per_cycle'] * bench.LOOP_HZ * 1e-6)
            print(f"round {k + 1}/{ns.rounds} tf_publish={mode}: {cores[mode][-1]:.4f} cores, "
                  f"missed {r['missed']:.4f}, load {r['load']:.1f}, {r['date']}", flush=True)
    med = {m: statistics.median(v) for m, v in cores.items()}
    print(json.dumps({'date': time.strftime('%Y-%m-%d %H:%M'), 'load': os.getloadavg()[0],
                      'median_cores': med, 'tf_cost_cores': med['tf'] - med['none'],
                      'runs': cores}))
    return 0


if __name__ == '__main__':
    sys.exit(main())
