"""Shared fixtures: DDS isolation, starting real node processes, an rclpy test node."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from spm_control.config import default_robot  # noqa: E402
from spm_control.tools.processes import ManagedProcess, ProcessSurvived  # noqa: E402

# DDS on loopback and a domain of this test session's own, before any rclpy.
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ['ROS_DOMAIN_ID'] = os.environ.get('SPM_TEST_ROS_DOMAIN_ID',
                                             str(10 + os.getpid() % 90))

EXE_DIR = ROOT / 'install' / 'spm_control' / 'lib' / 'spm_control'
#: make test / CI: the ROS parts must run - a missing rclpy or build fails, never skips
REQUIRE_ROS = os.environ.get('SPM_REQUIRE_ROS') == '1'
if REQUIRE_ROS:
    import importlib
    importlib.import_module('rclpy')     # ImportError here fails the whole run, loudly


class NodeProcess(ManagedProcess):
    """One executable of the package in its own process, stopped by PID within a bound."""

    def __init__(self, exe: str, args=(), log_dir: Path | None = None, env=None, prefix=()):
        path = EXE_DIR / exe
        if not path.exists():
            if REQUIRE_ROS:
                pytest.fail(f'{path} not built: run make setup')
            pytest.skip(f'{path} not built: run make setup')
        self.exe = exe
        env = dict(env or os.environ)
        env.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')   # logs reach the file at once
        env.setdefault('PYTHONUNBUFFERED', '1')
        super().__init__([*prefix, path, *args],
                         (log_dir or Path('/tmp')) / f'{exe}-{os.getpid()}-{time.time_ns()}.log',
                         env, exe)


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a running process [s] (0 once it is gone)."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def wait_interpreters_started(nodes, cpu: float = 0.4, timeout: float = 60.0) -> None:
    """Wait until every process has run ``cpu`` seconds of CPU: its interpreter is up and
    the node's signal handlers are in place (a fixed wall-clock delay is not: on a loaded
    machine an interpreter can take over a second of wall time to start)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end and any(n.alive() and cpu_seconds(n.proc.pid) < cpu
                                         for n in nodes):
        time.sleep(0.02)


def _node_starter(log_dir: Path):
    """Factory of :class:`NodeProcess` logging to ``log_dir``; all stopped after."""
    started: list[NodeProcess] = []

    def _start(exe, args=(), env=None, prefix=()):
        node = NodeProcess(exe, args, log_dir, env, prefix)
        started.append(node)
        return node

    yield _start
    survived = []
    for node in reversed(started):
        try:
            node.stop()
        except ProcessSurvived as exc:       # the others are stopped all the same
            survived.append(str(exc))
    assert not survived, survived


@pytest.fixture
def start_node(tmp_path):
    """Factory: ``start_node('kinematics', ['--ros-args', ...])``; all stopped at teardown."""
    yield from _node_starter(tmp_path)


@pytest.fixture(scope='class')
def class_start_node(tmp_path_factory):
    """:func:`start_node` for the nodes that the tests of one class share (stopped after the
    class: its tests run one after the other, no other test's node of that name beside)."""
    yield from _node_starter(tmp_path_factory.mktemp('nodes'))


@pytest.fixture(scope='class')
def class_nodes(class_start_node, class_ros_node):
    """``class_nodes(make)``: ``make(start_node, ros_node)`` made once for a class's tests.

    The nodes it starts are shared by the tests of the class (each test checks what changed
    since it began); ``class_nodes.ros_node`` is the rclpy node they are seen from.
    """
    made = {}

    def get(make):
        if make not in made:
            made[make] = make(class_start_node, class_ros_node)
        return made[make]
    get.ros_node = class_ros_node
    return get


@pytest.fixture
def ros_node():
    """An rclpy node in this process, with a helper to spin until a condition holds."""
    yield from _rclpy_node()


@pytest.fixture(scope='class')
def class_ros_node():
    """:func:`ros_node` for the tests of one class that share their nodes."""
    yield from _rclpy_node('test_class_client')


def _rclpy_node(name: str = 'test_client'):
    rclpy = pytest.importorskip('rclpy')
    from rclpy.executors import SingleThreadedExecutor
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f'{name}_{os.getpid()}', context=context)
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
    # every node a test added (GraphIo's, _robot_io's), with its action ends: what is left
    # holds the participant to the process's exit (docs/safety.md, "The exit after a stop")
    from spm_control.nodes.process import destroy_node
    nodes = executor.get_nodes()
    executor.shutdown()
    for n in nodes:
        destroy_node(n)
    rclpy.shutdown(context=context)


class GraphIo:
    """Test-side view of a running graph: states, commands, set points, the status topics."""

    #: the motors' thrust limit [N] (robot.yaml)
    LIMIT = default_robot().motors.force_limit

    def __init__(self, node):
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import Vector3
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray

        from spm_control import interface as itf
        from spm_control.nodes.messages import fields_of
        from spm_control.nodes.qos import message_class
        self._vector3 = Vector3
        best_effort = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node = node
        self.states, self.cmds = [], []
        self.status = {'commander_status': {}, 'controller_status': {}, 'plant_status': {}}
        node.create_subscription(JointState, 'joint_states', self.states.append, best_effort)
        node.create_subscription(Float64MultiArray, 'force_command', self.cmds.append,
                                 best_effort)
        for topic in self.status:          # typed statuses, read as their fields by name
            node.create_subscription(
                message_class(itf.topic(topic).type), topic,
                lambda m, t=topic: self.status.__setitem__(t, fields_of(m)), latched)
        #: /diagnostics: status name -> the newest DiagnosticStatus of that name
        self.diagnostics = {}
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 100)
        self.sp = node.create_publisher(Vector3, 'setpoint',
                                        QoSProfile(depth=10,
                                                   reliability=ReliabilityPolicy.RELIABLE))

    def _on_diagnostics(self, msg):
        for st in msg.status:
            self.diagnostics[st.name] = st

    def wait_diagnostic(self, name, level, timeout, what=''):
        """Spin until status ``name`` has ``level`` (an int); return it (fail after timeout)."""
        self.wait(lambda: name in self.diagnostics and
                  self.diagnostics[name].level == bytes([level]),
                  timeout, lambda: f'{name} not at level {level} within {timeout} s: '
                  f'{self.diagnostics.get(name)}; '
                  f'{(what() if callable(what) else what)[-1500:]}')
        return self.diagnostics[name]

    def send_set_point(self, phi):
        """Publish until the commander's status shows it accepted (discovery may drop one)."""
        seq = self.status['commander_status'].get('seq', 0)
        for _ in range(60):
            self.sp.publish(self._vector3(x=float(phi[0]), y=float(phi[1]), z=float(phi[2])))
            if self.node.spin_until(
                    lambda: self.status['commander_status'].get('seq', 0) > seq, 0.5):
                return
        raise AssertionError(f'the commander never accepted the set point: {self.status}')

    def plant_states(self):
        """The plant's states seen (a test's own joint_states, e.g. garbage, left out).

        The plant's carry the applied thrusts (three efforts); a test's own carry none.
        """
        return [s for s in self.states if len(s.effort) == 3]

    def a(self):
        """Latest strokes [m] the plant measured."""
        return np.array(self.plant_states()[-1].position)

    def wait(self, pred, timeout, what):
        """Spin until ``pred()``; fail with ``what`` (called if callable) after ``timeout``."""
        if not self.node.spin_until(pred, timeout):
            raise AssertionError(what() if callable(what) else what)

    def error_deg(self, phi):
        """Largest orientation error [deg] of the latest state against phi [rad]."""
        from spm_control import kinematics as kin
        return float(np.degrees(np.abs(kin.dpk(self.a(), hint=phi) - phi).max()))

    def reach(self, phi, timeout=20.0, tol_deg=0.5):
        """Wait until the robot is within ``tol_deg`` of phi [rad]."""
        self.wait(lambda: self.plant_states() and self.error_deg(phi) < tol_deg, timeout,
                  lambda: f'did not reach {np.degrees(phi)} deg within {tol_deg} deg: '
                  f'a = {list(self.states[-1].position) if self.states else None}')

    def commands_ok(self, cmds=None):
        """Every controller command seen was 3 finite thrusts within the limit."""
        from spm_control.nodes.command_label import parse_command_label
        for c in self.cmds if cmds is None else cmds:
            if not parse_command_label(c)[1]:
                continue             # not a controller's (a test's own garbage)
            f = np.array(c.data)
            assert f.shape == (3,) and np.all(np.isfinite(f)) \
                and np.abs(f).max() <= self.LIMIT, f


@pytest.fixture
def graph_io(ros_node):
    """A :class:`GraphIo` on the test's rclpy node."""
    return GraphIo(ros_node)


#: lockstep ``case_study`` runs that several files assert on (:class:`CaseStudies`)
CASE_B = ('--case', 'B', '--controller', 'C3', '--duration', '1.0')
CASE_C = ('--case', 'C', '--controller', 'C4', '--mode', 'lockstep', '--env-stiffness', '1e4')


class CaseStudies:
    """The ``case_study`` runs of a test session, each command line run once.

    Several files assert on the same run (its metrics, its bag, figures of it): the first
    test that asks runs it, the others read its directory (read-only).
    """

    def __init__(self, root: Path):
        self.root = root
        self._runs: dict[tuple, Path | BaseException] = {}

    def run(self, *args: str) -> Path:
        """Directory ``case<case>_<controller>`` of ``case_study *args`` (run once).

        A run that failed fails every test that asks for it, with its first error: it is
        never run again (that would be a retry).
        """
        if args not in self._runs:
            try:
                self._runs[args] = self.run_in(self.root / f'run{len(self._runs)}', *args)
            except BaseException as exc:
                self._runs[args] = exc
                raise
        got = self._runs[args]
        if isinstance(got, BaseException):
            pytest.fail(f'the shared run case_study {" ".join(args)} failed before: {got}')
        return got

    @staticmethod
    def digest(run: Path, wall=('wall_time', 'wall_per_sim_s', 'bag_counts',
                                'recorder_counts')) -> dict:
        """Metrics of a run but for the wall-clock ones ``wall``, and ``bag``: its digest."""
        import json
        from spm_control.tools.case_study import bag_digest
        m = json.loads((run / 'metrics.json').read_text())
        for key in wall:
            m.pop(key, None)
        m['bag'] = bag_digest(run / 'bag')
        return m

    @staticmethod
    def command(out: Path, *args: str) -> tuple[list, Path]:
        """The ``case_study`` command line of a run into ``out``, and the run's directory."""
        exe = EXE_DIR / 'case_study'
        if not exe.exists():
            (pytest.fail if REQUIRE_ROS else pytest.skip)(f'{exe} not built: make setup')
        case, controller = (args[args.index(k) + 1] for k in ('--case', '--controller'))
        return [str(exe), *args, '--out', str(out)], out / f'case{case}_{controller}'

    @classmethod
    def run_in(cls, out: Path, *args: str) -> Path:
        """A run of its own into ``out`` (not shared); returns its ``case*_*`` directory."""
        cmd, run = cls.command(out, *args)
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, (cmd, res.stdout[-2000:] + res.stderr[-2000:])
        return run


@pytest.fixture(scope='session')
def case_studies(tmp_path_factory):
    """:class:`CaseStudies` of this session (each run once, shared by the files that read it)."""
    return CaseStudies(tmp_path_factory.mktemp('case_studies'))


@pytest.fixture
def busy_machine():
    """One busy process per core beside the test (the machine under load), stopped after."""
    procs = [subprocess.Popen([sys.executable, '-c', 'while True: pass'],
                              start_new_session=True) for _ in range(os.cpu_count() or 2)]
    yield procs
    for p in procs:
        p.kill()
        p.wait(5)
