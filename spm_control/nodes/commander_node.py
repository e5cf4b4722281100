"""spm_commander: set points in (task or joint space), validated reference segments out."""
from __future__ import annotations

import math
import time

import numpy as np
from geometry_msgs.msg import Vector3
from rclpy.node import Node
from rclpy.parameter import Parameter
from spm_interfaces.msg import CommanderStatus
from std_msgs.msg import Float64MultiArray

from spm_control import diagnostics as diag
from spm_control import kinematics as kin
from spm_control.config import robot_from_file
from spm_control.dynamics import RigidBodyModel
from spm_control.nodes.diagnostics import FEEDBACK_TIMEOUT, Diagnostics
from spm_control.nodes.qos import publisher, subscription
from spm_control.nodes.messages import (MessageError, filled, float_array, segment_msg,
                                        vector3_array)
from spm_control.nodes.move_action import MoveServer
from spm_control.nodes.parameter_binding import NodeParameters
from spm_control.nodes.process import run_node
from spm_control.trajectory import Segment, minimum_duration
from spm_control.warmup import warm_up


def validate_task_goal(phi, geom) -> str:
    """Return '' if phi [rad] is a safe set point, else the reason (workspace, singularity)."""
    bad = kin.workspace_violations(phi, geom)
    if bad:
        return 'outside the workspace: ' + '; '.join(bad)
    cond = kin.singularity_measure(phi, geom)
    limit = geom.singular_cond
    if not cond <= limit:
        return f'too close to a singularity: cond(J_A) = {cond:.2f} > {limit}'
    return ''


class CommanderNode(Node):
    """Validates every set point before anything moves; publishes one segment per set point."""

    def __init__(self):
        super().__init__('spm_commander')
        self.params = NodeParameters(self, 'spm_commander')
        warm_up()                  # compiled DPK now, not at the first joint set point
        #: the robot_file's robot (validated: ConfigError, the node cannot start)
        self.robot = robot_from_file(self.params.values['robot_file'])
        self.geom = self.robot.geometry
        self.model = RigidBodyModel(self.robot)
        self.goal_phi = np.zeros(3)          # last accepted goal (the robot's target)
        self.current_phi = None              # latest measured orientation, if published
        self.ignored_orientations = 0        # orientation messages refused
        self.pending: Segment | None = None
        self.seq = 0                         # of the last accepted set point
        self.refused = 0
        self._last = {}                      # CommanderStatus fields of what happened last
        self._pub_ref = publisher(self, 'reference')
        self._pub_status = publisher(self, 'commander_status')
        subscription(self, 'setpoint', self.on_setpoint)
        subscription(self, 'joint_setpoint', self.on_joint_setpoint)
        # read volatile even when a lockstep graph writes it latched: the newest orientation
        subscription(self, 'orientation', self.on_orientation)
        self.create_timer(1.0 / self.params.values['publish_rate_hz'], self.on_publish_tick)
        self._fed = None                     # wall time of the last orientation [s]
        self.diagnostics = Diagnostics(self, self.diagnostic_statuses)
        self.move = MoveServer(self)         # the ~/move action
        self.get_logger().info(f"profile {self.params.values['profile']}")
        self.publish_status()

    # ------------------------------------------------------------------ callbacks
    def on_orientation(self, msg: Vector3) -> None:
        """Keep the measured orientation (the start of a smooth profile's duration) if valid.

        Validated as every input: a non-finite one or one outside the workspace is ignored
        with the reason (the last good one, or the last goal, is the start then).
        """
        try:
            phi = vector3_array(msg)
            bad = kin.workspace_violations(phi, self.geom)
            if bad:
                raise ValueError('outside the workspace: ' + '; '.join(bad))
        except (MessageError, ValueError) as exc:
            self.ignored_orientations += 1
            self.get_logger().warning(f'orientation ignored ({self.ignored_orientations} so '
                                      f'far): {exc}', throttle_duration_sec=1.0)
            return
        self.current_phi = phi
        self._fed = time.monotonic()
        self.move.on_orientation(phi)

    def diagnostic_statuses(self) -> list:
        """Return the node's concern: the stream it draws from (diagnostics' rule)."""
        age = math.inf if self._fed is None else time.monotonic() - self._fed
        return [diag.feedback(self.get_name(), 'orientation', age, FEEDBACK_TIMEOUT)]

    def on_setpoint(self, msg: Vector3) -> None:
        self._handle('setpoint', 'task', lambda: vector3_array(msg), lambda phi: phi, 'rad')

    def on_joint_setpoint(self, msg: Float64MultiArray) -> None:
        self._handle('joint_setpoint', 'joint', lambda: float_array(msg, 3),
                     lambda a: kin.dpk(a, hint=self.goal_phi, geom=self.geom), 'm')

    def _handle(self, topic, space, read, to_phi, unit) -> None:
        """Validate a set point (read it, find its pose, check it) before accepting it."""
        try:
            goal = read()
            phi = to_phi(goal)
        except (MessageError, ValueError) as exc:
            self._refuse(topic, str(exc))
            return
        reason = validate_task_goal(phi, self.geom)
        if reason:
            self._refuse(topic, f'{goal.tolist()} {unit} {reason}')
            return
        self._accept(goal, phi, space)
        self.move.preempt(f'preempted by a set point on {topic}')

    def on_publish_tick(self) -> None:
        if self.pending is None:
            return
        self._pub_ref.publish(segment_msg(self.pending))
        self.pending = None

    # ------------------------------------------------------------------ helpers
    def _refuse(self, topic: str, reason: str) -> None:
        text = f'{topic} refused, keeping the last good reference: {reason}'
        self.get_logger().warning(text, throttle_duration_sec=0.5)
        self.refused += 1
        self._last = {'outcome': 'refused', 'topic': topic, 'reason': reason}
        self.publish_status()

    def publish_status(self) -> None:
        """commander_status: the last accepted seq, and what happened last."""
        self._pub_status.publish(filled(CommanderStatus(), seq=self.seq, refused=self.refused,
                                        goal_phi=self.goal_phi, **self._last))

    def _duration(self, phi_goal: np.ndarray, profile: str, given: float | None = None) -> float:
        p = self.params.values
        given = p['duration'] if given is None else given
        if profile == 'step':
            return 0.0
        if given > 0.0:
            return given
        start = self.current_phi if self.current_phi is not None else self.goal_phi
        dist = np.abs(kin.ipk(phi_goal, self.geom) - kin.ipk(start, self.geom))
        mot = self.robot.motors
        v_max = mot.nominal_speed * p['speed_fraction']
        # acceleration within the thrust headroom, for the heaviest effective axis
        ja = kin.analytic_jacobian(start, self.geom)
        m_joint = np.linalg.inv(ja).T @ self.model.mass_matrix(start) @ np.linalg.inv(ja)
        fg = np.abs(self.model.gravity_forces(start)).max()
        headroom = max(mot.force_limit - fg, 1.0) * p['thrust_fraction']
        a_max = headroom / np.diag(m_joint).max()
        return max(minimum_duration(d, v_max, a_max, profile) for d in dist)

    def hold_here(self) -> bool:
        """Hold at the measured orientation, from the reference's pose and speed (a cancel).

        False when no orientation was measured yet (nothing is sent then).
        """
        if self.current_phi is None:
            return False
        phi = self.current_phi.copy()
        self._accept(phi, phi, 'task', profile='stop',
                     duration=self.params.values['hold_duration'])
        return True

    def _accept(self, goal, phi_goal, space: str, profile: str | None = None,
                duration: float | None = None) -> Segment:
        """Accept a valid goal: the next segment (profile and duration: the parameters')."""
        profile = profile or self.params.values['profile']
        t0 = self.params.values['start_time']
        self.seq += 1
        seg = Segment(t0=t0 if math.isfinite(t0) else -1.0,
                      duration=self._duration(phi_goal, profile, duration),
                      start=goal, goal=goal, space=space, profile=profile, seq=self.seq)
        self.pending = seg                    # the newest valid set point wins
        self.goal_phi = phi_goal
        if t0 >= 0.0:
            self.set_parameters([Parameter('start_time', value=-1.0)])
        self._last = {'outcome': 'accepted',
                      'topic': 'setpoint' if space == 'task' else 'joint_setpoint',
                      'space': space, 'goal': goal, 'profile': profile,
                      'duration': seg.duration, 't0': seg.t0}
        self.get_logger().info(f'{space} set point seq={self.seq} accepted: '
                               f'{np.round(goal, 6).tolist()} ({profile}, {seg.duration:.3f} s, '
                               f't0={seg.t0})', throttle_duration_sec=0.5)
        self.publish_status()
        return seg


def main(args=None) -> int:
    """Entry point of ``ros2 run spm_control commander``."""
    return run_node(CommanderNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
