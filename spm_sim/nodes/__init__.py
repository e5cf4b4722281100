"""The simulator's ROS layer: the plant node, and the graph that composes it with the others.

It sits above :mod:`spm_control.nodes` (docs/architecture.md): it may import the node
modules of both packages, which is why the ``plant`` and ``graph`` entry points are here.
"""
from spm_control.nodes import launch


def _plant_main():
    from spm_sim.nodes.plant_node import main
    return main


def _graph_main():
    from spm_sim.nodes.composition import main
    return main


def plant() -> int:
    """``ros2 run spm_control plant``."""
    return launch(_plant_main)


def graph() -> int:
    """``ros2 run spm_control graph``: several nodes in one process."""
    return launch(_graph_main)
