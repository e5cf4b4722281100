"""Signals, metrics and the paper's figures from a rosbag2 bag of the graph (no ROS needed).

Works on the bags of ``spm_recorder`` and of ``ros2 bag record`` alike (rosbags reads both
storage plugins).  Time is sim time taken from the messages (joint_states stamps,
controller_state's ``t``), never the receive time, so realtime and lockstep bags plot alike.

Usage: ``plot BAG [BAG ...] --out DIR [--step-time 0.5] [--labels C1 C2 C3]``
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from spm_control import kinematics as kin
from spm_control.metrics import step_metrics


@dataclasses.dataclass
class BagSignals:
    """What one bag holds, as arrays on sim time (SI units)."""

    name: str
    t: np.ndarray            # joint_states stamps [s]
    a: np.ndarray            # measured strokes [m]
    effort: np.ndarray       # applied thrust [N]
    phi: np.ndarray          # DPK of a [rad]
    state: dict              # controller_state fields -> arrays (100 Hz)
    segments: list           # reference segments (flat arrays)
    counts: dict             # messages per topic

    def step_time(self, default: float = 0.5) -> float:
        """t0 of the first reference segment with t0 >= 0, else ``default``."""
        for seg in self.segments:
            if seg[1] >= 0:
                return float(seg[1])
        return default

    def phi_d(self) -> np.ndarray:
        """Return the final set point [rad] (controller_state phi_d at the end)."""
        return np.array([self.state[f'phi_d_{i}'][-1] for i in (1, 2, 3)])

    def metrics(self, step_time: float | None = None) -> dict:
        """step_metrics of the run, plus sample counts."""
        st = self.step_time() if step_time is None else step_time
        m = step_metrics(self.t, self.phi, self.phi_d(), self.effort, st)
        m['step_time'] = st
        m['samples'] = int(self.t.size)
        m['final_error_deg'] = math.degrees(m['final_error'])
        return m


def read_bag(path) -> BagSignals:
    """Read joint_states, controller_state and reference from a bag directory."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    js, cs, segs, counts, labels = [], [], [], {}, None
    with Reader(Path(path)) as reader:
        for conn, _, raw in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic.endswith('joint_states'):
                m = store.deserialize_cdr(raw, conn.msgtype)
                js.append(np.concatenate([[m.header.stamp.sec + m.header.stamp.nanosec * 1e-9],
                                          m.position, m.effort]))
            elif conn.topic.endswith('controller_state'):
                m = store.deserialize_cdr(raw, conn.msgtype)
                labels = m.layout.dim[0].label.split(',')
                cs.append(np.asarray(m.data))
            elif conn.topic.endswith('/reference'):
                segs.append(np.asarray(store.deserialize_cdr(raw, conn.msgtype).data))
    if not js:
        raise ValueError(f'{path}: no joint_states in the bag')
    js = np.array(js)
    order = np.argsort(js[:, 0], kind='stable')
    js = js[order]
    keep = np.concatenate([[True], np.diff(js[:, 0]) > 0])      # re-sent states once
    js = js[keep]
    phi, hint = np.zeros((len(js), 3)), None
    for k, a in enumerate(js[:, 1:4]):
        try:
            hint = kin.dpk(a, hint=hint)
        except ValueError:
            hint = None
        phi[k] = np.nan if hint is None else hint
    state = {}
    if cs:
        arr = np.array(cs)
        arr = arr[np.argsort(arr[:, 0], kind='stable')]
        state = {name: arr[:, i] for i, name in enumerate(labels)}
    return BagSignals(name=Path(path).name, t=js[:, 0], a=js[:, 1:4], effort=js[:, 4:7],
                      phi=phi, state=state, segments=segs, counts=counts)


def _interp(t, ts, values):
    return np.interp(t, ts, values) if len(ts) else np.full_like(t, np.nan)


def _save(fig, ax, path: Path, **legend) -> Path:
    """Legend, layout, save as PNG, close; returns the path."""
    import matplotlib.pyplot as plt
    ax.legend(**({'fontsize': 8} | legend))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_run(sig: BagSignals, out: Path, title: str = '') -> list[Path]:
    """Task trajectory (Figs. 8/11a/12a/14a), joint errors (11b/12b/14b), thrusts (9/11c/13/15)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    out.mkdir(parents=True, exist_ok=True)
    st = sig.state
    files = []
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for i, n in enumerate('xyz'):
        ax.plot(sig.t, np.degrees(sig.phi[:, i]), color=f'C{i}', label=f'phi_{n}')
        if st:
            ax.plot(st['t'], np.degrees(st[f'phi_d_{i + 1}']), '--', color=f'C{i}', lw=0.8)
    ax.set(xlabel='time [s]', ylabel='orientation [deg]',
           title=f'{title} task-space trajectory (dashed: set point)')
    files.append(_save(fig, ax, out / 'task_trajectory.png'))

    fig, ax = plt.subplots(figsize=(7, 3.6))
    for i in range(3):
        a_d = _interp(sig.t, st.get('t', []), st.get(f'a_d_{i + 1}', []))
        ax.plot(sig.t, (a_d - sig.a[:, i]) * 1e3, color=f'C{i}', label=f'a{i + 1}_D - a{i + 1}')
    ax.set(xlabel='time [s]', ylabel='joint error [mm]', title=f'{title} joint-space errors')
    files.append(_save(fig, ax, out / 'joint_errors.png'))

    fig, ax = plt.subplots(figsize=(7, 3.6))
    for i in range(3):
        ax.plot(sig.t, sig.effort[:, i], color=f'C{i}', label=f'F_t{i + 1}')
        if st:
            ax.plot(st['t'], st[f'gravity_{i + 1}'], ':', color=f'C{i}', label=f'F_g{i + 1}')
    ax.set(xlabel='time [s]', ylabel='thrust [N]',
           title=f'{title} motor thrusts F_t and gravity component F_g')
    files.append(_save(fig, ax, out / 'thrusts.png', fontsize=7, ncol=2))
    return files


def plot_comparison(runs: dict, out: Path) -> list[Path]:
    """Figs. 16-17: task-space trajectories and thrusts of several runs side by side."""
    out.mkdir(parents=True, exist_ok=True)
    return [
        _panels(runs, lambda sig, i: np.degrees(sig.phi[:, i]),
                [f'phi_{n} [deg]' for n in 'xyz'],
                'Comparison of the controllers: task-space trajectories (Fig. 16)',
                out / 'comparison_trajectories.png'),
        _panels(runs, lambda sig, i: sig.effort[:, i], [f'F{i} [N]' for i in (1, 2, 3)],
                'Comparison of the controllers: actuation forces (Fig. 17)',
                out / 'comparison_forces.png')]


def _panels(runs: dict, signal, ylabels, title: str, path: Path) -> Path:
    """One panel per axis, one line per run of ``signal(sig, axis)``; saved to ``path``."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    for j, (label, sig) in enumerate(runs.items()):
        for i in range(3):
            axes[i].plot(sig.t, signal(sig, i), color=f'C{j}', label=label)
    for i in range(3):
        axes[i].set_ylabel(ylabels[i])
        axes[i].legend(fontsize=8)
    axes[0].set_title(title)
    axes[-1].set_xlabel('time [s]')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def metrics_table(metrics: dict) -> str:
    """Markdown table of {label: metrics}."""
    head = ('| run | settling time [s] | overshoot [%] | peak force [N] | final error [deg] '
            '| impulse 0.1 s [N s] |\n|---|---|---|---|---|---|\n')
    rows = [f"| {k} | {m['settling_time']:.3f} | {100 * m['overshoot']:.1f} | "
            f"{m['peak_force']:.1f} | {math.degrees(m['final_error']):.3f} | "
            f"{m['early_impulse']:.1f} |" for k, m in metrics.items()]
    return head + '\n'.join(rows) + '\n'


def main(argv=None) -> int:
    """Entry point of ``plot``: figures and metrics of any bag(s)."""
    ap = argparse.ArgumentParser(prog='plot', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('bags', nargs='+', help='bag directories')
    ap.add_argument('--out', default='plots')
    ap.add_argument('--labels', nargs='*', help='one label per bag (default: directory names)')
    ap.add_argument('--step-time', type=float, default=None,
                    help='time of the step [s] (default: t0 of the first reference segment)')
    ns = ap.parse_args(argv)
    labels = ns.labels or [Path(b).parent.name if Path(b).name == 'bag' else Path(b).name
                           for b in ns.bags]
    if len(labels) != len(ns.bags):
        ap.error('give one label per bag')
    out = Path(ns.out)
    runs, metrics = {}, {}
    for label, bag in zip(labels, ns.bags):
        sig = read_bag(bag)
        runs[label] = sig
        metrics[label] = sig.metrics(ns.step_time)
        plot_run(sig, out / label, label)
    if len(runs) > 1:
        plot_comparison(runs, out)
    (out / 'metrics.json').write_text(json.dumps(metrics, indent=2))
    print(metrics_table(metrics), end='')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
