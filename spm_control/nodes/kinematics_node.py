"""spm_kinematics: orientation from joint_states by DPK, and IPK/DPK over topics."""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Vector3
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from spm_control import kinematics as kin
from spm_control.warmup import warm_up
from spm_control.nodes.common import (RELIABLE_QOS, STATUS_QOS, LatestSample, MessageError,
                                      array_msg,
                                      float_array, joint_state_arrays, run_node,
                                      stamp_seconds, vector3_array)


class KinematicsNode(Node):
    """Publishes ``orientation`` (decimated) and answers ``ipk_request`` / ``dpk_request``."""

    def __init__(self):
        super().__init__('spm_kinematics')
        warm_up()
        self.declare_parameter('orientation_rate_hz', 100.0)
        rate = float(self.get_parameter('orientation_rate_hz').value)
        self._phi = None                    # last tracked solution [rad]
        self._last_stamp = None
        self._pub_orientation = self.create_publisher(Vector3, 'orientation', RELIABLE_QOS)
        self._pub_ipk = self.create_publisher(Float64MultiArray, 'ipk_response', RELIABLE_QOS)
        self._pub_dpk = self.create_publisher(Float64MultiArray, 'dpk_response', RELIABLE_QOS)
        self._pub_status = self.create_publisher(String, 'kinematics_status', STATUS_QOS)
        # joint_states comes at 1 kHz; the newest sample is taken at orientation_rate_hz
        self._joint_states = LatestSample(self, JointState, 'joint_states')
        self.create_timer(1.0 / max(rate, 1e-3), self.on_orientation_tick)
        self.create_subscription(Vector3, 'ipk_request', self.on_ipk_request, RELIABLE_QOS)
        self.create_subscription(Float64MultiArray, 'dpk_request', self.on_dpk_request,
                                 RELIABLE_QOS)
        self.get_logger().info(f'orientation from the newest joint_states at {rate:.1f} Hz')

    def _refuse(self, what: str, reason: str) -> None:
        self.get_logger().warning(f'{what} refused: {reason}')
        self._pub_status.publish(String(data=f'{what} refused: {reason}'))

    def on_orientation_tick(self) -> None:
        msg = self._joint_states.take()
        if msg is None:
            return
        t = stamp_seconds(msg.header.stamp)
        if self._last_stamp is not None and t < self._last_stamp:
            self._phi = None                # time went back (plant reset): track afresh
        self._last_stamp = t
        try:
            a, _ = joint_state_arrays(msg, need_velocity=False)
            self._phi = kin.dpk(a, hint=self._phi)
        except ValueError as exc:
            self._phi = None
            self.get_logger().warning(f'no orientation for joint_states: {exc}',
                                      throttle_duration_sec=1.0)
            return
        self._pub_orientation.publish(Vector3(x=float(self._phi[0]), y=float(self._phi[1]),
                                              z=float(self._phi[2])))

    def destroy_node(self):
        """Destroy the joint_states sampler with the node."""
        self._joint_states.destroy()
        return super().destroy_node()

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
