"""The live graph as a user drives it: start order, runs, two controllers, switches, Ctrl-C.

Each test reproduces a row of the table of what went wrong when the graph was started by hand
(any order, resets, restarts, switches, a busy machine); each failed on the code before.
"""
import json
import math
import random
import signal

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from spm_control import interface as itf  # noqa: E402
from spm_control import kinematics as kin  # noqa: E402
from conftest import wait_interpreters_started  # noqa: E402
from spm_control.nodes.command_label import parse_command_label  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]   # the live graph as users drive it

PHI_B = np.radians([15.0, 0.0, 0.0])
HOME = np.full(3, 0.49)
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def _set(ros_node, node_name, **values):
    cli = ros_node.create_client(SetParameters, f'{node_name}/set_parameters')
    assert cli.wait_for_service(timeout_sec=20.0)
    params = [Parameter(name=k, value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                     string_value=v))
              for k, v in values.items()]
    fut = cli.call_async(SetParameters.Request(parameters=params))
    assert ros_node.spin_until(fut.done, 10.0)
    return fut.result().results[0]


@pytest.mark.parametrize('first, second', [('plant', 'controller'), ('controller', 'plant')])
def test_start_order_does_not_matter(start_node, graph_io, first, second):
    """Plant first: the brakes hold it at home until the controller's first command."""
    args = {'plant': [], 'controller': ['--ros-args', '-p', 'controller:=C2']}
    procs = {first: start_node(first, args[first])}
    if first == 'plant':
        graph_io.wait(lambda: len(graph_io.states) > 20, 30.0, procs['plant'].log)
    graph_io.node.spin_until(lambda: False, 1.0)           # the user takes a second
    procs[second] = start_node(second, args[second])
    graph_io.wait(lambda: graph_io.status['plant_status'].get('brake') is False, 30.0,
                  lambda: procs['plant'].log())
    braked = [m for m in graph_io.states if not np.any(m.effort)]
    if first == 'plant':                          # (a controller already up answers at once)
        assert braked, 'no braked state before the controller came up'
    moved = [m.position for m in braked if not np.allclose(m.position, HOME, atol=1e-12)]
    assert not moved, f'the robot moved before the controller came up: {moved[:3]}'
    graph_io.node.spin_until(lambda: False, 1.0)
    assert graph_io.error_deg(np.zeros(3)) < 0.05, graph_io.a()     # C2 holds home
    graph_io.commands_ok()


class FakePlant:
    """The test plays the plant: a run named by plant_status, joint_states from any stamp."""

    def __init__(self, start_node, ros_node):
        from spm_interfaces.msg import PlantStatus
        from spm_control.nodes.qos import profile
        self.node = ros_node
        self.proc = start_node('controller', ['--ros-args', '-p', 'feedback_reliable:=true',
                                              '-p', 'controller:=C2'])
        self.cmds = []
        ros_node.create_subscription(Float64MultiArray, 'force_command', self.cmds.append,
                                     RELIABLE)
        self.pub = ros_node.create_publisher(JointState, 'joint_states', RELIABLE)
        self.status = ros_node.create_publisher(PlantStatus, 'plant_status',
                                                profile(itf.STATUS))
        self.status_class = PlantStatus
        assert ros_node.spin_until(lambda: self.pub.get_subscription_count() > 0 and
                                   self.status.get_subscription_count() > 0, 20.0)
        self.a = kin.ipk(np.radians([2.0, 1.0, -1.0]))

    def announce(self, run, t):
        """plant_status of run ``run`` at sim time ``t`` [s]."""
        self.status.publish(self.status_class(run_id=run, sim_time=t))

    def send(self, t, wait=True):
        msg = JointState(name=['a1', 'a2', 'a3'], position=list(self.a), velocity=[0.0] * 3)
        ns = int(round(t * 1e9))
        msg.header.stamp.sec, msg.header.stamp.nanosec = ns // 10**9, ns % 10**9
        self.pub.publish(msg)
        if wait:
            return self.node.spin_until(lambda: self.answered(ns), 2.0)
        return None

    def answered(self, ns):
        return any(parse_command_label(c)[0] == ns for c in self.cmds)


def test_a_new_plant_run_is_followed_whatever_the_order_of_its_status(start_node, ros_node):
    fake = FakePlant(start_node, ros_node)
    fake.announce('A', 0.0)
    for _ in range(100):                       # until both ends have matched
        if fake.send(1.0):
            break
    for k in range(1, 50):
        assert fake.send(1.0 + 0.001 * k)
    # a reset whose status comes first: its first state (seen at 14 ms) starts it
    fake.announce('B', 0.0)
    ros_node.spin_until(lambda: False, 0.05)
    assert fake.send(0.014), 'the reset plant was ignored'
    assert fake.send(0.015)
    # a restart whose first state comes before its status: ignored once, then followed
    fake.send(0.010, wait=False)
    ros_node.spin_until(lambda: False, 0.1)
    assert not fake.answered(10_000_000), 'a state going back without a new run was taken'
    fake.announce('C', 0.0)
    ros_node.spin_until(lambda: False, 0.05)
    assert fake.send(0.011), 'the restarted plant was ignored'
    assert fake.send(0.012)
    # within a run, a stale or reordered message is dropped
    fake.send(0.005, wait=False)
    assert fake.send(0.013)
    ros_node.spin_until(lambda: False, 0.1)
    assert not fake.answered(5_000_000)
    log = fake.proc.log()
    assert log.count('replaces') == 2, log
    assert "plant run 'C'" in log and 'older than the last one' in log, log


def test_a_second_controller_is_refused_until_the_first_goes_silent(start_node, graph_io):
    # a command timeout that a busy machine's pauses do not reach: only the kill hands over
    plant = start_node('plant', ['--ros-args', '-p', 'command_timeout:=1.0'])
    first = start_node('controller', ['--ros-args', '-p', 'controller:=C2'])
    graph_io.wait(lambda: graph_io.status['plant_status'].get('owner'), 30.0, plant.log)
    owner = graph_io.status['plant_status']['owner']
    second = start_node('controller', ['--ros-args', '-p', 'controller:=C1',
                                       '-p', 'C1.kp:=[30000.0, 30000.0, 30000.0]'])
    graph_io.wait(lambda: graph_io.status['plant_status'].get('refused_controllers'), 30.0,
                  lambda: plant.log())
    st = graph_io.status['plant_status']
    assert st['owner'] == owner and st['refused_foreign'] > 0, st
    assert 'second controller' in plant.log()
    graph_io.node.spin_until(lambda: False, 1.0)
    assert graph_io.error_deg(np.zeros(3)) < 0.05        # still C2's hold, not C1's sag
    assert graph_io.status['plant_status']['owner'] == owner, 'ownership oscillated'
    first.stop()
    graph_io.wait(lambda: graph_io.status['plant_status'].get('handovers') == 1, 10.0,
                  lambda: plant.log())
    assert graph_io.status['plant_status']['owner'] != owner
    graph_io.commands_ok()
    assert second.alive()


def test_a_switch_keeps_the_new_controllers_accuracy(start_node, ros_node, graph_io):
    """C1 holds (with its gravity sag), switch to C2, set point B: within 0.1 deg in 3 s."""
    start_node('controller', ['--ros-args', '-p', 'controller:=C1',
                              '-p', 'feedback_reliable:=true', '-p', 'watchdog_timeout:=1.0'])
    start_node('commander', [])
    start_node('plant', ['--ros-args', '-p', 'mode:=lockstep'])
    graph_io.wait(lambda: graph_io.states and graph_io.states[-1].header.stamp.sec >= 2, 60.0,
                  'lockstep did not run')
    assert graph_io.error_deg(np.zeros(3)) > 0.5              # C1 sags under gravity
    n = len(graph_io.cmds)
    assert _set(ros_node, 'spm_controller', controller='C2').successful
    graph_io.wait(lambda: graph_io.status['controller_status'].get('controller') == 'C2', 10.0,
                  'no switch')
    graph_io.node.spin_until(lambda: False, 0.3)
    around = np.array([c.data for c in graph_io.cmds[n:] if parse_command_label(c)[0]])
    assert np.abs(np.diff(around, axis=0)).max() < 30.0, 'thrust jump at the switch'
    seq = graph_io.status['controller_status'].get('reference_seq', 0)
    graph_io.send_set_point(PHI_B)
    # 3 s from the sim time the controller's new segment starts (its own word), not from the
    # newest state this test happened to have read (behind the plant on a busy machine)
    graph_io.wait(lambda: graph_io.status['controller_status'].get('reference_seq', 0) > seq,
                  30.0, 'the controller never took the set point')
    t_set = float(graph_io.status['controller_status']['reference_t0'])
    graph_io.wait(lambda: graph_io.states[-1].header.stamp.sec
                  + graph_io.states[-1].header.stamp.nanosec * 1e-9 > t_set + 3.0, 60.0,
                  'lockstep stalled')
    assert graph_io.error_deg(PHI_B) < 0.1, graph_io.error_deg(PHI_B)
    graph_io.commands_ok()


def test_one_node_per_process_under_launch_names(start_node, ros_node):
    """Launch's ``name=`` renames every node of a process: each process has exactly one."""
    names = {'plant': 'spm_plant', 'kinematics': 'spm_kinematics',
             'controller': 'spm_controller', 'commander': 'spm_commander'}
    for exe in names:
        start_node(exe, ['--ros-args', '-r', f'__node:=renamed_{exe}'])
    want = sorted(f'renamed_{exe}' for exe in names)

    def ours():
        return sorted(n for n, _ in ros_node.get_node_names_and_namespaces()
                      if n.startswith('renamed_'))
    ros_node.spin_until(lambda: ours() == want, 30.0)
    assert ours() == want


def test_status_topics_are_latched_and_typed(start_node, graph_io):
    start_node('plant', [])
    start_node('controller', [])
    start_node('commander', [])
    graph_io.wait(lambda: all(graph_io.status.values()), 30.0, lambda: graph_io.status)
    node = graph_io.node
    for topic in graph_io.status:
        # the graph cache and the data come by different paths: wait for the cache too
        graph_io.wait(lambda: node.get_publishers_info_by_topic(topic), 10.0, topic)
        infos = node.get_publishers_info_by_topic(topic)
        for info in infos:
            assert info.qos_profile.durability.name == 'TRANSIENT_LOCAL', topic
        types = {t for name, names in node.get_topic_names_and_types()
                 if name == '/' + topic for t in names}
        assert types == {itf.topic(topic).type} and types != {'std_msgs/msg/String'}, types
    text = json.dumps(graph_io.status)            # the fields by name: plain Python values
    assert 'np.' not in text and 'float64' not in text, text


@pytest.mark.parametrize('mode', ['realtime', 'lockstep'])
def test_ctrl_c_is_always_clean(start_node, graph_io, tmp_path, mode):
    """SIGINT at a random moment, 10 times per mode: exit code 0, no traceback, no error."""
    rng = random.Random(f'ctrl-c-{mode}')
    lockstep = mode == 'lockstep'
    for round_ in range(10):
        procs = [start_node('record', ['--ros-args', '-p',
                                       f'output:={tmp_path / f"bag{round_}"}']),
                 start_node('kinematics', []),
                 start_node('controller', ['--ros-args', '-p',
                                           f'feedback_reliable:={str(lockstep).lower()}']),
                 start_node('commander', []),
                 start_node('plant', ['--ros-args', '-p', f'mode:={mode}'])]
        # from during the start-up (imports, compiled kernels, discovery) to well into the
        # run; not during the interpreter's own start (before any code of ours runs), which
        # on a loaded machine can take over a second: counted in CPU time, not wall time
        wait_interpreters_started(procs)
        graph_io.node.spin_until(lambda: False, rng.uniform(0.0, 3.0))
        for p in procs:
            p.proc.send_signal(signal.SIGINT)
        for p in procs:
            code = p.stop(timeout=10.0)
            log = p.log()
            assert code == 0, (round_, p.exe, code, log[-2000:])
            for bad in ('Traceback', 'Failed to publish log message', 'SystemError',
                        'KeyboardInterrupt', 'Segmentation'):
                assert bad not in log, (round_, p.exe, bad, log[-2000:])


def test_reset_is_followed_at_once(start_node, ros_node, graph_io):
    """``ros2 service call /reset``: the controller follows the new run, robot back on B."""
    ctrl = start_node('controller', ['--ros-args', '-p', 'controller:=C2'])
    start_node('commander', [])
    plant = start_node('plant', [])
    graph_io.wait(lambda: graph_io.sp.get_subscription_count() > 0 and graph_io.states, 30.0,
                  plant.log)
    graph_io.send_set_point(PHI_B)
    graph_io.reach(PHI_B, tol_deg=0.05)
    invalid = graph_io.status['controller_status']['invalid_messages']
    cli = ros_node.create_client(Trigger, 'reset')
    assert cli.wait_for_service(timeout_sec=10.0)
    fut = cli.call_async(Trigger.Request())
    graph_io.wait(fut.done, 10.0, 'reset service')
    run = fut.result().message.rsplit(' ', 1)[-1]
    graph_io.wait(lambda: graph_io.status['controller_status'].get('run_id') == run, 5.0,
                  ctrl.log)
    graph_io.reach(PHI_B, timeout=5.0)
    # at most the one state the run follower documents: the new run's first state, when it
    # comes before the run's status (two topics, not ordered; seen beside a loaded machine)
    ignored = graph_io.status['controller_status']['invalid_messages'] - invalid
    log = ctrl.log()
    assert ignored == 0 or (ignored == 1 and 'no plant_status names a new run' in log), \
        f'joint_states of the new run were ignored ({ignored}): {log[-2000:]}'
    graph_io.commands_ok()
    assert math.isfinite(graph_io.error_deg(PHI_B))
