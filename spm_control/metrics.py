"""Step-response metrics of a case study (no ROS): settling time, overshoot, effort."""
from __future__ import annotations

import numpy as np

#: settling band, as a fraction of each axis' step size
SETTLING_BAND = 0.02


def step_metrics(t, phi, phi_d, thrust, step_time: float, band: float = SETTLING_BAND) -> dict:
    """Metrics of a step response in task space.

    t (n,) [s]; phi (n, 3) measured [rad]; phi_d (3,) set point [rad]; thrust (n, 3) applied
    [N]; step_time [s].  An axis whose step is below 10 % of the largest is judged against the
    band of the largest step (its motion is coupling, not a step of its own).

    * ``settling_time`` [s]: from the step until every axis stays within ``band`` of its step
      size around its own final value;
    * ``overshoot``: worst excursion past the set point, as a fraction of the step (axes with a
      step of their own);
    * ``peak_force`` [N]: largest |thrust| after the step;
    * ``final_error`` [rad]: worst |set point - final value|;
    * ``early_impulse`` [N s]: integral of the summed |thrust| over the first 0.1 s after
      the step (the "effort in the first instants" of Sect. 5.2);
    * ``rms_error`` [rad]: root mean square of the task error after the step.
    """
    t = np.asarray(t, dtype=float)
    phi = np.asarray(phi, dtype=float)
    phi_d = np.asarray(phi_d, dtype=float)
    thrust = np.asarray(thrust, dtype=float)
    after = t >= step_time
    if not np.any(after):
        raise ValueError(f'no samples after the step at {step_time} s')
    k0 = int(np.argmax(after))
    start = phi[max(k0 - 1, 0)]
    step = phi_d - start
    big = np.abs(step).max()
    own = np.abs(step) >= 0.1 * big
    widths = band * np.where(own, np.abs(step), big)
    final = phi[-1]
    outside = np.abs(phi[after] - final) > widths
    t_after = t[after]
    settle = 0.0
    if np.any(outside):
        last = np.flatnonzero(outside.any(axis=1))[-1]
        settle = float(t_after[min(last + 1, len(t_after) - 1)] - step_time)
    past = (phi[after] - phi_d) * np.sign(step)
    overshoot = float(max(0.0, np.max(np.where(own, past / np.where(own, np.abs(step), 1.0),
                                               -np.inf))))
    early = (t >= step_time) & (t <= step_time + 0.1)
    te = t[early]
    impulse = float(np.trapezoid(np.abs(thrust[early]).sum(axis=1), te)) if te.size > 1 else 0.0
    err = phi[after] - phi_d
    return {
        'settling_time': settle,
        'overshoot': overshoot,
        'peak_force': float(np.abs(thrust[after]).max()),
        'final_error': float(np.abs(phi_d - final).max()),
        'early_impulse': impulse,
        'rms_error': float(np.sqrt(np.mean(err**2))),
        'settled': bool(settle < t[-1] - step_time - 1e-9),
    }
