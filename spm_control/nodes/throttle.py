"""Throttled logging of message problems: counted by kind, each logged once a period at most."""
from __future__ import annotations

import math
import re
import time


class ReasonThrottle:
    """Count problems by kind and log each kind at most once per ``period`` seconds."""

    def __init__(self, logger, period: float = 1.0):
        self._logger = logger
        self._period = period
        self._last: dict[str, float] = {}
        self.counts: dict[str, int] = {}

    def warn(self, kind: str, text: str) -> None:
        """Count one problem of ``kind``; log ``text`` unless that kind was logged lately."""
        self.counts[kind] = self.counts.get(kind, 0) + 1
        now = time.monotonic()
        if now - self._last.get(kind, -math.inf) >= self._period:
            self._last[kind] = now
            self._logger.warning(f'{text} [{self.counts[kind]} so far]')


def problem_kind(exc: Exception) -> str:
    """Return a short key for a message problem: its text without the numbers."""
    return re.sub(r'[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?|nan|inf', '#', str(exc))[:40]
