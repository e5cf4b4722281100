"""TF on the running graph: a small TF listener (tf2_echo's lookup), the latched frames, bags."""

import numpy as np
import pytest

from spm_control import frames, kinematics as kin, urdf, visual
from spm_control.config import default_robot

pytestmark = [pytest.mark.ros, pytest.mark.slow]
#: a pose away from home (every frame moves), held by the plant's brakes
PHI = np.array([0.12, -0.07, 0.09])


class TfBuffer:
    """What tf2_ros's Buffer keeps, for this test: transforms by child frame and stamp."""

    def __init__(self):
        self.dynamic = {}                 # child -> {stamp ns: (parent, R, p)}
        self.static = {}                  # child -> (parent, R, p)

    @staticmethod
    def _entry(t):
        q = t.transform.rotation
        x, y, z, w = q.x, q.y, q.z, q.w
        r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        v = t.transform.translation
        return t.header.frame_id, r, np.array([v.x, v.y, v.z])

    def on_tf(self, msg):
        for t in msg.transforms:
            stamp = t.header.stamp.sec * 1_000_000_000 + t.header.stamp.nanosec
            self.dynamic.setdefault(t.child_frame_id, {})[stamp] = self._entry(t)

    def on_tf_static(self, msg):
        for t in msg.transforms:
            self.static[t.child_frame_id] = self._entry(t)

    def stamps(self, frame):
        return set(self.dynamic.get(frame, {}))

    def lookup(self, target, source, stamp):
        """(R, p) of ``source`` in ``target`` at ``stamp`` [ns]: target must be an ancestor."""
        r, p, frame = np.eye(3), np.zeros(3), source
        while frame != target:
            if frame in self.static:
                parent, r_f, p_f = self.static[frame]
            else:
                parent, r_f, p_f = self.dynamic[frame][stamp]     # exact stamp or KeyError
            r, p, frame = r_f @ r, r_f @ p + p_f, parent
        return r, p


def _subscribe(ros_node, buffer, states):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from tf2_msgs.msg import TFMessage
    listener = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)   # tf2_ros's
    static = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
    description = []
    ros_node.create_subscription(TFMessage, '/tf', buffer.on_tf, listener)
    ros_node.create_subscription(TFMessage, '/tf_static', buffer.on_tf_static, static)
    ros_node.create_subscription(String, 'robot_description',
                                 lambda m: description.append(m.data), static)
    ros_node.create_subscription(
        JointState, 'joint_states',
        lambda m: states.__setitem__(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec,
                                     np.array(m.position)), QoSProfile(depth=1000))
    return description


def _start(start_node, composed, extra=()):
    a0 = kin.ipk(PHI)
    plant = ['-p', 'initial_strokes:=[' + ','.join(repr(float(v)) for v in a0) + ']']
    if composed:
        return [start_node('graph', ['--nodes', 'plant,kinematics', '--ros-args', *plant,
                                     *extra])]
    return [start_node('kinematics', ['--ros-args', *extra]),
            start_node('plant', ['--ros-args', *plant])]


@pytest.mark.parametrize('composed', [True, False], ids=['composed', 'by_hand'])
def test_lookup_base_to_tool_at_a_state_stamp_is_the_kinematics(start_node, ros_node,
                                                                composed):
    buffer, states = TfBuffer(), {}
    description = _subscribe(ros_node, buffer, states)
    procs = _start(start_node, composed)

    def matched():
        return buffer.stamps(frames.PLATFORM) & set(states) and frames.TOOL in buffer.static \
            and description
    assert ros_node.spin_until(matched, 60.0), [p.log()[-1500:] for p in procs]
    topics = {name for name, _ in ros_node.get_topic_names_and_types()}
    assert {'/tf', '/tf_static', '/robot_description'} <= topics, topics
    assert description[-1] == urdf.urdf_text()
    robot = default_robot()
    g = robot.geometry
    w = visual.view_frame(g)
    for stamp in sorted(buffer.stamps(frames.PLATFORM) & set(states))[:20]:
        # the kinematics of the state of that stamp: DPK of its strokes, eq. (8), the sensor
        rot = kin.base_rotation(kin.dpk(states[stamp], hint=PHI), g)
        r, p = buffer.lookup(frames.BASE, frames.TOOL, stamp)
        want_r = w.T @ rot @ robot.tool.sensor_axes(g.user_frame)
        want_p = (rot @ robot.tool.flange_home(g.user_frame)) @ w
        assert np.abs(r - want_r).max() <= 1e-9 and np.abs(p - want_p).max() <= 1e-9
        _, tip = buffer.lookup(frames.BASE, frames.TIP, stamp)
        assert np.abs(tip - (rot @ robot.tool.tip_home(g.user_frame)) @ w).max() <= 1e-9
        for i in frames.LEGS:               # every leg body of the state, where it is
            pose = visual.robot_pose(kin.dpk(states[stamp], hint=PHI), g)
            _, knee = buffer.lookup(frames.BASE, frames.leg_links(i)[2], stamp)
            assert np.abs(knee - pose.knee[i - 1]).max() <= 1e-9


def test_joint_states_mode_leaves_tf_to_a_robot_state_publisher(start_node, ros_node):
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState
    got = []
    ros_node.create_subscription(JointState, 'tf_joint_states', got.append, QoSProfile(depth=10))
    procs = _start(start_node, True, ['-p', 'tf_publish:=joint_states'])
    assert ros_node.spin_until(lambda: got, 60.0), procs[0].log()[-1500:]
    moving = [j.name for j in frames.joints() if j.kind != 'fixed']
    assert list(got[-1].name) == moving
    values = frames.joint_values(kin.dpk(kin.ipk(PHI), hint=PHI))
    assert np.abs(np.array(got[-1].position) - [values[n] for n in moving]).max() < 1e-9
    assert not ros_node.get_publishers_info_by_topic('/tf')      # one owner of each frame
    # /tf_static: the plane's frame alone (robot_state_publisher's URDF has no plane)
    from spm_control.interface import TF_STATIC
    from spm_control.nodes.qos import profile
    from tf2_msgs.msg import TFMessage
    static = []
    ros_node.create_subscription(TFMessage, '/tf_static', static.append, profile(TF_STATIC))
    assert ros_node.spin_until(lambda: static, 30.0), 'no plane frame on /tf_static'
    assert {t.child_frame_id for m in static for t in m.transforms} == {frames.ENVIRONMENT}


def test_a_late_recorder_gets_the_latched_frames_and_plot_reads_the_bag(
        start_node, ros_node, tmp_path):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from spm_interfaces.msg import RecorderStatus

    from spm_control.nodes.messages import recorder_fields
    from spm_control.tools import bagplot
    buffer, states = TfBuffer(), {}
    _subscribe(ros_node, buffer, states)
    _start(start_node, True)
    assert ros_node.spin_until(lambda: frames.TOOL in buffer.static
                               and len(buffer.stamps(frames.PLATFORM)) > 5, 60.0)
    bag = tmp_path / 'bag'                   # started after /tf_static was sent
    rec = start_node('record', ['--ros-args', '-p', f'output:={bag}'])
    counts = {}
    ros_node.create_subscription(
        RecorderStatus, 'recorder_status',
        lambda m: counts.update(recorder_fields(m)['counts']),
        QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert ros_node.spin_until(lambda: counts.get('/tf_static', 0) >= 2
                               and counts.get('/robot_description', 0) >= 1
                               and counts.get('/tf', 0) >= 20
                               and counts.get('/joint_states', 0) >= 20, 60.0), \
        (counts, rec.log()[-1500:])
    assert rec.stop() == 0
    sig = bagplot.read_bag(bag)
    # one latched message per writer: the fixed frames, the plane's frame (spm_environment)
    assert sig.counts['/tf_static'] == 2 and sig.counts['/tf'] >= 20
    assert len(sig.a) >= 20
