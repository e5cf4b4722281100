"""make chaos's contact criteria in the plant's sim time: a slow plant is not a slow controller.

ROS-free: plant_status samples as the observer keeps them (wall time sent, |F|, run, sim
time, peak), from a plant whose sim time runs at half the wall clock's pace (a loaded
machine's realtime plant that falls behind).
"""
import math
import sys
import types
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import chaos  # noqa: E402

WALL0, PACE = 1000.0, 0.5          # wall time of sim time 0 [s]; sim seconds per wall second


def _observer(force_of_sim, until_sim=2.0, run='r2', before=()):
    """Statuses at 100 Hz of sim time of run ``run`` (after the samples ``before``), as they
    arrive, until the press is held (where the round's wait for it stops)."""
    obs = types.SimpleNamespace(forces=list(before))
    for k in range(int(round(until_sim / 0.01)) + 1):
        sim = k * 0.01
        f = force_of_sim(sim)
        obs.forces.append((WALL0 + sim / PACE, f, run, sim, f))
        if chaos._pressing(obs, WALL0):
            break
    return obs


def test_the_time_back_at_the_press_is_the_plant_s_sim_time():
    # whole at sim 0 (wall 1000); 20 N from sim 0.6 s on: 0.6 s of the plant's time (1.2 s
    # of the wall clock: the plant's lateness, not the controller's)
    obs = _observer(lambda sim: 20.0 if sim >= 0.6 else 0.0)
    assert chaos._pressing(obs, WALL0)
    seconds = chaos.recovery_seconds(obs, WALL0, 0.0)
    assert math.isclose(seconds, 0.6, abs_tol=1e-9), seconds
    assert seconds <= chaos.CONTACT_RECOVERY_S


def test_the_press_is_held_for_its_hold_in_sim_time_and_in_the_newest_run():
    # held 0.15 s of sim time (0.3 s of wall): not yet PRESS_HOLD (0.2 s)
    obs = _observer(lambda sim: 20.0 if sim >= 0.45 else 0.0, until_sim=0.6)
    assert not chaos._pressing(obs, WALL0)
    assert math.isinf(chaos.recovery_seconds(obs, WALL0, 0.0))
    # an older run's statuses pressing, sent after `since`, do not count for the new run
    old = [(WALL0 + 0.001 * k, 20.0, 'r1', 50.0 + 0.01 * k, 20.0) for k in range(50)]
    obs = _observer(lambda sim: 0.0, until_sim=0.5, before=old)
    assert not chaos._pressing(obs, WALL0)


class _Spinning:
    """An observer whose statuses arrive as it spins: ``arrivals`` (topic, sent) in order."""

    def __init__(self, arrivals):
        self.arrivals, self.stamps = list(arrivals), {}

    def spin(self, seconds, until):
        while self.arrivals and not until():
            topic, sent = self.arrivals.pop(0)
            self.stamps[topic] = sent
        return until()


def test_a_round_starts_once_the_commander_says_it_is_up():
    # a status of the commander of the round before does not count; this round's does
    obs = _Spinning([('commander_status', WALL0 - 5.0), ('plant_status', WALL0 + 1.0),
                     ('commander_status', WALL0 + 42.0)])
    assert chaos._started(obs, WALL0) == 42.0
    assert math.isinf(chaos._started(_Spinning([('commander_status', WALL0 - 5.0)]), WALL0))
