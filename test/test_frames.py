"""The frames, the URDF and tf2_msgs: the URDF checked against the kinematics, not only parsed."""
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from spm_control import frames, kinematics as kin, urdf, visual
from spm_control.config import default_robot

ROOT = Path(__file__).resolve().parents[1]
TFMESSAGE_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'


def workspace_poses(n: int, seed: int = 28) -> np.ndarray:
    """``n`` user-frame orientations [rad] drawn uniformly in +-0.45 rad, in the workspace."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        phi = rng.uniform(-0.45, 0.45, 3)
        if kin.in_workspace(phi):
            out.append(phi)
    return np.array(out)


def rpy_matrix(rpy) -> np.ndarray:
    """URDF's fixed-axis roll, pitch, yaw: Rz(yaw) Ry(pitch) Rx(roll) (written here anew)."""
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def angle_between(a, b) -> float:
    """Angle [rad] of the rotation a b^T, precise near 0 (arcsin of its axial vector)."""
    d = a @ b.T
    v = 0.5 * np.array([d[2, 1] - d[1, 2], d[0, 2] - d[2, 0], d[1, 0] - d[0, 1]])
    return math.asin(min(1.0, float(np.linalg.norm(v)))) if np.trace(d) > 1 else math.pi


def parsed_urdf():
    parser = pytest.importorskip('urdf_parser_py.urdf')
    return parser.URDF.from_xml_string(urdf.URDF_FILE.read_text())


def urdf_forward_kinematics(model, values: dict) -> dict:
    """Every link's (R, p) in the root from the parsed URDF's joints (its own FK)."""
    poses = {model.get_root(): (np.eye(3), np.zeros(3))}
    pending = list(model.joints)
    while pending:
        for j in list(pending):
            if j.parent not in poses:
                continue
            r0, p0 = poses[j.parent]
            r = rpy_matrix(j.origin.rpy)
            p = np.asarray(j.origin.xyz, float)
            q = values.get(j.name, 0.0)
            axis = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), float)
            if j.type == 'revolute':
                r = r @ frames.axis_rotation(axis, q)
            elif j.type == 'prismatic':
                p = p + r @ (q * axis)
            poses[j.child] = (r0 @ r, p0 + r0 @ p)
            pending.remove(j)
    return poses


def test_the_installed_urdf_is_what_the_generator_writes():
    assert urdf.URDF_FILE.read_text() == urdf.urdf_text(), \
        'config/spm.urdf is stale: python -m spm_control.urdf --write'
    installed = ROOT / 'install/spm_control/share/spm_control/urdf/spm.urdf'
    if installed.exists():
        assert installed.read_text() == urdf.urdf_text()


def test_the_urdf_is_one_tree_of_the_frames_with_every_joint_value_named():
    model = parsed_urdf()
    tree = frames.joints()
    assert model.get_root() == frames.BASE
    assert sorted(link.name for link in model.links) == sorted(frames.frame_names(tree))
    assert {j.name: (j.type, j.parent, j.child) for j in model.joints} == \
        {j.name: (j.kind, j.parent, j.child) for j in tree}
    moving = {j.name for j in model.joints if j.type != 'fixed'}
    assert moving == set(frames.joint_values(np.zeros(3)))
    assert frames.TOOL in frames.frame_names(tree) and frames.TIP in frames.frame_names(tree)


def test_urdf_chain_gives_the_kinematics_rotation_and_tip_at_200_poses():
    model = parsed_urdf()
    robot = default_robot()
    g = robot.geometry
    w = visual.view_frame(g)
    tip_home = robot.tool.tip_home(g.user_frame)
    flange_home = robot.tool.flange_home(g.user_frame)
    worst_rot = worst_pos = 0.0
    for phi in workspace_poses(200):
        poses = urdf_forward_kinematics(model, frames.joint_values(phi))
        rot = kin.base_rotation(phi, g)                   # eq. (8), base frame O
        r_platform, _ = poses[frames.PLATFORM]
        worst_rot = max(worst_rot, angle_between(w @ r_platform @ w.T, rot))
        worst_pos = max(worst_pos, np.abs(poses[frames.TIP][1] - (rot @ tip_home) @ w).max(),
                        np.abs(poses[frames.TOOL][1] - (rot @ flange_home) @ w).max())
        # the tool frame is the sensor's: its axes turn with the platform
        sensor = w.T @ rot @ robot.tool.sensor_axes(g.user_frame)
        worst_rot = max(worst_rot, angle_between(poses[frames.TOOL][0], sensor))
    assert worst_rot <= 1e-9 and worst_pos <= 1e-9, (worst_rot, worst_pos)


def test_urdf_leg_links_are_the_kinematics_bodies_at_200_poses():
    model = parsed_urdf()
    g = default_robot().geometry
    worst = 0.0
    for phi in workspace_poses(200, seed=5):
        poses = urdf_forward_kinematics(model, frames.joint_values(phi))
        pose = visual.robot_pose(phi, g)
        for i in frames.LEGS:
            slider, link1, link2 = (poses[n] for n in frames.leg_links(i))
            e = pose.axis_dirs[i - 1]
            n = (pose.knee[i - 1] - pose.slider[i - 1]) / pose.b[i - 1]
            worst = max(worst,
                        np.abs(slider[1] - pose.slider[i - 1]).max(),
                        np.abs(link1[1] - pose.slider[i - 1]).max(),
                        np.abs(link2[1] - pose.knee[i - 1]).max(),
                        np.abs(link2[1] + link2[0] @ [0, 0, -g.c] - pose.ujoint[i - 1]).max(),
                        np.abs(slider[0][:, 2] - e).max(),      # the slider only translates
                        np.abs(slider[0] - poses[frames.BASE][0] @ frames.leg_home_axes(g)[
                            i - 1]).max(),
                        np.abs(link1[0][:, 0] - n).max(),       # link 1 along n_i, about e_i
                        np.abs(link1[0][:, 2] - e).max(),
                        np.abs(link2[0] - link1[0]).max())
    assert worst <= 1e-9, worst


def test_tf_transforms_compose_to_the_frames_poses():
    tree = frames.joints()
    values = frames.joint_values([0.2, -0.1, 0.3])
    edges = frames.moving_transforms(values, tree) + frames.static_transforms(tree)
    assert len(edges) == len(tree)
    assert len({child for _, child, _, _ in edges}) == len(edges)   # one parent per frame
    poses = frames.frame_poses(values, tree)
    for parent, child, r, p in edges:
        r0, p0 = poses[parent]
        assert np.allclose(r0 @ r, poses[child][0], atol=1e-12)
        assert np.allclose(p0 + r0 @ p, poses[child][1], atol=1e-12)


def test_urdf_rpy_reads_back_every_rotation():
    rng = np.random.default_rng(1)
    for _ in range(200):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        q *= np.sign(np.linalg.det(q))
        assert np.abs(rpy_matrix(urdf.rpy_of(q)) - q).max() < 1e-12
    for special in (np.diag([1.0, -1.0, -1.0]), np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.]])):
        assert np.abs(rpy_matrix(urdf.rpy_of(special)) - special).max() < 1e-12


# ------------------------------------------------------------------ tf2_msgs
def test_tfmessage_fields_and_type_hash_are_the_jazzy_ones():
    pytest.importorskip('rclpy')
    from tf2_msgs.msg import TFMessage
    assert TFMessage.get_fields_and_field_types() == {
        'transforms': 'sequence<geometry_msgs/TransformStamped>'}
    from ament_index_python.packages import get_package_share_directory
    description = json.loads((Path(get_package_share_directory('tf2_msgs'))
                              / 'msg' / 'TFMessage.json').read_text())
    hashes = {h['type_name']: h['hash_string'] for h in description['type_hashes']}
    assert hashes['tf2_msgs/msg/TFMessage'] == TFMESSAGE_HASH


def test_tfmessage_round_trips_through_the_serialiser():
    pytest.importorskip('rclpy')
    from rclpy.serialization import deserialize_message, serialize_message
    from tf2_msgs.msg import TFMessage

    from spm_control.nodes.tf_publisher import transform_msg
    tree = frames.joints()
    edges = frames.moving_transforms(frames.joint_values([0.1, 0.2, -0.3]), tree)
    msg = TFMessage(transforms=[transform_msg(*e, 12, 345) for e in edges])
    back = deserialize_message(serialize_message(msg), TFMessage)
    assert back == msg and len(back.transforms) == len(edges)
    assert back.transforms[0].header.stamp.nanosec == 345


def test_tf2_msgs_check_fails_loudly_on_a_wrong_type():
    env = dict(os.environ, AMENT_PREFIX_PATH='/nonexistent')
    out = subprocess.run([sys.executable, str(ROOT / 'scripts/which_tf2_msgs.py'), 'check'],
                         capture_output=True, text=True, env=env, timeout=60)
    assert out.returncode == 1 and 'tf2_msgs is not usable' in out.stderr, out


def test_tf2_msgs_check_says_which_it_uses(tmp_path):
    pytest.importorskip('rclpy')
    out = subprocess.run([sys.executable, str(ROOT / 'scripts/which_tf2_msgs.py'), 'check'],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and TFMESSAGE_HASH[:15] in out.stdout, out
    # a tf2_msgs of another prefix (a ROS install) is used as it is: colcon skips ours
    fake = tmp_path / 'share/ament_index/resource_index/packages/tf2_msgs'
    fake.parent.mkdir(parents=True)
    fake.touch()
    env = dict(os.environ, AMENT_PREFIX_PATH=f'{tmp_path}:{os.environ.get("AMENT_PREFIX_PATH")}')
    out = subprocess.run([sys.executable, str(ROOT / 'scripts/which_tf2_msgs.py'), 'which'],
                         capture_output=True, text=True, env=env, timeout=60)
    assert out.stdout.strip() == '--packages-skip tf2_msgs' and str(tmp_path) in out.stderr
    # a wrong definition (another hash) is refused
    (tmp_path / 'share/tf2_msgs/msg').mkdir(parents=True)
    (tmp_path / 'share/tf2_msgs/msg/TFMessage.json').write_text(json.dumps({'type_hashes': [
        {'type_name': 'tf2_msgs/msg/TFMessage', 'hash_string': 'RIHS01_00'}]}))
    out = subprocess.run([sys.executable, str(ROOT / 'scripts/which_tf2_msgs.py'), 'check'],
                         capture_output=True, text=True, env=env, timeout=60)
    assert out.returncode == 1 and 'RIHS01_00' in out.stderr, out


def test_the_fast_tf_path_is_the_joints_transforms():
    tree = frames.joints()
    fast = frames.MovingPoses(tree)
    for phi in workspace_poses(50, seed=9):
        values = frames.joint_values(phi)
        rows = fast(values)
        for row, (parent, child, r, p) in zip(rows, frames.moving_transforms(values, tree)):
            q = visual.quaternion_xyzw(r)
            assert np.abs(row[:3] - p).max() < 1e-12
            assert min(np.abs(row[3:] - q).max(), np.abs(row[3:] + q).max()) < 1e-12


def test_tf_bytes_are_what_rclpy_serialises():
    pytest.importorskip('rclpy')
    from rclpy.serialization import deserialize_message
    from tf2_msgs.msg import TFMessage

    from spm_control.nodes.tf_publisher import transform_msg
    from spm_control.nodes.wire import encode_tf_message
    tree = frames.joints()
    fast = frames.MovingPoses(tree)
    values = frames.joint_values([0.1, -0.2, 0.3])
    data = encode_tf_message(7, 8, [(j.parent, j.child) for j in fast.joints],
                             fast(values).tolist())
    got = deserialize_message(data, TFMessage)
    want = [transform_msg(*t, 7, 8) for t in frames.moving_transforms(values, tree)]
    assert [t.child_frame_id for t in got.transforms] == [t.child_frame_id for t in want]
    for g, w in zip(got.transforms, want):
        assert (g.header.stamp.sec, g.header.stamp.nanosec, g.header.frame_id) == \
            (7, 8, w.header.frame_id)
        gt, wt = g.transform, w.transform
        assert np.allclose([gt.translation.x, gt.translation.y, gt.translation.z],
                           [wt.translation.x, wt.translation.y, wt.translation.z], atol=1e-12)
        gq = np.array([gt.rotation.x, gt.rotation.y, gt.rotation.z, gt.rotation.w])
        wq = np.array([wt.rotation.x, wt.rotation.y, wt.rotation.z, wt.rotation.w])
        assert min(np.abs(gq - wq).max(), np.abs(gq + wq).max()) < 1e-12
