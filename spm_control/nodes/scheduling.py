"""Real-time priority of the thread that runs the 1 kHz loop (SCHED_FIFO, as ros2_control does).

A realtime loop only: in mode lockstep (no deadline, as fast as it can) nothing is asked.
Only the loop's thread is raised: the process loop asks for it once the nodes, and so the DDS
participant and its threads, exist - those stay SCHED_OTHER.  Not permitted (no CAP_SYS_NICE
and no rtprio limit), the loop runs as before and one line says how to permit it.  The
kernel's RT throttling (``/proc/sys/kernel/sched_rt_runtime_us`` of every
``sched_rt_period_us``) bounds what a runaway loop can take of a CPU (docs/realtime.md).
"""
from __future__ import annotations

import os
import threading

#: the parameter a node declares to ask for it (0 = off)
PARAMETER = 'thread_priority'
#: how to permit SCHED_FIFO to a user or a container (said once when it is refused)
HOW_TO_PERMIT = ('to permit it, give the user an rtprio limit (a group `realtime` with '
                 '"@realtime - rtprio 99" in /etc/security/limits.d/99-realtime.conf, the user '
                 'in it, a new login) or run the container with --cap-add=sys_nice')


def asks(node) -> int:
    """Return the priority a node asks for: its ``thread_priority``, 0 in mode lockstep.

    Lockstep has no deadline: its loop runs as fast as it can, and under SCHED_FIFO it would
    take its CPU from every normal thread of the machine (up to the RT throttling's bound).
    """
    if node.has_parameter('mode') and node.get_parameter('mode').value == 'lockstep':
        return 0
    return int(node.get_parameter(PARAMETER).value)


def loop_priority(nodes):
    """(highest ``thread_priority`` the nodes of a process ask for, the node asking it).

    (0, None) when no node asks for one.
    """
    asked = [(asks(n), i) for i, n in enumerate(nodes) if n.has_parameter(PARAMETER)]
    if not asked:
        return 0, None
    priority, i = max(asked)
    return (priority, nodes[i]) if priority > 0 else (0, None)


def raise_loop_thread(nodes) -> bool:
    """Put the calling thread, only it, under SCHED_FIFO at the nodes' :func:`loop_priority`.

    Returns True when granted; when refused, the node asking logs one warning saying how to
    permit it; 0 asks for nothing (the policy is left as it is).
    """
    priority, node = loop_priority(nodes)
    if priority <= 0:
        return False
    try:
        # pid 0: on Linux the calling thread alone (scheduling policies are per thread)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as exc:
        node.get_logger().warning(
            f'{PARAMETER} {priority}: SCHED_FIFO refused ({exc.strerror}), the loop runs at '
            f'normal priority; {HOW_TO_PERMIT}')
        return False
    node.get_logger().info(f'loop thread {threading.get_native_id()} at SCHED_FIFO priority '
                           f'{priority}')
    return True
