"""Study and tune: a physics failure is a penalised run, a programming error fails loudly."""
import pytest

from spm_control import kinematics as kin
from spm_sim import study, tune

SPEC = study.RunSpec('A', 'C2', 'mass', 0.0, 0, duration=1.5)


def _raise(exc):
    def run(*args, **kwargs):
        raise exc
    return run


@pytest.mark.parametrize('exc', [TypeError('bad call'), NameError('x'),
                                 AttributeError('no attribute'), KeyError('missing')])
def test_a_programming_error_fails_a_study_run_with_its_traceback(monkeypatch, exc):
    monkeypatch.setattr(study.runs, 'measure', _raise(exc))     # where run_one looks it up
    with pytest.raises(type(exc)):
        study.run_one(SPEC)


@pytest.mark.parametrize('exc', [kin.WorkspaceError('no DPK branch'),
                                 FloatingPointError('integration diverged')])
def test_a_physics_failure_is_a_study_row_with_its_reason(monkeypatch, exc):
    monkeypatch.setattr(study.runs, 'measure', _raise(exc))
    row = study.run_one(SPEC)
    assert type(exc).__name__ in row['reason']


def test_a_programming_error_fails_a_tune_evaluation(monkeypatch):
    physics = study.physics_from_config()
    monkeypatch.setattr(study, 'measure', _raise(AttributeError('typo')))
    with pytest.raises(AttributeError):
        tune.evaluate('C2', {'kp': 1.5e4, 'ti': 100.0, 'td': 0.2}, 'B', [None], physics, 2.5)
    monkeypatch.setattr(tune, 'measure_contact', _raise(TypeError('wrong arguments')))
    with pytest.raises(TypeError):
        tune.evaluate_contact('C4', {}, [None], physics)


def test_a_physics_failure_is_a_penalised_tune_run(monkeypatch):
    physics = study.physics_from_config()
    monkeypatch.setattr(study, 'measure', _raise(kin.SingularityError('J_A singular')))
    rows = tune.evaluate('C2', {'kp': 1.5e4, 'ti': 100.0, 'td': 0.2}, 'B', [None], physics,
                         2.5)
    assert 'SingularityError' in rows[0]['reason'] and not rows[0]['feasible']
