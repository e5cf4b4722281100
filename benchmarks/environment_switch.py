"""How long the plant's loop stalls when the environment is switched live (docs/results.md).

``python benchmarks/environment_switch.py [--runs 3]`` starts ``plant`` (realtime, 1 kHz, in
its own process), waits for its states, then does what ``ros2 param set /spm_plant
environment plane`` does (a SetParameters call) and prints one JSON object per run: the
call's wall time [s], the longest gap between two states received around it [s], and the
median gap before it [s].  Needs the set-up (``make setup``) and the project's ROS
environment (``source scripts/env.sh``, a ROS_DOMAIN_ID of your own).
"""
import argparse
import json
import os
import sys
import time

import numpy as np

from _common import EXE, node_group


def one_run(node, executor) -> dict:
    """Start a plant, switch it to the plane once it runs; return the timings."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    arrivals = []
    sub = node.create_subscription(JointState, 'joint_states',
                                   lambda m: arrivals.append(time.monotonic()),
                                   QoSProfile(depth=1000,
                                              reliability=ReliabilityPolicy.BEST_EFFORT))
    client = node.create_client(SetParameters, 'spm_plant/set_parameters')
    group = node_group()
    group.start([EXE / 'plant'], name='plant')
    try:
        end = time.monotonic() + 60.0
        while len(arrivals) < 2000 and time.monotonic() < end:     # 2 s of the loop
            executor.spin_once(timeout_sec=0.05)
        if len(arrivals) < 2000 or not client.wait_for_service(timeout_sec=10.0):
            raise RuntimeError('the plant did not start')
        before = np.diff(arrivals[-1000:])
        t0 = time.monotonic()
        future = client.call_async(SetParameters.Request(
            parameters=[Parameter('environment', value='plane').to_parameter_msg()]))
        while not future.done() and time.monotonic() < t0 + 60.0:
            executor.spin_once(timeout_sec=0.01)
        call = time.monotonic() - t0
        if not future.done() or not future.result().results[0].successful:
            raise RuntimeError(f'environment plane refused: {future.result()}')
        stop = time.monotonic() + 2.0
        while time.monotonic() < stop:
            executor.spin_once(timeout_sec=0.01)
        around = np.array([a for a in arrivals if t0 - 0.5 <= a <= t0 + 2.0])
        return {'set_parameters_s': round(call, 3),
                'longest_gap_s': round(float(np.diff(around).max()), 4),
                'median_gap_before_s': round(float(np.median(before)), 5)}
    finally:
        group.stop(timeout=10.0)
        node.destroy_subscription(sub)
        node.destroy_client(client)


def main(argv=None) -> int:
    """Run the switch ``--runs`` times, one JSON line each."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--runs', type=int, default=3)
    ns = ap.parse_args(argv)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    rclpy.init()
    node = rclpy.create_node(f'environment_switch_{os.getpid()}')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        for _ in range(ns.runs):
            print(json.dumps(one_run(node, executor)), flush=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
