"""case_study: one experiment of the paper end to end, through the real ROS graph.

Starts the recorder, kinematics, controller, commander and plant - composed in one process
(``graph``, the default) or each in its own (``--processes``) -, holds the robot at home,
applies the set point at t = 0.5 s (sim time) as in Sect. 4.2, records a rosbag2 bag (MCAP),
stops everything (also on Ctrl-C or failure), then writes ``metrics.json`` and the figures
from the bag.

    case_study --case A --controller all --duration 3 --out results --mode lockstep

Lockstep (the default) is deterministic: the same command gives the same metrics.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from geometry_msgs.msg import Vector3
from rcl_interfaces.srv import SetParameters
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from spm_control.config import config_dir
from spm_control.tools import bagplot
from spm_control.config import CASES, STEP_TIME


#: the recorder's counts standing still this long [s of wall time] end a run
QUIET = 0.5
#: the types of the messages a lockstep plant re-sends (and the controller answers again); a
#: set point is also re-sent, until the commander has it
RESENT = ('sensor_msgs/msg/JointState', 'std_msgs/msg/Float64MultiArray')
#: wall-clock diagnostics of controller_state: not part of what a deterministic run repeats
WALL_FIELDS = ('loop_period', 'compute_time')


def bag_digest(bag) -> dict:
    """Per topic: count and SHA-256 of the distinct messages of a bag, in order.

    What a deterministic lockstep run must repeat exactly: the states, commands, controller
    states (but for its wall-clock timings), references, orientations, set points and clock.
    A re-sent message (a lockstep state published again after a timeout, and its answer) is
    one message; run and controller ids (random per process), the status topics and watchdog
    holds (wall-clock driven) are left out.
    """
    import hashlib

    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    seen: dict[str, dict] = {}
    with Reader(Path(bag)) as reader:
        for conn, _, raw in reader.messages():
            if conn.topic.endswith('_status'):
                continue
            m = store.deserialize_cdr(raw, conn.msgtype)
            if conn.msgtype == 'sensor_msgs/msg/JointState':
                key = (m.header.stamp.sec, m.header.stamp.nanosec, tuple(m.position),
                       tuple(m.velocity), tuple(m.effort))
            elif conn.msgtype == 'std_msgs/msg/Float64MultiArray':
                label = m.layout.dim[0].label if len(m.layout.dim) else ''
                if conn.topic.endswith('force_command') and 'stamp:' not in label:
                    continue              # a watchdog hold: wall-clock driven
                data = list(m.data)
                if conn.topic.endswith('controller_state'):
                    names = label.split(',')
                    data = [v for n, v in zip(names, data) if n not in WALL_FIELDS]
                    label = ''
                label = ' '.join(w for w in label.split() if not w.startswith('controller:'))
                key = (label, tuple(data))
            elif conn.msgtype == 'rosgraph_msgs/msg/Clock':
                key = (m.clock.sec, m.clock.nanosec)
            else:
                key = (m.x, m.y, m.z) if hasattr(m, 'x') else (repr(m),)
            keys = seen.setdefault(conn.topic, {})
            if conn.msgtype in RESENT or conn.topic.endswith('setpoint'):
                keys[key] = None                  # a re-send is the same message
            else:
                keys[(len(keys),) + key] = None
    return {topic: {'count': len(keys),
                    'sha256': hashlib.sha256(repr(list(keys)).encode()).hexdigest()}
            for topic, keys in sorted(seen.items())}


class Graph:
    """The node processes of one run; stopped by PID, bounded in time, in reverse order."""

    def __init__(self, log_dir: Path):
        self.log_dir = log_dir
        self.procs: list[tuple[str, subprocess.Popen]] = []
        self.exe_dir = Path(sys.argv[0]).resolve().parent

    def start(self, exe: str, *ros_args: str, prefix=(), pre=()) -> subprocess.Popen:
        log = open(self.log_dir / f'{exe}.log', 'wb')
        cmd = [*prefix, str(self.exe_dir / exe), *pre, '--ros-args', *ros_args]
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        self.procs.append((exe, proc))
        return proc

    def check_alive(self) -> None:
        for exe, proc in self.procs:
            if proc.poll() is not None:
                log = (self.log_dir / f'{exe}.log').read_text(errors='replace')[-2000:]
                raise RuntimeError(f'{exe} exited with {proc.returncode}:\n{log}')

    def stop(self, exe: str | None = None, timeout: float = 10.0) -> None:
        for name, proc in reversed(list(self.procs)):
            if exe is not None and name != exe:
                continue
            for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0),
                              (signal.SIGKILL, 3.0)):
                if proc.poll() is not None:
                    break
                proc.send_signal(sig)
                try:
                    proc.wait(wait)
                except subprocess.TimeoutExpired:
                    continue
            self.procs.remove((name, proc))


def run_one(case: str, controller: str, duration: float, out: Path, mode: str,
            profile: str, node, rt_priority: int = 0, low_latency: bool = False,
            composed: bool = True) -> dict:
    """Run one controller on one case; returns its metrics."""
    out.mkdir(parents=True, exist_ok=True)
    bag = out / 'bag'
    if bag.exists():
        import shutil
        shutil.rmtree(bag)
    lockstep = mode == 'lockstep'
    flag = {True: 'true', False: 'false'}
    # every node's settings for this run, per node (composed, a -p would reach every node)
    settings = {
        'spm_recorder': {'output': str(bag), 'stats_file': str(out / 'counts.json')},
        'spm_kinematics': {'feedback_reliable': lockstep},
        # lockstep has no deadline: a pause of the machine is not a lost plant
        'spm_controller': {'controller': controller, 'feedback_reliable': lockstep,
                           'watchdog_timeout': 10.0 if lockstep else 0.05,
                           'low_latency': low_latency},
        'spm_commander': {'start_time': STEP_TIME, 'profile': profile},
        # the loop starts once controller, kinematics and recorder listen to joint_states
        # (and, composed, once the set point is in: hold_start)
        'spm_plant': {'mode': mode, 'stats_file': str(out / 'plant.json'),
                      'start_after_subscribers': 3, 'stop_time': duration,
                      'low_latency': low_latency, 'hold_start': composed},
    }
    run_params = out / 'params.yaml'
    run_params.write_text(''.join(
        f'{name}:\n  ros__parameters:\n' + ''.join(
            f'    {k}: {flag[v] if isinstance(v, bool) else json.dumps(v)}\n'
            for k, v in values.items())
        for name, values in settings.items()))
    params = ['--params-file', str(config_dir() / 'spm.yaml'), '--params-file', str(run_params)]
    graph = Graph(out)
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    # the nodes acknowledge with data, not prose: sequence numbers on their status topics
    status = {'controller_status': {}, 'commander_status': {}, 'recorder_status': {},
              'plant_status': {}}
    clock = {'t': -1.0}
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

    def on_status(topic):
        return lambda m: status.__setitem__(topic, json.loads(m.data))

    subs = [node.create_subscription(String, 'controller_status',
                                     on_status('controller_status'), latched),
            node.create_subscription(String, 'commander_status',
                                     on_status('commander_status'), latched),
            node.create_subscription(String, 'recorder_status',
                                     on_status('recorder_status'), latched),
            # the plant's sim time, latched: /clock alone is not enough - on a busy machine our
            # reader can match the plant's /clock after its last message (a run of 1 s sim)
            node.create_subscription(String, 'plant_status', on_status('plant_status'), latched),
            node.create_subscription(Clock, '/clock', lambda m: clock.__setitem__(
                't', m.clock.sec + m.clock.nanosec * 1e-9), 10)]
    pub = node.create_publisher(Vector3, 'setpoint', latched)     # a late recorder gets it
    set_plant = node.create_client(SetParameters, 'spm_plant/set_parameters')

    def spin_until(pred, timeout, what):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
            graph.check_alive()
            if pred():
                return
        raise TimeoutError(f'timed out after {timeout} s waiting for {what}')

    # the loop (plant and controller): opt-in real-time priority (docs/benchmarks.md)
    loop = {'prefix': ['chrt', '-f', str(rt_priority)] if rt_priority > 0 else []}
    try:
        if composed:
            graph.start('graph', *params, **loop,
                        pre=['--nodes', 'record,kinematics,controller,commander,plant'])
        else:
            graph.start('record', *params)
            graph.start('kinematics', *params)
            graph.start('controller', *params, **loop)
            graph.start('commander', *params)
        spin_until(lambda: pub.get_subscription_count() > 0
                   and all(s.get_publisher_count() > 0 for s in subs[:2]), 60.0,
                   'the commander and the controller')
        phi = [math.radians(v) for v in CASES[case]]
        # a subscription matched on our side may not yet have matched us on its side: send
        # again until the commander has it (only until then: it keeps start_time once)
        for _ in range(120):
            pub.publish(Vector3(x=phi[0], y=phi[1], z=phi[2]))
            try:
                spin_until(lambda: status['commander_status'].get('seq', 0) >= 1, 0.5,
                           'the commander')
                break
            except TimeoutError:
                continue
        spin_until(lambda: status['controller_status'].get('reference_seq', 0) >= 1, 60.0,
                   'the controller to accept the reference')
        if composed:                 # the set point is in: let the plant start
            spin_until(set_plant.service_is_ready, 60.0, 'the plant\'s parameter service')
            future = set_plant.call_async(SetParameters.Request(
                parameters=[Parameter('hold_start', value=False).to_parameter_msg()]))
            spin_until(future.done, 30.0, 'the plant to start')
            if not future.result().results[0].successful:
                raise RuntimeError(f'the plant refused to start: {future.result().results}')
        else:
            graph.start('plant', *params, **loop)
        t_wall = time.monotonic()
        last_print = 0.0

        def sim_time():
            return max(clock['t'], status['plant_status'].get('sim_time', -1.0))
        while sim_time() < duration - 1e-9:
            spin_until(lambda: True, 1.0, 'progress')
            if time.monotonic() - t_wall > 120.0 + 20.0 * duration:
                raise TimeoutError(f'sim time stuck at {sim_time():.3f} s')
            if time.monotonic() - last_print > 1.0:
                last_print = time.monotonic()
                print(f'\r  case {case} {controller}: sim {max(sim_time(), 0):6.2f} / '
                      f'{duration:.2f} s, wall {last_print - t_wall:5.1f} s', end='', flush=True)
        wall = time.monotonic() - t_wall
        print(f'\r  case {case} {controller}: sim {duration:.2f} s in {wall:.1f} s wall'
              + ' ' * 20, flush=True)
        # the plant is frozen: wait until what it caused (the last answer, orientation,
        # controller state) has reached the bag - the recorder's counts stand still
        quiet = {'counts': None, 'since': time.monotonic()}

        def recorded_all():
            counts = {k: v for k, v in status.get('recorder_status', {}).get('counts', {}).items()
                      if not k.endswith(('_status', 'force_command'))}   # not: wall-clock holds
            if counts != quiet['counts']:
                quiet.update(counts=counts, since=time.monotonic())
            return bool(counts) and time.monotonic() - quiet['since'] > QUIET
        spin_until(recorded_all, 30.0, 'the recorder to catch up')
    finally:
        for exe in ('plant', 'graph', 'commander', 'controller', 'kinematics', 'record'):
            graph.stop(exe)
        for s in subs:
            node.destroy_subscription(s)
        node.destroy_publisher(pub)
        node.destroy_client(set_plant)
        executor.remove_node(node)
    sig = bagplot.read_bag(bag)
    metrics = sig.metrics(STEP_TIME)
    metrics.update({'case': case, 'controller': controller, 'mode': mode, 'duration': duration,
                    'wall_time': wall, 'wall_per_sim_s': wall / duration,
                    'bag_counts': sig.counts})
    plant_file = out / 'plant.json'
    if plant_file.exists():             # what the plant published: the bag should hold it all
        plant = json.loads(plant_file.read_text())
        metrics['plant_published'] = plant['published']
        metrics['plant_missed_fraction'] = plant['missed_fraction']
    counts_file = out / 'counts.json'
    if counts_file.exists():
        metrics['recorder_counts'] = json.loads(counts_file.read_text())
    (out / 'metrics.json').write_text(json.dumps(metrics, indent=2))
    bagplot.plot_run(sig, out, f'case {case} {controller}')
    return metrics


def main(argv=None) -> int:
    """Entry point of ``case_study``."""
    ap = argparse.ArgumentParser(prog='case_study', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--case', choices=sorted(CASES), default='A')
    ap.add_argument('--controller', choices=['C1', 'C2', 'C3', 'all'], default='all')
    ap.add_argument('--duration', type=float, default=3.0, help='sim time [s]')
    ap.add_argument('--out', default='results')
    ap.add_argument('--mode', choices=['lockstep', 'realtime'], default='lockstep')
    ap.add_argument('--profile', choices=['step', 'quintic', 'trapezoid'], default='step')
    ap.add_argument('--rt-priority', type=int, default=0,
                    help='> 0: plant and controller under chrt -f at this priority (opt-in; '
                         'needs CAP_SYS_NICE)')
    ap.add_argument('--low-latency', action='store_true',
                    help='plant and controller hold the CPUs out of deep idle (needs root)')
    ap.add_argument('--processes', action='store_true',
                    help='every node in its own process (default: composed in one, `graph`)')
    ns = ap.parse_args(argv)
    if not (math.isfinite(ns.duration) and ns.duration > STEP_TIME):
        ap.error(f'--duration must exceed the step time {STEP_TIME} s')
    if not 0 <= ns.rt_priority <= 99:
        ap.error(f'--rt-priority must be in 0..99, got {ns.rt_priority}')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    names = ['C1', 'C2', 'C3'] if ns.controller == 'all' else [ns.controller]
    root = Path(ns.out)

    def on_term(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, on_term)
    rclpy.init()
    node = rclpy.create_node(f'case_study_{os.getpid()}')
    results = {}
    try:
        for name in names:
            results[name] = run_one(ns.case, name, ns.duration, root / f'case{ns.case}_{name}',
                                    ns.mode, ns.profile, node, ns.rt_priority,
                                    ns.low_latency, composed=not ns.processes)
    except (KeyboardInterrupt, ExternalShutdownException):
        print('\ninterrupted: every node stopped', file=sys.stderr)
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    if len(results) > 1:
        sigs = {n: bagplot.read_bag(root / f'case{ns.case}_{n}' / 'bag') for n in results}
        bagplot.plot_comparison(sigs, root / f'case{ns.case}_comparison')
    table = bagplot.metrics_table({f'{ns.case} {k}': v for k, v in results.items()})
    root.mkdir(parents=True, exist_ok=True)
    (root / f'case{ns.case}_metrics.md').write_text(table)
    print(table, end='')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
