"""spm_control.visual: the drawn robot is the robot of the kinematics (ipk / dpk)."""
import math

import numpy as np
import pytest

from spm_control import kinematics as kin
from spm_control import visual
from spm_control.config import default_geometry

G = default_geometry()
W = visual.view_frame()
POSES = {                                    # user-frame angles [deg]
    'home': (0.0, 0.0, 0.0),
    'A (eq. 16)': (-15.0, -15.0, -15.0),
    'B (eq. 19)': (15.0, 0.0, 0.0),
    'mixed': (10.0, -8.0, 25.0),
}


def _parts(phi, **kw):
    return {p.ns: p for p in visual.scene(phi, **kw)}


@pytest.mark.parametrize('name', POSES)
def test_platform_axes_are_the_columns_of_R(name):
    phi = np.radians(POSES[name])
    pose = visual.robot_pose(phi)
    rot = kin.base_rotation(phi)
    np.testing.assert_allclose(W @ pose.axes.T, rot, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(pose.rotation, W.T @ rot @ W, atol=1e-12, err_msg=name)
    # the drawn axes (a posed line list from O) end at the platform axes
    ends = _parts(phi)['platform_axes'].world_points()[1::2]
    np.testing.assert_allclose(ends / visual.AXIS_LENGTH, pose.axes, atol=1e-12, err_msg=name)


@pytest.mark.parametrize('name', POSES)
def test_each_slider_sits_at_its_stroke_along_its_axis(name):
    phi = np.radians(POSES[name])
    pose = visual.robot_pose(phi)
    a = kin.ipk(phi)
    np.testing.assert_allclose(pose.a, a, atol=1e-15)
    np.testing.assert_allclose(pose.slider, a[:, None] * (np.eye(3) @ W), atol=1e-12)
    np.testing.assert_allclose(pose.axis_dirs, np.eye(3) @ W, atol=1e-15)
    np.testing.assert_allclose(_parts(phi)['sliders'].world_points(), pose.slider, atol=1e-15)


@pytest.mark.parametrize('name', POSES)
def test_each_leg_ends_at_its_u_joint_centre(name):
    phi = np.radians(POSES[name])
    pose = visual.robot_pose(phi)
    rot = kin.base_rotation(phi)
    p = kin.universal_joint_centres(rot) @ W
    parts = _parts(phi)
    link1 = parts['link1'].world_points().reshape(3, 2, 3)
    link2 = parts['link2'].world_points().reshape(3, 2, 3)
    np.testing.assert_allclose(link1[:, 0], pose.slider, atol=1e-15)
    np.testing.assert_allclose(link1[:, 1], link2[:, 0], atol=1e-15)
    np.testing.assert_allclose(link2[:, 1], p, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(parts['ujoints'].world_points(), p, atol=1e-12)
    # link 1 is the prismatic stroke, perpendicular to the axis; link 2 runs along it, length c
    d1, d2 = link1[:, 1] - link1[:, 0], link2[:, 1] - link2[:, 0]
    np.testing.assert_allclose(np.linalg.norm(d1, axis=1), kin.prismatic_strokes(pose.a),
                               atol=1e-12)
    np.testing.assert_allclose(np.einsum('ij,ij->i', d1, pose.axis_dirs), 0.0, atol=1e-12)
    np.testing.assert_allclose(d2, -G.c * pose.axis_dirs, atol=1e-12)
    # the posed platform triangle has its corners on the U-joint centres
    np.testing.assert_allclose(parts['platform'].world_points(), p, atol=1e-12)


def test_pose_from_dpk_of_the_strokes_is_the_same_drawing():
    phi = np.radians(POSES['A (eq. 16)'])
    a = kin.ipk(phi)
    again = visual.robot_pose(kin.dpk(a))
    np.testing.assert_allclose(again.slider, visual.robot_pose(phi).slider, atol=1e-9)
    np.testing.assert_allclose(again.rotation, visual.robot_pose(phi).rotation, atol=1e-9)


def test_spm_base_has_z_up_and_x_towards_axis_a1():
    gravity = G.user_frame[:, 2] @ W                     # +z* (gravity) in spm_base
    np.testing.assert_allclose(gravity, [0.0, 0.0, -1.0], atol=1e-15)
    np.testing.assert_allclose(W.T @ W, np.eye(3), atol=1e-15)
    assert np.linalg.det(W) == pytest.approx(1.0)
    e1 = np.eye(3)[0] @ W                                # axis a1 in spm_base
    assert e1[0] > 0 and abs(e1[1]) < 1e-15
    # the platform sits above O, the sliders below it
    pose = visual.robot_pose(np.zeros(3))
    assert np.all(pose.ujoint[:, 2] > 0) and np.all(pose.slider[:, 2] < 0)


def _rodrigues(delta) -> np.ndarray:
    """Rotation by the vector delta [rad] (an independent oracle: Rodrigues' formula)."""
    angle = float(np.linalg.norm(delta))
    if angle == 0.0:
        return np.eye(3)
    k = np.asarray(delta) / angle
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


def test_quaternion_round_trip():
    rng = np.random.default_rng(14)
    half_turns = [math.pi * np.array(v) / np.linalg.norm(v)
                  for v in ([1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1], [1, -2, 0.5])]
    for delta in [*rng.normal(size=(20, 3)), *half_turns, np.zeros(3)]:
        rot = _rodrigues(delta)
        x, y, z, w = visual.quaternion_xyzw(rot)
        assert w >= 0
        back = np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        np.testing.assert_allclose(back, rot, atol=1e-12)


def test_colours_show_saturation_and_stops():
    parts = _parts(np.zeros(3), effort=(184.0, -50.0, -184.0), force_limit=184.0)
    sat = np.array(visual.COLOURS['saturated'])
    np.testing.assert_allclose(parts['sliders'].colours[[0, 2]], [sat, sat])
    np.testing.assert_allclose(parts['sliders'].colours[1], visual.COLOURS['slider'])
    assert 'a1 saturated' in parts['status'].text and 'a3 saturated' in parts['status'].text
    stop = np.array(visual.COLOURS['stop'])
    assert not np.any(np.all(parts['link1'].colours == stop, axis=1))
    # a pose with a stroke on its stop: that leg is red, the others not
    pose = visual.robot_pose(np.zeros(3))
    pose_at_stop = visual.RobotPose(**{**pose.__dict__, 'a': np.array([G.a_hi, 0.49, 0.49])})
    saturated, at_stop, notes = visual.leg_status(pose_at_stop, np.zeros(3), 184.0)
    assert at_stop.tolist() == [True, False, False] and not saturated.any(), notes
    assert notes == ['a1 on its stroke stop']
    links = visual.robot_parts(pose_at_stop, saturated, at_stop)[1]
    np.testing.assert_allclose(links.colours[:2], [stop, stop])


def test_passive_joint_stop_is_seen():
    # platform turned about z* until a passive joint reaches its +-40 deg stop
    for deg in np.arange(30.0, 60.0, 0.05):
        theta, psi = kin.joint_angles(kin.base_rotation(np.radians([0, 0, deg])))
        if max(np.abs(theta).max(), np.abs(psi).max()) >= G.theta_max:
            break
    pose = visual.robot_pose(np.radians([0, 0, deg]))
    _, at_stop, notes = visual.leg_status(pose, np.zeros(3), 184.0)
    assert at_stop.any(), (deg, pose.theta, pose.psi)
    assert any('joint stop' in n or 'stroke stop' in n for n in notes), notes


def test_ghost_is_the_platform_at_the_set_point():
    phi, phi_d = np.zeros(3), np.radians(POSES['B (eq. 19)'])
    parts = _parts(phi, phi_d=phi_d)
    ghost = parts['setpoint_ghost']
    assert 'platform' not in ghost.ns               # the platform's marker is unambiguous
    np.testing.assert_allclose(ghost.world_points(),
                               kin.universal_joint_centres(kin.base_rotation(phi_d)) @ W,
                               atol=1e-12)
    assert ghost.colours[0, 3] < 1.0
    assert 'setpoint_ghost' not in _parts(phi)


def test_every_part_is_finite_and_well_formed():
    pairs = {'lines': 2, 'triangles': 3}
    for p in visual.scene(np.radians([5.0, -3.0, 7.0]), phi_d=np.zeros(3)):
        assert p.points.ndim == 2 and p.points.shape[1] == 3, p.ns
        assert p.colours.shape == (len(p.points), 4), p.ns
        assert len(p.points) % pairs.get(p.kind, 1) == 0, p.ns
        assert np.all(np.isfinite(p.world_points())), p.ns
        assert p.kind in ('lines', 'spheres', 'cubes', 'triangles', 'text'), p.ns
    assert math.isfinite(visual.robot_pose(np.zeros(3)).b.sum())
