"""make bench: speed and cost of spm_control, each as a number measured in this run.

Writes ``results/bench.json`` and prints a table.  Timings are repeated (min and median over
repetitions, pytest-benchmark style); everything that starts processes keeps DDS on loopback
in a domain of its own.  Targets are aims, not assertions: the table says where we stand.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import EXE, ROOT, isolate, node_group, start_node

isolate('SPM_BENCH_ROS_DOMAIN_ID', 37)

from spm_control import kinematics as kin  # noqa: E402
from spm_control.config import controller_parameters  # noqa: E402
from spm_control.controllers import (CONTROLLER_NAMES, PID_CONTROLLERS,  # noqa: E402
                                     RobotState, controller_from_params)
from spm_control.tools import results_page  # noqa: E402
from spm_control.trajectory import ReferenceSampler, Segment  # noqa: E402
from spm_sim.plant import SpmPlant  # noqa: E402

TARGETS = {
    'dpk_speedup_vs_scipy': ('>=', 50), 'dpk_all_us': ('<=', 200),
    'controller_step_us_C3': ('<=', 100), 'controller_step_us_C4': ('<=', 50),
    'controller_step_ratio_C5_C3': ('<=', 1.5),
    'plant_realtime_factor': ('>=', 20), 'case_study_wall_per_sim_s': ('<=', 0.5),
    'joint_states_hz': ('>=', 995), 'lockstep_steps_per_s': ('>=', 3000),
    'study_sim_s_per_wall_s_per_core': ('>=', 50),
    # the 1 kHz loop, medians of loop_rounds runs
    'loop_missed_composed': ('<=', 0.005), 'loop_missed_composed_loaded': ('<=', 0.005),
    'loop_missed_processes': ('<=', 0.01), 'loop_latency_p99_ms_composed': ('<=', 0.5),
    'loop_cpu_us_per_cycle_plant_controller': ('<=', 200),
}


def repeat(fun, reps: int = 5):
    """Run ``fun`` reps times; returns (min, median) of its wall time [s]."""
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fun()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times)


def trajectory_poses(n: int = 1000) -> np.ndarray:
    """Poses along case A's quintic path from home to (-15, -15, -15) deg (1 kHz, 1 s)."""
    seg = Segment(t0=0.0, duration=1.0, start=(0, 0, 0), goal=np.radians([-15.0] * 3),
                  profile='quintic')
    return np.array([seg.sample(k / n)[0] for k in range(n)])


def bench_dpk(out: dict) -> None:
    from scipy.optimize import least_squares
    poses = trajectory_poses(1000)
    strokes = np.array([kin.ipk(p) for p in poses])
    kin.dpk(strokes[0], hint=poses[0])               # compile / warm up
    kin.dpk_all(strokes[0])

    def ours():
        hint = np.zeros(3)
        for a in strokes:
            hint = kin.dpk(a, hint=hint)

    def generic():                                   # what a user would write: eq. 3, from home
        for a in strokes[::10]:
            least_squares(lambda phi, a=a: kin.ipk(phi) - a, np.zeros(3), xtol=1e-12,
                          ftol=1e-12, gtol=1e-12)

    def all_branches():
        for a in strokes[::10]:
            kin.dpk_all(a)

    t_ours = repeat(ours)
    t_scipy = repeat(generic, 3)
    t_all = repeat(all_branches)
    out['dpk_us'] = t_ours[1] / len(strokes) * 1e6
    out['dpk_us_min'] = t_ours[0] / len(strokes) * 1e6
    out['dpk_scipy_us'] = t_scipy[1] / (len(strokes) / 10) * 1e6
    out['dpk_speedup_vs_scipy'] = out['dpk_scipy_us'] / out['dpk_us']
    out['dpk_all_us'] = t_all[1] / (len(strokes) / 10) * 1e6
    out['dpk_all_us_min'] = t_all[0] / (len(strokes) / 10) * 1e6


def bench_dpk_batch(out: dict) -> None:
    """Vectorised all-branch closed form over N poses (numpy): poses per second."""
    rng = np.random.default_rng(0)
    rows = []
    for n in (1, 10, 100, 1000, 10000, 100000):
        phis = rng.uniform(-0.3, 0.3, (n, 3))
        rot = np.array([kin.base_rotation(p) for p in phis[:min(n, 2000)]])
        rot = np.resize(rot, (n, 3, 3))
        a = kin.actuator_strokes(rot)

        def run(a=a):
            cand, real = kin.dpk_branch_rotations(a)
            kin.polish_rotations(cand, a[:, None, :], iterations=3)

        t_min, t_med = repeat(run, 3 if n >= 10000 else 5)
        rows.append({'n': n, 'seconds_median': t_med, 'poses_per_s': n / t_med})
    out['dpk_batch'] = rows


def bench_controllers(out: dict) -> None:
    params = controller_parameters()
    phi = np.radians([-14.0, -15.5, -14.5])
    state = RobotState(kin.ipk(phi), np.zeros(3), 0.0)
    for name in CONTROLLER_NAMES:
        ref = ReferenceSampler().hold(np.radians([-15.0] * 3))
        ctrl = controller_from_params(params, name)
        ctrl.reset(state, ref)
        ctrl.update(state, ref, 1e-3)
        n = 2000

        def run(ctrl=ctrl, ref=ref):
            for _ in range(n):
                ctrl.update(state, ref, 1e-3)

        t_min, t_med = repeat(run)
        out[f'controller_step_us_{name}' + ('_free' if name == 'C4' else '')] = t_med / n * 1e6
    # C5's step (DPK, J_A, eq. (13)'s M, c, G in one complex-step pass) beside C3's
    out['controller_step_ratio_C5_C3'] = \
        out['controller_step_us_C5'] / out['controller_step_us_C3']
    # C4 pressing: the force loop on (20 N asked, 19.5 N sensed along the plane's normal)
    ctrl = controller_from_params(params, 'C4')
    ref = ReferenceSampler().hold(phi)
    n_f = np.asarray(ctrl.config.contact_normal)
    s = kin.base_rotation(phi) @ ctrl.sensor_home
    state = RobotState(kin.ipk(phi), np.zeros(3), 0.0,
                       np.concatenate([s.T @ (19.5 * n_f), np.zeros(3)]))
    ctrl.reset(state, ref)
    ctrl.set_force_setpoint(20.0)
    ctrl.update(state, ref, 1e-3)
    n = 2000

    def run_c4():
        for _ in range(n):
            ctrl.update(state, ref, 1e-3)

    t_min, t_med = repeat(run_c4)
    out['controller_step_us_C4'] = t_med / n * 1e6


def bench_plant(out: dict) -> None:
    """SpmPlant alone in free motion: gravity hold plus a sinusoidal thrust, 1 ms steps."""
    from spm_control.dynamics import gravity_forces
    start = np.radians([-5.0, 3.0, 2.0])
    hold = gravity_forces(start)
    plant = SpmPlant()
    plant.reset(kin.ipk(start))
    plant.step(hold, 1e-3)
    n = 2000
    forces = [hold + 20.0 * np.sin(2 * np.pi * 2.0 * k * 1e-3) * np.array([1.0, -0.5, 0.3])
              for k in range(n)]

    def run():
        plant.reset(kin.ipk(start))
        for f in forces:
            plant.step(f, 1e-3)

    t_min, t_med = repeat(run)
    out['plant_realtime_factor'] = n * 1e-3 / t_med
    rows = []
    for dt in (0.25e-3, 0.5e-3, 1e-3, 2e-3, 5e-3):
        def run_dt(dt=dt):
            plant.reset(kin.ipk(start))
            for f in forces[:500]:
                plant.step(f, dt)
        t_min, t_med = repeat(run_dt, 3)
        rows.append({'dt_ms': dt * 1e3, 'us_per_step': t_med / 500 * 1e6,
                     'realtime_factor': 500 * dt / t_med})
    out['plant_cost_vs_step'] = rows


def bench_study(out: dict) -> None:
    """ROS-free closed loop (spm_sim.closed_loop.run_case, what the study runs), one core."""
    from spm_sim.closed_loop import run_case
    run_case('A', 'C3', duration=0.1)                # compile / load the kernels
    runs = [(case, name) for case in 'AB' for name in PID_CONTROLLERS]   # (C4: case C)
    t0, c0 = time.perf_counter(), time.process_time()
    for case, name in runs:
        run_case(case, name, duration=3.0)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    out['study_sim_s_per_wall_s_per_core'] = 3.0 * len(runs) / wall
    out['study_sim_s_per_cpu_s'] = 3.0 * len(runs) / cpu


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process [s]."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


class GraphProbe:
    """The benchmark's view of a running graph: plant_status kept, joint_states counted raw.

    states=False: no joint_states reader (a 1 kHz reader in another process is work for the
    plant's writes and for this machine's two cores: it is measured apart).
    """

    made = 0

    def __init__(self, states: bool = True):
        import threading

        import rclpy
        from rclpy.experimental import EventsExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from spm_interfaces.msg import PlantStatus

        from spm_control.nodes.messages import fields_of
        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        GraphProbe.made += 1
        self.node = rclpy.create_node(f'spm_bench_{os.getpid()}_{GraphProbe.made}',
                                      context=self.context)
        self.states = 0
        self.status = {}
        if states:
            self.node.create_subscription(
                JointState, 'joint_states', self._count,
                QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)
        self.node.create_subscription(
            PlantStatus, 'plant_status', lambda m: self.status.update(fields_of(m)),
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._run = True
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _count(self, _data):
        self.states += 1

    def _spin(self):
        while self._run:
            self.executor.spin_once(timeout_sec=0.05)

    def wait(self, pred, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end and not pred():
            time.sleep(0.05)
        return pred()

    def snapshot(self) -> dict:
        """The plant's counters, at a fresh plant_status (1 Hz)."""
        seen = self.status.get('steps')
        self.wait(lambda: self.status.get('steps') != seen, 3.0)
        return dict(self.status)

    def close(self):
        self._run = False
        self._thread.join(5)
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def _missed(s0: dict, s1: dict) -> float:
    """Missed cycles between two plant_status snapshots (braked steps excluded)."""
    steps = (s1['steps'] - s1['braked_steps']) - (s0['steps'] - s0['braked_steps'])
    return 1.0 - (s1['fresh_steps'] - s0['fresh_steps']) / max(steps, 1)


def _realtime_graph(seconds: float, load: bool = False, low_latency: bool | None = None,
                    composed: bool = True, exe_dir=None, priority=None, nodes: str = '',
                    reader: bool = False) -> dict:
    """The graph in realtime (C3): missed cycles, latency, CPU [per cycle]; a run of ``seconds``.

    composed: plant, kinematics, controller and commander in one process (``graph``, what
    the launch file runs; ``nodes`` another list); else one process per node (``ros2 run``
    each, by hand).  priority, low_latency: the loop nodes' ``thread_priority`` and
    ``low_latency`` (None: spm.yaml's, 50 and true).
    reader: then a 1 kHz joint_states reader in another process (what ``ros2 topic hz`` is).
    """
    names = ['graph'] if composed else ['plant', 'kinematics', 'controller', 'commander']
    busy = [subprocess.Popen([sys.executable, '-c', 'while True: pass'],
                             start_new_session=True)
            for _ in range(os.cpu_count() or 2)] if load else []
    loop = [*(['-p', f'low_latency:={str(low_latency).lower()}'] if low_latency is not None
              else []),
            *(['-p', f'thread_priority:={priority}'] if priority is not None else [])]
    extra = {'plant': loop, 'controller': ['-p', 'controller:=C3', *loop],
             'graph': ['-p', 'controller:=C3', *loop]}
    pre = {'graph': ['--nodes', nodes]} if nodes else {}
    group = node_group()
    procs = [start_node(group, n, *extra.get(n, []), pre=pre.get(n, ()), exe_dir=exe_dir)
             for n in names]
    probe = GraphProbe(states=False)
    hz_reader = None
    out = {}
    try:
        probe.wait(lambda: probe.status.get('brake') is False, 60.0)
        time.sleep(3.0)                                # discovery, caches, first steps
        s0, c0, t0 = probe.snapshot(), [cpu_seconds(p.pid) for p in procs], time.monotonic()
        time.sleep(seconds)
        s1, c1 = probe.snapshot(), [cpu_seconds(p.pid) for p in procs]
        wall = time.monotonic() - t0
        per = [(b - a) / wall for a, b in zip(c0, c1)]
        out = {'missed': _missed(s0, s1), 'cpu_per_node': dict(zip(names, per)),
               'cpu_us_per_cycle': sum(per) / LOOP_HZ * 1e6,
               'p50': s1.get('latency_ms_p50'), 'p99': s1.get('latency_ms_p99'),
               'steps': s1['steps'] - s0['steps'], 'wall': wall,
               'load': os.getloadavg()[0], 'date': time.strftime('%Y-%m-%d %H:%M:%S')}
        if reader:
            hz_reader = GraphProbe()
            hz_reader.wait(lambda: hz_reader.states > 100, 10.0)
            s2, n2, t2 = probe.snapshot(), hz_reader.states, time.monotonic()
            time.sleep(seconds / 3)
            s3, n3 = probe.snapshot(), hz_reader.states
            out.update(hz=(n3 - n2) / (time.monotonic() - t2),
                       missed_with_reader=_missed(s2, s3))
    finally:
        for p in (hz_reader, probe):
            if p is not None:
                p.close()
        group.stop()
        for p in busy:
            p.kill()
            p.wait(5)
    return out


#: the loop's rate [Hz] (spm.yaml's rate_hz): CPU seconds per second / LOOP_HZ = per cycle
LOOP_HZ = 1000.0
#: the loop's configurations: (name, options of _realtime_graph).  Run round-robin, each
#: round one run of each, so that every configuration sees the same minutes of the machine.
#: The defaults (spm.yaml) ask for SCHED_FIFO 50 and low_latency: granted as root.
LOOP_CONFIGS = [
    ('composed', {}),                                   # the launch file's graph, idle
    ('composed_loaded', {'load': True}),                # a busy process per core beside it
    ('processes', {'composed': False}),                 # ros2 run each node, idle
    ('plant_controller', {'nodes': 'plant,controller'}),   # the loop alone: its CPU per cycle
    ('composed_unprivileged', {'priority': 0, 'low_latency': False}),   # neither granted
    ('composed_loaded_unprivileged', {'load': True, 'priority': 0, 'low_latency': False}),
    ('composed_no_low_latency', {'low_latency': False}),    # the priority alone
    ('composed_loaded_no_low_latency', {'load': True, 'low_latency': False}),
]


#: bench.json's long-standing keys -> (configuration, median, scale): the same numbers
LEGACY_KEYS = {
    'loop_1khz_missed_fraction': ('composed', 'missed', 1.0),
    'loop_1khz_missed_fraction_loaded': ('composed_loaded', 'missed', 1.0),
    'loop_1khz_missed_fraction_processes': ('processes', 'missed', 1.0),
    'loop_1khz_missed_fraction_with_reader': ('composed', '', 1.0),
    'loop_latency_p50_ms': ('composed', 'p50', 1.0),
    'loop_latency_p99_ms': ('composed', 'p99', 1.0),
    'loop_latency_p99_ms_processes': ('processes', 'p99', 1.0),
    'graph_cpu_cores': ('composed', 'cpu_us_per_cycle', LOOP_HZ * 1e-6),
    'graph_cpu_cores_processes': ('processes', 'cpu_us_per_cycle', LOOP_HZ * 1e-6),
}


def bench_loop(out: dict, seconds: float, rounds: int, baseline: Path | None = None) -> None:
    """The 1 kHz loop in every LOOP_CONFIGS (and an older build's), ``rounds`` runs each.

    Per configuration: every run (date, load, missed, latency, CPU) and the medians.
    """
    configs = list(LOOP_CONFIGS)
    if baseline is not None:
        configs += [('baseline_composed', {'exe_dir': baseline}),
                    ('baseline_plant_controller', {'exe_dir': baseline,
                                                   'nodes': 'plant,controller'})]
    runs = {name: [] for name, _ in configs}
    for k in range(rounds):
        for name, opts in configs:
            r = _realtime_graph(seconds, reader=(k == 0 and name == 'composed'), **opts)
            runs[name].append(r)
            print(f"  round {k + 1}/{rounds} {name}: missed {r['missed']:.4f}, latency p99 "
                  f"{r['p99']:.3f} ms, {r['cpu_us_per_cycle']:.0f} us CPU a cycle, load "
                  f"{r['load']:.1f}", file=sys.stderr, flush=True)
    loop = {}
    for name, rs in runs.items():
        med = {key: statistics.median(r[key] for r in rs)
               for key in ('missed', 'p50', 'p99', 'cpu_us_per_cycle')
               if all(r.get(key) is not None for r in rs)}
        loop[name] = {'medians': med, 'runs': rs}
        out[f'loop_missed_{name}'] = med.get('missed')
        out[f'loop_latency_p99_ms_{name}'] = med.get('p99')
        out[f'loop_cpu_us_per_cycle_{name}'] = med.get('cpu_us_per_cycle')
    first = runs['composed'][0]
    out['joint_states_hz'] = first.get('hz')
    out['loop_missed_with_reader_composed'] = first.get('missed_with_reader')
    # the same medians under the names results/bench.json has always had
    for key, (name, field, scale) in LEGACY_KEYS.items():
        value = loop[name]['medians'].get(field) if field else first.get('missed_with_reader')
        out[key] = None if value is None else value * scale
    out['loop'] = loop
    out['loop_seconds'], out['loop_rounds'] = seconds, rounds
    out['loop_baseline_exe'] = str(baseline) if baseline else ''


def bench_floor(out: dict) -> None:
    """What rclpy alone costs per cycle: benchmarks/floor.py (the loop's messages, no work)."""
    res = subprocess.run([sys.executable, str(ROOT / 'benchmarks' / 'floor.py'), '--json'],
                         capture_output=True, text=True, timeout=300)
    if res.returncode != 0:
        raise RuntimeError(res.stdout[-1000:] + res.stderr[-1000:])
    floor = json.loads(res.stdout.strip().splitlines()[-1])
    out['loop_floor'] = floor
    out['loop_floor_cpu_us_per_cycle'] = floor['cpu_us_per_cycle_median']


def bench_lockstep(out: dict, seconds: float = 10.0) -> None:
    """Plant (lockstep) and controller alone: round trips, i.e. steps, per second."""
    out['lockstep_steps_per_s'] = _lockstep_rate(seconds)
    out['lockstep_steps_per_s_processes'] = _lockstep_rate(seconds, composed=False)


def _lockstep_rate(seconds: float, composed: bool = True) -> float:
    """Plant (lockstep) and controller (C3): steps per second of wall time."""
    args = ['-p', 'feedback_reliable:=true', '-p', 'controller:=C3',
            '-p', 'watchdog_timeout:=10.0']
    group = node_group()
    if composed:
        start_node(group, 'graph', *args, '-p', 'mode:=lockstep',
                   pre=['--nodes', 'plant,controller'])
    else:
        start_node(group, 'controller', *args)
        start_node(group, 'plant', '-p', 'mode:=lockstep')
    probe = GraphProbe(states=False)
    try:
        probe.wait(lambda: probe.status.get('brake') is False, 60.0)
        time.sleep(2.0)
        s0, t0 = probe.snapshot(), time.monotonic()
        time.sleep(seconds)
        s1, t1 = probe.snapshot(), time.monotonic()
    finally:
        probe.close()
        group.stop()
    return (s1['steps'] - s0['steps']) / (t1 - t0)


def bench_case_study(out: dict) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        res = subprocess.run([str(EXE / 'case_study'), '--case', 'A', '--controller', 'C3',
                              '--duration', '2.0', '--out', tmp], capture_output=True,
                             text=True, timeout=600)
        if res.returncode != 0:
            raise RuntimeError(res.stdout[-1000:] + res.stderr[-1000:])
        m = json.loads((Path(tmp) / 'caseA_C3' / 'metrics.json').read_text())
    out['case_study_wall_per_sim_s'] = m['wall_per_sim_s']


class Progress:
    """Progress lines on stderr: which benchmark runs, elapsed time, an estimate of what is left.

    The estimate scales the nominal durations of the steps left by how the finished steps
    compared with theirs (a loaded machine is slower throughout).
    """

    def __init__(self, nominal):
        self.nominal = list(nominal)
        self.t0 = time.monotonic()
        self.step_t0 = self.t0

    def _left(self, k_next: int) -> float:
        done = sum(self.nominal[:k_next])
        scale = (time.monotonic() - self.t0) / done if done > 0 else 1.0
        return scale * sum(self.nominal[k_next:])

    def start(self, k: int, name: str) -> None:
        """Announce step k."""
        self.step_t0 = time.monotonic()
        print(f'[{k + 1}/{len(self.nominal)}] {name} ... (elapsed {self.step_t0 - self.t0:.0f} s, '
              f'~{self._left(k):.0f} s left)', file=sys.stderr, flush=True)

    def done(self, k: int, name: str) -> None:
        """Report the duration of step k."""
        now = time.monotonic()
        print(f'[{k + 1}/{len(self.nominal)}] {name}: {now - self.step_t0:.1f} s '
              f'(elapsed {now - self.t0:.0f} s, ~{self._left(k + 1):.0f} s left)',
              file=sys.stderr, flush=True)


def table(out: dict) -> str:
    lines = ['| key | value | target |', '|---|---|---|']
    for key, value in out.items():
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            tgt = TARGETS.get(key)
            mark = ''
            if tgt:
                ok = value >= tgt[1] if tgt[0] == '>=' else value <= tgt[1]
                mark = f'{tgt[0]} {tgt[1]} {"(met)" if ok else "(NOT met)"}'
            lines.append(f'| {key} | {value:.4g} | {mark} |')
    lines.append('')
    lines.append('| DPK batch N | poses/s |')
    lines.append('|---|---|')
    lines += [f"| {r['n']} | {r['poses_per_s']:.4g} |" for r in out.get('dpk_batch', [])]
    lines.append('')
    lines.append('| plant step [ms] | us per step | realtime factor |')
    lines.append('|---|---|---|')
    lines += [f"| {r['dt_ms']} | {r['us_per_step']:.1f} | {r['realtime_factor']:.1f} |"
              for r in out.get('plant_cost_vs_step', [])]
    return '\n'.join(lines)


def main(argv=None) -> int:
    """Run every benchmark, write the JSON, print the table."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--out', default=str(ROOT / 'results' / 'bench.json'))
    ap.add_argument('--loop-seconds', type=float, default=15.0,
                    help='length of one run of the 1 kHz loop [s]')
    ap.add_argument('--loop-rounds', type=int, default=5,
                    help='runs of each loop configuration (medians reported)')
    ap.add_argument('--skip-graph', action='store_true', help='only the in-process benchmarks')
    ap.add_argument('--only', default='',
                    help='comma-separated steps to run (dpk, controllers, plant, dpk_batch, '
                         'study, floor, loop_1khz, lockstep, case_study); default all')
    ap.add_argument('--baseline-exe', default='',
                    help="another build's lib/spm_control directory: its graph too, this run")
    results_page.add_option(ap)
    ns = ap.parse_args(argv)
    results_page.check_option(ap, ns, 'bench')
    measurement = results_page.Measurement(
        command=results_page.command_line(argv, prog='python benchmarks/run.py'))
    out: dict = {'machine': f'{platform.machine()}, {os.cpu_count()} cores, '
                            f'Python {platform.python_version()}, {platform.platform()}',
                 'date': time.strftime('%Y-%m-%d %H:%M')}
    # (name, function, nominal seconds on the 2-core reference machine, for the estimate)
    steps = [('dpk', bench_dpk, 3), ('controllers', bench_controllers, 5),
             ('plant', bench_plant, 6), ('dpk_batch', bench_dpk_batch, 25),
             ('study', bench_study, 20)]
    if not ns.skip_graph:
        baseline = Path(ns.baseline_exe) if ns.baseline_exe else None
        per_run = ns.loop_seconds + 9
        n_cfg = len(LOOP_CONFIGS) + (2 if baseline else 0)
        steps += [('floor', bench_floor, 25),
                  ('loop_1khz', lambda o: bench_loop(o, ns.loop_seconds, ns.loop_rounds,
                                                     baseline),
                   ns.loop_rounds * n_cfg * per_run + ns.loop_seconds / 3 + 10),
                  ('lockstep', bench_lockstep, 40), ('case_study', bench_case_study, 20)]
    if ns.only:
        wanted = set(ns.only.split(','))
        unknown = wanted - {name for name, _, _ in steps}
        if unknown:
            ap.error(f'--only: no step {", ".join(sorted(unknown))}')
        steps = [step for step in steps if step[0] in wanted]
    progress = Progress([nominal for _, _, nominal in steps])
    for k, (name, step, _) in enumerate(steps):
        progress.start(k, name)
        step(out)
        progress.done(k, name)
    path = Path(ns.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2))
    print(table(out))
    print(f'\nwritten to {path}')
    if ns.results_page:
        measurement.write(ns.results_page, 'bench', 'make bench', table(out))
        print(f'section bench of {ns.results_page} updated')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
