"""Start the spm_control graph: plant, kinematics, controller, commander, visualizer.

    ros2 launch spm_control spm.launch.py controller:=C2 mode:=lockstep use_sim_time:=false
    ros2 launch spm_control spm.launch.py visualize:=false      # without robot_markers
    ros2 launch spm_control spm.launch.py composed:=false       # one process per node
    ros2 launch spm_control spm.launch.py params_file:=results/tune/tuned.yaml   # tuned gains

All nodes read config/spm.yaml, then ``params_file`` (default: spm.yaml again), e.g. the
``tuned.yaml`` of ``tune``; the arguments override what they name.  By default plant,
kinematics, controller and commander are composed in one process (``graph``: the 1 kHz loop
wakes no other process); the recorder and the visualizer run in their own.  The composed
process has no ``name=`` (it would rename every node in it).  The plant is the clock source,
so it never uses sim time itself.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node


def generate_launch_description():
    """Build the LaunchDescription: the loop (composed or not), visualizer, recorder."""
    params = os.path.join(get_package_share_directory('spm_control'), 'config', 'spm.yaml')
    controller = LaunchConfiguration('controller')
    mode = LaunchConfiguration('mode')
    use_sim_time = LaunchConfiguration('use_sim_time')
    extra = LaunchConfiguration('params_file')
    lockstep = PythonExpression(["'", mode, "' == 'lockstep'"])
    # opt-in: the 1 kHz loop's two processes at a real-time priority (needs CAP_SYS_NICE)
    priority = LaunchConfiguration('rt_priority')
    rt_prefix = PythonExpression(["'chrt -f ", priority, "' if int('", priority,
                                  "') > 0 else ''"])
    composed = LaunchConfiguration('composed')
    apart = UnlessCondition(composed)
    # lockstep has no deadline: a pause of the machine is not a lost plant
    watchdog = PythonExpression(['10.0 if ', lockstep, ' else 0.05'])
    return LaunchDescription([
        DeclareLaunchArgument('controller', default_value='C1', description='C1 | C2 | C3'),
        DeclareLaunchArgument('mode', default_value='realtime', description='realtime | lockstep'),
        DeclareLaunchArgument('params_file', default_value=params,
                              description='a params file read after spm.yaml by the controller '
                                          '(and the composed graph), e.g. tune\'s tuned.yaml'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='controller, commander, kinematics on /clock'),
        DeclareLaunchArgument('record', default_value='false',
                              description='also start spm_recorder (rosbag2 MCAP)'),
        DeclareLaunchArgument('bag', default_value='spm_bag', description='bag directory'),
        DeclareLaunchArgument('rt_priority', default_value='0',
                              description='> 0: run plant and controller under chrt -f at this '
                                          'priority (a loaded machine misses far fewer 1 kHz '
                                          'cycles; needs CAP_SYS_NICE)'),
        DeclareLaunchArgument('composed', default_value='true',
                              description='plant, kinematics, controller, commander in one '
                                          'process (false: one process per node)'),
        DeclareLaunchArgument('visualize', default_value='true',
                              description='also start spm_visualizer (robot_markers for RViz2 '
                                          '/ Foxglove)'),
        # composed: every override reaches every node in the process that declares it
        Node(package='spm_control', executable='graph', prefix=rt_prefix,
             arguments=['--nodes', 'plant,kinematics,controller,commander'],
             parameters=[params, extra, {'mode': mode, 'controller': controller,
                                         'use_sim_time': use_sim_time,
                                         'feedback_reliable': lockstep,
                                         'watchdog_timeout': watchdog}],
             output='screen', condition=IfCondition(composed)),
        Node(package='spm_control', executable='plant', name='spm_plant', prefix=rt_prefix,
             parameters=[params, {'mode': mode}], output='screen', condition=apart),
        Node(package='spm_control', executable='kinematics', name='spm_kinematics',
             parameters=[params, {'use_sim_time': use_sim_time,
                                  'feedback_reliable': lockstep}], output='screen',
             condition=apart),
        Node(package='spm_control', executable='controller', name='spm_controller',
             prefix=rt_prefix,
             parameters=[params, extra, {'controller': controller,
                                         'use_sim_time': use_sim_time,
                                         'feedback_reliable': lockstep,
                                         'watchdog_timeout': watchdog}],
             output='screen', condition=apart),
        Node(package='spm_control', executable='commander', name='spm_commander',
             parameters=[params, {'use_sim_time': use_sim_time}], output='screen',
             condition=apart),
        Node(package='spm_control', executable='record', name='spm_recorder',
             parameters=[{'output': LaunchConfiguration('bag')}], output='screen',
             condition=IfCondition(LaunchConfiguration('record'))),
        Node(package='spm_control', executable='visualizer', name='spm_visualizer',
             parameters=[params, {'use_sim_time': use_sim_time}], output='screen',
             condition=IfCondition(LaunchConfiguration('visualize'))),
    ])
