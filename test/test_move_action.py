"""The commander's ~/move action over DDS, on the composed lockstep graph (C3).

Lockstep: every thrust answers its state, whatever the machine's load does to the timing (a
realtime graph on a loaded machine has stale sensor readings and late commands of its own);
the commander on sim time (/clock), so that its goals' times are the motion's.

Success with feedback (the docs' ``ros2 action send_goal`` line, as that verb fills the goal),
a goal outside the workspace rejected at once with the reason, a cancel that holds where the
robot is without a thrust jump, and preemption (a newer goal, a set point on ``setpoint``)
that aborts the running goal with its result.
"""
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from action_msgs.msg import GoalStatus  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402

from spm_control import interface as itf  # noqa: E402
from spm_control.nodes.command_label import parse_command_label  # noqa: E402
from spm_control.nodes.qos import message_class  # noqa: E402
from conftest import GraphIo  # noqa: E402
import ros2cli_like  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]   # a graph process

MOVE = itf.action('~/move')
Move = message_class(MOVE.type)


def _graph(start_node, ros_node):
    """The loop's four nodes composed (C3, lockstep), a GraphIo, an action client of ~/move."""
    params = Path(tempfile.mkdtemp(prefix='move_action_')) / 'commander.yaml'
    params.write_text('spm_commander:\n  ros__parameters:\n    use_sim_time: true\n')
    proc = start_node('graph', ['--nodes', 'plant,kinematics,controller,commander',
                                '--ros-args', '-p', 'controller:=C3', '-p', 'mode:=lockstep',
                                '-p', 'feedback_reliable:=true', '--params-file', str(params)])
    io = GraphIo(ros_node)
    client = ActionClient(ros_node, Move, MOVE.path)
    assert ros_node.spin_until(lambda: client.server_is_ready() and io.plant_states(), 90.0), \
        proc.log()[-3000:]
    io.proc, io.client = proc, client
    return io


def _goal(**fields):
    goal = Move.Goal()
    ros2cli_like.set_fields(goal, fields)
    return goal


def _send(io, goal, feedback=None):
    """Send a goal; return its client goal handle (accepted or not)."""
    future = io.client.send_goal_async(goal, feedback_callback=feedback)
    assert io.node.spin_until(future.done, 20.0), 'no goal response: ' + io.proc.log()[-3000:]
    return future.result()


def _result(io, handle, timeout=30.0):
    future = handle.get_result_async()
    assert io.node.spin_until(future.done, timeout), io.proc.log()[-2000:]
    return future.result()


def _thrust_steps(cmds):
    """Largest change of any thrust between consecutive commands, per ms of sim time [N/ms].

    Per ms of the states they answer (the label's stamp): a state the loaded machine skipped
    makes a longer step, not a faster one.
    """
    rows = [(parse_command_label(c)[0], c.data) for c in cmds if parse_command_label(c)[1]]
    t = np.array([r[0] for r in rows], dtype=float) * 1e-6          # [ms]
    f = np.array([r[1] for r in rows])
    ok = np.diff(t) > 0
    if not ok.any():
        return 0.0
    return float((np.abs(np.diff(f, axis=0)).max(axis=1)[ok] / np.diff(t)[ok]).max())


class TestMove:
    """One graph for every goal (each test starts from where the last one left the robot)."""

    def test_the_docs_goal_succeeds_with_feedback_and_result(self, class_nodes):
        io = class_nodes(_graph)
        cmd = ros2cli_like.parse(MOVE.send_goal, ('action', 'send_goal'))
        assert (cmd['name'], cmd['type'], cmd['options']) == \
            (MOVE.path, MOVE.type, ['--feedback']), MOVE.send_goal
        goal = ros2cli_like.set_fields(Move.Goal(), cmd['values'])
        feedback = []
        handle = _send(io, goal, lambda m: feedback.append((time.monotonic(), m.feedback)))
        assert handle.accepted
        res = _result(io, handle)
        assert res.status == GoalStatus.STATUS_SUCCEEDED, res
        r = res.result
        assert r.success and r.reason == '' and r.error_max <= 0.01, r
        target = np.array([goal.phi.x, goal.phi.y, goal.phi.z])
        np.testing.assert_allclose([r.phi.x, r.phi.y, r.phi.z], target, atol=0.01)
        assert 0.5 * goal.duration < r.settling_time < goal.duration + 5.0, r
        # feedback at 10 Hz of the commander's clock over the 1 s profile at least
        assert len(feedback) >= 8, len(feedback)
        elapsed = [f.elapsed for _, f in feedback]
        assert np.all(np.diff(elapsed) > 0) and np.median(np.diff(elapsed)) == \
            pytest.approx(0.1, abs=0.03), elapsed
        assert feedback[0][1].error_max > 0.2 and feedback[-1][1].error_max < 0.05, feedback
        print(f'{MOVE.send_goal}\nfeedback: {feedback[len(feedback) // 2][1]}\nresult: {r}')

    def test_a_goal_outside_the_workspace_is_rejected_at_once(self, class_nodes):
        io = class_nodes(_graph)
        seq = io.status['commander_status'].get('seq')
        handle = _send(io, _goal(phi={'x': 0.8727, 'y': 0.8727, 'z': 0.0}))
        assert not handle.accepted
        assert io.node.spin_until(lambda: io.status['commander_status'].get(
            'topic') == 'move', 5.0), io.status['commander_status']
        last = io.status['commander_status']
        assert last['outcome'] == 'refused' and 'stroke a2 = 663.09 mm outside' in \
            last['reason'], last
        assert io.status['commander_status']['seq'] == seq       # no segment sent
        for bad, reason in (({'space': 'sideways'}, "space must be 'task' or 'joint'"),
                            ({'profile': 'fourier'}, 'profile must be one of'),
                            ({'duration': -1.0}, 'duration must be finite and >= 0')):
            assert not _send(io, _goal(**bad)).accepted, bad
            assert io.node.spin_until(lambda: reason in io.status['commander_status'].get(
                'reason', ''), 5.0), (bad, io.status['commander_status'])

    def test_a_cancel_holds_where_the_robot_is_without_a_thrust_jump(self, class_nodes):
        io = class_nodes(_graph)
        feedback = []
        handle = _send(io, _goal(phi={'x': 0.2, 'y': 0.1, 'z': -0.1}, profile='quintic',
                                 duration=2.0), lambda m: feedback.append(m.feedback))
        assert handle.accepted
        assert io.node.spin_until(lambda: feedback and feedback[-1].elapsed > 0.8, 20.0)
        moving = len(io.cmds)
        # on in sim time, not wall time: an idle machine runs lockstep faster than real time
        assert io.node.spin_until(lambda: feedback[-1].elapsed > 1.0, 20.0)
        before = io.cmds[moving:]
        cancel = handle.cancel_goal_async()
        assert io.node.spin_until(cancel.done, 10.0)
        assert len(cancel.result().goals_canceling) == 1, cancel.result()
        held = len(io.cmds)
        res = _result(io, handle)
        assert res.status == GoalStatus.STATUS_CANCELED, res
        assert not res.result.success and 'canceled: holding' in res.result.reason, res.result
        io.node.spin_until(lambda: False, 1.0)
        after = io.cmds[held:]
        # bumpless: the thrust changes at the cancel by at most 2 N per ms (measured 0.55-0.66;
        # a hold that starts at rest, a quintic from the reference to the pose: 5.3-7.8)
        jump, moving_steps = _thrust_steps(io.cmds[held - 5:held + 400]), _thrust_steps(before)
        assert jump <= 2.0, (jump, moving_steps)
        # and it holds there: the orientation stays near where the cancel found it
        phi = np.array([res.result.phi.x, res.result.phi.y, res.result.phi.z])
        io.reach(phi, timeout=10.0, tol_deg=0.5)
        io.commands_ok(after)
        print(f'cancel: largest thrust step {jump:.2f} N/ms (moving: {moving_steps:.2f} N/ms)')

    def test_a_newer_goal_or_set_point_preempts_the_running_one(self, class_nodes):
        io = class_nodes(_graph)
        feedback = []
        first = _send(io, _goal(phi={'x': -0.1, 'y': 0.1, 'z': 0.0}, profile='quintic',
                                duration=2.0), lambda m: feedback.append(m.feedback))
        assert first.accepted
        # 0.5 s into it in sim time (lockstep on an idle machine outruns the wall clock)
        assert io.node.spin_until(lambda: feedback and feedback[-1].elapsed > 0.5, 20.0)
        second = _send(io, _goal(phi={'x': 0.05, 'y': 0.0, 'z': 0.0}, profile='quintic',
                                 duration=1.0))
        assert second.accepted
        res = _result(io, first)
        assert res.status == GoalStatus.STATUS_ABORTED, res
        assert res.result.reason == 'preempted by a newer goal' and res.result.error_max > 0, res
        assert _result(io, second).status == GoalStatus.STATUS_SUCCEEDED
        feedback.clear()
        third = _send(io, _goal(phi={'x': 0.0, 'y': 0.0, 'z': 0.0}, profile='quintic',
                                duration=2.0), lambda m: feedback.append(m.feedback))
        assert third.accepted
        assert io.node.spin_until(lambda: feedback and feedback[-1].elapsed > 0.3, 20.0)
        io.send_set_point(np.zeros(3))
        res = _result(io, third)
        assert res.status == GoalStatus.STATUS_ABORTED, res
        assert res.result.reason == 'preempted by a set point on setpoint', res
