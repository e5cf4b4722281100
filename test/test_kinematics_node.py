"""spm_kinematics over DDS: the IPK / DPK services, refusals, orientation from joint_states."""
import math
import threading
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from geometry_msgs.msg import Vector3  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from spm_control import interface as itf  # noqa: E402
from spm_control import kinematics as kin  # noqa: E402
from spm_control.nodes.qos import message_class  # noqa: E402
import ros2cli_like  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]   # node processes

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
#: a client among several at once: a history for the others' answers (docs/kinematics.md)
CALLER_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
IPK, DPK = itf.service('~/ipk'), itf.service('~/dpk')


def _kin_graph(start_node, ros_node):
    """The kinematics node, its orientation collected, clients of its services."""
    proc = start_node('kinematics')
    got = {'orientation': []}
    ros_node.create_subscription(Vector3, 'orientation',
                                 lambda m: got['orientation'].append(m), RELIABLE)
    clients = {s.name: ros_node.create_client(message_class(s.type), s.path)
               for s in (IPK, DPK)}
    pubs = {'js': ros_node.create_publisher(JointState, 'joint_states', 10)}
    assert ros_node.spin_until(lambda: all(c.service_is_ready() for c in clients.values()),
                               30.0), proc.log()
    return proc, pubs, got, clients


def _call(ros_node, client, request, timeout=10.0):
    future = client.call_async(request)
    assert ros_node.spin_until(future.done, timeout), 'no response'
    return future.result()


def _ipk(ros_node, clients, phi):
    return _call(ros_node, clients['~/ipk'], message_class(IPK.type).Request(
        phi=Vector3(x=float(phi[0]), y=float(phi[1]), z=float(phi[2]))))


def _dpk(ros_node, clients, a, hint=None):
    req = message_class(DPK.type).Request(strokes=[float(v) for v in a])
    if hint is not None:
        req.use_hint, req.hint = True, Vector3(x=hint[0], y=hint[1], z=hint[2])
    return _call(ros_node, clients['~/dpk'], req)


class TestOneNode:
    """IPK, DPK, refusals, concurrent callers and orientation from one kinematics node."""

    def test_ipk_and_dpk_services(self, class_nodes):
        ros_node = class_nodes.ros_node
        proc, pubs, got, clients = class_nodes(_kin_graph)
        phi = np.radians([-15.0, -15.0, -15.0])
        resp = _ipk(ros_node, clients, phi)
        assert resp.success and resp.reason == '', resp
        np.testing.assert_allclose(np.array(resp.strokes) * 1e3, [516.4, 430.6, 445.6], atol=0.1)
        theta, psi = kin.joint_angles(kin.base_rotation(phi))
        np.testing.assert_allclose(resp.theta, theta, atol=1e-12)
        np.testing.assert_allclose(resp.psi, psi, atol=1e-12)
        np.testing.assert_allclose(resp.prismatic_strokes, kin.prismatic_strokes(resp.strokes))

        resp = _dpk(ros_node, clients, resp.strokes)
        assert resp.success and len(resp.solutions) == 8, resp
        assert list(resp.feasible) == [True] + [False] * 7 and resp.nearest == 0, resp
        np.testing.assert_allclose([resp.phi.x, resp.phi.y, resp.phi.z], phi, atol=1e-9)

    def test_dpk_answers_the_feasible_solution_nearest_the_hint(self, class_nodes):
        ros_node = class_nodes.ros_node
        proc, pubs, got, clients = class_nodes(_kin_graph)
        phi = np.radians([10.0, -5.0, 3.0])
        resp = _dpk(ros_node, clients, kin.ipk(phi), hint=phi + 0.01)
        sols = np.array([[p.x, p.y, p.z] for p in resp.solutions])
        want = min((k for k in range(len(sols)) if resp.feasible[k]),
                   key=lambda k: np.abs(sols[k] - (phi + 0.01)).max())
        assert resp.success and resp.nearest == want, resp
        np.testing.assert_allclose(sols[resp.nearest], phi, atol=1e-9)

    @pytest.mark.parametrize('phi, reason', [
        ((math.nan, 0.0, 0.0), 'finite'),
        ((math.radians(50), math.radians(50), 0.0), 'stroke a2 = 663.08 mm'),
    ])
    def test_an_unreachable_orientation_says_why(self, class_nodes, phi, reason):
        ros_node = class_nodes.ros_node
        proc, pubs, got, clients = class_nodes(_kin_graph)
        resp = _ipk(ros_node, clients, phi)
        assert not resp.success and reason in resp.reason, resp
        assert list(resp.strokes) == [0.0, 0.0, 0.0], resp          # never NaN
        resp = _ipk(ros_node, clients, (0.0, 0.0, 0.0))               # and it goes on
        assert resp.success and np.allclose(resp.strokes, [0.49] * 3, atol=1e-12), resp

    @pytest.mark.parametrize('a, reason', [
        ((0.2, 0.49, 0.49), 'stroke a1 = 200.00 mm outside'),
        ((0.49, math.inf, 0.49), 'finite'),
    ])
    def test_strokes_without_a_feasible_solution_say_why(self, class_nodes, a, reason):
        ros_node = class_nodes.ros_node
        proc, pubs, got, clients = class_nodes(_kin_graph)
        resp = _dpk(ros_node, clients, a)
        assert not resp.success and reason in resp.reason and resp.nearest == -1, resp
        assert proc.alive()

    @pytest.mark.parametrize('row', [IPK, DPK], ids=lambda r: r.name)
    def test_the_docs_line_works_as_ros2_service_call_sends_it(self, class_nodes, row):
        """The request is the line's YAML set field by field (rosidl_runtime_py's way)."""
        ros_node = class_nodes.ros_node
        proc, pubs, got, clients = class_nodes(_kin_graph)
        cmd = ros2cli_like.parse(row.call, ('service', 'call'))
        assert (cmd['name'], cmd['type']) == (row.path, row.type), row.call
        request = ros2cli_like.set_fields(message_class(row.type).Request(), cmd['values'])
        resp = _call(ros_node, ros_node.create_client(message_class(cmd['type']),
                                                      cmd['name']), request)
        assert resp.success, resp
        print(f'{row.call}\n{resp}')
        if row is IPK:
            np.testing.assert_allclose(resp.strokes, kin.ipk([-0.2618] * 3))
        else:
            np.testing.assert_allclose([resp.phi.x, resp.phi.y, resp.phi.z],
                                       kin.dpk([0.5164, 0.4306, 0.4456]), atol=1e-12)

    def test_three_callers_at_once_each_get_their_own_answers(self, class_nodes):
        """3 clients (own nodes, own threads) x 200 calls: every answer comes, its request's.

        Each client reads every answer of the service (one reply topic, the rmw keeps its
        own), so with callers at once a client's history must hold the others' answers that
        may come before its own is taken: depth 10, rclpy's default, lost one in 600 in 5 of
        8 runs here (docs/kinematics.md); a history of 1000 none.
        """
        wait = 60.0                # s for one answer: a bound on a loaded machine, not a re-send
        class_nodes(_kin_graph)
        rng = np.random.default_rng(35)
        phis = np.radians(rng.uniform(-12.0, 12.0, size=(3, 200, 3)))
        wrong, errors, unanswered, latency = [], [], [], []

        def caller(k):
            try:
                context = rclpy.Context()
                rclpy.init(context=context)
                node = rclpy.create_node(f'caller_{k}', context=context)
                executor = rclpy.executors.SingleThreadedExecutor(context=context)
                executor.add_node(node)
                client = node.create_client(message_class(IPK.type), IPK.path,
                                            qos_profile=CALLER_QOS)
                assert client.wait_for_service(timeout_sec=30.0)
                for i, phi in enumerate(phis[k]):
                    request = message_class(IPK.type).Request(
                        phi=Vector3(x=phi[0], y=phi[1], z=phi[2]))
                    t0 = time.monotonic()
                    future = client.call_async(request)
                    executor.spin_until_future_complete(future, timeout_sec=wait)
                    latency.append(time.monotonic() - t0)
                    if not future.done():
                        unanswered.append((k, i))
                        continue
                    if not np.allclose(future.result().strokes, kin.ipk(phi), atol=1e-12):
                        wrong.append((k, i, future.result()))
                executor.shutdown()
                node.destroy_node()
                rclpy.shutdown(context=context)
            except BaseException as exc:            # the assert below names it
                errors.append((k, exc))
        threads = [threading.Thread(target=caller, args=(k,)) for k in range(3)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(900.0)
        assert not any(t.is_alive() for t in threads), 'a caller hung'
        # every request answered, each with its own answer: none lost, none crossed
        assert not errors and not unanswered and not wrong, \
            (errors, unanswered[:10], len(unanswered), wrong[:5], len(wrong))
        print(f'three callers x 200: every answer came; latency median '
              f'{np.median(latency) * 1e3:.2f} ms, max {max(latency):.3f} s')

    def test_orientation_tracks_joint_states(self, class_nodes):
        ros_node = class_nodes.ros_node
        proc, pubs, got, _ = class_nodes(_kin_graph)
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
