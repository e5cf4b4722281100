"""spm_controller: C1-C5 as a ROS node (joint_states in, force_command out).

C4 and the contact guard read the force/torque sensor (``tool_wrench``, the newest reading
whose stamp is not after the state's; a state waits for the reading of its own stamp when the
plant publishes one) and C4 the desired contact force ``contact_force_setpoint`` [N].  A
reading older than ``wrench_timeout`` (sim time), missing or frozen is a sensor fault
(:class:`spm_control.wrench_monitor.WrenchMonitor`): the controllers act without it and
``controller_status`` says why (``sensor_fault``).

The node follows one plant run at a time (:class:`spm_control.runs.RunFollower`: the latched
``plant_status.run_id`` announces a run, the joint_states stamps place its first state): a
reset, a restart or a new plant is recognised at its first state after its status, and the
controller starts afresh there (no integral, no derivative kick; the plant is braked at rest,
so there is no thrust to blend from).  A switch of controller starts the new one
fresh and blends its output in from the last thrust over ``transfer_time``: no thrust jump,
and afterwards the new controller behaves as if it had run from the start.  The end of a
watchdog hold blends the same controller (integrators frozen during the hold) back in.
"""
from __future__ import annotations

import dataclasses
import math
import secrets
import time

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from spm_interfaces.msg import ControllerStatus
from std_msgs.msg import Float64

from spm_control import diagnostics as diag
from spm_control import kinematics as kin
from spm_control.config import robot_from_file
from spm_control.controllers import (C4, C5, CONTROLLER_NAMES, PID_CONTROLLERS, RobotState,
                                     at_limit_of, controller_from_params,
                                     impedance_config_from_params,
                                     inverse_dynamics_config_from_params,
                                     pid_config_from_params, saturation_of)
from spm_control.dynamics import RigidBodyModel
from spm_control.interface import STATUS
from spm_control.nodes.command_label import command_label
from spm_control.nodes.diagnostics import Diagnostics
from spm_control.nodes.qos import publisher, subscription
from spm_control.nodes.latency import LowLatency
from spm_control.nodes.messages import (MessageError, command_bytes,
                                        controller_state_bytes, filled, read_joint_state,
                                        read_wrench, segment_of)
from spm_control.nodes.parameter_binding import NodeParameters
from spm_control.nodes.process import run_node
from spm_control.nodes.throttle import ReasonThrottle, problem_kind
from spm_control.runs import NEW, RESEND, STALE, RunFollower
from spm_control.trajectory import ReferenceSampler
from spm_control.warmup import warm_up
from spm_control.wrench_monitor import WrenchMonitor

#: the wrench of a state without a usable reading (controller_state): NaN
NO_WRENCH = np.full(6, math.nan)

#: measured strokes beyond the travel by more than this [m] are not a measurement
STROKE_MARGIN = 0.05
#: the watchdog looks this many times per watchdog_timeout (and re-sends a hold as often)
WATCHDOG_CHECKS = 5

GAIN_KEYS = [f'{c}.{g}' for c in PID_CONTROLLERS for g in ('kp', 'ti', 'td')]
#: sensor readings kept to match a state's stamp
WRENCH_KEEP = 8


class ControllerNode(Node):
    """Thin ROS face of :mod:`spm_control.controllers`: parameters, topics, runs, watchdog."""

    def __init__(self):
        super().__init__('spm_controller')
        self.motor_limit = math.inf         # the robot_file's motor limit, once it is read
        self.params = NodeParameters(self, 'spm_controller', check=self._check,
                                     apply=self._apply)
        p = self.params.values
        self.id = f'{self.get_name()}.{secrets.token_hex(3)}'
        # realtime only: in lockstep nothing waits on the wall clock
        self._low_latency = LowLatency(self.get_logger()) \
            if p['low_latency'] and p['mode'] != 'lockstep' else None
        self.model = RigidBodyModel(robot_from_file(p['robot_file']))   # validated: ConfigError
        self.motor_limit = self.model.robot.motors.force_limit
        if p['force_limit'] > self.motor_limit:
            raise ValueError(f"force_limit must be at most the motor limit {self.motor_limit} N "
                             f"of the robot file, got {p['force_limit']}")
        g = self.model.robot.geometry
        self._a_lo, self._a_hi = g.a_min - STROKE_MARGIN, g.a_max + STROKE_MARGIN
        self.controller = controller_from_params(p, model=self.model)
        warm_up()               # the compiled kernels now, not at the first update (no stall)
        self.sampler = ReferenceSampler()
        self.sampler.hold(np.zeros(3))
        self.runs = RunFollower()       # the plant run followed (plant_status, stamps)
        self.last_stamp = None          # sim time of the last joint_states [s]
        self.last_wall = None           # wall time of the last joint_states [s]
        self.last_state: RobotState | None = None
        self.last_thrust = np.zeros(3)  # what was sent last (a hold included) [N]
        self.last_answer = np.zeros(3)  # the answer to the last state [N]
        self.loop_period = math.nan
        self.compute_time = math.nan
        self.in_watchdog = False
        self.invalid = 0
        self.nominal_dt = 1.0 / p['rate_hz']
        self.reference_seq = 0
        self.reference_t0 = -1.0        # sim time the reference in force starts [s]; -1 unknown
        self._have_reference = False
        self._pending_segment = None
        self._segment = None            # the last accepted segment (re-anchored on a new run)
        self._ramp = None
        self._phi_monitor = None
        self._last_state_pub = -math.inf
        self._event = 'started'
        self._problems = ReasonThrottle(self.get_logger())
        self.lockstep = p['mode'] == 'lockstep'
        lockstep = self.lockstep or p['feedback_reliable']        # reliable feedback
        self._wrenches: list[tuple[int, np.ndarray]] = []   # (stamp ns, reading) newest last
        self._parked = None             # a state waiting for its sensor reading
        self.force_setpoint = 0.0
        self._guard_shown = False
        self.wrench_monitor = WrenchMonitor(p['wrench_timeout'], p['C4.contact_threshold'])
        self.silences = 0               # lockstep: silences longer than watchdog_timeout
        self._silence_since = None
        self._pub_force = publisher(self, 'force_command', lockstep=lockstep)
        self._pub_state = publisher(self, 'controller_state', lockstep=lockstep)
        self._pub_status = publisher(self, 'controller_status')
        # the 1 kHz topics go as bytes (spm_control.nodes.wire): rclpy's conversion of a
        # message to and from Python costs more than the DDS write itself
        subscription(self, 'joint_states', self.on_joint_states, lockstep=lockstep, raw=True)
        subscription(self, 'reference', self.on_reference)
        subscription(self, 'plant_status', self.on_plant_status)
        self._sub_wrench = subscription(self, 'tool_wrench', self.on_tool_wrench,
                                        lockstep=lockstep, raw=True)
        # a user's input, read volatile: it matches any writer (`ros2 topic pub` is volatile);
        # and latched, for the history alone: a (re)started controller gets the force a
        # latched writer holds (a volatile reader gets no history), until the first live one
        self._setpoint_live = False     # a set force came through the volatile reader
        subscription(self, 'contact_force_setpoint', self.on_contact_force_setpoint)
        subscription(self, 'contact_force_setpoint', self.on_latched_force_setpoint,
                     qos=STATUS)
        # the watchdog looks WATCHDOG_CHECKS times per timeout; holding, it re-sends the hold
        # on the wall clock (steady), never on /clock: a stalled plant stops /clock too
        self.create_timer(p['watchdog_timeout'] / WATCHDOG_CHECKS, self.on_watchdog_tick,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"controller {self.controller.name} ({self.id}), force_limit {p['force_limit']} N, "
            f"N = {p['derivative_filter_n']}, antiwindup {p['antiwindup']}, derivative on "
            f"{p['derivative_on']}, watchdog {p['watchdog_timeout']} s, max_contact_force "
            f"{p['max_contact_force']} N; gains "
            + ', '.join(f'{k}={p[k]}' for k in GAIN_KEYS)
            + '; C4 ' + ', '.join(f'{k}={p[k]}' for k in sorted(p) if k.startswith('C4.'))
            + '; C5 ' + ', '.join(f'{k}={p[k]}' for k in sorted(p) if k.startswith('C5.'))
            + f"; friction_compensation {p['friction_compensation']} (effective "
            f'{self.controller.friction_compensation})')
        self._slowest = [math.nan, math.nan]    # longest update: this report's, the last's
        self._guard_reason = ''
        self.diagnostics = Diagnostics(self, self.diagnostic_statuses, self._new_window)
        self.publish_status()

    # ------------------------------------------------------------------ parameters
    def _check(self, cand: dict) -> str:
        """Return '' when the candidate parameter set is valid, else the reason."""
        if cand['force_limit'] > self.motor_limit:
            return (f"force_limit must be at most the motor limit {self.motor_limit} N, "
                    f"got {cand['force_limit']}")
        try:
            for c in CONTROLLER_NAMES:
                pid_config_from_params(cand, c)
            impedance_config_from_params(cand)
            inverse_dynamics_config_from_params(cand)
        except (ValueError, TypeError, KeyError) as exc:
            return str(exc)
        return ''

    def _apply(self, names) -> None:
        cand = self.params.values
        self.wrench_monitor.timeout = cand['wrench_timeout']
        self.wrench_monitor.contact_force = cand['C4.contact_threshold']
        old = self.controller.name
        if cand['controller'] != old:
            new = controller_from_params(cand, cand['controller'], self.model)
            if new.name == C4:
                new.set_force_setpoint(self.force_setpoint)
            self._start_fresh(new, blend=True)
            self._event = f'switched {old} -> {new.name}'
            self.get_logger().info(
                f"{self._event}: {new.name} starts fresh, blended in over "
                f"{cand['transfer_time']} s from the last thrust")
        elif names == ['wrench_timeout']:
            self._event = f"wrench_timeout {cand['wrench_timeout']} s"
        else:
            self.controller.set_pid_config(pid_config_from_params(cand, old))
            self.controller.force_limit = cand['force_limit']
            self.controller.set_max_contact_force(cand['max_contact_force'])
            if old == C4:
                self.controller.set_config(impedance_config_from_params(cand))
            if old == C5:
                self.controller.set_config(inverse_dynamics_config_from_params(cand))
            self.controller.set_friction_compensation(cand['friction_compensation'])
            self._event = 'gains/options changed (integral term kept)'
            self.get_logger().info(self._event + ': ' + ', '.join(names))
        self.publish_status()

    def _start_fresh(self, controller=None, blend: bool = False) -> None:
        """(Re)start ``controller`` (default: the current one) at the last state."""
        self.controller = controller or self.controller
        if self.last_state is None:
            return
        self.controller.reset(self.last_state, self._reference(self.last_state.t))
        self._ramp = (self.last_state.t, self.last_thrust.copy()) if blend else None

    # ------------------------------------------------------------------ callbacks
    def on_reference(self, msg) -> None:
        try:
            seg = segment_of(msg)
            if seg.space == 'task':
                bad = kin.workspace_violations(seg.goal, self.model.robot.geometry)
            else:
                bad = kin.stroke_violations(seg.goal, self.model.robot.geometry)
            if bad:
                raise ValueError('goal outside the workspace: ' + '; '.join(bad))
            if seg.space == 'joint':
                # strokes in their travel may still have no pose
                kin.dpk(seg.goal, geom=self.model.robot.geometry)
        except ValueError as exc:
            self._problems.warn('reference', f'reference refused: {exc}')
            self._event = f'reference refused: {exc}'
            self.publish_status()
            return
        self._have_reference = True
        self._segment = seg
        if self.last_stamp is None:            # no state yet: start it from the first one
            self._pending_segment = seg
        else:
            seg = self.sampler.set_segment(seg, self.last_stamp)
        self.reference_seq = seg.seq
        self.reference_t0 = seg.t0
        self._event = (f'reference seq={seg.seq} accepted: {seg.space} {seg.profile} to '
                       f'{[float(v) for v in seg.goal]} from t0={seg.t0}')
        self.publish_status()

    def on_latched_force_setpoint(self, msg: Float64) -> None:
        """Take a latched writer's set force until a live one came (the history at a start)."""
        if not self._setpoint_live:     # afterwards the volatile reader gets every new one
            self._set_force_setpoint(msg)

    def on_contact_force_setpoint(self, msg: Float64) -> None:
        self._setpoint_live = True
        self._set_force_setpoint(msg)

    def _set_force_setpoint(self, msg: Float64) -> None:
        value = float(msg.data)
        if not (math.isfinite(value) and value >= 0.0):
            self._ignore('setpoint', f'contact_force_setpoint refused: {value} N is not '
                         'finite and >= 0')
            self._event = f'contact_force_setpoint refused: {value}'
        else:
            self.force_setpoint = value
            if hasattr(self.controller, 'set_force_setpoint'):
                self.controller.set_force_setpoint(value)
            self._event = f'contact_force_setpoint {value} N'
            self._last_state_pub = -math.inf    # controller_state echoes it at the next step
        self.publish_status()

    def on_tool_wrench(self, data: bytes) -> None:
        """Keep a serialised sensor reading; control a state that waited for it."""
        try:
            stamp, w = read_wrench(data)
        except MessageError as exc:
            self._ignore(problem_kind(exc), f'tool_wrench ignored: {exc}')
            return
        if self._wrenches and stamp < self._wrenches[-1][0]:
            self._wrenches.clear()                   # a plant reset: time went back
        self._wrenches.append((stamp, w))
        if len(self._wrenches) > WRENCH_KEEP:
            del self._wrenches[0]
        parked = self._parked
        if parked is not None and stamp >= parked[0]:
            self._parked = None
            if stamp == parked[0]:
                self._control(parked)
            # a newer reading: its state follows it (the plant sends the reading first), and
            # is answered with it; the parked one's own reading was lost (best effort)

    def _wrench_at(self, stamp_ns: int):
        """(stamp [ns], reading) of the newest sensor reading not after stamp_ns, or None."""
        for s, w in reversed(self._wrenches):
            if s <= stamp_ns:
                return s, w
        return None

    def _sensed(self, stamp_ns: int, t: float):
        """Return (reading or None, sensor fault '' or why) for the state at stamp_ns = t [s]."""
        found = self._wrench_at(stamp_ns)
        mon = self.wrench_monitor
        was = mon.kind
        if found is None:
            fault = mon.check(t, None, None, self.last_thrust,
                              self._sub_wrench.get_publisher_count() > 0)
            w = None
        else:
            s, w = found
            fault = mon.check(t, s * 1e-9, w, self.last_thrust)
        if mon.kind != was:
            self._event = (f'sensor fault: {fault}' if fault else
                           f'sensor fault ({was}) over: fresh tool_wrench readings')
            self._problems.warn('sensor', self._event)
            self.publish_status()
        return w, fault

    def on_joint_states(self, data: bytes) -> None:
        """Control one step on a serialised JointState (the subscription is raw).

        The plant publishes each state's sensor reading before the state: the reading is
        normally here already.  When it is not, and a sensor is publishing, the state waits
        for it (a second state meanwhile: the first one goes on with what there is).
        """
        try:
            state = read_joint_state(data)
        except MessageError as exc:
            self._ignore(problem_kind(exc), f'joint_states ignored: {exc}')
            return
        stamp_ns = state[0]
        # a sensor judged silent is not waited for
        if (not self._wrenches or self._wrenches[-1][0] < stamp_ns) and \
                self.wrench_monitor.kind not in ('missing', 'stale') and \
                self._sub_wrench.get_publisher_count() > 0:
            parked, self._parked = self._parked, state
            if parked is None:
                return                        # wait for this state's reading
            state = parked                    # a second state: take the first one now
        self._control(state)

    def _control(self, state: tuple) -> None:
        """Control one step on a JointState as read: (stamp [ns], frame_id, strokes, rates)."""
        wall = time.monotonic()
        stamp_ns, _, a, v = state               # joint_states' frame_id: not the run
        lo, hi = self._a_lo, self._a_hi
        if not (lo <= a[0] <= hi and lo <= a[1] <= hi and lo <= a[2] <= hi):
            g = self.model.robot.geometry
            self._ignore('range', f'joint_states ignored: strokes {a.tolist()} m are beyond '
                         f'the travel [{g.a_min}, {g.a_max}] m by more than {STROKE_MARGIN} m')
            return
        t = stamp_ns // 1_000_000_000 + (stamp_ns % 1_000_000_000) * 1e-9
        dt = self.nominal_dt
        seen = self.runs.on_state(stamp_ns)
        if seen == NEW:
            self._start_run(self.runs.run, RobotState(a, v, t))
        elif seen == STALE:
            self._ignore('stamp', f'joint_states ignored: stamp {t:.4f} s is older than the '
                         f'last one, {self.last_stamp:.4f} s, and no plant_status names a new '
                         f'run (following {self.run!r})')
            return
        elif seen == RESEND and not self.in_watchdog:
            self._publish_force(self.last_answer, stamp_ns)    # a re-sent state
            return
        elif self.in_watchdog:
            # resume from the hold without a jump: the same controller (its integrators were
            # frozen, so C1 keeps the integral that holds it up), blended in from the hold
            self._ramp = (t, self.last_thrust.copy())
            self._event = 'joint_states back: control resumed (blended in from the hold)'
            self.get_logger().info(self._event)
            dt = max(t - self.last_stamp, self.nominal_dt)
        else:
            dt = t - self.last_stamp
        if self.in_watchdog:
            self.in_watchdog = False
            self.publish_status()
        if self.last_wall is not None:
            self.loop_period = wall - self.last_wall
        self.last_wall = wall
        self.last_stamp = t
        w, fault = self._sensed(stamp_ns, t)
        state = RobotState(a, v, t, w, fault)
        self.last_state = state
        ref = self._reference(t)
        out = self.controller.update(state, ref, dt)
        if not out.ok:
            self._problems.warn('update', f'controller held its output: {out.reason}')
        if out.guard != self._guard_shown:
            self._guard_shown = out.guard
            self._guard_reason = out.reason if out.guard else ''
            self._event = out.reason if out.guard else 'contact guard released'
            self._problems.warn('guard', self._event)
            self.publish_status()
        thrust = out.thrust
        if self._ramp is not None:
            w = (t - self._ramp[0]) / self.params.values['transfer_time']
            if w >= 1.0 or w < 0.0:
                self._ramp = None
            else:
                thrust = (1.0 - w) * self._ramp[1] + w * thrust
        thrust = self._safe(thrust)
        self.last_thrust = self.last_answer = thrust
        self._publish_force(thrust, stamp_ns)
        self.compute_time = time.monotonic() - wall
        if not self._slowest[0] >= self.compute_time:       # NaN: the first of this report
            self._slowest[0] = self.compute_time
        self._maybe_publish_state(stamp_ns, t, a, ref, out, thrust, state)

    def on_watchdog_tick(self) -> None:
        if self.last_wall is None:
            return
        silent = time.monotonic() - self.last_wall
        timeout = self.params.values['watchdog_timeout']
        if silent <= timeout:
            return
        if self.lockstep:
            # lockstep has no deadline: the plant steps only on our answers, so a silence is a
            # slow or paused machine, never a robot to hold.  Said (once per silence), and the
            # control path stays what sim time and message order make it.
            if self._silence_since != self.last_wall:
                self._silence_since = self.last_wall
                self.silences += 1
                self._event = (f'lockstep: no joint_states for {silent:.3f} s (> {timeout} s): '
                               'waiting for the plant, nothing held')
                self.get_logger().warning(self._event)
                self.publish_status()
            return
        if not self.in_watchdog:
            self.in_watchdog = True
            hold = self._hold_thrust(self.last_state.a if self.last_state else None)
            self.last_thrust = hold
            self._event = (f'no joint_states for {silent:.3f} s (> {timeout} s): holding the '
                           f'nominal gravity thrust {np.round(hold, 2).tolist()} N')
            self.get_logger().error(self._event + ', integrators frozen')
            self.publish_status()
        self._publish_force(self.last_thrust, None)

    # ------------------------------------------------------------------ helpers
    @property
    def run(self) -> str | None:
        """The plant run followed (plant_status.run_id; '' unnamed; None before a state)."""
        return self.runs.run

    def on_plant_status(self, msg) -> None:
        """Take a plant_status: a run it names is announced (or names the run followed)."""
        try:
            named = self.runs.on_status(msg.run_id, msg.sim_time)
        except ValueError as exc:
            self._ignore('plant_status', f'plant_status ignored: {exc}')
            return
        if named:
            self._event = f'following plant run {self.run!r}'
            self.publish_status()

    def _start_run(self, run: str, state: RobotState) -> None:
        """Start afresh on a plant run not seen before (start, reset, restart, a new plant)."""
        first = self.last_stamp is None
        if not first:
            self.get_logger().warning(
                f'plant run {run!r} (sim time {state.t:.4f} s) replaces {self.runs.old[-1]!r} '
                f'(last at {self.last_stamp:.4f} s): controller restarted, no kick')
        self.wrench_monitor.reset()
        self.sampler.hold(self._pose(state.a))         # from where the robot is: no jump
        seg = self._pending_segment or self._segment
        if seg is not None:                            # then on to the goal, from now on
            seg = self.sampler.set_segment(
                seg if first else dataclasses.replace(seg, t0=-1.0), state.t)
            self._pending_segment = None
            self.reference_t0 = seg.t0
        self.last_state = state
        self.in_watchdog = False
        self._start_fresh(blend=False)
        self._event = f'following plant run {run!r}'
        self.publish_status()

    def _reference(self, t: float):
        """Return the reference at sim time t; hold the measured pose if it cannot be had."""
        try:
            return self.sampler.sample(t)
        except ValueError as exc:
            self._problems.warn('reference', f'reference unusable, holding: {exc}')
            return self.sampler.hold(self._pose(self.last_state.a) if self.last_state
                                     else np.zeros(3))

    def _ignore(self, kind: str, text: str) -> None:
        self.invalid += 1
        self._problems.warn(kind, text)

    def _pose(self, a) -> np.ndarray:
        """Orientation of strokes a by DPK, tracking; home when there is none."""
        try:
            self._phi_monitor = kin.dpk(a, hint=self._phi_monitor,
                                        geom=self.model.robot.geometry)
        except (ValueError, TypeError):
            self._phi_monitor = None
            return np.zeros(3)
        return self._phi_monitor

    def _hold_thrust(self, a) -> np.ndarray:
        """Safe hold: the nominal gravity thrust at the last measured pose (zeros if unknown)."""
        if a is None:
            return np.zeros(3)
        try:
            return self._safe(self.model.gravity_forces(self._pose(a)))
        except ValueError:
            return np.zeros(3)

    def _safe(self, thrust) -> np.ndarray:
        """Return the thrust to send: finite (else the last one), within force_limit [N]."""
        arr = np.asarray(thrust, dtype=float)
        values = arr.tolist()
        if arr.shape != (3,) or not all(map(math.isfinite, values)):
            self._problems.warn('nan', f'non-finite thrust {thrust}: holding the last one')
            values = self.last_thrust.tolist()
        return self._saturated(values)

    def _saturated(self, thrust) -> np.ndarray:
        """Return the thrust [N] through the actuator model at the force_limit in force now."""
        return saturation_of(np.array(thrust, dtype=float),
                             float(self.params.values['force_limit']))

    def _publish_force(self, thrust, stamp_ns: int | None) -> None:
        # a limit lowered meanwhile applies to a re-sent or held thrust too
        self._pub_force.publish(command_bytes(self._saturated(thrust),
                                              command_label(stamp_ns, self.id)))

    def publish_status(self) -> None:
        """controller_status: a snapshot of what the controller is doing."""
        seg = self._segment
        self._pub_status.publish(filled(
            ControllerStatus(), controller=self.controller.name, id=self.id,
            reference_seq=self.reference_seq, reference_t0=self.reference_t0,
            goal=[] if seg is None else seg.goal,
            run_id=self.run or '', watchdog=self.in_watchdog,
            invalid_messages=self.invalid, silences=self.silences,
            contact_guard=self._guard_shown, contact_force_setpoint=self.force_setpoint,
            max_contact_force=self.params.values['max_contact_force'],
            sensor_fault=self.wrench_monitor.fault, event=self._event))
        if getattr(self, 'diagnostics', None) is not None:
            self.diagnostics.update()            # an event: /diagnostics at once if it shows

    def diagnostic_statuses(self) -> list:
        """Return the controller's concerns (spm_control.diagnostics' rules on its counters)."""
        name, p = self.get_name(), self.params.values
        age = math.inf if self.last_wall is None else time.monotonic() - self.last_wall
        slowest = max(self._slowest, key=lambda v: -1.0 if math.isnan(v) else v)
        limit, thrust = p['force_limit'], self.last_thrust
        return [
            diag.loop_timing(name, slowest, self.loop_period, self.nominal_dt),
            diag.watchdog(name, self.last_wall is not None, self.in_watchdog, self.silences,
                          p['watchdog_timeout']),
            diag.feedback(name, 'joint_states', age, p['watchdog_timeout'], self.invalid),
            diag.sensor(name, self.wrench_monitor.fault),
            diag.guard(name, self._guard_shown, p['max_contact_force'], self._guard_reason),
            diag.saturation(name, self._at_limit(thrust), thrust, limit)]

    def _at_limit(self, thrust) -> np.ndarray:
        """Return which thrusts [N] are at force_limit (to 1e-9 N: a saturated one is)."""
        return at_limit_of(np.asarray(thrust), self.params.values['force_limit'] - 1e-9)

    def _new_window(self) -> None:
        self._slowest = [math.nan, self._slowest[0]]

    def _maybe_publish_state(self, stamp_ns, t, a, ref, out, thrust, state) -> None:
        rate = self.params.values['state_rate_hz']
        if t < self._last_state_pub:
            self._last_state_pub = -math.inf
        if rate > 0 and t - self._last_state_pub < 1.0 / rate - 1e-9:
            return
        self._last_state_pub = t
        phi = out.phi if np.all(np.isfinite(out.phi)) else self._pose(a)
        cond = out.singularity if math.isfinite(out.singularity) else kin.singularity_measure(
            phi, self.model.robot.geometry)
        w = NO_WRENCH if state.wrench is None or state.sensor_fault else state.wrench
        self._pub_state.publish(controller_state_bytes(
            stamp_ns, controller=self.controller.name, a_d=ref.a, a=a,
            joint_error=ref.a - a, phi_d=ref.phi, phi=phi, task_error=ref.phi - phi,
            gravity=out.gravity, thrust_unsat=out.thrust_unsat, thrust=thrust,
            integral=out.integral, saturated=self._at_limit(thrust), singularity=cond,
            wrench=w, sensor_fault=state.sensor_fault, contact_force=out.contact_force,
            force_demand=out.force_demand, contact_force_setpoint=self.force_setpoint,
            contact_guard=out.guard, loop_period=self.loop_period,
            compute_time=self.compute_time, watchdog=self.in_watchdog,
            invalid_messages=self.invalid))

    def destroy_node(self):
        """Let the CPUs idle again (low_latency), then destroy the node."""
        if self._low_latency:
            self._low_latency.release()
        return super().destroy_node()


def main(args=None) -> int:
    """Entry point of ``ros2 run spm_control controller``."""
    return run_node(ControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
