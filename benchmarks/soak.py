"""make soak: the graph in realtime for a long time with random valid set points.

Reports memory growth (RSS of every node, after a 30 s warm-up), the plant's missed cycles
and timeouts, refusals and watchdog events; writes ``results/soak.json``.  Not a unit test.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import ROOT, isolate, node_group, start_node

isolate('SPM_SOAK_ROS_DOMAIN_ID', 53)


def rss_mib(pid: int) -> float:
    """Resident set size of a process [MiB]."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024.0
    return math.nan


def main(argv=None) -> int:
    """Run the soak and print its report."""
    import rclpy
    from geometry_msgs.msg import Vector3
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from spm_control import kinematics as kin
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--seconds', type=float, default=600.0)
    ap.add_argument('--out', default=str(ROOT / 'results' / 'soak.json'))
    ns = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix='spm_soak_'))
    stats = tmp / 'plant.json'
    names = ['plant', 'kinematics', 'controller', 'commander']
    extra = {'plant': ['-p', f'stats_file:={stats}'], 'controller': ['-p', 'controller:=C2']}
    group = node_group(tmp)
    procs = {n: start_node(group, n, *extra.get(n, [])) for n in names}
    print(f'  soak: {", ".join(names)} started (logs in {tmp}); {ns.seconds:.0f} s, '
          'a random set point every 2 s', file=sys.stderr, flush=True)
    rclpy.init()
    node = rclpy.create_node('spm_soak')
    pub = node.create_publisher(Vector3, 'setpoint',
                                QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    rng = np.random.default_rng(1)
    samples, sent = [], 0
    t0 = time.monotonic()
    next_sp = t0 + 5.0
    try:
        while time.monotonic() - t0 < ns.seconds:
            now = time.monotonic()
            if now >= next_sp:
                while True:
                    phi = np.radians(rng.uniform(-20.0, 20.0, 3))
                    if kin.in_workspace(phi) and kin.singularity_measure(phi) < 8.0:
                        break
                pub.publish(Vector3(x=phi[0], y=phi[1], z=phi[2]))
                sent += 1
                next_sp = now + 2.0
            if not samples or now - t0 - samples[-1]['t'] >= 10.0:
                samples.append({'t': now - t0, **{n: rss_mib(p.pid) for n, p in procs.items()}})
                print(f'\r  soak {now - t0:6.0f} / {ns.seconds:.0f} s '
                      f'({max(ns.seconds - (now - t0), 0.0):.0f} s left), {sent} set points, RSS '
                      + ' '.join(f'{n} {samples[-1][n]:.0f}' for n in names) + ' MiB',
                      end='', file=sys.stderr, flush=True)
            group.check_alive()
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        group.stop(timeout=15.0)
        node.destroy_node()
        rclpy.try_shutdown()
    print(file=sys.stderr)
    base = next((s for s in samples if s['t'] >= 30.0), samples[0])
    last = samples[-1]
    plant = json.loads(stats.read_text())
    text = {n: (tmp / f'{n}.log').read_text(errors='replace') for n in names}
    report = {
        'seconds': ns.seconds, 'set_points_sent': sent,
        'rss_mib_after_warmup': {n: base[n] for n in names},
        'rss_mib_end': {n: last[n] for n in names},
        'rss_growth_mib': {n: last[n] - base[n] for n in names},
        'plant': {k: plant[k] for k in ('steps', 'sim_time', 'missed_fraction', 'timeouts',
                                        'refused', 'latency_ms_p99') if k in plant},
        'watchdog_events': text['controller'].count('no joint_states for'),
        'commander_refusals': text['commander'].count('refused'),
        'errors_in_logs': sum(t.count('Traceback') for t in text.values()),
        'rss_samples': samples,
    }
    Path(ns.out).parent.mkdir(parents=True, exist_ok=True)
    Path(ns.out).write_text(json.dumps(report, indent=2))
    print(json.dumps({k: v for k, v in report.items() if k != 'rss_samples'}, indent=2))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
