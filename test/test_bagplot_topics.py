"""plot reads a bag's topics as rows of spm_control.interface.TOPICS (fast: no bag, no ROS)."""
from spm_control import interface as itf
from spm_control.tools.bagplot import bag


def test_a_recorded_topic_is_read_as_its_row_namespace_aside():
    assert bag.topic_row('/joint_states') is itf.topic('joint_states')
    assert bag.topic_row('/robot1/joint_states') is itf.topic('joint_states')
    assert bag.topic_row('/reference') is itf.topic('reference')
    assert bag.topic_row('/clock') is itf.topic('/clock')


def test_a_topic_whose_name_only_ends_like_a_row_is_not_that_row():
    assert bag.topic_row('/tf_joint_states') is itf.topic('tf_joint_states')
    assert bag.topic_row('/my_reference') is None
    assert bag.topic_row('/not_a_topic_of_ours') is None


def test_every_topic_plot_reads_is_a_row():
    read = (bag.JOINT_STATES, bag.CONTROLLER_STATE, bag.REFERENCE, bag.CONTROLLER_STATUS,
            bag.FORCE_SETPOINT, bag.TOOL_WRENCH, bag.PLANT_STATUS)
    assert len(set(read)) == len(read)
    assert all(row in itf.TOPICS for row in read)
