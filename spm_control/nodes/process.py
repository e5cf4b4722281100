"""The process loop of the nodes: init, construct, spin, tear down (the Jazzy form).

One context, one EventsExecutor, one thread for every node of the process; the realtime
plant's deadlines are kept by the loop itself; a stop request (:mod:`spm_control.nodes.signals`)
ends it cleanly, and the teardown is bounded.
"""
from __future__ import annotations

import gc
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.logging import get_logger
from rclpy.signals import SignalHandlerOptions

from spm_control.exit_codes import INVALID_INPUT
from spm_control.nodes.scheduling import raise_loop_thread
from spm_control.nodes.signals import (STOP_REQUESTS, arm_stop_watchdog, disarm_stop_watchdog,
                                       hold_signals_for_teardown, ignore_signals,
                                       install_stop_handlers)

#: longest wait of the node loop [s]: how soon a stop request is seen
IDLE_WAIT = 0.05


def destroy_node(node) -> None:
    """Destroy ``node`` with its action servers and clients.

    rclpy's ``destroy_node`` leaves a node's action ends alive, and the node's middleware
    participant with them, until the exit: there Fast DDS deletes the participant in a static
    destructor while the middleware's graph-listener thread still reads it (a segfault or an
    abort after a clean stop).
    """
    from rclpy.action import ActionClient, ActionServer
    for waitable in list(node.waitables):
        if isinstance(waitable, (ActionClient, ActionServer)):
            waitable.destroy()
    node.destroy_node()


def run_node(node_factory, args=None) -> int:
    """Init, construct, spin and tear down one node: :func:`run_nodes` of one factory."""
    return run_nodes([node_factory], args)


def run_nodes(node_factories, args=None) -> int:
    """Init, construct, spin and tear down nodes in this process (the Jazzy form).

    Several factories compose the nodes in one process, on one thread: each keeps its name,
    parameters, services and topics, and the messages between them go through the
    middleware's intra-process path - no thread of another process to wake up per message.

    The executor is rclpy's EventsExecutor: it waits in C++ and wakes only for work (the
    default SingleThreadedExecutor rebuilds its wait set in Python at every wake-up and misses
    a fifth of a 1 kHz loop's cycles).  A node that must act at wall-clock instants (the
    realtime plant) defines ``next_deadline()`` (monotonic seconds, or None) and
    ``on_deadline()``: the loop waits for events only until the earliest deadline, so the
    instants are absolute and never drift, whatever the executor's timers do.

    SIGINT and SIGTERM only ask the loop to stop: no KeyboardInterrupt is ever raised inside
    a callback or a compiled kernel, the nodes are destroyed (and may still log) while their
    context is valid, and the process exits 0.  Returns the exit code.
    """
    install_stop_handlers()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    context = rclpy.get_default_context()
    nodes, executor = [], None
    code = 0
    try:
        for factory in node_factories:
            try:
                nodes.append(factory())
            except (ValueError, FileExistsError) as exc:      # refused start-up parameters
                get_logger(factory.__name__).error(f'cannot start: {exc}')
                code = INVALID_INPUT.code   # what the process exits with, the guard's too
                return code
        executor = EventsExecutor(context=context)
        for node in nodes:
            executor.add_node(node)
        # what start-up made (modules, kernels, tables) is never garbage: out of the
        # collector's reach, a collection in the loop has only the loop's own objects to scan
        gc.collect()
        gc.freeze()
        # this thread, the loop's, at the real-time priority asked for, once the threads of
        # the DDS participant and of the executor (its first spin starts its timers' thread)
        # exist: they keep the normal policy, the loop's thread alone is raised
        executor.spin_once(timeout_sec=0.0)
        raise_loop_thread(nodes)
        timed = [n for n in nodes if hasattr(n, 'next_deadline')]
        checked = 0.0                  # when the context was last seen valid [s, monotonic]
        while not STOP_REQUESTS:
            now = time.monotonic()
            if now - checked > IDLE_WAIT:            # (a lock and a call: not every event)
                if not context.ok():
                    break
                checked = now
            deadline, node = None, None
            for n in timed:
                d = n.next_deadline()
                if d is not None and (deadline is None or d < deadline):
                    deadline, node = d, n
            if deadline is None:
                executor.spin_once(timeout_sec=IDLE_WAIT)
            elif deadline > now:
                executor.spin_once(timeout_sec=min(deadline - now, IDLE_WAIT))
            else:
                node.on_deadline()
                executor.spin_once(timeout_sec=0.0)    # behind schedule: callbacks still run
    except ExternalShutdownException:
        pass
    finally:
        # the teardown is short and bounded: a second Ctrl-C must not cut it (a Python
        # handler that does nothing: a signal caught at any moment of the teardown is
        # harmless), nor kill the interpreter while it finalises (then SIG_IGN, at the end)
        hold_signals_for_teardown()
        # bounded by the one stop watchdog (armed by the first stop request, else now):
        # should rclpy's teardown hang (rare, with the EventsExecutor shut down before the
        # nodes), the process still ends, and not with 0
        arm_stop_watchdog(code)
        for node in reversed(nodes):
            destroy_node(node)
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown(context=context)
        disarm_stop_watchdog()
        ignore_signals()
    return code
