"""The plant's and the controller's ``robot_file``: a file that cannot be read stops the node."""
import time

import pytest

pytest.importorskip('rclpy')

pytestmark = [pytest.mark.ros, pytest.mark.slow]

BAD = {'missing': (None, 'No such file'),
       'unknown key': ('dynamics:\n  platform_mas: 3.0\n', 'platform_mas is not a key'),
       'not a number': ('dynamics:\n  platform_mass: heavy\n', 'platform_mass')}


@pytest.mark.parametrize('exe', ['controller', 'plant'])
@pytest.mark.parametrize('case', list(BAD))
def test_a_node_refuses_a_robot_file_it_cannot_use(start_node, tmp_path, exe, case):
    text, reason = BAD[case]
    path = tmp_path / 'robot.yaml'
    if text is not None:
        path.write_text(text)
    node = start_node(exe, ['--ros-args', '-p', f'robot_file:={path}'])
    end = time.monotonic() + 120.0
    while node.alive() and time.monotonic() < end:
        time.sleep(0.05)
    assert not node.alive(), f'{exe} kept running with a bad robot_file:\n{node.log()[-2000:]}'
    assert node.proc.returncode == 2
    log = node.log()
    assert 'cannot start' in log and str(path) in log and reason in log, log[-2000:]
