"""Which plant run a joint_states belongs to: its stamp and the latched plant_status's run_id.

joint_states carries no run id (its ``header.frame_id`` is empty, as REP 105 tools expect).
The plant names every start and every reset a new run in ``plant_status.run_id`` (latched,
reliable, published at the run's start before its first state) and starts each run at sim
time 0.  A reader follows one run at a time with :class:`RunFollower`:

- a status naming another run *announces* it, with the sim time it was published at;
- the announced run begins at the first state that cannot be the followed run's: its stamp
  goes back (older than the last one followed), or is not after the announcement's sim time,
  or the announcement is not before the last state followed (the new run is already past
  it).  A state of the followed run still in flight when the announcement comes has a stamp
  beyond the last one and beyond the new run's: it is taken as the followed run's.  When
  the followed run is still at its announcement's sim time (a reset one step into a run), a
  state just after it may be either run's: it starts the new run, and a state that then goes
  back to the announcement's time starts it again there (the old run's state was in flight);
  the first state after that decides;
- without an announcement a stamp going back is no new run: a stale or reordered state,
  ignored.  A state that comes before its run's status (the two topics are not ordered) is
  ignored, and the next state after the status starts the run: the plant holds its brakes
  until the run's first command, so nothing moves meanwhile; in lockstep the plant re-sends
  the unanswered state and the run starts at that same state (deterministic).

Nothing here reads a wall clock: a paused machine (lockstep) changes no decision.  A reader
that sees states before any status follows an unnamed run (``''``) and takes the first
status's run id as its name.  A status naming a run followed before is old news (a late
status of a replaced plant): ignored.
"""
from __future__ import annotations

import math

#: what a state is to the run followed
NEW, STEP, RESEND, STALE = 'new', 'step', 'resend', 'stale'
#: runs remembered as replaced (a late status naming one is ignored)
OLD_RUNS = 16


def stamp_ns(sim_time: float) -> int:
    """Return the stamp [ns] of a sim time [s], rounded as the plant stamps its states."""
    return int(round(sim_time * 1e9))


class RunFollower:
    """One plant run at a time, from the states' stamps [ns] and the statuses' run ids."""

    def __init__(self):
        self.run: str | None = None        # the run followed; '' unnamed; None before a state
        self.last: int | None = None       # stamp of the last state followed [ns]
        self.announced: tuple[str, int] | None = None   # (run id, its status's stamp [ns])
        self.old: list[str] = []           # runs replaced, newest last
        self.undecided: int | None = None  # started by an ambiguous state: its status's stamp

    def on_status(self, run_id: str, sim_time: float) -> bool:
        """Take a plant_status (its run id, its sim time [s]); return True if it names a run.

        A new run is announced (the next state that is not the followed run's starts it); the
        followed run's own status cancels an announcement; an unnamed run takes its name.
        """
        if run_id == self.run or run_id in self.old or not run_id:
            if run_id == self.run:
                self.announced = None
            return False
        if not math.isfinite(sim_time * 1e9):
            raise ValueError(f'plant_status sim_time {sim_time!r} s is no time')
        if self.run == '':                 # states before any status: this is their run
            self.run = run_id
            self.announced = None
            return True
        self.announced = (run_id, stamp_ns(sim_time))
        return False

    def on_state(self, stamp: int) -> str:
        """Return what the state of ``stamp`` [ns] is: NEW (a run starts), STEP, RESEND, STALE."""
        if self.run is None:
            self.run = self.announced[0] if self.announced else ''
            self.announced = None
            self.last = stamp
            return NEW
        if self.announced is not None:
            run, at = self.announced
            if stamp < self.last or stamp <= at or at >= self.last:
                self.old = (self.old + [self.run])[-OLD_RUNS:]
                self.undecided = at if stamp > at == self.last else None
                self.run, self.announced, self.last = run, None, stamp
                return NEW
        if self.undecided is not None:
            at, self.undecided = self.undecided, None
            if stamp <= at:                # the run's real start: the state before was old
                self.last = stamp
                return NEW
        if stamp < self.last:
            return STALE
        if stamp == self.last:
            return RESEND
        self.last = stamp
        return STEP
