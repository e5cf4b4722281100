"""case_study --case C over DDS (lockstep): C4 presses as in the ROS-free loop."""
import json
import subprocess
import sys

import pytest

pytest.importorskip('rclpy')
from conftest import CASE_C, EXE_DIR  # noqa: E402
from spm_sim.contact_case import run_contact_case  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]

#: the targets for C4's default gains (docs/c4.md)
TARGETS = {'contact_force_overshoot': 0.10, 'contact_settling_time': 0.3,
           'contact_force_error': 0.01}


@pytest.mark.skipif(not (EXE_DIR / 'case_study').exists(), reason='not built')
def test_lockstep_case_c_meets_the_targets_and_matches_the_ros_free_loop(tmp_path, case_studies):
    run = case_studies.run(*CASE_C)           # lockstep, env stiffness 1e4 N/m
    m = json.loads((run / 'metrics.json').read_text())
    for key, bound in TARGETS.items():
        assert m[key] <= bound, (key, m)
    assert m['contact_losses'] == 0 and m['peak_contact_force'] <= m['max_contact_force'], m
    ref = run_contact_case('C4', 1e4).metrics()
    # the force set point reaches C4 when the plant's clock (100 Hz) shows press_time: a few
    # ms late, with the robot at rest at the approach pose; the metrics count from the touch
    assert abs(m['peak_contact_force'] - ref['peak_contact_force']) < 0.05 * 20.0, (m, ref)
    assert abs(m['contact_settling_time'] - ref['contact_settling_time']) < 0.02, (m, ref)
    assert abs(m['contact_force_error'] - ref['contact_force_error']) < 0.005, (m, ref)
    # plot on the same bag: the press found from the set force the controller applied, its
    # metrics by the same functions (the press starts at the first state the controller
    # answered with it, 1 ms at most after the plan's press_time)
    out = tmp_path / 'plots'
    res = subprocess.run([sys.executable, '-m', 'spm_control.tools.bagplot',
                          str(run / 'bag'), '--out', str(out), '--labels',
                          'C4'], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert '| C4 press 1 |' in res.stdout, res.stdout
    presses = json.loads((out / 'metrics.json').read_text())['C4']['presses']
    assert len(presses) == 1, presses
    press = presses[0]
    assert press['force_setpoint'] == m['force_setpoint']
    assert 0.0 <= press['press_time'] - 1.2 <= 0.0015, press           # cases.yaml's times
    assert 0.0 <= press['release_time'] - 2.4 <= 0.0015, press
    assert press['contact_losses'] == m['contact_losses']
    for key in ('contact_force_overshoot', 'peak_contact_force', 'touch_time'):
        assert press[key] == pytest.approx(m[key], rel=1e-9), (key, press, m)
    assert press['contact_force_error'] == pytest.approx(m['contact_force_error'], abs=1e-3)
    assert press['contact_settling_time'] == pytest.approx(m['contact_settling_time'], abs=2e-3)
    assert (out / 'C4' / 'contact_force.png').stat().st_size > 10000
