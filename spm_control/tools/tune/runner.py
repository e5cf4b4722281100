"""Evaluations of gains on Dask, gathered in submission order; what each controller runs."""
from __future__ import annotations

import uuid

from spm_sim import fingerprint
from spm_sim import study as core
from spm_sim import tune as tcore


def cases_of(ns, controller) -> list:
    """Cases a controller's trials run: C for C4, --cases for C1-C3."""
    if controller in tcore.CONTACT_CONTROLLERS:
        return [tcore.CONTACT_CASE]
    return list(ns.case_names)


def n_draws(ns, c) -> int:
    """Draws per trial and case of controller ``c``: --contact-draws for C4, else --draws."""
    return getattr(ns, 'contact_draws', ns.draws) if c in tcore.CONTACT_CONTROLLERS else ns.draws


#: row columns behind a trial's statistics: (settling, error, overshoot, peak, saturated)
STEP_COLUMNS = ('settling_time', 'believed_error_deg', 'overshoot', 'peak_force',
                'time_saturated')
CONTACT_COLUMNS = ('contact_settling_time', 'contact_force_error', 'contact_force_overshoot',
                   'peak_contact_force', None)


def columns_of(controller):
    """Return the row columns behind a trial's statistics for ``controller``."""
    return CONTACT_COLUMNS if controller in tcore.CONTACT_CONTROLLERS else STEP_COLUMNS


class Runner:
    """Submit evaluations to Dask and gather them in submission order."""

    def __init__(self, client, workers, physics, duration):
        self.client, self.workers = client, workers
        self.physics, self.duration = physics, duration
        self.token = uuid.uuid4().hex[:12]
        self.count, self.runs, self.lost = 0, 0, []
        self.expect = fingerprint.environment()
        self._jobs = {}

    def submit(self, controller, gains, case, draws):
        """Submit one evaluation (a Dask future of its rows)."""
        self.count += 1
        fut = self.client.submit(
            tcore.evaluate, controller, gains, case, list(draws), self.physics,
            self.duration, self.expect, key=f'spm-tune-{self.token}-{self.count}',
            workers=self.workers, allow_other_workers=False, pure=False)
        self._jobs[fut.key] = (controller, case, list(draws))
        return fut

    def result(self, fut) -> list[dict]:
        """Return the rows of one evaluation.

        A task that failed (a worker, not a run) gives penalised rows with the reason and
        is counted in ``lost``.
        """
        controller, case, draws = self._jobs.pop(fut.key)
        try:
            rows = fut.result()
        except core.PROGRAMMING_ERRORS:  # a bug, not a lost worker: loudly
            raise
        except Exception as exc:          # the worker failed, not the run: recorded
            reason = f'worker failed: {type(exc).__name__}: {exc}'.replace('\n', ' ')
            rows = [{'case': case, 'controller': controller, 'draw': d, 'reason': reason,
                     'cost': 2.0 * tcore.PENALTY, 'feasible': False} for d in draws]
            self.lost.append(reason)
        fut.release()
        self.runs += len(rows)
        return rows

    def gather(self, futures):
        """Rows of each future, in the order given."""
        return [self.result(f) for f in futures]
