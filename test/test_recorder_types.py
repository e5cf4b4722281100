"""The recorder on a topic whose type it cannot load: a clear error there, the rest recorded."""
import types

import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.qos import QoSProfile  # noqa: E402

from spm_control.nodes.recorder_node import RecorderNode, message_class  # noqa: E402

pytestmark = pytest.mark.ros   # a recorder node in this process


def test_message_class_says_why_a_type_cannot_be_loaded():
    for bad in ('no_such_pkg/msg/Nothing', 'std_msgs/msg/NoSuchType', 'not-a-type'):
        with pytest.raises(ValueError, match='cannot be loaded'):
            message_class(bad)


def test_an_unloadable_type_is_refused_and_the_other_topics_recorded(tmp_path):
    bag = tmp_path / 'bag'
    rclpy.init(args=['--ros-args', '-p', f'output:={bag}'])
    try:
        node = RecorderNode()
        topics = [('/controller_status', ['no_such_pkg/msg/Nothing']),
                  ('/joint_states', ['sensor_msgs/msg/JointState'])]
        node.get_topic_names_and_types = lambda: topics
        node.get_publishers_info_by_topic = \
            lambda topic: [types.SimpleNamespace(qos_profile=QoSProfile(depth=10))]
        node.discover()
        node.discover()                       # again (the timer): no exception, no repeat
        assert '/controller_status' in node.refused
        assert 'no_such_pkg/msg/Nothing' in node.refused['/controller_status']
        assert '/joint_states' in node.connections
        assert '/controller_status' not in node.connections
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    assert (bag / 'metadata.yaml').exists()
