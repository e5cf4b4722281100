"""What the JIT buys: the same plant step and closed loop compiled (numba) and as plain Python.

    python benchmarks/jit_speedup.py [--rounds 3]

Each round runs one interpreter compiled and one under ``NUMBA_DISABLE_JIT=1``, alternately;
the table holds the best of every measurement and the load average of the machine.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time


def measure() -> dict:
    """Time a 1 ms plant step (gravity hold at home) and a 0.6 s closed-loop run of C3."""
    import numpy as np

    from spm_control.dynamics import gravity_forces
    from spm_sim.closed_loop import run_case
    from spm_sim.plant import SpmPlant
    plain = os.environ.get('NUMBA_DISABLE_JIT') == '1'
    plant = SpmPlant()
    plant.reset()
    hold = gravity_forces(np.zeros(3))
    for _ in range(20):
        plant.step(hold, 1e-3)
    n = 200 if plain else 5000
    step = min(_timed(lambda: [plant.step(hold, 1e-3) for _ in range(n)], plant.reset)
               for _ in range(5)) / n
    run_case('A', 'C3', duration=0.05)
    loop = min(_timed(lambda: run_case('A', 'C3', duration=0.6)) for _ in range(3))
    return {'step_us': step * 1e6, 'loop_s': loop, 'load': os.getloadavg()[0]}


def _timed(work, before=None) -> float:
    if before:
        before()
    t0 = time.perf_counter()
    work()
    return time.perf_counter() - t0


def main(argv=None) -> int:
    """Alternate compiled and plain interpreters; print the best of each and the ratios."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--rounds', type=int, default=3)
    ap.add_argument('--child', action='store_true', help=argparse.SUPPRESS)
    ns = ap.parse_args(argv)
    if ns.child:
        print(json.dumps(measure()))
        return 0
    best = {'numba': [], 'plain': []}
    for _ in range(ns.rounds):
        for kind in best:
            env = dict(os.environ, NUMBA_DISABLE_JIT='1' if kind == 'plain' else '0')
            out = subprocess.run([sys.executable, __file__, '--child'], env=env, check=True,
                                 capture_output=True, text=True).stdout
            best[kind].append(json.loads(out.strip().splitlines()[-1]))
    num = {k: min(r[k] for r in best['numba']) for k in ('step_us', 'loop_s')}
    py = {k: min(r[k] for r in best['plain']) for k in ('step_us', 'loop_s')}
    loads = [r['load'] for rows in best.values() for r in rows]
    print('| what | compiled | plain Python | ratio |\n|---|---|---|---|')
    print(f"| one 1 ms plant step (RK4) | {num['step_us']:.1f} us | {py['step_us']:.0f} us | "
          f"{py['step_us'] / num['step_us']:.0f}x |")
    print(f"| closed loop, C3, 0.6 s simulated | {num['loop_s']:.3f} s | {py['loop_s']:.2f} s | "
          f"{py['loop_s'] / num['loop_s']:.0f}x |")
    print(f'\n{time.strftime("%Y-%m-%d %H:%M")}, load average {min(loads):.1f}-{max(loads):.1f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
