"""The commander validates the measured orientation as every other input."""
import math

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from geometry_msgs.msg import Vector3  # noqa: E402

from spm_control.nodes.commander_node import CommanderNode  # noqa: E402

pytestmark = pytest.mark.ros   # a commander node in this process


@pytest.fixture
def commander():
    rclpy.init(args=['--ros-args', '-p', 'profile:=quintic'])
    node = CommanderNode()
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


@pytest.mark.parametrize('bad', [(math.nan, 0.0, 0.0), (1.5, 0.0, 0.0), (0.0, -2.0, 3.0)])
def test_an_invalid_orientation_is_ignored_and_set_points_still_work(commander, bad):
    commander.on_orientation(Vector3(x=0.05, y=0.0, z=0.0))
    commander.on_orientation(Vector3(x=bad[0], y=bad[1], z=bad[2]))
    assert commander.ignored_orientations == 1
    np.testing.assert_allclose(commander.current_phi, [0.05, 0.0, 0.0])
    commander.on_setpoint(Vector3(x=0.2, y=0.0, z=0.0))     # a duration from a valid start
    assert commander.seq == 1 and commander.pending.duration > 0.0
