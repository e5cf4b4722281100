"""make identify's proof: the overlay the controllers read, and the controller table's goals.

On the recorded realtime excitation of the proof's secret robot of seed 7
(test/data/realtime_excitation_seed7), with its link inertia held at nominal as identify holds a
parameter that comes out non-physical within 3 std of zero (what the lockstep bag of seed 7
gives).
"""
import functools
from pathlib import Path

import numpy as np
import pytest

from spm_control import identification as idn
from spm_control.config import default_robot
from spm_control.controllers import C2, C3, C5

DATA = Path(__file__).resolve().parent / 'data'


@functools.lru_cache(maxsize=None)
def _held_estimate():
    """The realtime bag's estimate with IL + m1r1sq + m2l2sq held at robot.yaml's value."""
    from spm_control.tools import identify
    t, a, f = identify.read_signals(DATA / 'realtime_excitation_seed7')
    w, ff, _, _ = identify.equations_of(t, a, f)
    base = idn.base_parameters()
    j = next(k for k, n in enumerate(base.names) if n.startswith('IL'))
    nominal = base.matrix @ idn.standard_parameters(default_robot())
    return idn.estimate(w, ff, base, fixed={j: float(nominal[j])})


def test_the_overlay_of_an_estimate_with_a_held_parameter_stays_within_3_std():
    """The held parameter is an equality in the overlay's fit (held to ``HELD_TOLERANCE``
    of its value); the free ones stay within 3 std of the estimate (a first moment of the
    platform off by 1.3 % is a gravity thrust C5 leaves as tracking and final error)."""
    est = _held_estimate()
    keys, misfit, _ = idn.fit_overlay(est)
    free = [j for j in range(len(est.value)) if j not in est.fixed]
    assert np.all(np.abs(misfit[free]) <= 3.0), dict(zip(est.base.names,
                                                         np.round(misfit, 2)))
    assert np.all(np.abs(misfit[list(est.fixed)]) <= 1.0)     # the held one


@pytest.mark.slow            # 20 closed loops of 1.5-6 s (~15 s with the kernels cached)
def test_the_controller_table_meets_its_goals_on_the_secret_robot():
    """C5 with the identified model within 10 % of C5 with the true one (RMS on the fast move;
    final error below one encoder quantum), at most a fifth of C3's RMS; C2 / C3 with
    friction compensation and the identified model within 10 % of level 0's settled error on
    case A (C3's final error at 3 s too)."""
    from spm_control.tools import identify_proof as proof
    nominal = default_robot()
    secret = proof.secret_robot(7)
    keys, _, _ = idn.fit_overlay(_held_estimate())
    identified = idn.robot_with(nominal, keys)
    idd = proof.controller_cells(secret, identified)
    true = proof.controller_cells(secret, secret)
    level0 = proof.level0_cells(nominal)
    quantum = proof.encoder_quantum_deg(nominal)
    fast = idd['fast']
    assert fast[C5]['rms_tracking_deg'] <= 1.1 * true['fast'][C5]['rms_tracking_deg'], \
        (fast[C5], true['fast'][C5])
    assert fast[C5]['final_error_deg'] <= quantum, fast[C5]
    assert idd['A'][C5]['final_error_deg'] <= quantum, idd['A'][C5]
    assert fast[C5]['rms_tracking_deg'] <= fast[C3]['rms_tracking_deg'] / 5.0
    for c, col in proof.FRICTION_COLUMNS.items():
        assert idd['A'][col]['settled_error_deg'] <= \
            1.1 * level0['A'][c]['settled_error_deg'], (col, idd['A'][col], level0['A'][c])
    assert idd['A'][proof.FRICTION_COLUMNS[C3]]['final_error_deg'] <= \
        1.1 * level0['A'][C3]['final_error_deg']
    # C2's case A at 3 s: level 0 is crossing zero there, and the table says so
    assert level0['A'][C2]['final_error_deg'] < 0.5 * level0['A'][C2]['settled_error_deg']
    # the proof's table and its counted goals from these cells (both identified rows alike)
    rows = {'nominal': proof.controller_cells(secret, nominal),
            proof.IDENTIFIED_ROWS[0]: idd, proof.IDENTIFIED_ROWS[1]: idd, 'true': true}
    table = proof.controller_table(rows, level0, quantum)
    assert all(table['goals'].values()), {k: v for k, v in table['goals'].items() if not v}
    assert not table['reported'][f'A: {proof.FRICTION_COLUMNS[C2]}, {proof.IDENTIFIED_ROWS[1]}, '
                                 'final error within 10 % of level 0']
    text = '\n'.join(proof.controller_table_lines(table))
    assert all(f'| {name} |' in text for name in rows)


def test_model_thrust_is_the_regressor_times_the_standard_parameters():
    """What the excitation's design checks its thrust limit with (one kernel call per state
    instead of one per standard parameter)."""
    rng = np.random.default_rng(3)
    phi, v, acc = (rng.uniform(-x, x, (50, 3)) for x in (0.25, 1.0, 8.0))
    for robot in (default_robot(), __import__(
            'spm_control.tools.identify_proof', fromlist=['x']).secret_robot(7)):
        np.testing.assert_allclose(
            idn.model_thrust(phi, v, acc, robot),
            idn.regressor(phi, v, acc, robot) @ idn.standard_parameters(robot), atol=1e-9)
