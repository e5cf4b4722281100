"""Signals, metrics and the paper's figures from a rosbag2 bag of the graph (no ROS needed).

Works on the bags of ``spm_recorder`` and of ``ros2 bag record`` alike (rosbags reads both
storage plugins).  Time is sim time taken from the messages (joint_states stamps,
controller_state's ``t``), never the receive time, so realtime and lockstep bags plot alike.

Usage: ``plot BAG [BAG ...] --out DIR [--step-time 0.5] [--labels C1 C2 C3] [--animate]``

A bag with ``tool_wrench`` and a set force (``controller_state``'s ``contact_force_setpoint``,
the one the controller applied) also gives case C's contact metrics per press (each set force
> 0, until the next change) and ``DIR/<label>/contact_force.png``.

``--animate`` also writes ``DIR/<label>.gif`` per bag (and ``.mp4`` where ``ffmpeg`` is on
PATH): the robot moving in 3D (the drawing of :mod:`spm_control.visual`, frame ``spm_base``,
z up), beside its orientation and thrust traces with a moving time cursor; with the plane of
the bag's ``plant_status`` and the force that its ``tool_wrench`` (when recorded) reads.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import shutil
import sys
import time
import types
from pathlib import Path

import numpy as np

from spm_control import kinematics as kin
from spm_control import visual
from spm_control.config import default_robot
from spm_control.metrics import contact_metrics, step_metrics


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
    step_times: list = dataclasses.field(default_factory=list)   # [s], one per set point
    wrench: np.ndarray | None = None   # tool_wrench at the joint_states stamps (n, 6), NaN
    #                                    where none [N, N m], frame spm_tool
    environment: object | None = None    # the last plant_status's plane (kind, point, normal)
    set_forces: list = dataclasses.field(default_factory=list)   # (sim time [s], set force
    #                                    [N]) at each change of the one the controller applied
    max_contact_force: float | None = None   # the controller's guard [N] (controller_status)

    def phi_d(self, until: float = math.inf) -> np.ndarray:
        """Return the set point in force at the last controller_state before ``until`` [rad]."""
        k = max(int(np.searchsorted(self.state['t'], until, side='left')) - 1, 0)
        return np.array([self.state[f'phi_d_{i}'][k] for i in (1, 2, 3)])

    def metrics(self, step_time: float | None = None) -> dict:
        """step_metrics of the first step (or of the one at ``step_time``), plus counts."""
        return self.step_metrics([step_time] if step_time is not None else None)[0]

    def step_metrics(self, times=None) -> list[dict]:
        """step_metrics of every step of the bag (or at ``times`` [s]), each up to the next.

        ValueError when the bag holds no step and no time is given: none is invented.
        """
        times = self.step_times if times is None else list(times)
        if not times:
            raise ValueError(f'{self.name}: the bag holds no set point (no reference '
                             'segment); give the step time (--step-time) to measure one')
        out = []
        for k, st in enumerate(times):
            end = times[k + 1] if k + 1 < len(times) else math.inf
            win = self.t < end
            m = step_metrics(self.t[win], self.phi[win], self.phi_d(end), self.effort[win], st)
            m['step_time'] = st
            m['samples'] = int(self.t.size)
            m['final_error_deg'] = math.degrees(m['final_error'])
            out.append(m)
        return out

    def contact_metrics(self, f_d: float, press_time: float, release_time: float,
                        max_contact_force: float, normal=None) -> dict:
        """Case C's contact metrics (spm_control.metrics.contact_metrics) from tool_wrench.

        The force along the plane's normal n (base frame; robot.yaml's plane by default) is
        n . (R(phi) S_0 F_sensor), phi the DPK of the recorded strokes.
        """
        f_n, f_abs = self.contact_forces(normal)
        return contact_metrics(self.t, f_n, f_abs, f_d, press_time, release_time,
                               max_contact_force)

    def contact_forces(self, normal=None):
        """(F_n along the plane's normal, |F|) [N] at the joint_states stamps, from tool_wrench.

        NaN where the bag holds no reading for a state (a gap, not a zero force).  The normal
        is the bag's plane (plant_status) when it has one, else robot.yaml's.
        """
        from spm_control.controllers import tool_geometry
        tool = tool_geometry()
        if normal is None:
            normal = self.environment.normal if self.environment else tool['normal']
        n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
        f_s = self.wrench[:, :3] if self.wrench is not None \
            else np.zeros((len(self.t), 3))
        f_n = np.array([n @ (kin.base_rotation(p) @ (tool['sensor'] @ f)) if np.all(
            np.isfinite(p)) else math.nan for p, f in zip(self.phi, f_s)])
        return f_n, np.linalg.norm(f_s, axis=1)

    def presses(self) -> list[tuple[float, float, float]]:
        """Return (set force [N], from [s], until [s]) of every press of the bag.

        A press: each set force > 0 the controller applied, until the next change (or the end
        of the bag).
        """
        end = float(self.t[-1]) + 1e-9
        out = []
        for k, (t0, f) in enumerate(self.set_forces):
            until = self.set_forces[k + 1][0] if k + 1 < len(self.set_forces) else end
            if f > 0.0 and until > t0:
                out.append((float(f), float(t0), float(until)))
        return out

    def press_metrics(self, max_contact_force: float | None = None) -> list[dict]:
        """Case C's contact metrics (:meth:`contact_metrics`) of every press of the bag."""
        if max_contact_force is None:
            max_contact_force = self.max_contact_force
        if max_contact_force is None:
            from spm_control.nodes.parameters import defaults
            max_contact_force = float(defaults('spm_controller')['max_contact_force'])
        out = []
        for f_d, t0, t1 in self.presses():
            m = self.contact_metrics(f_d, t0, t1, max_contact_force)
            out.append(dict(m, force_setpoint=f_d, press_time=t0, release_time=t1))
        return out


def read_bag(path) -> BagSignals:
    """Read joint_states, controller_state, reference and tool_wrench from a bag directory."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    js, cs, segs, counts, labels, wr, env = [], [], [], {}, None, {}, None
    set_topic, max_force = [], None          # contact_force_setpoint as recorded [ns], value
    starts: dict[int, float] = {}            # reference seq -> t0 the controller followed
    received = []                            # (recorded [ns], sim time [s]) of joint_states
    seg_received = []                        # recorded [ns] of each reference segment
    with Reader(Path(path)) as reader:
        for conn, recorded, raw in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic.endswith('joint_states'):
                m = store.deserialize_cdr(raw, conn.msgtype)
                t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
                js.append(np.concatenate([[t], m.position, m.effort]))
                received.append((recorded, t))
            elif conn.topic.endswith('controller_state'):
                m = store.deserialize_cdr(raw, conn.msgtype)
                labels = m.layout.dim[0].label.split(',')
                cs.append(np.asarray(m.data))
            elif conn.topic.endswith('/reference'):
                segs.append(np.asarray(store.deserialize_cdr(raw, conn.msgtype).data))
                seg_received.append(recorded)
            elif conn.topic.endswith('controller_status'):
                status = json.loads(store.deserialize_cdr(raw, conn.msgtype).data)
                if status.get('reference_t0', -1.0) >= 0 and status.get('reference_seq'):
                    starts.setdefault(int(status['reference_seq']), status['reference_t0'])
                max_force = status.get('max_contact_force', max_force)
            elif conn.topic.endswith('contact_force_setpoint'):
                set_topic.append((recorded, store.deserialize_cdr(raw, conn.msgtype).data))
            elif conn.topic.endswith('tool_wrench'):
                m = store.deserialize_cdr(raw, conn.msgtype)
                f, q = m.wrench.force, m.wrench.torque
                wr[m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec] = \
                    (f.x, f.y, f.z, q.x, q.y, q.z)
            elif conn.topic.endswith('plant_status'):
                env = _environment_of(store.deserialize_cdr(raw, conn.msgtype).data) or env
    if not js:
        raise ValueError(f'{path}: no joint_states in the bag')
    js = np.array(js)
    order = np.argsort(js[:, 0], kind='stable')
    js = js[order]
    keep = np.concatenate([[True], np.diff(js[:, 0]) > 0])      # re-sent states once
    js = js[keep]
    wrench = None
    if wr:
        wrench = np.full((len(js), 6), np.nan)
        for k, t in enumerate(js[:, 0]):
            sec = int(t)
            key = sec * 1_000_000_000 + int(round((t - sec) * 1e9))
            if key in wr:
                wrench[k] = wr[key]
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
                      phi=phi, state=state, segments=segs, counts=counts, wrench=wrench,
                      environment=env,
                      step_times=_step_times(segs, seg_received, starts, received),
                      set_forces=_set_forces(state, set_topic, received),
                      max_contact_force=max_force)


def _set_forces(state: dict, set_topic: list, received: list) -> list[tuple[float, float]]:
    """(sim time [s], set force [N]) at each change of the contact force set point.

    What the controller applied, from its own echo (controller_state's
    ``contact_force_setpoint``); in a bag without it, the values recorded on
    ``contact_force_setpoint`` at the sim time of the last state recorded before each
    (values the controller may have refused included).
    """
    if 'contact_force_setpoint' in state:
        pairs = zip(state['t'], state['contact_force_setpoint'])
    else:
        rec = np.array([r for r, _ in received], dtype=np.int64)
        sim = [t for _, t in received]
        pairs = [(sim[max(int(np.searchsorted(rec, when, side='right')) - 1, 0)], value)
                 for when, value in sorted(set_topic) if math.isfinite(value) and value >= 0]
    out = []
    for t, f in pairs:
        if not out or f != out[-1][1]:
            out.append((float(t), float(f)))
    return out


def _step_times(segs, seg_received, starts, received) -> list[float]:
    """Sim time [s] at which each set point of the bag starts, in order, once per seq.

    A segment's own t0 when it has one (>= 0); for one that starts "on receipt" (t0 < 0, e.g.
    from ``ros2 topic pub /setpoint``) the t0 the controller followed (controller_status
    ``reference_t0``) or, in a bag without it, the sim time of the last state recorded before
    the segment was.
    """
    out, seen = [], set()
    rec = np.array([r for r, _ in received], dtype=np.int64)
    sim = np.array([t for _, t in received])
    for seg, when in zip(segs, seg_received):
        seq = int(seg[0])
        if seq in seen:
            continue                          # a re-send (latched reference) of the same one
        seen.add(seq)
        if seg[1] >= 0:
            out.append(float(seg[1]))
        elif seq in starts:
            out.append(float(starts[seq]))
        elif rec.size:
            k = int(np.searchsorted(rec, when, side='right')) - 1
            out.append(float(sim[max(k, 0)]))
    return sorted(out)


def _environment_of(text: str):
    """Return the plane of a plant_status (JSON) as kind, point, normal; None when none."""
    try:
        st = json.loads(text)
        if st.get('environment') != 'plane':
            return None
        return types.SimpleNamespace(kind='plane', point=tuple(st['plane_point']),
                                     normal=tuple(st['plane_normal']))
    except (ValueError, KeyError, TypeError, AttributeError):
        return None


def _contact_force_at(sig: BagSignals, k: int):
    """Force on the tip [N, base frame] that the bag's tool_wrench reads at sample k, or None."""
    tool = default_robot().tool
    if sig.wrench is None or tool is None or not np.all(np.isfinite(sig.phi[k])) \
            or not np.all(np.isfinite(sig.wrench[k, :3])):
        return None
    axes = tool.sensor_axes(default_robot().geometry.user_frame)
    return kin.base_rotation(sig.phi[k]) @ axes @ sig.wrench[k, :3]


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
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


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


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """Markdown table of ``rows`` (lists of cells) under ``header``."""
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    return '\n'.join(lines + ['| ' + ' | '.join(r) + ' |' for r in rows]) + '\n'


def metric_cells(m: dict, keys) -> list[str]:
    """Return the cells of metrics ``m`` at ``keys``: floats to 4 significant digits."""
    return [f'{m[k]:.4g}' if isinstance(m[k], float) else str(m[k]) for k in keys]


#: the contact metrics of a press, as plot prints them
PRESS_KEYS = ('force_setpoint', 'press_time', 'release_time', 'contact_force_overshoot',
              'contact_settling_time', 'contact_force_error', 'contact_losses',
              'peak_contact_force')


def press_table(presses: dict) -> str:
    """Markdown table of the contact metrics of {label: press metrics}, one row per press."""
    return markdown_table(['press', 'set force [N]', 'from [s]', 'until [s]', 'overshoot',
                           'settling [s]', 'force error', 'losses', 'peak [N]'],
                          [[label] + metric_cells(m, PRESS_KEYS) for label, m in
                           presses.items()])


def metrics_table(metrics: dict) -> str:
    """Markdown table of {label: metrics}."""
    head = ('| run | settling time [s] | overshoot [%] | peak force [N] | final error [deg] '
            '| impulse 0.1 s [N s] |\n|---|---|---|---|---|---|\n')
    rows = [f"| {k} | {m['settling_time']:.3f} | {100 * m['overshoot']:.1f} | "
            f"{m['peak_force']:.1f} | {math.degrees(m['final_error']):.3f} | "
            f"{m['early_impulse']:.1f} |" for k, m in metrics.items()]
    return head + '\n'.join(rows) + '\n'


# ---------------------------------------------------------------------------------------
# animation
# ---------------------------------------------------------------------------------------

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


def _progress_line(label: str):
    """Return a callback printing ``label: frame k / n, elapsed`` on stderr (one line)."""
    t0 = time.monotonic()

    def show(k, n):
        if k == n or k % 10 == 0:
            end = '\n' if k == n else ''
            print(f'\r  animating {label}: frame {k} / {n}, {time.monotonic() - t0:.1f} s',
                  end=end, file=sys.stderr, flush=True)
    return show


def main(argv=None) -> int:
    """Entry point of ``plot``: figures and metrics of any bag(s)."""
    ap = argparse.ArgumentParser(prog='plot', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('bags', nargs='+', help='bag directories')
    ap.add_argument('--out', default='plots')
    ap.add_argument('--labels', nargs='*', help='one label per bag (default: directory names)')
    ap.add_argument('--step-time', type=float, default=None,
                    help='time of the step [s] (default: every set point of the bag, at the '
                         'sim time it started)')
    ap.add_argument('--animate', action='store_true',
                    help='also write OUT/<label>.gif (and .mp4 with ffmpeg): the robot in 3D')
    ap.add_argument('--fps', type=float, default=20.0,
                    help='animation frames per second of sim time (default 20)')
    ap.add_argument('--max-frames', type=int, default=None,
                    help='at most this many animation frames (spread over the run)')
    ns = ap.parse_args(argv)
    if ns.fps <= 0 or (ns.max_frames is not None and ns.max_frames < 1):
        ap.error(f'--fps must be > 0 and --max-frames >= 1, got {ns.fps}, {ns.max_frames}')
    labels = ns.labels or [Path(b).parent.name if Path(b).name == 'bag' else Path(b).name
                           for b in ns.bags]
    if len(labels) != len(ns.bags):
        ap.error('give one label per bag')
    out = Path(ns.out)
    runs, metrics = {}, {}
    rows, presses = {}, {}
    for label, bag in zip(labels, ns.bags):
        sig = read_bag(bag)
        runs[label] = sig
        try:
            steps = sig.step_metrics([ns.step_time] if ns.step_time is not None else None)
        except ValueError as exc:
            print(f'plot: {exc}', file=sys.stderr)
            steps = []
        if steps:
            metrics[label] = dict(steps[0], steps=steps)
        else:
            metrics[label] = {'steps': []}
        for k, m in enumerate(steps):
            rows[label if len(steps) == 1 else f'{label} step {k + 1}'] = m
        plot_run(sig, out / label, label)
        if sig.wrench is not None and sig.presses():        # a contact bag: case C's metrics
            metrics[label]['presses'] = sig.press_metrics()
            for k, m in enumerate(metrics[label]['presses']):
                presses[f'{label} press {k + 1}'] = m
            plot_contact(sig, out / label / 'contact_force.png', None,
                         metrics[label]['presses'][0]['max_contact_force'], label)
        if ns.animate:
            for path in animate_run(sig, out / label, label, ns.fps, ns.max_frames,
                                    progress=_progress_line(label)):
                print(f'animation: {path}', file=sys.stderr)
    if len(runs) > 1:
        plot_comparison(runs, out)
    (out / 'metrics.json').write_text(json.dumps(metrics, indent=2))
    print(metrics_table(rows), end='')
    if presses:
        print(press_table(presses), end='')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
