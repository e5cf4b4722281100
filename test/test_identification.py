"""Identification: regressor, base parameters, IDIM-WLS, excitation, robot files."""
import dataclasses
import functools

import numpy as np
import pytest

from spm_control import excitation as ex
from spm_control import identification as idn
from spm_control.config import ConfigError, default_robot, robot_from_file
from spm_control.dynamics import RigidBodyModel
from spm_control.trajectory import Segment


def _states(n, seed=0):
    rng = np.random.default_rng(seed)
    return (rng.uniform(-0.25, 0.25, (n, 3)), rng.uniform(-1, 1, (n, 3)),
            rng.uniform(-8, 8, (n, 3)))


def _other_robot():
    r = default_robot()
    m = dataclasses.replace(r.masses, slider_mass=8.0, link1_cg_radius=0.07, link2_mass=2.5,
                            link2_cg_offset=0.05, platform_cg_distance=0.1,
                            platform_inertia=(0.2, 0.1, 0.3), link2_inertia=0.01)
    return dataclasses.replace(r, masses=m,
                               friction=dataclasses.replace(r.friction, viscous=90.0,
                                                            coulomb=8.0))


@pytest.mark.parametrize('robot', [default_robot(), _other_robot()], ids=['nominal', 'other'])
def test_regressor_times_standard_parameters_is_the_core_models_thrust(robot):
    phi, v, acc = _states(6)
    f = (idn.regressor(phi, v, acc, robot) @ idn.standard_parameters(robot)).reshape(-1, 3)
    model, fr = RigidBodyModel(robot), robot.friction
    for k in range(len(phi)):
        mass, c, grav, ja = model.evaluate(phi[k], v[k])
        a_dot = ja @ v[k]
        expect = np.linalg.solve(ja.T, mass @ acc[k] + c + grav) + fr.viscous * a_dot \
            + fr.coulomb * np.tanh(a_dot / fr.coulomb_velocity)
        np.testing.assert_allclose(f[k], expect, atol=1e-9)


def test_base_parameters_regroup_what_moves_together():
    base = idn.base_parameters()
    assert len(base) == 19
    assert 'ms +1 m1' in base.names                  # slider and link 1 translate together
    assert any(n.startswith('IOxx') and 'm2' in n for n in base.names)  # link 2 end on platform
    dropped = {idn.NAMES[j] for j in range(len(idn.NAMES)) if j not in base.independent}
    assert dropped == {'m1', 'm1r1sq', 'm2', 'm2l2sq'}
    # the regrouping is exact: W theta = W_b (K theta) for any robot
    w = idn.regressor(*_states(50, 3))
    th = idn.standard_parameters(_other_robot())
    np.testing.assert_allclose(base.columns(w) @ (base.matrix @ th), w @ th, atol=1e-8)


def _synthetic(robot, noise, seed=1):
    exc = _design()
    t = np.arange(0.0, exc.duration, 0.01)
    w = idn.regressor(*exc.sample(t), default_robot())
    f = w @ idn.standard_parameters(robot)
    return w, f + np.random.default_rng(seed).normal(0.0, noise, f.shape)


@functools.lru_cache(maxsize=None)
def _design():
    """One excitation for the tests that need one (designing costs seconds)."""
    return ex.design(seed=4, candidates=2)


def test_wls_estimates_lie_within_three_std_of_the_truth():
    robot = _other_robot()
    base = idn.base_parameters()
    w, f = _synthetic(robot, 0.1)           # the residual std of a case E bag: ~0.1-0.2 N
    est = idn.estimate(w, f, base)
    truth = base.matrix @ idn.standard_parameters(robot)
    precise = est.relative_std < 0.05
    assert precise.sum() >= 12
    assert np.all(np.abs(est.value - truth)[precise] <= 3.0 * est.std[precise])
    # what comes out non-physical is what the data cannot tell from 0 (identify keeps those
    # at nominal): never a significant violation
    for j in idn.inconsistent(est):
        assert abs(est.value[j]) < 3.0 * est.std[j], est.base.names[j]
    assert est.sigma == pytest.approx([0.1] * 3, rel=0.2)


def test_overlay_fit_gives_a_robot_file_with_the_identified_dynamics(tmp_path):
    robot = _other_robot()
    base = idn.base_parameters()
    w, f = _synthetic(robot, 0.05)
    est = idn.estimate(w, f, base)
    keys, misfit, at_bound = idn.fit_overlay(est)
    path = tmp_path / 'identified.yaml'
    path.write_text(idn.overlay_text(keys, default_robot(), 'test'))
    fitted = robot_from_file(str(path))
    # the overlay's robot predicts the data's thrusts as the estimate does: nearest in the
    # estimate's covariance, not parameter by parameter (a fit weighted by each std alone
    # missed by 0.2 N, four times the noise, and moved the gravity thrusts by 0.28 N)
    pred_overlay = w @ idn.standard_parameters(fitted)
    assert np.sqrt(np.mean((pred_overlay - est.predict(w)) ** 2)) < 0.2 * 0.05
    assert 'kept' in path.read_text() and 'fitted' in path.read_text()


def test_too_little_excitation_names_the_parameters_it_cannot_see():
    base = idn.base_parameters()
    phi, v, acc = _states(200)
    v[:, :] = 0.0                                     # no motion: no friction to see
    w = idn.regressor(phi, v, acc)
    with pytest.raises(idn.RankDeficient) as err:
        idn.estimate(w, w @ idn.standard_parameters(default_robot()), base)
    assert 'fv1' in str(err.value)


def test_nan_in_the_data_is_refused():
    base = idn.base_parameters()
    w, f = _synthetic(default_robot(), 0.1)
    f[5] = np.nan
    with pytest.raises(idn.NotFinite, match='NaN'):
        idn.estimate(w, f, base)


def test_excitation_starts_and_ends_at_rest_inside_the_limits():
    e = _design()
    for t in (0.0, e.duration):
        for x in e.sample([t - 1e-9, t + 1e-9]):
            np.testing.assert_allclose(x, 0.0, atol=1e-6)
    margin, cond, f = ex.feasibility(e, default_robot(), 0.45, 0.05)
    assert margin < -0.05 and cond < 6.0 and f < 0.45 * 184.0
    assert np.isfinite(e.condition) and e.condition > 1.0


def test_fourier_segment_round_trips_and_follows_the_excitation():
    e = _design()
    seg = Segment(t0=0.5, duration=e.duration, start=(0.0, 0.0, 0.0), goal=(0.0, 0.0, 0.0),
                  profile='fourier', coefficients=tuple(e.to_array()), seq=3)
    back = Segment.from_array(seg.to_array())
    assert back == seg
    value, rate = back.sample(1.7)
    np.testing.assert_allclose(value, e.sample(1.2)[0][0])
    np.testing.assert_allclose(rate, e.sample(1.2)[1][0])
    with pytest.raises(ValueError):
        Segment(t0=0.0, duration=1.0, start=(0, 0, 0), goal=(0, 0, 0), profile='fourier',
                coefficients=tuple(e.to_array()))           # not whole periods


def test_robot_file_overlays_robot_yaml_and_refuses_bad_files(tmp_path):
    assert robot_from_file('') is default_robot()
    good = tmp_path / 'good.yaml'
    good.write_text('dynamics:\n  slider_mass: 8.5\nfriction:\n  viscous: 99.0\n')
    r = robot_from_file(str(good))
    assert r.masses.slider_mass == 8.5 and r.friction.viscous == 99.0
    assert r.masses.link1_mass == default_robot().masses.link1_mass
    for text, match in (('dynamics:\n  slider_mas: 1.0\n', 'slider_mas'),
                        ('dynamics:\n  slider_mass: -1.0\n', 'slider_mass'),
                        ('dynamics:\n  slider_mass: heavy\n', 'slider_mass .* not a number'),
                        ('dynamics:\n  platform_inertia: [0.1, 0.2]\n', 'platform_inertia'),
                        ('[1, 2]\n', 'mapping')):
        bad = tmp_path / 'bad.yaml'
        bad.write_text(text)
        with pytest.raises(ConfigError, match=match):
            robot_from_file(str(bad))
    with pytest.raises(ConfigError, match='missing'):
        robot_from_file(str(tmp_path / 'missing.yaml'))
    # a file written again is read again (a tool that writes a robot file and runs it)
    good.write_text('dynamics:\n  slider_mass: 9.25\n')
    r = robot_from_file(str(good))
    assert r.masses.slider_mass == 9.25 and r.friction.viscous == default_robot().friction.viscous


def test_identify_exits_2_on_a_directory_without_a_bag(tmp_path, capsys):
    from spm_control.tools import identify
    (tmp_path / 'empty').mkdir()
    assert identify.main([str(tmp_path / 'empty'), '--out', str(tmp_path / 'out')]) == 2
    assert 'identify:' in capsys.readouterr().err


def test_case_study_refuses_a_robot_file_it_cannot_read(tmp_path, capsys):
    pytest.importorskip('rclpy')
    from spm_control.tools import case_study
    bad = tmp_path / 'bad.yaml'
    bad.write_text('dynamics:\n  no_such_key: 1.0\n')
    with pytest.raises(SystemExit) as err:
        case_study.main(['--case', 'A', '--controller', 'C3', '--plant-robot', str(bad)])
    assert err.value.code == 2
    assert 'no_such_key' in capsys.readouterr().err


@pytest.mark.slow          # six closed loops (and their kernel's compilation on a cold cache)
def test_the_ros_free_loop_takes_a_plant_robot_and_a_controller_robot(tmp_path, capsys):
    from spm_sim import closed_loop
    heavy = tmp_path / 'heavy.yaml'
    heavy.write_text('dynamics:\n  platform_mass: 14.0\n')
    assert closed_loop.main(['--duration', '0.6', '--plant-robot', str(heavy),
                             '--controller-robot', str(heavy)]) == 0
    assert 'C3' in capsys.readouterr().out
