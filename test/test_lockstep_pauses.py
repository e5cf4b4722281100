"""Lockstep results depend on sim time and message order only: pauses change nothing.

A pause (SIGSTOP, then SIGCONT) does on demand what a busy machine does now and then: it
stretches wall time at a random moment.  The runs below are paused at random moments from
start-up to the end, for random lengths up to 1 s, and must give the metrics and the bag
(``bag_digest``) of an undisturbed run.  ``make chaos`` repeats this 20 times.
"""
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import CASE_B, CASE_C, EXE_DIR, CaseStudies

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import pauses  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow,
              pytest.mark.skipif(not (EXE_DIR / 'case_study').exists(), reason='not built')]

#: what differs between two runs of one command by design: wall-clock measurements
WALL = ('wall_time', 'wall_per_sim_s', 'bag_counts', 'recorder_counts', 'plant_published')


def paused(out: Path, *args: str, seed: int, which: str = 'all') -> dict:
    """The run of ``case_study *args``, paused at random (seed)."""
    cmd, run = CaseStudies.command(out, *args)
    log = out.parent / f'{out.name}.log'
    with open(log, 'w') as f:
        code, made = pauses.run_paused(cmd, seed, max_pause=1.0, which=which, timeout=300,
                                       stdout=f, stderr=subprocess.STDOUT, text=True)
    assert made, 'the run ended before any pause: nothing was tested'
    assert code == 0, log.read_text()[-3000:]
    return CaseStudies.digest(run, WALL)


def _same(run: dict, ref: dict, what: str) -> None:
    bag, bag0 = run.pop('bag'), ref['bag']
    assert run == {k: v for k, v in ref.items() if k != 'bag'}, what
    assert bag == bag0, (what, {t: (bag0.get(t), bag.get(t)) for t in set(bag) | set(bag0)
                                if bag.get(t) != bag0.get(t)})


def test_composed_lockstep_run_is_unchanged_by_pauses(tmp_path, case_studies):
    ref = CaseStudies.digest(case_studies.run(*CASE_B), WALL)
    assert ref['samples'] == 1001 and ref['peak_force'] > 150.0      # the step's kick is in
    # one set point, one reference: a second would start "now" (t = 0), not at 0.5 s
    assert ref['bag']['/setpoint']['count'] == ref['bag']['/reference']['count'] == 1, ref['bag']
    for seed, which in ((11, 'all'), (12, 'runner'), (13, 'runner')):
        _same(paused(tmp_path / f'p{seed}', *CASE_B, seed=seed, which=which), ref,
              f'composed, pauses of {which}, seed {seed}')


def test_per_process_lockstep_run_is_unchanged_by_pauses(tmp_path, case_studies):
    ref = CaseStudies.digest(case_studies.run(*CASE_B, '--processes'), WALL)
    _same(paused(tmp_path / 'p21', *CASE_B, '--processes', seed=21, which='all'), ref,
          'one process per node, pauses of every process, seed 21')


def test_contact_case_events_act_at_their_sim_time_whatever_the_pauses(tmp_path, case_studies):
    """Case C, C4: the force set point goes in while the plant is frozen at its sim time."""
    ref = CaseStudies.digest(case_studies.run(*CASE_C), WALL)
    assert ref['contact_losses'] == 0 and ref['contact_force_error'] < 0.01, ref
    _same(paused(tmp_path / 'p31', *CASE_C, seed=31, which='all'), ref,
          'case C, pauses of every process, seed 31')
