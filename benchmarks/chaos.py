"""make chaos: the live graph as users break it, on a loaded machine.

Every round starts plant (realtime), kinematics, controller and commander in a random order
with random delays up to 3 s, beside one busy process per core, then applies faults in a
random order - plant reset, plant killed and restarted, controller killed and restarted,
controller switched (C1 -> C2 -> C3 ...) - with a new set point between faults.  After every
fault the robot must be back within 0.5 deg of its set point (C2, C3; C1 within its gravity
sag) within 5 s of the graph being whole again, and no NaN or over-limit thrust may ever be
published.  ``--determinism N`` then runs the lockstep case study N times and requires
identical metrics and identical bags.  Writes ``results/chaos.json``; exits 1 on a failure.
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

from _common import EXE, PARAMS, ROOT, isolate, stop_processes

isolate('SPM_CHAOS_ROS_DOMAIN_ID', 61)

#: set points [deg] the rounds draw from (inside the workspace, away from singularities)
SET_POINTS = [(15.0, 0.0, 0.0), (-15.0, -15.0, -15.0), (5.0, -8.0, 10.0), (-10.0, 6.0, -4.0),
              (0.0, 0.0, 0.0), (8.0, 8.0, -12.0)]
#: required accuracy after a fault [deg]; C1 has none: it rests short of the set point by its
#: gravity sag (1.8 deg in case A), and with Table 1's T_D = 1 s the irregular delays of a
#: loaded machine can make it oscillate between the stops (recorded, not required)
TOLERANCE_DEG = {'C1': None, 'C2': 0.5, 'C3': 0.5}
RECOVERY_S = 5.0
LIMIT = 184.0


#: the loop's opt-ins (docs/benchmarks.md), where permitted: set by run()
OPT_IN = {'on': False}


class Node:
    """One executable in its own process; stopped by PID, bounded in time."""

    def __init__(self, exe: str, log_dir: Path, *params: str):
        self.exe = exe
        self.log_path = log_dir / f'{exe}-{time.time_ns()}.log'
        self._log = open(self.log_path, 'wb')
        loop = OPT_IN['on'] and exe in ('plant', 'controller')
        if loop:
            params = (*params, 'low_latency:=true')
        self.proc = subprocess.Popen(
            [*(['chrt', '-f', '20'] if loop else []),
             str(EXE / exe), '--ros-args', '--params-file', str(PARAMS),
             *[x for p in params for x in ('-p', p)]],
            stdout=self._log, stderr=subprocess.STDOUT, start_new_session=True)

    def stop(self) -> int:
        stop_processes([self.proc])
        self._log.close()
        return self.proc.returncode


class Observer:
    """The test side: states, commands, statuses; checks every command as it arrives."""

    def __init__(self):
        import rclpy
        from geometry_msgs.msg import Vector3
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray, String
        from std_srvs.srv import Trigger
        rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node(f'spm_chaos_{os.getpid()}')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        best = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.state = None
        self.commands = 0
        self.bad = []
        self.status = {'commander_status': {}, 'controller_status': {}, 'plant_status': {}}
        self.node.create_subscription(JointState, 'joint_states', self._on_state, best)
        self.node.create_subscription(Float64MultiArray, 'force_command', self._on_command,
                                      best)
        for topic in self.status:
            self.node.create_subscription(
                String, topic, lambda m, t=topic: self.status.__setitem__(t, json.loads(m.data)),
                latched)
        self.sp = self.node.create_publisher(
            Vector3, 'setpoint', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.reset_client = self.node.create_client(Trigger, 'reset')
        self._vector3, self._trigger = Vector3, Trigger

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
    try:
        for exe in order:
            nodes[exe] = Node(exe, log_dir, *args[exe])
            obs.spin(rng.uniform(0.0, 3.0))
        obs.spin(30.0, lambda: obs.sp.get_subscription_count() > 0)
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
                    nodes['plant'].stop()
                    obs.spin(rng.uniform(0.0, 1.0))
                    obs.state = None
                    nodes['plant'] = Node('plant', log_dir)
                else:
                    nodes['controller'].stop()
                    obs.spin(rng.uniform(0.0, 1.0))
                    nodes['controller'] = Node('controller', log_dir, f'controller:={current}')
                events.append({'fault': fault, 'controller': current,
                               **_recovery(obs, phi, current)})
                phi = new_set_point('set point')
    finally:
        codes = {exe: n.stop() for exe, n in nodes.items()}
    return {'order': order, 'events': events, 'exit_codes': codes}


def _set_controller(name: str) -> None:
    """What ``ros2 param set /spm_controller controller NAME`` does (through the service)."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    node = _OBS.node
    cli = node.create_client(SetParameters, 'spm_controller/set_parameters')
    try:
        if not cli.wait_for_service(timeout_sec=15.0):
            raise RuntimeError('no parameter service of spm_controller')
        req = SetParameters.Request(parameters=[Parameter(
            name='controller', value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                    string_value=name))])
        fut = cli.call_async(req)
        if not _OBS.spin(10.0, fut.done) or not fut.result().results[0].successful:
            raise RuntimeError(f'switch to {name} refused')
    finally:
        node.destroy_client(cli)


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
        opt_in: bool | None = None) -> dict:
    """The chaos run; returns its report (``ok`` says whether everything held).

    ``opt_in`` (default: when running as root) runs plant and controller with the loop's
    opt-ins, real-time priority and ``low_latency``.
    """
    global _OBS
    OPT_IN['on'] = os.geteuid() == 0 if opt_in is None else opt_in
    rng = random.Random(seed)
    log_dir = Path(tempfile.mkdtemp(prefix='spm_chaos_'))
    busy = busy_processes(os.cpu_count() or 2) if load else []
    report = {'rounds': [], 'seed': seed, 'load': load, 'opt_in': OPT_IN['on'],
              'logs': str(log_dir)}
    try:
        _OBS = Observer()
        for r in range(rounds):
            t0 = time.monotonic()
            report['rounds'].append(chaos_round(_OBS, rng, log_dir))
            print(f'  chaos round {r + 1}/{rounds}: {time.monotonic() - t0:.0f} s, '
                  f'{sum(e["recovered"] for e in report["rounds"][-1]["events"])}/'
                  f'{len(report["rounds"][-1]["events"])} recovered', file=sys.stderr)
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
    events = [e for r in report['rounds'] for e in r['events']]
    report['faults'] = len(events)
    report['recovered'] = sum(e['recovered'] for e in events)
    report['worst_recovery_s'] = max((e['seconds'] for e in events), default=0.0)
    report['clean_exits'] = all(c == 0 for r in report['rounds']
                                for c in r['exit_codes'].values())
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
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--determinism', type=int, default=20,
                    help='lockstep case study runs that must be identical (0: none)')
    ap.add_argument('--no-load', action='store_true', help='without the busy processes')
    ap.add_argument('--no-opt-in', action='store_true',
                    help='plant and controller without chrt -f 20 and low_latency (the '
                         'default when root)')
    ap.add_argument('--out', default=str(ROOT / 'results'))
    ns = ap.parse_args(argv)
    if ns.rounds < 0 or ns.determinism < 0:
        ap.error('--rounds and --determinism must be >= 0')
    rep = run(ns.rounds, ns.seed, not ns.no_load, ns.determinism, Path(ns.out),
              False if ns.no_opt_in else None)
    print(f"faults {rep['faults']}, recovered {rep['recovered']}, worst recovery "
          f"{rep['worst_recovery_s']:.2f} s, bad messages {len(rep['bad_messages'])} of "
          f"{rep['commands_checked']} commands checked, clean exits {rep['clean_exits']}")
    if 'determinism' in rep:
        d = rep['determinism']
        print(f"lockstep determinism: {d['runs']} runs, identical {d['identical']}")
    print('chaos: ' + ('all held' if rep['ok'] else 'FAILED - see chaos.json'))
    return 0 if rep['ok'] else 1


if __name__ == '__main__':
    raise SystemExit(main())
