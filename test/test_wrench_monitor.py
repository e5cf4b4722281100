"""WrenchMonitor: a stale, missing or frozen F/T reading is a fault; no sensor is none."""
import numpy as np
import pytest

from spm_control.wrench_monitor import FROZEN_CYCLES, WrenchMonitor

PRESSED = np.array([0.0, 0.0, 20.0, 0.1, 0.0, 0.0])
FREE = np.zeros(6)


def _monitor():
    return WrenchMonitor(timeout=0.005, contact_force=0.2)


def test_no_sensor_at_all_is_not_a_fault():
    mon = _monitor()
    assert mon.check(0.0, None, None, np.zeros(3)) == ''
    assert mon.kind == ''


def test_a_reading_within_the_timeout_is_usable_and_an_older_one_is_stale():
    mon = _monitor()
    assert mon.check(1.000, 0.997, PRESSED, np.zeros(3)) == ''
    why = mon.check(1.010, 1.004, PRESSED, np.zeros(3))
    assert mon.kind == 'stale' and 'wrench_timeout' in why and '6.0 ms' in why
    assert mon.check(1.011, 1.011, PRESSED + 1.0, np.zeros(3)) == ''    # fresh again
    assert mon.faults == 1


def test_no_reading_after_readings_or_while_a_sensor_publishes_is_missing():
    mon = _monitor()
    assert mon.check(0.0, None, None, np.zeros(3), sensor_publishing=True) != ''
    assert mon.kind == 'missing'
    mon.reset()
    mon.check(0.0, 0.0, FREE, np.zeros(3))
    assert mon.check(0.001, None, None, np.zeros(3)) != '' and mon.kind == 'missing'


def _feed(mon, reading, thrusts, t0=0.0):
    kinds = []
    for k, f in enumerate(thrusts):
        t = t0 + k * 1e-3
        mon.check(t, t, reading, f)
        kinds.append(mon.kind)
    return kinds


def test_a_contact_reading_bit_identical_while_the_thrust_changes_is_frozen():
    mon = _monitor()
    thrusts = [np.full(3, 10.0 + 0.01 * k) for k in range(FROZEN_CYCLES + 5)]
    kinds = _feed(mon, PRESSED, thrusts)
    assert kinds[FROZEN_CYCLES - 1] == ''
    assert kinds[-1] == 'frozen'
    assert 'frozen' in mon.fault
    # it stays a fault while the reading stays the same, whatever the thrust does
    assert _feed(mon, PRESSED, [np.full(3, 10.0)] * 5, t0=1.0)[-1] == 'frozen'
    assert _feed(mon, PRESSED * 1.001, [np.full(3, 10.0)], t0=2.0) == ['']


@pytest.mark.parametrize('reading, thrust_step', [
    (PRESSED, 0.0),      # pressed at rest, the same thrust: nothing says the sensor is stuck
    (FREE, 0.01),        # free space without noise reads 0 every cycle, while moving
])
def test_identical_readings_are_not_frozen_without_contact_or_without_thrust_change(
        reading, thrust_step):
    mon = _monitor()
    thrusts = [np.full(3, 10.0 + thrust_step * k) for k in range(3 * FROZEN_CYCLES)]
    assert set(_feed(mon, reading, thrusts)) == {''}


def test_a_resent_state_does_not_count_towards_frozen():
    mon = _monitor()
    for k in range(3 * FROZEN_CYCLES):           # the same stamp again and again
        mon.check(1.0, 1.0, PRESSED, np.full(3, float(k)))
    assert mon.kind == ''


def test_the_timeout_must_be_positive_and_finite():
    for bad in (0.0, -1.0, float('nan'), float('inf')):
        with pytest.raises(ValueError, match='wrench_timeout'):
            WrenchMonitor(bad, 0.2)
