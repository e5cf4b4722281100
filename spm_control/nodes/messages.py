"""Message <-> array conversion at the nodes' boundary, checked (MessageError says what is wrong).

The 1 kHz messages go as bytes (:mod:`spm_control.nodes.wire`); the others as rclpy messages.
The states and statuses are typed (``spm_interfaces/msg``): :func:`filled` builds one from
its fields by name, :func:`fields_of` reads one back as plain Python (what a test or a tool
compares), :func:`segment_msg` / :func:`segment_of` carry a reference segment.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from spm_control.nodes import wire
from spm_control.nodes.command_label import parse_label

JOINT_NAMES = ('a1', 'a2', 'a3')


class MessageError(ValueError):
    """A received message is malformed (the text says what is wrong)."""


def filled(msg, **fields):
    """Return ``msg`` with ``fields`` set by name, numpy values as plain Python.

    A float field takes any real number (an int too), a bool array numpy's bools, a float
    array any sequence or array; None leaves a field at its default.  An unknown name raises
    AttributeError (a typo is not a silent field).
    """
    kinds = msg.get_fields_and_field_types()
    for name, value in fields.items():
        kind = kinds.get(name)
        if kind is None:
            raise AttributeError(f'{type(msg).__name__} has no field {name!r}')
        if value is None:
            continue
        base = kind.split('[')[0].removeprefix('sequence<').split(',')[0].rstrip('>')
        cast = _CASTS.get(base)
        if cast is not None:
            value = [cast(v) for v in value] if kind != base else cast(value)
        setattr(msg, name, value)
    return msg


_CASTS = {'double': float, 'float': float, 'boolean': bool, 'string': str,
          **{f'{u}int{n}': int for u in ('', 'u') for n in (8, 16, 32, 64)}}


def fields_of(msg) -> dict:
    """Return a message's fields as plain Python: numbers, strings, lists, nested dicts."""
    return {name: _plain(getattr(msg, name)) for name in msg.get_fields_and_field_types()}


def _plain(value):
    if hasattr(value, 'get_fields_and_field_types'):
        return fields_of(value)
    if isinstance(value, np.ndarray) or hasattr(value, 'typecode'):    # array.array too
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value.item() if isinstance(value, np.generic) else value


def stamp_of(msg, stamp_ns: int):
    """Set ``msg.header.stamp`` to stamp_ns [ns] (sim time); return ``msg``."""
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return msg


#: the fields of spm_interfaces/ControllerState that controller_state_bytes takes (all but the
#: header), by name
CONTROLLER_STATE_FIELDS = frozenset(wire.CONTROLLER_STATE_ARRAYS + (
    'controller', 'saturated', 'singularity', 'wrench', 'sensor_fault', 'contact_force',
    'force_demand', 'contact_force_setpoint', 'contact_guard', 'loop_period', 'compute_time',
    'watchdog', 'invalid_messages'))


def controller_state_bytes(stamp_ns: int, **f) -> bytes:
    """Serialise an spm_interfaces/ControllerState stamped stamp_ns [ns] from its fields.

    Every field but the header, by name (``wrench``: force then torque, 6 values); the bytes
    are what rclpy serialises (test_wire), built without its per-field conversion: the
    state is published from inside the 1 kHz loop.
    """
    if set(f) != CONTROLLER_STATE_FIELDS:
        raise TypeError(f'ControllerState fields: missing '
                        f'{sorted(CONTROLLER_STATE_FIELDS - set(f))}, unknown '
                        f'{sorted(set(f) - CONTROLLER_STATE_FIELDS)}')
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return wire.encode_controller_state(
        sec, nanosec, f['controller'],
        [float(v) for name in wire.CONTROLLER_STATE_ARRAYS for v in f[name]],
        [bool(v) for v in f['saturated']], float(f['singularity']),
        [float(v) for v in f['wrench']], f['sensor_fault'],
        (float(f['contact_force']), float(f['force_demand']),
         float(f['contact_force_setpoint'])), bool(f['contact_guard']),
        (float(f['loop_period']), float(f['compute_time'])), bool(f['watchdog']),
        int(f['invalid_messages']))


def segment_msg(seg):
    """Return the spm_interfaces/ReferenceSegment of a :class:`spm_control.trajectory.Segment`."""
    from spm_interfaces.msg import ReferenceSegment
    return filled(ReferenceSegment(), seq=seg.seq, t0=seg.t0, duration=seg.duration,
                  space=seg.space, profile=seg.profile, start=seg.start, goal=seg.goal,
                  coefficients=seg.coefficients)


def segment_of(msg):
    """Return the :class:`spm_control.trajectory.Segment` of a ReferenceSegment (ValueError)."""
    from spm_control.trajectory import Segment
    values = [msg.t0, msg.duration, *msg.start, *msg.goal, *msg.coefficients]
    if not all(map(math.isfinite, values)):
        raise ValueError(f'segment values must be finite, got {values}')
    return Segment(t0=float(msg.t0), duration=float(msg.duration), start=tuple(msg.start),
                   goal=tuple(msg.goal), space=msg.space, profile=msg.profile,
                   seq=int(msg.seq), coefficients=tuple(float(c) for c in msg.coefficients))


def recorder_fields(msg) -> dict:
    """Return a RecorderStatus as dicts: ``bag``, ``counts``, ``refused`` (by topic).

    ``counts``: topic -> messages written; ``refused``: topic -> why it is not recorded.
    """
    return {'bag': msg.bag,
            'counts': {t.topic: int(t.count) for t in msg.topics if not t.refused},
            'refused': {t.topic: t.refused for t in msg.topics if t.refused}}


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


def wrench_stamped_bytes(stamp_ns: int, frame_id: str, force, torque) -> bytes:
    """Serialise a geometry_msgs/WrenchStamped (force [N], torque [N m]) stamped stamp_ns."""
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    return wire.encode_wrench_stamped(sec, nanosec, frame_id, force, torque)


def read_wrench(data: bytes) -> tuple[int, np.ndarray]:
    """(stamp [ns], wrench (6,): force [N] then torque [N m]) of a serialised WrenchStamped.

    Raises MessageError when the bytes are not a WrenchStamped of finite values.
    """
    try:
        sec, nanosec, _, force, torque = wire.decode_wrench_stamped(data)
    except wire.WireError as exc:
        raise MessageError(str(exc)) from None
    values = force + torque
    if not all(map(math.isfinite, values)):
        raise MessageError(f'non-finite wrench {list(values)}')
    return sec * 1_000_000_000 + nanosec, np.array(values)


def vector3_msg(v):
    """geometry_msgs/Vector3 of the (3,) array ``v`` (x, y, z)."""
    from geometry_msgs.msg import Vector3
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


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


def raw_stamp_ns(data: bytes) -> int:
    """header.stamp [ns] of a serialised message (CDR, either byte order) starting with a Header.

    Raises MessageError when the bytes are not CDR or too short for a stamp.
    """
    try:
        sec, nanosec = wire.decode_stamp(data)
    except wire.WireError as exc:
        raise MessageError(str(exc)) from None
    return sec * 1_000_000_000 + nanosec


def interface_typestore(share=None):
    """Return a rosbags typestore of ROS 2 Jazzy's types and spm_interfaces' messages.

    spm_interfaces' definitions are read from its installed ``msg/*.msg`` (``share``: that
    package's share directory, by default ament's), so that a bag written with this store
    carries each channel's full definition.
    """
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    if share is None:
        from ament_index_python.packages import get_package_share_directory
        share = get_package_share_directory('spm_interfaces')
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(Path(share, 'msg').glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'spm_interfaces/msg/{path.stem}'))
    store.register(types)
    return store
