"""spm_kinematics: orientation from joint_states by DPK, and IPK/DPK over topics."""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Vector3
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from spm_control import kinematics as kin
from spm_control.nodes.common import (RELIABLE_QOS, SENSOR_QOS, STATUS_QOS, MessageError,
                                      array_msg,
                                      float_array, joint_state_arrays, run_node,
                                      stamp_seconds, vector3_array)


class KinematicsNode(Node):
    """Publishes ``orientation`` (decimated) and answers ``ipk_request`` / ``dpk_request``."""

    def __init__(self):
        super().__init__('spm_kinematics')
        self.declare_parameter('orientation_rate_hz', 100.0)
        self._period = 1.0 / max(self.get_parameter('orientation_rate_hz').value, 1e-9)
        self._phi = None                    # last tracked solution [rad]
        self._last_pub = -np.inf            # stamp of the last orientation published [s]
        self._pub_orientation = self.create_publisher(Vector3, 'orientation', RELIABLE_QOS)
        self._pub_ipk = self.create_publisher(Float64MultiArray, 'ipk_response', RELIABLE_QOS)
        self._pub_dpk = self.create_publisher(Float64MultiArray, 'dpk_response', RELIABLE_QOS)
        self._pub_status = self.create_publisher(String, 'kinematics_status', STATUS_QOS)
        self.create_subscription(JointState, 'joint_states', self.on_joint_states, SENSOR_QOS)
        self.create_subscription(Vector3, 'ipk_request', self.on_ipk_request, RELIABLE_QOS)
        self.create_subscription(Float64MultiArray, 'dpk_request', self.on_dpk_request,
                                 RELIABLE_QOS)
        self.get_logger().info(f'orientation at {1.0 / self._period:.1f} Hz of joint_states time')

    def _refuse(self, what: str, reason: str) -> None:
        self.get_logger().warning(f'{what} refused: {reason}')
        self._pub_status.publish(String(data=f'{what} refused: {reason}'))

    def on_joint_states(self, msg: JointState) -> None:
        t = stamp_seconds(msg.header.stamp)
        if t < self._last_pub:              # time went back (plant reset): start again
            self._last_pub = -np.inf
        if t - self._last_pub < self._period - 1e-9:
            return
        try:
            a, _ = joint_state_arrays(msg, need_velocity=False)
            self._phi = kin.dpk(a, hint=self._phi)
        except ValueError as exc:
            self._phi = None
            self.get_logger().warning(f'no orientation for joint_states: {exc}',
                                      throttle_duration_sec=1.0)
            return
        self._last_pub = t
        self._pub_orientation.publish(Vector3(x=float(self._phi[0]), y=float(self._phi[1]),
                                              z=float(self._phi[2])))

    def on_ipk_request(self, msg: Vector3) -> None:
        try:
            phi = vector3_array(msg)
            bad = kin.workspace_violations(phi)
            if bad:
                raise kin.WorkspaceError('; '.join(bad))
            self._pub_ipk.publish(array_msg(kin.ipk(phi), [('strokes', 3)]))
        except ValueError as exc:
            self._refuse('ipk_request', str(exc))
            self._pub_ipk.publish(Float64MultiArray())

    def on_dpk_request(self, msg: Float64MultiArray) -> None:
        try:
            a = float_array(msg, 3)
            sols = kin.dpk_solutions(a)
            if not sols:
                raise kin.WorkspaceError(f'strokes {a.tolist()} m have no real solution')
            n_ok = sum(1 for _, bad in sols if not bad)
            if n_ok == 0:
                self._refuse('dpk_request', f'no feasible branch: {sols[0][1][0]}')
            out = np.array([phi for phi, _ in sols])       # feasible first, then nearest home
            self._pub_dpk.publish(array_msg(out, [(f'solutions({n_ok} feasible)', len(out)),
                                                  ('phi', 3)]))
            return
        except (ValueError, MessageError) as exc:
            self._refuse('dpk_request', str(exc))
            self._pub_dpk.publish(Float64MultiArray())


def main(args=None) -> None:
    """Entry point of ``ros2 run spm_control kinematics``."""
    run_node(KinematicsNode, args)


if __name__ == '__main__':
    main()
