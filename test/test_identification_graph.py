"""Identification through the ROS graph, the short version of `make identify`."""
import subprocess

import numpy as np
import pytest

pytest.importorskip('rclpy')
from conftest import EXE_DIR  # noqa: E402
from spm_control import identification as idn  # noqa: E402
from spm_control.config import default_robot, robot_from_file  # noqa: E402
from spm_control.tools import identify  # noqa: E402
from spm_control.tools.identify_proof import robot_yaml, secret_robot  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.mark.skipif(not (EXE_DIR / 'case_study').exists(), reason='not built')
def test_an_excitation_bag_of_a_secret_robot_identifies_its_masses_and_friction(tmp_path):
    secret_file = tmp_path / 'secret.yaml'
    secret_file.write_text(robot_yaml(secret_robot(3)))
    res = subprocess.run([str(EXE_DIR / 'case_study'), '--case', 'E', '--controller', 'C3',
                          '--mode', 'lockstep', '--seed', '3', '--plant-robot',
                          str(secret_file), '--out', str(tmp_path / 'E')],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    bag = tmp_path / 'E' / 'caseE_C3' / 'bag'
    data = identify.identify([bag], tmp_path / 'id')
    identify.identify([bag], tmp_path / 'id2')
    assert ((tmp_path / 'id' / 'identified.yaml').read_bytes()
            == (tmp_path / 'id2' / 'identified.yaml').read_bytes())
    base = idn.base_parameters(default_robot())
    truth = base.matrix @ idn.standard_parameters(robot_from_file(str(secret_file)))
    value = np.array(data['value'])
    for j, name in enumerate(base.names):
        if name.startswith(('fv', 'fc', 'ms')):        # masses and friction: within 3 %
            assert abs(value[j] - truth[j]) <= 0.03 * abs(truth[j]), (name, value[j], truth[j])
    # the overlay is a robot file as it is
    fitted = robot_from_file(str(tmp_path / 'id' / 'identified.yaml'))
    assert fitted.friction.viscous == pytest.approx(
        robot_from_file(str(secret_file)).friction.viscous, rel=0.03)
