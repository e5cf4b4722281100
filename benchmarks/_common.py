"""What every benchmark script shares: paths, and DDS on loopback in a domain of its own."""
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXE = ROOT / 'install' / 'spm_control' / 'lib' / 'spm_control'
PARAMS = ROOT / 'config' / 'spm.yaml'


def isolate(env_var: str, offset: int) -> None:
    """Put the repository on sys.path; loopback DDS and a domain id unless ``env_var`` sets one."""
    sys.path.insert(0, str(ROOT))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ['ROS_DOMAIN_ID'] = os.environ.get(env_var,
                                                 str(10 + (os.getpid() + offset) % 90))


def node_group(log_dir=None):
    """A :class:`spm_control.tools.processes.ProcessGroup` for a benchmark's node processes.

    Its logs go to ``log_dir`` (None: a new temporary directory); ``group.stop()`` stops
    them by PID, newest first, with the project's one stop sequence (SIGINT, SIGTERM,
    SIGKILL, each wait bounded).
    """
    import tempfile
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    from spm_control.tools.processes import ProcessGroup
    return ProcessGroup(log_dir or tempfile.mkdtemp(prefix='spm_bench_'))


def start_node(group, exe: str, *args: str, pre=(), exe_dir=None, log_name=None):
    """Start the executable ``exe`` with spm.yaml and ``args`` after ``--ros-args``.

    ``pre``: arguments before ``--ros-args``; ``exe_dir``: another build's executables;
    ``log_name``: its log's name (default ``exe``: give one when ``exe`` runs twice).
    Returns the :class:`~spm_control.tools.processes.ManagedProcess` (in ``group``).
    """
    return group.start([(exe_dir or EXE) / exe, *pre, '--ros-args', '--params-file', PARAMS,
                        *args], name=exe, log_name=log_name)
