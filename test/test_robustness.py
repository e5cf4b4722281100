"""Faults with the real nodes: lost feedback, restarts, resets, stale stamps (issue 7)."""
import math

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from geometry_msgs.msg import Vector3  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray, String  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from spm_control import dynamics as dyn  # noqa: E402
from spm_control import kinematics as kin  # noqa: E402

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
BEST_EFFORT = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
LIMIT = 184.0
PHI_B = np.radians([15.0, 0.0, 0.0])


class Io:
    """Test-side view of the graph: joint_states, force_command, a set point publisher."""

    def __init__(self, node):
        self.node = node
        self.states, self.cmds = [], []
        node.create_subscription(JointState, 'joint_states', self.states.append, BEST_EFFORT)
        node.create_subscription(Float64MultiArray, 'force_command', self.cmds.append,
                                 BEST_EFFORT)
        self.sp = node.create_publisher(Vector3, 'setpoint', RELIABLE)
        self.status = []
        node.create_subscription(String, 'commander_status', lambda m: self.status.append(m.data),
                                 LATCHED)

    def send_set_point(self, phi):
        """Publish until the commander has accepted it (discovery may drop the first one)."""
        n = len(self.status)
        for _ in range(40):
            self.sp.publish(Vector3(x=phi[0], y=phi[1], z=phi[2]))
            if self.node.spin_until(lambda: any('accepted' in s for s in self.status[n:]), 0.5):
                return
        raise AssertionError('the commander never accepted the set point')

    def a(self):
        return np.array(self.states[-1].position)

    def wait(self, pred, timeout, what):
        assert self.node.spin_until(pred, timeout), what

    def reach(self, phi, timeout=20.0, tol=1e-3):
        goal = kin.ipk(phi)
        self.wait(lambda: self.states and np.abs(self.a() - goal).max() < tol, timeout,
                  f'did not reach {np.degrees(phi)} deg: a = {self.states[-1].position}')

    def commands_ok(self):
        for c in self.cmds:
            if not c.layout.dim:         # not the controller's (it always labels a layout dim)
                continue
            f = np.array(c.data)
            assert f.shape == (3,) and np.all(np.isfinite(f)) and np.abs(f).max() <= LIMIT, f


@pytest.fixture
def io(ros_node):
    return Io(ros_node)


def _graph(start_node, io):
    ctrl = start_node('controller', ['--ros-args', '-p', 'controller:=C2'])
    start_node('commander', [])
    plant = start_node('plant', [])
    io.wait(lambda: io.sp.get_subscription_count() > 0 and len(io.states) > 50, 30.0,
            plant.log())
    io.send_set_point(PHI_B)
    io.reach(PHI_B)
    return ctrl, plant


def test_plant_killed_then_restarted(start_node, ros_node, io):
    ctrl, plant = _graph(start_node, io)
    plant.stop()
    n = len(io.cmds)
    ros_node.spin_until(lambda: False, 0.5)
    log = ctrl.log()
    assert log.count('no joint_states for') == 1, log           # fires once, logs once
    held = np.array(io.cmds[-1].data)
    assert len(io.cmds) > n                                      # keeps commanding the hold
    np.testing.assert_allclose(held, dyn.gravity_forces(kin.dpk(io.a())), atol=1.0)
    start_node('plant', [])                                      # new plant: home, t = 0
    io.wait(lambda: 'PID state reset' in ctrl.log() or 'control resumed' in ctrl.log(), 20.0,
            ctrl.log())
    io.reach(PHI_B)                                              # back on the set point
    io.commands_ok()


def test_controller_killed_then_restarted(start_node, ros_node, io):
    ctrl, plant = _graph(start_node, io)
    ctrl.stop()
    io.wait(lambda: np.allclose(io.states[-1].effort, 0.0), 2.0,
            'plant did not go to zero thrust after its command timeout')
    assert 'zero thrust until commands return' in plant.log()
    ros_node.spin_until(lambda: False, 0.3)
    fallen = io.a()
    assert np.abs(fallen - kin.ipk(PHI_B)).max() > 2e-3, 'the robot should have sagged'
    n = len(io.cmds)
    new = start_node('controller', ['--ros-args', '-p', 'controller:=C2'])
    io.wait(lambda: len(io.cmds) > n + 5, 20.0, new.log())
    first = np.array(io.cmds[n].data)
    # starts from the measured pose with no derivative kick: the first command either holds
    # that pose (if it came before the latched reference) or is the P and gravity terms of
    # the set point - never a kick on top
    hold = dyn.gravity_forces(kin.dpk(fallen))
    goal = np.clip(15000.0 * (kin.ipk(PHI_B) - fallen) + dyn.gravity_forces(PHI_B),
                   -LIMIT, LIMIT)
    assert min(np.abs(first - hold).max(), np.abs(first - goal).max()) < 25.0, \
        (first, hold, goal)
    io.reach(PHI_B)
    io.commands_ok()


def test_plant_reset_resets_pid_without_kick(start_node, ros_node, io):
    ctrl, plant = _graph(start_node, io)
    client = ros_node.create_client(Trigger, 'reset')
    assert client.wait_for_service(timeout_sec=10.0)
    fut = client.call_async(Trigger.Request())
    io.wait(fut.done, 10.0, 'reset service')
    io.wait(lambda: 'PID state reset' in ctrl.log(), 5.0, ctrl.log())
    io.reach(PHI_B)
    io.commands_ok()


def test_stale_and_bad_stamps_ignored(start_node, ros_node, io):
    ctrl = start_node('controller', ['--ros-args', '-p', 'feedback_reliable:=true'])
    pub = ros_node.create_publisher(JointState, 'joint_states', RELIABLE)
    io.wait(lambda: pub.get_subscription_count() > 0, 20.0, ctrl.log())
    a = kin.ipk(np.radians([2.0, 1.0, -1.0]))

    def send(t):
        msg = JointState(name=['a1', 'a2', 'a3'], position=list(a), velocity=[0.0] * 3)
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int(round((t % 1) * 1e9))
        pub.publish(msg)

    def answered(ns):
        return any(c.layout.dim and c.layout.dim[0].label == f'stamp:{ns}' for c in io.cmds)

    for _ in range(100):                      # until both ends have matched: first answer
        send(1.0)
        if ros_node.spin_until(lambda: answered(1_000_000_000), 0.1):
            break
    for t in (1.001, 1.002, 0.5, 1.003):      # 0.5: stale, out of order
        send(t)
        ros_node.spin_until(lambda: False, 0.02)
    ros_node.spin_until(lambda: 'older than the last one' in ctrl.log(), 5.0)
    assert 'older than the last one' in ctrl.log(), ctrl.log()
    labels = [c.layout.dim[0].label for c in io.cmds if c.layout.dim]
    assert 'stamp:500000000' not in labels
    assert 'stamp:1003000000' in labels
    io.commands_ok()


def test_no_nan_or_over_limit_thrust_under_garbage(start_node, ros_node, io):
    """Invalid data on every input topic of a running graph: outputs safe, robot held.

    (Finite values in range are commands, not garbage: they are obeyed.)
    """
    _graph(start_node, io)
    bad_js = ros_node.create_publisher(JointState, 'joint_states', RELIABLE)
    bad_f = ros_node.create_publisher(Float64MultiArray, 'force_command', RELIABLE)
    bad_ref = ros_node.create_publisher(Float64MultiArray, 'reference', RELIABLE)
    rng = np.random.default_rng(0)
    for _ in range(200):
        vals = rng.choice([math.nan, math.inf, -math.inf, 1e300, -1e300], size=3)
        vals[rng.integers(0, 3)] = rng.choice([math.nan, math.inf, 1e300])
        bad_js.publish(JointState(name=['a1', 'a2', 'a3'], position=list(vals),
                                  velocity=[0.0] * 3))
        nonfinite = [float(v) if not math.isfinite(v) else math.nan for v in vals]
        bad_f.publish(Float64MultiArray(data=nonfinite[: rng.integers(0, 4)]))
        ref = list(rng.normal(size=11))
        ref[rng.integers(0, 11)] = math.nan
        bad_ref.publish(Float64MultiArray(data=ref[: rng.integers(0, 12)]))
        io.sp.publish(Vector3(x=float(vals[0]), y=float(vals[1]), z=float(vals[2])))
        ros_node.spin_until(lambda: False, 0.005)
    ros_node.spin_until(lambda: False, 0.5)
    io.commands_ok()
    for s in io.states[-200:]:
        assert np.all(np.isfinite(s.position)) and np.abs(s.effort).max() <= LIMIT
    io.reach(PHI_B, tol=2e-3)                                     # still on the set point
