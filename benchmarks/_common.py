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


def stop_processes(procs, timeout: float = 10.0) -> None:
    """SIGINT every process still running, wait ``timeout``, then SIGKILL what is left."""
    import signal
    import subprocess
    procs = list(procs)
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(5)
