"""One process runner (spm_control.tools.processes) for the tests, case_study and make chaos."""
import signal
import subprocess
import sys
import time
import types
from pathlib import Path

import pytest

from spm_control.tools import processes
from spm_control.tools.processes import ManagedProcess, ProcessGroup, ProcessSurvived

ROOT = Path(__file__).resolve().parents[1]

#: a process that takes ``SIGNALS`` as nothing (so only a later signal stops it)
DEAF = '''
import signal, sys, time
for name in sys.argv[1:]:
    signal.signal(getattr(signal, name), signal.SIG_IGN)
print('ready', flush=True)
time.sleep(600)
'''


def _deaf(tmp_path, *ignored):
    p = ManagedProcess([sys.executable, '-c', DEAF, *ignored], tmp_path / 'deaf.log',
                       name='deaf')
    end = time.monotonic() + 30
    while 'ready' not in p.log() and time.monotonic() < end:
        time.sleep(0.02)
    return p


@pytest.mark.parametrize('ignored, code', [
    ((), -signal.SIGINT), (('SIGINT',), -signal.SIGTERM),
    (('SIGINT', 'SIGTERM'), -signal.SIGKILL)])
def test_sigint_then_sigterm_then_sigkill_each_bounded(tmp_path, ignored, code):
    p = _deaf(tmp_path, *ignored)
    t0 = time.monotonic()
    assert p.stop(timeout=0.5, term=0.5, kill=5.0) == code
    assert time.monotonic() - t0 < 8.0
    assert p._log.closed and not p.alive()


def test_a_process_that_survives_sigkill_is_said_and_kept(tmp_path, monkeypatch):
    """A process stuck in the kernel outlives SIGKILL: the stop says so, nothing forgets it."""
    group = ProcessGroup(tmp_path)
    real = group.start([sys.executable, '-c', DEAF, 'SIGINT', 'SIGTERM'], name='stuck')
    other = group.start([sys.executable, '-c', DEAF], name='fine')
    popen = real.proc
    stuck = types.SimpleNamespace(pid=popen.pid, poll=lambda: None, send_signal=lambda s: None,
                                  wait=lambda t: (_ for _ in ()).throw(
                                      subprocess.TimeoutExpired('stuck', t)))
    real.proc = stuck                         # signals reach nothing, as in D state
    monkeypatch.setattr(processes, 'SURVIVORS', [])
    try:
        with pytest.raises(ProcessSurvived, match=r'stuck \(pid \d+\) still runs'):
            group.stop(timeout=0.1, term=0.1, kill=0.1)
        assert processes.SURVIVORS == [real]
        assert group.procs == [real]                    # kept, the other one stopped
        assert not other.alive() and other._log.closed and real._log.closed
    finally:
        real.proc = popen
        popen.kill()
        popen.wait(10)


def test_the_tests_the_case_study_and_chaos_share_the_runner():
    from conftest import NodeProcess
    from spm_control.tools.case_study import Graph
    assert issubclass(NodeProcess, ManagedProcess) and issubclass(Graph, ProcessGroup)
    sys.path.insert(0, str(ROOT / 'benchmarks'))
    try:
        import chaos
    finally:
        sys.path.remove(str(ROOT / 'benchmarks'))
    assert issubclass(chaos.Node, ManagedProcess)
    for path in ('test/conftest.py', 'spm_control/tools/case_study.py', 'benchmarks/chaos.py'):
        text = (ROOT / path).read_text()
        assert 'signal.SIGKILL' not in text and 'stop_processes' not in text, path


def test_the_case_study_graph_closes_its_logs(tmp_path):
    from spm_control.tools.case_study import Graph
    graph = Graph(tmp_path)
    graph.exe_dir = Path(sys.executable).parent
    p = graph.start(Path(sys.executable).name, pre=['-c', 'import time; time.sleep(600)'])
    assert p.alive() and (tmp_path / f'{Path(sys.executable).name}.log').exists()
    graph.stop()
    assert p._log.closed and not graph.procs


def test_the_benchmarks_stop_their_nodes_with_the_runner(tmp_path):
    sys.path.insert(0, str(ROOT / 'benchmarks'))
    try:
        import _common
    finally:
        sys.path.remove(str(ROOT / 'benchmarks'))
    group = _common.node_group(tmp_path)
    deaf = ('import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); '
            'print("ready", flush=True); time.sleep(600)')
    p = _common.start_node(group, Path(sys.executable).name, pre=['-c', deaf],
                           exe_dir=Path(sys.executable).parent)
    assert isinstance(p, ManagedProcess) and group.procs == [p]
    assert '--params-file' in p.proc.args and str(_common.PARAMS) in p.proc.args
    end = time.monotonic() + 60.0                    # its SIGINT handler in place
    while 'ready' not in p.log() and time.monotonic() < end:
        time.sleep(0.05)
    codes = group.stop(timeout=0.5, term=5.0)
    assert codes == {Path(sys.executable).name: -signal.SIGTERM} and not group.procs
    # one stop sequence in the project: no benchmark has its own (pauses.py pauses and
    # continues a tree, and kills it only at its timeout)
    for path in sorted((ROOT / 'benchmarks').glob('*.py')):
        if path.name == 'pauses.py':
            continue
        text = path.read_text()
        assert 'stop_processes' not in text and 'send_signal' not in text \
            and 'signal.SIGKILL' not in text, path
