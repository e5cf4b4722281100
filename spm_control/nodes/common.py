"""Helpers shared by the nodes: the Jazzy ``main()`` pattern and message <-> array conversion.

Only node modules import this file (it imports rclpy and message types).
"""
from __future__ import annotations

import math
import time

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

JOINT_NAMES = ('a1', 'a2', 'a3')

#: 1 kHz state/command streams: newest sample wins, no retransmission (FACTS.md 2).
SENSOR_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                        history=HistoryPolicy.KEEP_LAST)
#: user requests and low-rate topics: reliable.
RELIABLE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                          history=HistoryPolicy.KEEP_LAST)
#: status topics: latched (the last 10 kept), so a late subscriber still sees them.
STATUS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: the reference segment: latched, so that a (re)started controller gets the last one.
REFERENCE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           history=HistoryPolicy.KEEP_LAST,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)


class MessageError(ValueError):
    """A received message is malformed (the text says what is wrong)."""


def run_node(node_factory, args=None) -> None:
    """Init, construct, spin, and tear down a node in the Jazzy form (ros2/examples)."""
    rclpy.init(args=args)
    node = None
    try:
        node = node_factory()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:                      # a callback caught mid-shutdown (Ctrl-C) is not
        if rclpy.ok():                     # an error; anything else is
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


class LatestSample:
    """The newest message of a topic, taken on demand - no Python callback per message.

    The subscription lives on a helper node that no executor spins: the middleware keeps the
    newest sample (KEEP_LAST 1) in its own threads and :meth:`take` fetches it.  A node that
    needs a 1 kHz stream only at 100 Hz then costs 100 Hz, not 1 kHz, of Python.
    """

    def __init__(self, node, msg_type, topic: str, qos=SENSOR_QOS):
        self._helper = rclpy.create_node(f'{node.get_name()}_sampler',
                                         namespace=node.get_namespace(), context=node.context,
                                         start_parameter_services=False, enable_rosout=False)
        self._sub = self._helper.create_subscription(msg_type, topic, lambda _m: None, qos)

    def take(self):
        """Return the newest message received since the last call, or None."""
        latest = None
        while True:
            with self._sub.handle:
                info = self._sub.handle.take_message(self._sub.msg_type, False)
            if info is None:
                return latest
            latest = info[0]

    def destroy(self) -> None:
        """Destroy the helper node."""
        self._helper.destroy_node()


def joint_state_arrays(msg, need_velocity: bool = True):
    """(position, velocity) (3,) each from a JointState with names a1 a2 a3 (any order).

    Raises MessageError with the reason when names, lengths or values are wrong.
    """
    names = list(msg.name)
    if sorted(names) != sorted(JOINT_NAMES) or len(names) != 3:
        raise MessageError(f'joint names must be {list(JOINT_NAMES)}, got {names}')
    if len(msg.position) != 3:
        raise MessageError(f'position must have 3 values, got {len(msg.position)}')
    if need_velocity and len(msg.velocity) != 3:
        raise MessageError(f'velocity must have 3 values, got {len(msg.velocity)}')
    order = [names.index(n) for n in JOINT_NAMES]
    pos = np.asarray(msg.position, dtype=float)[order]
    vel = np.asarray(msg.velocity, dtype=float)[order] if len(msg.velocity) == 3 else np.zeros(3)
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))):
        raise MessageError(f'non-finite joint state: position {pos.tolist()}, '
                           f'velocity {vel.tolist()}')
    return pos, vel


def vector3_array(msg) -> np.ndarray:
    """(3,) array from a geometry_msgs/Vector3; MessageError when not finite."""
    arr = np.array([msg.x, msg.y, msg.z], dtype=float)
    if not np.all(np.isfinite(arr)):
        raise MessageError(f'non-finite vector {arr.tolist()}')
    return arr


def float_array(msg, length: int | None = 3) -> np.ndarray:
    """Array from a Float64MultiArray, checked for length and finiteness."""
    arr = np.asarray(msg.data, dtype=float)
    if length is not None and arr.size != length:
        raise MessageError(f'expected {length} values, got {arr.size}')
    if not np.all(np.isfinite(arr)):
        raise MessageError(f'non-finite values {arr.tolist()}')
    return arr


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
    return ''.join(ch for ch in str(exc) if not (ch.isdigit() or ch in '.-+e'))[:40]
