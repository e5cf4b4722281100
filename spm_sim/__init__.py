"""spm_sim: the simulated 3-CPU SPM (rigid-body plant) and ROS-free closed-loop runs."""
