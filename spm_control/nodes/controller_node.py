"""spm_controller: C1 / C2 / C3 of the paper as a ROS node (joint_states in, force_command out)."""
from __future__ import annotations

import array
import math
import time

import numpy as np
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from spm_control import kinematics as kin
from spm_control.config import default_robot, node_parameters
from spm_control.controllers import (CONTROLLER_NAMES, RobotState, controller_from_params,
                                     pid_config_from_params)
from spm_control.dynamics import default_model
from spm_control.nodes.common import (REFERENCE_QOS, RELIABLE_QOS, SENSOR_QOS, STATUS_QOS,
                                      MessageError,
                                      ReasonThrottle, array_msg, joint_state_arrays,
                                      problem_kind, run_node, stamp_seconds)
from spm_control.trajectory import ReferenceSampler, Segment
from spm_control.warmup import warm_up

#: fields of ``controller_state`` (also the label of its layout dim, comma separated)
STATE_FIELDS = (
    ['t', 'controller']
    + [f'{n}_{i}' for n in ('a_d', 'a', 'joint_error', 'phi_d', 'phi', 'task_error', 'gravity',
                            'thrust_unsat', 'thrust', 'integral', 'saturated')
       for i in (1, 2, 3)]
    + ['singularity', 'loop_period', 'compute_time', 'watchdog', 'invalid_messages'])

#: sim time [s] over which control blends back in after a watchdog hold
RESUME_RAMP = 0.1
#: measured strokes beyond the travel by more than this [m] are not a measurement
STROKE_MARGIN = 0.05
#: a stamp that goes back to at most this sim time [s] is a plant (re)start or reset
RESTART_WINDOW = 0.01

GAIN_KEYS = [f'{c}.{g}' for c in CONTROLLER_NAMES for g in ('kp', 'ti', 'td')]


class ControllerNode(Node):
    """Thin ROS face of :mod:`spm_control.controllers`: parameters, topics, watchdog."""

    def __init__(self):
        super().__init__('spm_controller')
        self.motor_limit = default_robot().motors.force_limit
        self.params = self._declare_parameters()
        self.controller = controller_from_params(self.params)
        self.model = default_model()
        warm_up()               # the compiled kernels now, not at the first update (no stall)
        self.sampler = ReferenceSampler()
        self.sampler.hold(np.zeros(3))
        self.last_stamp = None          # sim time of the last joint_states [s]
        self.last_wall = None           # wall time of the last joint_states [s]
        self.last_state: RobotState | None = None
        self.last_thrust = np.zeros(3)
        self.last_out = None
        self.loop_period = math.nan
        self.compute_time = math.nan
        self.in_watchdog = False
        self.invalid = 0
        self.nominal_dt = 1.0 / self.params['rate_hz']
        self._have_reference = False
        self._pending_segment = None
        self._ramp = None
        self._phi_monitor = None
        self._last_state_pub = -math.inf
        self._problems = ReasonThrottle(self.get_logger())
        feedback_qos = (QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
                        if self.params['feedback_reliable'] else SENSOR_QOS)
        self._pub_force = self.create_publisher(Float64MultiArray, 'force_command',
                                                feedback_qos)
        self._pub_state = self.create_publisher(Float64MultiArray, 'controller_state',
                                                RELIABLE_QOS)
        self._pub_status = self.create_publisher(String, 'controller_status', STATUS_QOS)
        self.create_subscription(JointState, 'joint_states', self.on_joint_states, feedback_qos)
        self.create_subscription(Float64MultiArray, 'reference', self.on_reference,
                                 REFERENCE_QOS)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        # the watchdog looks 5 times per timeout; while holding it re-sends the hold thrust
        self.create_timer(self.params['watchdog_timeout'] / 5.0, self.on_watchdog_tick)
        self.get_logger().info(
            f"controller {self.controller.name}, force_limit {self.params['force_limit']} N, "
            f"N = {self.params['derivative_filter_n']}, antiwindup {self.params['antiwindup']}, "
            f"derivative on {self.params['derivative_on']}, watchdog "
            f"{self.params['watchdog_timeout']} s; gains "
            + ', '.join(f'{k}={list(self.params[k])}' for k in GAIN_KEYS))

    # ------------------------------------------------------------------ parameters
    def _declare_parameters(self) -> dict:
        defaults = node_parameters('spm_controller')
        out = {}

        def dec(name, value, text, lo=None, hi=None, read_only=False):
            desc = ParameterDescriptor(description=text, read_only=read_only)
            if lo is not None:
                desc.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi)]
            self.declare_parameter(name, value, desc)
            out[name] = self.get_parameter(name).value

        dec('controller', defaults['controller'], 'C1 | C2 | C3, switchable at run time')
        units = {'C1': 'N/m', 'C2': 'N/m', 'C3': 'N m/rad'}
        for c in CONTROLLER_NAMES:
            dec(f'{c}.kp', [float(v) for v in defaults[c]['kp']],
                f'{c} proportional gain per axis [{units[c]}], eq. (12)/(14)')
            dec(f'{c}.ti', [float(v) for v in defaults[c]['ti']], f'{c} integral time [s]')
            dec(f'{c}.td', [float(v) for v in defaults[c]['td']], f'{c} derivative time [s]')
        dec('derivative_filter_n', float(defaults['derivative_filter_n']), 'N of eq. (15)')
        dec('force_limit', float(defaults['force_limit']),
            f'thrust limit [N], at most the motor limit {self.motor_limit} N')
        dec('antiwindup', defaults['antiwindup'], 'conditional | back_calculation | off')
        dec('tracking_time', float(defaults['tracking_time']),
            'back-calculation time constant [s], 0 = sqrt(T_I T_D)')
        dec('derivative_on', defaults['derivative_on'], 'error | measurement')
        dec('rate_hz', float(defaults['rate_hz']),
            'nominal update rate [Hz]: dt of the first update after a (re)start', 1.0, 1e4,
            read_only=True)
        dec('watchdog_timeout', float(defaults['watchdog_timeout']),
            'hold after this long without joint_states [s]', 1e-3, 10.0, read_only=True)
        dec('state_rate_hz', float(defaults['state_rate_hz']),
            'controller_state rate [Hz of sim time], 0 = every update', 0.0, 1e4)
        dec('feedback_reliable', bool(defaults['feedback_reliable']),
            'joint_states over reliable QoS (lockstep graphs)', read_only=True)
        problem = self._check(out)
        if problem:
            raise ValueError(f'invalid parameters: {problem}')
        return out

    def _check(self, cand: dict) -> str:
        """Return '' when the candidate parameter set is valid, else the reason."""
        if cand['controller'] not in CONTROLLER_NAMES:
            return (f'controller must be one of {list(CONTROLLER_NAMES)}, '
                    f"got {cand['controller']!r}")
        limit = cand['force_limit']
        if not (isinstance(limit, float) and math.isfinite(limit) and 0.0 < limit
                <= self.motor_limit):
            return f'force_limit must be in (0, {self.motor_limit}] N, got {limit}'
        try:
            for c in CONTROLLER_NAMES:
                pid_config_from_params(cand, c)
        except (ValueError, TypeError, KeyError) as exc:
            return str(exc)
        return ''

    def on_set_parameters(self, params) -> SetParametersResult:
        cand = dict(self.params)
        for p in params:
            if p.name not in cand:
                continue
            value = p.value
            if isinstance(value, (list, tuple, array.array, np.ndarray)):
                value = [float(x) for x in value]
            elif isinstance(value, int) and not isinstance(value, bool) \
                    and isinstance(cand[p.name], float):
                value = float(value)
            if p.name in GAIN_KEYS and not isinstance(value, list):
                return SetParametersResult(successful=False,
                                           reason=f'{p.name} must be a list of 3 doubles')
            cand[p.name] = value
        reason = self._check(cand)
        if reason:
            self.get_logger().warning(f'parameters refused: {reason}')
            return SetParametersResult(successful=False, reason=reason)
        self._apply(cand)
        return SetParametersResult(successful=True)

    def _apply(self, cand: dict) -> None:
        old_name = self.controller.name
        self.params = cand
        if cand['controller'] != old_name:
            new = controller_from_params(cand, cand['controller'], self.model)
            if self.last_state is not None:
                ref = self.sampler.sample(self.last_state.t)
                new.initialise_from(self.last_state, ref, self.last_thrust)
            self.controller = new
            self.get_logger().info(f'switched {old_name} -> {new.name} (bumpless)')
        else:
            self.controller.set_pid_config(pid_config_from_params(cand, old_name))
            self.controller.force_limit = cand['force_limit']
            self.get_logger().info('gains/options changed (integral term kept)')

    # ------------------------------------------------------------------ callbacks
    def on_reference(self, msg: Float64MultiArray) -> None:
        try:
            seg = Segment.from_array(msg.data)
            if seg.space == 'task':
                bad = kin.workspace_violations(seg.goal)
            else:
                bad = kin.stroke_violations(seg.goal)
            if bad:
                raise ValueError('goal outside the workspace: ' + '; '.join(bad))
        except ValueError as exc:
            self._problems.warn('reference', f'reference refused: {exc}')
            return
        self._have_reference = True
        if self.last_stamp is None:            # no state yet: start it from the first one
            self._pending_segment = seg
        else:
            seg = self.sampler.set_segment(seg, self.last_stamp)
        self._pub_status.publish(String(data=f'reference seq={seg.seq} accepted: {seg.space} '
                                        f'{seg.profile} to {list(seg.goal)} from t0={seg.t0}'))

    def on_joint_states(self, msg: JointState) -> None:
        wall = time.monotonic()
        try:
            a, v = joint_state_arrays(msg)
        except MessageError as exc:
            self.invalid += 1
            self._problems.warn(problem_kind(exc), f'joint_states ignored: {exc}')
            return
        g = self.model.robot.geometry
        if np.any(a < g.a_min - STROKE_MARGIN) or np.any(a > g.a_max + STROKE_MARGIN):
            self.invalid += 1
            self._problems.warn('range', f'joint_states ignored: strokes {a.tolist()} m are '
                                f'beyond the travel [{g.a_min}, {g.a_max}] m by more than '
                                f'{STROKE_MARGIN} m')
            return
        t = stamp_seconds(msg.header.stamp)
        if not math.isfinite(t) or (self.last_stamp is not None and t < self.last_stamp
                                    and t > RESTART_WINDOW):
            # older than the last one but not a restart from zero: stale or out of order
            self.invalid += 1
            self._problems.warn('stamp', f'joint_states ignored: stamp {t:.4f} s is older than '
                                f'the last one, {self.last_stamp:.4f} s')
            return
        state = RobotState(a, v, t)
        dt = self.nominal_dt
        if self.last_stamp is None or t < self.last_stamp:
            if self.last_stamp is not None:
                self.get_logger().warning(f'joint_states time went back {self.last_stamp:.4f} '
                                          f'-> {t:.4f} s (plant reset): PID state reset')
            if self._pending_segment is not None or not self._have_reference:
                self.sampler.hold(self._pose(a))       # start where the robot is: no kick
            if self._pending_segment is not None:
                self.sampler.set_segment(self._pending_segment, t)
                self._pending_segment = None
            self.controller.reset(state, self.sampler.sample(t))
        elif t == self.last_stamp:
            self._publish_force(self.last_thrust, msg.header.stamp)    # a re-sent state
            return
        elif self.in_watchdog:
            # resume from the hold without a jump: a fresh controller (no kick), its output
            # blended in from the hold thrust over RESUME_RAMP seconds of sim time
            self.controller.reset(state, self.sampler.sample(t))
            self._ramp = (t, self.last_thrust.copy())
            self.get_logger().info('joint_states back: control resumed (ramp from the hold)')
        else:
            dt = t - self.last_stamp
        self.in_watchdog = False
        if self.last_wall is not None:
            self.loop_period = wall - self.last_wall
        self.last_wall = wall
        self.last_stamp = t
        self.last_state = state
        ref = self.sampler.sample(t)
        out = self.controller.update(state, ref, dt)
        if not out.ok:
            self._problems.warn('update', f'controller held its output: {out.reason}')
        thrust = out.thrust
        if self._ramp is not None:
            w = (t - self._ramp[0]) / RESUME_RAMP
            if w >= 1.0:
                self._ramp = None
            else:
                thrust = (1.0 - w) * self._ramp[1] + w * thrust
        thrust = self._safe(thrust)
        self.last_thrust = thrust
        self._publish_force(thrust, msg.header.stamp)
        self.compute_time = time.monotonic() - wall
        self._maybe_publish_state(t, a, ref, out, thrust)

    def on_watchdog_tick(self) -> None:
        if self.last_wall is None:
            return
        silent = time.monotonic() - self.last_wall
        if silent <= self.params['watchdog_timeout']:
            return
        if not self.in_watchdog:
            self.in_watchdog = True
            hold = self._hold_thrust(self.last_state.a if self.last_state else None)
            self.last_thrust = hold
            self.get_logger().error(
                f'no joint_states for {silent:.3f} s (> {self.params["watchdog_timeout"]} s): '
                f'holding the nominal gravity thrust {np.round(hold, 2).tolist()} N, '
                'integrators frozen')
        self._publish_force(self.last_thrust, None)

    # ------------------------------------------------------------------ helpers
    def _pose(self, a) -> np.ndarray:
        """Orientation of strokes a by DPK, tracking; home when there is none."""
        try:
            self._phi_monitor = kin.dpk(a, hint=self._phi_monitor)
        except (ValueError, TypeError):
            self._phi_monitor = None
            return np.zeros(3)
        return self._phi_monitor

    def _hold_thrust(self, a) -> np.ndarray:
        """Safe hold: the nominal gravity thrust at the last measured pose (zeros if unknown)."""
        if a is None:
            return np.zeros(3)
        try:
            return self.model.gravity_forces(self._pose(a))
        except ValueError:
            return np.zeros(3)

    def _safe(self, thrust) -> np.ndarray:
        thrust = np.asarray(thrust, dtype=float)
        if thrust.shape != (3,) or not np.all(np.isfinite(thrust)):
            self._problems.warn('nan', f'non-finite thrust {thrust}: holding the last one')
            thrust = self.last_thrust
        limit = self.params['force_limit']
        return np.clip(thrust, -limit, limit)

    def _publish_force(self, thrust, stamp) -> None:
        label = '' if stamp is None else f'stamp:{stamp.sec * 1_000_000_000 + stamp.nanosec}'
        self._pub_force.publish(array_msg(thrust, [(label, 3)]))

    def _maybe_publish_state(self, t, a, ref, out, thrust) -> None:
        rate = self.params['state_rate_hz']
        if t < self._last_state_pub:
            self._last_state_pub = -math.inf
        if rate > 0 and t - self._last_state_pub < 1.0 / rate - 1e-9:
            return
        self._last_state_pub = t
        phi = out.phi if np.all(np.isfinite(out.phi)) else self._pose(a)
        cond = out.singularity if math.isfinite(out.singularity) else kin.singularity_measure(phi)
        row = np.concatenate([
            [t, CONTROLLER_NAMES.index(self.controller.name) + 1], ref.a, a, ref.a - a, ref.phi,
            phi, ref.phi - phi, out.gravity, out.thrust_unsat, thrust, out.integral,
            np.abs(thrust) >= self.params['force_limit'] - 1e-9,
            [cond, self.loop_period, self.compute_time, float(self.in_watchdog),
             float(self.invalid)]])
        self._pub_state.publish(array_msg(row, [(','.join(STATE_FIELDS), len(STATE_FIELDS))]))


def main(args=None) -> None:
    """Entry point of ``ros2 run spm_control controller``."""
    run_node(ControllerNode, args)


if __name__ == '__main__':
    main()
