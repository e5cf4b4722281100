"""End to end on the live graph, as a user would (docs/identification.md, "End to end on the
live graph"): the graph runs in realtime on a robot its model does not know (a secret robot
of ``make identify``), the excitation is recorded from it by the recorder node, ``identify``
reads the bag, the controller is restarted with ``robot_file:=identified.yaml`` (the model is
read at start-up, never swapped live), and C5 tracks a fast move better than with the nominal
model, on the same plant that never stopped."""
import subprocess

import numpy as np
import pytest

pytest.importorskip('rclpy')
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402

from conftest import EXE_DIR  # noqa: E402
from spm_control.nodes.messages import recorder_fields, segment_msg  # noqa: E402
from spm_control.nodes.qos import publisher, subscription  # noqa: E402
from spm_control.tools.bagplot import read_bag  # noqa: E402
from spm_control.tools.case_study import excitation_plan  # noqa: E402
from spm_control.tools.identify_proof import (FAST_MOVE_DEG, FAST_MOVE_TIME,  # noqa: E402
                                              robot_yaml, secret_robot)
from spm_control.trajectory import Segment  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]

#: the secret robot of this test (make identify's draw of seed 13: no other test's)
SEED = 13
#: the excitation's reference seq (the commander's own count from 1 stays below it)
EXCITATION_SEQ = 1000
#: how long a move is watched after its start [s] of sim time: the quintic, then at rest
WATCH = 1.2
#: the identified model's RMS tracking error over the fast moves, at most this fraction of
#: the nominal model's. In the ROS-free loop (make identify, lockstep) the fraction is 0.12
#: (0.0115 / 0.093 deg); realtime adds the same late-command error to both, which a loaded
#: machine makes larger: half is what the model alone explains with room for it
TRACKING_FRACTION = 0.5


def _set(ros_node, node_name, name, **value):
    """Set a string parameter of a node as ``ros2 param set`` does; its result."""
    cli = ros_node.create_client(SetParameters, f'{node_name}/set_parameters')
    assert cli.wait_for_service(timeout_sec=30.0), node_name
    param = Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                      **value))
    fut = cli.call_async(SetParameters.Request(parameters=[param]))
    assert ros_node.spin_until(fut.done, 20.0)
    ros_node.destroy_client(cli)
    return fut.result().results[0]


def _sim_now(io) -> float:
    """Sim time [s] of the newest plant state seen."""
    st = io.plant_states()[-1].header.stamp
    return st.sec + st.nanosec * 1e-9


def _send(io, goal) -> float:
    """Send ``goal`` [rad] once (the commander: quintic in FAST_MOVE_TIME), watch it WATCH s.

    Once, not until acknowledged: a second copy would be a second segment, started mid-move.
    Returns the t0 [s] the controller follows it from.
    """
    from geometry_msgs.msg import Vector3
    io.wait(lambda: io.sp.get_subscription_count() > 0, 30.0, 'the commander reads no setpoint')
    seq = io.status['commander_status'].get('seq', 0)
    io.sp.publish(Vector3(x=float(goal[0]), y=float(goal[1]), z=float(goal[2])))
    io.wait(lambda: io.status['commander_status'].get('seq', 0) > seq
            and io.status['controller_status'].get('reference_seq')
            == io.status['commander_status']['seq'], 30.0,
            lambda: f'the set point was not taken: {io.status}')
    assert io.status['commander_status']['seq'] == seq + 1, io.status['commander_status']
    t0 = io.status['controller_status']['reference_t0']
    io.wait(lambda: _sim_now(io) >= t0 + WATCH, 60.0,
            lambda: f'sim time stuck at {_sim_now(io)} s (move from {t0} s)')
    return t0


def _tracking(sig, t0, start, goal) -> dict:
    """The move from ``start`` to ``goal`` [rad] at ``t0`` [s] in a bag's signals: its errors.

    RMS over the move of |phi - phi_ref| [deg] (phi: DPK of the recorded strokes; the secret
    robot's geometry is the nominal one) against the quintic the controller follows, and the
    final error [deg]: worst axis of the mean pose over the last 0.2 s of the WATCH s.
    """
    seg = Segment(t0=t0, duration=FAST_MOVE_TIME, start=tuple(start), goal=tuple(goal),
                  profile='quintic')
    during = (sig.t > t0) & (sig.t <= t0 + FAST_MOVE_TIME)
    assert during.sum() > 0.3 * FAST_MOVE_TIME / 1e-3, (during.sum(), t0, sig.t[[0, -1]])
    ref = np.array([seg.sample(float(t))[0] for t in sig.t[during]])
    err = np.linalg.norm(sig.phi[during] - ref, axis=1)
    rest = (sig.t > t0 + WATCH - 0.2) & (sig.t <= t0 + WATCH)
    return {'rms_deg': float(np.degrees(np.sqrt(np.mean(err ** 2)))),
            'final_deg': float(np.degrees(np.abs(sig.phi[rest].mean(axis=0) - goal).max())),
            'states': int(during.sum())}


def _moves(io, start_node, rec_status, bag) -> dict:
    """Out (FAST_MOVE_DEG) and back home, each a fast move, recorded to ``bag``; the RMS over
    both, the worse final error, each move's numbers."""
    goal, home = np.radians(FAST_MOVE_DEG), np.zeros(3)
    rec = _record(io, start_node, rec_status, bag)
    t_out, t_back = _send(io, goal), _send(io, home)
    assert rec.stop(timeout=20.0) == 0, rec.log()[-2000:]        # the bag is closed
    sig = read_bag(bag)
    out, back = _tracking(sig, t_out, home, goal), _tracking(sig, t_back, goal, home)
    return {'rms_deg': float(np.hypot(out['rms_deg'], back['rms_deg']) / np.sqrt(2.0)),
            'final_deg': max(out['final_deg'], back['final_deg']), 'out': out, 'back': back}


def _record(io, start_node, rec_status, bag):
    """Start a recorder into ``bag``; return it once it writes joint_states."""
    rec = start_node('record', ['--ros-args', '-p', f'output:={bag}'])
    io.wait(lambda: rec_status.get('bag', '').rstrip('/').endswith(bag.name)
            and rec_status.get('counts', {}).get('/joint_states', 0) > 0, 60.0,
            lambda: f'the recorder records nothing: {rec_status} {rec.log()[-2000:]}')
    return rec


def test_the_identified_model_from_a_live_bag_makes_c5_track_better(
        start_node, ros_node, graph_io, tmp_path):
    io = graph_io
    secret = tmp_path / 'secret.yaml'
    secret.write_text(robot_yaml(secret_robot(SEED)))
    plan = excitation_plan('E', SEED)
    # the graph of the launch, one process per node (composed:=false), realtime; the plant
    # is the robot (its encoders as case E assumes them)
    start_node('kinematics', [])
    start_node('commander', ['--ros-args', '-p', 'profile:=quintic',
                             '-p', f'duration:={FAST_MOVE_TIME}'])
    ctrl = start_node('controller', ['--ros-args', '-p', 'controller:=C3'])
    plant = start_node('plant', ['--ros-args', '-p', f'robot_file:={secret}',
                                 '-p', f'encoder_resolution:={plan["encoder_resolution"]}',
                                 '-p', f'encoder_noise:={plan["encoder_noise"]}',
                                 '-p', f'seed:={SEED}'])
    io.wait(lambda: io.status['plant_status'].get('brake') is False and io.plant_states(),
            60.0, lambda: f'the loop did not start: {plant.log()[-2000:]}')

    # 1. record the excitation: the recorder, then the excitation segment (t0 < 0: now)
    rec_status = {}
    subscription(ros_node, 'recorder_status',
                 lambda m: rec_status.update(recorder_fields(m)))
    bag = tmp_path / 'E'
    rec = _record(io, start_node, rec_status, bag)
    seg = Segment.from_array(plan['segment'])
    seg = Segment(t0=-1.0, duration=seg.duration, start=(0.0, 0.0, 0.0), goal=(0.0, 0.0, 0.0),
                  profile='fourier', coefficients=seg.coefficients, seq=EXCITATION_SEQ)
    pub = publisher(ros_node, 'reference')
    io.wait(lambda: pub.get_subscription_count() > 0, 30.0, 'no controller reads reference')
    pub.publish(segment_msg(seg))
    io.wait(lambda: io.status['controller_status'].get('reference_seq') == EXCITATION_SEQ,
            20.0, lambda: f'the excitation was not taken: {io.status["controller_status"]}')
    t0 = io.status['controller_status']['reference_t0']
    end = t0 + seg.duration + 0.5             # case E's tail at rest
    io.wait(lambda: _sim_now(io) >= end, 120.0, lambda: f'sim time stuck at {_sim_now(io)}')
    assert rec.stop(timeout=20.0) == 0, rec.log()[-2000:]        # the bag is closed
    ros_node.destroy_publisher(pub)

    # 2. identify the bag
    res = subprocess.run([str(EXE_DIR / 'identify'), str(bag), '--out', str(tmp_path / 'id')],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    identified = tmp_path / 'id' / 'identified.yaml'
    assert identified.exists(), res.stdout[-2000:]

    # 3. C5 with the nominal model (a live switch), the fast moves
    assert _set(ros_node, 'spm_controller', 'controller', string_value='C5').successful
    io.wait(lambda: io.status['controller_status'].get('controller') == 'C5', 20.0,
            lambda: f'no switch to C5: {io.status["controller_status"]}')
    ros_node.spin_until(lambda: False, 0.5)               # the blended switch is over
    nominal = _moves(io, start_node, rec_status, tmp_path / 'nominal')

    # 4. the controller restarted with the identified model (read at start-up); the plant
    # brakes while no controller commands and the new one takes over from the measured pose
    old = io.status['controller_status']['id']
    assert ctrl.stop(timeout=20.0) == 0, ctrl.log()[-2000:]
    start_node('controller', ['--ros-args', '-p', 'controller:=C5',
                              '-p', f'robot_file:={identified}'])
    io.wait(lambda: io.status['controller_status'].get('id', old) != old
            and io.status['plant_status'].get('brake') is False, 60.0,
            lambda: f'the new controller did not take over: {io.status}')
    ros_node.spin_until(lambda: False, 0.5)
    fitted = _moves(io, start_node, rec_status, tmp_path / 'identified')

    io.commands_ok()
    report = f'nominal {nominal}, identified {fitted}'
    assert fitted['rms_deg'] <= TRACKING_FRACTION * nominal['rms_deg'], report
    # at rest the model's gravity and friction decide the error: the nominal one misses the
    # secret robot's, the identified one has them
    assert fitted['final_deg'] < nominal['final_deg'], report
    print(report)
