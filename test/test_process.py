"""The process loop (spm_control.nodes.process) and the message codecs at its edge."""
import re
import struct
import subprocess
import sys
from pathlib import Path

import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from spm_control.nodes import signals  # noqa: E402
from spm_control.nodes.messages import MessageError, raw_stamp_ns  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

#: a node whose start-up is refused, then a teardown that never ends (rclpy's shutdown hangs)
REFUSED_THEN_HUNG = '''
import time
import rclpy
from spm_control.nodes import process, signals
signals.STOP_LIMIT = 0.5
rclpy.try_shutdown = lambda **kw: time.sleep(3600)
def refused():
    raise ValueError('force_limit must be at most 184 N, got 500')
raise SystemExit(process.run_nodes([refused], []))
'''


def test_a_refused_start_exits_2_even_when_the_teardown_hangs():
    res = subprocess.run([sys.executable, '-c', REFUSED_THEN_HUNG], cwd=ROOT,
                         capture_output=True, text=True, timeout=60)
    assert 'cannot start' in res.stderr and 'stopping took over' in res.stderr, res.stderr
    assert res.returncode == 2, res.stderr


#: a Ctrl-C, then a stop that never ends
SIGINT_THEN_HUNG = '''
import os, signal, time
from spm_control.nodes import signals
signals.STOP_LIMIT = 0.5
signals.install_stop_handlers()
os.kill(os.getpid(), signal.SIGINT)
time.sleep(3600)
'''


def test_a_stop_that_hangs_exits_non_zero_and_says_so():
    res = subprocess.run([sys.executable, '-c', SIGINT_THEN_HUNG], cwd=ROOT,
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == signals.HUNG_STOP_EXIT != 0, res.stderr
    assert 'stopping took over 0.5 s' in res.stderr and 'the stop hung' in res.stderr


def test_one_stop_watchdog_for_the_process():
    from spm_control.nodes import process
    assert not hasattr(process, 'TEARDOWN_LIMIT')
    assert 'Timer(' not in Path(process.__file__).read_text()


def _state_bytes(sec, nanosec):
    msg = JointState(name=['a1', 'a2', 'a3'], position=[0.49] * 3, velocity=[0.0] * 3)
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    return serialize_message(msg)


def test_raw_stamp_of_a_little_endian_message():
    assert raw_stamp_ns(_state_bytes(12, 345)) == 12_000_000_345
    assert raw_stamp_ns(_state_bytes(-3, 5)) == -3_000_000_000 + 5


def test_raw_stamp_honours_the_big_endian_header():
    """CDR big-endian (encapsulation 0x0000): the stamp read as wire.py reads it."""
    data = b'\x00\x00\x00\x00' + struct.pack('>iI', 12, 345) + b'\x00' * 8
    assert raw_stamp_ns(data) == 12_000_000_345


@pytest.mark.parametrize('data', [b'', b'\x00\x01\x00\x00\x05', _state_bytes(1, 2)[:11],
                                  b'\x07\x01\x00\x00' + bytes(8)])
def test_raw_stamp_refuses_what_is_no_header(data):
    with pytest.raises(MessageError, match='Header|CDR'):
        raw_stamp_ns(data)


@pytest.mark.parametrize('given', ['topics:=5', 'topics:=true', 'topics:=[1, 2]'])
def test_a_list_parameter_given_no_list_refuses_the_start_naming_it(tmp_path, given):
    """``record -p topics:=5``: the "cannot start" path (exit 2, the ROS logger), no traceback."""
    res = subprocess.run([sys.executable, '-m', 'spm_control.nodes.recorder_node', '--ros-args',
                          '-p', given, '-p', f'output:={tmp_path / "bag"}'], cwd=ROOT,
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2, res.stderr
    assert 'Traceback' not in res.stderr, res.stderr
    line = next(x for x in res.stderr.splitlines() if 'cannot start' in x)
    assert 'topics must be a list of strings' in line, line
    assert line.startswith('[ERROR]'), line          # the ROS logger's line, not a bare print
    assert not (tmp_path / 'bag').exists()


#: words of a comment that tells the code's history rather than what it is
HISTORY = re.compile(r'#.*\b(once (did|was|had|hung|failed)|it once|used to|no longer|anymore|'
                     r'previously|formerly)\b', re.I)


def test_code_comments_say_what_is_not_its_history():
    found = [f'{path.relative_to(ROOT)}:{k}: {line.strip()}'
             for pkg in ('spm_control', 'spm_sim') for path in sorted((ROOT / pkg).rglob('*.py'))
             for k, line in enumerate(path.read_text().splitlines(), 1) if HISTORY.search(line)]
    assert not found, '\n'.join(found)


#: every node of the package in one process, stopped as soon as it runs; then the threads
#: that remain
ALL_NODES_STOPPED = '''
import os, sys
from spm_control.nodes import signals
from spm_sim.nodes.composition import NODES, main
signals.STOP_LIMIT = 120.0          # a loaded machine's start-up is no hung stop
signals.request_stop(2, None)      # Ctrl-C: the loop ends before its first turn
code = main(['graph', '--nodes', ','.join(NODES), '--ros-args', '-p',
             f'output:={sys.argv[1]}'])
names = [open(f'/proc/self/task/{t}/comm').read().strip() for t in os.listdir('/proc/self/task')]
# what may stay: the process-wide shared-memory watchdog of Fast DDS, no participant's thread
print('THREADS', code, sorted(n for n in names if n.startswith('dds.') and n != 'dds.shm.wdog'))
'''


def test_the_teardown_deletes_the_participant_before_the_exit(tmp_path):
    """Every node of the package releases its middleware participant when it is destroyed.

    A node that does not (an action server outlives rclpy's ``destroy_node``) leaves the
    participant to the exit, where Fast DDS deletes it in a static destructor while the
    middleware's graph-listener thread still reads it: a clean stop ends in a segfault or an
    abort (docs/results.md, "Clean exits, two composed graphs").
    """
    import os
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    res = subprocess.run([sys.executable, '-c', ALL_NODES_STOPPED, str(tmp_path / 'bag')],
                         cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    line = [x for x in res.stdout.splitlines() if x.startswith('THREADS')]
    assert res.returncode == 0 and line, res.stdout + res.stderr
    assert line[0] == 'THREADS 0 []', line[0]
