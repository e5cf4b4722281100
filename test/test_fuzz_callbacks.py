"""Property-based fuzz of every message callback (hypothesis), nodes built in-process.

Whatever arrives: no exception escapes a callback, and nothing published is NaN or beyond
the thrust limit.
"""
import itertools
import math
import re

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
hypothesis = pytest.importorskip('hypothesis')
from geometry_msgs.msg import Vector3, WrenchStamped  # noqa: E402
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from spm_interfaces.msg import ReferenceSegment  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from spm_control.config import default_robot  # noqa: E402
from spm_control.nodes.command_label import parse_command_label  # noqa: E402
from spm_control.nodes.commander_node import CommanderNode  # noqa: E402
from spm_control.nodes.controller_node import ControllerNode  # noqa: E402
from spm_control.nodes.kinematics_node import KinematicsNode  # noqa: E402
from spm_sim.nodes.plant_node import PlantNode  # noqa: E402

pytestmark = pytest.mark.ros   # every test here runs ROS nodes in this process

FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)
ARRAYS = st.lists(st.one_of(FLOATS, st.sampled_from([0.49, 0.5, 0.0, 1e-9])), max_size=14)
NAMES = st.lists(st.sampled_from(['a1', 'a2', 'a3', 'x', '']), max_size=4)
SETTINGS = settings(max_examples=150, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])
LIMIT = default_robot().motors.force_limit          # [N] robot.yaml


@pytest.fixture(scope='module')
def nodes():
    rclpy.init()
    made = {'controller': ControllerNode(), 'plant': PlantNode(), 'commander': CommanderNode(),
            'kinematics': KinematicsNode()}
    sent = {name: [] for name in made}
    made['controller']._pub_force.publish = sent['controller'].append
    made['plant']._pub_state.publish = sent['plant'].append
    yield made, sent
    for node in made.values():
        node.destroy_node()
    rclpy.try_shutdown()


#: stamps [s] of the good states, each newer than any before (an older one is ignored)
FRESH = itertools.count(100)


def _good_state(sec, nsec=0):
    msg = JointState(name=['a1', 'a2', 'a3'], position=[0.49, 0.5, 0.48], velocity=[0.0] * 3)
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
    return serialize_message(msg)          # the 1 kHz subscriptions are raw


def _reading(sec, nsec=0, force=(0.0, 0.0, 0.0)) -> bytes:
    reading = WrenchStamped()
    reading.header.stamp.sec, reading.header.stamp.nanosec = sec, nsec
    reading.header.frame_id = 'spm_tool'
    reading.wrench.force.x, reading.wrench.force.y, reading.wrench.force.z = force
    return serialize_message(reading)      # the sensor's subscription is raw too


def _state_and_reading(controller, sec, nsec=0) -> None:
    """A good state and the sensor reading of its stamp, as the plant sends them."""
    controller.on_tool_wrench(_reading(sec, nsec))
    controller.on_joint_states(_good_state(sec, nsec))


def _check_force(msgs, answers_sec, answers_nsec=0):
    """Every command is 3 finite thrusts within the limit; one answers the good state."""
    answered = set()
    for m in msgs:
        msg = deserialize_message(m, Float64MultiArray)
        f = np.asarray(msg.data)
        assert f.shape == (3,) and np.all(np.isfinite(f)) and np.abs(f).max() <= LIMIT, f
        answered.add(parse_command_label(msg)[0])
    assert answers_sec * 1_000_000_000 + answers_nsec in answered, (answers_sec, answered)
    msgs.clear()


@SETTINGS
@given(names=NAMES, pos=ARRAYS, vel=ARRAYS, sec=st.integers(-5, 5),
       nsec=st.integers(0, 999_999_999))
def test_controller_joint_states(nodes, names, pos, vel, sec, nsec):
    made, sent = nodes
    msg = JointState(name=names, position=pos, velocity=vel)
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
    made['controller'].on_joint_states(serialize_message(msg))
    fresh = next(FRESH)
    _state_and_reading(made['controller'], fresh, nsec)
    _check_force(sent['controller'], fresh, nsec)


#: bytes of a good state up to its velocities: what the controller reads of it (the empty
#: effort's count, the last 4 bytes, may be missing)
READ_PART = len(_good_state(0)) - 4


def _refused_once(ctrl, before: dict, invalid: int) -> str:
    """The one reason (its kind) by which the controller refused one message since ``before``."""
    grown = {k: n - before.get(k, 0) for k, n in ctrl._problems.counts.items()
             if n != before.get(k, 0)}
    assert ctrl.invalid == invalid + 1 and list(grown.values()) == [1], (ctrl.invalid, grown)
    (kind,) = grown
    assert re.search('[A-Za-z]{3}', kind), kind         # a reason in words, not a number
    return kind


@SETTINGS
@given(data=st.binary(max_size=200), cut=st.integers(0, 120))
def test_controller_joint_states_bytes(nodes, data, cut):
    """Garbage, and good states cut short: refused with a reason, never a crash."""
    made, sent = nodes
    ctrl = made['controller']
    before, invalid = dict(ctrl._problems.counts), ctrl.invalid
    ctrl.on_joint_states(data)
    _refused_once(ctrl, before, invalid)
    short = next(FRESH)
    before, invalid = dict(ctrl._problems.counts), ctrl.invalid
    ctrl.on_tool_wrench(_reading(short))
    ctrl.on_joint_states(_good_state(short)[:cut])
    answered = [parse_command_label(deserialize_message(m, Float64MultiArray))[0]
                for m in sent['controller']]
    if cut < READ_PART:                               # cut short: refused, not answered
        _refused_once(ctrl, before, invalid)
        assert short * 1_000_000_000 not in answered, (cut, answered)
    else:                                             # all it reads is there: answered
        assert ctrl.invalid == invalid and short * 1_000_000_000 in answered, (cut, answered)
    fresh = next(FRESH)
    _state_and_reading(made['controller'], fresh)
    _check_force(sent['controller'], fresh)


@SETTINGS
@given(force=st.tuples(FLOATS, FLOATS, FLOATS), data=st.binary(max_size=120),
       cut=st.integers(0, 100))
def test_controller_tool_wrench(nodes, force, data, cut):
    """Any reading, garbage and readings cut short: refused or kept, never a crash or a NaN."""
    made, sent = nodes
    fresh = next(FRESH)
    made['controller'].on_tool_wrench(_reading(fresh, 0, force))
    made['controller'].on_tool_wrench(data)
    made['controller'].on_tool_wrench(_reading(fresh)[:cut])
    _state_and_reading(made['controller'], fresh)
    _check_force(sent['controller'], fresh)


def test_a_state_waits_for_its_reading_only_when_it_is_not_there(nodes):
    """The plant sends the reading first (answered at once); a late reading is waited for."""
    made, sent = nodes
    ctrl = made['controller']
    sent['controller'].clear()
    fresh = next(FRESH)
    _state_and_reading(ctrl, fresh)               # reading, then state: answered at once
    _check_force(sent['controller'], fresh)
    sub = ctrl._sub_wrench
    sub.get_publisher_count = lambda: 1          # a sensor is publishing
    try:
        late = next(FRESH)
        ctrl.on_joint_states(_good_state(late))   # its reading is not here: it waits
        assert not sent['controller']
        ctrl.on_tool_wrench(_reading(late, 0, (3.0, 0.0, 0.0)))
        _check_force(sent['controller'], late)    # answered when the reading came
        assert ctrl.last_state.wrench[0] == 3.0   # with that reading
    finally:
        del sub.get_publisher_count


#: reference segments of any values, known words or not
REFERENCES = st.builds(
    ReferenceSegment, seq=st.integers(0, 2**32 - 1), t0=FLOATS, duration=FLOATS,
    space=st.sampled_from(['task', 'joint', '', 'sideways']),
    profile=st.sampled_from(['step', 'quintic', 'trapezoid', 'fourier', 'zigzag']),
    start=st.lists(FLOATS, min_size=3, max_size=3), goal=st.lists(FLOATS, min_size=3,
                                                                  max_size=3),
    coefficients=st.lists(FLOATS, max_size=8))


@SETTINGS
@given(msg=REFERENCES)
def test_controller_reference(nodes, msg):
    made, sent = nodes
    made['controller'].on_reference(msg)
    fresh = next(FRESH)
    _state_and_reading(made['controller'], fresh)
    _check_force(sent['controller'], fresh)


@SETTINGS
@given(run_id=st.text(max_size=12), sim_time=FLOATS)
def test_controller_plant_status(nodes, run_id, sim_time):
    from spm_interfaces.msg import PlantStatus
    made, sent = nodes
    made['controller'].on_plant_status(PlantStatus(run_id=run_id, sim_time=sim_time))
    fresh = next(FRESH)
    _state_and_reading(made['controller'], fresh)
    _check_force(sent['controller'], fresh)


@SETTINGS
@given(data=ARRAYS)
def test_plant_force_command(nodes, data):
    made, sent = nodes
    plant = made['plant']
    plant.on_force_command(serialize_message(Float64MultiArray(data=data)))
    plant._advance(1)
    plant.publish_state()
    _check_plant(plant, sent['plant'])


@SETTINGS
@given(data=st.binary(max_size=200), cut=st.integers(0, 60))
def test_plant_force_command_bytes(nodes, data, cut):
    """Garbage, and a good command cut short: refused, the last good thrust kept."""
    made, sent = nodes
    plant = made['plant']
    kept, refused = plant.command.copy(), plant.stats['refused']
    plant.on_force_command(data)
    good = serialize_message(Float64MultiArray(data=[1.0, 2.0, 3.0]))
    plant.on_force_command(good[:cut])
    assert plant.stats['refused'] == refused + 1 + (cut < len(good)), (cut, plant.stats)
    if cut < len(good):
        np.testing.assert_array_equal(plant.command, kept)     # the last good thrust kept
    plant._advance(1)
    plant.publish_state()
    _check_plant(plant, sent['plant'])


def _check_plant(plant, published):
    assert np.all(np.isfinite(plant.plant.applied_force))
    assert np.abs(plant.plant.applied_force).max() <= LIMIT
    assert published
    for m in published:
        state = deserialize_message(m, JointState)
        assert np.all(np.isfinite(state.position)) and np.all(np.isfinite(state.effort))
    published.clear()


@SETTINGS
@given(x=FLOATS, y=FLOATS, z=FLOATS, data=ARRAYS)
def test_commander_set_points(nodes, x, y, z, data):
    made, _ = nodes
    cmd = made['commander']
    cmd.on_setpoint(Vector3(x=x, y=y, z=z))
    cmd.on_joint_setpoint(Float64MultiArray(data=data))
    if cmd.pending is not None:
        goal = np.array(cmd.pending.goal)
        assert np.all(np.isfinite(goal))
        phi = goal if cmd.pending.space == 'task' else None
        if phi is not None:
            from spm_control import kinematics as kin
            assert kin.in_workspace(phi)


@SETTINGS
@given(x=FLOATS, y=FLOATS, z=FLOATS, data=ARRAYS)
def test_kinematics_requests(nodes, x, y, z, data):
    """Every IPK / DPK request is answered: a finite solution, or success false and why."""
    from spm_interfaces.srv import Dpk, Ipk
    made, _ = nodes
    ipk = made['kinematics'].on_ipk(Ipk.Request(phi=Vector3(x=x, y=y, z=z)), Ipk.Response())
    request = Dpk.Request(use_hint=True, hint=Vector3(x=x, y=y, z=z))
    if len(data) == 3:
        request.strokes = data
    dpk = made['kinematics'].on_dpk(request, Dpk.Response())
    for resp, values in ((ipk, [*ipk.strokes, *ipk.theta, *ipk.psi]),
                         (dpk, [v for p in dpk.solutions for v in (p.x, p.y, p.z)])):
        assert all(math.isfinite(v) for v in values), resp
        assert resp.success or resp.reason, resp        # refused: always with the reason
    if dpk.success:
        assert dpk.feasible[dpk.nearest] and dpk.phi == dpk.solutions[dpk.nearest], dpk


def test_kinematics_keeps_no_stamp_of_bytes_it_could_not_read(nodes):
    """A state cut short after its stamp is refused whole: it decides no decimation."""
    made, _ = nodes
    kinematics = made['kinematics']
    published = []
    kinematics._pub_orientation.publish = published.append
    try:
        kinematics.on_joint_states(_good_state(200, 0))
        assert len(published) == 1
        # 200.0105 s: the stamp is readable, the rest is not (cut after the header)
        kinematics.on_joint_states(_good_state(200, 10_500_000)[:24])
        assert kinematics._last_stamp == 200 * 1_000_000_000
        # the first good state of the period [200.01, 200.02) s is the one published
        kinematics.on_joint_states(_good_state(200, 11_000_000))
        assert len(published) == 2
    finally:
        del kinematics._pub_orientation.publish


def _plant_step(ctrl, sec, force):
    """The sensor's reading, then the state of stamp ``sec`` [s] (frame_id empty: the plant's)."""
    ctrl.on_tool_wrench(_reading(sec, 0, (0.0, 0.0, force)))
    msg = JointState(name=['a1', 'a2', 'a3'], position=[0.49, 0.5, 0.48], velocity=[0.0] * 3)
    msg.header.stamp.sec = sec
    ctrl.on_joint_states(serialize_message(msg))


def test_a_new_plant_run_leaves_no_guard_hold_of_the_run_before(nodes):
    """A reset (a new run) while the guard holds: the new run's 0 N reading holds nothing."""
    from spm_interfaces.msg import PlantStatus
    ctrl = nodes[0]['controller']
    ctrl.on_plant_status(PlantStatus(run_id='guard-a', sim_time=0.0))
    for _ in range(3):
        _plant_step(ctrl, next(FRESH), 100.0)             # 100 N > 0.8 x 40 N: tripped
    assert ctrl._guard_shown and 'contact guard' in ctrl._event, ctrl._event
    ctrl.on_plant_status(PlantStatus(run_id='guard-b', sim_time=0.0))   # the reset's status
    _plant_step(ctrl, 1, 0.0)                             # its first state: time went back
    assert ctrl.run == 'guard-b'
    assert not ctrl._guard_shown, ctrl._event
    _plant_step(ctrl, next(FRESH), 0.0)                   # the run the other tests use
    assert ctrl.run == 'guard-b'


def test_a_reset_state_before_its_status_starts_the_run_at_the_next_state(nodes):
    """The two topics are not ordered: the state first is ignored, the next one starts it."""
    from spm_interfaces.msg import PlantStatus
    ctrl = nodes[0]['controller']
    _plant_step(ctrl, next(FRESH), 0.0)
    run, invalid = ctrl.run, ctrl.invalid
    _plant_step(ctrl, 0, 0.0)                             # the new run's state 0, no status yet
    assert ctrl.run == run and ctrl.invalid == invalid + 1
    ctrl.on_plant_status(PlantStatus(run_id=f'{run}-next', sim_time=0.0))
    _plant_step(ctrl, 0, 0.0)                             # re-sent (lockstep): the run starts
    assert ctrl.run == f'{run}-next' and ctrl.invalid == invalid + 1
    assert ctrl.last_stamp == 0.0 and f'following plant run {run + "-next"!r}' in ctrl._event
    _plant_step(ctrl, next(FRESH), 0.0)                   # the run the other tests use
    assert ctrl.run == f'{run}-next'


def test_a_latched_set_force_counts_until_the_first_live_one(nodes):
    """contact_force_setpoint is read latched (the history at a start) and volatile (live)."""
    from std_msgs.msg import Float64
    ctrl = nodes[0]['controller']
    ctrl._setpoint_live = False                     # as started: nothing live yet
    ctrl.on_latched_force_setpoint(Float64(data=12.0))
    assert ctrl.force_setpoint == 12.0              # what a latched writer held
    ctrl.on_contact_force_setpoint(Float64(data=0.0))
    ctrl.on_latched_force_setpoint(Float64(data=30.0))
    assert ctrl.force_setpoint == 0.0               # the latched reader's copies: dropped
