"""contact_map on Dask: the same command writes the same map.csv, whatever the workers."""
import csv

import pytest

pytest.importorskip('distributed')
from spm_control.tools import contact_map as tool  # noqa: E402
from spm_sim import contact_map as core  # noqa: E402


@pytest.mark.slow
def test_map_is_byte_identical_and_names_its_columns(tmp_path, monkeypatch):
    cells = [core.Cell('C4', 1e4, 400.0, 1.0), core.Cell('C4', 1e2, 400.0, 1.0),
             core.Cell('C3', 1e4)]
    monkeypatch.setattr(core, 'grid', lambda quick: cells)
    assert tool.main(['--quick', '--out', str(tmp_path / 'a'), '--workers', '2']) == 0
    assert tool.main(['--quick', '--out', str(tmp_path / 'b'), '--workers', '1']) == 0
    a = (tmp_path / 'a' / 'map.csv').read_bytes()
    assert a == (tmp_path / 'b' / 'map.csv').read_bytes()
    rows = list(csv.DictReader(open(tmp_path / 'a' / 'map.csv')))
    for col in ('env_stiffness', 'stable', 'contact_force_overshoot', 'contact_settling_time',
                'contact_losses', 'peak_contact_force'):
        assert col in rows[0], rows[0]
    # C4's defaults press a 1e4 N/m plane stably; no controller reaches 20 N on 1e2 N/m
    assert [r['stable'] for r in rows] == ['True', 'False', 'False'], rows
    # 20 N would need the tip 0.2 m deep, beyond the stops: the force stays short of it
    assert ('never settled' in rows[1]['reason']
            or 'steady force error above' in rows[1]['reason']), rows[1]
    assert (tmp_path / 'a' / 'map.png').stat().st_size > 5000


def test_bad_scheduler_refused():
    with pytest.raises(SystemExit):
        tool.parse_args(['--scheduler', 'localhost'])
