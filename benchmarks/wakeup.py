"""How late this machine wakes a thread at 1 ms instants: the floor of any 1 kHz loop's misses.

    python benchmarks/wakeup.py [--priority 50] [--instants 10000]

One thread sleeps (``time.sleep``) to absolute instants 1 ms apart and measures how late it
wakes: the fractions of instants more than 0.5 ms and 1 ms late, the median, the 99th
percentile and the worst.  Nothing else runs: a loop that needs a cycle's work after each
wake-up misses at least the instants reported more than a period late.  ``--priority`` > 0
asks for SCHED_FIFO (root); 0 runs at normal priority.
"""
from __future__ import annotations

import argparse
import os
import time

PERIOD = 1e-3      # [s]


def lateness(instants: int) -> list:
    """Wake at ``instants`` absolute 1 ms instants; return how late each wake-up was [s]."""
    t0, late = time.monotonic(), []
    for k in range(1, instants + 1):
        due = t0 + k * PERIOD
        now = time.monotonic()
        while now < due:
            time.sleep(due - now)
            now = time.monotonic()
        late.append(now - due)
    return late


def main(argv=None) -> int:
    """Measure and print one line."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--priority', type=int, default=50)
    ap.add_argument('--instants', type=int, default=10000)
    ns = ap.parse_args(argv)
    if ns.priority:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(ns.priority))
    late = sorted(lateness(ns.instants))
    n = len(late)
    print(f'{time.strftime("%Y-%m-%d %H:%M")} priority {ns.priority}, {n} instants: late > '
          f'0.5 ms {sum(x > 0.5e-3 for x in late) / n:.4f}, > 1 ms '
          f'{sum(x > 1e-3 for x in late) / n:.4f}; median {late[n // 2] * 1e6:.0f} us, p99 '
          f'{late[int(n * 0.99)] * 1e6:.0f} us, worst {late[-1] * 1e3:.1f} ms')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
