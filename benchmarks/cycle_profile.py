"""Where each microsecond of a 1 kHz cycle goes: plant and controller (C3) sampled by py-spy.

    python benchmarks/cycle_profile.py [--seconds 8] [--exe-dir DIR] [--composed]

Runs plant (realtime) and controller (C3) as two processes, samples each with py-spy (active
time only: a thread waiting in the kernel is not counted) and sorts the samples of each
process into take (messages in, checked, converted), compute (the controller's law, the
plant's step), publish (messages built and written), and wake-up (the executor's own work
around the callbacks: waiting, dispatching, the loop).  Prints microseconds per cycle.
``--exe-dir`` profiles another build (e.g. an older commit's install/) the same way.
"""
from __future__ import annotations

import argparse
import collections
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import EXE, isolate, node_group, start_node

isolate('SPM_PROFILE_ROS_DOMAIN_ID', 71)

#: (category, substrings of a frame): the first category whose substring is in the
#: innermost frame of ours that a sample passes through wins
CATEGORIES = [
    ('publish', ('Publisher.publish', 'array_msg', 'publish_state', '_publish_force',
                 '_maybe_publish_state', 'filled', 'array_bytes', 'joint_state_bytes',
                 'encode_')),
    ('compute', ('update', 'step', 'dpk', 'statics', 'gravity', 'Pid', 'measured', '_advance',
                 '_pose', '_safe', 'sample', 'hold', 'saturate', 'clip')),
    ('take', ('joint_state_arrays', 'float_array', 'parse_command_label', 'parse_label',
              'on_joint_states', 'on_force_command', '_record_latency', 'raw_stamp_ns',
              'take', 'deserialize', 'read_joint_state', 'read_command', 'joint_arrays',
              'checked_array', 'decode_')),
]


def classify(stack: str) -> str:
    """Category of one py-spy stack (frames outermost first, ';'-separated)."""
    for frame in reversed(stack.split(';')):
        name = frame.split(' (')[0]
        for cat, keys in CATEGORIES:
            if any(k in name for k in keys):
                return cat
    return 'wake-up'


def profile(exe_dir: Path, seconds: float, rate: int = 2000, composed: bool = False) -> dict:
    """Run plant + controller from ``exe_dir``; return us per cycle per category per node.

    composed: both in one process (``graph --nodes plant,controller``), profiled as one.
    """
    pyspy = shutil.which('py-spy') or str(Path(sys.executable).parent / 'py-spy')
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        stats = tmp / 'plant.json'
        group = node_group(tmp)
        if composed:
            procs = {'graph': start_node(group, 'graph', '-p', 'controller:=C3',
                                         '-p', f'stats_file:={stats}',
                                         pre=['--nodes', 'plant,controller'],
                                         exe_dir=exe_dir)}
        else:
            procs = {'controller': start_node(group, 'controller', '-p', 'controller:=C3',
                                              exe_dir=exe_dir),
                     'plant': start_node(group, 'plant', '-p', f'stats_file:={stats}',
                                         exe_dir=exe_dir)}
        try:
            time.sleep(8.0)                       # start-up, compiled kernels, discovery
            spies = {n: subprocess.Popen([pyspy, 'record', '-p', str(p.pid), '-d',
                                          str(int(seconds)), '-r', str(rate), '-f', 'raw',
                                          '-o', str(tmp / f'{n}.raw'), '--nonblocking'],
                                         stdout=subprocess.DEVNULL,
                                         stderr=subprocess.DEVNULL)
                     for n, p in procs.items()}
            for s in spies.values():
                s.wait(seconds + 30)
        finally:
            group.stop()
        cycles = seconds * 1000.0
        for name in procs:
            counts = collections.Counter()
            raw = tmp / f'{name}.raw'
            for line in raw.read_text().splitlines() if raw.exists() else []:
                stack, _, n = line.rpartition(' ')
                if n.isdigit():                   # (a line cut short when py-spy stops: no)
                    counts[classify(stack)] += int(n)
            out[name] = {cat: counts[cat] / rate / cycles * 1e6
                         for cat in ('take', 'compute', 'publish', 'wake-up')}
            out[name]['total'] = sum(out[name].values())
        if stats.exists():
            out['plant_missed_fraction'] = json.loads(stats.read_text()).get('missed_fraction')
    return out


def main(argv=None) -> int:
    """Profile, print the table (us per cycle), write JSON with --out."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--seconds', type=float, default=8.0)
    ap.add_argument('--exe-dir', default=str(EXE))
    ap.add_argument('--out', default='')
    ap.add_argument('--composed', action='store_true',
                    help='plant and controller composed in one process (graph)')
    ns = ap.parse_args(argv)
    res = profile(Path(ns.exe_dir), ns.seconds, composed=ns.composed)
    print('| node | take | compute | publish | wake-up | total [us per cycle] |')
    print('|---|---|---|---|---|---|')
    for name in ('graph',) if ns.composed else ('plant', 'controller'):
        r = res[name]
        print(f"| {name} | {r['take']:.0f} | {r['compute']:.0f} | {r['publish']:.0f} | "
              f"{r['wake-up']:.0f} | {r['total']:.0f} |")
    print(f"plant missed fraction over the run: {res.get('plant_missed_fraction')}")
    if ns.out:
        Path(ns.out).write_text(json.dumps(res, indent=2))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
