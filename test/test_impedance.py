"""C4's SO(3) maths (spm_control.impedance) and the C4 law against hand computations."""
import dataclasses
import math

import numpy as np
import pytest

from spm_control import impedance as imp
from spm_control import kinematics as kin
from spm_control.config import controller_parameters
from spm_control.controllers import (GUARD_FRACTION, RobotState, controller_from_params,
                                     impedance_config_from_params, make_controller)
from spm_control.dynamics import default_model
from spm_control.trajectory import Reference

Z = np.zeros(3)


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def ref_at(phi):
    phi = np.asarray(phi, dtype=float)
    return Reference(phi, kin.ipk(phi), Z, Z)


def test_rotation_error_is_the_axis_angle_of_r_ref_t_r():
    np.testing.assert_allclose(imp.rotation_error(np.eye(3), rot_z(0.3)), [0, 0, 0.3],
                               atol=1e-15)
    # reference turned: the error is expressed in the reference (= tool) frame
    r_ref = rot_x(0.4)
    e = imp.rotation_error(r_ref, r_ref @ rot_z(-0.2))
    np.testing.assert_allclose(e, [0, 0, -0.2], atol=1e-15)


def test_rotation_error_is_not_a_cardan_difference():
    """Two 0.5 rad turns: the error's norm is the geodesic angle, not |delta phi|."""
    phi_a, phi_b = np.array([0.5, 0.0, 0.0]), np.array([0.0, 0.5, 0.0])
    ra, rb = kin.cardan_rotation(phi_a), kin.cardan_rotation(phi_b)
    e = imp.rotation_error(ra, rb)
    geodesic = float(kin.rotation_angle(ra.T @ rb))
    assert abs(np.linalg.norm(e) - geodesic) < 1e-12
    # the Cardan difference has no z component; the compound turn has one of -0.125 rad
    assert np.linalg.norm(e - (phi_b - phi_a)) > 0.1, e


@pytest.mark.parametrize('theta', [1e-9, 0.1, 2.0, math.pi - 1e-7, math.pi])
def test_natural_invariants_round_trip(theta):
    k = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    rot = kin.rotation_vector_exp(theta * k)
    th, axis = imp.natural_invariants(rot)
    assert abs(th - theta) < 1e-6, (th, theta)
    np.testing.assert_allclose(kin.rotation_vector_exp(th * axis), rot, atol=1e-7)


def test_damping_matrix_isotropic_is_2_zeta_sqrt_k_lambda():
    d = imp.damping_matrix([400.0, 400.0, 400.0], 0.85 * np.eye(3), 0.7)
    np.testing.assert_allclose(d, 2 * 0.7 * math.sqrt(400.0 * 0.85) * np.eye(3), rtol=1e-12)


def test_damping_matrix_gives_zeta_in_every_mode():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(3, 3))
    lam = a @ a.T + 0.5 * np.eye(3)
    k = np.array([100.0, 400.0, 900.0])
    zeta = 0.8
    d = imp.damping_matrix(k, lam, zeta)
    # eigenvalues of [[0, I], [-L^-1 K, -L^-1 D]] are -zeta w +- i w sqrt(1 - zeta^2)
    li = np.linalg.inv(lam)
    a_mat = np.block([[np.zeros((3, 3)), np.eye(3)], [-li @ np.diag(k), -li @ d]])
    ev = np.linalg.eigvals(a_mat)
    ratio = -ev.real / np.abs(ev)
    np.testing.assert_allclose(ratio, zeta, rtol=1e-9, err_msg=str(ev))


def test_task_inertia_is_the_kinetic_energy_in_omega():
    model = default_model()
    phi = np.radians([5.0, -3.0, 8.0])
    phi_dot = np.array([0.3, -0.2, 0.5])
    jw = imp.angular_velocity_jacobian(phi, model.q)
    lam = imp.task_inertia(model.mass_matrix(phi), jw)
    omega = jw @ phi_dot
    assert abs(0.5 * omega @ lam @ omega - model.kinetic_energy(phi, phi_dot)) < 1e-12
    np.testing.assert_allclose(jw, model.q @ kin.rate_matrix(phi), atol=1e-15)


def c4(**kw):
    params = {**controller_parameters(), 'controller': 'C4'}
    params.update({f'C4.{k}': v for k, v in kw.items()})
    return controller_from_params(params)


def test_c4_torque_for_a_given_error_by_hand():
    """At home, at rest, phi_D 2 deg about x*: f = J_Gb^-T (K theta R_D k) + f_g by hand."""
    ctrl = c4(stiffness=[300.0, 400.0, 500.0])
    model = default_model()
    a0 = kin.ipk(Z)
    ref = ref_at(np.radians([2.0, 0.0, 0.0]))
    ctrl.reset(RobotState(a0, Z, 0.0), ref)
    out = ctrl.update(RobotState(a0, Z, 0.0), ref, 1e-3)
    # by hand: R = I, R_D = Q Rx(2 deg) Q^T: R_D^T R = exp(-theta [x*]x), e = -theta x*
    # (tool components = base components at home); tau = -K e, per tool axis
    theta, xs = math.radians(2.0), model.q[:, 0]
    e = -theta * xs
    np.testing.assert_allclose(out.task_error, e, atol=1e-12)
    tau = np.array([300.0, 400.0, 500.0]) * theta * xs
    jgb = kin.base_geometric_jacobian(np.eye(3))
    expect = np.linalg.solve(jgb.T, tau) + model.gravity_forces(Z)
    np.testing.assert_allclose(out.thrust, expect, rtol=1e-9, atol=1e-9)


def test_c4_damping_uses_the_task_space_inertia():
    """Zero error, a velocity: tau = -R D R^T omega with D from zeta and Lambda (not unit mass)."""
    zeta, k = 0.9, np.array([400.0, 400.0, 400.0])
    ctrl = c4(damping_ratio=zeta, stiffness=list(k))
    model = default_model()
    phi = np.radians([3.0, -2.0, 4.0])
    a = kin.ipk(phi)
    phi_dot = np.array([0.2, -0.1, 0.3])
    grav, ja = model.statics(phi)
    a_dot = ja @ phi_dot
    ref = ref_at(phi)
    ctrl.reset(RobotState(a, a_dot, 0.0), ref)
    out = ctrl.update(RobotState(a, a_dot, 0.0), ref, 1e-3)
    rot = kin.base_rotation(phi)
    jw = imp.angular_velocity_jacobian(phi, model.q)
    lam = imp.task_inertia(model.mass_matrix(phi), jw)
    lam_t = rot.T @ lam @ rot
    w, v = np.linalg.eigh(lam_t)
    # isotropic K: D = 2 zeta sqrt(k) Lambda^1/2
    d = 2 * zeta * math.sqrt(k[0]) * (v * np.sqrt(w)) @ v.T
    tau_b = -rot @ d @ rot.T @ (jw @ phi_dot)
    expect = np.linalg.solve(ja.T, jw.T @ tau_b + grav)
    np.testing.assert_allclose(out.thrust, expect, rtol=1e-8, atol=1e-8)


def wrench_of(ctrl, f_normal, phi=Z):
    """Sensor reading (tool frame) of a normal force f_normal [N] on the tip."""
    n = np.asarray(ctrl.config.contact_normal)
    s = kin.base_rotation(phi) @ ctrl.sensor_home
    return np.concatenate([s.T @ (f_normal * n), Z])


def test_force_loop_does_not_wind_up_in_free_space_and_approaches_slowly():
    ctrl = c4()
    ctrl.set_force_setpoint(20.0)
    a0 = kin.ipk(Z)
    ref = ref_at(Z)
    ctrl.reset(RobotState(a0, Z, 0.0), ref)
    for k in range(200):
        out = ctrl.update(RobotState(a0, Z, k * 1e-3, wrench_of(ctrl, 0.0)), ref, 1e-3)
    assert ctrl.integral == 0.0 and not ctrl.touched
    assert 0.0 < out.force_demand <= 20.0, out.force_demand


def test_contact_loss_holds_the_integral_and_ramps_again_on_recontact():
    ctrl = c4(force_ti=0.01)
    ctrl.set_force_setpoint(20.0)
    a0 = kin.ipk(Z)
    ref = ref_at(Z)
    ctrl.reset(RobotState(a0, Z, 0.0), ref)
    dt, t = 1e-3, 0.0
    for _ in range(150):                       # in contact, a little under the set point
        ctrl.update(RobotState(a0, Z, t, wrench_of(ctrl, 19.5)), ref, dt)
        t += dt
    assert ctrl.touched and ctrl.integral > 0.0
    held = ctrl.integral
    out = ctrl.update(RobotState(a0, Z, t, wrench_of(ctrl, 0.0)), ref, dt)   # lost
    assert not ctrl.touched and ctrl.contact_losses == 1
    assert ctrl.integral == held
    assert out.force_demand <= 20.0
    t += dt
    out = ctrl.update(RobotState(a0, Z, t, wrench_of(ctrl, 1.0)), ref, dt)   # re-contact
    # the force reference starts again from 0: the demand is the integral and feedback only
    assert ctrl.touched and ctrl.t_touch == t
    assert out.force_demand < 20.0 * 0.2, out.force_demand


def test_force_loop_anti_windup_at_the_thrust_limit():
    model = default_model()
    defaults = impedance_config_from_params(controller_parameters())
    ctrl = make_controller('C4', None, 5.0, model,
                           impedance=dataclasses.replace(defaults, force_ti=0.01,
                                                         force_ramp_time=0.0))
    ctrl.set_force_setpoint(20.0)
    a0 = kin.ipk(Z)
    ref = ref_at(Z)
    ctrl.reset(RobotState(a0, Z, 0.0), ref)
    for k in range(100):
        out = ctrl.update(RobotState(a0, Z, k * 1e-3, wrench_of(ctrl, 19.5)), ref, 1e-3)
        assert np.any(out.saturated)
    assert ctrl.integral == 0.0


def test_c4_saturates_its_force_demand_at_max_contact_force():
    ctrl = controller_from_params({**controller_parameters(), 'controller': 'C4',
                                   'max_contact_force': 15.0})
    ctrl.set_force_setpoint(40.0)
    a0 = kin.ipk(Z)
    ref = ref_at(Z)
    ctrl.reset(RobotState(a0, Z, 0.0), ref)
    for k in range(300):
        out = ctrl.update(RobotState(a0, Z, k * 1e-3, wrench_of(ctrl, 2.0)), ref, 1e-3)
        assert out.force_demand <= 15.0 + 1e-12
    assert out.guard and 'max_contact_force' in out.reason


def test_c3_guard_holds_the_last_safe_pose_and_says_why():
    ctrl = controller_from_params({**controller_parameters(), 'controller': 'C3',
                                   'max_contact_force': 30.0})
    phi_d = np.radians([4.0, 0.0, 0.0])
    ref = ref_at(phi_d)
    a_safe = kin.ipk(np.radians([1.0, 0.0, 0.0]))
    a_hit = kin.ipk(np.radians([1.5, 0.0, 0.0]))
    ctrl.reset(RobotState(a_safe, Z, 0.0), ref)
    out = ctrl.update(RobotState(a_safe, Z, 0.0, np.array([10.0, 0, 0, 0, 0, 0])), ref, 1e-3)
    assert not out.guard
    f = GUARD_FRACTION * 30.0 + 1.0
    out = ctrl.update(RobotState(a_hit, Z, 1e-3, np.array([f, 0, 0, 0, 0, 0])), ref, 1e-3)
    assert out.guard and 'contact guard' in out.reason
    np.testing.assert_allclose(out.task_error, np.radians([1.0, 0, 0]) - ctrl.phi, atol=1e-9)
    # the same reference: still holding, even after the force fell
    out = ctrl.update(RobotState(a_hit, Z, 2e-3, np.zeros(6)), ref, 1e-3)
    assert out.guard
    # a new reference lets go
    out = ctrl.update(RobotState(a_hit, Z, 3e-3, np.zeros(6)), ref_at(Z), 1e-3)
    assert not out.guard


@pytest.mark.parametrize('bad, match', [
    ({'C4.stiffness': [100.0, -1.0, 100.0]}, 'stiffness'),
    ({'C4.damping_ratio': 0.0}, 'damping_ratio'),
    ({'C4.force_ti': float('nan')}, 'force_ti'),
    ({'C4.contact_normal': [0.0, float('inf'), 0.0]}, 'contact_normal'),
    ({'max_contact_force': -2.0}, 'max_contact_force'),
])
def test_bad_c4_parameters_are_refused_with_the_reason(bad, match):
    with pytest.raises(ValueError, match=match):
        controller_from_params({**controller_parameters(), 'controller': 'C4', **bad})


def test_negative_force_setpoint_is_refused():
    with pytest.raises(ValueError, match='contact_force_setpoint'):
        c4().set_force_setpoint(-1.0)
