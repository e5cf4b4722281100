"""make setup: a failed pip install fails the set-up (its output filtered, never its status)."""
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(shutil.which('make') is None, reason='no make')
@pytest.mark.parametrize('pip_code', [0, 1])
def test_the_pip_lines_of_make_setup_keep_pips_exit_status(tmp_path, pip_code):
    fake = tmp_path / 'python'
    fake.write_text(f'#!/bin/bash\necho "pip: something went wrong"\nexit {pip_code}\n')
    fake.chmod(0o755)
    venv = tmp_path / 'venv'
    dry = subprocess.run(['make', '-n', '-B', '-C', str(ROOT), f'VENV={venv}', f'PY={fake}',
                          f'{venv}/.requirements.stamp'], capture_output=True, text=True,
                         timeout=60)
    lines = [ln for ln in dry.stdout.splitlines() if 'pip install' in ln]
    assert len(lines) == 2, dry.stdout + dry.stderr
    for line in lines:
        res = subprocess.run(['bash', '-c', line], capture_output=True, text=True, timeout=60)
        assert (res.returncode != 0) == bool(pip_code), (line, res.returncode)
        assert 'something went wrong' in res.stdout
