"""spm_control: position control of the 3-CPU spherical parallel manipulator (ROS 2 Jazzy).

The modules of this package import numpy, scipy and yaml only; the ROS nodes live in
``spm_control.nodes`` and are the only code that imports rclpy.
"""
