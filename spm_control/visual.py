"""The robot as 3D geometry, for the live markers and the animations (no ROS needed).

Everything is computed by the public functions of :mod:`spm_control.kinematics`, the same
ones the controllers use; this module only places the results in a drawing frame and gives
them colours.

Frame ``spm_base`` (what RViz2, Foxglove and the animations draw in): origin at O, the centre
of the spherical motion where the three cylindrical-joint axes meet; axes

    x = x*,   y = -y*,   z = -z*

i.e. the user frame O* of Sect. 2.3 turned half a turn about x*, so that **z points up**,
against gravity (a viewer's grid lies in the xy plane, z up), and x points horizontally
towards axis a1 as x* does.  The columns of :func:`view_frame` are these axes expressed in
the base frame O, so a point ``p_O`` of O is ``p_O @ view_frame()`` in ``spm_base``.

The drawing follows Sect. 2.1 of the paper: leg i has a slider on the cylindrical axis e_i at
the stroke ``a_i`` from O (``a_i e_i``); link 1 turns with it about the axis and carries the
prismatic guide, perpendicular to the axis, to the prismatic stroke ``b_i`` (``a_i e_i +
b_i n_i``); link 2, of length c along the axis (a_i = c at home), ends at the U-joint centre
``p_i = (a_i - c) e_i + b_i n_i``; the platform is the triangle of the three U-joint centres,
turning about O.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import kinematics as kin
from .config import Geometry, Tool, default_geometry, default_robot

#: RGBA colours (0..1) of the parts and of the states.
COLOURS = {
    'base': (0.35, 0.35, 0.38, 1.0),
    'axis': (0.55, 0.55, 0.58, 1.0),
    'rail': (0.25, 0.25, 0.28, 1.0),
    'slider': (0.20, 0.45, 0.80, 1.0),
    'link1': (0.60, 0.62, 0.66, 1.0),
    'link2': (0.75, 0.77, 0.80, 1.0),
    'ujoint': (0.95, 0.80, 0.20, 1.0),
    'platform': (0.25, 0.70, 0.45, 0.85),
    'ghost': (0.30, 0.90, 0.40, 0.30),
    'saturated': (1.00, 0.50, 0.00, 1.0),
    'stop': (0.90, 0.10, 0.10, 1.0),
    'text': (1.0, 1.0, 1.0, 1.0),
    'tool': (0.85, 0.85, 0.90, 1.0),
    'tool_tip': (0.95, 0.30, 0.60, 1.0),
    'contact_force': (1.00, 0.20, 0.60, 1.0),
    'environment': (0.55, 0.65, 0.85, 0.35),
}
#: platform axes x1, y1, z1 drawn red, green, blue (the viewers' convention).
AXIS_COLOURS = ((0.9, 0.15, 0.15, 1.0), (0.15, 0.8, 0.15, 1.0), (0.2, 0.35, 0.95, 1.0))
AXIS_LENGTH = 0.15          # [m] drawn length of the platform axes
SATURATION_RATIO = 0.999    # |thrust| >= this x limit counts as saturated
STROKE_STOP_TOL = 5e-4      # [m] a stroke this close to a_lo / a_hi is on its stop
ANGLE_STOP_TOL = math.radians(0.2)   # [rad] likewise for the passive joints
FORCE_SCALE = 0.004         # [m/N] drawn length of the contact force (25 N: 0.1 m)
FORCE_MAX_LENGTH = 0.3      # [m] the force arrow is drawn at most this long
PLANE_SIZE = 0.4            # [m] side of the square drawn for a plane
#: [m] drawn sizes: sphere diameter, cube edge, line width (the markers' and the URDF's)
SIZES = {'base': 0.03, 'axis': 0.004, 'rail': 0.02, 'slider': 0.05, 'link1': 0.02,
         'link2': 0.015, 'ujoint': 0.035, 'platform_axes': 0.008, 'tool': 0.012,
         'tool_tip': 0.02}


def view_frame(geom: Geometry | None = None) -> np.ndarray:
    """Columns: the axes x, y, z of ``spm_base`` in the base frame O (x*, -y*, -z*)."""
    q = (default_geometry() if geom is None else geom).user_frame
    return q * np.array([1.0, -1.0, -1.0])


def quaternion_xyzw(rot) -> np.ndarray:
    """Return the quaternion (x, y, z, w), w >= 0, of a rotation matrix (geometry_msgs order).

    Shepperd's method: the largest of the four squared components is taken from the diagonal
    first, so the division is always by a number >= 1/2 (no loss of precision near 180 deg).
    """
    r = np.asarray(rot, dtype=float)
    tr = np.trace(r)
    big = np.argmax([tr, r[0, 0], r[1, 1], r[2, 2]])
    if big == 0:
        w = 0.5 * math.sqrt(1.0 + tr)
        q = np.array([(r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w),
                      (r[1, 0] - r[0, 1]) / (4 * w), w])
    else:
        i = big - 1
        j, k = (i + 1) % 3, (i + 2) % 3
        v = 0.5 * math.sqrt(max(1.0 + r[i, i] - r[j, j] - r[k, k], 0.0))
        q = np.empty(4)
        q[i] = v
        q[j] = (r[j, i] + r[i, j]) / (4 * v)
        q[k] = (r[k, i] + r[i, k]) / (4 * v)
        q[3] = (r[k, j] - r[j, k]) / (4 * v)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


@dataclasses.dataclass(frozen=True)
class RobotPose:
    """Every point of the drawing for one platform rotation, in ``spm_base`` [m].

    Rows are legs 1..3.  ``rotation`` is the platform's rotation from home expressed in
    ``spm_base`` (``W^T O_P R W``, W = :func:`view_frame`); ``axes`` rows are the platform
    axes x1, y1, z1 (the columns of O_P R) in ``spm_base``.
    """

    phi: np.ndarray          # (3,) user-frame angles [rad]
    a: np.ndarray            # (3,) strokes [m]
    b: np.ndarray            # (3,) prismatic strokes [m]
    theta: np.ndarray        # (3,) link-1 rotations [rad]
    psi: np.ndarray          # (3,) U-joint spins [rad]
    axis_dirs: np.ndarray    # (3, 3) cylindrical axes e_i
    slider: np.ndarray       # (3, 3) a_i e_i
    knee: np.ndarray         # (3, 3) end of link 1 = the prismatic joint
    ujoint: np.ndarray       # (3, 3) U-joint centres p_i
    rotation: np.ndarray     # (3, 3)
    axes: np.ndarray         # (3, 3)


def robot_pose(phi, geom: Geometry | None = None) -> RobotPose:
    """Place every part of the robot at the user-frame orientation ``phi`` [rad]."""
    g = default_geometry() if geom is None else geom
    phi = kin.as_vector3(phi, 'phi')
    rot = kin.base_rotation(phi, g)
    w = view_frame(g)
    a = kin.actuator_strokes(rot, g)
    b = kin.prismatic_strokes(a, g)
    p = kin.universal_joint_centres(rot, g)             # rows p_i in O
    e = np.eye(3)
    radial = p - (a - g.c)[:, None] * e                 # p_i minus its axial part: b_i n_i
    slider = a[:, None] * e
    theta, psi = kin.joint_angles(rot)
    return RobotPose(phi=phi, a=a, b=b, theta=theta, psi=psi, axis_dirs=e @ w,
                     slider=slider @ w, knee=(slider + radial) @ w, ujoint=p @ w,
                     rotation=w.T @ rot @ w, axes=rot.T @ w)


def leg_status(pose: RobotPose, effort, force_limit: float, geom: Geometry | None = None):
    """Return (saturated, at_stop, notes): per leg, thrust at the limit; on a stop; in words.

    ``effort`` [N] is the applied thrust (``joint_states`` effort), ``force_limit`` [N] the
    actuator limit; the stops are the plant's (strokes a_lo..a_hi, passive joints +-theta_max,
    +-psi_max, ``config/robot.yaml``).
    """
    g = default_geometry() if geom is None else geom
    effort = np.abs(np.asarray(effort, dtype=float).reshape(-1)[:3])
    saturated = effort >= SATURATION_RATIO * force_limit
    stroke = (pose.a <= g.a_lo + STROKE_STOP_TOL) | (pose.a >= g.a_hi - STROKE_STOP_TOL)
    joint = ((np.abs(pose.theta) >= g.theta_max - ANGLE_STOP_TOL)
             | (np.abs(pose.psi) >= g.psi_max - ANGLE_STOP_TOL))
    notes = [f'a{i + 1} saturated' for i in np.flatnonzero(saturated)]
    notes += [f'a{i + 1} on its stroke stop' for i in np.flatnonzero(stroke)]
    notes += [f'leg {i + 1} on a joint stop' for i in np.flatnonzero(joint & ~stroke)]
    return saturated, stroke | joint, notes


@dataclasses.dataclass(frozen=True)
class Part:
    """One drawable primitive, the same for a ROS Marker and a matplotlib artist.

    ``kind``: ``lines`` (pairs of points), ``spheres``, ``cubes``, ``triangles`` (triples)
    or ``text``.  ``points`` (N, 3) are in the part's own frame, placed in ``spm_base`` by
    ``rotation`` and ``position``; ``colours`` (N, 4) RGBA per point; ``size`` [m] the line
    width or the sphere/cube edge.
    """

    ns: str
    kind: str
    points: np.ndarray
    colours: np.ndarray
    size: float
    rotation: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(3))
    position: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    text: str = ''

    def world_points(self) -> np.ndarray:
        """Return the points in ``spm_base`` [m]."""
        return self.position + self.points @ self.rotation.T


def _colours(colour, n: int) -> np.ndarray:
    return np.tile(np.asarray(colour, dtype=float), (n, 1))


def _segments(starts, ends) -> np.ndarray:
    """Interleave start and end rows into the pairs of a line list."""
    return np.stack([starts, ends], axis=1).reshape(-1, 3)


def base_parts(geom: Geometry | None = None) -> list[Part]:
    """Draw the fixed parts: centre O, the cylindrical-joint axes and their travel (rails)."""
    g = default_geometry() if geom is None else geom
    e = np.eye(3) @ view_frame(g)
    return [
        Part('base', 'spheres', np.zeros((1, 3)), _colours(COLOURS['base'], 1),
             SIZES['base']),
        Part('base_axes', 'lines', _segments(np.zeros((3, 3)), 1.1 * g.a_max * e),
             _colours(COLOURS['axis'], 6), SIZES['axis']),
        Part('base_rails', 'lines', _segments(g.a_lo * e, g.a_hi * e),
             _colours(COLOURS['rail'], 6), SIZES['rail']),
    ]


def platform_parts(rotation, colour, ns: str, geom: Geometry | None = None,
                   axes: bool = True) -> list[Part]:
    """Draw the platform triangle (and its axes) at home, turned by ``rotation`` about O.

    ``rotation`` is the platform's rotation from home in ``spm_base`` (RobotPose.rotation).
    """
    g = default_geometry() if geom is None else geom
    w = view_frame(g)
    home = kin.universal_joint_centres(np.eye(3), g) @ w
    parts = [Part(ns, 'triangles', home, _colours(colour, 3), 1.0, rotation=rotation)]
    if axes:
        ends = AXIS_LENGTH * w                            # rows: x1, y1, z1 at home
        cols = np.repeat(np.array(AXIS_COLOURS), 2, axis=0)
        if colour[3] < 1.0:
            cols[:, 3] = colour[3]
        parts.append(Part(ns + '_axes', 'lines', _segments(np.zeros((3, 3)), ends), cols,
                          SIZES['platform_axes'], rotation=rotation))
    return parts


def robot_parts(pose: RobotPose, saturated=(False,) * 3, at_stop=(False,) * 3,
                geom: Geometry | None = None) -> list[Part]:
    """Sliders, legs (link 1, link 2), U joints and the platform of one pose, coloured.

    A slider whose thrust is saturated is drawn orange; a leg on a stop (stroke or passive
    joint) red.
    """
    saturated, at_stop = np.asarray(saturated, bool), np.asarray(at_stop, bool)
    slider_c = np.array([COLOURS['saturated'] if s else COLOURS['slider'] for s in saturated])
    link1_c = np.array([COLOURS['stop'] if s else COLOURS['link1'] for s in at_stop])
    link2_c = np.array([COLOURS['stop'] if s else COLOURS['link2'] for s in at_stop])
    return [
        Part('sliders', 'cubes', pose.slider, slider_c, SIZES['slider']),
        Part('link1', 'lines', _segments(pose.slider, pose.knee), np.repeat(link1_c, 2, 0),
             SIZES['link1']),
        Part('link2', 'lines', _segments(pose.knee, pose.ujoint), np.repeat(link2_c, 2, 0),
             SIZES['link2']),
        Part('ujoints', 'spheres', pose.ujoint, _colours(COLOURS['ujoint'], 3),
             SIZES['ujoint']),
        *platform_parts(pose.rotation, COLOURS['platform'], 'platform', geom),
    ]


def _tool(tool: Tool | None) -> Tool | None:
    return default_robot().tool if tool is None else tool


def tool_parts(pose: RobotPose, tool: Tool | None = None, contact_force=None,
               geom: Geometry | None = None) -> list[Part]:
    """Draw the stylus (flange to tip) turning with the platform, its tip, the contact force.

    ``contact_force`` [N] is the force on the tip in the base frame O (None: no contact); it
    is drawn from the tip, FORCE_SCALE m per N, at most FORCE_MAX_LENGTH long.
    """
    tool = _tool(tool)
    if tool is None:
        return []
    q = (default_geometry() if geom is None else geom).user_frame
    w = view_frame(geom)
    flange, tip = tool.flange_home(q) @ w, tool.tip_home(q) @ w
    tip_now = pose.rotation @ tip
    f = np.zeros(3) if contact_force is None else np.asarray(contact_force, float) @ w
    length = FORCE_SCALE * float(np.linalg.norm(f))
    if length > FORCE_MAX_LENGTH:
        f = f * (FORCE_MAX_LENGTH / length)
    return [
        Part('tool', 'lines', np.array([flange, tip]), _colours(COLOURS['tool'], 2),
             SIZES['tool'],
             rotation=pose.rotation),
        Part('tool_tip', 'spheres', np.zeros((1, 3)), _colours(COLOURS['tool_tip'], 1),
             SIZES['tool_tip'], position=tip_now),
        Part('contact_force', 'lines', np.array([np.zeros(3), FORCE_SCALE * f]),
             _colours(COLOURS['contact_force'], 2), 0.01, position=tip_now),
    ]


def plane_frame(point, normal, geom: Geometry | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Return (R, p) of the plane's frame in ``spm_base``: origin its point, z its normal.

    ``point`` [m] and ``normal`` (unit) in the base frame O, as the plant's ``plane_point``,
    ``plane_normal``; x is spm_base's x projected on the plane (its y when x is within 25 deg
    of the normal), y = z x x: one pose for one plane.
    """
    w = view_frame(geom)
    z = w.T @ np.asarray(normal, float)
    z = z / np.linalg.norm(z)
    ref = np.eye(3)[0] if abs(z[0]) < 0.9 else np.eye(3)[1]
    x = ref - (ref @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z]), w.T @ np.asarray(point, float)


def environment_parts(environment, tool: Tool | None = None,
                      geom: Geometry | None = None, in_plane_frame: bool = False) -> list[Part]:
    """Draw the plane of ``environment`` (spm_sim.contact.Environment or None), a square.

    Centred where the tool tip at home projects onto the plane, PLANE_SIZE on a side, its
    sides along the plane frame's x and y (:func:`plane_frame`); the points in ``spm_base``,
    or (``in_plane_frame``) in the plane's frame, where they have z = 0.  An environment that
    is none (or None) draws nothing.
    """
    if environment is None or environment.kind != 'plane':
        return []
    q = (default_geometry() if geom is None else geom).user_frame
    rot, origin = plane_frame(environment.point, environment.normal, geom)
    tool = _tool(tool)
    tip = np.zeros(3) if tool is None else view_frame(geom).T @ tool.tip_home(q)
    centre = rot.T @ (tip - origin)
    centre[2] = 0.0
    c = 0.5 * PLANE_SIZE
    corners = np.array([centre + (su * c, sv * c, 0.0)
                        for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    if not in_plane_frame:
        corners = corners @ rot.T + origin
    tri = corners[[0, 1, 2, 0, 2, 3]]
    return [Part('environment', 'triangles', tri, _colours(COLOURS['environment'], 6), 1.0)]


def ghost_parts(phi_d, geom: Geometry | None = None) -> list[Part]:
    """Draw the set point: a translucent platform (and axes) at ``phi_d`` [rad]."""
    w = view_frame(geom)
    rotation = w.T @ kin.base_rotation(kin.as_vector3(phi_d, 'phi_d'), geom) @ w
    return platform_parts(rotation, COLOURS['ghost'], 'setpoint_ghost', geom)


def status_text(pose: RobotPose, effort, notes) -> str:
    """One line for a text marker: orientation [deg], thrusts [N], what is at a limit."""
    deg = ', '.join(f'{v:+.2f}' for v in np.degrees(pose.phi))
    thrust = ', '.join(f'{v:+.0f}' for v in np.asarray(effort, dtype=float)[:3])
    return f'phi = ({deg}) deg   F = ({thrust}) N' + ('   ' + '; '.join(notes) if notes else '')


def robot_scene(phi, effort=(0.0, 0.0, 0.0), force_limit: float = math.inf,
                geom: Geometry | None = None, contact_force=None) -> list[Part]:
    """Draw the moving parts at ``phi`` [rad], coloured by the thrusts ``effort`` [N]; a status.

    Saturation is judged against ``force_limit`` [N], stops against ``config/robot.yaml``;
    the tool and its ``contact_force`` [N, base frame] by :func:`tool_parts`.
    """
    pose = robot_pose(phi, geom)
    saturated, at_stop, notes = leg_status(pose, effort, force_limit, geom)
    top = np.array([0.0, 0.0, 0.35])
    return robot_parts(pose, saturated, at_stop, geom) + \
        tool_parts(pose, contact_force=contact_force, geom=geom) + [
        Part('status', 'text', np.zeros((1, 3)), _colours(COLOURS['text'], 1), 0.03,
             position=top, text=status_text(pose, effort, notes))]


def scene(phi, effort=(0.0, 0.0, 0.0), force_limit: float = math.inf, phi_d=None,
          geom: Geometry | None = None, environment=None, contact_force=None) -> list[Part]:
    """Every part of the view: the base, the robot (:func:`robot_scene`), ghost and plane.

    ``phi`` [rad] the measured orientation, ``effort`` [N] the applied thrusts,
    ``phi_d`` [rad] the set point (None: no ghost), ``environment`` what the tool touches
    (None: nothing drawn), ``contact_force`` [N, base frame] on the tool tip.
    """
    ghost = [] if phi_d is None else ghost_parts(phi_d, geom)
    return base_parts(geom) + robot_scene(phi, effort, force_limit, geom, contact_force) \
        + ghost + environment_parts(environment, geom=geom)
