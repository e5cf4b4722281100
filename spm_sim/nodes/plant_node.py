"""spm_plant: the simulated 3-CPU SPM as a ROS node (joint_states out, force_command in)."""
from __future__ import annotations

import json
import math
import os
import time

import numpy as np
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger

from spm_control import kinematics as kin
from spm_control.config import default_robot
from spm_control.nodes.common import (JOINT_NAMES, RELIABLE_QOS, MessageError, ReasonThrottle,
                                      float_array, problem_kind, run_node, seconds_stamp)
from spm_sim.plant import SpmPlant

#: latency statistics over the last this many commands (a fixed ring buffer: no growth)
LATENCY_WINDOW = 20000
#: realtime: sensor-data QoS both ways (newest wins, cheapest at 1 kHz); lockstep: reliable,
#: so that no step is lost and the loop stays deterministic.
QOS_BY_MODE = {
    'realtime': QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT),
    'lockstep': QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
}
#: lockstep joint_states: also transient local with a deep history, so that a reader whose
#: side of the discovery completes a little after the writer's (a recorder) loses nothing
LOCKSTEP_STATE_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: wall time [s] between the start gate opening and the first lockstep state
GATE_GRACE = 0.2


def command_stamp(msg) -> int | None:
    """Stamp [ns] of the joint_states a force_command answers (layout label 'stamp:<ns>')."""
    if msg.layout.dim and msg.layout.dim[0].label.startswith('stamp:'):
        try:
            return int(msg.layout.dim[0].label[6:])
        except ValueError:
            return None
    return None


class PlantNode(Node):
    """Steps :class:`SpmPlant` on the wall clock (realtime) or once per command (lockstep)."""

    def __init__(self):
        super().__init__('spm_plant')
        robot = default_robot()
        p = self._declare_parameters(robot)
        self.mode = p['mode']
        self.dt = 1.0 / p['rate_hz']
        self.plant = SpmPlant(
            damping=p['damping'], friction=p['friction'], force_limit=p['force_limit'],
            mass_scale=p['mass_scale'], stroke_offsets=p['stroke_offsets'],
            encoder_resolution=p['encoder_resolution'], encoder_noise=p['encoder_noise'],
            seed=p['seed'], max_substep=min(1e-3, self.dt))
        self.initial = p['initial_strokes']
        self.plant.reset(self.initial)
        self.plant.step(np.zeros(3), self.dt)      # compiles the dynamics before the loop starts
        self._gate = int(p['start_after_subscribers']) if self.mode == 'lockstep' else 0
        self._gate_open = None
        self.plant.reset(self.initial)
        self.command = np.zeros(3)
        self.command_wall = -math.inf
        self.timed_out = True
        self.stats = {'steps': 0, 'fresh_steps': 0, 'commands': 0, 'refused': 0,
                      'timeouts': 0, 'resends': 0, 'published': 0, 'stale': 0,
                      'last_published_time': -1.0}
        self._latency = np.full(LATENCY_WINDOW, np.nan)      # ring buffer of the last ones
        self._latency_n = 0
        self._state_stamp_ns = -1
        self._stopped = False
        self._stop_time = p['stop_time']
        self._resend_after = p['lockstep_resend']
        self._stats_file = p['stats_file']
        self._fresh = False
        self._problems = ReasonThrottle(self.get_logger())
        self._last_clock = -math.inf
        self._pub_state = self.create_publisher(
            JointState, 'joint_states',
            LOCKSTEP_STATE_QOS if self.mode == 'lockstep' else QOS_BY_MODE[self.mode])
        self._pub_clock = self.create_publisher(ClockMsg, '/clock', 10) \
            if p['publish_clock'] else None
        self._pub_status = self.create_publisher(String, 'plant_status', RELIABLE_QOS)
        self.create_subscription(Float64MultiArray, 'force_command', self.on_force_command,
                                 QOS_BY_MODE[self.mode])
        self.create_service(Trigger, 'reset', self.on_reset)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        steady = Clock(clock_type=ClockType.STEADY_TIME)   # the plant is the clock source
        if self.mode == 'realtime':
            self._wall0 = time.monotonic()
            self._steps_at_wall0 = 0
            self.create_timer(self.dt, self.on_tick, clock=steady)
        else:
            self.create_timer(p['lockstep_resend'], self.on_resend, clock=steady)
        if p['status_rate_hz'] > 0:
            self.create_timer(1.0 / p['status_rate_hz'], self.publish_status, clock=steady)
        self._clock_period = 1.0 / p['clock_rate_hz'] if p['clock_rate_hz'] > 0 else 0.0
        self.get_logger().info(
            f'mode={self.mode} rate={1 / self.dt:.0f} Hz force_limit={self.plant.force_limit} N '
            f'damping={self.plant.damping} N s/m friction={self.plant.friction} N '
            f'command_timeout={self.command_timeout} s')
        self.publish_state()

    def _declare_parameters(self, robot):
        fr, mot = robot.friction, robot.motors

        def dec(name, value, text, lo=None, hi=None):
            desc = ParameterDescriptor(description=text, read_only=name != 'initial_strokes')
            if lo is not None:
                desc.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi)]
            self.declare_parameter(name, value, desc)
            return self.get_parameter(name).value

        p = {
            'mode': dec('mode', 'realtime', 'realtime | lockstep'),
            'rate_hz': dec('rate_hz', 1000.0, 'simulation and publication rate [Hz]', 1.0, 1e5),
            'force_limit': dec('force_limit', mot.force_limit, 'thrust saturation [N]',
                               1.0, 1e4),
            'damping': dec('damping', fr.viscous, 'viscous damping [N s/m]', 0.0, 1e5),
            'friction': dec('friction', fr.coulomb, 'Coulomb friction [N]', 0.0, 1e4),
            'command_timeout': dec('command_timeout', 0.1,
                                   'zero thrust after this long without a command [s]',
                                   1e-3, 1e3),
            'lockstep_resend': dec('lockstep_resend', 0.05,
                                   'lockstep: re-publish the state after this long [s]',
                                   1e-3, 10.0),
            'clock_rate_hz': dec('clock_rate_hz', 100.0, '/clock rate [Hz of sim time]',
                                 0.0, 1e5),
            'publish_clock': dec('publish_clock', True, 'publish /clock'),
            'status_rate_hz': dec('status_rate_hz', 1.0, 'plant_status rate [Hz]', 0.0, 100.0),
            'initial_strokes': dec('initial_strokes', [robot.geometry.c] * 3,
                                   'start and reset strokes [m]; settable: the pose the '
                                   'reset service returns to'),
            'mass_scale': dec('mass_scale', 1.0, 'true masses / nominal', 0.1, 10.0),
            'stroke_offsets': dec('stroke_offsets', [0.0, 0.0, 0.0],
                                  'encoder calibration offsets [m]'),
            'encoder_resolution': dec('encoder_resolution', 0.0, 'encoder quantum [m]',
                                      0.0, 0.01),
            'encoder_noise': dec('encoder_noise', 0.0, 'encoder noise std [m]', 0.0, 0.01),
            'seed': dec('seed', 0, 'encoder noise seed'),
            'stats_file': dec('stats_file', '', 'write the final counters (JSON) here at exit'),
            'stop_time': dec('stop_time', 0.0, 'stop stepping at this sim time [s]; 0 = never',
                             0.0, 1e9),
            'start_after_subscribers': dec(
                'start_after_subscribers', 0,
                'lockstep: publish the first state only once joint_states has this many '
                'subscribers (so that a recorder misses nothing)'),
        }
        if p['mode'] not in QOS_BY_MODE:
            raise ValueError(f"mode must be 'realtime' or 'lockstep', got {p['mode']!r}")
        self.command_timeout = p['command_timeout']
        return p

    # ------------------------------------------------------------------ callbacks
    def on_force_command(self, msg: Float64MultiArray) -> None:
        try:
            cmd = float_array(msg, 3)
        except MessageError as exc:
            self.stats['refused'] += 1
            self._problems.warn(problem_kind(exc),
                                f'force_command refused, keeping the last good one: {exc}')
            return
        stamp = command_stamp(msg)
        if self.mode == 'lockstep' and stamp is not None and stamp != self._state_stamp_ns:
            self.stats['stale'] += 1           # answers an older or a re-sent state: no step
            return
        self.command = cmd
        self.command_wall = time.monotonic()
        self.stats['commands'] += 1
        self._fresh = True
        if self.timed_out:
            self.timed_out = False
            self.get_logger().info('force_command received: thrust on')
        if stamp is not None and self.mode == 'realtime':
            lat = (self.plant.time - stamp * 1e-9) * 1e3
            if 0.0 <= lat < 1e4:
                self._latency[self._latency_n % LATENCY_WINDOW] = lat
                self._latency_n += 1
        if self.mode == 'lockstep':
            self._advance(1)
            if not self._stopped:
                self.publish_state()

    def on_tick(self) -> None:
        target = int((time.monotonic() - self._wall0) / self.dt) + self._steps_at_wall0
        n = target - self.stats['steps']
        if n <= 0:
            return
        if n > 20:      # far behind (the machine stalled): drop the backlog, stay real time
            self._steps_at_wall0 += n - 1
            n = 1
        self._check_timeout()
        self._advance(n)
        if not self._stopped:
            self.publish_state()

    def on_resend(self) -> None:
        if self._stopped:
            return
        if self._gate or \
                time.monotonic() - self.command_wall > self._resend_after:
            self.stats['resends'] += 1
            self.publish_state()

    def on_set_parameters(self, params) -> SetParametersResult:
        for p in params:
            if p.name == 'initial_strokes':
                try:
                    pose = kin.check_strokes(list(p.value))
                    kin.dpk(pose)
                except (ValueError, TypeError) as exc:
                    return SetParametersResult(successful=False,
                                               reason=f'initial_strokes refused: {exc}')
                self.initial = pose.tolist()
        return SetParametersResult(successful=True)

    def on_reset(self, request, response):
        try:
            self.plant.reset(self.initial)
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            return response
        self.command = np.zeros(3)
        self._last_clock = -math.inf
        self._stopped = False
        if self.mode == 'realtime':
            self._wall0 = time.monotonic()
            self._steps_at_wall0 = self.stats['steps']
        self.get_logger().info(f'reset to strokes {list(self.initial)} m, sim time 0')
        self.publish_state()
        response.success, response.message = True, f'reset to {list(self.initial)} m'
        return response

    # ------------------------------------------------------------------ helpers
    def _check_timeout(self) -> None:
        if not self.timed_out and time.monotonic() - self.command_wall > self.command_timeout:
            self.timed_out = True
            self.stats['timeouts'] += 1
            self.command = np.zeros(3)
            self.get_logger().warning(f'no force_command for {self.command_timeout} s: '
                                      'zero thrust until commands return')

    def _advance(self, n: int) -> None:
        stop = self._stop_time
        for _ in range(n):
            if stop > 0.0 and self.plant.time >= stop - 1e-9:
                if not self._stopped:
                    self._stopped = True
                    self.get_logger().info(f'stop_time {stop} s reached: the plant is frozen')
                return
            self.plant.step(self.command, self.dt)
            self.stats['steps'] += 1
            if self._fresh:
                self.stats['fresh_steps'] += 1
                self._fresh = False

    def publish_state(self) -> None:
        if self._gate:
            if self._pub_state.get_subscription_count() < self._gate:
                self._gate_open = None
                return
            if self._gate_open is None:
                self._gate_open = time.monotonic()
            if time.monotonic() - self._gate_open < GATE_GRACE:
                return                # let the readers' side of the discovery complete
            self.get_logger().info(f'{self._gate} subscriber(s) on joint_states: starting')
            self._gate = 0
        a, v = self.plant.measured()
        msg = JointState()
        sec, nsec = seconds_stamp(self.plant.time)
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
        self._state_stamp_ns = sec * 1_000_000_000 + nsec
        msg.name = list(JOINT_NAMES)
        msg.position = a.tolist()
        msg.velocity = v.tolist()
        msg.effort = self.plant.applied_force.tolist()
        self._pub_state.publish(msg)
        self.stats['published'] += 1
        self.stats['last_published_time'] = self.plant.time
        if self._pub_clock is not None and (
                self.plant.time - self._last_clock >= self._clock_period - 1e-9
                or self.plant.time < self._last_clock):
            self._last_clock = self.plant.time
            clock = ClockMsg()
            clock.clock = msg.header.stamp
            self._pub_clock.publish(clock)

    def status(self) -> dict:
        """Counters since start; latency percentiles of the last LATENCY_WINDOW commands."""
        out = dict(self.stats)
        out['sim_time'] = self.plant.time
        out['missed_fraction'] = 1.0 - out['fresh_steps'] / max(out['steps'], 1)
        if self._latency_n:
            lat = self._latency[:min(self._latency_n, LATENCY_WINDOW)]
            out['latency_ms_p50'] = float(np.percentile(lat, 50))
            out['latency_ms_p99'] = float(np.percentile(lat, 99))
            out['latency_window'] = int(lat.size)
        return out

    def publish_status(self) -> None:
        self._pub_status.publish(String(data=json.dumps(self.status())))

    def destroy_node(self):
        """Write the final counters to ``stats_file`` (if set), then destroy the node."""
        if self._stats_file:
            tmp = f'{self._stats_file}.tmp'
            with open(tmp, 'w', encoding='utf-8') as f:
                json.dump(self.status(), f)
            os.replace(tmp, self._stats_file)
        return super().destroy_node()


def main(args=None) -> None:
    """Entry point of ``ros2 run spm_control plant``."""
    run_node(PlantNode, args)


if __name__ == '__main__':
    main()
