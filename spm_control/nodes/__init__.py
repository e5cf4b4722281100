"""The ROS layer: one node per module; the only code that imports rclpy and message types.

The console scripts enter here, not in the node modules: :func:`launch` takes over SIGINT
and SIGTERM *before* rclpy, numpy and the compiled kernels are imported (a second or two), so
that a Ctrl-C at any moment - during start-up too - stops the node cleanly, exit code 0.
"""
import importlib
import signal

#: signals received so far (run_node stops its loop when this is not empty)
STOP_REQUESTS: list[int] = []


def _request_stop(signum, _frame):
    STOP_REQUESTS.append(signum)


def launch(module: str) -> int:
    """Install the stop handlers, import ``spm_control.nodes.<module>`` and run its main()."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _request_stop)
    node_module = importlib.import_module(module)
    if STOP_REQUESTS:
        return 0                  # stopped while starting: nothing was running yet
    return node_module.main()


def plant() -> int:
    """``ros2 run spm_control plant``."""
    return launch('spm_sim.nodes.plant_node')


def kinematics() -> int:
    """``ros2 run spm_control kinematics``."""
    return launch('spm_control.nodes.kinematics_node')


def controller() -> int:
    """``ros2 run spm_control controller``."""
    return launch('spm_control.nodes.controller_node')


def commander() -> int:
    """``ros2 run spm_control commander``."""
    return launch('spm_control.nodes.commander_node')


def record() -> int:
    """``ros2 run spm_control record``."""
    return launch('spm_control.nodes.recorder_node')


def visualizer() -> int:
    """``ros2 run spm_control visualizer``."""
    return launch('spm_control.nodes.visualizer_node')


def graph() -> int:
    """``ros2 run spm_control graph``: several nodes in one process."""
    return launch('spm_control.nodes.composition')
