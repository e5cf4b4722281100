"""Two robots in one ROS graph: namespaces keep their topics apart, frame_prefix their frames.

Two composed graphs in one domain, ``/left`` (C3, free space) and ``/right`` (C4 pressing on
the plane), one recorder recording both: each reaches its own goal, no message of one
reaches the other (every endpoint of a robot's nodes is under its namespace, or one of the
shared absolute topics; each controller follows its own plant's run), ``/tf`` carries both
trees apart (``left_*``, ``right_*``) and ``/tf_static`` each robot's plane frame; ``plot``
gives each robot its own metrics from the one bag.
"""
import json
import math

import numpy as np
import pytest

from conftest import GraphIo
from spm_control.config import contact_cases
from spm_control.interface import recorded_topics
from spm_sim.contact_case import case_environment, case_poses

pytestmark = [pytest.mark.ros, pytest.mark.slow]     # two realtime graphs and a recorder

PHI_LEFT = np.radians([-10.0, 8.0, 5.0])
#: the graph's shared topics (absolute by convention): TF, ROS's own, the clock, health
SHARED = {'/tf', '/tf_static', '/parameter_events', '/rosout', '/clock', '/diagnostics'}
FORCE = 20.0


def _robot_io(ros_node, namespace: str) -> GraphIo:
    """A GraphIo whose relative topics are the robot's (a node in its namespace)."""
    import rclpy
    node = rclpy.create_node(f'two_robots_{namespace}', namespace=f'/{namespace}',
                             context=ros_node.context)
    ros_node.executor.add_node(node)
    node.spin_until = ros_node.spin_until
    return GraphIo(node)


def _endpoints(ros_node, namespace: str) -> set:
    out = set()
    for name, ns in ros_node.get_node_names_and_namespaces():
        if ns != f'/{namespace}' or not name.startswith('spm_'):
            continue
        for get in (ros_node.get_publisher_names_and_types_by_node,
                    ros_node.get_subscriber_names_and_types_by_node):
            out |= {topic for topic, _ in get(name, ns)}
    return out


def test_two_robots_keep_apart_reach_their_goals_and_one_recorder_records_both(
        start_node, ros_node, tmp_path):
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from spm_interfaces.msg import RecorderStatus
    from std_msgs.msg import Float64

    from spm_control.nodes.messages import recorder_fields
    from tf2_msgs.msg import TFMessage
    env = case_environment(1e4)
    approach, _ = case_poses(contact_cases()['C'], env)
    plane = ['-p', 'environment:=plane', '-p', 'env_stiffness:=10000.0']   # robot.yaml's
    left = start_node('graph', ['--ros-args', '-r', '__ns:=/left', '-p', 'frame_prefix:=left_',
                                '-p', 'controller:=C3'])
    right = start_node('graph', ['--ros-args', '-r', '__ns:=/right', '-p',
                                 'frame_prefix:=right_', '-p', 'controller:=C4',
                                 '-p', 'publish_clock:=false', *plane])   # one sim clock
    # one recorder, both robots: each one's default topics under its namespace
    topics = sorted({t if t.startswith('/') else f'/{ns}/{t}' for ns in ('left', 'right')
                     for t in recorded_topics()})
    bag = tmp_path / 'bag'
    recorder = start_node('record', ['--ros-args', '-p', f'output:={bag}',
                                     '-p', f'topics:=[{",".join(topics)}]'])
    io = {ns: _robot_io(ros_node, ns) for ns in ('left', 'right')}
    frames, wrench = set(), []
    best_effort = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    ros_node.create_subscription(
        TFMessage, '/tf', lambda m: frames.update(
            f for t in m.transforms for f in (t.header.frame_id, t.child_frame_id)),
        best_effort)
    static = {}                # /tf_static: each robot's latched message, by its root
    # four latched writers (each robot's fixed frames and plane): a reader's history must
    # hold them all until taken (tf2_ros's static listener asks for 100), depth 1 drops some
    ros_node.create_subscription(
        TFMessage, '/tf_static', lambda m: static.update(
            {t.child_frame_id: t for t in m.transforms}),
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL))
    ros_node.create_subscription(WrenchStamped, '/right/tool_wrench', wrench.append,
                                 best_effort)
    for ns, proc in (('left', left), ('right', right)):
        io[ns].wait(lambda ns=ns: io[ns].status['plant_status'].get('brake') is False, 90.0,
                    lambda proc=proc: f'{proc.exe} did not start: {proc.log()[-2000:]}')
    # the recorder's own counts (recorder_status): what it has written so far
    written = {}
    ros_node.create_subscription(
        RecorderStatus, 'recorder_status',
        lambda m: written.update(recorder_fields(m)['counts']), latched)
    wanted = [f'/{ns}/{t}' for ns in ('left', 'right')
              for t in ('joint_states', 'controller_state', 'reference', 'tool_wrench')]

    def recorded(names):
        return lambda: all(written.get(t, 0) > 0 for t in names)
    io['left'].wait(recorded([t for t in wanted if 'reference' not in t]), 60.0,
                    lambda: f'the recorder does not record both robots: {written}')
    io['left'].send_set_point(PHI_LEFT)
    io['right'].send_set_point(approach)
    io['left'].reach(PHI_LEFT, timeout=60.0)
    io['right'].reach(approach, timeout=60.0, tol_deg=0.5)
    press = ros_node.create_publisher(Float64, '/right/contact_force_setpoint', latched)
    press.publish(Float64(data=FORCE))

    def pressing():
        if len(wrench) < 200:
            return False
        forces = [math.dist((0, 0, 0), (w.wrench.force.x, w.wrench.force.y, w.wrench.force.z))
                  for w in wrench[-200:]]
        return abs(np.mean(forces) - FORCE) < 2.0
    io['right'].wait(pressing, 120.0, lambda: f'C4 does not press {FORCE} N: '
                     f'{io["right"].status["controller_status"]}')
    # both still where they were sent, the left one untouched by the right one's press
    assert io['left'].error_deg(PHI_LEFT) < 0.5
    assert wrench[-1].header.frame_id == 'right_spm_tool'
    # no message of one reaches the other: every endpoint of a robot's node is its own
    for ns, other in (('left', 'right'), ('right', 'left')):
        ends = _endpoints(ros_node, ns)
        assert f'/{ns}/joint_states' in ends, ends
        assert all(t.startswith(f'/{ns}/') or t in SHARED for t in ends), (ns, sorted(ends))
    clocks = {(i.node_namespace, i.node_name)
              for i in ros_node.get_publishers_info_by_topic('/clock')}
    assert clocks == {('/left', 'spm_plant')}, clocks
    assert io['left'].status['controller_status'].get('controller') == 'C3'
    assert io['right'].status['controller_status'].get('controller') == 'C4'
    # one TF tree, two robots: every frame named by its robot
    assert any(f.startswith('left_') for f in frames), frames
    assert any(f.startswith('right_') for f in frames), frames
    assert all(f.startswith(('left_', 'right_')) for f in frames), frames
    # each robot's plane in its own frame: the right one's is the plane it presses on
    from spm_control import visual
    for ns in ('left', 'right'):
        plant = io[ns].status['plant_status']
        io[ns].wait(lambda ns=ns: f'{ns}_spm_environment' in static, 10.0, lambda: sorted(static))
        t = static[f'{ns}_spm_environment']
        assert t.header.frame_id == f'{ns}_spm_base'
        xyz = [t.transform.translation.x, t.transform.translation.y, t.transform.translation.z]
        np.testing.assert_allclose(visual.view_frame() @ xyz, plant['plane_point'], atol=1e-12)
    assert io['right'].status['plant_status']['environment'] == 'plane'
    assert io['left'].status['plant_status']['environment'] == 'none'
    # each controller follows its own plant's run (plant_status names it: none crossed over)
    runs = {ns: io[ns].status['plant_status']['run_id'] for ns in ('left', 'right')}
    assert runs['left'] != runs['right'], runs
    for ns in ('left', 'right'):
        assert io[ns].status['controller_status']['run_id'] == runs[ns], (ns, runs)
    io['left'].commands_ok()
    io['right'].commands_ok()
    io['left'].wait(recorded(wanted), 30.0, lambda: f'the recorder missed a topic: {written}')
    assert recorder.stop(timeout=30.0) == 0, recorder.log()[-2000:]
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    for ns in ('left', 'right'):
        for t in ('joint_states', 'controller_state', 'reference', 'tool_wrench'):
            assert counts.get(f'/{ns}/{t}', 0) > 0, counts
    for proc in (left, right):
        assert proc.alive(), f'{proc.exe} exited with {proc.returncode}: {proc.log()[-2000:]}'
        code = proc.stop(timeout=15.0)
        assert code == 0, f'{proc.exe} stopped with exit code {code}: {proc.log()[-2000:]}'
    # plot: each robot its own metrics, from the one bag
    from spm_control.tools.bagplot import main as plot
    assert plot([str(bag), '--labels', 'two', '--out', str(tmp_path / 'plots')]) == 0
    metrics = json.loads((tmp_path / 'plots' / 'metrics.json').read_text())
    assert set(metrics) == {'two_left', 'two_right'}, metrics
    left_step = metrics['two_left']['steps'][0]
    assert left_step['final_error_deg'] < 0.5, left_step
    assert 'presses' in metrics['two_right'] and 'presses' not in metrics['two_left']
    assert metrics['two_right']['presses'][0]['force_setpoint'] == FORCE
