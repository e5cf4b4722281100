"""A short chaos run (make chaos runs the long one): random start order, load, every fault."""
import sys
from pathlib import Path

import pytest

pytest.importorskip('rclpy')
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import chaos  # noqa: E402


pytestmark = [pytest.mark.ros, pytest.mark.slow]   # a chaos round on a loaded machine


def test_short_chaos_run_on_a_loaded_machine(tmp_path):
    rep = chaos.run(rounds=1, seed=7, load=True, determinism=0, out_dir=tmp_path)
    events = rep['rounds'][0]['events']
    failed = [e for e in events if not e['recovered']]
    assert not failed, (failed, rep['logs'])
    assert not rep['bad_messages'], rep['bad_messages']
    # the observer checks the commands it gets: best effort, on a loaded machine as many as
    # its thread is given time for (a count of work in wall time, no promise): some
    assert rep['commands_checked'] > 0
    assert rep['clean_exits'], rep['rounds'][0]['exit_codes']
    faults = {e['fault'] for e in events}
    assert {'reset', 'plant_restart', 'controller_restart', 'switch'} <= faults
