"""The environment's frame: the plane's parameters (frame O) as spm_environment on /tf_static,
and the plane drawn as a marker in that frame."""
import types

import numpy as np
import pytest

from spm_control import frames, visual
from spm_control.config import default_robot

#: planes in frame O: the default one before the tool, tilted ones, one along spm_base's x
TILT = np.array([0.2, -0.1, -1.0])
PLANES = [((0.0, 0.0, 0.12), (0.0, 0.0, -1.0)),
          ((0.01, -0.02, 0.1), tuple(TILT / np.linalg.norm(TILT))),
          ((0.0, 0.05, 0.0), (1.0, 0.0, 0.0))]


def _quat_rot(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@pytest.mark.parametrize('point, normal', PLANES)
def test_the_plane_frame_is_the_planes_parameters(point, normal):
    w = visual.view_frame()
    rot, origin = visual.plane_frame(point, normal)
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-15)
    assert np.linalg.det(rot) == pytest.approx(1.0, abs=1e-15)
    # its origin is the plane's point, its z the plane's normal: both turned into spm_base
    np.testing.assert_allclose(w @ origin, point, atol=1e-15)
    np.testing.assert_allclose(w @ rot[:, 2], normal, atol=1e-15)


@pytest.mark.parametrize('point, normal', PLANES)
def test_the_plane_marker_lies_in_the_plane(point, normal):
    env = types.SimpleNamespace(kind='plane', point=point, normal=normal)
    local, = visual.environment_parts(env, in_plane_frame=True)
    base, = visual.environment_parts(env)
    assert np.abs(local.points[:, 2]).max() == 0.0           # z = 0 in its frame
    rot, origin = visual.plane_frame(point, normal)
    np.testing.assert_allclose(local.points @ rot.T + origin, base.points, atol=1e-15)
    p_o = base.points @ visual.view_frame().T                  # back in frame O
    np.testing.assert_allclose((p_o - point) @ np.asarray(normal), 0.0, atol=1e-15)
    # centred under the tool tip at home, PLANE_SIZE on a side
    tip = visual.view_frame().T @ default_robot().tool.tip_home(
        default_robot().geometry.user_frame)
    centre = base.points[[0, 1, 2, 5]].mean(axis=0)
    np.testing.assert_allclose(np.cross(centre - tip, rot[:, 2]), 0.0, atol=1e-12)
    assert np.linalg.norm(local.points[1] - local.points[0]) == pytest.approx(visual.PLANE_SIZE)


def _transform(msg):
    t, q = msg.transform.translation, msg.transform.rotation
    return np.array([t.x, t.y, t.z]), _quat_rot([q.x, q.y, q.z, q.w])


def test_the_tf_publisher_latches_the_plane_frame_beside_the_fixed_joints():
    pytest.importorskip('rclpy')
    from test_frame_prefix import _Node
    from spm_control.nodes.tf_publisher import TfPublisher

    class _Writers(_Node):
        """Every publisher its own (two writers of /tf_static are two)."""

        def create_publisher(self, msg_class, topic, qos):
            pub = super().create_publisher(msg_class, f'{topic}#{len(self.pubs)}', qos)
            return pub
    node = _Writers()
    tf = TfPublisher(node, 'tf', prefix='left_')
    static = [p.sent for t, p in node.pubs.items() if t.startswith('/tf_static')]
    assert len(static) == 1 and len(static[0]) == 1            # the fixed frames, once
    fixed = static[0][0]
    (point, normal), other = PLANES[1], PLANES[0]
    assert tf.set_plane(point, normal) and not tf.set_plane(point, normal)   # once
    assert not tf.set_plane(point, (0.0, 0.0, 0.0)) and not tf.set_plane(
        (np.nan, 0.0, 0.0), normal)                       # no plane: nothing published
    static = [p.sent for t, p in node.pubs.items() if t.startswith('/tf_static')]
    assert len(static) == 2 and static[0] == [fixed] and len(static[1]) == 1
    plane, = static[1][0].transforms
    assert (plane.header.frame_id, plane.child_frame_id) == \
        ('left_' + frames.BASE, 'left_' + frames.ENVIRONMENT)
    xyz, rot = _transform(plane)
    w = visual.view_frame()
    np.testing.assert_allclose(w @ xyz, point, atol=1e-15)
    np.testing.assert_allclose(w @ rot[:, 2], normal, atol=1e-12)
    assert tf.set_plane(*other) and len(static[1]) == 2   # a plane set live: the frame moves
    xyz, _ = _transform(static[1][-1].transforms[0])
    np.testing.assert_allclose(w @ xyz, other[0], atol=1e-15)
    assert static[0] == [fixed]                           # the fixed frames not again
    # robot_state_publisher owns the robot's frames (joint_states mode): the plane alone
    node = _Node()
    TfPublisher(node, 'joint_states').set_plane(point, normal)
    assert [m.child_frame_id for m in node.pubs['/tf_static'].sent[-1].transforms] == \
        [frames.ENVIRONMENT]
    node = _Node()
    assert not TfPublisher(node, 'none').set_plane(point, normal) and not node.pubs


def test_the_visualizer_draws_the_plane_in_its_frame():
    rclpy = pytest.importorskip('rclpy')
    from spm_interfaces.msg import PlantStatus
    from visualization_msgs.msg import Marker
    from spm_control.nodes.visualizer_node import VisualizerNode
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = VisualizerNode(context=context)
        try:
            sent = []
            node._pub.publish = sent.append
            point, normal = PLANES[1]
            node.on_plant_status(PlantStatus(environment='plane', plane_point=point,
                                             plane_normal=normal))
            node._phi = np.zeros(3)
            node._stamp = Marker().header.stamp
            node.on_tick()
            env = [m for m in sent[-1].markers if m.ns == 'environment']
            assert len(env) == 1 and env[0].header.frame_id == frames.ENVIRONMENT
            assert {m.header.frame_id for m in sent[-1].markers if m.ns != 'environment'} == \
                {frames.BASE}
            pts = np.array([[p.x, p.y, p.z] for p in env[0].points])
            assert len(pts) == 6 and np.abs(pts[:, 2]).max() == 0.0
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
