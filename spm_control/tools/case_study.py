"""case_study: one experiment of the paper end to end, through the real ROS graph.

Starts the recorder, kinematics, controller, commander and plant - composed in one process
(``graph``, the default) or each in its own (``--processes``) -, holds the robot at home,
applies the set point at t = 0.5 s (sim time) as in Sect. 4.2, records a rosbag2 bag (MCAP),
stops everything (also on Ctrl-C or failure), then writes ``metrics.json`` and the figures
from the bag.

    case_study --case A --controller all --duration 3 --out results --mode lockstep
    case_study --case C --controller C4 --mode lockstep --out results --env-stiffness 1e4

Case C (cases.yaml ``contact_case``): the plant gets the plane of robot.yaml; the set point
brings the tool near it (quintic), then C4 gets the force set point on
``contact_force_setpoint`` (C1-C3 a set point past the plane) at press_time and 0 at
release_time (sim time; published when the plant's clock reaches it, so a lockstep case C
repeats its metrics, not its bag byte for byte).

Lockstep (the default) is deterministic: the same command gives the same metrics.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import time
from pathlib import Path

import numpy as np

import rclpy
from geometry_msgs.msg import Vector3
from rcl_interfaces.srv import SetParameters
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Float64

from spm_control import exit_codes
from spm_control import interface as itf
from spm_control.config import config_dir
from spm_control.nodes.messages import fields_of, recorder_fields, segment_msg
from spm_control.nodes.qos import publisher, subscription
from spm_control.tools import bagplot
from spm_control.tools.processes import ProcessGroup
from spm_control.trajectory import Segment
from spm_control.config import CASES, STEP_TIME, contact_cases, excitation_cases, robot_from_file
from spm_control.controllers import (C3, C4, CONTACT_CONTROLLERS, CONTROLLER_NAMES,
                                     PID_CONTROLLERS)


#: the recorder's counts standing still this long [s of wall time] end a run
QUIET = 0.5
#: and over this many reports of the recorder (recorder_status, 5 Hz)
RECORDER_REPORTS = 3
#: the types of the messages a lockstep plant re-sends (and the controller answers again); a
#: set point is also re-sent, until the commander has it
RESENT = ('sensor_msgs/msg/JointState', 'std_msgs/msg/Float64MultiArray',
          'geometry_msgs/msg/WrenchStamped')
#: the status topics: latched, sent on the wall clock (left out of a run's digest)
STATUS_TOPICS = frozenset(itf.topic(n) for n in (
    'plant_status', 'commander_status', 'kinematics_status', 'controller_status',
    'recorder_status', '/diagnostics'))
#: what a frozen plant's graph still sends on the wall clock: the status and the watchdog holds
WALL_HELD = STATUS_TOPICS | {itf.topic('force_command')}
#: the set points: a user input re-sent until matched, the same message each time
SETPOINT_TOPICS = frozenset(itf.topic(n) for n in (
    'contact_force_setpoint', 'setpoint', 'joint_setpoint'))
#: wall-clock diagnostics of controller_state: not part of what a deterministic run repeats
WALL_FIELDS = ('loop_period', 'compute_time')
#: latched topics of several writers (the fixed frames, the environment's frame): the order in
#: which a recorder gets their messages is the discovery's, so the digest takes them as a set
UNORDERED_TOPICS = frozenset((itf.topic('/tf_static'),))


def bag_digest(bag) -> dict:
    """Per topic: count and SHA-256 of the distinct messages of a bag, in order.

    The :data:`UNORDERED_TOPICS` are taken as a set (their writers' order is discovery's).

    What a deterministic lockstep run must repeat exactly: the states, commands, controller
    states (but for its wall-clock timings), references, orientations, set points and clock.
    A re-sent message (a lockstep state published again after a timeout, and its answer) is
    one message; run and controller ids (random per process), the status topics and watchdog
    holds (wall-clock driven) are left out.
    """
    import hashlib

    from rosbags.rosbag2 import Reader
    seen: dict[str, dict] = {}
    with Reader(Path(bag)) as reader:
        store = bagplot.bag.bag_typestore(reader)
        for conn, _, raw in reader.messages():
            row = bagplot.bag.topic_row(conn.topic)
            if row in STATUS_TOPICS:
                continue
            m = store.deserialize_cdr(raw, conn.msgtype)
            if conn.msgtype == 'sensor_msgs/msg/JointState':
                key = (m.header.stamp.sec, m.header.stamp.nanosec, tuple(m.position),
                       tuple(m.velocity), tuple(m.effort))
            elif conn.msgtype == 'std_msgs/msg/Float64MultiArray':
                label = m.layout.dim[0].label if len(m.layout.dim) else ''
                if row is itf.topic('force_command') and 'stamp:' not in label:
                    continue              # a watchdog hold: wall-clock driven
                data = list(m.data)
                if row is itf.topic('controller_state'):
                    names = label.split(',')
                    data = [v for n, v in zip(names, data) if n not in WALL_FIELDS]
                    label = ''
                label = ' '.join(w for w in label.split() if not w.startswith('controller:'))
                key = (label, tuple(data))
            elif conn.msgtype == 'rosgraph_msgs/msg/Clock':
                key = (m.clock.sec, m.clock.nanosec)
            elif row is itf.topic('controller_state'):
                key = tuple((k, repr(v)) for k, v in bagplot.bag.state_fields(m).items()
                            if k not in WALL_FIELDS)
            elif row is itf.topic('reference'):
                key = tuple(bagplot.bag.segment_array(m, conn.msgtype))
            else:
                key = (m.x, m.y, m.z) if hasattr(m, 'x') else (repr(m),)
            keys = seen.setdefault(conn.topic, {})
            if conn.msgtype in RESENT or row in SETPOINT_TOPICS or row in UNORDERED_TOPICS:
                keys[key] = None                  # a re-send is the same message
            else:
                keys[(len(keys),) + key] = None
    return {topic: {'count': len(keys),
                    'sha256': hashlib.sha256(repr(
                        sorted(keys, key=repr) if bagplot.bag.topic_row(topic) in
                        UNORDERED_TOPICS else list(keys)).encode()).hexdigest()}
            for topic, keys in sorted(seen.items())}


class IncompleteRun(RuntimeError):
    """A run ended, but its bag misses messages the plant published (lockstep: a failure)."""


class Graph(ProcessGroup):
    """The node processes of one run; stopped by PID, bounded in time, in reverse order."""

    def __init__(self, log_dir: Path):
        super().__init__(log_dir)
        self.exe_dir = Path(sys.argv[0]).resolve().parent

    def start(self, exe: str, *ros_args: str, prefix=(), pre=()):
        """Start executable ``exe`` with ``ros_args`` (log: ``<exe>.log``)."""
        return super().start([*prefix, self.exe_dir / exe, *pre, '--ros-args', *ros_args],
                             name=exe)

    def stop(self, exe: str | None = None, timeout: float = 10.0) -> dict:
        """Stop ``exe`` (None: every process): SIGINT, then SIGTERM, then SIGKILL."""
        return super().stop(exe, timeout=timeout, term=3.0, kill=3.0)


def contact_plan(case: str, env_stiffness: float | None, force_setpoint: float | None) -> dict:
    """Case C's timeline, poses [rad] and set force [N] (cases.yaml, robot.yaml's plane)."""
    from spm_sim.contact_case import case_environment, case_poses
    spec = dict(contact_cases()[case])
    env = case_environment(env_stiffness)
    approach, press = case_poses(spec, env)
    spec.update(approach=[float(x) for x in approach], press=[float(x) for x in press],
                env_stiffness=float(env.stiffness),
                force_setpoint=spec['force_setpoint'] if force_setpoint is None
                else float(force_setpoint))
    return spec


def run_one(case: str, controller: str, duration: float, out: Path, mode: str,
            profile: str, node, rt_priority: int = 0, low_latency: bool | None = None,
            composed: bool = True, contact: dict | None = None,
            excitation: dict | None = None, plant_robot: str = '',
            controller_robot: str = '', figures: bool = True) -> dict:
    """Run one controller on one case; returns its metrics (figures too, if ``figures``).

    excitation: case E (:func:`excitation_plan`); plant_robot, controller_robot: robot files
    (a robot.yaml or an overlay; '' = robot.yaml) of the plant's true robot and of the
    controller's model.
    """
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
        'spm_controller': {'controller': controller, 'mode': mode},
        'spm_commander': {'start_time': STEP_TIME, 'profile': profile},
        # the loop starts once controller, kinematics and recorder listen to joint_states
        # (and, composed, once the set point is in: hold_start)
        'spm_plant': {'mode': mode, 'stats_file': str(out / 'plant.json'),
                      'start_after_subscribers': 3, 'stop_time': duration,
                      'hold_start': composed},
    }
    # the software's robot (controller, kinematics, commander) and the true one (the plant):
    # each node's physical defaults (friction, thrust limit, home) are its robot file's
    for name in ('spm_controller', 'spm_kinematics', 'spm_commander'):
        settings[name]['robot_file'] = str(controller_robot)
    settings['spm_plant']['robot_file'] = str(plant_robot)
    if excitation is not None:
        settings['spm_plant'].update(encoder_resolution=excitation['encoder_resolution'],
                                     encoder_noise=excitation['encoder_noise'],
                                     seed=excitation['seed'])
    if low_latency is not None:                 # else the nodes' default
        for name in ('spm_controller', 'spm_plant'):
            settings[name]['low_latency'] = low_latency
    if contact is not None:
        settings['spm_plant'].update(environment='plane', env_stiffness=contact['env_stiffness'])
        if lockstep:                        # frozen at the first event (see the run below)
            settings['spm_plant']['stop_time'] = contact['press_time']
        settings['spm_commander'].update(start_time=contact['approach_time'],
                                         profile='quintic',
                                         duration=contact['approach_duration'])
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

    arrivals = dict.fromkeys(status, 0)      # status messages received, per topic

    def on_status(topic):
        def keep(m):
            status[topic] = recorder_fields(m) if topic == 'recorder_status' else fields_of(m)
            arrivals[topic] += 1
        return keep

    # the status topics are latched (their rows' profile); the plant's sim time on its status
    # too: /clock alone is not enough - on a busy machine our reader can match the plant's
    # /clock after its last message (a run of 1 s sim)
    subs = [subscription(node, topic, on_status(topic)) for topic in status] + [
            subscription(node, '/clock', lambda m: clock.__setitem__(
                't', m.clock.sec + m.clock.nanosec * 1e-9))]
    pub = publisher(node, 'setpoint', qos=itf.STATUS)     # latched: a late recorder gets it
    pub_force = publisher(node, 'contact_force_setpoint', qos=itf.STATUS)
    pub_ref = publisher(node, 'reference')
    set_plant = node.create_client(SetParameters, 'spm_plant/set_parameters')
    set_commander = node.create_client(SetParameters, 'spm_commander/set_parameters')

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

        def matched(writer, reader):
            # the node's own reader, matched by our writer (a recorder's reader may come
            # first; a set point goes once, so it must reach the node that acts on it; the
            # controller reads the set force volatile: no latched sample for a late reader)
            readers = node.get_subscriptions_info_by_topic(writer.topic_name)
            return (any(r.node_name == reader for r in readers)
                    and writer.get_subscription_count() >= len(readers))
        if excitation is not None:      # case E: the excitation segment, to the controller
            spin_until(lambda: matched(pub_ref, 'spm_controller')
                       and subs[0].get_publisher_count() > 0, 60.0, 'the controller')
            pub_ref.publish(segment_msg(Segment.from_array(excitation['segment'])))
        else:
            spin_until(lambda: matched(pub, 'spm_commander')
                       and matched(pub_force, 'spm_controller')
                       and all(s.get_publisher_count() > 0 for s in subs[:2]), 60.0,
                       'the commander and the controller')
            phi = ([math.radians(v) for v in CASES[case]] if contact is None
                   else contact['approach'])
            # once: the commander takes every set point it receives as a new one, and only
            # the first one starts at start_time (a second would start "now"). Reliable
            # delivery once our writer has matched its reader; how long it takes may decide
            # only when to give up.
            pub.publish(Vector3(x=phi[0], y=phi[1], z=phi[2]))
            spin_until(lambda: status['commander_status'].get('seq', 0) >= 1, 60.0,
                       'the commander to accept the set point')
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
        events = [] if contact is None else [
            (contact['press_time'], contact['force_setpoint'], contact['press']),
            (contact['release_time'], 0.0, contact['approach'])]
        # lockstep: the plant freezes at each event's sim time (stop_time), the event goes in
        # and is acknowledged, then the plant goes on - the event acts at an exact sim time
        frozen_at = events[0][0] if lockstep and events else None    # the plant's stop_time
        while sim_time() < duration - 1e-9:
            if events and sim_time() >= events[0][0] - 1e-9:
                _, force, goal = events.pop(0)
                seq = status['controller_status'].get('reference_seq', 0)
                if controller == C4:
                    pub_force.publish(Float64(data=force))
                    spin_until(lambda: status['controller_status'].get(
                        'contact_force_setpoint') == force, 60.0, 'the controller to take the '
                        f'contact force set point {force} N')
                else:                   # position control: a step to the goal, on receipt
                    future = set_commander.call_async(SetParameters.Request(parameters=[
                        Parameter('profile', value='step').to_parameter_msg(),
                        Parameter('start_time', value=-1.0).to_parameter_msg()]))
                    spin_until(future.done, 30.0, 'the commander\'s parameters')
                    pub.publish(Vector3(x=goal[0], y=goal[1], z=goal[2]))
                    spin_until(lambda: status['controller_status'].get('reference_seq', 0)
                               > seq, 60.0, 'the controller to take the set point')
                if frozen_at is not None:
                    frozen_at = events[0][0] if events else duration
                    set_parameter(set_plant, 'stop_time', frozen_at, spin_until)
            spin_until(lambda: True, 0.002 if events else 1.0, 'progress')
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
        # controller state) has reached the bag.  Lockstep: the recorder holds every state
        # the plant says it published (a plant status from after the freeze); then, in any
        # mode, its counts stand still over QUIET s and RECORDER_REPORTS of its own reports
        # (a starved recorder sends none, so its silence is no quiet)
        quiet = {'counts': None, 'since': time.monotonic(), 'reports': 0}

        def recorded_all():
            counts = {k: v for k, v in status.get('recorder_status', {}).get('counts', {}).items()
                      if bagplot.bag.topic_row(k) not in WALL_HELD}
            plant = status['plant_status']
            behind = lockstep and (plant.get('sim_time', -1.0) < duration - 1e-9
                                   or counts.get('/joint_states', 0) < plant.get('published', 0))
            if behind or counts != quiet['counts']:
                quiet.update(counts=None if behind else counts, since=time.monotonic(),
                             reports=arrivals['recorder_status'])
                return False
            return (bool(counts) and time.monotonic() - quiet['since'] > QUIET
                    and arrivals['recorder_status'] - quiet['reports'] >= RECORDER_REPORTS)
        spin_until(recorded_all, 30.0, 'the recorder to catch up')
    finally:
        graph.stop()              # newest first: the plant, then the nodes it drives
        for s in subs:
            node.destroy_subscription(s)
        node.destroy_publisher(pub)
        node.destroy_publisher(pub_force)
        node.destroy_publisher(pub_ref)
        node.destroy_client(set_plant)
        node.destroy_client(set_commander)
        executor.remove_node(node)
    sig = bagplot.read_bag(bag)
    if excitation is not None:
        metrics = {k: excitation[k] for k in ('seed', 'condition', 'period', 'periods',
                                              'encoder_resolution', 'encoder_noise')}
        metrics['peak_force'] = float(np.abs(sig.effort).max())
    else:
        metrics = sig.metrics(STEP_TIME if contact is None else contact['approach_time'])
    if contact is not None:
        from spm_control.nodes.parameters import defaults
        metrics.update(sig.contact_metrics(
            contact['force_setpoint'], contact['press_time'], contact['release_time'],
            float(defaults('spm_controller')['max_contact_force'])))
        metrics.update(env_stiffness=contact['env_stiffness'],
                       force_setpoint=contact['force_setpoint'])
    metrics.update({'plant_robot': str(plant_robot), 'controller_robot': str(controller_robot)})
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
    recorded = sig.counts.get('/joint_states', 0)
    if lockstep and recorded != metrics.get('plant_published', recorded):
        raise IncompleteRun(f'{bag}: the plant published {metrics["plant_published"]} states, '
                            f'the bag holds {recorded}: a lockstep run whose bag is incomplete '
                            'is not the deterministic result (metrics.json written, marked here)')
    if not figures:
        return metrics
    bagplot.plot_run(sig, out, f'case {case} {controller}')
    if contact is not None:
        bagplot.plot_contact(sig, out / 'contact_force.png', contact['force_setpoint'],
                             metrics['max_contact_force'],
                             f"case {case} {controller}, k_e {contact['env_stiffness']:g} N/m")
    return metrics


def excitation_plan(case: str, seed: int) -> dict:
    """Case E: the excitation of ``seed`` (cases.yaml ``excitation_case``) as a segment."""
    from spm_control.excitation import design
    spec = dict(excitation_cases()[case])
    exc = design(seed=seed, period=spec['period'], harmonics=int(spec['harmonics']),
                 periods=int(spec['periods']), candidates=int(spec['candidates']))
    seg = Segment(t0=spec['start_time'], duration=exc.duration, start=(0.0, 0.0, 0.0),
                  goal=(0.0, 0.0, 0.0), profile='fourier', coefficients=tuple(exc.to_array()),
                  seq=1)
    spec.update(seed=int(seed), condition=exc.condition, segment=seg.to_array().tolist(),
                duration=spec['start_time'] + exc.duration + spec['tail'])
    return spec


def set_parameter(client, name: str, value, spin_until) -> None:
    """Set one parameter through ``client`` (a SetParameters client); RuntimeError if refused."""
    spin_until(client.service_is_ready, 60.0, f'{client.srv_name}')
    future = client.call_async(SetParameters.Request(
        parameters=[Parameter(name, value=value).to_parameter_msg()]))
    spin_until(future.done, 30.0, f'{client.srv_name} to set {name}')
    result = future.result().results[0]
    if not result.successful:
        raise RuntimeError(f'{name} = {value} refused: {result.reason}')


def contact_table(results: dict) -> str:
    """Markdown table of case C's contact metrics, one row per controller."""
    keys = ('contact_force_overshoot', 'contact_settling_time', 'contact_force_error',
            'contact_losses', 'peak_contact_force', 'max_contact_force')
    return bagplot.markdown_table(
        ['run', 'k_e [N/m]', 'overshoot', 'settling [s]', 'force error', 'losses', 'peak [N]',
         'max [N]'], [[f'C {name}', f"{m['env_stiffness']:g}"] + bagplot.metric_cells(m, keys)
                      for name, m in results.items()])


def main(argv=None) -> int:
    """Entry point of ``case_study``."""
    ap = argparse.ArgumentParser(prog='case_study', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--case', choices=sorted(CASES) + sorted(contact_cases())
                    + sorted(excitation_cases()), default='A')
    ap.add_argument('--controller', choices=[*CONTROLLER_NAMES, 'all'], default='all')
    ap.add_argument('--duration', type=float, default=None,
                    help='sim time [s] (default 3; case C: its own, cases.yaml)')
    ap.add_argument('--env-stiffness', type=float, default=None,
                    help='case C: the plane\'s stiffness [N/m] (default robot.yaml\'s)')
    ap.add_argument('--force-setpoint', type=float, default=None,
                    help='case C: the desired contact force [N] (default cases.yaml\'s)')
    ap.add_argument('--out', default='results')
    ap.add_argument('--seed', type=int, default=0,
                    help='case E: the excitation design and the encoder noise (default 0)')
    ap.add_argument('--plant-robot', default='',
                    help="the plant's true robot: a robot.yaml or an overlay (default robot.yaml)")
    ap.add_argument('--controller-robot', default='',
                    help="the controllers' model: a robot.yaml or an overlay, e.g. identify's "
                         'identified.yaml (default robot.yaml)')
    ap.add_argument('--mode', choices=['lockstep', 'realtime'], default='lockstep')
    ap.add_argument('--profile', choices=['step', 'quintic', 'trapezoid'], default='step')
    ap.add_argument('--rt-priority', type=int, default=0,
                    help='> 0: plant and controller under chrt -f at this priority (opt-in; '
                         'needs CAP_SYS_NICE)')
    ap.add_argument('--low-latency', action=argparse.BooleanOptionalAction, default=None,
                    help="realtime: plant and controller hold the CPUs out of deep idle (needs "
                         "root; default: the nodes' low_latency, true in spm.yaml)")
    ap.add_argument('--processes', action='store_true',
                    help='every node in its own process (default: composed in one, `graph`)')
    ap.add_argument('--no-figures', dest='figures', action='store_false',
                    help="the bag and metrics.json only (no figures: make identify's bags)")
    ns = ap.parse_args(argv)
    contact = None
    if ns.case in contact_cases():
        if ns.env_stiffness is not None and not (math.isfinite(ns.env_stiffness)
                                                 and ns.env_stiffness > 0.0):
            ap.error(f'--env-stiffness must be finite and > 0 N/m, got {ns.env_stiffness}')
        if ns.force_setpoint is not None and not (math.isfinite(ns.force_setpoint)
                                                  and ns.force_setpoint >= 0.0):
            ap.error(f'--force-setpoint must be finite and >= 0 N, got {ns.force_setpoint}')
        contact = contact_plan(ns.case, ns.env_stiffness, ns.force_setpoint)
        ns.duration = contact['duration'] if ns.duration is None else ns.duration
    for f in (ns.plant_robot, ns.controller_robot):
        if f:
            try:
                robot_from_file(f)
            except ValueError as exc:
                ap.error(str(exc))
    excitation = None
    if ns.case in excitation_cases():
        if not 0 <= ns.seed < 2**31:
            ap.error(f'--seed must be in 0..2^31-1, got {ns.seed}')
        excitation = excitation_plan(ns.case, ns.seed)
        ns.duration = excitation['duration'] if ns.duration is None else ns.duration
    ns.duration = 3.0 if ns.duration is None else ns.duration
    if not (math.isfinite(ns.duration) and ns.duration > STEP_TIME):
        ap.error(f'--duration must exceed the step time {STEP_TIME} s')
    if not 0 <= ns.rt_priority <= 99:
        ap.error(f'--rt-priority must be in 0..99, got {ns.rt_priority}')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    names = (list(PID_CONTROLLERS) if contact is None else [C3, *CONTACT_CONTROLLERS]) \
        if ns.controller == 'all' else [ns.controller]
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
                                    ns.low_latency, composed=not ns.processes,
                                    contact=contact, excitation=excitation,
                                    plant_robot=ns.plant_robot,
                                    controller_robot=ns.controller_robot,
                                    figures=ns.figures)
    except (KeyboardInterrupt, ExternalShutdownException):
        print('\ninterrupted: every node stopped', file=sys.stderr)
        return exit_codes.INTERRUPTED.code
    except IncompleteRun as exc:
        print(f'case_study: {exc}', file=sys.stderr)
        return exit_codes.INCOMPLETE.code
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    if excitation is not None:
        return 0
    if len(results) > 1:
        sigs = {n: bagplot.read_bag(root / f'case{ns.case}_{n}' / 'bag') for n in results}
        bagplot.plot_comparison(sigs, root / f'case{ns.case}_comparison')
    table = bagplot.metrics_table({f'{ns.case} {k}': v for k, v in results.items()}) \
        if contact is None else contact_table(results)
    root.mkdir(parents=True, exist_ok=True)
    (root / f'case{ns.case}_metrics.md').write_text(table)
    print(table, end='')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
