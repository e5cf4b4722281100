"""spm_control.runs: a plant run placed by plant_status.run_id and the states' stamps.

The orders a reader can see a reset in (status first, state first), the old run's states
still in flight, a reset before the first step, a restart seen late, and no wall clock.
"""
import time

import pytest

from spm_control.runs import NEW, RESEND, STALE, STEP, RunFollower

MS = 1_000_000


def _following(run='p.0', upto=5000):
    """A follower on run ``run`` up to stamp ``upto`` ms (its status first, as at a start)."""
    f = RunFollower()
    f.on_status(run, 0.0)
    assert [f.on_state(k * MS) for k in range(3)] == [NEW, STEP, STEP]
    assert f.run == run
    f.on_state(upto * MS)
    return f


def test_a_reset_whose_status_comes_first_starts_at_the_state_going_back():
    f = _following()
    f.on_status('p.1', 0.0)
    # the old run's states still in flight: beyond its last stamp, beyond the new run's
    assert [f.on_state(k * MS) for k in (5001, 5002)] == [STEP, STEP]
    assert f.run == 'p.0'
    assert f.on_state(0) == NEW and f.run == 'p.1'
    assert [f.on_state(k * MS) for k in (1, 2)] == [STEP, STEP]
    assert f.old == ['p.0']


def test_a_reset_whose_state_comes_first_starts_at_the_next_state():
    f = _following()
    assert f.on_state(0) == STALE             # no run announced: a reordered state
    assert f.run == 'p.0'
    f.on_status('p.1', 0.0)
    # lockstep: the plant re-sends the unanswered state 0; realtime: the next one
    for first in (0, 1 * MS):
        g = _following()
        assert g.on_state(0) == STALE
        g.on_status('p.1', 0.0)
        assert g.on_state(first) == NEW and g.run == 'p.1' and g.last == first


@pytest.mark.parametrize('status_first', [True, False])
def test_a_reset_before_the_first_step_is_a_new_run(status_first):
    """Both runs at sim time 0: the stamp does not go back, the status alone tells."""
    f = RunFollower()
    f.on_status('p.0', 0.0)
    assert f.on_state(0) == NEW and f.on_state(0) == RESEND
    if status_first:
        f.on_status('p.1', 0.0)
        assert f.on_state(0) == NEW and f.run == 'p.1'
    else:
        assert f.on_state(0) == RESEND        # answered as the old run's state 0
        f.on_status('p.1', 0.0)
        assert f.on_state(1 * MS) == NEW and f.run == 'p.1'


def test_a_reset_one_step_into_a_run_whose_status_overtakes_the_old_state():
    """The followed run at 0, the old run's state 1 ms still in flight behind the reset's
    status: taken as the new run's first, it is corrected by the new run's state 0 (lockstep
    re-sends it until answered: it must not be stale)."""
    f = RunFollower()
    f.on_status('p.0', 0.0)
    assert f.on_state(0) == NEW
    f.on_status('p.1', 0.0)
    assert f.on_state(1 * MS) == NEW and f.run == 'p.1'    # the old run's, in flight
    assert f.on_state(0) == NEW and f.run == 'p.1' and f.last == 0
    assert [f.on_state(k * MS) for k in (0, 1, 2)] == [RESEND, STEP, STEP]
    assert f.old == ['p.0']
    # the new run's own state 1 ms (its state 0 came before the status): decided by the next
    g = RunFollower()
    g.on_status('p.0', 0.0)
    assert g.on_state(0) == NEW and g.on_state(0) == RESEND
    g.on_status('p.1', 0.0)
    assert [g.on_state(k * MS) for k in (1, 2)] == [NEW, STEP]
    assert g.on_state(0) == STALE


@pytest.mark.parametrize('sim_time', [float('nan'), float('inf'), -float('inf'), 1e300])
def test_a_status_with_no_time_is_refused_and_changes_nothing(sim_time):
    f = _following()
    with pytest.raises(ValueError, match='sim_time'):
        f.on_status('p.1', sim_time)
    assert f.announced is None and f.run == 'p.0' and f.on_state(5001 * MS) == STEP


def test_a_restart_seen_late_starts_at_its_first_state():
    """A new plant whose states are already past the old run's last one (0.817 s > 2 ms)."""
    f = _following(upto=2)
    f.on_status('q.0', 0.8)                   # its latched status, published at 0.8 s
    assert f.on_state(817 * MS) == NEW and f.run == 'q.0'
    # and one seen late, behind the old run's last stamp
    g = _following(upto=1049)
    g.on_status('q.0', 0.8)
    assert g.on_state(817 * MS) == NEW and g.run == 'q.0'


def test_stale_states_are_ignored_and_the_own_status_cancels_nothing():
    f = _following(upto=1002)
    assert f.on_state(500 * MS) == STALE and f.on_state(1002 * MS) == RESEND
    assert f.on_state(1003 * MS) == STEP
    f.on_status('p.0', 1.003)                 # the followed run's periodic status
    assert f.on_state(1003 * MS) == RESEND and f.on_state(900 * MS) == STALE
    assert f.run == 'p.0'


def test_a_late_status_of_a_replaced_run_is_ignored():
    f = _following()
    f.on_status('p.1', 0.0)
    assert f.on_state(0) == NEW
    f.on_status('p.0', 5.0)                   # the old plant's last status, delivered late
    assert f.announced is None and f.on_state(1 * MS) == STEP and f.run == 'p.1'


def test_states_before_any_status_are_an_unnamed_run_the_first_status_names():
    f = RunFollower()
    assert f.on_state(3 * MS) == NEW and f.run == ''
    assert f.on_status('p.0', 0.003) is True and f.run == 'p.0'
    assert f.on_state(4 * MS) == STEP         # no restart: it is the same run
    assert f.on_status('p.0', 0.004) is False


def test_a_pause_of_any_length_changes_no_decision():
    """No wall clock: the same messages give the same answers, paused or not."""
    def play(pause):
        f, out = RunFollower(), []
        for kind, value in (('status', ('p.0', 0.0)), ('state', 0), ('state', 1 * MS),
                            ('state', 2 * MS), ('state', 0), ('status', ('p.1', 0.0)),
                            ('state', 0), ('state', 1 * MS)):
            time.sleep(pause)
            out.append(f.on_status(*value) if kind == 'status' else f.on_state(value))
        return out, f.run
    assert play(0.0) == play(0.05)
    assert play(0.0)[1] == 'p.1'


def test_an_older_bag_whose_states_name_their_run_still_reads():
    """Bags recorded when joint_states carried ``run:<id>`` in frame_id: read as any other."""
    from pathlib import Path
    pytest.importorskip('rosbags')
    from rosbags.highlevel import AnyReader
    from spm_control.tools.bagplot import read_bag
    data = Path(__file__).parent / 'data' / 'caseA_C3_before_typed'
    with AnyReader([data]) as reader:
        conns = [c for c in reader.connections if c.topic == '/joint_states']
        ids = {reader.deserialize(raw, c.msgtype).header.frame_id
               for c, _, raw in reader.messages(connections=conns)}
    assert len(ids) == 1 and next(iter(ids)).startswith('run:'), ids
    sig = read_bag(data)
    assert len(sig.a) > 100 and sig.step_times == [0.5]
