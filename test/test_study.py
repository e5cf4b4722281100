"""The sensitivity study: factors, one run -> one row, the summary, the study executable."""
import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from spm_control import kinematics as kin
from spm_control.config import default_robot
from spm_control.tools import study as tool
from spm_sim import study
from spm_sim.closed_loop import run_case, set_point

ROOT = Path(__file__).resolve().parents[1]


def test_level_zero_reproduces_the_nominal_closed_loop():
    row = study.run_one(study.RunSpec('A', 'C2', 'mass', 0.0, 0, duration=1.5))
    m = run_case('A', 'C2', duration=1.5).metrics()
    assert row['off_stops'], row
    for key in ('settling_time', 'overshoot', 'peak_force'):
        assert row[key] == pytest.approx(m[key], rel=1e-12, abs=1e-12), (key, row, m)
    assert row['final_error_deg'] == pytest.approx(math.degrees(m['final_error']), rel=1e-12)
    # nothing differs between plant and controller: what it believes is what is
    assert row['invisible_error_deg'] < 1e-6, row


def test_a_1_mm_encoder_offset_is_invisible_to_the_controllers():
    for ctrl in ('C2', 'C3'):
        spec = study.RunSpec('A', ctrl, 'encoder_offset', 1e-3, 0, duration=3.0)
        row = study.run_one(spec)
        offsets = study.perturbation('encoder_offset', 1e-3, spec.seed, ctrl).plant[
            'stroke_offsets']
        assert np.abs(offsets).max() > 0.3e-3, offsets
        # the controller believes it is (almost) on the set point ...
        assert row['believed_error_deg'] < 0.06, row
        # ... while the platform is where strokes a_D - offset put it (eq. 3 inverted)
        phi = np.array([row['phi_x'], row['phi_y'], row['phi_z']])
        expect = kin.dpk(kin.ipk(set_point('A')) - offsets, hint=set_point('A'))
        off_deg = math.degrees(float(kin.rotation_angle(
            kin.cardan_rotation(expect).T @ kin.cardan_rotation(phi))))
        assert off_deg < 0.06, (ctrl, off_deg, row)
        assert row['true_error_deg'] > 0.2, row
        assert row['invisible_error_deg'] > 0.2, row


def test_draws_are_seeded_and_shared_by_every_controller_and_case():
    s1 = study.RunSpec('A', 'C1', 'mass', 0.2, 3)
    s2 = study.RunSpec('B', 'C3', 'mass', 0.2, 3)
    assert s1.seed == s2.seed == study.seed_of('mass', 0.2, 3)
    assert s1.seed != study.seed_of('mass', 0.2, 4) != study.seed_of('gains', 0.2, 3)
    p1 = study.perturbation('mass', 0.2, s1.seed, 'C1')
    p2 = study.perturbation('mass', 0.2, s2.seed, 'C3')
    assert p1.robot == p2.robot
    nominal = default_robot().masses
    ratio = p1.robot.masses.platform_mass / nominal.platform_mass
    assert 0.8 <= ratio <= 1.2 and ratio != 1.0, ratio
    assert study.perturbation('mass', 0.0, s1.seed, 'C1').robot == default_robot()


def test_each_factor_changes_what_it_names():
    seed = study.seed_of('x', 1.0, 0)
    p = study.perturbation('friction', 1.0, seed, 'C1')
    fr = default_robot().friction
    assert 0.5 <= p.plant['damping'] / fr.viscous <= 2.0
    assert 0.5 <= p.plant['friction'] / fr.coulomb <= 2.0
    g = study.perturbation('gains', 0.2, seed, 'C3').params['C3']
    assert all(800.0 <= k <= 1200.0 for k in g['kp']), g
    geo = study.perturbation('geometry', 1e-3, seed, 'C1').robot.geometry
    nom = default_robot().geometry
    assert 0 < abs(geo.c - nom.c) <= 1e-3 and 0 < abs(geo.d - nom.d) <= 1e-3
    assert study.perturbation('quantisation', 1e-5, seed, 'C1').plant == {
        'encoder_resolution': 1e-5}


def test_plan_runs_deterministic_levels_once():
    specs = study.plan(['encoder_offset', 'quantisation'], [0, 0.5, 1], 3, ['A'], ['C1'])
    by = [(s.factor, s.level, s.draw) for s in specs]
    assert by == [('encoder_offset', 0.0, 0), ('encoder_offset', 0.5e-3, 0),
                  ('encoder_offset', 0.5e-3, 1), ('encoder_offset', 0.5e-3, 2),
                  ('encoder_offset', 1e-3, 0), ('encoder_offset', 1e-3, 1),
                  ('encoder_offset', 1e-3, 2), ('quantisation', 0.0, 0),
                  ('quantisation', 5e-6, 0), ('quantisation', 1e-5, 0)]
    assert len({s.identity() for s in specs}) == 9     # the two level-0 runs are one


@pytest.mark.parametrize('argv, match', [
    (['--factors', 'wobble'], 'unknown factor'),
    (['--levels', '0,-1'], 'fraction of full scale'),
    (['--levels', '0,x'], 'comma list of numbers'),
    (['--draws', '0'], 'draws must be'),
    (['--cases', 'A,C'], 'unknown case'),
    (['--controllers', 'C1,C4'], 'unknown controller'),
    (['--scheduler', 'localhost'], 'tcp://HOST:PORT'),
    (['--scheduler', 'tcp://127.0.0.1:8786', '--workers', '2'], 'embedded cluster only'),
    (['--workers', '0'], 'workers must be'),
    (['--duration', '0.7'], 'duration must exceed'),
])
def test_bad_options_exit_2_with_the_reason(argv, match, capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        tool.main(argv + ['--out', str(tmp_path)])
    assert exc.value.code == 2
    assert match in capsys.readouterr().err


def test_a_failing_run_is_a_row_with_its_reason():
    row = study.run_one(study.RunSpec('Z', 'C1', 'mass', 0.0, 0, duration=1.1))
    assert row['stable'] is False and math.isnan(row['true_error_deg'])
    assert 'case must be one of' in row['reason'], row


def test_a_run_that_reaches_a_stop_is_unstable_with_the_reason():
    # offsets of up to 0.15 m (this draw: -64, -118, -116 mm) drive the robot onto a stop
    row = study.run_one(study.RunSpec('A', 'C2', 'encoder_offset', 0.15, 1, duration=1.0))
    assert not row['off_stops'] and not row['stable'], row
    assert 'hard stop touched at t = ' in row['reason'], row


def test_angles_are_exact_also_when_tiny():
    for phi, deg in (([1e-9, 0, 0], math.degrees(1e-9)), ([0, 0, 0.3], math.degrees(0.3))):
        assert study.runs._angle_deg(np.array(phi), np.zeros(3)) == pytest.approx(deg, rel=1e-12)


def test_most_sensitive_names_ties():
    assert study.most_sensitive({'C1': 1.0, 'C2': 0.95, 'C3': 0.5}) == 'C1=C2'
    assert study.most_sensitive({'C1': 0.1, 'C2': 0.2, 'C3': 0.5}) == 'C3'
    assert study.most_sensitive({'C1': 0.001, 'C2': 0.002, 'C3': 0.0}) == 'C1=C2=C3'


def test_core_imports_neither_dask_nor_rclpy():
    code = ('import sys, spm_sim.study\n'
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
            "('rclpy', 'dask', 'distributed'))\nassert not bad, bad\n")
    res = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stderr


def _study(out: Path, workers: int):
    cmd = [sys.executable, '-m', 'spm_control.tools.study', '--factors', 'encoder_offset',
           '--levels', '0,1', '--draws', '2', '--cases', 'A', '--controllers', 'C2,C3',
           '--duration', '2.5', '--workers', str(workers), '--out', str(out)]
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    return res


@pytest.mark.slow     # two Dask clusters
def test_tiny_study_on_dask_is_deterministic(tmp_path):
    _study(tmp_path / 'one', 1)
    _study(tmp_path / 'two', 2)
    one, two = tmp_path / 'one', tmp_path / 'two'
    assert (one / 'summary.json').read_bytes() == (two / 'summary.json').read_bytes()
    assert (one / 'runs.csv').read_bytes() == (two / 'runs.csv').read_bytes()
    for name in ('encoder_offset.png', 'overview.png', 'table.md', 'timing.json'):
        assert (two / name).stat().st_size > 0, name
    with open(two / 'runs.csv', newline='') as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * (1 + 2), rows
    for r in rows:
        assert r['stable'] == 'True', r
        if float(r['level']) == 0.0:
            # the level-0 row is the nominal closed loop of that controller
            m = run_case('A', r['controller'], duration=2.5).metrics()
            assert float(r['settling_time']) == pytest.approx(m['settling_time'], abs=1e-12)
            assert float(r['true_error_deg']) < 0.2, r
        else:
            assert float(r['true_error_deg']) > float(r['believed_error_deg']) + 0.1, r


@pytest.mark.slow     # a Dask cluster, 10 closed-loop runs
def test_study_runs_c5_beside_c3_on_dask(tmp_path):
    """C5 in the study as the PIDs: its rows, its column, the gains factor on its gains."""
    cmd = [sys.executable, '-m', 'spm_control.tools.study', '--factors', 'mass,gains',
           '--levels', '0,1', '--draws', '2', '--cases', 'A', '--controllers', 'C3,C5',
           '--duration', '2.5', '--workers', '1', '--no-progress', '--out', str(tmp_path)]
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    assert 'C5 shift p50 / p95 [deg]' in res.stdout, res.stdout
    with open(tmp_path / 'runs.csv', newline='') as f:
        rows = [r for r in csv.DictReader(f) if r['controller'] == 'C5']
    assert len(rows) == 1 + 1 + 2 + 2, rows            # the nominal row once per factor
    assert all(r['stable'] == 'True' for r in rows), rows
    nominal = run_case('A', 'C5', duration=2.5).metrics()
    by = {(r['factor'], float(r['level']) > 0): r for r in rows}
    assert float(by[('mass', False)]['settling_time']) == pytest.approx(
        nominal['settling_time'], abs=1e-12)
    # a mass error is a model error of C5's: a steady error from the wrong gravity term; a
    # gain error changes its error dynamics only (at rest: none)
    assert float(by[('mass', True)]['true_error_deg']) > 1e-3, by[('mass', True)]
    assert float(by[('gains', True)]['true_error_deg']) < 1e-4, by[('gains', True)]
    assert by[('gains', True)]['settling_time'] != by[('gains', False)]['settling_time']
