"""spm_kinematics: orientation from joint_states by DPK, and the IPK/DPK services."""
from __future__ import annotations

import math
import time

import numpy as np
from rclpy.node import Node
from spm_interfaces.msg import KinematicsStatus

from spm_control import interface as itf
from spm_control import diagnostics as diag
from spm_control import kinematics as kin
from spm_control.config import robot_from_file
from spm_control.nodes.diagnostics import FEEDBACK_TIMEOUT, Diagnostics
from spm_control.nodes.qos import publisher, service, subscription
from spm_control.nodes.messages import (MessageError, checked_array, filled, raw_stamp_ns,
                                        read_joint_state, vector3_array, vector3_msg)
from spm_control.nodes.parameter_binding import NodeParameters
from spm_control.nodes.process import run_node
from spm_control.nodes.tf_publisher import TfPublisher
from spm_control.warmup import warm_up


class KinematicsNode(Node):
    """Publishes ``orientation`` and TF (decimated), serves ``~/ipk`` and ``~/dpk``."""

    def __init__(self):
        super().__init__('spm_kinematics')
        warm_up()
        self.params = NodeParameters(self, 'spm_kinematics')
        #: the robot_file's robot (validated: ConfigError, the node cannot start)
        self.robot = robot_from_file(self.params.values['robot_file'])
        self.geom = self.robot.geometry
        rate = self.params.values['orientation_rate_hz']
        #: orientation for the states whose stamps cross a multiple of this [ns of sim time]:
        #: decimated by the plant's clock, so the same states are chosen whatever the timing
        self._period_ns = int(round(1e9 / rate)) if rate > 0 else 0
        self._phi = None                    # last tracked solution [rad]
        self._last_stamp = None             # [ns]
        self._refused = 0
        self._fed = None                    # wall time of the last joint_states [s]
        reliable = self.params.values['feedback_reliable']
        self._pub_orientation = publisher(self, 'orientation', lockstep=reliable)
        self._pub_status = publisher(self, 'kinematics_status')
        #: the frames of the same states as orientation (docs/frames.md)
        self._tf = TfPublisher(self, self.params.values['tf_publish'],
                               lockstep=self.params.values['feedback_reliable'],
                               prefix=self.params.values['frame_prefix'], robot=self.robot)
        # joint_states comes at 1 kHz: taken raw, only the stamp is read, and only the states
        # chosen are deserialised (a few microseconds per message otherwise); reliable
        # feedback: every state, with the stream's second of history
        subscription(self, 'joint_states', self.on_joint_states, raw=True,
                     qos=itf.STREAM if reliable else None)
        # the plane's parameters (the plant's, in frame O) as the frame spm_environment
        subscription(self, 'plant_status', lambda m: self._tf.set_plane(
            tuple(m.plane_point), tuple(m.plane_normal)))
        self.diagnostics = Diagnostics(self, self.diagnostic_statuses)
        # IPK / DPK: services, each request answered to its caller (rcl pairs them)
        service(self, '~/ipk', self.on_ipk)
        service(self, '~/dpk', self.on_dpk)
        self.get_logger().info(f'orientation and TF ({self._tf.mode}) of joint_states at '
                               f'{rate:g} Hz of sim time')

    def _refuse(self, what: str, reason: str) -> None:
        self.get_logger().warning(f'{what} refused: {reason}')
        self._refused += 1
        self._pub_status.publish(filled(KinematicsStatus(), refused=self._refused, topic=what,
                                        reason=reason))

    def on_joint_states(self, data: bytes) -> None:
        try:
            t = raw_stamp_ns(data)
        except MessageError:
            return
        self._fed = time.monotonic()
        last = self._last_stamp             # of the last state read whole (never of garbage)
        if last is not None and t < last:
            self._phi = None                # time went back (plant reset): track afresh
        elif last is not None and self._period_ns and t // self._period_ns == \
                last // self._period_ns:
            return                          # not the first state of this period
        try:
            _, _, a, _ = read_joint_state(data, need_velocity=False)
            self._last_stamp = t
            self._phi = kin.dpk(a, hint=self._phi, geom=self.geom)
        except ValueError as exc:
            self._phi = None
            self.get_logger().warning(f'no orientation for joint_states: {exc}',
                                      throttle_duration_sec=1.0)
            return
        self._pub_orientation.publish(vector3_msg(self._phi))
        self._tf.publish(t, self._phi)

    def diagnostic_statuses(self) -> list:
        """Return the node's concern: the stream it draws from (diagnostics' rule)."""
        age = math.inf if self._fed is None else time.monotonic() - self._fed
        return [diag.feedback(self.get_name(), 'joint_states', age, FEEDBACK_TIMEOUT)]

    def on_ipk(self, request, response):
        """``~/ipk``: the strokes and passive joints of ``request.phi``, or why not."""
        try:
            phi = vector3_array(request.phi)
            bad = kin.workspace_violations(phi, self.geom)
            if bad:
                raise kin.WorkspaceError('; '.join(bad))
            theta, psi = kin.joint_angles(kin.base_rotation(phi, self.geom), self.geom)
            response.strokes = kin.ipk(phi, self.geom)
            response.prismatic_strokes = kin.prismatic_strokes(response.strokes, self.geom)
            response.theta, response.psi = theta, psi
            response.success = True
        except ValueError as exc:
            self._refuse('ipk', str(exc))
            response.success, response.reason = False, str(exc)
        return response

    def on_dpk(self, request, response):
        """``~/dpk``: every real solution of ``request.strokes``, the feasible one nearest."""
        try:
            a = checked_array(request.strokes, 3)
            hint = vector3_array(request.hint) if request.use_hint else np.zeros(3)
            sols = kin.dpk_solutions(a, self.geom)      # feasible first, then nearest home
        except ValueError as exc:
            self._refuse('dpk', str(exc))
            response.success, response.reason, response.nearest = False, str(exc), -1
            return response
        response.solutions = [vector3_msg(p) for p, _ in sols]
        response.feasible = [not bad for _, bad in sols]
        feasible = [k for k, (_, bad) in enumerate(sols) if not bad]
        if not feasible:
            reason = ('no feasible solution: ' + ' | '.join('; '.join(bad) for _, bad in sols[:2])
                      if sols else f'strokes {a.tolist()} m have no real solution'
                      + ''.join(f'; {bad}' for bad in kin.stroke_violations(a, self.geom)))
            self._refuse('dpk', reason)
            response.success, response.reason, response.nearest = False, reason, -1
            return response
        best = min(feasible, key=lambda k: float(np.abs(sols[k][0] - hint).max()))
        response.success, response.nearest, response.phi = True, best, response.solutions[best]
        return response


def main(args=None) -> int:
    """Entry point of ``ros2 run spm_control kinematics``."""
    return run_node(KinematicsNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
