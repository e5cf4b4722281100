"""benchmarks/contact.py reports the peak force as |F|, not the largest component of F."""
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import contact  # noqa: E402


def test_the_peak_force_is_the_largest_magnitude():
    f = np.array([[0.0, 1.0, 0.0], [10.0 / math.sqrt(2), -10.0 / math.sqrt(2), 0.0]])
    assert math.isclose(contact.peak_force(f), 10.0)


def test_a_throw_at_the_wall_peaks_at_its_magnitude():
    _, f = contact.bounce(1e4, steps=150)
    assert math.isclose(contact.peak_force(f), np.linalg.norm(f, axis=1).max())
    assert contact.peak_force(f) > np.abs(f).max() * 1.2    # the default wall is at 45 deg
