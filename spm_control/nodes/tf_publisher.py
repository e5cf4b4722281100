"""The robot's frames on /tf and /tf_static and its URDF on robot_description (docs/frames.md).

What a ``robot_state_publisher`` would publish from the URDF of :mod:`spm_control.urdf`, done
here in Python (robot_state_publisher is C++, not on a machine without a ROS install): every
moving joint's transform on ``/tf``, stamped with the state it was computed from, the fixed
ones once on ``/tf_static`` (latched), the URDF on ``robot_description`` (latched).  Mode
``joint_states`` publishes instead the values of the URDF's moving joints on
``tf_joint_states`` for a real ``robot_state_publisher`` (remapped to read it), so that one
publisher only ever owns a frame.
"""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from spm_control import frames, urdf, visual
from spm_control.nodes.qos import publisher
from spm_control.nodes.wire import encode_tf_message

MODES = ('tf', 'joint_states', 'none')


def transform_msg(parent: str, child: str, rot, xyz, sec: int = 0,
                  nanosec: int = 0) -> TransformStamped:
    """Return a TransformStamped of the child frame in the parent's (rotation matrix, xyz [m])."""
    msg = TransformStamped()
    msg.header.frame_id, msg.child_frame_id = parent, child
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    t = msg.transform.translation
    t.x, t.y, t.z = (float(v) for v in xyz)
    q = msg.transform.rotation
    q.x, q.y, q.z, q.w = (float(v) for v in visual.quaternion_xyzw(rot))
    return msg


class TfPublisher:
    """Publishes the frames of one pose per call of :meth:`publish` (mode ``tf``).

    ``lockstep``: ``/tf`` is written as every lockstep stream is (transient local, depth
    1000), so that a recorder whose match completes late still gets every transform from the
    first: a lockstep bag is complete and repeats bit for bit; tf2 listeners (volatile)
    read it all the same.
    """

    def __init__(self, node, mode: str, lockstep: bool = False, prefix: str = '',
                 robot=None):
        if mode not in MODES:
            raise ValueError(f'tf_publish must be one of {MODES}, got {mode!r}')
        self.mode = mode
        #: ``frame_prefix``: before every frame and joint name sent (the URDF's too)
        self.prefix = px = frames.check_frame_prefix(prefix)
        #: the robot whose frames and URDF these are (a RobotModel; None: robot.yaml's)
        self.robot = robot
        self.tree = frames.joints(robot)
        #: the moving joints' transforms, vectorised, sent as CDR bytes: composed, this runs
        #: on the loop's thread, where Python TransformStamped messages made the loop miss
        #: a tenth of its cycles (docs/results.md)
        self._poses = frames.MovingPoses(self.tree)
        self._moving = [px + n for n in self._poses.names]
        self._edges = [(px + j.parent, px + j.child) for j in self._poses.joints]
        self._node = node
        self._plane = None             # (point, normal) of the plane frame published
        self._pub_plane = None         # its own latched /tf_static writer (made at the first)
        if mode == 'tf':
            self._pub = publisher(node, '/tf', lockstep=lockstep)
            self._pub_static = publisher(node, '/tf_static')
            self._pub_urdf = publisher(node, 'robot_description')
            self._pub_static.publish(TFMessage(transforms=[
                transform_msg(px + parent, px + child, *pose)
                for parent, child, *pose in frames.static_transforms(self.tree)]))
            self._pub_urdf.publish(String(data=urdf.urdf_text(robot, prefix=px)))
        elif mode == 'joint_states':
            self._pub = publisher(node, 'tf_joint_states')

    def set_plane(self, point, normal) -> bool:
        """Publish the plane's frame (``spm_environment``) of ``point`` [m], ``normal`` in O.

        On /tf_static by a writer of its own: the topic is latched with depth 1 per writer,
        so the robot's fixed frames (published once) and the plane (again when it changes)
        each reach a late listener, and a bag holds the fixed frames once whenever its
        recorder matched.  Return True when it was published.
        """
        n = np.asarray(normal, dtype=float)
        if self.mode == 'none' or (point, normal) == self._plane or n.shape != (3,) or \
                not np.all(np.isfinite(np.asarray(point, dtype=float))) or \
                not abs(float(n @ n) - 1.0) < 1e-6:       # not a plane the plant would take
            return False
        self._plane = (point, normal)
        if self._pub_plane is None:
            self._pub_plane = publisher(self._node, '/tf_static')
        geom = None if self.robot is None else self.robot.geometry
        self._pub_plane.publish(TFMessage(transforms=[transform_msg(
            self.prefix + frames.BASE, self.prefix + frames.ENVIRONMENT,
            *visual.plane_frame(point, normal, geom))]))
        return True

    def publish(self, stamp_ns: int, phi) -> None:
        """Publish the frames at the user-frame angles ``phi`` [rad], stamped ``stamp_ns`` [ns]."""
        if self.mode == 'none':
            return
        values = frames.joint_values(phi, None if self.robot is None else self.robot.geometry)
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        if self.mode == 'tf':
            self._pub.publish(encode_tf_message(sec, nanosec, self._edges,
                                                self._poses(values).tolist()))
            return
        msg = JointState(name=self._moving, position=[values[n] for n in self._poses.names])
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        self._pub.publish(msg)
