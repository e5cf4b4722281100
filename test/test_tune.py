"""tune: the cost and its constraints, the draws, tuned.yaml, determinism, the node reads it."""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from spm_control.tools import tune as tool
from spm_sim import study
from spm_sim import tune

ROOT = Path(__file__).resolve().parents[1]
GOOD = {'settling_time': 1.0, 'believed_error_deg': 0.02, 'overshoot': 0.05,
        'time_saturated': 0.2, 'stable': True, 'off_stops': True}


def test_cost_is_settling_plus_weighted_error_and_overshoot():
    cost, ok = tune.run_cost(GOOD, 4.0, 0.5)
    assert ok and cost == pytest.approx(1.0 + 10.0 * 0.02 + 10.0 * 0.05), cost


@pytest.mark.parametrize('change', [{'stable': False}, {'off_stops': False},
                                    {'time_saturated': 0.26 * 3.5},
                                    {'settling_time': math.nan}])
def test_a_violated_constraint_is_penalised(change):
    cost, ok = tune.run_cost({**GOOD, **change}, 4.0, 0.5)
    assert not ok and cost >= tune.PENALTY, (change, cost)


def test_robust_cost_is_the_95th_percentile():
    costs = list(range(1, 21))
    assert tune.robust_cost(costs) == pytest.approx(np.percentile(costs, 95))


def test_search_spaces_hold_table_1_and_every_controller():
    from spm_control.controllers import PID_CONTROLLERS
    physics = study.physics_from_config()
    assert set(tune.SEARCH_SPACES) == set(PID_CONTROLLERS) | {'C4', 'C5'}
    assert set(PID_CONTROLLERS) == {'C1', 'C2', 'C3'}
    assert tool.parse_args(['--out', '/tmp/x']).controllers == ['C1', 'C2', 'C3']
    for c, space in tune.SEARCH_SPACES.items():
        t1 = tune.table1_gains(c, physics)
        for k, (lo, hi) in space.items():
            assert 0 < lo < t1[k] < hi, (c, k, lo, t1[k], hi)


def test_draws_reuse_the_study_seeds_and_validation_draws_are_apart():
    d = tune.draw_index(3, 7)
    assert d < tune.VALIDATION_BASE and tune.draw_index(9999, 99999) < tune.VALIDATION_BASE
    factors = tune.draw_factors(d)
    assert [f for f, _, _ in factors] == list(tune.TUNE_FACTORS)
    for f, level, seed in factors:
        assert level == study.FACTORS[f].full_scale
        assert seed == study.seed_of(f, level, d)
    with pytest.raises(tune.TuneError, match='seed must be'):
        tune.draw_index(10_000, 0)


def test_evaluate_is_the_study_measure_on_the_combined_draw():
    physics = study.physics_from_config()
    gains = tune.table1_gains('C2', physics)
    rows = tune.evaluate('C2', gains, 'B', [None, 5], physics, 2.5)
    nominal = study.run_one(study.RunSpec('B', 'C2', 'mass', 0.0, 0, duration=2.5), physics)
    assert rows[0]['settling_time'] == nominal['settling_time'], (rows[0], nominal)
    assert rows[1]['settling_time'] != rows[0]['settling_time']
    assert all(r['feasible'] for r in rows), rows


def test_evaluate_c5_runs_its_natural_frequency_and_damping_on_the_draws():
    physics = study.physics_from_config()
    gains = tune.table1_gains('C5', physics)
    assert gains == {'natural_frequency': 40.0, 'damping_ratio': 1.0}, gains
    rows = tune.evaluate('C5', gains, 'A', [None, 5], physics, 2.5)
    nominal = study.run_one(study.RunSpec('A', 'C5', 'mass', 0.0, 0, duration=2.5), physics)
    assert rows[0]['settling_time'] == nominal['settling_time'], (rows[0], nominal)
    assert rows[1]['settling_time'] != rows[0]['settling_time']
    assert all(r['feasible'] for r in rows), rows
    # the trial's gains reach the law: a slower omega_n settles later on the nominal robot
    slow = tune.evaluate('C5', {**gains, 'natural_frequency': 10.0}, 'A', [None], physics, 2.5)
    assert slow[0]['settling_time'] > rows[0]['settling_time'] + 0.1, (slow, rows)
    with pytest.raises(ValueError, match='C5 has no gains'):
        physics.with_gains('C5', {'kp': [1.0] * 3})


CONTACT_GOOD = {'contact_settling_time': 0.2, 'contact_force_error': 0.01,
                'contact_force_overshoot': 0.1, 'peak_contact_force': 22.0,
                'max_contact_force': 40.0, 'contact_losses': 0, 'stable': True}


def test_contact_cost_is_settling_plus_weighted_error_and_overshoot():
    cost, ok = tune.contact_run_cost(CONTACT_GOOD)
    assert ok and cost == pytest.approx(0.2 + 10.0 * 0.01 + 1.0 * 0.1), cost


@pytest.mark.parametrize('change', [{'stable': False}, {'contact_losses': 1},
                                    {'peak_contact_force': 40.5},
                                    {'contact_settling_time': math.inf}, {}])
def test_a_violated_contact_constraint_is_penalised(change):
    row = {**CONTACT_GOOD, **change} if change else {'reason': 'failed'}
    cost, ok = tune.contact_run_cost(row)
    assert not ok and cost >= tune.PENALTY, (change, cost)


def test_env_stiffness_draws_are_seeded_log_uniform_in_range():
    ks = [tune.env_stiffness_of(tune.draw_index(0, d)) for d in range(200)]
    assert ks == [tune.env_stiffness_of(tune.draw_index(0, d)) for d in range(200)]
    lo, hi = tune.ENV_STIFFNESS_RANGE
    assert all(lo <= k <= hi for k in ks)
    logs = np.log10(ks)                   # log-uniform: each decade holds about half
    assert 0.35 < np.mean(logs < 4.0) < 0.65, np.mean(logs < 4.0)
    assert tune.env_stiffness_of(None) is None


def test_evaluate_c4_is_the_contact_case_on_the_combined_draw():
    from spm_sim.contact_case import run_contact_case
    physics = study.physics_from_config()
    gains = tune.table1_gains('C4', physics)
    assert gains == {'stiffness': 400.0, 'damping_ratio': 1.0, 'force_bandwidth': 60.0,
                     'force_ti': 0.3}, gains
    rows = tune.evaluate('C4', gains, 'C', [None, tune.draw_index(0, 2)], physics, 4.0)
    nominal = run_contact_case('C4').metrics()
    assert rows[0]['contact_settling_time'] == nominal['contact_settling_time'], rows[0]
    assert rows[0]['feasible'] and rows[0]['case'] == 'C', rows[0]
    d = tune.draw_index(0, 2)
    assert rows[1]['env_stiffness'] == pytest.approx(tune.env_stiffness_of(d))
    assert rows[1]['contact_settling_time'] != rows[0]['contact_settling_time']
    assert [f for f, _, _ in tune.draw_factors(d, tune.CONTACT_FACTORS)] == \
        list(tune.CONTACT_FACTORS)


def test_gains_are_rounded_and_written_as_doubles():
    assert tune.round_gain(131234.5678) == 131200.0
    assert tune.round_gain(0.0401449) == 0.04014
    for x in (1e-05, 25000.0, 2e5, 0.5):
        text = tool.report._yaml_float(x)
        assert float(text) == x and ('.' in text.split('e')[0]), text


def _tuned_yaml(tmp_path, gains):
    class NS:
        seed, trials, batch, draws, case_names, controllers = 0, 1, 1, 1, ['A'], list(gains)
        physics = study.physics_from_config()
    path = tmp_path / 'tuned.yaml'
    path.write_text(tool.tuned_yaml(gains, NS))
    return path


def test_tuned_yaml_is_a_params_file_of_the_controller(tmp_path):
    import yaml
    gains = {'C1': {'kp': 131100.0, 'ti': 0.3717, 'td': 0.04014}}
    data = yaml.safe_load(_tuned_yaml(tmp_path, gains).read_text())
    assert data['spm_controller']['ros__parameters']['C1'] == {
        'kp': [131100.0] * 3, 'ti': [0.3717] * 3, 'td': [0.04014] * 3}


def test_tuned_yaml_writes_c4_stiffness_per_axis_and_the_rest_as_doubles(tmp_path):
    import yaml
    gains = {'C4': {'stiffness': 1474.0, 'damping_ratio': 0.6669, 'force_bandwidth': 189.2,
                    'force_ti': 1.0}}
    data = yaml.safe_load(_tuned_yaml(tmp_path, gains).read_text())
    assert data['spm_controller']['ros__parameters']['C4'] == {
        'stiffness': [1474.0] * 3, 'damping_ratio': 0.6669, 'force_bandwidth': 189.2,
        'force_ti': 1.0}
    assert isinstance(data['spm_controller']['ros__parameters']['C4']['force_ti'], float)


def test_tuned_yaml_writes_c5_gains_per_axis_as_its_schema_reads_them(tmp_path):
    import yaml

    from spm_control.controllers import inverse_dynamics_config_from_params
    gains = {'C5': {'natural_frequency': 61.5, 'damping_ratio': 0.85}}
    data = yaml.safe_load(_tuned_yaml(tmp_path, gains).read_text())
    c5 = data['spm_controller']['ros__parameters']['C5']
    assert c5 == {'natural_frequency': [61.5] * 3, 'damping_ratio': [0.85] * 3}, c5
    cfg = inverse_dynamics_config_from_params({'C5': c5})
    assert cfg.natural_frequency == (61.5,) * 3 and cfg.damping_ratio == (0.85,) * 3


@pytest.mark.ros
@pytest.mark.slow
def test_the_controller_node_reads_c4_from_tuned_yaml(start_node, ros_node, tmp_path):
    pytest.importorskip('rclpy')
    from rcl_interfaces.srv import GetParameters
    gains = {'C4': {'stiffness': 1474.0, 'damping_ratio': 0.6669, 'force_bandwidth': 189.2,
                    'force_ti': 1.0}}
    path = _tuned_yaml(tmp_path, gains)
    proc = start_node('controller', ['--ros-args', '--params-file', str(path),
                                     '-p', 'controller:=C4'])
    cli = ros_node.create_client(GetParameters, 'spm_controller/get_parameters')
    assert cli.wait_for_service(timeout_sec=30.0), proc.log()
    names = [f'C4.{k}' for k in gains['C4']] + ['controller']
    fut = cli.call_async(GetParameters.Request(names=names))
    assert ros_node.spin_until(fut.done, 20.0), proc.log()
    v = dict(zip(names, fut.result().values))
    assert list(v['C4.stiffness'].double_array_value) == [1474.0] * 3, proc.log()
    for k in ('damping_ratio', 'force_bandwidth', 'force_ti'):
        assert v[f'C4.{k}'].double_value == gains['C4'][k], (k, v[f'C4.{k}'], proc.log())
    assert v['controller'].string_value == 'C4', proc.log()
    assert proc.alive(), proc.log()


@pytest.mark.ros
@pytest.mark.slow
def test_the_controller_node_starts_with_tuned_yaml(start_node, ros_node, tmp_path):
    pytest.importorskip('rclpy')
    from rcl_interfaces.srv import GetParameters
    gains = {'C1': {'kp': 131100.0, 'ti': 0.3717, 'td': 0.04014},
             'C3': {'kp': 2345.0, 'ti': 1e-05 * 1e5, 'td': 0.005},
             'C5': {'natural_frequency': 61.5, 'damping_ratio': 0.85}}
    path = _tuned_yaml(tmp_path, gains)
    proc = start_node('controller', ['--ros-args', '--params-file', str(path)])
    cli = ros_node.create_client(GetParameters, 'spm_controller/get_parameters')
    assert cli.wait_for_service(timeout_sec=30.0), proc.log()
    names = [f'{c}.{k}' for c in gains for k in gains[c]]
    fut = cli.call_async(GetParameters.Request(names=names))
    assert ros_node.spin_until(fut.done, 20.0), proc.log()
    got = {n: list(v.double_array_value) for n, v in zip(names, fut.result().values)}
    for c, g in gains.items():
        for k, v in g.items():
            assert got[f'{c}.{k}'] == [v] * 3, (c, k, got, proc.log())
    assert proc.alive(), proc.log()


def _tune(out: Path, workers: int, controller='C2'):
    cmd = [sys.executable, '-m', 'spm_control.tools.tune', '--controller', controller,
           '--quick', '--trials', '6', '--batch', '3', '--duration', '2.5', '--workers',
           str(workers), '--out', str(out)]
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    # a good run ends clean: no worker outlives its scheduler and logs a failed heartbeat
    assert 'Traceback' not in res.stderr and 'CommClosedError' not in res.stderr, res.stderr
    return res


@pytest.mark.slow
def test_quick_tune_is_the_same_on_1_and_2_workers(tmp_path):
    _tune(tmp_path / 'one', 1)
    _tune(tmp_path / 'two', 2)
    for name in ('tuned.yaml', 'trials.csv', 'summary.json', 'validation.md'):
        assert (tmp_path / 'one' / name).read_bytes() == (tmp_path / 'two' / name).read_bytes()
    for name in ('history.png', 'tradeoff.png', 'timing.json'):
        assert (tmp_path / 'two' / name).stat().st_size > 0, name
    trials = (tmp_path / 'two' / 'trials.csv').read_text().splitlines()
    assert len(trials) == 1 + 6 and trials[1].startswith('C2,0,15000.0,100.0,0.2,True'), trials


@pytest.mark.slow     # a Dask cluster, 20 closed-loop runs
def test_quick_tune_of_c5_tunes_its_natural_frequency_and_damping(tmp_path):
    import yaml
    res = _tune(tmp_path / 'c5', 1, 'C5')
    trials = (tmp_path / 'c5' / 'trials.csv').read_text().splitlines()
    assert trials[0].startswith('controller,trial,natural_frequency,damping_ratio,'), trials
    assert len(trials) == 1 + 6 and trials[1].startswith('C5,0,40.0,1.0,True'), trials
    c5 = yaml.safe_load((tmp_path / 'c5' / 'tuned.yaml').read_text())[
        'spm_controller']['ros__parameters']['C5']
    assert set(c5) == {'natural_frequency', 'damping_ratio'}, c5
    lo, hi = tune.SEARCH_SPACES['C5']['natural_frequency']
    assert len(set(c5['natural_frequency'])) == 1 and lo <= c5['natural_frequency'][0] <= hi
    summary = json.loads((tmp_path / 'c5' / 'summary.json').read_text())
    val = summary['validation']['C5']
    assert set(val) == {'Table 1', 'tuned'} and set(val['tuned']['cases']) == {'A'}, val
    assert val['tuned']['robust_cost'] < tune.PENALTY, val     # feasible on fresh draws
    assert '| C5 | default: natural_frequency 40, damping_ratio 1 | A |' in res.stdout, \
        res.stdout


@pytest.mark.slow
def test_quick_tune_of_c4_is_the_same_on_1_and_2_workers(tmp_path):
    _tune(tmp_path / 'one', 1, 'C4')
    _tune(tmp_path / 'two', 2, 'C4')
    for name in ('tuned.yaml', 'trials.csv', 'summary.json', 'validation.md'):
        assert (tmp_path / 'one' / name).read_bytes() == (tmp_path / 'two' / name).read_bytes()
    trials = (tmp_path / 'two' / 'trials.csv').read_text().splitlines()
    assert len(trials) == 1 + 6 and trials[1].startswith('C4,0,400.0,1.0,60.0,0.3,True'), \
        trials
    import yaml
    c4 = yaml.safe_load((tmp_path / 'two' / 'tuned.yaml').read_text())[
        'spm_controller']['ros__parameters']['C4']
    assert set(c4) == set(tune.SEARCH_SPACES['C4']), c4
