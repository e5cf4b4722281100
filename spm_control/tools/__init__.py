"""Tools: the case-study runner, bag plots, the kinematics CLI, the plant figures."""
