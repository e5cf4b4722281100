"""Tool, environment and contact: energy, damping, sub-steps, statics, sensor, bad input."""
import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from spm_control import contact_law as cl
from spm_control import dynamics as dyn
from spm_control import kinematics as kin
from spm_control.config import default_robot
from spm_sim.contact import (Environment, ForceSensor, InvalidEnvironment, contact_force,
                             default_tool, sensor_wrench, tip_jacobian, tool_tip)
from spm_sim.plant import SpmPlant

DT = 1e-3


def _wall_depth_pose(depth):
    """Cardan angles (alpha, 0, 0) at which the tip is ``depth`` [m] into the default wall."""
    env, tool = Environment.plane(), default_tool()
    w = -float(np.dot(env.normal, env.point))          # distance of the wall from O
    return np.array([np.arcsin((w + depth) / tool.tip_distance), 0.0, 0.0])


def _bounce(stiffness, damping=0.0, friction=0.0, fraction=0.02, steps=400, speed=1.0,
            plant_damping=0.0):
    """Thrown at the wall from home at ``speed`` rad/s about x*, gravity thrusts held.

    Returns (energy minus the work of the constant thrust (n,), forces (n, 3), touches,
    plant); energy and forces after every step.
    """
    env = Environment.plane(stiffness=stiffness, damping=damping, friction=friction,
                            substep_fraction=fraction)
    plant = SpmPlant(damping=plant_damping, friction=0.0, environment=env)
    plant.reset_orientation(np.zeros(3), [speed, 0.0, 0.0])
    fg = dyn.gravity_forces(np.zeros(3))
    a0 = plant.a
    energy, forces, touches, was = [plant.energy()], [], 0, False
    for _ in range(steps):
        plant.step(fg, DT)
        energy.append(plant.energy() - fg @ (plant.a - a0))
        forces.append(plant.contact_force)
        touches += plant.in_contact and not was
        was = plant.in_contact
    return np.array(energy), np.array(forces), touches, plant


@pytest.mark.parametrize('stiffness,steps', [(1e3, 900), (1e4, 400), (1e5, 400), (1e6, 400)])
def test_undamped_frictionless_bounce_conserves_energy(stiffness, steps):
    energy, forces, touches, plant = _bounce(stiffness, steps=steps)
    assert touches == 1 and not plant.in_contact, f'k={stiffness}: no clean bounce'
    assert np.abs(forces).max() > 10.0, f'k={stiffness}: peak {np.abs(forces).max()} N'
    drift = np.abs(energy - energy[0]).max()
    assert drift < 1e-3, f'k={stiffness}: energy drift {drift * 1e3:.3g} mJ'      # test_plant


@pytest.mark.parametrize('stiffness,damping', [(1e4, 3e3), (1e6, 3e5), (1e5, 3e4)])
def test_contact_damping_and_friction_never_add_energy(stiffness, damping):
    energy, forces, touches, _ = _bounce(stiffness, damping=damping, friction=0.3)
    assert touches >= 1 and np.abs(forces).max() > 10.0
    rise = np.diff(energy).max()
    assert rise < 1e-5, f'k={stiffness}: energy rose by {rise:.3g} J in one step'
    assert energy[-1] < energy[0] - 1e-3, 'the contact dissipated nothing'


@pytest.mark.parametrize('stiffness', [1e4, 1e6])
def test_halving_the_substep_changes_the_force_history_by_under_one_percent(stiffness):
    _, f1, _, _ = _bounce(stiffness, damping=0.3 * stiffness, friction=0.3, fraction=0.02)
    _, f2, _, _ = _bounce(stiffness, damping=0.3 * stiffness, friction=0.3, fraction=0.01)
    rel = np.abs(f1 - f2).max() / np.abs(f2).max()
    assert rel < 0.01, f'k={stiffness}: {rel:.3g} of the peak'


def test_resting_tool_gives_the_static_force_of_the_gravity_terms():
    depth, k = 0.002, 1e4
    phi_c = _wall_depth_pose(depth)
    env = Environment.plane(stiffness=k, friction=0.0)
    plant = SpmPlant(friction=0.0, environment=env)             # no Coulomb force at rest
    model = plant.model
    n = np.asarray(env.normal)
    grav, ja = model.statics(phi_c)
    jt = tip_jacobian(phi_c)
    f_c = np.linalg.solve(ja.T, grav - jt.T @ n * (k * depth))    # pressing with k * depth
    a_c = kin.ipk(phi_c)
    plant.reset_orientation(_wall_depth_pose(0.0))
    for _ in range(3000):                                        # f_c + PD about a_c
        a, a_dot = plant.strokes_and_rates()
        plant.step(f_c + 2e4 * (a_c - a) - 400.0 * a_dot, DT)
    assert np.abs(plant.phi_dot).max() < 1e-6, f'still moving: {plant.phi_dot}'
    grav, ja = model.statics(plant.phi)
    jt = tip_jacobian(plant.phi)
    rhs = grav - ja.T @ plant.applied_force          # J_t^T F = G - J_A^T f at rest
    f_n = float(np.linalg.lstsq((jt.T @ n)[:, None], rhs, rcond=None)[0][0])
    np.testing.assert_allclose(plant.contact_force, f_n * n, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(jt.T @ plant.contact_force, rhs, atol=1e-6)
    np.testing.assert_allclose(plant.contact_force @ n, k * depth, rtol=1e-4)
    np.testing.assert_allclose(plant.contact_depth, depth, rtol=1e-4)


@pytest.mark.parametrize('stiffness', [1e2, 1e6])
def test_soft_and_stiff_contact_stay_finite_and_bounded(stiffness):
    env = Environment.plane(stiffness=stiffness)
    plant = SpmPlant(environment=env)
    plant.reset()
    push = dyn.gravity_forces(np.zeros(3)) + np.linalg.solve(
        kin.analytic_jacobian(np.zeros(3)).T, tip_jacobian(np.zeros(3)).T
        @ (-np.asarray(env.normal) * 150.0))                   # 150 N towards the wall
    peak = 0.0
    for _ in range(1500):
        plant.step(push, DT)
        assert np.all(np.isfinite(plant.phi)) and np.all(np.isfinite(plant.contact_force))
        peak = max(peak, float(np.linalg.norm(plant.contact_force)))
    assert plant.limit_values().max() <= 1e-9
    assert plant.in_contact, 'the thrust did not press the tip on the wall'
    assert peak < 2e4, f'k={stiffness}: peak contact force {peak:.4g} N'


def test_an_untouched_plane_is_free_space_bit_for_bit():
    far = Environment.plane(point=[0.0, 0.2, -0.2], normal=[0.0, -0.7071067811865476,
                                                            0.7071067811865476])
    runs = []
    for env in (Environment.none(), far):
        plant = SpmPlant(damping=0.0, friction=0.0, environment=env)
        plant.reset(kin.ipk(np.radians([5, 5, 5])), [0.1, -0.2, 0.05])
        rng = np.random.default_rng(3)
        rows = []
        for _ in range(300):
            plant.step(rng.normal(0.0, 50.0, 3), DT)
            rows.append(np.concatenate([plant.phi, plant.phi_dot]))
        assert not plant.in_contact and not plant.contact_force.any()
        runs.append(np.array(rows))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_default_environment_is_none_and_a_massless_tool_leaves_the_model_unchanged():
    plant = SpmPlant()
    assert plant.environment.kind == 'none' and not plant.in_contact
    robot = default_robot()
    bare = dataclasses.replace(robot, tool=None)
    np.testing.assert_array_equal(dyn.mass_vector(robot), dyn.mass_vector(bare))
    f, t = plant.tool_wrench()
    assert not f.any() and not t.any()


def test_tool_mass_joins_the_platform():
    robot = default_robot()
    heavy = dataclasses.replace(robot, tool=dataclasses.replace(robot.tool, mass=0.3))
    m0, m1 = dyn.RigidBodyModel(robot), dyn.RigidBodyModel(heavy)
    tool, q = heavy.tool, robot.geometry.user_frame
    assert m1.m_platform == pytest.approx(m0.m_platform + 0.3)     # platform + tool
    r_t = 0.5 * (tool.tip_distance + tool.flange_distance) * (q @ np.asarray(tool.axis))
    np.testing.assert_allclose(m1.m_platform * m1.r_p0, m0.m_platform * m0.r_p0 + 0.3 * r_t)
    x = q[:, 0]                                  # about x*: Steiner + m l^2 / 12
    extra = 0.3 * (r_t @ r_t + tool.length ** 2 / 12.0)
    assert x @ m1.i_o @ x == pytest.approx(x @ m0.i_o @ x + extra)
    u = q @ np.asarray(tool.axis)                # a slender rod adds nothing about its axis
    assert u @ m1.i_o @ u == pytest.approx(u @ m0.i_o @ u)


def test_tip_jacobian_is_the_derivative_of_the_tip():
    phi = np.radians([7.0, -4.0, 12.0])
    num = np.column_stack([(tool_tip(phi + 1e-7 * e) - tool_tip(phi - 1e-7 * e)) / 2e-7
                           for e in np.eye(3)])
    np.testing.assert_allclose(tip_jacobian(phi), num, atol=1e-8)
    tool = default_tool()
    np.testing.assert_allclose(np.linalg.norm(tool_tip(phi)), tool.tip_distance)


def test_generalised_contact_force_is_the_moment_about_o():
    phi, v = _wall_depth_pose(0.003), np.array([0.2, 0.1, -0.3])
    env = Environment.plane(stiffness=1e4, damping=3e3, friction=0.3)
    ev = env.vector()
    gv = kin.geometry_vector(default_robot().geometry)
    force = contact_force(phi, v, env)
    gen = cl.contact_generalised_force(phi, v, gv, ev)
    jw = default_robot().geometry.user_frame @ kin.rate_matrix(phi)
    np.testing.assert_allclose(gen, jw.T @ np.cross(tool_tip(phi), force), atol=1e-12)
    n = np.asarray(env.normal)
    assert force @ n > 0.0, 'the plane must push'
    t = force - (force @ n) * n
    assert np.linalg.norm(t) <= 0.3 * force @ n + 1e-12, 'friction beyond the cone'


@pytest.mark.parametrize('model', ['hunt_crossley', 'kelvin_voigt'])
def test_contact_law_against_hand_numbers_and_never_pulls(model):
    env = Environment.plane(stiffness=2e4, damping=500.0, exponent=1.5, model=model)
    ev = env.vector()
    d, dd = 0.004, 0.3
    spring = 2e4 * d ** 1.5
    damper = 500.0 * d ** 1.5 * dd if model == 'hunt_crossley' else 500.0 * dd
    assert cl.normal_force(d, dd, ev) == pytest.approx(spring + damper)
    assert cl.normal_force(d, -1e3, ev) == 0.0               # pulling away fast: no pull
    assert cl.normal_force(0.0, 1.0, ev) == 0.0


def test_sensor_reads_the_contact_wrench_at_the_flange_with_bias_and_seeded_noise():
    depth = 0.002
    env = Environment.plane(stiffness=1e4)
    bias = (1.0, -2.0, 3.0, 0.1, -0.2, 0.3)
    noise = (0.5, 0.5, 0.5, 0.01, 0.01, 0.01)
    readings = []
    for sensor in (ForceSensor(), ForceSensor(bias=bias), ForceSensor(noise=noise),
                   ForceSensor(noise=noise)):
        plant = SpmPlant(environment=env, sensor=sensor, seed=7)
        plant.reset_orientation(_wall_depth_pose(depth))
        plant.hold(DT)
        readings.append(np.concatenate(plant.tool_wrench()))
    phi = _wall_depth_pose(depth)
    f, t = sensor_wrench(phi, contact_force(phi, np.zeros(3), env))
    np.testing.assert_allclose(readings[0], np.concatenate([f, t]))
    np.testing.assert_allclose(readings[1], readings[0] + np.asarray(bias))
    np.testing.assert_array_equal(readings[2], readings[3])          # seeded
    assert not np.array_equal(readings[2], readings[0])
    tool = default_tool()
    # tool axis = sensor z: the wall pushes across the stylus (x_s ~ 0, y_s and T_x)
    assert abs(f[1]) > 0.95 * np.linalg.norm(f), f
    np.testing.assert_allclose(t[0], -tool.length * f[1], rtol=1e-12)
    assert abs(t[2]) < 1e-12 and abs(f[2]) < 0.2 * np.linalg.norm(f)


def test_plane_takes_mu_for_friction():
    assert Environment.plane(mu=0.7).friction == 0.7
    with pytest.raises(InvalidEnvironment, match='env_friction'):
        Environment.plane(mu=-0.7)


def test_environment_takes_effect_at_the_next_step():
    plant = SpmPlant()
    plant.reset_orientation(_wall_depth_pose(0.001))
    assert not plant.in_contact
    plant.set_environment(Environment.plane(stiffness=1e4))
    assert plant.in_contact and plant.contact_depth == pytest.approx(0.001)
    with pytest.raises(InvalidEnvironment):
        plant.set_environment(Environment.plane(stiffness=1e4).replace(stiffness=-1.0))
    assert plant.environment.stiffness == 1e4                   # old one kept


_W = 0.7071067811865476
INVALID = [
    (dict(stiffness=-1.0), r'env_stiffness must be finite and >= 0.0, got -1.0'),
    (dict(stiffness=float('nan')), r'env_stiffness .* got nan'),
    (dict(damping=-3.0), r'env_damping .* got -3.0'),
    (dict(friction=-0.1), r'env_friction .* got -0.1'),
    (dict(exponent=0.5), r'env_exponent .* >= 1.0, got 0.5'),
    (dict(exponent=4.0), r'env_exponent must be in \[1, 3\], got 4.0'),
    (dict(slip_velocity=0.0), r'slip_velocity must be finite and > 0.0, got 0.0'),
    (dict(substep_fraction=2.0), r'substep_fraction must be in \(0, 1\], got 2.0'),
    (dict(model='maxwell'), r"contact model must be one of .* got 'maxwell'"),
    (dict(kind='sphere'), r"environment must be one of .* got 'sphere'"),
    (dict(normal=(0.0, 0.0, 0.0)), r'plane_normal must be a unit vector .* \|n\| = 0.0'),
    (dict(normal=(0.0, -1.0, 1.0)), r'plane_normal must be a unit vector .* 1.414'),
    (dict(normal=(0.0, float('nan'), 1.0)), r'plane_normal must be 3 finite numbers'),
    (dict(point=(0.0, 0.0, 0.0)), r'passes 0 m from O, less than min_plane_distance = '),
    (dict(point=(0.0, 0.2, -0.2), normal=(0.0, _W, -_W)),
     r'penetrates the plane at home by 0.282843 m'),
    (dict(point=(0.0, float('inf'), 0.0)), r'plane_point must be 3 finite numbers'),
]


@pytest.mark.parametrize('changes,match', INVALID)
def test_invalid_environments_are_refused_with_the_value(changes, match):
    env = Environment.plane().replace(**changes)
    with pytest.raises(InvalidEnvironment, match=match):
        env.validate()
    assert issubclass(InvalidEnvironment, ValueError)


@pytest.mark.parametrize('sensor,match', [
    (ForceSensor(noise=(-1.0, 0, 0, 0, 0, 0)), r'sensor_noise must be >= 0'),
    (ForceSensor(bias=(0, 0, float('nan'), 0, 0, 0)), r'sensor_bias must be 6 finite'),
    (ForceSensor(bias=(0, 0, 0)), r'sensor_bias must be 6 finite'),
])
def test_invalid_sensors_are_refused(sensor, match):
    with pytest.raises(InvalidEnvironment, match=match):
        sensor.validate()


#: three plant runs, each row phi, contact force, limit values: a tip thrown on a plane
#: (k = 1e5), pressed on a stiff one (1e6, 150 N) and a stroke pushed into its end stop
_SCRIPT = """
import json, numpy as np
from spm_sim.contact import Environment, tip_jacobian
from spm_sim.plant import SpmPlant
from spm_control import dynamics as dyn, kinematics as kin
fg = dyn.gravity_forces(np.zeros(3))
stiff = Environment.plane(stiffness=1e6)
press = fg + np.linalg.solve(kin.analytic_jacobian(np.zeros(3)).T, tip_jacobian(np.zeros(3)).T
                             @ (-np.asarray(stiff.normal) * 150.0))
stop = fg + np.array([1e6, 0.0, 0.0])
out = []
for plant, force, steps in ((SpmPlant(damping=0.0, environment=Environment.plane(stiffness=1e5)),
                             fg, 250), (SpmPlant(environment=stiff), press, 300),
                            (SpmPlant(), stop, 400)):
    plant.reset_orientation(np.zeros(3), [1.0, 0.0, 0.0]) if steps == 250 else plant.reset()
    for _ in range(steps):
        plant.step(force, 1e-3)
        out.append(list(plant.phi) + list(plant.contact_force) + list(plant.limit_values()))
print(json.dumps(out))
"""


@pytest.mark.slow
def test_pure_python_path_equals_the_compiled_one():
    """The plant's Python path is the compiled one, step by step: thrown and pressed contact,
    a stiff plane and an end stop (the no-JIT pass of make test leaves their long runs out)."""
    runs = []
    for jit_off in ('0', '1'):
        env = dict(os.environ, NUMBA_DISABLE_JIT=jit_off)
        res = subprocess.run([sys.executable, '-c', _SCRIPT], env=env, capture_output=True,
                             text=True, timeout=600, check=True)
        runs.append(np.array(json.loads(res.stdout)))
    thrown, pressed, stopped = runs[0][:250], runs[0][250:550], runs[0][550:]
    assert np.abs(thrown[:, 3:6]).max() > 10.0, 'no contact in the run'
    assert np.abs(pressed[:, 3:6]).max() > 50.0, 'the stiff plane was not pressed'
    assert stopped[-1, 6:].max() > -1e-6, 'the stroke did not reach its stop'
    np.testing.assert_allclose(runs[1], runs[0], rtol=1e-9, atol=1e-9)


def test_scene_draws_the_tool_at_the_tip_the_force_and_the_plane():
    from spm_control import visual
    phi = _wall_depth_pose(0.002)
    env = Environment.plane()
    force = contact_force(phi, np.zeros(3), env)
    parts = {p.ns: p for p in visual.scene(phi, environment=env, contact_force=force)}
    w = visual.view_frame()
    np.testing.assert_allclose(parts['tool_tip'].world_points()[0], tool_tip(phi) @ w,
                               atol=1e-12)
    np.testing.assert_allclose(parts['tool'].world_points()[1], tool_tip(phi) @ w, atol=1e-12)
    arrow = parts['contact_force'].world_points()
    np.testing.assert_allclose(arrow[1] - arrow[0], visual.FORCE_SCALE * force @ w,
                               atol=1e-12)
    n = np.asarray(env.normal) @ w
    corners = parts['environment'].world_points() - np.asarray(env.point) @ w
    np.testing.assert_allclose(corners @ n, 0.0, atol=1e-12)
    assert 'environment' not in {p.ns for p in visual.scene(phi)}


def test_a_bag_with_plant_status_and_tool_wrench_animates_the_plane_and_the_force(tmp_path):
    rosbag2 = pytest.importorskip('rosbags.rosbag2')
    from rosbags.typesys import Stores, get_typestore
    from spm_control.tools import bagplot
    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    env = Environment.plane()
    phi = _wall_depth_pose(0.002)
    f_s, _ = sensor_wrench(phi, contact_force(phi, np.zeros(3), env))
    bag = tmp_path / 'bag'
    writer = rosbag2.Writer(bag, version=9, storage_plugin=rosbag2.StoragePlugin.MCAP)
    with writer:
        c_js = writer.add_connection('/joint_states', 'sensor_msgs/msg/JointState',
                                     typestore=store)
        c_w = writer.add_connection('/tool_wrench', 'geometry_msgs/msg/WrenchStamped',
                                    typestore=store)
        c_st = writer.add_connection('/plant_status', 'std_msgs/msg/String', typestore=store)
        status = json.dumps({'environment': 'plane', 'plane_point': list(env.point),
                             'plane_normal': list(env.normal)})
        writer.write(c_st, 1, store.serialize_cdr(T['std_msgs/msg/String'](data=status),
                                                  'std_msgs/msg/String'))
        for k in range(5):
            stamp = T['builtin_interfaces/msg/Time'](sec=0, nanosec=k * 10**7)
            header = T['std_msgs/msg/Header'](stamp=stamp, frame_id='spm_tool')
            js = T['sensor_msgs/msg/JointState'](header=header, name=['a1', 'a2', 'a3'],
                                                 position=kin.ipk(phi), velocity=np.zeros(3),
                                                 effort=np.zeros(3))
            writer.write(c_js, 10 + k, store.serialize_cdr(js, 'sensor_msgs/msg/JointState'))
            vec = T['geometry_msgs/msg/Vector3']
            w = T['geometry_msgs/msg/WrenchStamped'](header=header, wrench=T[
                'geometry_msgs/msg/Wrench'](force=vec(x=f_s[0], y=f_s[1], z=f_s[2]),
                                            torque=vec(x=0.0, y=0.0, z=0.0)))
            writer.write(c_w, 11 + k, store.serialize_cdr(w, 'geometry_msgs/msg/WrenchStamped'))
    sig = bagplot.read_bag(bag)
    assert sig.environment.kind == 'plane' and sig.wrench.shape == (5, 6)   # F, M at each state
    np.testing.assert_allclose(bagplot.animation._contact_force_at(sig, 4),
                               contact_force(phi, np.zeros(3), env), atol=1e-9)
    files = bagplot.animate_run(sig, tmp_path / 'anim', max_frames=2)
    assert files[0].stat().st_size > 0
