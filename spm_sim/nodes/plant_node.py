"""spm_plant: the simulated 3-CPU SPM as a ROS node (joint_states out, force_command in).

The tool's F/T sensor is published with every state (``tool_wrench``, frame ``spm_tool``);
the environment the tool touches (``environment``, ``plane_*``, ``env_*``, ``sensor_*``
parameters) is validated by ``spm_sim.contact`` when set and used from the next step on.
``sensor_fault`` (settable live) breaks the sensor for fault injection: ``silent`` publishes
no reading, ``frozen`` repeats the last reading with new stamps.

Brakes: engaged from start until the first valid command, and again when the controller
goes silent for ``command_timeout`` (``on_command_loss: brake``; ``free`` lets the robot fall).
One controller drives: commands of a second one are refused until the first has been silent
for ``command_timeout``.  Every start and every reset is a new run at sim time 0, named in
the latched ``plant_status.run_id``, published before the run's first state
(:mod:`spm_control.runs` says how a reader places it); joint_states' ``header.frame_id`` is
empty.
"""
from __future__ import annotations

import json
import math
import os
import secrets
import time

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from spm_interfaces.msg import PlantStatus
from std_srvs.srv import Trigger

from spm_control import diagnostics as diag
from spm_control.config import robot_from_file
from spm_control import frames, kinematics as kin
from spm_control.controllers import at_limit_of
from spm_control.nodes.qos import publisher, subscription
from spm_control.runs import stamp_ns
from spm_control.nodes.diagnostics import Diagnostics
from spm_control.nodes.latency import LowLatency
from spm_control.nodes.messages import (MessageError, filled, joint_state_bytes,
                                        read_command, wrench_stamped_bytes)
from spm_control.nodes.parameter_binding import NodeParameters
from spm_control.nodes.process import run_node
from spm_control.nodes.throttle import ReasonThrottle, problem_kind
from spm_sim.contact import Environment, ForceSensor
from spm_sim.plant import SpmPlant

#: latency statistics over the last this many commands (a fixed ring buffer: no growth)
LATENCY_WINDOW = 20000
#: the last this many published states are remembered (stamp, wall time) for the latency
SENT_WINDOW = 16
#: wall time [s] between the start gate opening and the first lockstep state
GATE_GRACE = 0.2
#: a realtime plant this far behind the wall clock [steps] drops the backlog (a stall)
MAX_CATCH_UP = 20
#: frame of tool_wrench: the F/T sensor at the tool flange, axes fixed to the platform
TOOL_FRAME = 'spm_tool'
#: the parameters of the environment and of the sensor
ENVIRONMENT_PARAMETERS = ('environment', 'plane_point', 'plane_normal', 'env_stiffness',
                          'env_damping', 'env_exponent', 'env_model', 'env_friction',
                          'env_slip_velocity')
SENSOR_PARAMETERS = ('sensor_noise', 'sensor_bias')


def environment_of(values: dict) -> Environment:
    """Return the (unvalidated) Environment that the plant parameters ``values`` describe."""
    return Environment.from_config(
        kind=values['environment'], point=tuple(values['plane_point']),
        normal=tuple(values['plane_normal']), stiffness=values['env_stiffness'],
        damping=values['env_damping'], exponent=values['env_exponent'],
        model=values['env_model'], friction=values['env_friction'],
        slip_velocity=values['env_slip_velocity'])


def sensor_of(values: dict) -> ForceSensor:
    """Return the (unvalidated) ForceSensor of the plant parameters ``values``."""
    return ForceSensor(noise=tuple(values['sensor_noise']), bias=tuple(values['sensor_bias']))


class PlantNode(Node):
    """Steps :class:`SpmPlant` on the wall clock (realtime) or once per command (lockstep)."""

    def __init__(self):
        super().__init__('spm_plant')
        if self.get_parameter('use_sim_time').value:      # e.g. composed with sim-time nodes
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])
            self.get_logger().info('use_sim_time ignored: the plant is the clock source')
        self.params = NodeParameters(self, 'spm_plant', check=self._check,
                                     apply=self._on_parameters)
        p = self.params.values
        self.mode = p['mode']
        #: tool_wrench's frame, after frame_prefix (two robots in one TF tree)
        self._tool_frame = frames.check_frame_prefix(p['frame_prefix']) + TOOL_FRAME
        # realtime only: a lockstep plant never waits, polling idle CPUs would buy nothing
        self._low_latency = LowLatency(self.get_logger()) \
            if p['low_latency'] and self.mode == 'realtime' else None
        self.dt = 1.0 / p['rate_hz']
        self.plant = SpmPlant(
            robot_from_file(p['robot_file']),
            damping=p['damping'], friction=p['friction'], force_limit=p['force_limit'],
            mass_scale=p['mass_scale'], stroke_offsets=p['stroke_offsets'],
            encoder_resolution=p['encoder_resolution'], encoder_noise=p['encoder_noise'],
            seed=p['seed'], max_substep=min(1e-3, self.dt), environment=environment_of(p),
            sensor=sensor_of(p))
        self.plant.reset(p['initial_strokes'])
        self.plant.step(np.zeros(3), self.dt)      # compiles the dynamics before the loop starts
        self.plant.warm_contact()       # and the contact's: a plane set live never stalls it
        self.stats = {'steps': 0, 'fresh_steps': 0, 'commands': 0, 'refused': 0,
                      'refused_foreign': 0, 'timeouts': 0, 'resends': 0, 'published': 0,
                      'stale': 0, 'handovers': 0, 'resets': 0, 'braked_steps': 0,
                      'last_published_time': -1.0}
        self._latency = np.full(LATENCY_WINDOW, np.nan)      # ring buffer of the last ones
        self._latency_n = 0
        self._sent_stamp = np.full(SENT_WINDOW, -1, dtype=np.int64)   # the last states sent
        self._sent_wall = np.zeros(SENT_WINDOW)                       # and when [s]
        self._gate_count = p['start_after_subscribers']  # readers to wait for before t = 0
        self._gate = bool(self._gate_count) or p['hold_start']   # the start gate is closed
        self._gate_open = None
        self._problems = ReasonThrottle(self.get_logger())
        self._boot = secrets.token_hex(4)            # this process; a reset adds a counter
        self._new_run(p['initial_strokes'])
        self.owner = None                            # id of the controller in charge
        self.owner_wall = -math.inf                  # its last valid command [s, monotonic]
        self._foreign: dict[str, float] = {}         # refused controllers: id -> last seen
        lockstep = self.mode == 'lockstep'
        self._pub_state = publisher(self, 'joint_states', lockstep=lockstep)
        self._pub_clock = publisher(self, '/clock', lockstep=lockstep) \
            if p['publish_clock'] else None
        self._pub_status = publisher(self, 'plant_status')
        self._pub_wrench = publisher(self, 'tool_wrench', lockstep=lockstep)
        self._frozen_wrench = None                   # sensor_fault frozen: the reading kept
        self._peak_force = 0.0                       # largest |F|^2 on the tip since a status
        # the 1 kHz topics go as bytes (spm_control.nodes.wire): rclpy's conversion of a
        # message to and from Python costs more than the DDS write itself
        # force_command as read: realtime, the newest wins; lockstep: reliable, so that no
        # step is lost and the loop stays deterministic (the row's reader profiles)
        subscription(self, 'force_command', self.on_force_command, lockstep=lockstep, raw=True)
        self.create_service(Trigger, 'reset', self.on_reset)
        steady = Clock(clock_type=ClockType.STEADY_TIME)   # the plant is the clock source
        self._wall0 = time.monotonic()
        self._steps_at_wall0 = 0
        if self.mode == 'lockstep' or self._gate:
            self.create_timer(p['lockstep_resend'], self.on_resend, clock=steady)
        if p['status_rate_hz'] > 0:
            self.create_timer(1.0 / p['status_rate_hz'], self.publish_status, clock=steady)
        self._clock_period = 1.0 / p['clock_rate_hz'] if p['clock_rate_hz'] > 0 else 0.0
        self.get_logger().info(
            f'mode={self.mode} rate={1 / self.dt:.0f} Hz force_limit={self.plant.force_limit} N '
            f'damping={self.plant.damping} N s/m friction={self.plant.friction} N '
            f"command_timeout={p['command_timeout']} s on_command_loss={p['on_command_loss']} "
            f'environment={self._environment_text()}; '
            'brakes on until the first command')
        self._window = (0, 0, 0)                 # steps, fresh, braked at the last report
        self._missed_window = math.nan           # the missed share over the last report's
        self.diagnostics = Diagnostics(self, self.diagnostic_statuses, self._new_window)
        self.publish_status()                    # the run's name before its first state
        self.publish_state()

    # ------------------------------------------------------------------ parameters
    @staticmethod
    def _check(cand: dict) -> str:
        try:
            kin.dpk(kin.check_strokes(cand['initial_strokes']))
        except ValueError as exc:
            return f'initial_strokes {cand["initial_strokes"]} m refused: {exc}'
        try:
            environment_of(cand).validate()
            sensor_of(cand).validate()
        except ValueError as exc:
            return f'environment refused: {exc}'
        return ''

    def _on_parameters(self, names) -> None:
        p = self.params.values
        if any(n in ENVIRONMENT_PARAMETERS for n in names):
            self.plant.set_environment(environment_of(p))     # from the next step on
        if any(n in SENSOR_PARAMETERS for n in names):
            self.plant.set_sensor(sensor_of(p))
        if 'sensor_fault' in names:
            self._frozen_wrench = None             # frozen from the next reading on
            self.get_logger().warning(f"sensor_fault {p['sensor_fault']}: tool_wrench " + {
                'none': 'as measured', 'silent': 'not published',
                'frozen': 'the next reading repeated with new stamps'}[p['sensor_fault']])
        stop = p['stop_time']
        if 'stop_time' in names and self._stopped and (
                stop == 0.0 or self.plant.time < stop - 1e-9):
            self._stopped = False                  # frozen: go on from where it stands
            self._wall0, self._steps_at_wall0 = time.monotonic(), self.stats['steps']
            self.get_logger().info(f'stop_time {stop} s: the plant goes on from '
                                   f'{self.plant.time:.4f} s')
            self.publish_state()                   # the frozen state again: answered, stepped
        self.get_logger().info('parameters applied: ' + ', '.join(
            f'{n}={p[n]}' for n in names))

    def _environment_text(self) -> str:
        env = self.plant.environment
        if not env.active:
            return 'none'
        return (f'plane through {list(env.point)} m, normal {list(env.normal)}, '
                f'k={env.stiffness:g} N/m^{env.exponent:g}, {env.model} '
                f'lambda={env.damping:g}, mu={env.friction:g}')

    # ------------------------------------------------------------------ runs and brakes
    def _new_run(self, strokes) -> None:
        """Put the robot at rest at ``strokes``, brakes on, sim time 0, under a new run id."""
        self.plant.reset(strokes)
        self.run_id = f'{self._boot}.{self.stats["resets"]}'
        self.brake = True
        self._timed_out = False
        self.command = np.zeros(3)
        self._fresh = False
        self._stopped = False
        self._last_clock = -math.inf
        self._state_stamp_ns = -1
        self._sent_stamp[:] = -1
        self._ahead = 0                  # realtime: 1 when the next step is taken, unpublished

    def _lost(self) -> bool:
        return time.monotonic() - self.owner_wall > self.params.values['command_timeout']

    def _check_timeout(self) -> None:
        if self.owner is None or self.brake or self._timed_out or not self._lost():
            return
        self._timed_out = True
        self.stats['timeouts'] += 1
        self.command = np.zeros(3)
        silent = self.params.values['command_timeout']
        if self.params.values['on_command_loss'] == 'brake':
            self.brake = True
            what = 'brakes on: the strokes held at rest until commands return'
        else:
            what = 'zero thrust (on_command_loss: free)'
        self.get_logger().warning(f'no force_command from {self.owner!r} for {silent} s: {what}')

    def _accept_sender(self, sender: str) -> bool:
        """One controller drives: the owner, or a newcomer once the owner has gone silent."""
        now = time.monotonic()
        if sender == self.owner:
            return True
        if self.owner is not None and not self._lost():
            self.stats['refused_foreign'] += 1
            if sender not in self._foreign:
                self.get_logger().error(
                    f'force_command from a second controller {sender!r} refused: '
                    f'{self.owner!r} drives the plant (handover only after it is silent for '
                    f"{self.params.values['command_timeout']} s)")
            self._foreign[sender] = now
            return False
        if self.owner is not None:
            self.stats['handovers'] += 1
            self.get_logger().warning(f'controller {self.owner!r} silent: {sender!r} takes over')
        else:
            self.get_logger().info(f'controller {sender!r} drives the plant')
        self._foreign.pop(sender, None)
        self.owner = sender
        return True

    # ------------------------------------------------------------------ callbacks
    def on_force_command(self, data: bytes) -> None:
        """Take a serialised Float64MultiArray (the subscription is raw): the thrust [N]."""
        try:
            cmd, stamp, sender = read_command(data)
        except MessageError as exc:
            self.stats['refused'] += 1
            self._problems.warn(problem_kind(exc),
                                f'force_command refused, keeping the last good one: {exc}')
            return
        slot = -1
        if stamp is not None:
            sent = self._sent_stamp.tolist()
            if stamp not in sent:
                self.stats['stale'] += 1     # answers a state of an earlier run, or a lost one
                return
            slot = sent.index(stamp)
        if self.mode == 'lockstep' and (stamp != self._state_stamp_ns
                                        if stamp is not None else sender != ''):
            self.stats['stale'] += 1     # answers an older state, or a hold: no step
            return
        if stamp is None and sender and (self.brake or sender != self.owner):
            self.stats['stale'] += 1     # a controller's hold answers no state of this run:
            return                       # it neither releases the brakes nor takes over
        if not self._accept_sender(sender):
            return
        self.owner_wall = time.monotonic()
        self._timed_out = False
        self.command = self.plant.saturate(cmd)
        self.stats['commands'] += 1
        self._fresh = True
        if self.brake:
            self.brake = False
            self.get_logger().info(f'force_command from {sender!r}: brakes released')
        if slot >= 0:
            self._record_latency(slot)
        if self.mode == 'lockstep':
            self._advance(1)
            if not self._stopped:
                self.publish_state()
        elif stamp == self._state_stamp_ns and not self._ahead and not self._gate:
            # realtime: the answer to the state just published - take the step now, publish
            # it at its instant (the deadline then only publishes: less to do on time)
            taken = self.stats['steps']
            self._advance(1)
            self._ahead = self.stats['steps'] - taken

    def next_deadline(self) -> float | None:
        """Realtime: wall time [s, monotonic] of the next state (run_node waits until then)."""
        if self.mode != 'realtime' or (self._stopped and not self._ahead) or self._gate:
            return None
        done = self.stats['steps'] - self._ahead          # steps published
        return self._wall0 + (done - self._steps_at_wall0 + 1) * self.dt

    def on_deadline(self) -> None:
        """Realtime: the step's instant has come; catch up at most MAX_CATCH_UP steps."""
        target = int((time.monotonic() - self._wall0) / self.dt) + self._steps_at_wall0
        n = target - (self.stats['steps'] - self._ahead)
        if n > MAX_CATCH_UP:      # far behind (the machine stalled): drop the backlog
            self._steps_at_wall0 -= n - 1
            n = 1
        if self._ahead:           # the step was taken when its command came
            self._ahead = 0
            n -= 1
        else:
            n = max(n, 1)
            self._check_timeout()
        self._advance(n)
        if not self._stopped or n == 0:
            self.publish_state()

    def on_resend(self) -> None:
        if self._stopped or (self.mode == 'realtime' and not self._gate):
            return
        if self._gate or time.monotonic() - self.owner_wall > \
                self.params.values['lockstep_resend']:
            self.stats['resends'] += 1
            self.publish_state()

    def on_reset(self, request, response):
        try:
            strokes = self.params.values['initial_strokes']
            self.stats['resets'] += 1
            self._new_run(strokes)
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            return response
        self._wall0 = time.monotonic()
        self._steps_at_wall0 = self.stats['steps']
        self.get_logger().info(f'reset to strokes {strokes} m, sim time 0, run {self.run_id}, '
                               'brakes on until the next command')
        self.publish_status()                    # the run's name before its first state
        self.publish_state()
        response.success, response.message = True, f'reset to {strokes} m, run {self.run_id}'
        return response

    # ------------------------------------------------------------------ helpers
    def _record_latency(self, slot: int) -> None:
        """Wall time from publishing the state in ``slot`` to receiving its command [ms]."""
        lat = (time.monotonic() - self._sent_wall[slot]) * 1e3
        self._latency[self._latency_n % LATENCY_WINDOW] = lat
        self._latency_n += 1

    def _advance(self, n: int) -> None:
        stop = self.params.values['stop_time']
        for _ in range(n):
            if stop > 0.0 and self.plant.time >= stop - 1e-9:
                if not self._stopped:
                    self._stopped = True
                    self.get_logger().info(f'stop_time {stop} s reached: the plant is frozen')
                return
            if self.brake:
                self.plant.hold(self.dt)
                self.stats['braked_steps'] += 1
            else:
                self.plant.step(self.command, self.dt)
            if self.plant.in_contact:             # the largest force between two statuses
                f = self.plant.contact_force
                self._peak_force = max(self._peak_force, float(f @ f))
            self.stats['steps'] += 1
            if self._fresh:
                self.stats['fresh_steps'] += 1
                self._fresh = False

    def _gate_closed(self) -> bool:
        """Lockstep start gate: every reader matched, then a grace for their side."""
        pubs = [p for p in (self._pub_clock, self._pub_status) if p is not None]
        if self.params.values['hold_start'] or \
                self._pub_state.get_subscription_count() < self._gate_count or \
                any(p.get_subscription_count() < 1 for p in pubs):
            self._gate_open = None
            return True
        if self._gate_open is None:
            self._gate_open = time.monotonic()
        if time.monotonic() - self._gate_open < GATE_GRACE:
            return True
        self.get_logger().info(f'{self._gate_count} subscriber(s) on joint_states, not held: '
                               'starting')
        self._gate = False
        self._wall0 = time.monotonic()            # realtime: the wall clock starts now
        self._steps_at_wall0 = self.stats['steps']
        return False

    def publish_state(self) -> None:
        if self._gate and self._gate_closed():
            return
        a, v = self.plant.measured()
        self._state_stamp_ns = stamp = stamp_ns(self.plant.time)
        # the sensor's reading first: a controller that reads both has it when the state comes
        fault = self.params.values['sensor_fault']
        if fault != 'frozen' or self._frozen_wrench is None:
            force, torque = self.plant.tool_wrench()
            self._frozen_wrench = (force.tolist(), torque.tolist()) if fault == 'frozen' \
                else None
        if fault != 'silent':                      # fault injection (sensor_fault)
            force, torque = self._frozen_wrench or (force.tolist(), torque.tolist())
            self._pub_wrench.publish(wrench_stamped_bytes(stamp, self._tool_frame, force, torque))
        self._pub_state.publish(joint_state_bytes(stamp, '', a.tolist(),
                                                  v.tolist(), self.plant.applied_force.tolist()))
        slot = self.stats['published'] % SENT_WINDOW
        self._sent_stamp[slot], self._sent_wall[slot] = self._state_stamp_ns, time.monotonic()
        self.stats['published'] += 1
        self.stats['last_published_time'] = self.plant.time
        stop = self.params.values['stop_time']
        if self._pub_clock is not None and (
                self.plant.time - self._last_clock >= self._clock_period - 1e-9
                or 0.0 < stop <= self.plant.time + 1e-9):       # the last one, always
            self._last_clock = self.plant.time
            clock = ClockMsg()
            clock.clock.sec, clock.clock.nanosec = divmod(stamp, 1_000_000_000)
            self._pub_clock.publish(clock)

    def status(self) -> dict:
        """Counters since start; latency percentiles of the last LATENCY_WINDOW commands."""
        out = dict(self.stats)
        out.update(sim_time=self.plant.time, brake=self.brake, run=self.run_id,
                   mode=self.mode, owner=self.owner,
                   refused_controllers=sorted(self._foreign),
                   environment=self.plant.environment.kind,
                   plane_point=list(self.plant.environment.point),
                   plane_normal=list(self.plant.environment.normal),
                   contact_force=self.plant.contact_force.tolist(),
                   contact_depth=self.plant.contact_depth, in_contact=self.plant.in_contact,
                   sensor_fault=self.params.values['sensor_fault'],
                   contact_force_peak=math.sqrt(self._peak_force),
                   missed_fraction=1.0 - out['fresh_steps'] / max(
                       out['steps'] - out['braked_steps'], 1))
        if self._latency_n:
            lat = self._latency[:min(self._latency_n, LATENCY_WINDOW)]
            out['latency_ms_p50'] = float(np.percentile(lat, 50))
            out['latency_ms_p99'] = float(np.percentile(lat, 99))
            out['latency_window'] = int(lat.size)
        return out

    def publish_status(self) -> None:
        now = time.monotonic()
        self._foreign = {k: t for k, t in self._foreign.items()
                         if now - t < 10 * self.params.values['command_timeout']}
        st = self.status()
        st['run_id'] = st.pop('run')
        st['owner'] = st['owner'] or ''
        for key in ('latency_ms_p50', 'latency_ms_p99'):
            st.setdefault(key, math.nan)                    # no command yet
        self._pub_status.publish(filled(PlantStatus(), **st))
        self._peak_force = 0.0
        self.diagnostics.update()

    def diagnostic_statuses(self) -> list:
        """Return the plant's concerns (spm_control.diagnostics' rules on its counters)."""
        name, p, st = self.get_name(), self.params.values, self.stats
        age = math.inf if self.owner is None else time.monotonic() - self.owner_wall
        applied, limit = self.plant.applied_force, self.plant.force_limit
        return [
            diag.commands(name, st['steps'], st['fresh_steps'], st['braked_steps'],
                          self._missed_window),
            diag.feedback(name, 'force_command', age, p['command_timeout']),
            diag.sensor(name, '', p['sensor_fault']),
            diag.brakes(name, self.brake, self._timed_out, st['timeouts']),
            diag.saturation(name, at_limit_of(applied, limit - 1e-9), applied, limit)]

    def _new_window(self) -> None:
        """Take the missed share of the steps since the last report (NaN: none unbraked)."""
        st = self.stats
        now = (st['steps'], st['fresh_steps'], st['braked_steps'])
        steps, fresh, braked = (n - o for n, o in zip(now, self._window))
        self._window = now
        self._missed_window = 1.0 - fresh / (steps - braked) if steps > braked else math.nan

    def destroy_node(self):
        """Write the final counters to ``stats_file`` (if set), then destroy the node."""
        if self._low_latency:
            self._low_latency.release()
        path = self.params.values['stats_file']
        if path:
            tmp = f'{path}.tmp'
            with open(tmp, 'w', encoding='utf-8') as f:
                json.dump(self.status(), f)
            os.replace(tmp, path)
        return super().destroy_node()


def main(args=None) -> int:
    """Entry point of ``ros2 run spm_control plant``."""
    return run_node(PlantNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
