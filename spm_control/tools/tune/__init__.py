"""tune: robust gains for C1-C5, searched by Optuna, evaluated on the study engine.

One module per job (docs/architecture.md, "Rooms of one job"): ``cli`` (the ``tune``
executable: options, the run, the files; its ``--help`` says what it writes), ``runner``
(evaluations on Dask, gathered in submission order), ``search`` (Optuna's trials and the
validation on fresh draws) and ``report`` (tuned.yaml, trials.csv, the tables and figures).
This package offers their public names.
"""
from .cli import EXIT_RUNS_FAILED, FULL, QUICK, main, parse_args
from .report import (COLOURS, TRIAL_COLUMNS, plan_text, plot_history, plot_tradeoff, tuned_yaml,
                     validation_table, write_trials)
from .runner import CONTACT_COLUMNS, STEP_COLUMNS, Runner, cases_of, columns_of, n_draws
from .search import best_of, search, validate

__all__ = ['EXIT_RUNS_FAILED', 'FULL', 'QUICK', 'main', 'parse_args',
           'COLOURS', 'TRIAL_COLUMNS', 'plan_text', 'plot_history', 'plot_tradeoff', 'tuned_yaml',
           'validation_table', 'write_trials',
           'CONTACT_COLUMNS', 'STEP_COLUMNS', 'Runner', 'cases_of', 'columns_of', 'n_draws',
           'best_of', 'search', 'validate']
