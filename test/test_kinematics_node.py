"""spm_kinematics over DDS: IPK / DPK requests, refusals, orientation from joint_states."""
import math

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from geometry_msgs.msg import Vector3  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from spm_control import kinematics as kin  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]   # node processes

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def _kin_graph(start_node, ros_node):
    """The kinematics node, its answers collected, publishers of requests and states."""
    proc = start_node('kinematics')
    got = {'ipk': [], 'dpk': [], 'orientation': []}
    ros_node.create_subscription(Float64MultiArray, 'ipk_response',
                                 lambda m: got['ipk'].append(m), RELIABLE)
    ros_node.create_subscription(Float64MultiArray, 'dpk_response',
                                 lambda m: got['dpk'].append(m), RELIABLE)
    ros_node.create_subscription(Vector3, 'orientation',
                                 lambda m: got['orientation'].append(m), RELIABLE)
    pubs = {
        'ipk': ros_node.create_publisher(Vector3, 'ipk_request', RELIABLE),
        'dpk': ros_node.create_publisher(Float64MultiArray, 'dpk_request', RELIABLE),
        'js': ros_node.create_publisher(JointState, 'joint_states', 10),
    }
    assert ros_node.spin_until(lambda: pubs['ipk'].get_subscription_count() > 0
                               and pubs['dpk'].get_subscription_count() > 0, 15.0), proc.log()
    return proc, pubs, got


def _request(ros_node, pub, msg, box, timeout=5.0):
    n = len(box)
    pub.publish(msg)
    assert ros_node.spin_until(lambda: len(box) > n, timeout), 'no response'
    return box[-1]


class TestOneNode:
    """IPK, DPK, refusals and orientation from one kinematics node."""

    def test_ipk_and_dpk_requests(self, class_nodes):
        ros_node = class_nodes.ros_node
        proc, pubs, got = class_nodes(_kin_graph)
        phi = np.radians([-15.0, -15.0, -15.0])
        resp = _request(ros_node, pubs['ipk'], Vector3(x=phi[0], y=phi[1], z=phi[2]), got['ipk'])
        np.testing.assert_allclose(np.array(resp.data) * 1e3, [516.4, 430.6, 445.6], atol=0.1)

        resp = _request(ros_node, pubs['dpk'], Float64MultiArray(data=list(resp.data)), got['dpk'])
        dims = [(d.label, d.size) for d in resp.layout.dim]
        assert dims[1] == ('phi', 3) and dims[0][1] == 8, dims
        assert dims[0][0] == 'solutions(1 feasible)'
        sols = np.array(resp.data).reshape(-1, 3)
        np.testing.assert_allclose(sols[0], phi, atol=1e-9)

    def test_bad_requests_get_empty_response_and_node_survives(self, class_nodes):
        ros_node = class_nodes.ros_node
        proc, pubs, got = class_nodes(_kin_graph)
        resp = _request(ros_node, pubs['ipk'], Vector3(x=math.nan, y=0.0, z=0.0), got['ipk'])
        assert list(resp.data) == []
        resp = _request(ros_node, pubs['ipk'],
                        Vector3(x=math.radians(50), y=math.radians(50), z=0.0), got['ipk'])
        assert list(resp.data) == []
        resp = _request(ros_node, pubs['dpk'], Float64MultiArray(data=[0.49, 0.49]), got['dpk'])
        assert list(resp.data) == []
        assert proc.alive()
        log = proc.log()
        assert 'finite' in log and 'stroke a2 = 663.08 mm' in log \
            and 'expected 3 values' in log, log
        # still answers good requests
        resp = _request(ros_node, pubs['ipk'], Vector3(), got['ipk'])
        np.testing.assert_allclose(resp.data, [0.49, 0.49, 0.49], atol=1e-12)

    def test_orientation_tracks_joint_states(self, class_nodes):
        ros_node = class_nodes.ros_node
        proc, pubs, got = class_nodes(_kin_graph)
        phi = np.radians([10.0, -5.0, 3.0])
        a = kin.ipk(phi)
        assert ros_node.spin_until(lambda: pubs['js'].get_subscription_count() > 0, 10.0)
        for i in range(40):
            msg = JointState(name=['a3', 'a1', 'a2'], position=[a[2], a[0], a[1]],
                             velocity=[0.0, 0.0, 0.0])
            msg.header.stamp.sec = i
            pubs['js'].publish(msg)
            ros_node.spin_until(lambda: False, 0.02)
            if got['orientation']:
                break
        assert ros_node.spin_until(lambda: len(got['orientation']) > 0, 5.0), proc.log()
        o = got['orientation'][-1]
        np.testing.assert_allclose([o.x, o.y, o.z], phi, atol=1e-9)
