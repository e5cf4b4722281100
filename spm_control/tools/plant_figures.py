"""Figures of the plant alone: the robot falling without thrust, and held by eq. (13).

Usage: python -m spm_control.tools.plant_figures --out DIR   (writes fall.png and hold.png)
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from spm_control import dynamics as dyn
from spm_control import kinematics as kin
from spm_sim.plant import SpmPlant


def simulate(force_fn, phi0, duration=3.0, dt=1e-3, **plant_kw):
    """Run the plant from rest at phi0 [rad] under force_fn(t) [N]; returns t, a, phi, F."""
    plant = SpmPlant(**plant_kw)
    plant.reset(kin.ipk(phi0))
    rows = []
    for k in range(int(round(duration / dt))):
        plant.step(force_fn(k * dt), dt)
        rows.append(np.concatenate([[plant.time], plant.a, plant.phi, plant.applied_force]))
    rows = np.array(rows)
    return rows[:, 0], rows[:, 1:4], rows[:, 4:7], rows[:, 7:10]


def main(argv=None) -> int:
    """Write fall.png and hold.png into --out."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--out', default='results')
    ns = ap.parse_args(argv)
    out = Path(ns.out)
    out.mkdir(parents=True, exist_ok=True)

    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for start, style in (((0, 0, 0), '-'), ((-15, -15, -15), '--')):
        t, a, phi, _ = simulate(lambda _t: np.zeros(3), np.radians(start))
        for i in range(3):
            ax[0].plot(t, a[:, i] * 1e3, style, color=f'C{i}', label=f'a{i + 1} from {start} deg')
            ax[1].plot(t, np.degrees(phi[:, i]), style, color=f'C{i}',
                       label=f'phi_{"xyz"[i]} from {start} deg')
    g = SpmPlant().geometry
    for lim in (g.a_lo, g.a_hi):
        ax[0].axhline(lim * 1e3, color='k', lw=0.6, ls=':')
    ax[0].set_ylabel('stroke [mm]')
    ax[1].set_ylabel('orientation [deg]')
    ax[1].set_xlabel('time [s]')
    ax[0].set_title('No thrust: the robot falls and comes to rest on its stops')
    ax[0].legend(fontsize=7, ncol=2)
    ax[1].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out / 'fall.png', dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 3.5))
    for name, sp in (('home', (0, 0, 0)), ('A', (-15, -15, -15)), ('B', (15, 0, 0))):
        phi0 = np.radians(sp)
        fg = dyn.gravity_forces(phi0)
        t, a, _, _ = simulate(lambda _t, fg=fg: fg, phi0, duration=2.0, damping=0.0,
                              friction=0.0)
        drift = np.abs(a - kin.ipk(phi0)).max(axis=1) * 1e6
        ax.semilogy(t, np.maximum(drift, 1e-6), label=f'{name} {sp} deg, f_g = {fg.round(1)} N')
    ax.axhline(100.0, color='k', ls=':', lw=0.8, label='0.1 mm acceptance bound')
    ax.set_xlabel('time [s]')
    ax.set_ylabel('max |a - a0| [um] (floor 1e-6)')
    ax.set_title('Held by gravity_forces (eq. 13), damping and friction off')
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / 'hold.png', dpi=110)
    plt.close(fig)
    print(f'wrote {out / "fall.png"} and {out / "hold.png"}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
