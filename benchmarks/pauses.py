"""Pause a process tree at random moments (SIGSTOP/SIGCONT): what a busy machine does, on demand.

A lockstep result may depend on sim time and message order only; a pause of every process of a
run (a stalled machine) or of the runner alone changes neither, so it must not change the
result.  ``run_paused`` starts a command, pauses its tree at random moments for random lengths
until it exits, and returns its exit code with the pauses made.

    python benchmarks/pauses.py --seed 3 -- case_study --case B --controller C3 --duration 1
"""
from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path


def descendants(pid: int) -> list[int]:
    """``pid`` and every process below it (from /proc: children live in other sessions too)."""
    parent: dict[int, int] = {}
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / 'stat').read_text()
        except OSError:
            continue
        # the command name (2nd field) is in parentheses and may hold spaces
        parent[int(entry.name)] = int(stat.rsplit(')', 1)[1].split()[1])
    tree, frontier = [pid], [pid]
    while frontier:
        frontier = [c for c, p in parent.items() if p in frontier]
        tree += frontier
    return tree


def _signal_all(pids, sig) -> None:
    for p in pids:
        try:
            os.kill(p, sig)
        except ProcessLookupError:
            pass


def run_paused(cmd, seed: int, max_pause: float = 1.0, gap=(0.1, 1.5), timeout: float = 600.0,
               which: str = 'all', **popen) -> tuple[int, list[tuple[float, float, int]]]:
    """Run ``cmd``; pause its tree at random moments until it exits.

    which: ``all`` pauses every process of the tree together (a stalled machine), ``runner``
    the command's own process only.  Returns (exit code, [(start [s], length [s], processes)]).
    The tree is always continued again, and killed if ``timeout`` passes.
    """
    rng = random.Random(seed)
    proc = subprocess.Popen(cmd, start_new_session=True, **popen)
    t0 = time.monotonic()
    pauses = []
    try:
        while True:
            try:
                proc.wait(rng.uniform(*gap))
                break
            except subprocess.TimeoutExpired:
                pass
            if time.monotonic() - t0 > timeout:
                raise TimeoutError(f'{cmd[0]} still running after {timeout} s')
            pids = descendants(proc.pid) if which == 'all' else [proc.pid]
            length = rng.uniform(0.0, max_pause)
            _signal_all(pids, signal.SIGSTOP)
            try:
                time.sleep(length)
            finally:
                _signal_all(pids, signal.SIGCONT)
            pauses.append((round(time.monotonic() - t0, 3), round(length, 3), len(pids)))
        return proc.returncode, pauses
    finally:
        if proc.poll() is None:
            _signal_all(descendants(proc.pid), signal.SIGCONT)
            _signal_all(descendants(proc.pid), signal.SIGKILL)
            proc.wait(10)


def main(argv=None) -> int:
    """Run a command under random pauses; print them; exit with its code."""
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--max-pause', type=float, default=1.0, help='[s]')
    ap.add_argument('--which', choices=('all', 'runner'), default='all')
    ap.add_argument('cmd', nargs=argparse.REMAINDER)
    ns = ap.parse_args(argv)
    cmd = ns.cmd[1:] if ns.cmd[:1] == ['--'] else ns.cmd
    if not cmd:
        ap.error('no command given')
    code, pauses = run_paused(cmd, ns.seed, ns.max_pause, which=ns.which)
    print(f'{len(pauses)} pauses (start s, length s, processes): {pauses}', file=sys.stderr)
    return code


if __name__ == '__main__':
    raise SystemExit(main())
