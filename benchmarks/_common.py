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
