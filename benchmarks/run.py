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
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import EXE, PARAMS, ROOT, isolate

isolate('SPM_BENCH_ROS_DOMAIN_ID', 37)

from spm_control import kinematics as kin  # noqa: E402
from spm_control.config import node_parameters  # noqa: E402
from spm_control.controllers import RobotState, controller_from_params  # noqa: E402
from spm_control.trajectory import ReferenceSampler, Segment  # noqa: E402
from spm_sim.plant import SpmPlant  # noqa: E402

TARGETS = {
    'dpk_speedup_vs_scipy': ('>=', 50), 'dpk_all_us': ('<=', 200),
    'controller_step_us_C3': ('<=', 100), 'loop_1khz_missed_fraction': ('<=', 0.01),
    'graph_cpu_cores': ('<=', 1.5), 'plant_realtime_factor': ('>=', 20),
    'case_study_wall_per_sim_s': ('<=', 2), 'study_sim_s_per_wall_s_per_core': ('>=', 50),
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
        a = kin.strokes_from_rotation(rot)

        def run(a=a):
            cand, real = kin.dpk_branch_rotations(a)
            kin.polish_rotations(cand, a[:, None, :], iterations=3)

        t_min, t_med = repeat(run, 3 if n >= 10000 else 5)
        rows.append({'n': n, 'seconds_median': t_med, 'poses_per_s': n / t_med})
    out['dpk_batch'] = rows


def bench_controllers(out: dict) -> None:
    params = node_parameters('spm_controller')
    phi = np.radians([-14.0, -15.5, -14.5])
    state = RobotState(kin.ipk(phi), np.zeros(3), 0.0)
    for name in ('C1', 'C2', 'C3'):
        ref = ReferenceSampler().hold(np.radians([-15.0] * 3))
        ctrl = controller_from_params(params, name)
        ctrl.reset(state, ref)
        ctrl.update(state, ref, 1e-3)
        n = 2000

        def run(ctrl=ctrl, ref=ref):
            for _ in range(n):
                ctrl.update(state, ref, 1e-3)

        t_min, t_med = repeat(run)
        out[f'controller_step_us_{name}'] = t_med / n * 1e6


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
    runs = [(case, name) for case in 'AB' for name in ('C1', 'C2', 'C3')]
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


def start(exe, *args, log=None):
    return subprocess.Popen([str(EXE / exe), '--ros-args', '--params-file', str(PARAMS), *args],
                            stdout=log or subprocess.DEVNULL, stderr=subprocess.STDOUT,
                            start_new_session=True)


def stop(procs) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(5)


def bench_loop(out: dict, seconds: float) -> None:
    """Plant (realtime, 1 kHz) and controller as separate processes: missed commands, latency."""
    with tempfile.TemporaryDirectory() as tmp:
        stats = Path(tmp) / 'plant.json'
        procs = [start('controller'), start('plant', '-p', f'stats_file:={stats}')]
        try:
            time.sleep(seconds)
        finally:
            stop(procs[::-1])
        s = json.loads(stats.read_text())
    out['loop_1khz_missed_fraction'] = s['missed_fraction']
    out['loop_latency_p50_ms'] = s.get('latency_ms_p50', float('nan'))
    out['loop_latency_p99_ms'] = s.get('latency_ms_p99', float('nan'))
    out['loop_sim_per_wall'] = s['sim_time'] / seconds
    out['loop_seconds'] = seconds


def bench_graph_cpu(out: dict, seconds: float = 10.0) -> None:
    """CPU of plant, kinematics, controller, commander at default settings, in cores."""
    procs = [start('plant'), start('kinematics'), start('controller'), start('commander')]
    try:
        time.sleep(8.0)                                   # compile caches, discovery
        c0 = [cpu_seconds(p.pid) for p in procs]
        t0 = time.monotonic()
        time.sleep(seconds)
        c1 = [cpu_seconds(p.pid) for p in procs]
        wall = time.monotonic() - t0
    finally:
        stop(procs[::-1])
    per = [(b - a) / wall for a, b in zip(c0, c1)]
    out['graph_cpu_cores'] = sum(per)
    out['graph_cpu_per_node'] = dict(zip(['plant', 'kinematics', 'controller', 'commander'],
                                         per))


def bench_case_study(out: dict) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        res = subprocess.run([str(EXE / 'case_study'), '--case', 'A', '--controller', 'C3',
                              '--duration', '2.0', '--out', tmp], capture_output=True,
                             text=True, timeout=600)
        if res.returncode != 0:
            raise RuntimeError(res.stdout[-1000:] + res.stderr[-1000:])
        m = json.loads((Path(tmp) / 'caseA_C3' / 'metrics.json').read_text())
    out['case_study_wall_per_sim_s'] = m['wall_per_sim_s']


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
    ap.add_argument('--loop-seconds', type=float, default=30.0)
    ap.add_argument('--skip-graph', action='store_true', help='only the in-process benchmarks')
    ns = ap.parse_args(argv)
    out: dict = {'machine': f'{platform.machine()}, {os.cpu_count()} cores, '
                            f'Python {platform.python_version()}, {platform.platform()}',
                 'date': time.strftime('%Y-%m-%d %H:%M')}
    steps = [bench_dpk, bench_controllers, bench_plant, bench_dpk_batch, bench_study]
    if not ns.skip_graph:
        steps += [lambda o: bench_loop(o, ns.loop_seconds), bench_graph_cpu, bench_case_study]
    for step in steps:
        t0 = time.monotonic()
        step(out)
        print(f'  {getattr(step, "__name__", "graph")}: {time.monotonic() - t0:.1f} s',
              file=sys.stderr)
    path = Path(ns.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2))
    print(table(out))
    print(f'\nwritten to {path}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
