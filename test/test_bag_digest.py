"""case_study.bag_digest: what a deterministic lockstep run must repeat, and only that."""
from pathlib import Path

import numpy as np
import pytest

from spm_control.tools.case_study import bag_digest

rosbag2 = pytest.importorskip('rosbags.rosbag2')


def _bag(path: Path, frames_order, positions) -> Path:
    """/tf_static from two latched writers in the order given, joint_states in order."""
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    stamp = T['builtin_interfaces/msg/Time'](sec=0, nanosec=0)
    header = T['std_msgs/msg/Header']

    def tf(child, z):
        return T['tf2_msgs/msg/TFMessage'](transforms=[T['geometry_msgs/msg/TransformStamped'](
            header=header(stamp=stamp, frame_id='spm_base'), child_frame_id=child,
            transform=T['geometry_msgs/msg/Transform'](
                translation=T['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=z),
                rotation=T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)))])
    frames = {'spm_leg1_slider': tf('spm_leg1_slider', 0.1),
              'spm_environment': tf('spm_environment', 0.7)}
    with rosbag2.Writer(path, version=9, storage_plugin=rosbag2.StoragePlugin.MCAP) as w:
        c_tf = w.add_connection('/tf_static', 'tf2_msgs/msg/TFMessage', typestore=store)
        c_js = w.add_connection('/joint_states', 'sensor_msgs/msg/JointState', typestore=store)
        for k, name in enumerate(frames_order):
            w.write(c_tf, k + 1, store.serialize_cdr(frames[name], 'tf2_msgs/msg/TFMessage'))
        for k, a in enumerate(positions):
            js = T['sensor_msgs/msg/JointState'](
                header=header(stamp=T['builtin_interfaces/msg/Time'](sec=0, nanosec=k * 10**6),
                              frame_id=''),
                name=['a1', 'a2', 'a3'], position=np.array([a, 0.5, 0.5]), velocity=np.zeros(3),
                effort=np.zeros(3))
            w.write(c_js, 10 + k, store.serialize_cdr(js, 'sensor_msgs/msg/JointState'))
    return path


def test_the_latched_frames_of_two_writers_are_a_set_the_states_a_sequence(tmp_path):
    ref = bag_digest(_bag(tmp_path / 'a', ['spm_leg1_slider', 'spm_environment'], [0.4, 0.5]))
    swapped = bag_digest(_bag(tmp_path / 'b', ['spm_environment', 'spm_leg1_slider'],
                              [0.4, 0.5]))
    assert swapped == ref                 # the discovery's order of two writers is no change
    assert ref['/tf_static']['count'] == 2
    other = bag_digest(_bag(tmp_path / 'c', ['spm_leg1_slider', 'spm_environment'], [0.5, 0.4]))
    assert other['/joint_states'] != ref['/joint_states']   # the states' order is the run
    assert other['/tf_static'] == ref['/tf_static']
