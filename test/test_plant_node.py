"""spm_plant over DDS: rate, obeying force_command, refusals, timeout, reset, lockstep."""
import math

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from spm_control import dynamics as dyn  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]   # a node process per test

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
HOLD = dyn.gravity_forces(np.zeros(3))


def _stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


@pytest.fixture
def plant_io(ros_node):
    states = []
    # best effort: what the realtime plant offers (a lockstep plant re-sends a lost state)
    ros_node.create_subscription(JointState, 'joint_states', states.append,
                                 QoSProfile(depth=1000,
                                            reliability=ReliabilityPolicy.BEST_EFFORT))
    cmd = ros_node.create_publisher(Float64MultiArray, 'force_command', RELIABLE)
    return states, cmd


def _start(start_node, ros_node, states, *params):
    args = ['--ros-args'] + [x for p in params for x in ('-p', p)]
    proc = start_node('plant', args)
    assert ros_node.spin_until(lambda: len(states) > 0, 30.0), proc.log()
    return proc


def test_publishes_joint_states_at_its_rate(start_node, ros_node, plant_io):
    states, _ = plant_io
    proc = _start(start_node, ros_node, states, 'rate_hz:=200.0')
    ros_node.spin_until(lambda: len(states) > 150, 10.0)
    msg = states[-1]
    assert list(msg.name) == ['a1', 'a2', 'a3'] and len(msg.position) == 3
    assert len(msg.velocity) == 3 and len(msg.effort) == 3
    stamps = np.array([_stamp(m) for m in states[1:]])
    steps = np.diff(stamps)
    # each message is one or more 5 ms steps; most are exactly one
    np.testing.assert_allclose(steps / 0.005, np.round(steps / 0.005), atol=1e-6)
    assert np.median(steps) == pytest.approx(0.005, abs=1e-9), proc.log()
    assert len(states) > 150


def test_brakes_hold_until_the_first_command_then_thrust_is_obeyed(
        start_node, ros_node, plant_io):
    states, cmd = plant_io
    proc = _start(start_node, ros_node, states)
    ros_node.spin_until(lambda: False, 1.0)          # nobody commands: the brakes hold
    held = states[-1]
    np.testing.assert_allclose(held.position, [0.49] * 3, atol=1e-12)
    np.testing.assert_allclose(held.velocity, [0.0] * 3, atol=1e-12)
    np.testing.assert_allclose(held.effort, [0.0] * 3)
    assert _stamp(held) > 0.5, 'sim time advances while braked'
    # push every slider up at full thrust: the brakes release, strokes decrease
    for _ in range(150):
        cmd.publish(Float64MultiArray(data=[-1000.0, -1000.0, -1000.0]))
        ros_node.spin_until(lambda: False, 0.01)
    last = states[-1]
    assert np.array(last.position).max() < 0.49 - 0.02, last.position
    np.testing.assert_allclose(last.effort, [-184.0] * 3)        # saturated at the limit
    # silence: the brakes engage again, the robot is held at rest where it is
    ros_node.spin_until(lambda: False, 0.5)
    a0 = np.array(states[-1].position)
    ros_node.spin_until(lambda: False, 0.3)
    np.testing.assert_allclose(states[-1].position, a0, atol=1e-12)
    np.testing.assert_allclose(states[-1].velocity, [0.0] * 3, atol=1e-12)
    assert 'brakes released' in proc.log() and 'brakes on' in proc.log(), proc.log()


def test_free_on_command_loss_lets_the_robot_fall(start_node, ros_node, plant_io):
    states, cmd = plant_io
    proc = _start(start_node, ros_node, states, 'on_command_loss:=free')
    # the plant's states reaching us does not mean our command reaches it: its reader of
    # force_command matches our writer on its own time (a busy machine: later), and it
    # reads best effort - the command goes until the brakes are off
    assert ros_node.spin_until(lambda: cmd.get_subscription_count() > 0, 30.0), proc.log()
    for _ in range(100):
        cmd.publish(Float64MultiArray(data=[0.0, 0.0, 0.0]))   # releases the brakes, no thrust
        if ros_node.spin_until(lambda: 'brakes released' in proc.log(), 0.1):
            break
    assert ros_node.spin_until(lambda: min(states[-1].position) > 0.53, 5.0), \
        f'no thrust: the robot should have fallen, a = {list(states[-1].position)}'


def test_bad_commands_refused_last_good_kept_then_timeout(start_node, ros_node, plant_io):
    states, cmd = plant_io
    proc = _start(start_node, ros_node, states, 'command_timeout:=2.0',
                  'on_command_loss:=free')

    # best effort, newest wins: each command is waited for (its effect or its refusal in the
    # log) before the next, so that a busy machine cannot drop one unseen
    def effort_is(values):
        return bool(states) and np.allclose(states[-1].effort, values)
    cmd.publish(Float64MultiArray(data=HOLD.tolist()))
    assert ros_node.spin_until(lambda: effort_is(HOLD), 10.0), states[-1].effort
    for bad, refusal in (([math.nan, 0.0, 0.0], 'non-finite values'),
                         ([1.0, 2.0], 'expected 3 values, got 2')):
        cmd.publish(Float64MultiArray(data=bad))
        assert ros_node.spin_until(lambda: refusal in proc.log(), 10.0), proc.log()
    cmd.publish(Float64MultiArray(data=[math.inf, 1.0, 1.0]))
    ros_node.spin_until(lambda: False, 0.05)
    np.testing.assert_allclose(states[-1].effort, HOLD)             # last good one kept
    # timed out (command_timeout 2 s: time for the refusals on a busy machine): zero thrust
    assert ros_node.spin_until(lambda: effort_is([0.0, 0.0, 0.0]), 10.0), states[-1].effort
    log = proc.log()
    assert 'non-finite values' in log and 'expected 3 values, got 2' in log, log
    assert 'zero thrust (on_command_loss: free)' in log, log


def _reset(ros_node, states):
    """Call the plant's reset service; return the first state of the new run.

    The new run is named in plant_status (latched, before its first state), not in the
    states: their frame_id is empty, and the run's first state is the one whose stamp goes
    back (sim time 0).
    """
    from spm_interfaces.msg import PlantStatus
    from spm_control.interface import STATUS
    from spm_control.nodes.qos import profile
    runs = []
    ros_node.create_subscription(PlantStatus, 'plant_status', lambda m: runs.append(m.run_id),
                                 profile(STATUS))
    assert ros_node.spin_until(lambda: runs, 10.0)
    client = ros_node.create_client(Trigger, 'reset')
    assert client.wait_for_service(timeout_sec=10.0)
    run, n = runs[-1], len(states)
    fut = client.call_async(Trigger.Request())
    assert ros_node.spin_until(fut.done, 10.0) and fut.result().success
    assert run not in fut.result().message
    assert ros_node.spin_until(lambda: runs[-1] != run and any(
        _stamp(m) < _stamp(states[n - 1]) for m in states[n:]), 5.0)
    assert runs[-1] in fut.result().message
    first = next(m for m in states[n:] if _stamp(m) < _stamp(states[n - 1]))
    assert {m.header.frame_id for m in states} == {''}, 'joint_states name no run'
    return first


def test_reset_service_returns_home_and_restarts_time(start_node, ros_node, plant_io):
    states, cmd = plant_io
    _start(start_node, ros_node, states, 'on_command_loss:=free')
    assert ros_node.spin_until(lambda: cmd.get_subscription_count() > 0, 30.0)
    cmd.publish(Float64MultiArray(data=[0.0, 0.0, 0.0]))
    # the brakes are released by that command and the robot falls: wait for the fall in the
    # data (a busy machine simulates 0.8 s of wall time as far less sim time)
    assert ros_node.spin_until(lambda: np.array(states[-1].position).min() > 0.5, 30.0), \
        states[-1]
    first = _reset(ros_node, states)
    np.testing.assert_allclose(first.position, [0.49] * 3, atol=2e-4)
    assert _stamp(first) < 0.05


def _lockstep_run(start_node, ros_node, states, cmd, n_steps=300):
    proc = _start(start_node, ros_node, states, 'mode:=lockstep', 'encoder_noise:=1e-6',
                  'seed:=5')
    seen = set()
    out = []
    for _ in range(n_steps):
        k = len(out)
        ok = ros_node.spin_until(lambda: any(_stamp(m) not in seen for m in states), 5.0)
        assert ok, f'lockstep stalled at step {k}'
        msg = next(m for m in states if _stamp(m) not in seen)
        seen.add(_stamp(msg))
        a = np.array(msg.position)
        out.append(np.concatenate([[_stamp(msg)], a, msg.velocity]))
        force = HOLD + 20000.0 * (np.array([0.5, 0.48, 0.5]) - a) - 300 * np.array(msg.velocity)
        cmd.publish(Float64MultiArray(data=force.tolist()))
    proc.stop()
    return np.array(out)


def test_lockstep_is_one_step_per_command_and_bit_identical(start_node, ros_node, plant_io):
    states, cmd = plant_io
    first = _lockstep_run(start_node, ros_node, states, cmd)
    np.testing.assert_allclose(np.diff(first[:, 0]), 1e-3, atol=1e-9)
    assert abs(first[-1, 1] - 0.5) < 0.01, 'the test controller did not move a1 to 0.5 m'
    ros_node.spin_until(lambda: False, 0.2)
    states.clear()
    second = _lockstep_run(start_node, ros_node, states, cmd)
    assert np.array_equal(first, second)


def test_reset_to_a_given_pose(start_node, ros_node, plant_io):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    states, _ = plant_io
    _start(start_node, ros_node, states)
    setp = ros_node.create_client(SetParameters, 'spm_plant/set_parameters')
    assert setp.wait_for_service(timeout_sec=10.0)

    def set_pose(values):
        val = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=values)
        fut = setp.call_async(SetParameters.Request(
            parameters=[Parameter(name='initial_strokes', value=val)]))
        assert ros_node.spin_until(fut.done, 10.0)
        return fut.result().results[0]

    bad = set_pose([0.2, 0.49, 0.49])
    assert not bad.successful and 'stroke a1 = 200.00 mm outside' in bad.reason
    pose = [0.5164, 0.4306, 0.4456]
    assert set_pose(pose).successful
    first = _reset(ros_node, states)
    np.testing.assert_allclose(first.position, pose, atol=2e-4)
