"""The 1 kHz loop's thread at SCHED_FIFO (thread_priority), and only that thread."""
import os
import shutil
import sys
from pathlib import Path

import pytest

from spm_control.nodes.parameters import TABLES, defaults

rclpy = pytest.importorskip('rclpy')
from rcl_interfaces.srv import GetParameters  # noqa: E402

from spm_control.nodes import scheduling  # noqa: E402

FIFO = 1                                  # SCHED_FIFO in /proc/<pid>/task/<tid>/stat
ROOT = Path(__file__).resolve().parents[1]


def thread_policies(pid: int) -> dict:
    """tid -> (policy, rt_priority) of every thread of a process (/proc/<pid>/task/*/stat)."""
    out = {}
    for task in Path(f'/proc/{pid}/task').iterdir():
        try:
            fields = (task / 'stat').read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue                      # a thread that ended meanwhile
        out[int(task.name)] = (int(fields[38]), int(fields[37]))   # fields 41 and 40
    return out


def fifo_threads(pid: int) -> dict:
    """tid -> rt_priority of the threads of a process under SCHED_FIFO."""
    return {t: prio for t, (pol, prio) in thread_policies(pid).items() if pol == FIFO}


def serving(ros_node, node_name: str, proc) -> None:
    """Wait until the node answers twice: the second answer comes from its loop, after the
    priority was asked for (the first may come from the spin before it)."""
    client = ros_node.create_client(GetParameters, f'/{node_name}/get_parameters')
    assert client.wait_for_service(timeout_sec=60.0), proc.log()[-2000:]
    for _ in range(2):
        future = client.call_async(GetParameters.Request(names=['thread_priority']))
        assert ros_node.spin_until(future.done, 30.0), proc.log()[-2000:]
    assert future.result().values[0].integer_value >= 0
    ros_node.destroy_client(client)


def test_the_loop_nodes_ask_for_priority_50_by_default():
    for node in ('spm_plant', 'spm_controller'):
        spec = {p.name: p for p in TABLES[node]}['thread_priority']
        assert (spec.kind, spec.lo, spec.hi, spec.read_only) == ('int', 0, 99, True)
        assert defaults(node)['thread_priority'] == 50
    others = [n for n in TABLES if n not in ('spm_plant', 'spm_controller')]
    assert not any(p.name == 'thread_priority' for n in others for p in TABLES[n])


class _Node:
    """What raise_loop_thread reads of a node: its parameter and its logger."""

    def __init__(self, priority, mode='realtime'):
        self.priority, self.mode, self.lines = priority, mode, []

    def has_parameter(self, name):
        return self.priority is not None and name in ('thread_priority', 'mode')

    def get_parameter(self, name):
        return type('P', (), {'value': self.priority if name == 'thread_priority'
                              else self.mode})()

    def get_logger(self):
        node = self
        return type('L', (), {'warning': lambda _, text: node.lines.append(('warn', text)),
                              'info': lambda _, text: node.lines.append(('info', text))})()


def test_zero_asks_for_nothing(monkeypatch):
    def refuse(*args):
        raise AssertionError(f'sched_setscheduler{args} called')
    monkeypatch.setattr(os, 'sched_setscheduler', refuse)
    node = _Node(0)
    assert not scheduling.raise_loop_thread([node, _Node(None)])
    assert node.lines == []


def test_composed_the_highest_priority_wins(monkeypatch):
    asked = []
    monkeypatch.setattr(os, 'sched_setscheduler',
                        lambda pid, policy, param: asked.append((pid, policy, param)))
    nodes = [_Node(None), _Node(30), _Node(40), _Node(0)]
    assert scheduling.loop_priority(nodes) == (40, nodes[2])
    assert scheduling.raise_loop_thread(nodes)
    assert asked == [(0, os.SCHED_FIFO, os.sched_param(40))]
    assert [kind for kind, _ in nodes[2].lines] == ['info']


def test_lockstep_asks_for_nothing(monkeypatch):
    def refuse(*args):
        raise AssertionError(f'sched_setscheduler{args} called')
    monkeypatch.setattr(os, 'sched_setscheduler', refuse)
    nodes = [_Node(50, 'lockstep'), _Node(40, 'lockstep')]
    assert scheduling.loop_priority(nodes) == (0, None)
    assert not scheduling.raise_loop_thread(nodes)


def test_refused_it_warns_once_saying_how_to_permit_it(monkeypatch):
    def refused(*args):
        raise PermissionError(1, 'Operation not permitted')
    monkeypatch.setattr(os, 'sched_setscheduler', refused)
    node = _Node(50)
    assert not scheduling.raise_loop_thread([node])
    assert len(node.lines) == 1 and node.lines[0][0] == 'warn', node.lines
    text = node.lines[0][1]
    for words in ('thread_priority 50', 'not permitted', 'limits.d', 'rtprio',
                  '--cap-add=sys_nice'):
        assert words in text, (words, text)


@pytest.mark.skipif(os.geteuid() != 0, reason='SCHED_FIFO is granted to root only here')
@pytest.mark.ros
@pytest.mark.slow
def test_as_root_only_the_loop_thread_is_raised(start_node, ros_node):
    proc = start_node('controller', [])
    serving(ros_node, 'spm_controller', proc)
    threads = thread_policies(proc.proc.pid)
    assert len(threads) > 5, threads                       # DDS and executor threads too
    assert fifo_threads(proc.proc.pid) == {proc.proc.pid: 50}, threads
    assert 'at SCHED_FIFO priority 50' in proc.log()


@pytest.mark.ros
@pytest.mark.slow
def test_zero_leaves_every_thread_as_it_was(start_node, ros_node):
    proc = start_node('controller', ['--ros-args', '-p', 'thread_priority:=0'])
    serving(ros_node, 'spm_controller', proc)
    assert fifo_threads(proc.proc.pid) == {}
    assert 'SCHED_FIFO' not in proc.log()


@pytest.mark.skipif(os.geteuid() != 0, reason='SCHED_FIFO is granted to root only here')
@pytest.mark.ros
@pytest.mark.slow
def test_composed_the_process_takes_the_highest(start_node, ros_node, tmp_path):
    params = tmp_path / 'params.yaml'
    params.write_text('spm_plant:\n  ros__parameters:\n    mode: lockstep\n'
                      '    thread_priority: 30\n'
                      'spm_controller:\n  ros__parameters:\n    thread_priority: 40\n')
    proc = start_node('graph', ['--nodes', 'plant,controller', '--ros-args',
                                '--params-file', str(params)])
    serving(ros_node, 'spm_controller', proc)
    assert fifo_threads(proc.proc.pid) == {proc.proc.pid: 40}, thread_policies(proc.proc.pid)


@pytest.mark.skipif(shutil.which('capsh') is None or os.geteuid() != 0,
                    reason='needs capsh and root (to drop CAP_SYS_NICE)')
@pytest.mark.ros
@pytest.mark.slow
def test_unprivileged_it_warns_once_and_runs(start_node, ros_node):
    # root without CAP_SYS_NICE and with RLIMIT_RTPRIO 0: SCHED_FIFO is refused (the shell
    # execs the node: same pid)
    drop = ['capsh', '--drop=cap_sys_nice', '--', '-c', 'ulimit -r 0 && exec "$0" "$@"']
    proc = start_node('controller', [], prefix=drop)
    serving(ros_node, 'spm_controller', proc)
    assert fifo_threads(proc.proc.pid) == {}
    log = proc.log()
    assert log.count('SCHED_FIFO refused') == 1, log[-3000:]
    assert '--cap-add=sys_nice' in log and 'limits.d' in log
    assert proc.alive()
    assert proc.stop() == 0, proc.log()[-2000:]


def test_low_latency_is_on_by_default():
    for node in ('spm_plant', 'spm_controller'):
        assert defaults(node)['low_latency'] is True


def test_low_latency_refused_warns_saying_how_to_permit_it(monkeypatch):
    from spm_control.nodes.latency import LowLatency
    said = []

    class Log:
        def info(self, text):
            said.append(('info', text))

        def warning(self, text):
            said.append(('warning', text))

    monkeypatch.setattr(LowLatency, 'DEVICE', '/nonexistent/cpu_dma_latency')
    held = LowLatency(Log())
    assert [k for k, _ in said] == ['warning']
    assert 'root' in said[0][1] and 'low_latency:=false' in said[0][1]
    held.release()


@pytest.mark.skipif(os.geteuid() != 0 or not os.path.exists('/dev/cpu_dma_latency'),
                    reason='/dev/cpu_dma_latency is writable by root only')
@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize('mode', ['realtime', 'lockstep'])
def test_the_loop_nodes_hold_the_cpus_out_of_deep_idle_in_realtime_only(
        start_node, ros_node, mode):
    proc = start_node('controller', ['--ros-args', '-p', f'mode:={mode}'])
    serving(ros_node, 'spm_controller', proc)
    held = 'low_latency: /dev/cpu_dma_latency held at 0' in proc.log()
    assert held == (mode == 'realtime'), proc.log()[-2000:]
    assert proc.stop() == 0, proc.log()[-2000:]


def test_the_docs_say_what_bounds_a_runaway_loop():
    text = (ROOT / 'docs' / 'realtime.md').read_text()
    assert 'sched_rt_runtime_us' in text and 'thread_priority' in text


if __name__ == '__main__':
    sys.exit(pytest.main([__file__, '-q']))
