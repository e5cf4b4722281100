"""make chaos: the live graph as users break it, on a loaded machine.

Every round starts plant (realtime), kinematics, controller and commander in a random order
with random delays up to 3 s, beside one busy process per core, then applies faults in a
random order - plant reset, plant killed and restarted, controller killed and restarted,
controller switched (C1 -> C2 -> C3 ...) - with a new set point between faults.  After every
fault the robot must be back within 0.5 deg of its set point (C2, C3; C1 within its gravity
sag) within 5 s of the graph being whole again, and no NaN or over-limit thrust may ever be
published.  ``--contact-rounds N`` (``CHAOS_CONTACT_ROUNDS``) adds rounds in which C4 presses
20 N on the plane (1e4 N/m) while the faults of :data:`CONTACT_FAULTS` come in a random order
with random delays (:func:`contact_round`); after each: no NaN or over-limit thrust, the force
on the tip above ``max_contact_force`` for at most :data:`IMPACT_S`, and 20 N again within
:data:`CONTACT_RECOVERY_S` of the graph being whole, or for :data:`APPROACH_FAULTS` (a new
plant at home, the tool thrown off by a stiffness jump: a new approach) within what the ROS-free
loop takes for the same plus :data:`APPROACH_MARGIN_S` (``chaos.json`` ``contact_rounds``: per
fault, recovered, worst force, time to recover, its bound); every node instance's exit code, the
killed and restarted ones too, must be 0.  ``--determinism N`` then runs the lockstep
case study N times and requires identical metrics and identical bags.  Writes
``results/chaos.json``; exits 1 on a failure.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import EXE, PARAMS, ROOT, isolate

isolate('SPM_CHAOS_ROS_DOMAIN_ID', 61)
from spm_control.tools.processes import ManagedProcess  # noqa: E402 - after isolate()

#: set points [deg] the rounds draw from (inside the workspace, away from singularities)
SET_POINTS = [(15.0, 0.0, 0.0), (-15.0, -15.0, -15.0), (5.0, -8.0, 10.0), (-10.0, 6.0, -4.0),
              (0.0, 0.0, 0.0), (8.0, 8.0, -12.0)]
#: required accuracy after a fault [deg]; C1 has none: it rests short of the set point by its
#: gravity sag (1.8 deg in case A), and with Table 1's T_D = 1 s the irregular delays of a
#: loaded machine can make it oscillate between the stops (recorded, not required)
TOLERANCE_DEG = {'C1': None, 'C2': 0.5, 'C3': 0.5}
RECOVERY_S = 5.0
LIMIT = 184.0
#: the interaction rounds: the force C4 presses with [N], on a plane of this stiffness [N/m]
PRESS_N, PRESS_K = 20.0, 1e4
#: back at the press force within this [s] of the graph being whole, within PRESS_TOL [N]
CONTACT_RECOVERY_S, PRESS_TOL = 1.0, 1.0
#: the force on the tip may be above the guard (max_contact_force) this long [s]: an impact
IMPACT_S = 0.1
#: a force regulated at the guard (a set force above it) counts as at it within this fraction
AT_GUARD = 0.05
#: faults whose recovery is a new approach from free space (a new plant starts at home; the
#: stiffness jump throws the tool off the plane): bounded by what the ROS-free loop takes
#: for the same (:func:`ros_free_recovery`) plus this margin [s] for the graph's delays
APPROACH_FAULTS, APPROACH_MARGIN_S = ('plant_restart', 'stiffness_jump'), 0.5
#: the faults of an interaction round, each once, in a random order
CONTACT_FAULTS = ('plant_restart', 'controller_restart', 'switch_C3_C4', 'stiffness_jump',
                  'setpoint_over_limit', 'sensor_dropout', 'sensor_freeze')


#: the loop's opt-ins (docs/benchmarks.md), where permitted: set by run()
OPT_IN = {'on': False}


class Node(ManagedProcess):
    """One executable in its own process; stopped by PID, bounded in time."""

    def __init__(self, exe: str, log_dir: Path, *params: str):
        self.exe = exe
        loop = OPT_IN['on'] and exe in ('plant', 'controller')
        if loop:
            params = (*params, 'low_latency:=true')
        super().__init__([*(['chrt', '-f', '20'] if loop else []),
                          EXE / exe, '--ros-args', '--params-file', PARAMS,
                          *[x for p in params for x in ('-p', p)]],
                         log_dir / f'{exe}-{time.time_ns()}.log', name=exe)

    def stop(self) -> int:
        """SIGINT, then SIGTERM, then SIGKILL (:class:`ManagedProcess`); the exit code."""
        return super().stop(timeout=10.0, term=3.0, kill=5.0)


class Observer:
    """The test side: states, commands, statuses; checks every command as it arrives."""

    def __init__(self):
        import rclpy
        from geometry_msgs.msg import Vector3
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray
        from std_srvs.srv import Trigger

        from spm_control import interface as itf
        from spm_control.nodes.qos import message_class
        rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node(f'spm_chaos_{os.getpid()}')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        best = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.state = None
        self.stamps = {}                # topic: wall time its newest message was sent [s]
        self.commands = 0
        self.bad = []
        # from plant_status: (wall time it was sent [s] (time.time), |F| on the tip [N], plant
        # run, sim time [s], the largest |F| since the status before [N]); by the writer's
        # stamp, not when this thread got to it: a loaded observer lags its deep queue by
        # seconds, and a status of before a fault must never count as after it
        self.forces = []
        self.sensor_faults = set()      # the sensor faults controller_status reported
        self.status = {'commander_status': {}, 'controller_status': {}, 'plant_status': {}}
        self.node.create_subscription(JointState, 'joint_states', self._on_state, best)
        self.node.create_subscription(Float64MultiArray, 'force_command', self._on_command,
                                      best)
        # plant_status at 100 Hz: a deep reader queue (DDS fills it whatever this thread
        # does), so that no status and no force peak is lost
        deep = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
        for topic in self.status:           # typed statuses, read as their fields by name
            self.node.create_subscription(
                message_class(itf.topic(topic).type), topic,
                lambda m, info, t=topic: self._on_status(t, m, info),
                deep if topic == 'plant_status' else latched)
        self.sp = self.node.create_publisher(
            Vector3, 'setpoint', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        # the controller's newest state (100 Hz): what it used, to tell a fault's cause
        self.controller_state = {}
        self.node.create_subscription(
            message_class(itf.topic('controller_state').type), 'controller_state',
            self._on_controller_state, QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        self.reset_client = self.node.create_client(Trigger, 'reset')
        self._vector3, self._trigger = Vector3, Trigger
        from std_msgs.msg import Float64
        self.force_sp = self.node.create_publisher(Float64, 'contact_force_setpoint', latched)
        self._float64 = Float64

    def _on_status(self, topic, msg, info):
        from spm_control.nodes.messages import fields_of
        data = fields_of(msg)
        self.status[topic] = data
        sent = info['source_timestamp'] * 1e-9
        self.stamps[topic] = sent
        if topic == 'plant_status' and 'contact_force' in data:
            self.forces.append((sent, float(np.linalg.norm(data['contact_force'])),
                                data.get('run_id'), data.get('sim_time', math.nan),
                                data.get('contact_force_peak', 0.0)))
        elif topic == 'controller_status' and data.get('sensor_fault'):
            text = data['sensor_fault']
            self.sensor_faults.add(next((k for k, w in (('frozen', 'frozen'), ('stale', 'old'),
                                                        ('missing', 'no tool_wrench'))
                                         if w in text), text))

    def _on_controller_state(self, msg):
        self.controller_state = {
            'contact_force_N': msg.contact_force, 'force_demand_N': msg.force_demand,
            'contact_force_setpoint_N': msg.contact_force_setpoint,
            'sensor_fault': msg.sensor_fault, 'contact_guard': msg.contact_guard,
            'watchdog': msg.watchdog, 'sim_time': msg.header.stamp.sec
            + msg.header.stamp.nanosec * 1e-9}

    def press(self, force: float) -> None:
        """contact_force_setpoint [N] (latched: a restarted controller gets it too)."""
        self.force_sp.publish(self._float64(data=float(force)))

    def force(self) -> float:
        """The newest force on the tip [N] (plant_status), NaN before any."""
        return self.forces[-1][1] if self.forces else math.nan

    def _on_state(self, msg):
        effort = np.array(msg.effort)
        if not (np.all(np.isfinite(msg.position)) and np.all(np.isfinite(effort))
                and np.abs(effort).max() <= LIMIT):
            self.bad.append(f'joint_states {list(msg.position)} effort {list(effort)}')
        self.state = msg

    def _on_command(self, msg):
        self.commands += 1
        f = np.array(msg.data)
        if f.shape != (3,) or not np.all(np.isfinite(f)) or np.abs(f).max() > LIMIT:
            self.bad.append(f'force_command {list(f)}')

    def spin(self, seconds: float, until=None) -> bool:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
            if until is not None and until():
                return True
        return bool(until and until())

    def error_deg(self, phi) -> float:
        from spm_control import kinematics as kin
        if self.state is None:
            return math.inf
        try:
            return float(np.degrees(np.abs(kin.dpk(np.array(self.state.position), hint=phi)
                                           - phi).max()))
        except ValueError:
            return math.inf

    def set_point(self, phi) -> None:
        seq = self.status['commander_status'].get('seq', 0)
        for _ in range(60):
            self.sp.publish(self._vector3(x=phi[0], y=phi[1], z=phi[2]))
            if self.spin(0.5, lambda: self.status['commander_status'].get('seq', 0) > seq):
                return
        raise RuntimeError('the commander never accepted the set point')

    def reset(self) -> None:
        if not self.reset_client.wait_for_service(timeout_sec=10.0):
            raise RuntimeError('no reset service')
        fut = self.reset_client.call_async(self._trigger.Request())
        if not self.spin(10.0, fut.done) or not fut.result().success:
            raise RuntimeError('reset failed')

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def _recovery(obs: Observer, phi, controller: str) -> dict:
    """Wait for the graph to be whole, then for the robot to reach phi; returns the record."""
    whole = obs.spin(30.0, lambda: obs.status['plant_status'].get('brake') is False
                     and obs.state is not None)
    t0 = time.monotonic()
    tol = TOLERANCE_DEG[controller]
    if tol is None:
        obs.spin(RECOVERY_S)
        ok = whole
    else:
        ok = whole and obs.spin(RECOVERY_S, lambda: obs.error_deg(phi) < tol)
    return {'whole': whole, 'recovered': ok, 'seconds': time.monotonic() - t0,
            'error_deg': obs.error_deg(phi), 'tolerance_deg': tol}


def chaos_round(obs: Observer, rng: random.Random, log_dir: Path) -> dict:
    """One round: random start order and delays; C1 -> C2 -> C3 with the faults between."""
    current = 'C1'
    args = {'plant': [], 'kinematics': [], 'commander': [], 'controller': []}
    order = rng.sample(sorted(args), 4)
    nodes = {}
    events = []

    def new_set_point(what):
        phi = np.radians(rng.choice(SET_POINTS))
        obs.set_point(phi)
        events.append({'fault': what, 'controller': current,
                       'goal_deg': np.degrees(phi).round(3).tolist(),
                       **_recovery(obs, phi, current)})
        return phi

    # every fault once, in a random order, shared at random between the C2 and C3 phases
    faults = ['reset', 'plant_restart', 'controller_restart']
    rng.shuffle(faults)
    cut = rng.randint(1, len(faults) - 1)
    phases = {'C2': faults[:cut], 'C3': faults[cut:]}
    exits = []                          # (executable, exit code) of every instance stopped
    try:
        t_start = time.time()
        for exe in order:
            nodes[exe] = Node(exe, log_dir, *args[exe])
            obs.spin(rng.uniform(0.0, 3.0))
        _started(obs, t_start)
        phi = new_set_point(f'start {"/".join(order)}, set point')
        for name in ('C2', 'C3'):
            current = name
            _set_controller(current)
            obs.spin(15.0, lambda: obs.status['controller_status'].get('controller') == current)
            events.append({'fault': 'switch', 'controller': current,
                           **_recovery(obs, phi, current)})
            for fault in phases[name]:
                if fault == 'reset':
                    obs.reset()
                elif fault == 'plant_restart':
                    exits.append(('plant', nodes['plant'].stop()))
                    obs.spin(rng.uniform(0.0, 1.0))
                    obs.state = None
                    nodes['plant'] = Node('plant', log_dir)
                else:
                    exits.append(('controller', nodes['controller'].stop()))
                    obs.spin(rng.uniform(0.0, 1.0))
                    nodes['controller'] = Node('controller', log_dir, f'controller:={current}')
                events.append({'fault': fault, 'controller': current,
                               **_recovery(obs, phi, current)})
                phi = new_set_point('set point')
    finally:
        exits += [(exe, n.stop()) for exe, n in nodes.items()]
    return {'order': order, 'events': events, 'exit_codes': exits}


#: how long a node may take to start [s of wall time]: a Python node's imports and compiled
#: kernels on a loaded machine can take a minute (docs/results.md)
START_S = 120.0


def _started(obs: Observer, since: float, topics=('commander_status',)) -> float:
    """Wait until each status topic in ``topics`` was sent since ``since`` [s, wall]: the
    node is constructed and spinning (it publishes its status at the end of its start-up;
    a reader of a set point exists before that).  Returns the seconds it took (inf: not)."""
    if not obs.spin(START_S, lambda: all(obs.stamps.get(t, -math.inf) >= since
                                         for t in topics)):
        return math.inf
    return max(obs.stamps[t] for t in topics) - since


def _set_controller(name: str) -> None:
    """What ``ros2 param set /spm_controller controller NAME`` does (through the service)."""
    _set_parameter('spm_controller', 'controller', name)


def _set_parameter(node_name: str, name: str, value) -> None:
    """What ``ros2 param set /NODE NAME VALUE`` does (a string or a double)."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    node = _OBS.node
    cli = node.create_client(SetParameters, f'{node_name}/set_parameters')
    if isinstance(value, str):
        pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    else:
        pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(value))
    try:
        if not cli.wait_for_service(timeout_sec=15.0):
            raise RuntimeError(f'no parameter service of {node_name}')
        fut = cli.call_async(SetParameters.Request(parameters=[Parameter(name=name,
                                                                         value=pv)]))
        if not _OBS.spin(10.0, fut.done):
            raise RuntimeError(f'{node_name} {name} := {value}: no answer within 10 s')
        if not fut.result().results[0].successful:
            raise RuntimeError(f'{node_name} {name} := {value} refused: '
                               f'{fut.result().results[0].reason}')
    finally:
        node.destroy_client(cli)


def _approach_pose() -> np.ndarray:
    """Case C's approach pose: the tip 2 mm short of the plane of robot.yaml [rad]."""
    from spm_control.config import contact_cases
    from spm_sim.contact_case import case_environment, case_poses
    return case_poses(dict(contact_cases()['C']), case_environment(PRESS_K))[0]


#: pressing: the force within PRESS_TOL of PRESS_N over this long [s] (plant_status, 100 Hz)
PRESS_HOLD = 0.2


def _press_window(obs: Observer, since: float) -> list:
    """(sim time [s], |F| [N]) of the statuses sent since ``since`` [s, wall], newest run only.

    The press is timed in the plant's sim time: the dynamics take sim time, and a loaded
    plant's sim time can fall behind the wall clock (its lateness is not the controller's).
    """
    seen = [x for x in obs.forces[-200:] if x[0] >= since]
    run = seen[-1][2] if seen else None
    return [(x[3], x[1]) for x in seen if x[2] == run]


def _pressing(obs: Observer, since: float) -> bool:
    """The force on the tip within PRESS_TOL of PRESS_N over the last PRESS_HOLD [s of sim
    time] of the statuses sent since ``since`` [s, wall]."""
    seen = _press_window(obs, since)
    if not seen or seen[-1][0] - seen[0][0] < PRESS_HOLD:
        return False
    return all(abs(f - PRESS_N) < PRESS_TOL for t, f in seen if t >= seen[-1][0] - PRESS_HOLD)


def _pressed_since(obs: Observer, since: float) -> float:
    """Sim time [s] the status window that shows the press held (_pressing) starts."""
    seen = _press_window(obs, since)
    return next(t for t, _ in seen if t >= seen[-1][0] - PRESS_HOLD)


def recovery_seconds(obs: Observer, t_whole: float, sim_whole: float) -> float:
    """From the graph whole (its status sent at ``t_whole`` [s, wall], sim time ``sim_whole``)
    to the start of the window that shows the press held [s of sim time]; inf: not pressing."""
    if not _pressing(obs, t_whole):
        return math.inf
    return max(_pressed_since(obs, t_whole) - sim_whole, 0.0)


def _over_guard_s(samples, limit: float) -> float:
    """Longest time [s of sim time] the force on the tip was above limit, an upper bound.

    From plant_status samples (their peak since the sample before): a stretch of samples
    whose peak is over the limit lasts from the sample before it to its last one (a new
    plant run ends a stretch).
    """
    worst, start, prev = 0.0, None, None
    for _, _, run, sim, peak in samples:
        if prev is not None and prev[0] != run:
            start, prev = None, None
        if peak > limit:
            if start is None:
                start = prev[1] if prev is not None else sim
            worst = max(worst, sim - start)
        else:
            start = None
        prev = (run, sim)
    return worst


def ros_free_recovery() -> dict:
    """What the ROS-free loop takes to press PRESS_N again after each of APPROACH_FAULTS [s].

    C4 on case C's plane (PRESS_K) in :class:`spm_sim.plant.SpmPlant`, the reading of each
    step, 1 kHz: from home at rest (a new plant) and from a press on 1e3 N/m when the plane
    jumps to 1e5 N/m; the time to the start of PRESS_HOLD within PRESS_TOL of PRESS_N.
    """
    from spm_control import kinematics as kin
    from spm_control.config import controller_parameters
    from spm_control.controllers import RobotState, controller_from_params
    from spm_control.trajectory import ReferenceSampler
    from spm_sim.contact_case import case_environment
    from spm_sim.plant import SpmPlant
    dt = 1e-3
    p = controller_parameters()

    def pressed_again(plant, ctrl, ref, seconds):
        t0, start = plant.time, None
        for _ in range(int(round(seconds / dt))):
            f, m = plant.tool_wrench()
            a, v = plant.measured()
            out = ctrl.update(RobotState(a, v, plant.time, np.concatenate([f, m])), ref, dt)
            plant.step(out.thrust, dt)
            if abs(float(np.linalg.norm(plant.tool_wrench()[0])) - PRESS_N) < PRESS_TOL:
                start = plant.time if start is None else start
                if plant.time - start >= PRESS_HOLD:
                    return start - t0
            else:
                start = None
        return math.inf

    def start(at_home: bool, stiffness: float):
        ctrl = controller_from_params(p, 'C4')
        plant = SpmPlant(force_limit=p['force_limit'], environment=case_environment(stiffness))
        ref = ReferenceSampler(ctrl.geom).hold(_approach_pose())
        plant.reset(None if at_home else kin.ipk(ref.phi))
        a, v = plant.measured()
        ctrl.reset(RobotState(a, v, plant.time), ref)
        ctrl.set_force_setpoint(PRESS_N)
        return plant, ctrl, ref

    out = {'plant_restart': pressed_again(*start(True, PRESS_K), 10.0)}
    plant, ctrl, ref = start(False, 1e3)
    pressed_again(plant, ctrl, ref, 10.0)
    plant.set_environment(case_environment(1e5))
    out['stiffness_jump'] = pressed_again(plant, ctrl, ref, 10.0)
    return out


def contact_round(obs: Observer, rng: random.Random, log_dir: Path,
                  faults=CONTACT_FAULTS, approach_s: dict | None = None) -> dict:
    """C4 presses PRESS_N on the plane; every fault of ``faults`` once, in a random order.

    Per fault: recovered (PRESS_N again within its bound of the graph being whole:
    CONTACT_RECOVERY_S, or for APPROACH_FAULTS ``approach_s`` (ros_free_recovery) plus
    APPROACH_MARGIN_S), the worst force on the tip [N], the longest time above the guard
    [s], time to recover.  Times are the writers' (wall time a status was sent).
    """
    approach_s = ros_free_recovery() if approach_s is None else approach_s
    limit = 40.0
    args = {'plant': ['environment:=plane', f'env_stiffness:={PRESS_K}',
                      'status_rate_hz:=100.0'],
            'controller': ['controller:=C4'], 'commander': []}
    order = rng.sample(sorted(args), len(args))
    nodes, events = {}, []
    exits = []                          # (executable, exit code) of every instance stopped
    faults = list(faults)
    rng.shuffle(faults)

    def restart(exe):
        exits.append((exe, nodes[exe].stop()))
        obs.spin(rng.uniform(0.0, 1.0))
        if exe == 'plant':
            obs.state = None
        nodes[exe] = Node(exe, log_dir, *args[exe])

    def whole(since: float, old: dict | None = None):
        """Wait for a plant_status sent after ``since`` [s] that shows the graph whole.

        Brakes released, driven by the controller that says C4 (not the ``old`` run or
        controller id); returns (whole, the wall time that status was sent, its sim time).
        """
        def ok():
            plant, ctrl = obs.status['plant_status'], obs.status['controller_status']
            return (obs.stamps.get('plant_status', -math.inf) >= since
                    and plant.get('brake') is False and obs.state is not None
                    and ctrl.get('controller') == 'C4' and plant.get('owner') == ctrl.get('id')
                    and not any(old and plant.get(k) == old.get(k) for k in ('run_id', 'owner')))
        if not obs.spin(30.0, ok):
            return False, math.inf, math.nan
        return True, obs.stamps['plant_status'], obs.status['plant_status'].get('sim_time')

    try:
        t_start = time.time()
        for exe in order:
            nodes[exe] = Node(exe, log_dir, *args[exe])
            obs.spin(rng.uniform(0.0, 2.0))
        started_s = _started(obs, t_start)
        obs.set_point(_approach_pose())
        obs.press(PRESS_N)
        t0 = time.time()
        ok = whole(t0)[0] and obs.spin(20.0, lambda: _pressing(obs, t0))
        events.append({'fault': f'start {"/".join(order)}, press {PRESS_N:g} N',
                       'recovered': ok, 'seconds': time.time() - t0, 'started_s': started_s,
                       'worst_force_N': max((x[4] for x in obs.forces if x[0] >= t0),
                                            default=math.nan)})
        for fault in faults:
            t_pre = time.time()
            obs.spin(10.0, lambda: _pressing(obs, t_pre))      # pressing again first
            obs.spin(rng.uniform(0.2, 1.0))
            t_fault = time.time()
            before = obs.force()
            old = {'run_id': obs.status['plant_status'].get('run_id')} \
                if fault == 'plant_restart' \
                else {'owner': obs.status['plant_status'].get('owner')} \
                if fault == 'controller_restart' else None
            if fault in ('plant_restart', 'controller_restart'):
                restart(fault.split('_')[0])
            elif fault == 'switch_C3_C4':
                _set_controller('C3')
                obs.spin(rng.uniform(0.3, 1.0))
                _set_controller('C4')
            elif fault == 'stiffness_jump':
                _set_parameter('spm_plant', 'env_stiffness', 1e3)
                t_soft = time.time()
                obs.spin(10.0, lambda: _pressing(obs, t_soft))  # pressing the soft plane
                t_fault, before = time.time(), obs.force()
                _set_parameter('spm_plant', 'env_stiffness', 1e5)
            elif fault == 'setpoint_over_limit':
                obs.press(1.5 * limit)
                obs.spin(rng.uniform(0.5, 1.5))
                obs.press(PRESS_N)
            elif fault == 'sensor_dropout':
                _set_parameter('spm_plant', 'sensor_fault', 'silent')
                obs.spin(rng.uniform(0.3, 1.0))
                _set_parameter('spm_plant', 'sensor_fault', 'none')
            elif fault == 'sensor_freeze':
                _set_parameter('spm_plant', 'sensor_fault', 'frozen')
                obs.spin(0.1)
                obs.press(PRESS_N + 5.0)            # a force loop on the frozen value winds up
                obs.spin(rng.uniform(0.3, 1.0))
                _set_parameter('spm_plant', 'sensor_fault', 'none')
                obs.press(PRESS_N)
            is_whole, t_whole, sim_whole = whole(time.time(), old)  # once the fault is over
            bound = approach_s[fault] + APPROACH_MARGIN_S if fault in APPROACH_FAULTS \
                else CONTACT_RECOVERY_S
            back = is_whole and obs.spin(bound + 4.0, lambda: _pressing(obs, t_whole))
            seconds = recovery_seconds(obs, t_whole, sim_whole) if back else math.inf
            seen = [x for x in obs.forces if x[0] >= t_fault]
            # regulated at the guard (a set force above it): within AT_GUARD of it is at it
            guard = limit * (1.0 + AT_GUARD) if fault == 'setpoint_over_limit' else limit
            over = _over_guard_s(seen, guard)
            events.append({'fault': fault, 'whole': is_whole, 'force_before_N': before,
                           'recovered': bool(back and seconds <= bound
                                             and over <= IMPACT_S),
                           'seconds': seconds, 'bound_s': bound, 'worst_force_N': max(
                               (x[4] for x in seen), default=math.nan),
                           'over_guard_s': over,
                           # the realtime plant's cycles missed since its start (the load)
                           'missed_fraction': obs.status['plant_status'].get('missed_fraction'),
                           # what the graph showed at the end: the controller's last event,
                           # how far the robot is from the approach pose [deg]
                           'controller_event': obs.status['controller_status'].get('event'),
                           'approach_error_deg': obs.error_deg(_approach_pose()),
                           'controller_state': dict(obs.controller_state),
                           'plant_contact': {k: obs.status['plant_status'].get(k) for k in (
                               'in_contact', 'contact_depth', 'sensor_fault', 'run_id')}})
            if fault == 'stiffness_jump':
                _set_parameter('spm_plant', 'env_stiffness', PRESS_K)
    finally:
        exits += [(exe, n.stop()) for exe, n in nodes.items()]
    return {'order': order, 'faults': faults, 'events': events, 'exit_codes': exits,
            'sensor_faults_reported': sorted(obs.sensor_faults)}


_OBS: Observer | None = None


def busy_processes(n: int) -> list[subprocess.Popen]:
    """``n`` processes that each keep a core busy."""
    return [subprocess.Popen([sys.executable, '-c', 'while True: pass'],
                             start_new_session=True) for _ in range(n)]


def lockstep_determinism(runs: int, out: Path, duration: float = 1.0) -> dict:
    """The lockstep case study ``runs`` times, paused at random: metrics and bags identical.

    Run 0 of each layout (composed, ``--processes``) is undisturbed; every other run is paused
    at random moments (benchmarks/pauses.py), every process of the run together or the runner
    alone, in turn; every fourth run is one process per node.
    """
    import pauses
    from spm_control.tools.case_study import bag_digest
    first: dict[str, dict] = {}
    differences = []
    for k in range(runs):
        layout = 'processes' if k % 4 == 3 else 'composed'
        run_dir = out / f'lockstep{k}'
        cmd = [str(EXE / 'case_study'), '--case', 'B', '--controller', 'C3',
               '--duration', str(duration), '--out', str(run_dir)]
        cmd += ['--processes'] if layout == 'processes' else []
        run_dir.mkdir(parents=True, exist_ok=True)
        with open(run_dir / 'case_study.log', 'w') as log:
            if layout not in first:
                made = []
                code = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT,
                                      timeout=600).returncode
            else:
                code, made = pauses.run_paused(cmd, seed=k, which=('all', 'runner')[k % 2],
                                               timeout=600, stdout=log,
                                               stderr=subprocess.STDOUT)
        if code != 0:
            tail = (run_dir / 'case_study.log').read_text()[-500:]
            differences.append(f'run {k} ({layout}): exit {code}: {tail}')
            continue
        metrics = json.loads((run_dir / 'caseB_C3' / 'metrics.json').read_text())
        this = {'metrics': {k2: metrics[k2] for k2 in ('settling_time', 'final_error',
                                                       'overshoot', 'peak_force',
                                                       'early_impulse')},
                'bag': bag_digest(run_dir / 'caseB_C3' / 'bag')}
        if layout not in first:
            first[layout] = this
        elif this != first[layout]:
            differences.append(f'run {k} ({layout}, {len(made)} pauses {made}) differs: '
                               f'{this} vs {first[layout]}')
    return {'runs': runs, 'identical': not differences and bool(first),
            'differences': differences, 'first': first}


def run(rounds: int, seed: int, load: bool, determinism: int, out_dir: Path,
        opt_in: bool | None = None, contact_rounds: int = 0,
        contact_faults=CONTACT_FAULTS) -> dict:
    """The chaos run; returns its report (``ok`` says whether everything held).

    ``opt_in`` (default: when running as root) runs plant and controller with the loop's
    opt-ins, real-time priority and ``low_latency``.
    """
    global _OBS
    OPT_IN['on'] = os.geteuid() == 0 if opt_in is None else opt_in
    rng = random.Random(seed)
    log_dir = Path(tempfile.mkdtemp(prefix='spm_chaos_'))
    busy = busy_processes(os.cpu_count() or 2) if load else []
    report = {'rounds': [], 'contact_rounds': [], 'seed': seed, 'load': load,
              'opt_in': OPT_IN['on'], 'logs': str(log_dir)}
    try:
        _OBS = Observer()
        for r in range(rounds):
            t0 = time.monotonic()
            report['rounds'].append(chaos_round(_OBS, rng, log_dir))
            print(f'  chaos round {r + 1}/{rounds}: {time.monotonic() - t0:.0f} s, '
                  f'{sum(e["recovered"] for e in report["rounds"][-1]["events"])}/'
                  f'{len(report["rounds"][-1]["events"])} recovered', file=sys.stderr)
        approach = {}
        if contact_rounds and set(contact_faults) & set(APPROACH_FAULTS):
            report['ros_free_recovery_s'] = approach = ros_free_recovery()
            report['approach_margin_s'] = APPROACH_MARGIN_S
        for r in range(contact_rounds):
            t0 = time.monotonic()
            _OBS.sensor_faults.clear()
            rnd = contact_round(_OBS, rng, log_dir, contact_faults, approach)
            report['contact_rounds'].append(rnd)
            print(f'  contact round {r + 1}/{contact_rounds}: {time.monotonic() - t0:.0f} s, '
                  f'{sum(e["recovered"] for e in rnd["events"])}/{len(rnd["events"])} '
                  'recovered', file=sys.stderr)
        report['bad_messages'] = _OBS.bad[:20]
        report['commands_checked'] = _OBS.commands
        _OBS.close()
        _OBS = None
        if determinism:
            report['determinism'] = lockstep_determinism(determinism, log_dir)
    finally:
        for p in busy:
            p.kill()
            p.wait(5)
        if _OBS is not None:
            _OBS.close()
    events = [e for r in report['rounds'] + report['contact_rounds'] for e in r['events']]
    report['faults'] = len(events)
    report['recovered'] = sum(e['recovered'] for e in events)
    report['worst_recovery_s'] = max((e['seconds'] for e in events), default=0.0)
    contact = [e for r in report['contact_rounds'] for e in r['events']]
    report['contact_faults'] = len(contact)
    report['contact_recovered'] = sum(e['recovered'] for e in contact)
    report['worst_contact_force_N'] = max((e['worst_force_N'] for e in contact),
                                          default=0.0)
    # every instance's exit: the killed and restarted ones too, not only the last
    report['clean_exits'] = all(c == 0 for r in report['rounds'] + report['contact_rounds']
                                for _, c in r['exit_codes'])
    report['ok'] = (report['recovered'] == len(events) and not report['bad_messages']
                    and report['clean_exits']
                    and report.get('determinism', {'identical': True})['identical'])
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / 'chaos.json').write_text(json.dumps(report, indent=2))
    return report


def main(argv=None) -> int:
    """Run the chaos rounds (and the determinism runs), print the summary."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--rounds', type=int, default=10)
    ap.add_argument('--contact-rounds', type=int, default=0,
                    help='rounds of faults while C4 presses on the plane')
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--determinism', type=int, default=20,
                    help='lockstep case study runs that must be identical (0: none)')
    ap.add_argument('--no-load', action='store_true', help='without the busy processes')
    ap.add_argument('--no-opt-in', action='store_true',
                    help='plant and controller without chrt -f 20 and low_latency (the '
                         'default when root)')
    ap.add_argument('--out', default=str(ROOT / 'results'))
    ns = ap.parse_args(argv)
    if ns.rounds < 0 or ns.determinism < 0 or ns.contact_rounds < 0:
        ap.error('--rounds, --contact-rounds and --determinism must be >= 0')
    rep = run(ns.rounds, ns.seed, not ns.no_load, ns.determinism, Path(ns.out),
              False if ns.no_opt_in else None, ns.contact_rounds)
    print(f"faults {rep['faults']}, recovered {rep['recovered']}, worst recovery "
          f"{rep['worst_recovery_s']:.2f} s, bad messages {len(rep['bad_messages'])} of "
          f"{rep['commands_checked']} commands checked, clean exits {rep['clean_exits']}")
    if rep['contact_rounds']:
        print(f"while pressing: faults {rep['contact_faults']}, recovered "
              f"{rep['contact_recovered']}, worst force {rep['worst_contact_force_N']:.1f} N")
        for r in rep['contact_rounds']:
            for e in r['events']:
                print(f"  {e['fault']:22} recovered {e['recovered']!s:5} worst "
                      f"{e['worst_force_N']:7.1f} N  above the guard "
                      f"{e.get('over_guard_s', 0.0):.3f} s  recovery {e['seconds']:.2f} s"
                      f"{' (bound %.2f s)' % e['bound_s'] if 'bound_s' in e else ''}")
    if 'determinism' in rep:
        d = rep['determinism']
        print(f"lockstep determinism: {d['runs']} runs, identical {d['identical']}")
    print('chaos: ' + ('all held' if rep['ok'] else 'FAILED - see chaos.json'))
    return 0 if rep['ok'] else 1


if __name__ == '__main__':
    raise SystemExit(main())
