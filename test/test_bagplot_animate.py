"""plot --animate: a GIF of the robot moving, from a bag (no ROS needed: rosbags writes it)."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from spm_control import kinematics as kin
from spm_control.tools import bagplot

ROOT = Path(__file__).resolve().parents[1]
PHI_D = np.radians([-15.0, -15.0, -15.0])


def write_small_bag(path: Path, n: int = 60, dt: float = 0.01) -> None:
    """joint_states along a quintic from home to set point A, controller_state, reference."""
    rosbag2 = pytest.importorskip('rosbags.rosbag2')
    from rosbags.typesys import Stores, get_typestore
    from spm_control.trajectory import Segment
    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    seg = Segment(t0=0.1, duration=0.3, start=(0, 0, 0), goal=tuple(PHI_D), profile='quintic')
    fields = ['t', 'controller'] + [f'{k}_{i}' for k in ('a_d', 'phi_d', 'gravity')
                                    for i in (1, 2, 3)]
    writer = rosbag2.Writer(path, version=9, storage_plugin=rosbag2.StoragePlugin.MCAP)
    with writer:
        c_js = writer.add_connection('/joint_states', 'sensor_msgs/msg/JointState',
                                     typestore=store)
        c_cs = writer.add_connection('/controller_state', 'std_msgs/msg/Float64MultiArray',
                                     typestore=store)
        c_ref = writer.add_connection('/reference', 'std_msgs/msg/Float64MultiArray',
                                      typestore=store)
        dim = T['std_msgs/msg/MultiArrayDimension']
        layout = T['std_msgs/msg/MultiArrayLayout']
        writer.write(c_ref, 0, store.serialize_cdr(T['std_msgs/msg/Float64MultiArray'](
            layout=layout(dim=[], data_offset=0), data=seg.to_array()),
            'std_msgs/msg/Float64MultiArray'))
        for k in range(n):
            t = k * dt
            phi = seg.sample(t)[0]
            a = kin.ipk(phi)
            effort = np.array([184.0, -20.0, 5.0]) if 0.1 <= t < 0.15 else np.zeros(3)
            sec, nsec = divmod(int(round(t * 1e9)), 10**9)
            stamp = T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec)
            js = T['sensor_msgs/msg/JointState'](
                header=T['std_msgs/msg/Header'](stamp=stamp, frame_id=''),
                name=['a1', 'a2', 'a3'], position=a, velocity=np.zeros(3), effort=effort)
            writer.write(c_js, k * 10**7 + 1,
                         store.serialize_cdr(js, 'sensor_msgs/msg/JointState'))
            goal = PHI_D if t >= 0.1 else np.zeros(3)
            row = np.concatenate([[t, 2.0], kin.ipk(goal), goal, np.zeros(3)])
            cs = T['std_msgs/msg/Float64MultiArray'](
                layout=layout(dim=[dim(label=','.join(fields), size=len(fields),
                                       stride=len(fields))], data_offset=0), data=row)
            writer.write(c_cs, k * 10**7 + 2,
                         store.serialize_cdr(cs, 'std_msgs/msg/Float64MultiArray'))


@pytest.fixture(scope='module')
def small_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('anim') / 'bag'
    write_small_bag(path)
    return path


def test_frame_times_decimate_in_sim_time(small_bag):
    sig = bagplot.read_bag(small_bag)
    times = bagplot.frame_times(sig, fps=20.0)
    assert times[0] == sig.t[0] and times[-1] == sig.t[-1]
    assert len(times) == 12                            # 0.59 s at 20 frames per s of sim time
    assert len(bagplot.frame_times(sig, 20.0, max_frames=4)) == 4


def test_plot_animate_writes_a_gif_of_the_robot(small_bag, tmp_path):
    from PIL import Image
    out = tmp_path / 'plots'
    res = subprocess.run([sys.executable, '-m', 'spm_control.tools.bagplot', str(small_bag),
                          '--labels', 'A', '--animate', '--max-frames', '4', '--out', str(out)],
                         capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    gif = out / 'A.gif'
    assert f'animation: {gif}' in res.stderr and 'frame 4 / 4' in res.stderr
    with Image.open(gif) as im:
        assert im.format == 'GIF' and im.n_frames == 4
        w, h = im.size
        assert w >= 600 and h >= 250
        frames = []
        for k in (0, 3):
            im.seek(k)
            frames.append(np.asarray(im.convert('RGB'), dtype=float))
    left = slice(0, w // 2)                            # the 3D view: the robot moved
    assert np.abs(frames[0][:, left] - frames[1][:, left]).mean() > 0.5
    assert gif.stat().st_size < 1_500_000
    assert (out / 'A' / 'thrusts.png').exists()       # the usual figures as well


def test_animate_refuses_nonsense_options(small_bag, tmp_path):
    res = subprocess.run([sys.executable, '-m', 'spm_control.tools.bagplot', str(small_bag),
                          '--animate', '--fps', '0', '--out', str(tmp_path)],
                         capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert res.returncode == 2 and '--fps must be > 0' in res.stderr
