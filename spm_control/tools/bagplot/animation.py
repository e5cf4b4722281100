"""The robot moving in 3D beside its traces: a GIF (and an MP4 with ffmpeg) of one bag.

The drawing of :mod:`spm_control.visual` (frame ``spm_base``, z up), beside the orientation
and thrust traces with a moving time cursor; with the plane of the bag's ``plant_status`` and
the force that its ``tool_wrench`` (when recorded) reads.
"""
from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np

from spm_control import kinematics as kin
from spm_control import visual
from spm_control.config import default_robot

from .bag import BagSignals


def _contact_force_at(sig: BagSignals, k: int):
    """Force on the tip [N, base frame] that the bag's tool_wrench reads at sample k, or None."""
    tool = default_robot().tool
    if sig.wrench is None or tool is None or not np.all(np.isfinite(sig.phi[k])) \
            or not np.all(np.isfinite(sig.wrench[k, :3])):
        return None
    axes = tool.sensor_axes(default_robot().geometry.user_frame)
    return kin.base_rotation(sig.phi[k]) @ axes @ sig.wrench[k, :3]


def frame_times(sig: BagSignals, fps: float, max_frames: int | None = None) -> np.ndarray:
    """Sim times [s] of the frames: ``fps`` per second of sim time, at most ``max_frames``."""
    n = int(math.floor((sig.t[-1] - sig.t[0]) * fps)) + 1
    if max_frames is not None:
        n = max(1, min(n, int(max_frames)))
    return np.linspace(sig.t[0], sig.t[-1], n) if n > 1 else sig.t[:1].copy()


def _setpoint_at(sig: BagSignals, t: float):
    """Set point phi_d [rad] in force at t (controller_state), or None before it is known."""
    st = sig.state
    if not st or st['t'][0] > t:
        return None
    k = int(np.searchsorted(st['t'], t, side='right')) - 1
    return np.array([st[f'phi_d_{i}'][k] for i in (1, 2, 3)])


class _RobotArtists:
    """Matplotlib artists for the parts of :func:`spm_control.visual.scene`, updated in place."""

    LINE_PT = 250.0          # points of line width per metre of Part.size
    MARK_PT = 2500.0         # marker area [pt^2] per metre of Part.size

    def __init__(self, ax):
        self.ax = ax
        self.artists = {}

    def _create(self, part):
        from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection
        ax, pts = self.ax, part.world_points()
        if part.kind == 'lines':
            art = Line3DCollection(pts.reshape(-1, 2, 3),
                                   linewidths=max(0.6, part.size * self.LINE_PT))
            ax.add_collection3d(art, autolim=False)
        elif part.kind == 'triangles':
            art = Poly3DCollection(pts.reshape(-1, 3, 3), edgecolors='k', linewidths=0.4)
            ax.add_collection3d(art, autolim=False)
        elif part.kind in ('spheres', 'cubes'):
            art = ax.scatter([], [], [], marker='o' if part.kind == 'spheres' else 's',
                             s=part.size * self.MARK_PT, depthshade=False)
        else:
            art = ax.text2D(0.04, 0.02, '', transform=ax.transAxes, fontsize=6.5)
        self.artists[part.ns] = art
        return art

    def update(self, parts) -> None:
        """Move every artist to its part; hide the artists whose part is absent."""
        seen = set()
        for part in parts:
            art = self.artists.get(part.ns) or self._create(part)
            seen.add(part.ns)
            art.set_visible(True)
            pts = part.world_points()
            if part.kind == 'lines':
                art.set_segments(pts.reshape(-1, 2, 3))
                art.set_color(part.colours[::2])
            elif part.kind == 'triangles':
                art.set_verts(pts.reshape(-1, 3, 3))
                art.set_facecolor(part.colours[::3])
            elif part.kind in ('spheres', 'cubes'):
                art._offsets3d = (pts[:, 0], pts[:, 1], pts[:, 2])
                art.set_facecolor(part.colours)
                art.set_edgecolor('k')
            else:
                art.set_text(part.text)
        for ns, art in self.artists.items():
            if ns not in seen:
                art.set_visible(False)


def animate_run(sig: BagSignals, out: Path, label: str = '', fps: float = 20.0,
                max_frames: int | None = None, force_limit: float | None = None,
                dpi: int = 90, progress=None) -> list[Path]:
    """Write ``out.gif`` (and ``out.mp4`` with ffmpeg on PATH): the robot beside its traces.

    ``fps`` frames per second of sim time (also the playback rate: the animation plays in
    sim time); ``force_limit`` [N] for the saturation colours (default: config/robot.yaml).
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib import animation
    limit = default_robot().motors.force_limit if force_limit is None else force_limit
    times = frame_times(sig, fps, max_frames)
    idx = np.clip(np.searchsorted(sig.t, times, side='right') - 1, 0, sig.t.size - 1)
    fig = plt.figure(figsize=(8.0, 3.6))
    ax3 = fig.add_axes([-0.04, 0.02, 0.56, 0.98], projection='3d')
    ax3.set(xlim=(-0.4, 0.4), ylim=(-0.4, 0.4), zlim=(-0.36, 0.28))   # the tool tip: 0.25
    ax3.set_box_aspect((1.0, 1.0, 0.75), zoom=1.15)
    ax3.view_init(elev=14, azim=-62)
    ax3.set_axis_off()
    ax3.text2D(0.5, 0.95, label, transform=ax3.transAxes, ha='center', fontsize=9)
    ax_phi = fig.add_axes([0.56, 0.56, 0.42, 0.38])
    ax_f = fig.add_axes([0.56, 0.12, 0.42, 0.38], sharex=ax_phi)
    for i, n in enumerate('xyz'):
        ax_phi.plot(sig.t, np.degrees(sig.phi[:, i]), color=f'C{i}', lw=1, label=f'phi_{n}')
        if sig.state:
            ax_phi.plot(sig.state['t'], np.degrees(sig.state[f'phi_d_{i + 1}']), '--',
                        color=f'C{i}', lw=0.7)
        ax_f.plot(sig.t, sig.effort[:, i], color=f'C{i}', lw=1, label=f'F_t{i + 1}')
    ax_phi.set_ylabel('phi [deg]', fontsize=7)
    ax_f.set(xlabel='sim time [s]')
    ax_f.set_ylabel('thrust [N]', fontsize=7)
    for ax in (ax_phi, ax_f):
        ax.tick_params(labelsize=6)
        ax.legend(fontsize=5, loc='lower right', ncol=3)
        ax.xaxis.label.set_size(7)
    plt.setp(ax_phi.get_xticklabels(), visible=False)
    cursors = [ax.axvline(times[0], color='k', lw=0.8) for ax in (ax_phi, ax_f)]
    robot = _RobotArtists(ax3)

    def draw(k):
        j = idx[k]
        if np.all(np.isfinite(sig.phi[j])):
            robot.update(visual.scene(sig.phi[j], sig.effort[j], limit,
                                      _setpoint_at(sig, times[k]),
                                      environment=sig.environment,
                                      contact_force=_contact_force_at(sig, j)))
        for c in cursors:
            c.set_xdata([times[k], times[k]])
        if progress:
            progress(k + 1, len(times))
        return []

    out.parent.mkdir(parents=True, exist_ok=True)
    anim = animation.FuncAnimation(fig, draw, frames=len(times), blit=False)
    files = [out.parent / f'{out.name}.gif']
    anim.save(files[0], writer=animation.PillowWriter(fps=fps), dpi=dpi)
    if shutil.which('ffmpeg'):
        files.append(out.parent / f'{out.name}.mp4')
        anim.save(files[1], writer=animation.FFMpegWriter(fps=fps, bitrate=900), dpi=100)
    plt.close(fig)
    return files
