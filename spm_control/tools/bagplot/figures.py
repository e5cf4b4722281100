"""The paper's figures of one run or several (PNG, matplotlib's Agg backend)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from spm_control.tools.plots import save_png

from .bag import BagSignals


def _interp(t, ts, values):
    return np.interp(t, ts, values) if len(ts) else np.full_like(t, np.nan)


def _save(fig, ax, path: Path, **legend) -> Path:
    """Legend, layout, save as PNG, close; returns the path."""
    ax.legend(**({'fontsize': 8} | legend))
    return save_png(fig, path)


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


def plot_contact(sig: BagSignals, path: Path, f_d: float | None, max_contact_force: float,
                 title: str = '') -> Path:
    """Case C: the sensed normal force and the orientation against sim time (one figure).

    ``f_d`` [N] the set force; None: the set forces the controller applied, as they changed.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    f_n, _ = sig.contact_forces()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax.plot(sig.t, f_n, label='F_n sensed')
    if f_d is not None:
        ax.axhline(f_d, color='k', ls='--', lw=0.8, label=f'set force {f_d:g} N')
    elif sig.set_forces:
        ts, fs = zip(*sig.set_forces)
        ax.step(list(ts) + [sig.t[-1]], list(fs) + [fs[-1]], where='post', color='k', ls='--',
                lw=0.8, label='set force')
    ax.axhline(max_contact_force, color='tab:red', ls=':', lw=0.8, label='max_contact_force')
    ax.set_ylabel('force along the normal [N]')
    ax.set_title(title)
    ax.legend(loc='upper left', fontsize=8)
    for i in range(3):
        ax2.plot(sig.t, np.degrees(sig.phi[:, i]), label=f'phi_{i + 1}')
    ax2.set_ylabel('orientation [deg]')
    ax2.set_xlabel('sim time [s]')
    ax2.legend(loc='upper left', fontsize=8)
    return save_png(fig, path, dpi=100)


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
    return save_png(fig, path)
