"""make chaos checks the exit code of every node instance, the killed and restarted ones too.

ROS-free: the round runs against stand-ins for the node processes and the observer, so that
one instance (the plant stopped for its restart) can exit non-zero.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import chaos  # noqa: E402


class _Node:
    """A node process that exits with code 1 the first time a plant is stopped."""

    stopped = []

    def __init__(self, exe, log_dir, *params):
        self.exe = exe

    def stop(self):
        first_plant = self.exe == 'plant' and 'plant' not in _Node.stopped
        _Node.stopped.append(self.exe)
        return 1 if first_plant else 0


class _Observer:
    """What chaos_round asks of the observer: everything holds at once."""

    def __init__(self):
        self.status = {'commander_status': {}, 'controller_status': {},
                       'plant_status': {'brake': False}}
        self.state = object()
        self.stamps = {'commander_status': 0.0}
        self.bad, self.commands, self.sensor_faults = [], 0, set()
        self.sp = type('Pub', (), {'get_subscription_count': lambda self: 1})()

    def spin(self, seconds, until=None):
        return True

    def set_point(self, phi):
        pass

    def reset(self):
        pass

    def error_deg(self, phi):
        return 0.0

    def close(self):
        pass


def test_a_killed_instance_that_exits_non_zero_fails_the_run(monkeypatch, tmp_path):
    monkeypatch.setattr(chaos, 'Node', _Node)
    monkeypatch.setattr(chaos, 'Observer', _Observer)
    monkeypatch.setattr(chaos, '_set_controller', lambda name: None)
    _Node.stopped = []
    rep = chaos.run(rounds=1, seed=3, load=False, determinism=0, out_dir=tmp_path)
    codes = rep['rounds'][0]['exit_codes']
    assert not rep['clean_exits'] and not rep['ok'], codes
    assert sorted(exe for exe, _ in codes) == sorted(_Node.stopped)     # every instance
    assert ('plant', 1) in [tuple(c) for c in codes]
