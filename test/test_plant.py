"""SpmPlant: holding, energy, saturation, end stops, determinism, bad input."""
import numpy as np
import pytest

from spm_control import dynamics as dyn
from spm_control import kinematics as kin
from spm_sim.plant import SpmPlant

SET_POINTS = {'home': (0, 0, 0), 'A': (-15, -15, -15), 'B': (15, 0, 0)}


@pytest.mark.parametrize('name', list(SET_POINTS))
def test_gravity_forces_hold_the_robot_still(name):
    phi = np.radians(SET_POINTS[name])
    plant = SpmPlant(damping=0.0, friction=0.0)
    plant.reset(kin.ipk(phi))
    a0 = plant.a
    fg = dyn.gravity_forces(phi)
    for _ in range(2000):
        plant.step(fg, 1e-3)
    drift = np.abs(plant.a - a0).max()
    assert drift < 1e-4, f'{name}: drift {drift * 1e3:.4f} mm in 2 s'
    np.testing.assert_allclose(plant.applied_force, fg)


def test_without_thrust_the_robot_falls_and_rests_on_its_stops():
    plant = SpmPlant()
    plant.reset()
    for _ in range(3000):
        plant.step(np.zeros(3), 1e-3)
    assert plant.a.min() > 0.55, f'strokes {plant.a} should have fallen from 0.49 m'
    assert np.abs(plant.a_dot).max() < 1e-3, 'still moving after 3 s'
    assert plant.limit_values().max() > -1e-6, 'not resting on a stop'
    assert plant.limit_values().max() <= 1e-12, 'a stop was passed'


def test_free_motion_conserves_energy():
    plant = SpmPlant(damping=0.0, friction=0.0)
    plant.reset(kin.ipk(np.radians([5, 5, 5])), [0.1, -0.2, 0.05])
    e0 = plant.energy()
    drift = 0.0
    for _ in range(150):
        plant.step(np.zeros(3), 1e-3)
        drift = max(drift, abs(plant.energy() - e0))
    assert np.abs(plant.a - kin.ipk(np.radians([5, 5, 5]))).max() > 5e-3, 'it did not move'
    assert drift < 1e-3, f'energy drift {drift * 1e3:.3g} mJ'


def test_free_motion_of_a_perturbed_robot_conserves_energy():
    import dataclasses
    from spm_control.config import default_robot
    from test_kinematics import perturbed_geometry
    robot = default_robot()
    geom = perturbed_geometry(seed=4)
    plant = SpmPlant(dataclasses.replace(robot, geometry=geom), damping=0.0, friction=0.0)
    plant.reset(kin.ipk(np.radians([5, 5, 5]), geom), [0.1, -0.2, 0.05])
    e0 = plant.energy()
    drift = 0.0
    for _ in range(150):
        plant.step(np.zeros(3), 1e-3)
        drift = max(drift, abs(plant.energy() - e0))
    assert np.abs(plant.a - kin.ipk(np.radians([5, 5, 5]), geom)).max() > 5e-3, 'no motion'
    assert drift < 1e-3, f'energy drift {drift * 1e3:.3g} mJ'


def test_damping_dissipates_energy():
    plant = SpmPlant(friction=0.0)
    plant.reset(kin.ipk(np.radians([5, 5, 5])), [0.1, -0.2, 0.05])
    energies = []
    for _ in range(100):
        plant.step(np.zeros(3), 1e-3)
        energies.append(plant.energy())
    assert np.all(np.diff(energies) <= 1e-9)


def test_applied_thrust_never_exceeds_limit():
    rng = np.random.default_rng(20)
    plant = SpmPlant(force_limit=150.0)
    plant.reset()
    for _ in range(300):
        cmd = rng.normal(0.0, 1e4, 3) * rng.choice([1e-3, 1.0, 1e6])
        plant.step(cmd, 1e-3)
        assert np.abs(plant.applied_force).max() <= 150.0
        np.testing.assert_array_equal(np.sign(plant.applied_force), np.sign(cmd))


def test_end_stops_cannot_be_passed_at_full_thrust():
    for sign in (+1.0, -1.0):
        for axis in range(3):
            plant = SpmPlant()
            plant.reset()
            force = dyn.gravity_forces(np.zeros(3))
            force[axis] += sign * 1e6
            for _ in range(1500):
                plant.step(force, 1e-3)
                assert plant.limit_values().max() <= 1e-9, plant.limit_values()
            g = plant.geometry
            assert g.a_lo - 1e-12 <= plant.a.min() and plant.a.max() <= g.a_hi + 1e-12


def test_runs_are_bit_identical():
    def run():
        plant = SpmPlant(encoder_noise=1e-6, seed=3)
        plant.reset(kin.ipk(np.radians([2, -3, 1])))
        out = []
        for k in range(500):
            plant.step([30 * np.sin(k / 20), -20.0, 10.0], 1e-3)
            out.append(np.concatenate([plant.measured()[0], plant.a_dot]))
        return np.array(out)
    assert np.array_equal(run(), run())


def test_encoder_quantisation_and_offsets():
    plant = SpmPlant(encoder_resolution=1e-6, stroke_offsets=[1e-4, 0, -1e-4])
    plant.reset(kin.ipk(np.radians([3, 2, 1])))
    meas, _ = plant.measured()
    np.testing.assert_allclose(meas / 1e-6, np.round(meas / 1e-6), atol=1e-6)
    np.testing.assert_allclose(meas, plant.a + [1e-4, 0, -1e-4], atol=0.51e-6)


def test_mass_mismatch_is_visible_to_nominal_gravity_compensation():
    plant = SpmPlant(mass_scale=1.1, damping=0.0, friction=0.0)
    plant.reset()
    for _ in range(300):
        plant.step(dyn.gravity_forces(np.zeros(3)), 1e-3)
    assert np.abs(plant.a - 0.49).max() > 1e-4     # the nominal f_g no longer holds it


@pytest.mark.parametrize('force, dt, match', [
    ([np.nan, 0, 0], 1e-3, 'finite'),
    ([0, 0], 1e-3, '3 elements'),
    ([0, 0, 0], 0.0, 'positive finite'),
    ([0, 0, 0], -1e-3, 'positive finite'),
    ([0, 0, 0], np.inf, 'positive finite'),
])
def test_bad_step_input_is_refused_and_state_kept(force, dt, match):
    plant = SpmPlant()
    plant.reset(kin.ipk(np.radians([1, 2, 3])))
    before = (plant.phi.copy(), plant.phi_dot.copy(), plant.time)
    with pytest.raises(ValueError, match=match):
        plant.step(force, dt)
    assert np.array_equal(plant.phi, before[0]) and plant.time == before[2]


def test_reset_refuses_out_of_workspace_strokes():
    plant = SpmPlant()
    with pytest.raises(kin.WorkspaceError, match='stroke a1'):
        plant.reset([0.2, 0.49, 0.49])


def test_limit_values_many_is_limit_values_per_row():
    """The study's one-call stop check gives every row's limit_values, a violated one too."""
    plant = SpmPlant()
    phis = np.radians([[0.0, 0.0, 0.0], [10.0, -5.0, 3.0], [70.0, 0.0, 0.0], [-20.0, 15.0, 30.0]])
    many = plant.limit_values_many(phis)
    assert many.shape == (4, 12)
    for k, phi in enumerate(phis):
        assert np.array_equal(many[k], plant.limit_values(phi))
    assert many.max(axis=1)[2] > 0.0 >= many.max(axis=1)[0]


def test_measured_is_the_encoder_model_written_out():
    """measured(): strokes (eq. 3) + offsets + noise, quantised half to even; J_A phi_dot."""
    from spm_control.kinematics import strokes_and_jacobian
    plant = SpmPlant(stroke_offsets=(1e-4, -2e-4, 0.0), encoder_resolution=1e-6,
                     encoder_noise=3e-6, seed=4)
    plant.reset()
    rng = np.random.default_rng(0)
    for _ in range(20):
        plant.step(rng.normal(0.0, 30.0, 3), 1e-3)
        a, ja = strokes_and_jacobian(plant.phi, plant.kernel_arrays[0])
        want = np.round((a + plant.stroke_offsets + plant.encoder_error) / 1e-6) * 1e-6
        got_a, got_v = plant.measured()
        np.testing.assert_array_equal(got_a, want)
        np.testing.assert_array_equal(got_v, ja @ plant.phi_dot)
