"""Shared fixtures: DDS isolation, starting real node processes, an rclpy test node."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

# DDS on loopback and a domain of this test session's own (FACTS.md 3), before any rclpy.
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ['ROS_DOMAIN_ID'] = os.environ.get('SPM_TEST_ROS_DOMAIN_ID',
                                             str(10 + os.getpid() % 90))

EXE_DIR = ROOT / 'install' / 'spm_control' / 'lib' / 'spm_control'
#: make test / CI: the ROS parts must run - a missing rclpy or build fails, never skips
REQUIRE_ROS = os.environ.get('SPM_REQUIRE_ROS') == '1'
if REQUIRE_ROS:
    import importlib
    importlib.import_module('rclpy')     # ImportError here fails the whole run, loudly


class NodeProcess:
    """One executable of the package in its own process, stopped by PID within a bound."""

    def __init__(self, exe: str, args=(), log_dir: Path | None = None, env=None):
        path = EXE_DIR / exe
        if not path.exists():
            if REQUIRE_ROS:
                pytest.fail(f'{path} not built: run make setup')
            pytest.skip(f'{path} not built: run make setup')
        self.exe = exe
        self.log_path = (log_dir or Path('/tmp')) / f'{exe}-{os.getpid()}-{time.time_ns()}.log'
        self._log = open(self.log_path, 'wb')
        env = dict(env or os.environ)
        env.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')   # logs reach the file at once
        env.setdefault('PYTHONUNBUFFERED', '1')
        self.proc = subprocess.Popen([str(path), *args], stdout=self._log,
                                     stderr=subprocess.STDOUT, env=env, start_new_session=True)

    def alive(self) -> bool:
        """True while the process runs."""
        return self.proc.poll() is None

    def log(self) -> str:
        """Everything the process printed so far."""
        self._log.flush()
        return self.log_path.read_text(errors='replace')

    def stop(self, timeout: float = 5.0) -> int:
        """SIGINT, then SIGTERM, then SIGKILL, each bounded; returns the exit code."""
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0),
                          (signal.SIGKILL, 2.0)):
            if self.proc.poll() is not None:
                break
            try:
                self.proc.send_signal(sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(wait)
            except subprocess.TimeoutExpired:
                continue
        self._log.close()
        return self.proc.returncode


@pytest.fixture
def start_node(tmp_path):
    """Factory: ``start_node('kinematics', ['--ros-args', ...])``; all stopped at teardown."""
    started: list[NodeProcess] = []

    def _start(exe, args=(), env=None):
        node = NodeProcess(exe, args, tmp_path, env)
        started.append(node)
        return node

    yield _start
    for node in reversed(started):
        node.stop()


@pytest.fixture
def ros_node():
    """An rclpy node in this process, with a helper to spin until a condition holds."""
    rclpy = pytest.importorskip('rclpy')
    from rclpy.executors import SingleThreadedExecutor
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f'test_client_{os.getpid()}', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def spin_until(predicate, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
            if predicate():
                return True
        return bool(predicate())

    node.spin_until = spin_until
    yield node
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)
