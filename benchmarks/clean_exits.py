"""Clean exits: two composed graphs, as test_two_robots runs them, started and stopped again.

``python benchmarks/clean_exits.py --runs 60`` starts ``/left`` (C3, free space) and
``/right`` (C4 on the plane, on the left one's clock) in one domain, waits until both
plants have released their brakes, lets them run ``--hold`` seconds, then stops the left one
and then the right one (SIGINT first, the project's stop sequence) and prints one JSON line
per run: each graph's exit code and how long its stop took.  Every code must be 0; -11 is a
segfault, -6 an abort.  Exits 1 when a stop was not clean.  Needs the set-up (``make
setup``); loopback DDS, in a domain of its own unless SPM_BENCH_ROS_DOMAIN_ID sets one.
"""
import argparse
import json
import os
import sys
import time

from _common import isolate, node_group, start_node

isolate('SPM_BENCH_ROS_DOMAIN_ID', 83)

#: the two robots of test_two_robots (its arguments)
GRAPHS = {
    'left': ['-r', '__ns:=/left', '-p', 'frame_prefix:=left_', '-p', 'controller:=C3'],
    'right': ['-r', '__ns:=/right', '-p', 'frame_prefix:=right_', '-p', 'controller:=C4',
              '-p', 'publish_clock:=false', '-p', 'environment:=plane',
              '-p', 'env_stiffness:=10000.0'],
}


def one_run(hold: float, start_timeout: float = 120.0) -> dict:
    """Start both graphs, let them run, stop them in order; their exit codes and stop times."""
    group = node_group()
    procs = {name: start_node(group, 'graph', *args, log_name=f'graph_{name}')
             for name, args in GRAPHS.items()}
    try:
        end = time.monotonic() + start_timeout
        while not all('brakes released' in p.log() for p in procs.values()):
            if time.monotonic() > end or not all(p.alive() for p in procs.values()):
                raise RuntimeError(f'the graphs did not start (logs in {group.log_dir})')
            time.sleep(0.2)
        time.sleep(hold)
        out = {'load_1min': round(os.getloadavg()[0], 2)}
        for name, proc in procs.items():          # left, then right: the test's order
            t0 = time.monotonic()
            out[name] = {'code': proc.stop(timeout=15.0),
                         'stop_s': round(time.monotonic() - t0, 2)}
        out['logs'] = str(group.log_dir)
        return out
    finally:
        group.stop(timeout=15.0)


def main(argv=None) -> int:
    """Run ``--runs`` starts and stops, one JSON line each, then the count of unclean stops."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--runs', type=int, default=20)
    ap.add_argument('--hold', type=float, default=5.0, help='seconds both run [s]')
    ns = ap.parse_args(argv)
    unclean = 0
    for k in range(ns.runs):
        run = one_run(ns.hold)
        unclean += sum(run[name]['code'] != 0 for name in GRAPHS)
        print(json.dumps({'run': k, 'time': time.strftime('%H:%M:%S'), **run}), flush=True)
    print(f'{unclean} unclean stops in {ns.runs * len(GRAPHS)} ({ns.runs} runs)', flush=True)
    return 1 if unclean else 0


if __name__ == '__main__':
    sys.exit(main())
