"""A short interaction round (make chaos runs every fault): C4 presses while the sensor fails."""
import math
import sys
from pathlib import Path

import pytest

pytest.importorskip('rclpy')
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import chaos  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]   # a contact round on a loaded machine

#: the faults of the short round: the sensor's and the set force over the guard
SHORT = ('sensor_dropout', 'sensor_freeze', 'setpoint_over_limit')


def test_short_contact_round_on_a_loaded_machine(tmp_path):
    rep = chaos.run(rounds=0, seed=11, load=True, determinism=0, out_dir=tmp_path,
                    contact_rounds=1, contact_faults=SHORT)
    rnd = rep['contact_rounds'][0]
    events = rnd['events']
    assert events[0]['recovered'], (events[0], rep['logs'])       # pressing 20 N at all
    assert {e['fault'] for e in events[1:]} == set(SHORT)
    for e in events[1:]:
        assert e['whole'], (e, rep['logs'])
        assert e['over_guard_s'] <= chaos.IMPACT_S, (e, rep['logs'])
        assert math.isfinite(e['seconds']), (e, rep['logs'])      # 20 N again
    assert not rep['bad_messages'], rep['bad_messages']
    assert {'stale', 'frozen'} <= set(rnd['sensor_faults_reported']), rnd
    assert rep['clean_exits'], rnd['exit_codes']
