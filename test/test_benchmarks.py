"""make bench's scripts run: the in-process benchmarks end to end, and the rclpy floor.

Numbers are not checked (timing targets live in make bench, never in a test): that every
benchmark runs and writes what the table reads.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_the_in_process_benchmarks_run_and_write_their_keys(tmp_path):
    """Every controller's step (C4 pressing and free) and the study's closed loops."""
    out = tmp_path / 'bench.json'
    res = subprocess.run([sys.executable, str(ROOT / 'benchmarks' / 'run.py'), '--skip-graph',
                          '--only', 'dpk,controllers,study', '--out', str(out)],
                         capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    got = json.loads(out.read_text())
    for key in ('dpk_all_us', 'controller_step_us_C1', 'controller_step_us_C3',
                'controller_step_us_C4', 'controller_step_us_C4_free',
                'study_sim_s_per_wall_s_per_core'):
        assert got[key] > 0, key
    assert '| controller_step_us_C4 |' in res.stdout
    assert 'plant_realtime_factor' not in got              # --only ran only what it names


def test_only_refuses_a_step_it_does_not_know(tmp_path):
    res = subprocess.run([sys.executable, str(ROOT / 'benchmarks' / 'run.py'), '--only',
                          'controllers,warp', '--out', str(tmp_path / 'b.json')],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 2 and 'no step warp' in res.stderr


@pytest.mark.slow
@pytest.mark.ros
def test_the_floor_runs_its_two_nodes_and_answers_every_state():
    env = dict(os.environ, SPM_BENCH_ROS_DOMAIN_ID=os.environ.get('ROS_DOMAIN_ID', '0'))
    res = subprocess.run([sys.executable, str(ROOT / 'benchmarks' / 'floor.py'), '--seconds',
                          '2', '--runs', '1', '--json'], capture_output=True, text=True,
                         timeout=300, env=env)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    run = json.loads(res.stdout.strip().splitlines()[-1])['runs'][0]
    assert run['cycles'] >= 1000 and run['answers'] >= run['cycles'] - 50
