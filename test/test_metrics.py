"""Step metrics on synthetic responses whose answers are known by hand."""
import math

import numpy as np
import pytest

from spm_control.metrics import step_metrics


def test_first_order_response():
    t = np.arange(0, 5, 1e-3)
    tau = 0.2
    resp = np.where(t < 0.5, 0.0, 1.0 - np.exp(-(t - 0.5) / tau))
    phi = np.column_stack([resp * 0.3, resp * -0.2, resp * 0.1])
    m = step_metrics(t, phi, [0.3, -0.2, 0.1], np.zeros_like(phi), 0.5)
    # within 2 % of the final value after tau * ln(50) (final value ~ set point here)
    assert m['settling_time'] == pytest.approx(tau * math.log(50), abs=2e-3)
    assert m['overshoot'] == 0.0
    assert m['final_error'] < 1e-9


def test_overshoot_and_final_error():
    t = np.arange(0, 3, 1e-3)
    x = np.where(t < 0.5, 0.0, 1.0 + 0.25 * np.exp(-(t - 0.5) * 3) * np.sin((t - 0.5) * 10))
    phi = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    thrust = np.column_stack([np.where(t < 0.6, 100.0, 10.0)] * 3)
    m = step_metrics(t, phi, [1.0, 0.0, 0.0], thrust, 0.5)
    assert m['overshoot'] == pytest.approx(np.max(x) - 1.0, rel=1e-9)
    assert m['peak_force'] == 100.0
    assert m['early_impulse'] == pytest.approx(3 * (100 * 0.1), rel=1e-2)
    assert m['final_error'] == pytest.approx(abs(1.0 - x[-1]))


def test_no_samples_after_step_refused():
    with pytest.raises(ValueError, match='no samples after the step'):
        step_metrics([0.0, 0.1], np.zeros((2, 3)), [0, 0, 0], np.zeros((2, 3)), 1.0)
