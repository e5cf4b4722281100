"""The ament linters a ROS package carries (flake8, pep257), and the core/ROS split."""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ['spm_control', 'spm_sim', 'test', 'setup.py', 'launch', 'benchmarks']
CORE = ['spm_control/warmup.py', 'spm_control/_jit.py',
        'spm_control/config.py', 'spm_control/kinematics.py', 'spm_control/dynamics.py',
        'spm_control/pid.py', 'spm_control/controllers', 'spm_control/trajectory.py',
        'spm_control/metrics.py', 'spm_control/visual.py', 'spm_control/tools/bagplot',
        'spm_sim/plant.py', 'spm_sim/closed_loop.py', 'spm_sim/contact.py',
        'spm_sim/study', 'spm_sim/fingerprint.py',
        'spm_control/contact_law.py', 'spm_control/interface.py',
        'spm_control/tools/docs_tables.py']


def _run(args):
    return subprocess.run([sys.executable, '-m', *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    paths = [p for p in SOURCES if (ROOT / p).exists()]
    res = _run(['flake8', *paths])
    assert res.returncode == 0, res.stdout + res.stderr


@pytest.mark.pep257
@pytest.mark.linter
def test_pep257():
    paths = [p for p in ['spm_control', 'spm_sim'] if (ROOT / p).exists()]
    res = _run(['pydocstyle', *paths])
    assert res.returncode == 0, res.stdout + res.stderr


def _modules(path: str) -> list[str]:
    """Dotted names of a core file, or of every module of a core package (a directory; its
    ``__main__``, which runs the executable, aside)."""
    where = ROOT / path
    assert where.exists(), path
    files = sorted(p for p in where.rglob('*.py') if p.name != '__main__.py') \
        if where.is_dir() else [where]
    return ['.'.join(f.relative_to(ROOT).with_suffix('').parts).removesuffix('.__init__')
            for f in files]


def test_core_modules_never_import_rclpy():
    """Import every core module in a fresh interpreter and check that rclpy stays out."""
    mods = [m for p in CORE for m in _modules(p)]
    code = ('import sys\n' + ''.join(f'import {m}\n' for m in mods)
            + "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
              "('rclpy', 'std_msgs', 'sensor_msgs', 'geometry_msgs'))\n"
              "assert not bad, bad\n")
    res = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stderr
