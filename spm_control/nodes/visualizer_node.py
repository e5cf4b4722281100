"""spm_visualizer: the robot in 3D as visualization_msgs/MarkerArray on ``robot_markers``.

On a timer (``rate_hz``, 30 Hz) the node takes the newest ``joint_states`` (no Python
callback per 1 kHz message), finds the orientation by DPK (tracking, as the controllers do),
asks :mod:`spm_control.visual` for the parts of the drawing and turns them into markers in
frame ``spm_base`` (origin O, z up; see that module).  The set point's ghost comes from the
latched ``reference`` segment (its goal), or from ``setpoint`` until a reference arrives.
The tool turns with the platform; the plane the plant's tool touches (``plant_status``:
``environment``, ``plane_point``, ``plane_normal``) and the newest ``tool_wrench`` (the F/T
sensor, drawn as the force on the tip) are drawn with it.
"""
from __future__ import annotations

import math
import time
import types

import numpy as np
from geometry_msgs.msg import Point, Pose, Vector3
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from spm_control import diagnostics as diag
from spm_control import frames, kinematics as kin
from spm_control import visual
from spm_control.config import robot_from_file
from spm_control.nodes import wire
from spm_control.nodes.diagnostics import FEEDBACK_TIMEOUT, Diagnostics
from spm_control.nodes.qos import publisher, subscription
from spm_control.nodes.messages import (MessageError, joint_state_arrays, segment_of,
                                        vector3_array)
from spm_control.nodes.parameter_binding import NodeParameters
from spm_control.nodes.process import run_node
from spm_control.warmup import warm_up

MARKER_TYPES = {'lines': Marker.LINE_LIST, 'spheres': Marker.SPHERE_LIST,
                'cubes': Marker.CUBE_LIST, 'triangles': Marker.TRIANGLE_LIST,
                'text': Marker.TEXT_VIEW_FACING}


_COLOURS: dict = {}             # the palette is small: one ColorRGBA per colour, shared


def _colour(rgba) -> ColorRGBA:
    key = tuple(float(v) for v in rgba)
    if key not in _COLOURS:
        _COLOURS[key] = ColorRGBA(r=key[0], g=key[1], b=key[2], a=key[3])
    return _COLOURS[key]


def _set_pose(pose: Pose, part: visual.Part) -> None:
    q = visual.quaternion_xyzw(part.rotation)
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in part.position)
    o = pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in q)


def part_marker(part: visual.Part, header) -> Marker:
    """One Marker (ADD) from a :class:`spm_control.visual.Part`."""
    m = Marker(header=header, ns=part.ns, id=0, type=MARKER_TYPES[part.kind],
               action=Marker.ADD)
    _set_pose(m.pose, part)
    s = float(part.size)
    m.scale = Vector3(x=s, y=s, z=s) if part.kind != 'lines' else Vector3(x=s)
    m.color = _colour(part.colours[0])
    m.text = part.text
    if part.kind != 'text':
        m.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in part.points]
        m.colors = [_colour(c) for c in part.colours]
    return m


class MarkerCache:
    """One Marker per part, kept and updated in place (a Marker costs ~0.1 ms to build).

    Points and colours are rebuilt only when they change: a posed part (the platform) moves
    by its pose alone.
    """

    def __init__(self):
        self._kept: dict = {}            # ns -> (marker, points, colours)

    def update(self, part: visual.Part, header) -> Marker:
        """Return the marker of ``part``, stamped with ``header``."""
        kept = self._kept.get(part.ns)
        if kept is None or kept[0].type != MARKER_TYPES[part.kind]:
            m = part_marker(part, header)
        else:
            m, points, colours = kept
            m.header = header
            _set_pose(m.pose, part)
            m.text = part.text
            if part.kind != 'text' and not np.array_equal(points, part.points):
                m.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
                            for p in part.points]
            if not np.array_equal(colours, part.colours):
                m.color = _colour(part.colours[0])
                m.colors = [_colour(c) for c in part.colours] if part.kind != 'text' else []
        self._kept[part.ns] = (m, part.points.copy(), part.colours.copy())
        return m


class VisualizerNode(Node):
    """Publishes ``robot_markers`` from the newest ``joint_states`` and the set point."""

    def __init__(self, **kwargs):
        super().__init__('spm_visualizer', **kwargs)
        warm_up()
        self.params = NodeParameters(self, 'spm_visualizer', apply=self._on_parameters)
        #: the markers' frame, after frame_prefix (two robots in one TF tree)
        self.frame_id = frames.check_frame_prefix(self.params.values['frame_prefix']) \
            + self.params.values['frame_id']
        #: the plane's marker's frame (spm_environment, after frame_prefix)
        self.plane_frame_id = frames.check_frame_prefix(self.params.values['frame_prefix']) \
            + frames.ENVIRONMENT
        #: the robot drawn: the robot_file's (validated: ConfigError, the node cannot start)
        self.robot = robot_from_file(self.params.values['robot_file'])
        self.geom = self.robot.geometry
        self._phi = None                 # tracked orientation [rad]
        self._stamp = None               # stamp of the state drawn (sim time)
        self._effort = np.zeros(3)
        self._phi_d = None               # ghost [rad]
        self._have_reference = False
        # the base never moves and the ghost moves once per set point: their markers are kept
        self._base_markers = [part_marker(p, Marker().header)
                              for p in visual.base_parts(self.geom)]
        self._ghost_markers = []
        self._moving = MarkerCache()
        self._pub = publisher(self, 'robot_markers')
        # joint_states at 1 kHz: kept raw (no deserialisation per message), the newest one
        # deserialised on the timer
        self._latest_state = None
        subscription(self, 'joint_states', self._keep_state, raw=True)
        subscription(self, 'reference', self.on_reference)
        subscription(self, 'setpoint', self.on_setpoint)
        # the tool's F/T sensor (1 kHz, kept raw like joint_states) and the environment
        self._latest_wrench = None
        self._environment = None         # (kind, point, normal) drawn
        self._environment_markers = []
        robot = self.robot
        self._sensor_axes = None if robot.tool is None else \
            robot.tool.sensor_axes(robot.geometry.user_frame)
        subscription(self, 'tool_wrench', self._keep_wrench, raw=True)
        subscription(self, 'plant_status', self.on_plant_status)
        self._timer = self.create_timer(1.0 / self.params.values['rate_hz'], self.on_tick)
        self._fed = None                 # wall time of the last joint_states [s]
        self.diagnostics = Diagnostics(self, self.diagnostic_statuses)
        self.get_logger().info(
            f'robot_markers in frame {self.frame_id} at {self.params.values["rate_hz"]:.1f} Hz, '
            f'force limit {self.force_limit} N')

    @property
    def force_limit(self) -> float:
        """Thrust drawn as saturated [N]."""
        return self.params.values['force_limit']

    def _on_parameters(self, names) -> None:
        if 'rate_hz' in names:
            self._timer.timer_period_ns = int(1e9 / self.params.values['rate_hz'])

    def _keep_state(self, data: bytes) -> None:
        self._latest_state = data
        self._fed = time.monotonic()

    def diagnostic_statuses(self) -> list:
        """Return the node's concern: the stream it draws from (diagnostics' rule)."""
        age = math.inf if self._fed is None else time.monotonic() - self._fed
        return [diag.feedback(self.get_name(), 'joint_states', age, FEEDBACK_TIMEOUT)]

    def _keep_wrench(self, data: bytes) -> None:
        self._latest_wrench = data

    def on_plant_status(self, msg) -> None:
        """Draw the plane the plant's tool touches (a new one replaces the old)."""
        env = (msg.environment or 'none', tuple(float(v) for v in msg.plane_point),
               tuple(float(v) for v in msg.plane_normal))
        if env == self._environment:
            return
        self._environment = env
        parts = visual.environment_parts(types.SimpleNamespace(kind=env[0], point=env[1],
                                                               normal=env[2]),
                                         geom=self.geom, in_plane_frame=True)
        if parts:
            self._environment_markers = [part_marker(p, Marker().header) for p in parts]
        else:                            # none: remove the plane drawn before
            gone = Marker(ns='environment', id=0, action=Marker.DELETE)
            self._environment_markers = [gone]

    def _contact_force(self):
        """Force on the tip [N, base frame] that the newest tool_wrench reads, or None."""
        data = self._latest_wrench
        if data is None or self._sensor_axes is None or self._phi is None:
            return None
        try:
            force = np.array(wire.decode_wrench_stamped(data)[3])
        except wire.WireError:
            return None
        if not np.all(np.isfinite(force)):
            return None
        return kin.base_rotation(self._phi, self.geom) @ self._sensor_axes @ force

    def on_reference(self, msg) -> None:
        try:
            seg = segment_of(msg)
            goal = np.array(seg.goal)
            self._set_ghost(kin.dpk(goal, hint=self._phi, geom=self.geom)
                            if seg.space == 'joint' else goal)
            self._have_reference = True
        except ValueError as exc:
            self.get_logger().warning(f'reference not shown: {exc}', throttle_duration_sec=1.0)

    def on_setpoint(self, msg: Vector3) -> None:
        if self._have_reference:         # the commander's accepted goal wins
            return
        try:
            self._set_ghost(vector3_array(msg))
        except MessageError as exc:
            self.get_logger().warning(f'setpoint not shown: {exc}', throttle_duration_sec=1.0)

    def _set_ghost(self, phi_d) -> None:
        """Draw the set point ``phi_d`` [rad] (ValueError when it is not a valid 3-vector)."""
        self._ghost_markers = [part_marker(p, Marker().header)
                               for p in visual.ghost_parts(phi_d, self.geom)]
        self._phi_d = np.asarray(phi_d, dtype=float)

    def _update_state(self) -> None:
        data, self._latest_state = self._latest_state, None
        if data is None:
            return
        try:
            msg = deserialize_message(data, JointState)
            a, _ = joint_state_arrays(msg, need_velocity=False)
            self._phi = kin.dpk(a, hint=self._phi, geom=self.geom)
            self._stamp = msg.header.stamp        # the state's sim time stamps its markers
            effort = np.asarray(msg.effort, dtype=float)
            self._effort = effort if effort.size == 3 and np.all(np.isfinite(effort)) \
                else np.zeros(3)
        except ValueError as exc:
            self.get_logger().warning(f'joint_states not shown: {exc}',
                                      throttle_duration_sec=1.0)

    def on_tick(self) -> None:
        self._update_state()
        if self._phi is None:
            return
        header = Marker().header
        header.frame_id = self.frame_id
        header.stamp = self._stamp      # the graph's one time base: the plant's (as /tf's)
        try:
            moving = [self._moving.update(p, header)
                      for p in visual.robot_scene(self._phi, self._effort, self.force_limit,
                                                  self.geom,
                                                  contact_force=self._contact_force())]
        except ValueError as exc:
            self.get_logger().warning(f'no markers: {exc}', throttle_duration_sec=1.0)
            return
        env = self._environment_markers
        for m in self._base_markers + self._ghost_markers:
            m.header = header
        for m in env:                   # the plane, in its frame (the kinematics' /tf_static)
            m.header.frame_id, m.header.stamp = self.plane_frame_id, self._stamp
        self._pub.publish(MarkerArray(markers=self._base_markers + moving
                                      + self._ghost_markers + env))
        if env and env[0].action == Marker.DELETE:
            self._environment_markers = []        # deleted once


def main(args=None) -> int:
    """Entry point of ``ros2 run spm_control visualizer``."""
    return run_node(VisualizerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
