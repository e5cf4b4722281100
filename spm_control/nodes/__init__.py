"""The ROS layer: one node per module; the only code that imports rclpy and message types.

The console scripts enter here, not in the node modules: :func:`launch` takes over SIGINT
and SIGTERM *before* rclpy, numpy and the compiled kernels are imported (a second or two), so
that a Ctrl-C at any moment - during start-up too - stops the node cleanly, exit code 0.
"""
import importlib
import signal

#: signals received so far (run_node stops its loop when this is not empty)
STOP_REQUESTS: list[int] = []


#: from the first stop request to the end of the process at the most [s]: wherever a stop
#: gets stuck (a middleware call during start-up, the interpreter's finalisation), it ends
STOP_LIMIT = 8.0


def _request_stop(signum, _frame):
    if not STOP_REQUESTS:
        import threading
        guard = threading.Timer(STOP_LIMIT, _stop_now)
        guard.daemon = True
        guard.start()
    STOP_REQUESTS.append(signum)


def _stop_now() -> None:
    import os
    import sys
    print(f'stopping took over {STOP_LIMIT} s: exiting now', file=sys.stderr, flush=True)
    os._exit(0)


def _ignore_signal(_signum, _frame) -> None:
    """Handle a signal received during the teardown: nothing to do, it is ending anyway."""


def _ignore_signals() -> None:
    """Ignore SIGINT and SIGTERM from now on (at the C level: also while Python finalises).

    A signal caught just before the switch is run by Python just after it, when its handler
    is SIG_IGN: Python then raises "Signal 2 ignored due to race condition" (OSError) at the
    next check.  The switch is retried until it is done with nothing pending.
    """
    for _ in range(10):
        try:
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, signal.SIG_IGN)
            _checkpoint()          # a call: where a pending signal is run, here, caught
            return
        except OSError:
            continue


def _checkpoint() -> None:
    """Do nothing (a function call, at which Python runs the signal handlers due)."""


def launch(module: str) -> int:
    """Install the stop handlers, import ``spm_control.nodes.<module>`` and run its main()."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _request_stop)
    node_module = importlib.import_module(module)
    if STOP_REQUESTS:             # stopped while starting: nothing was running yet; a second
        _ignore_signals()         # signal must not kill the interpreter as it finalises
        return 0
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
