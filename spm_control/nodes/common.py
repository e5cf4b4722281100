"""Helpers shared by the nodes: the Jazzy ``main()`` pattern and message <-> array conversion.

Only node modules import this file (it imports rclpy and message types).
"""
from __future__ import annotations

import array
import gc
import json
import math
import os
import re
import signal
import struct
import sys
import threading
import time

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

from spm_control.nodes import wire
from spm_control.nodes.parameters import TABLES, coerce, defaults

JOINT_NAMES = ('a1', 'a2', 'a3')
#: longest wait of the node loop [s]: how soon a stop request is seen
IDLE_WAIT = 0.05
#: longest teardown of a node [s] before the process ends regardless
TEARDOWN_LIMIT = 5.0

#: what a 1 kHz loop reads: the newest sample wins, no retransmission asked for.
SENSOR_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                        history=HistoryPolicy.KEEP_LAST)
#: what the 1 kHz streams are written with: reliable with a second of history, so that a
#: reader that asks for it (a recorder, which adapts to its publishers) gets what a busy
#: machine made it miss re-sent; the loop's own best-effort readers ask for nothing, and a
#: KEEP_LAST writer never blocks.  Measured: no cost against best effort at 1 kHz.
STREAM_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)
#: user requests and low-rate topics: reliable.
RELIABLE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                          history=HistoryPolicy.KEEP_LAST)
#: status topics: latched in ROS's convention (depth 1, transient local): a late reader,
#: ``ros2 topic echo --once`` included, gets the newest message.
STATUS_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: what a lockstep graph writes: reliable and transient local with a deep history, so that a
#: reader whose side of the discovery completes after the writer's (a recorder, on a busy
#: machine) still gets every message from the first one: a lockstep bag is complete
LOCKSTEP_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                          history=HistoryPolicy.KEEP_LAST,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: the reference segment: latched, so that a (re)started controller gets the last one.
REFERENCE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           history=HistoryPolicy.KEEP_LAST,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)


class NodeParameters:
    """A node's parameter table (:mod:`spm_control.nodes.parameters`) bound to the node.

    Declares every parameter (description, range, read-only) with its default from config/;
    a new value is checked in the on-set callback - its type and range, then ``check`` (the
    node's cross-checks, through the core's own validation) on the whole candidate set - and
    refused with the reason, the running values kept; once accepted it is applied in the
    post-set callback (``apply(names)``), never while it is being validated.
    ``values`` holds the applied values, as plain Python numbers, strings and lists.
    """

    def __init__(self, node, table_name: str, check=None, apply=None):
        self._node = node
        self._specs = {p.name: p for p in TABLES[table_name]}
        self._check = check or (lambda cand: '')
        self._apply = apply
        values = {}
        for name, value in defaults(table_name).items():
            spec = self._specs[name]
            desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only,
                                       dynamic_typing=True)
            if spec.choices:
                desc.additional_constraints = 'one of ' + ', '.join(spec.choices)
            elif spec.lo is not None:
                desc.additional_constraints = f'in [{spec.lo:g}, {spec.hi:g}]'
            node.declare_parameter(name, value, desc)
            values[name] = coerce(spec, _plain(node.get_parameter(name).value))
        reason = self._check(values)
        if reason:
            raise ValueError(f'invalid parameters: {reason}')
        self.values = values
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._on_applied)

    def _candidate(self, params) -> dict:
        cand = dict(self.values)
        for p in params:
            if p.name in self._specs:
                cand[p.name] = coerce(self._specs[p.name], _plain(p.value))
        return cand

    def _on_set(self, params) -> SetParametersResult:
        try:
            reason = self._check(self._candidate(params))
        except ValueError as exc:
            reason = str(exc)
        if reason:
            self._node.get_logger().warning(f'parameters refused: {reason}')
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _on_applied(self, params) -> None:
        self.values = self._candidate(params)
        names = [p.name for p in params if p.name in self._specs]
        if self._apply and names:
            self._apply(names)


def _plain(value):
    """Parameter value as plain Python (arrays of the rcl types become lists)."""
    if isinstance(value, (array.array, tuple)) or hasattr(value, 'tolist'):
        return list(value.tolist() if hasattr(value, 'tolist') else value)
    return value


class MessageError(ValueError):
    """A received message is malformed (the text says what is wrong)."""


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
    from spm_control.nodes import (STOP_REQUESTS as stop_requests, _ignore_signal,
                                   _ignore_signals, _request_stop)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _request_stop)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    context = rclpy.get_default_context()
    nodes, executor = [], None
    code = 0
    try:
        for factory in node_factories:
            try:
                nodes.append(factory())
            except (ValueError, FileExistsError) as exc:      # refused start-up parameters
                print(f'[{factory.__name__}] cannot start: {exc}', file=sys.stderr)
                return 2
        executor = EventsExecutor(context=context)
        for node in nodes:
            executor.add_node(node)
        # what start-up made (modules, kernels, tables) is never garbage: out of the
        # collector's reach, a collection in the loop has only the loop's own objects to scan
        gc.collect()
        gc.freeze()
        timed = [n for n in nodes if hasattr(n, 'next_deadline')]
        checked = 0.0                  # when the context was last seen valid [s, monotonic]
        while not stop_requests:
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
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, _ignore_signal)
        # bounded: should rclpy's teardown ever hang (it once did, 1 exit in many tries, with
        # the EventsExecutor shut down first), the process still ends
        guard = threading.Timer(TEARDOWN_LIMIT, _end_now, args=(code,))
        guard.daemon = True
        guard.start()
        for node in reversed(nodes):
            node.destroy_node()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown(context=context)
        guard.cancel()
        _ignore_signals()
    return code


def _end_now(code: int) -> None:
    print(f'teardown took over {TEARDOWN_LIMIT} s: exiting now', file=sys.stderr, flush=True)
    os._exit(code)


class LowLatency:
    """Hold the CPUs out of deep idle states while the node runs (PM QoS, opt-in).

    Writing 0 to ``/dev/cpu_dma_latency`` and keeping it open asks the kernel for zero wake-up
    latency: an idle CPU polls instead of halting, so a message wakes its reader in
    microseconds, not the hundreds a halted (virtual) CPU takes.  Costs power; needs root.
    """

    DEVICE = '/dev/cpu_dma_latency'

    def __init__(self, logger):
        self._fd = None
        try:
            self._fd = os.open(self.DEVICE, os.O_WRONLY)
            os.write(self._fd, struct.pack('i', 0))
            logger.info(f'low_latency: {self.DEVICE} held at 0 (CPUs kept out of deep idle)')
        except OSError as exc:
            logger.warning(f'low_latency refused ({exc}): the CPUs may idle deeply')

    def release(self) -> None:
        """Let the CPUs idle as they like again."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def status_msg(**fields) -> String:
    """Build a status message: JSON of plain numbers, strings, lists (never numpy reprs)."""
    return String(data=json.dumps(fields, default=_json_plain, sort_keys=True))


def _json_plain(value):
    if hasattr(value, 'tolist'):
        return value.tolist()
    raise TypeError(f'{type(value).__name__} is not JSON serialisable')


def joint_state_arrays(msg, need_velocity: bool = True):
    """(position, velocity) (3,) each from a JointState with names a1 a2 a3 (any order).

    Raises MessageError with the reason when names, lengths or values are wrong.
    """
    return joint_arrays(msg.name, msg.position, msg.velocity, need_velocity)


def joint_arrays(names, position, velocity, need_velocity: bool = True):
    """(position, velocity) (3,) each from a JointState's fields (:func:`joint_state_arrays`)."""
    if len(position) != 3:
        raise MessageError(f'position must have 3 values, got {len(position)}')
    if need_velocity and len(velocity) != 3:
        raise MessageError(f'velocity must have 3 values, got {len(velocity)}')
    pos = np.array(position, dtype=float)
    vel = np.array(velocity, dtype=float) if len(velocity) == 3 else np.zeros(3)
    if list(names) != list(JOINT_NAMES):               # the plant's order: no reordering
        names = list(names)
        if sorted(names) != sorted(JOINT_NAMES) or len(names) != 3:
            raise MessageError(f'joint names must be {list(JOINT_NAMES)}, got {names}')
        order = [names.index(n) for n in JOINT_NAMES]
        pos, vel = pos[order], vel[order]
    _check_finite_state(pos, vel)
    return pos, vel


def _check_finite_state(position, velocity) -> None:
    """Raise MessageError unless every position and velocity value is finite."""
    if not math.isfinite(sum(position) + sum(velocity)):
        raise MessageError(f'non-finite joint state: position {[float(x) for x in position]}, '
                           f'velocity {[float(x) for x in velocity]}')


def read_joint_state(data: bytes, need_velocity: bool = True):
    """(stamp [ns], frame_id, position, velocity) of a serialised JointState (a raw take).

    Raises MessageError when the bytes, the names, the lengths or the values are wrong.
    """
    fast = wire.decode_joint_state3(data)        # the plant's own shape, in one struct call
    if fast is not None:
        sec, nanosec, frame_id, values = fast
        _check_finite_state(values[0:3], values[3:6])
        return (sec * 1_000_000_000 + nanosec, frame_id, np.array(values[0:3]),
                np.array(values[3:6]))
    try:
        sec, nanosec, frame_id, names, pos, vel, _ = wire.decode_joint_state(data)
    except wire.WireError as exc:
        raise MessageError(str(exc)) from None
    a, v = joint_arrays(names, pos, vel, need_velocity)
    return sec * 1_000_000_000 + nanosec, frame_id, a, v


def joint_state_bytes(stamp_ns: int, frame_id: str, position, velocity, effort) -> bytes:
    """Serialise a JointState of joints a1 a2 a3 (what :func:`read_joint_state` reads)."""
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    return wire.encode_joint_state3(sec, nanosec, frame_id, position, velocity, effort)


def vector3_array(msg) -> np.ndarray:
    """(3,) array from a geometry_msgs/Vector3; MessageError when not finite."""
    arr = np.array([msg.x, msg.y, msg.z], dtype=float)
    if not np.all(np.isfinite(arr)):
        raise MessageError(f'non-finite vector {arr.tolist()}')
    return arr


def float_array(msg, length: int | None = 3) -> np.ndarray:
    """Array from a Float64MultiArray, checked for length and finiteness."""
    return checked_array(msg.data, length)


def checked_array(values, length: int | None = 3) -> np.ndarray:
    """Array of ``values``, checked for length and finiteness (MessageError)."""
    if isinstance(values, tuple) and len(values) == length and \
            all(map(math.isfinite, values)):
        return np.array(values)              # a decoded message: the common case, cheaply
    arr = np.asarray(values, dtype=float)
    if length is not None and arr.size != length:
        raise MessageError(f'expected {length} values, got {arr.size}')
    if not np.all(np.isfinite(arr)):
        raise MessageError(f'non-finite values {arr.tolist()}')
    return arr


def read_command(data: bytes) -> tuple[np.ndarray, int | None, str]:
    """(thrust (3,), stamp [ns] answered or None, sender) of a serialised force_command.

    Raises MessageError when the bytes are not a Float64MultiArray of 3 finite values.
    """
    fast = wire.decode_float64_array3(data)      # a controller's shape, in one struct call
    if fast is not None:
        label, values = fast
    else:
        try:
            dims, _, values = wire.decode_float64_array(data)
        except wire.WireError as exc:
            raise MessageError(str(exc)) from None
        label = dims[0][0] if dims else ''
    stamp, sender = parse_label(label)
    return checked_array(values, 3), stamp, sender


def command_bytes(thrust, label: str) -> bytes:
    """Serialise a force_command: 3 thrusts [N] under ``label`` (:func:`command_label`)."""
    return wire.encode_float64_array3([float(f) for f in thrust], label)


def array_bytes(values, dims=None) -> bytes:
    """Serialise a Float64MultiArray (as :func:`array_msg` builds it)."""
    flat = np.asarray(values, dtype=float).reshape(-1)
    layout, stride = [], int(flat.size)
    for label, size in dims or ():
        layout.append((label, int(size), stride))
        stride = stride // max(int(size), 1)
    return wire.encode_float64_array(flat.tolist(), layout)


def array_msg(values, dims=None) -> Float64MultiArray:
    """Float64MultiArray with optional layout dims [(label, size), ...] (row-major)."""
    msg = Float64MultiArray()
    flat = np.asarray(values, dtype=float).reshape(-1)
    msg.data = flat.tolist()
    if dims:
        stride = int(flat.size)
        for label, size in dims:
            msg.layout.dim.append(MultiArrayDimension(label=label, size=int(size),
                                                      stride=int(stride)))
            stride = stride // max(int(size), 1)
    return msg


def stamp_seconds(stamp) -> float:
    """builtin_interfaces/Time -> float seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def seconds_stamp(t: float):
    """Convert float seconds to (sec, nanosec), rounding to the nanosecond."""
    ns = int(round(t * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


class ReasonThrottle:
    """Count problems by kind and log each kind at most once per ``period`` seconds."""

    def __init__(self, logger, period: float = 1.0):
        self._logger = logger
        self._period = period
        self._last: dict[str, float] = {}
        self.counts: dict[str, int] = {}

    def warn(self, kind: str, text: str) -> None:
        """Count one problem of ``kind``; log ``text`` unless that kind was logged lately."""
        self.counts[kind] = self.counts.get(kind, 0) + 1
        now = time.monotonic()
        if now - self._last.get(kind, -math.inf) >= self._period:
            self._last[kind] = now
            self._logger.warning(f'{text} [{self.counts[kind]} so far]')


def problem_kind(exc: Exception) -> str:
    """Return a short key for a message problem: its text without the numbers."""
    return re.sub(r'[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?|nan|inf', '#', str(exc))[:40]


def command_label(stamp_ns: int | None, controller_id: str) -> str:
    """Layout label of a force_command: the state it answers and who sent it."""
    head = '' if stamp_ns is None else f'stamp:{stamp_ns} '
    return f'{head}controller:{controller_id}'


def parse_command_label(msg) -> tuple[int | None, str]:
    """(stamp [ns] of the state answered or None, controller id or '') of a force_command.

    A command typed by hand (``ros2 topic pub``) has neither: it answers no state and comes
    from the anonymous controller ''.
    """
    return parse_label(msg.layout.dim[0].label if msg.layout.dim else '')


def parse_label(label: str) -> tuple[int | None, str]:
    """(stamp [ns] or None, controller id or '') of a force_command's layout label."""
    stamp, sender = None, ''
    for word in label.split():
        key, _, value = word.partition(':')
        if key == 'stamp':
            try:
                stamp = int(value)
            except ValueError:
                stamp = None
        elif key == 'controller':
            sender = value
    return stamp, sender


#: joint_states ``header.frame_id`` of a plant run: 'run:<id>', new at every start and reset
RUN_PREFIX = 'run:'


def raw_stamp_ns(data: bytes) -> int:
    """header.stamp [ns] of a serialised (CDR, little-endian) message that starts with a Header."""
    sec = int.from_bytes(data[4:8], 'little', signed=True)
    nsec = int.from_bytes(data[8:12], 'little', signed=False)
    return sec * 1_000_000_000 + nsec
