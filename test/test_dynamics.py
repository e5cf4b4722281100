"""Dynamics core: eq. (13), consistency of M, c, G and V against independent oracles."""
import dataclasses

import numpy as np
import pytest

from spm_control import dynamics as dyn
from spm_control import kinematics as kin
from spm_control.config import default_robot

from test_kinematics import perturbed_geometry, workspace_sample

MODEL = dyn.default_model()


def test_gravity_equals_gradient_of_potential():
    for phi in workspace_sample(20, seed=11):
        h = 1e-6
        grad = np.array([(MODEL.potential_energy(phi + h * e)
                          - MODEL.potential_energy(phi - h * e)) / (2 * h) for e in np.eye(3)])
        np.testing.assert_allclose(MODEL.gravity_torques(phi), grad, atol=1e-7,
                                   err_msg=f'phi={phi.tolist()}')


def test_gravity_forces_by_virtual_work():
    """J_A^T f_g = dV/dphi: the thrusts f_g do the work that gravity undoes (eq. 13)."""
    for phi in workspace_sample(20, seed=12):
        fg = dyn.gravity_forces(phi)
        np.testing.assert_allclose(kin.analytic_jacobian(phi).T @ fg, MODEL.gravity_torques(phi),
                                   atol=1e-10)


def test_gravity_forces_at_home_by_hand():
    """At home each leg carries the same thrust; with only the sliders heavy it is m g / sqrt 3."""
    fg = dyn.gravity_forces(np.zeros(3))
    np.testing.assert_allclose(fg, fg[0], atol=1e-10)
    robot = default_robot()
    sliders_only = dataclasses.replace(robot.masses, link1_mass=0.0, link2_mass=0.0,
                                       platform_mass=0.0)
    model = dyn.RigidBodyModel(dataclasses.replace(robot, masses=sliders_only))
    # the weight pulls each stroke out (z* . e_i = 1/sqrt 3): the motors push back
    np.testing.assert_allclose(model.gravity_forces(np.zeros(3)),
                               -robot.masses.slider_mass * robot.masses.gravity / np.sqrt(3),
                               rtol=1e-12)


def test_mass_matrix_symmetric_positive_definite():
    for phi in workspace_sample(100, seed=13, box=0.7):
        m = dyn.mass_matrix(phi)
        np.testing.assert_allclose(m, m.T, atol=1e-14)
        assert np.linalg.eigvalsh(m).min() > 0.1, f'phi={phi.tolist()}'


def test_velocity_terms_christoffel_equal_projected_accelerations():
    rng = np.random.default_rng(14)
    for phi in workspace_sample(20, seed=15):
        v = rng.normal(size=3)
        _, c, _, _ = MODEL.evaluate(phi, v)
        np.testing.assert_allclose(c, dyn.velocity_terms(phi, v), atol=1e-10)


def test_kinetic_energy_matches_body_velocities():
    """1/2 v^T M v equals the sum over bodies computed from finite-difference velocities."""
    rng = np.random.default_rng(16)
    phi, v = workspace_sample(1, seed=17)[0], rng.normal(size=3)
    h = 1e-6
    plus, minus = MODEL.bodies(phi + h * v), MODEL.bodies(phi - h * v)
    ke = 0.0
    for key, m in (('r_s', MODEL.m_slider), ('r_1', MODEL.m_link1), ('r_2', MODEL.m_link2)):
        vel = (plus[key] - minus[key]) / (2 * h)
        ke += 0.5 * m * np.sum(vel * vel)
    ke += 0.5 * MODEL.i_links * np.sum((MODEL.bodies(phi)['j_th'] @ v) ** 2)
    omega = MODEL.bodies(phi)['jw'] @ v
    rot = MODEL.bodies(phi)['rot']
    ke += 0.5 * omega @ rot @ MODEL.i_o @ rot.T @ omega
    assert MODEL.kinetic_energy(phi, v) == pytest.approx(ke, rel=1e-8)


def test_mass_scale_changes_gravity_proportionally():
    robot = default_robot()
    heavy = dyn.RigidBodyModel(dataclasses.replace(robot, masses=robot.masses.scaled(1.2)))
    phi = np.radians([-15, -15, -15])
    np.testing.assert_allclose(heavy.gravity_forces(phi), 1.2 * dyn.gravity_forces(phi),
                               rtol=1e-12)


def test_perturbed_geometry_gravity_virtual_work_and_christoffel():
    """A robot with tilted axes and moved U joints: G = dV/dphi, J_A^T f_g = G, c = Gamma v v."""
    robot = default_robot()
    model = dyn.RigidBodyModel(dataclasses.replace(robot, geometry=perturbed_geometry(seed=3)))
    rng = np.random.default_rng(26)
    h = 1e-6
    for phi in workspace_sample(5, seed=27):
        grad = np.array([(model.potential_energy(phi + h * e)
                          - model.potential_energy(phi - h * e)) / (2 * h) for e in np.eye(3)])
        np.testing.assert_allclose(model.gravity_torques(phi), grad, atol=1e-7)
        ja = kin.analytic_jacobian(phi, model.robot.geometry)
        np.testing.assert_allclose(ja.T @ model.gravity_forces(phi), grad, atol=1e-7)
        v = rng.normal(size=3)
        np.testing.assert_allclose(model.evaluate(phi, v)[1], model.velocity_terms(phi, v),
                                   atol=1e-10)
