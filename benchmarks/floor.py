"""The floor of a 1 kHz loop in rclpy on this machine: the loop's messages and nothing else.

    python benchmarks/floor.py [--seconds 8] [--runs 3] [--json]

Two nodes composed in one process by the project's own loop (spm_control.nodes.process:
one EventsExecutor, deadlines kept by the loop): a "plant" that publishes, at each 1 ms
instant, the bytes of a WrenchStamped and of a JointState shaped as the plant's, and a
"controller" that reads both raw and answers each state with a Float64MultiArray shaped as
force_command, which the "plant" reads raw.  No physics, no control law: the CPU per cycle
this costs is what rclpy, Fast DDS and the loop take for the three messages of a cycle, the
part of ``loop_cpu_us_per_cycle_plant_controller`` that the nodes' own code cannot remove.
Prints us per cycle per run and the median (JSON with --json).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from _common import isolate

isolate('SPM_BENCH_ROS_DOMAIN_ID', 53)

PERIOD = 1e-3          # [s], the loop's


def _nodes():
    from geometry_msgs.msg import WrenchStamped
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from spm_control.nodes.messages import (command_bytes, joint_state_bytes, read_command,
                                            read_joint_state, read_wrench, wrench_stamped_bytes)
    from spm_control.nodes.qos import SENSOR_QOS, STREAM_QOS

    class FloorPlant(Node):
        """Publishes a reading and a state at each instant; reads the answers."""

        def __init__(self):
            super().__init__('floor_plant')
            self.pub_state = self.create_publisher(JointState, 'joint_states', STREAM_QOS)
            self.pub_wrench = self.create_publisher(WrenchStamped, 'tool_wrench', STREAM_QOS)
            self.create_subscription(Float64MultiArray, 'force_command', self.on_command,
                                     SENSOR_QOS, raw=True)
            self.t0, self.n, self.answers = time.monotonic(), 0, 0

        def on_command(self, data: bytes) -> None:
            read_command(data)
            self.answers += 1

        def next_deadline(self) -> float:
            return self.t0 + (self.n + 1) * PERIOD

        def on_deadline(self) -> None:
            self.n += 1
            stamp = self.n * 1_000_000
            self.pub_wrench.publish(wrench_stamped_bytes(stamp, 'spm_tool', [0.0] * 3,
                                                         [0.0] * 3))
            self.pub_state.publish(joint_state_bytes(stamp, '', [0.49, 0.5, 0.48],
                                                     [0.0] * 3, [0.0] * 3))

    class FloorController(Node):
        """Reads a reading and a state; answers the state."""

        def __init__(self):
            super().__init__('floor_controller')
            self.pub = self.create_publisher(Float64MultiArray, 'force_command', STREAM_QOS)
            self.create_subscription(JointState, 'joint_states', self.on_state, SENSOR_QOS,
                                     raw=True)
            self.create_subscription(WrenchStamped, 'tool_wrench', read_wrench, SENSOR_QOS,
                                     raw=True)

        def on_state(self, data: bytes) -> None:
            stamp = read_joint_state(data)[0]
            self.pub.publish(command_bytes([1.0, 2.0, 3.0], f'{stamp}:floor'))

    return FloorPlant, FloorController


def child(seconds: float) -> int:
    """Run the two nodes for ``seconds`` after a start-up second; print CPU us per cycle."""
    import signal
    import threading

    from spm_control.nodes.process import run_nodes
    plant_cls, ctrl_cls = _nodes()
    made = {}

    def plant():
        made['plant'] = plant_cls()
        return made['plant']

    def measure():
        time.sleep(1.0)
        n0, c0 = made['plant'].n, time.process_time()
        time.sleep(seconds)
        n1, c1 = made['plant'].n, time.process_time()
        print(json.dumps({'cycles': n1 - n0, 'answers': made['plant'].answers,
                          'cpu_us_per_cycle': (c1 - c0) / max(n1 - n0, 1) * 1e6}), flush=True)
        os.kill(os.getpid(), signal.SIGINT)

    threading.Thread(target=measure, daemon=True).start()
    return run_nodes([plant, ctrl_cls], ['floor'])


def main(argv=None) -> int:
    """Run the floor ``--runs`` times (a process each); print each run and the median."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--seconds', type=float, default=8.0)
    ap.add_argument('--runs', type=int, default=3)
    ap.add_argument('--json', action='store_true', help='the result as one JSON line')
    ap.add_argument('--child', action='store_true', help=argparse.SUPPRESS)
    ns = ap.parse_args(argv)
    if ns.child:
        return child(ns.seconds)
    runs = []
    for _ in range(ns.runs):
        res = subprocess.run([sys.executable, str(Path(__file__)), '--child', '--seconds',
                              str(ns.seconds)], capture_output=True, text=True,
                             timeout=ns.seconds + 120)
        line = [ln for ln in res.stdout.splitlines() if ln.startswith('{')]
        if res.returncode != 0 or not line:
            print(res.stdout[-2000:], res.stderr[-2000:], file=sys.stderr)
            return 1
        run = json.loads(line[-1])
        run.update(load=os.getloadavg()[0], date=time.strftime('%Y-%m-%d %H:%M:%S'))
        runs.append(run)
        if not ns.json:
            print(f"{run['date']} load {run['load']:.2f}: {run['cpu_us_per_cycle']:.0f} us "
                  f"per cycle ({run['cycles']} cycles, {run['answers']} answers)")
    med = statistics.median(r['cpu_us_per_cycle'] for r in runs)
    if ns.json:
        print(json.dumps({'cpu_us_per_cycle_median': med, 'runs': runs}))
    else:
        print(f'median: {med:.0f} us per cycle')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
