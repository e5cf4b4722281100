"""spm_control: position control of the 3-CPU spherical parallel manipulator (ROS 2 Jazzy).

The core modules (kinematics, dynamics, pid, controllers, trajectory, metrics, visual, config)
import numpy and yaml only; numba, when it is installed, compiles their scalar kernels
(``_jit.kernel``), which otherwise run as plain Python - the same code either way.  The
tools (``plot``, ``case_study``) also use matplotlib and rosbags.  The ROS nodes live in
``spm_control.nodes`` and, with the tools, are the only code that imports rclpy.
"""
