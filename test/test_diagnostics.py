"""/diagnostics: the rules from counters to levels, and each fault's level and message.

The rules are ROS-free (spm_control.diagnostics); the controller's and the recorder's faults
are fed to nodes in this process (a guard trip, a frozen and a silent sensor, a refused topic:
published at the event itself).  On a live graph (a controller and a realtime plant) the
sensor silent and frozen, the guard tripped and the plant killed: each fault's level and
message sent within 1 s of it (the writer's time), and OK again after the recovery.  A
refused topic needs a message type the recorder's typestore lacks, and every type installed
is in it: that one is fed in this process only.
"""
import math
import time
import types

import pytest

from spm_control import diagnostics as diag
from spm_control.diagnostics import ERROR, OK, STALE, WARN

NODE = 'spm_x'


@pytest.mark.parametrize('status, level, words', [
    (diag.loop_timing(NODE, math.nan, math.nan, 1e-3), STALE, 'no update'),
    (diag.loop_timing(NODE, 2e-4, 1e-3, 1e-3), OK, 'within the step'),
    (diag.loop_timing(NODE, 1.5e-3, 1e-3, 1e-3), WARN, 'longer than the step'),
    (diag.watchdog(NODE, False, False, 0, 0.05), STALE, 'no joint_states yet'),
    (diag.watchdog(NODE, True, False, 0, 0.05), OK, 'following'),
    (diag.watchdog(NODE, True, True, 0, 0.05), ERROR, 'holding the gravity thrust'),
    (diag.feedback(NODE, 'joint_states', math.inf, 0.05), STALE, 'no joint_states yet'),
    (diag.feedback(NODE, 'joint_states', 0.01, 0.05), OK, 'joint_states arriving'),
    (diag.feedback(NODE, 'joint_states', 0.2, 0.05), ERROR, 'joint_states silent'),
    (diag.sensor(NODE, ''), OK, 'usable'),
    (diag.sensor(NODE, 'the newest tool_wrench reading is 0.02 s old (stale)'), ERROR,
     'tool_wrench stale'),
    (diag.sensor(NODE, 'frozen: the reading has not changed'), ERROR, 'tool_wrench frozen'),
    (diag.sensor(NODE, '', 'silent'), WARN, 'fault injected: silent'),
    (diag.guard(NODE, False, 40.0), OK, 'released'),
    (diag.guard(NODE, True, 40.0, 'contact guard: |F| 50 N'), ERROR, 'guard holds'),
    (diag.saturation(NODE, [False] * 3, [1.0, 2.0, 3.0], 184.0), OK, 'within the limit'),
    (diag.saturation(NODE, [True, False, False], [184.0, 2.0, 3.0], 184.0), WARN,
     'at its limit'),
    (diag.brakes(NODE, False, False, 0), OK, 'released'),
    (diag.brakes(NODE, True, False, 0), WARN, 'until the first command'),
    (diag.brakes(NODE, True, True, 1), ERROR, 'commands lost'),
    (diag.commands(NODE, 10, 10, 0, math.nan), STALE, 'no unbraked step'),
    (diag.commands(NODE, 1000, 1000, 0, 0.0), OK, 'every step commanded'),
    (diag.commands(NODE, 1000, 900, 0, 0.1), WARN, 'without a fresh command'),
    (diag.recorder(NODE, {'/a': 3}, {}, 2), OK, 'recording'),
    (diag.recorder(NODE, {'/a': 3}, {'/b': 'TypesysError: no'}, 2), ERROR, 'refused: /b'),
])
def test_each_rule_gives_its_documented_level_and_words(status, level, words):
    assert (status.level, words in status.message) == (level, True), status
    assert status.name.startswith(f'{NODE}: '), status
    assert not any(c.isdigit() for c in status.message.replace('/', '')), status.message
    assert all(isinstance(k, str) and isinstance(v, str) for k, v in status.values), status


def test_the_numbers_are_in_the_values_and_a_change_is_a_level_or_a_message():
    a = diag.feedback(NODE, 'joint_states', 0.01, 0.05, invalid=3)
    b = diag.feedback(NODE, 'joint_states', 0.02, 0.05, invalid=3)
    assert dict(a.values)['age'] == '0.01' and dict(a.values)['invalid_messages'] == '3'
    assert a.key() == b.key()                     # only a number moved: no change
    assert a.key() != diag.feedback(NODE, 'joint_states', 0.2, 0.05).key()


def test_the_plant_s_missed_share_is_of_the_last_report_only():
    rclpy = pytest.importorskip('rclpy')
    from spm_sim.nodes.plant_node import PlantNode
    stats = {'steps': 1000, 'fresh_steps': 990, 'braked_steps': 0}
    plant = types.SimpleNamespace(stats=stats, _window=(0, 0, 0), _missed_window=math.nan)
    assert rclpy                                  # the node module needs it; no node made
    PlantNode._new_window(plant)
    assert plant._missed_window == pytest.approx(0.01)
    stats.update(steps=2000, fresh_steps=1490, braked_steps=500)
    PlantNode._new_window(plant)                  # 1000 steps, 500 braked, the rest fresh
    assert plant._missed_window == 0.0


# ------------------------------------------------------------------ nodes in this process
@pytest.fixture
def controller():
    """A controller node in this process; what it publishes on /diagnostics collected."""
    rclpy = pytest.importorskip('rclpy')
    from spm_control.nodes.controller_node import ControllerNode
    rclpy.init(args=['--ros-args', '-p', 'controller:=C3'])
    node = ControllerNode()
    sent = []
    node.diagnostics._pub.publish = sent.append
    node._pub_force.publish = lambda data: None
    yield node, sent
    node.destroy_node()
    rclpy.try_shutdown()


def _state(stamp_ns, a=(0.49, 0.5, 0.48)):
    from sensor_msgs.msg import JointState
    from rclpy.serialization import serialize_message
    msg = JointState(name=['a1', 'a2', 'a3'], position=list(a), velocity=[0.0] * 3)
    msg.header.frame_id = 'run:test'
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    return serialize_message(msg)


def _reading(stamp_ns, force):
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import serialize_message
    msg = WrenchStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = (float(f) for f in force)
    return serialize_message(msg)


def _last(sent, name):
    """Return the newest published status ``name`` (level as an int, message)."""
    for arr in reversed(sent):
        for st in arr.status:
            if st.name == name:
                return ord(st.level), st.message, st.hardware_id
    raise AssertionError(f'{name} never published: {len(sent)} arrays')


class Steps:
    """States every 1 ms of sim time, each with its reading (or none: a silent sensor)."""

    def __init__(self, node):
        self.node, self.t = node, 0

    def run(self, n, force=(0.0, 0.0, 0.0), reading=True):
        for _ in range(n):
            self.t += 1_000_000
            if reading:
                self.node.on_tool_wrench(_reading(self.t, force))
            self.node.on_joint_states(_state(self.t))


@pytest.mark.ros
def test_the_guard_and_a_silent_sensor_are_published_at_the_event(controller):
    from spm_control.nodes.messages import segment_msg
    from spm_control.trajectory import Segment
    node, sent = controller
    steps = Steps(node)
    steps.run(5)
    node.diagnostics.report()                      # what the 1 Hz timer does
    assert _last(sent, 'spm_controller: guard')[:2] == (OK, 'contact guard released')
    assert _last(sent, 'spm_controller: sensor')[0] == OK
    assert _last(sent, 'spm_controller: feedback')[2] == 'spm'        # hardware_id
    n = len(sent)
    steps.run(1, force=(0.0, 0.0, 100.0))          # far above 0.8 x max_contact_force
    assert len(sent) > n, 'no /diagnostics at the trip'
    assert _last(sent, 'spm_controller: guard')[:2] == (ERROR, 'contact guard holds')
    steps.run(5)                                   # the reading is back to 0: a new set
    node.on_reference(segment_msg(Segment(t0=-1.0, duration=0.0, start=(0, 0, 0),
                                          goal=(0.01, 0.0, 0.0), seq=1)))
    steps.run(5)                                   # point releases it
    assert _last(sent, 'spm_controller: guard')[0] == OK
    n = len(sent)
    steps.run(20, reading=False)                   # silent: older than wrench_timeout
    assert len(sent) > n
    level, message, _ = _last(sent, 'spm_controller: sensor')
    assert level == ERROR and message.startswith('tool_wrench') and 'not used' in message
    steps.run(3)
    assert _last(sent, 'spm_controller: sensor')[:2] == (OK, 'tool_wrench usable')


@pytest.mark.ros
def test_a_frozen_sensor_is_published_at_its_verdict(controller):
    from spm_control.nodes.messages import segment_msg
    from spm_control.trajectory import Segment
    node, sent = controller
    steps = Steps(node)
    steps.run(5, force=(0.0, 0.0, 10.0))
    # a goal away from the pose: the PID's integral moves the thrust, the reading stays
    node.on_reference(segment_msg(Segment(t0=-1.0, duration=0.0, start=(0, 0, 0),
                                          goal=(0.05, 0.0, 0.0), seq=1)))
    steps.run(60, force=(0.0, 0.0, 10.0))
    assert node.wrench_monitor.kind == 'frozen', node.wrench_monitor.fault
    want = (ERROR, 'tool_wrench frozen: reading not used')
    assert _last(sent, 'spm_controller: sensor')[:2] == want
    steps.run(3, force=(0.0, 0.0, 10.5))           # it changes: usable again
    assert _last(sent, 'spm_controller: sensor')[0] == OK


@pytest.mark.ros
def test_a_refused_topic_is_an_error_of_the_recorder_at_once(tmp_path):
    rclpy = pytest.importorskip('rclpy')
    from rclpy.qos import QoSProfile
    from spm_control.nodes.recorder_node import RecorderNode
    rclpy.init(args=['--ros-args', '-p', f'output:={tmp_path / "bag"}'])
    try:
        node = RecorderNode()
        sent = []
        node.diagnostics._pub.publish = sent.append
        node.diagnostics.report()
        assert _last(sent, 'spm_recorder: recorder')[:2] == (OK, 'recording')
        node.get_topic_names_and_types = lambda: [('/controller_status',
                                                   ['no_such_pkg/msg/Nothing'])]
        node.get_publishers_info_by_topic = \
            lambda topic: [types.SimpleNamespace(qos_profile=QoSProfile(depth=10))]
        n = len(sent)
        node.discover()
        assert len(sent) == n + 1                  # at the refusal itself
        level, message, _ = _last(sent, 'spm_recorder: recorder')
        assert (level, message) == (ERROR, 'topics refused: /controller_status')
        values = {kv.key: kv.value for kv in sent[-1].status[0].values}
        assert 'no_such_pkg/msg/Nothing' in values['refused /controller_status']
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


# ------------------------------------------------------------------ a live graph
def _set(ros_node, node_name, name, value):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    cli = ros_node.create_client(SetParameters, f'{node_name}/set_parameters')
    assert cli.wait_for_service(timeout_sec=30.0), node_name
    param = Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                      string_value=value))
    fut = cli.call_async(SetParameters.Request(parameters=[param]))
    assert ros_node.spin_until(fut.done, 10.0)
    assert fut.result().results[0].successful, fut.result()


class DiagnosticsSeen:
    """Every /diagnostics status received, with the wall time its array was sent.

    The fault's bound is judged on the writer's time (the DDS source timestamp), never on
    when this process got to a message: a loaded test process lags its queue, and a status
    sent in time must not fail for the reader's lateness.  No 1 kHz topic is read here.
    """

    def __init__(self, node):
        from diagnostic_msgs.msg import DiagnosticArray
        self.node, self.seen = node, []       # (sent [s, time.time()], DiagnosticStatus)
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on, 1000)

    def _on(self, msg, info):
        sent = info['source_timestamp'] * 1e-9
        self.seen += [(sent, st) for st in msg.status]

    def first(self, name, level, since):
        """The first status ``name`` at ``level`` sent at or after ``since``, or None."""
        return next(((t, st) for t, st in self.seen if t >= since and st.name == name
                     and st.level == bytes([level])), None)

    def wait(self, name, level, since, what, timeout=30.0):
        """(sent, status): the first ``name`` at ``level`` sent since ``since`` (spin for it)."""
        assert self.node.spin_until(lambda: self.first(name, level, since) is not None,
                                    timeout), (f'{name} never at level {level} since '
                                               f'{since:.3f} ({what}): {self.newest(name)}')
        return self.first(name, level, since)

    def newest(self, name):
        return next((st for _, st in reversed(self.seen) if st.name == name), None)


#: each fault's status within this of the fault [s of wall time, the writer's]
FAULT_S = 1.0


def _within(seen, name, level, before, after, what, bound=FAULT_S):
    """The status ``name`` reaches ``level`` within ``bound`` of the action done between
    ``before`` and ``after`` [s, time.time()]: the first such one sent since ``before`` was
    sent at most ``bound`` after ``after``.  Returns the status and its delay [s]."""
    sent, st = seen.wait(name, level, before, what)
    assert sent - after <= bound, (f'{what}: {name} at level {level} {sent - after:.3f} s '
                                   f'after it (> {bound} s): {st}')
    return st, sent - after


@pytest.mark.ros
@pytest.mark.slow      # a realtime graph: sensor faults, the guard, the plant killed
def test_faults_of_a_live_graph_within_a_second_and_ok_after(start_node, ros_node):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64
    seen = DiagnosticsSeen(ros_node)
    force = ros_node.create_publisher(Float64, 'contact_force_setpoint',
                                      QoSProfile(depth=10,
                                                 reliability=ReliabilityPolicy.RELIABLE))
    # C4, set force 0 (pure impedance about home); a noisy sensor, so that a frozen one
    # is told at once (spm_control.wrench_monitor)
    ctrl = start_node('controller', ['--ros-args', '-p', 'controller:=C4'])
    noise = '[0.05, 0.05, 0.05, 0.005, 0.005, 0.005]'
    plant = start_node('plant', ['--ros-args', '-p', f'sensor_noise:={noise}'])
    start = time.time()
    seen.wait('spm_plant: brakes', OK, start, plant.log, 60.0)
    for concern in ('feedback', 'watchdog', 'sensor', 'guard'):
        seen.wait(f'spm_controller: {concern}', OK, start, ctrl.log)
    assert seen.newest('spm_controller: feedback').hardware_id == 'spm'
    delays = {}

    def fault(what, act, name, level, words, undo, also=None):
        """act(): ``name`` at ``level`` (its message with ``words``) and ``also`` (name,
        level) within FAULT_S; undo(): ``name`` OK again within FAULT_S."""
        before = time.time()
        act()
        after = time.time()
        st, delays[what] = _within(seen, name, level, before, after, what)
        assert words in st.message and st.hardware_id == 'spm', (what, st)
        if also is not None:
            _, delays[f'{what}: {also[0]}'] = _within(seen, *also, before, after, what)
        before = time.time()
        undo()
        _, delays[f'{what}, over'] = _within(seen, name, OK, before, time.time(),
                                             f'{what} over')

    # the sensor silent, then frozen: the controller does not use the reading (ERROR, on
    # the stamps' sim time), the plant says it injects (WARN); each OK again once over
    for kind, words in (('silent', 'reading not used'),
                        ('frozen', 'tool_wrench frozen: reading not used')):
        fault(kind, lambda k=kind: _set(ros_node, 'spm_plant', 'sensor_fault', k),
              'spm_controller: sensor', ERROR, words,
              lambda: _set(ros_node, 'spm_plant', 'sensor_fault', 'none'),
              also=('spm_plant: sensor', WARN))
    # the guard: a set force above max_contact_force (40 N) is held at it, ERROR at once
    assert ros_node.spin_until(lambda: force.get_subscription_count() > 0, 30.0)
    seen.wait('spm_controller: guard', OK, time.time() - 0.5, ctrl.log)
    fault('guard', lambda: force.publish(Float64(data=60.0)), 'spm_controller: guard',
          ERROR, 'contact guard holds', lambda: force.publish(Float64(data=0.0)))

    # the plant killed: no joint_states (ERROR, the watchdog holds), then a new plant
    killed = time.time()
    plant.proc.kill()
    plant.proc.wait(5.0)
    st, delays['killed: feedback'] = _within(seen, 'spm_controller: feedback', ERROR, killed,
                                             time.time(), 'plant killed')
    assert st.message == 'joint_states silent', st
    _, delays['killed: watchdog'] = _within(seen, 'spm_controller: watchdog', ERROR, killed,
                                            time.time(), 'the hold')
    restarted = time.time()
    plant = start_node('plant', ['--ros-args', '-p', f'sensor_noise:={noise}'])
    seen.wait('spm_plant: brakes', OK, restarted, plant.log, 60.0)
    # OK again once the new plant streams (how soon after its start is load: reported, the
    # new process's start-up in it, not bounded)
    for concern in ('feedback', 'watchdog'):
        sent, _ = seen.wait(f'spm_controller: {concern}', OK, restarted, ctrl.log)
        delays[f'back after the restart: {concern}'] = sent - restarted
    print('delays [s, writer time]', {k: round(v, 3) for k, v in delays.items()})
