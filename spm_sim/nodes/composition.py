"""spm_graph: several nodes of the graph composed in one process (``ros2 run spm_control graph``).

The nodes are the same classes ``ros2 run spm_control plant`` (and the others) run, each
with its own name, parameters, services and topics: ``ros2 param set /spm_controller
controller C2`` works as before.  They share one process, one thread and one executor, so
a message from one to another takes the middleware's intra-process path and wakes no thread
of another process: on a small (virtual) machine those wake-ups are what a 1 kHz loop
across processes spends most of its time on (README, "Benchmarks").  Parameters go per node
in a params file (``config/spm.yaml`` has a section per node); a ``-p name:=value`` on the
command line reaches every node that declares ``name``.  Under ``ros2 launch``, give such a
process no ``name=``: it would rename every node in it.
"""
from __future__ import annotations

import argparse
import sys


def _plant():
    from spm_sim.nodes.plant_node import PlantNode
    return PlantNode


def _kinematics():
    from spm_control.nodes.kinematics_node import KinematicsNode
    return KinematicsNode


def _controller():
    from spm_control.nodes.controller_node import ControllerNode
    return ControllerNode


def _commander():
    from spm_control.nodes.commander_node import CommanderNode
    return CommanderNode


def _recorder():
    from spm_control.nodes.recorder_node import RecorderNode
    return RecorderNode


def _visualizer():
    from spm_control.nodes.visualizer_node import VisualizerNode
    return VisualizerNode


#: node -> its class (imported when asked for: only the nodes composed are loaded)
NODES = {
    'plant': _plant,
    'kinematics': _kinematics,
    'controller': _controller,
    'commander': _commander,
    'record': _recorder,
    'visualizer': _visualizer,
}
#: what ``graph`` runs without --nodes: the loop and its companions
DEFAULT_NODES = ('plant', 'kinematics', 'controller', 'commander')


def parse_nodes(text: str) -> list[str]:
    """Return the node list of --nodes (comma separated); ValueError naming what is wrong."""
    names = [n.strip() for n in text.split(',') if n.strip()]
    bad = [n for n in names if n not in NODES]
    if bad or not names:
        raise ValueError(f'--nodes: unknown {bad or "(empty)"}; choose from {", ".join(NODES)}')
    if len(set(names)) != len(names):
        raise ValueError(f'--nodes: a node named twice in {names}')
    # the controller first (its reader is served first when a state comes: the loop's answer
    # is not queued behind the others), the plant last (when it publishes its first state,
    # every reader here exists)
    return sorted(names, key=lambda n: (n != 'controller') + 2 * (n == 'plant'))


def main(args=None) -> int:
    """Entry point of ``ros2 run spm_control graph [--nodes a,b,...] [--ros-args ...]``."""
    from rclpy.utilities import remove_ros_args

    from spm_control.nodes.process import run_nodes
    argv = list(sys.argv if args is None else args)
    ap = argparse.ArgumentParser(prog='graph', description=__doc__.split('\n\n')[0])
    ap.add_argument('--nodes', default=','.join(DEFAULT_NODES),
                    help=f'comma-separated, from {", ".join(NODES)} '
                         f'(default {",".join(DEFAULT_NODES)})')
    ns = ap.parse_args(remove_ros_args(argv)[1:])
    try:
        names = parse_nodes(ns.nodes)
    except ValueError as exc:
        ap.error(str(exc))
    classes = [NODES[n]() for n in names]
    return run_nodes(classes, argv)


if __name__ == '__main__':
    raise SystemExit(main())
