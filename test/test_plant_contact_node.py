"""spm_plant over DDS with an environment: tool_wrench, the contact in plant_status, refusals."""

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParametersAtomically  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from spm_interfaces.msg import PlantStatus  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from spm_control import dynamics as dyn  # noqa: E402
from spm_control import kinematics as kin  # noqa: E402
from spm_control.nodes.messages import fields_of  # noqa: E402
from spm_sim.contact import Environment, contact_force, sensor_wrench  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]

RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def _stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _press_pose(depth):
    env = Environment.plane()
    w = -float(np.dot(env.normal, env.point))
    return np.array([np.arcsin((w + depth) / 0.25), 0.0, 0.0])


@pytest.fixture
def contact_io(ros_node):
    states, wrenches, status = [], [], []
    ros_node.create_subscription(JointState, 'joint_states', states.append, RELIABLE)
    ros_node.create_subscription(WrenchStamped, 'tool_wrench', wrenches.append, RELIABLE)
    ros_node.create_subscription(PlantStatus, 'plant_status',
                                 lambda m: status.append(fields_of(m)), RELIABLE)
    cmd = ros_node.create_publisher(Float64MultiArray, 'force_command', RELIABLE)
    return states, wrenches, status, cmd


def _set(ros_node, client, **values):
    params = []
    for name, v in values.items():
        if isinstance(v, str):
            pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)
        elif isinstance(v, list):
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                                double_array_value=v)
        else:
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)
        params.append(Parameter(name=name, value=pv))
    fut = client.call_async(SetParametersAtomically.Request(parameters=params))
    assert ros_node.spin_until(fut.done, 10.0)
    return fut.result().result


def test_tool_wrench_reads_the_contact_when_pressed(start_node, ros_node, contact_io):
    states, wrenches, status, cmd = contact_io
    proc = start_node('plant', ['--ros-args', '-p', 'mode:=lockstep', '-p',
                                'environment:=plane', '-p', 'env_stiffness:=10000.0',
                                '-p', 'status_rate_hz:=20.0'])
    env = Environment.plane(stiffness=1e4)
    phi_c = _press_pose(0.003)                     # pressed 3 mm deep: ~30 N
    a_c, hold = kin.ipk(phi_c), dyn.gravity_forces(phi_c)
    seen = set()
    for k in range(1500):                          # one command per state (resends skipped)
        ok = ros_node.spin_until(lambda: any(_stamp_ns(m) not in seen for m in states), 10.0)
        assert ok, f'lockstep stalled at step {k}: {proc.log()[-2000:]}'
        last = next(m for m in states if _stamp_ns(m) not in seen)
        seen.add(_stamp_ns(last))
        a, v = np.array(last.position), np.array(last.velocity)
        force = hold + 2e4 * (a_c - a) - 400.0 * v
        cmd.publish(Float64MultiArray(data=force.tolist()))
    assert ros_node.spin_until(
        lambda: any(_stamp_ns(w) == _stamp_ns(last) for w in wrenches), 10.0)
    wrench = next(w for w in wrenches if _stamp_ns(w) == _stamp_ns(last))
    assert wrench.header.frame_id == 'spm_tool'
    a, a_dot = np.array(last.position), np.array(last.velocity)
    phi = kin.dpk(a, hint=phi_c)
    phi_dot = np.linalg.solve(kin.analytic_jacobian(phi), a_dot)
    want_f, want_t = sensor_wrench(phi, contact_force(phi, phi_dot, env))
    got_f = np.array([wrench.wrench.force.x, wrench.wrench.force.y, wrench.wrench.force.z])
    got_t = np.array([wrench.wrench.torque.x, wrench.wrench.torque.y, wrench.wrench.torque.z])
    assert np.linalg.norm(got_f) > 10.0, f'not pressing: {got_f} N'
    np.testing.assert_allclose(got_f, want_f, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(got_t, want_t, rtol=1e-6, atol=1e-6)
    # each wrench stamped as a state (the reading goes first: its state may still be coming)
    assert ros_node.spin_until(lambda: {_stamp_ns(w) for w in wrenches}
                               <= {_stamp_ns(m) for m in states}, 10.0), \
        sorted({_stamp_ns(w) for w in wrenches} - {_stamp_ns(m) for m in states})
    assert ros_node.spin_until(lambda: status and status[-1]['in_contact'], 10.0)
    st = status[-1]
    assert st['environment'] == 'plane' and st['contact_depth'] > 0.0
    assert np.linalg.norm(st['contact_force']) > 10.0


def test_environment_parameters_refused_with_reasons_and_applied_live(
        start_node, ros_node, contact_io):
    states, wrenches, status, _ = contact_io
    proc = start_node('plant', ['--ros-args', '-p', 'status_rate_hz:=20.0'])
    assert ros_node.spin_until(lambda: states and wrenches, 30.0), proc.log()
    w = wrenches[-1]
    assert w.header.frame_id == 'spm_tool' and w.wrench.force.x == 0.0
    client = ros_node.create_client(SetParametersAtomically,
                                    'spm_plant/set_parameters_atomically')
    assert client.wait_for_service(timeout_sec=10.0)
    cases = [
        (dict(environment='plane', plane_normal=[0.0, 0.0, 0.0]), 'must be a unit vector'),
        (dict(environment='plane', plane_point=[0.0, 0.0, 0.0]),
         'passes 0 m from O, less than min_plane_distance'),
        (dict(environment='plane', plane_point=[0.0, 0.2, -0.2],
              plane_normal=[0.0, 0.7071067811865476, -0.7071067811865476]),
         'penetrates the plane at home'),
        (dict(env_stiffness=-5.0), 'env_stiffness out of range Min: 0.0, Max: 100000000.0'),
        (dict(env_stiffness=float('nan')), 'env_stiffness out of range Min: 0.0'),
        (dict(sensor_noise=[-1.0, 0.0, 0.0, 0.0, 0.0, 0.0]), 'sensor_noise'),
    ]
    for values, reason in cases:
        res = _set(ros_node, client, **values)
        assert not res.successful and reason in res.reason, (values, res.reason)
    assert ros_node.spin_until(lambda: len(status) > 1, 10.0)
    assert status[-1]['environment'] == 'none', 'a refused value was applied'
    res = _set(ros_node, client, environment='plane', env_stiffness=2e4,
               sensor_bias=[1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    assert res.successful, res.reason
    n = len(status)
    assert ros_node.spin_until(lambda: len(status) > n + 1, 10.0)
    assert status[-1]['environment'] == 'plane'
    n = len(wrenches)
    assert ros_node.spin_until(lambda: len(wrenches) > n + 5, 10.0)
    w = wrenches[-1]                              # free of the plane: the bias alone
    np.testing.assert_allclose([w.wrench.force.x, w.wrench.force.y, w.wrench.torque.z],
                               [1.0, 2.0, 0.3])
    assert 'parameters refused' in proc.log() and 'environment refused' in proc.log()


def test_visualizer_draws_the_tool_the_plane_and_the_sensed_force(start_node, ros_node):
    from rclpy.qos import DurabilityPolicy
    from visualization_msgs.msg import Marker, MarkerArray
    from spm_control import frames, visual
    from spm_control.nodes.messages import joint_state_bytes, wrench_stamped_bytes
    from spm_sim.contact import tool_tip
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    proc = start_node('visualizer', ['--ros-args', '-p', 'rate_hz:=50.0'])
    got = []
    ros_node.create_subscription(MarkerArray, 'robot_markers', got.append, RELIABLE)
    js = ros_node.create_publisher(JointState, 'joint_states', RELIABLE)
    wr = ros_node.create_publisher(WrenchStamped, 'tool_wrench', RELIABLE)
    st = ros_node.create_publisher(PlantStatus, 'plant_status', latched)
    env = Environment.plane()
    st.publish(PlantStatus(environment='plane', plane_point=list(env.point),
                           plane_normal=list(env.normal)))
    phi = _press_pose(0.002)
    f_s, t_s = sensor_wrench(phi, contact_force(phi, np.zeros(3), env))
    state = joint_state_bytes(1000, 'run:x', kin.ipk(phi).tolist(), [0.0] * 3, [0.0] * 3)
    wrench = wrench_stamped_bytes(1000, 'spm_tool', f_s.tolist(), t_s.tolist())

    def drawn():
        js.publish(state)
        wr.publish(wrench)
        return any({'tool', 'tool_tip', 'contact_force', 'environment'}
                   <= {m.ns for m in arr.markers} and
                   next(m for m in arr.markers if m.ns == 'contact_force').points[1].x != 0.0
                   for arr in got[-3:])
    assert ros_node.spin_until(drawn, 30.0), proc.log()
    ms = {m.ns: m for m in got[-1].markers}
    w = visual.view_frame()
    tip = ms['tool_tip'].pose.position
    np.testing.assert_allclose([tip.x, tip.y, tip.z], tool_tip(phi) @ w, atol=1e-9)
    force = ms['contact_force'].points[1]
    want = visual.FORCE_SCALE * contact_force(phi, np.zeros(3), env) @ w
    np.testing.assert_allclose([force.x, force.y, force.z], want, rtol=1e-6, atol=1e-9)
    # the plane is drawn in its own frame (spm_environment: the plane's parameters), at z = 0
    assert ms['environment'].header.frame_id == frames.ENVIRONMENT
    rot, origin = visual.plane_frame(env.point, env.normal)
    n = np.asarray(env.normal) @ w                # the plane's corners lie on the plane
    for p in ms['environment'].points:
        assert p.z == 0.0
        base = rot @ [p.x, p.y, p.z] + origin
        assert abs(n @ (base - np.asarray(env.point) @ w)) < 1e-9
    st.publish(PlantStatus(environment='none'))
    assert ros_node.spin_until(lambda: any(
        m.ns == 'environment' and m.action == Marker.DELETE for arr in got[-5:]
        for m in arr.markers), 20.0), 'the plane was not removed'


def test_the_plant_node_loads_the_contact_kernels_before_its_loop(tmp_path):
    """In free space too: a plane set live (`ros2 param set`) then never stalls the loop."""
    import subprocess
    import sys
    code = ('import rclpy, spm_sim.plant as p\n'
            'from spm_sim.nodes.plant_node import PlantNode\n'
            'rclpy.init()\n'
            'assert not p._WARM_CONTACT\n'
            'node = PlantNode()\n'
            "assert node.plant.environment.kind == 'none'\n"
            'print(bool(p._WARM_CONTACT))\n'
            'node.destroy_node()\n'
            'rclpy.shutdown()\n')
    res = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=300, cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.strip().splitlines()[-1] == 'True', res.stdout
