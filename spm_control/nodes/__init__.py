"""The ROS layer: one node per module; the only code that imports rclpy and message types.

The console scripts enter here, not in the node modules: :func:`launch` takes over SIGINT
and SIGTERM *before* rclpy, numpy and the compiled kernels are imported (a second or two), so
that a Ctrl-C at any moment - during start-up too - stops the node cleanly, exit code 0.
Each entry point imports its node module inside a function (an import statement, deferred),
so that the heavy imports come after the handlers.  The plant and the composed graph enter
in :mod:`spm_sim.nodes` (the package that may import both sides, docs/architecture.md).
"""
from spm_control.nodes.signals import STOP_REQUESTS, ignore_signals, install_stop_handlers


def launch(load_main) -> int:
    """Install the stop handlers, then import a node module (``load_main()``), run its main()."""
    install_stop_handlers()
    main = load_main()
    if STOP_REQUESTS:             # stopped while starting: nothing was running yet; a second
        ignore_signals()          # signal must not kill the interpreter as it finalises
        return 0
    return main()


def _kinematics_main():
    from spm_control.nodes.kinematics_node import main
    return main


def _controller_main():
    from spm_control.nodes.controller_node import main
    return main


def _commander_main():
    from spm_control.nodes.commander_node import main
    return main


def _recorder_main():
    from spm_control.nodes.recorder_node import main
    return main


def _visualizer_main():
    from spm_control.nodes.visualizer_node import main
    return main


def kinematics() -> int:
    """``ros2 run spm_control kinematics``."""
    return launch(_kinematics_main)


def controller() -> int:
    """``ros2 run spm_control controller``."""
    return launch(_controller_main)


def commander() -> int:
    """``ros2 run spm_control commander``."""
    return launch(_commander_main)


def record() -> int:
    """``ros2 run spm_control record``."""
    return launch(_recorder_main)


def visualizer() -> int:
    """``ros2 run spm_control visualizer``."""
    return launch(_visualizer_main)
