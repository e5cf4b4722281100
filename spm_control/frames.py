"""The robot's frames and joints for TF and the URDF (no ROS needed): names, tree and poses.

One tree, the same in the URDF (:mod:`spm_control.urdf`) and on ``/tf``:

    spm_base -- spm_phi_x --> spm_virtual_x -- spm_phi_y --> spm_virtual_xy
             -- spm_phi_z --> spm_platform -- (fixed) --> spm_tool -- (fixed) --> spm_tool_tip
    spm_base -- spm_leg<i>_a --> spm_leg<i>_slider -- spm_leg<i>_theta --> spm_leg<i>_link1
             -- spm_leg<i>_b --> spm_leg<i>_link2                                (i = 1, 2, 3)

``spm_base`` is the drawing frame of :mod:`spm_control.visual` (O, z up).  The platform is a
virtual chain of three revolute joints in the user frame's Cardan order, eq. (9), about the
axes x*, y*, z* expressed in ``spm_base``: its joint values are the angles phi, and
``spm_platform`` (coinciding with ``spm_base`` at home) turns with O_P R of eq. (8).  Each leg
is its own serial chain from the base (the closing U joint is left out, as a URDF is a tree):
the slider translates by the stroke a_i along the cylindrical axis e_i (frame z), link 1
turns with it by theta_i about e_i, link 2 slides along the prismatic axis n_i (frame x) by
b_i; the U-joint centre is at ``(0, 0, -c)`` in link 2.  ``spm_tool`` is the F/T sensor at the
flange (``tool_wrench``'s frame), ``spm_tool_tip`` the stylus tip, with the sensor's axes.

The kinematics enter in :func:`joint_values` (a pose -> every joint value) and, for the legs'
axes at home, through :func:`spm_control.visual.robot_pose` in :func:`leg_home_axes`.
"""
from __future__ import annotations

import dataclasses
import re

import numpy as np

from . import kinematics as kin, visual
from .config import Geometry, RobotModel, default_robot

BASE, PLATFORM, TOOL, TIP = 'spm_base', 'spm_platform', 'spm_tool', 'spm_tool_tip'
#: REP 199's flange frame (ROS-Industrial's tool0): the flange, z out of it along the tool
TOOL0 = 'tool0'
#: the environment's frame (child of spm_base): origin the plane's point, z its normal
ENVIRONMENT = 'spm_environment'
VIRTUAL_JOINTS = ('spm_phi_x', 'spm_phi_y', 'spm_phi_z')
VIRTUAL_LINKS = ('spm_virtual_x', 'spm_virtual_xy')
LEGS = (1, 2, 3)


def leg_links(i: int) -> tuple[str, str, str]:
    """Return the moving bodies of leg i: slider, link 1, link 2."""
    return f'spm_leg{i}_slider', f'spm_leg{i}_link1', f'spm_leg{i}_link2'


def leg_joints(i: int) -> tuple[str, str, str]:
    """Return the joints of leg i: stroke a_i [m], link-1 turn theta_i [rad], prismatic b_i [m]."""
    return f'spm_leg{i}_a', f'spm_leg{i}_theta', f'spm_leg{i}_b'


@dataclasses.dataclass(frozen=True)
class Joint:
    """A URDF joint: child pose in the parent = (rotation, xyz) then the motion along ``axis``.

    ``kind``: revolute, prismatic or fixed; ``axis`` a unit vector in the child's frame;
    ``lower``/``upper`` the joint's range [rad or m].
    """

    name: str
    kind: str
    parent: str
    child: str
    rotation: np.ndarray
    xyz: np.ndarray
    axis: np.ndarray = dataclasses.field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    lower: float = 0.0
    upper: float = 0.0

    def transform(self, value: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(R, p): the child frame in the parent's at the joint value ``value``."""
        if self.kind == 'revolute':
            return self.rotation @ axis_rotation(self.axis, value), self.xyz
        if self.kind == 'prismatic':
            return self.rotation, self.xyz + self.rotation @ (value * self.axis)
        return self.rotation, self.xyz


def axis_rotation(axis, angle: float) -> np.ndarray:
    """Rotation by ``angle`` [rad] about the unit vector ``axis`` (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def leg_home_axes(geom: Geometry) -> np.ndarray:
    """(3, 3, 3): per leg, the columns x = n_i at home, y = z x x, z = e_i, in ``spm_base``."""
    pose = visual.robot_pose(np.zeros(3), geom)
    out = np.empty((3, 3, 3))
    for i in range(3):
        z = pose.axis_dirs[i]
        x = pose.knee[i] - pose.slider[i]
        x = x / np.linalg.norm(x)
        out[i] = np.column_stack([x, np.cross(z, x), z])
    return out


def joints(robot: RobotModel | None = None) -> list[Joint]:
    """Every joint of the tree, parents before children (the URDF's and TF's)."""
    r = default_robot() if robot is None else robot
    g = r.geometry
    w = visual.view_frame(g)
    cardan_axes = w.T @ g.user_frame               # columns: x*, y*, z* in spm_base
    eye, zero, lim = np.eye(3), np.zeros(3), np.pi / 2   # the Cardan angles' range
    parents = (BASE,) + VIRTUAL_LINKS
    children = VIRTUAL_LINKS + (PLATFORM,)
    out = [Joint(n, 'revolute', p, c, eye, zero, cardan_axes[:, k].copy(), -lim, lim)
           for k, (n, p, c) in enumerate(zip(VIRTUAL_JOINTS, parents, children))]
    if r.tool is not None:
        s = w.T @ r.tool.sensor_axes(g.user_frame)
        out.append(Joint('spm_tool_mount', 'fixed', PLATFORM, TOOL, s,
                         r.tool.flange_home(g.user_frame) @ w))
        out.append(Joint('spm_tool_stylus', 'fixed', TOOL, TIP, eye,
                         np.array([0.0, 0.0, r.tool.length])))
        out.append(Joint('spm_tool0', 'fixed', TOOL, TOOL0, eye, zero))
    home = leg_home_axes(g)
    for i in LEGS:
        slider, link1, link2 = leg_links(i)
        ja, jt, jb = leg_joints(i)
        out += [Joint(ja, 'prismatic', BASE, slider, home[i - 1], zero, lower=g.a_min,
                      upper=g.a_max),
                Joint(jt, 'revolute', slider, link1, eye, zero, lower=-g.theta_max,
                      upper=g.theta_max),
                Joint(jb, 'prismatic', link1, link2, eye, zero, np.array([1.0, 0.0, 0.0]),
                      g.b_min, g.b_max)]
    return out


def joint_values(phi, geom: Geometry | None = None) -> dict[str, float]:
    """Every moving joint's value at the user-frame angles ``phi`` [rad] (the kinematics).

    The only calls into :mod:`spm_control.kinematics` here: eq. (8) (``base_rotation``),
    eq. (3) (``actuator_strokes``), ``prismatic_strokes`` and ``joint_angles``.
    """
    phi = np.asarray(phi, dtype=float)
    rot = kin.base_rotation(phi, geom)
    a = kin.actuator_strokes(rot, geom)
    b = kin.prismatic_strokes(a, geom)
    theta, _ = kin.joint_angles(rot, geom)
    values = dict(zip(VIRTUAL_JOINTS, (float(v) for v in phi)))
    for i in LEGS:
        ja, jt, jb = leg_joints(i)
        values[ja], values[jt], values[jb] = float(a[i - 1]), float(theta[i - 1]), \
            float(b[i - 1])
    return values


class MovingPoses:
    """Every moving joint's transform at once, as rows (x, y, z, qx, qy, qz, qw) (fast path).

    What :meth:`Joint.transform` gives, for the joints of ``tree`` that move, in their order,
    without a matrix per joint: a revolute joint's quaternion is the origin's times
    (axis sin(v/2), cos(v/2)), linear in (sin, cos); a prismatic one moves along R0 axis.
    """

    def __init__(self, tree: list[Joint]):
        self.joints = [j for j in tree if j.kind != 'fixed']
        self.names = [j.name for j in self.joints]
        n = len(self.joints)
        self._xyz, self._step = np.empty((n, 3)), np.zeros((n, 3))
        self._u, self._v = np.zeros((n, 4)), np.empty((n, 4))
        self._revolute = np.array([j.kind == 'revolute' for j in self.joints])
        for k, j in enumerate(self.joints):
            q0 = visual.quaternion_xyzw(j.rotation)
            v0, w0 = q0[:3], q0[3]
            self._xyz[k], self._v[k] = j.xyz, q0
            if j.kind == 'revolute':
                self._u[k, :3] = w0 * j.axis + np.cross(v0, j.axis)
                self._u[k, 3] = -(v0 @ j.axis)
            else:
                self._step[k] = j.rotation @ j.axis

    def __call__(self, values: dict) -> np.ndarray:
        """Rows (x, y, z [m], qx, qy, qz, qw) of the moving joints at ``values``."""
        v = np.array([values[name] for name in self.names])
        half = np.where(self._revolute, 0.5 * v, 0.0)
        out = np.empty((len(v), 7))
        out[:, :3] = self._xyz + np.where(self._revolute, 0.0, v)[:, None] * self._step
        out[:, 3:] = np.sin(half)[:, None] * self._u + np.cos(half)[:, None] * self._v
        return out


def moving_transforms(values: dict, tree: list[Joint]):
    """(parent, child, R, p) of every moving joint at ``values`` (what ``/tf`` carries)."""
    return [(j.parent, j.child) + j.transform(values[j.name]) for j in tree if j.kind != 'fixed']


def static_transforms(tree: list[Joint]):
    """(parent, child, R, p) of every fixed joint (what ``/tf_static`` carries)."""
    return [(j.parent, j.child) + j.transform() for j in tree if j.kind == 'fixed']


def frame_poses(values: dict, tree: list[Joint]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every frame's (R, p) in ``spm_base`` at ``values``, composed along the tree."""
    poses = {BASE: (np.eye(3), np.zeros(3))}
    for j in tree:
        r0, p0 = poses[j.parent]
        r, p = j.transform(values.get(j.name, 0.0))
        poses[j.child] = (r0 @ r, p0 + r0 @ p)
    return poses


def frame_role(name: str) -> str:
    """Return what a frame is, in words (the docs' frames table)."""
    roles = {BASE: 'fixed: origin O, z up, x towards axis a1 (the markers\' frame)',
             VIRTUAL_LINKS[0]: 'virtual: after phi_x', VIRTUAL_LINKS[1]: 'virtual: after phi_y',
             PLATFORM: 'the platform: origin O, turning with O_P R (eq. 8); spm_base at home',
             TOOL: "the F/T sensor at the flange (tool_wrench's frame): z along the tool",
             TOOL0: 'the flange (REP 199 tool0): spm_tool itself, by its standard name',
             TIP: "the stylus tip, the sensor's axes"}
    for i in LEGS:
        slider, link1, link2 = leg_links(i)
        roles[slider] = f'leg {i}: at a_{i} e_{i} on the cylindrical axis (z = e_{i})'
        roles[link1] = f'leg {i}: turned by theta_{i} about e_{i}; x = the prismatic axis n_{i}'
        roles[link2] = f'leg {i}: at b_{i} along n_{i}; the U joint at (0, 0, -c)'
    return roles[name]


def frame_names(tree: list[Joint]) -> list[str]:
    """Every frame of the tree, the root first."""
    return [BASE] + [j.child for j in tree]


def check_frame_prefix(prefix: str) -> str:
    """Return ``prefix`` if it can start a TF frame name ('' or [A-Za-z][A-Za-z0-9_]*).

    ValueError otherwise: a '/' (tf2 frames have none), a space or another character would
    make names no tool finds.
    """
    if not isinstance(prefix, str) or (prefix and not re.fullmatch(r'[A-Za-z][A-Za-z0-9_]*',
                                                                   prefix)):
        raise ValueError(f'frame_prefix must be empty or letters, digits and _ starting with a '
                         f'letter (left_), got {prefix!r}')
    return prefix
