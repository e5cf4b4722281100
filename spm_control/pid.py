"""Per-axis PID of eqs. (10), (12) with the filtered derivative of eq. (15) and anti-windup.

Control law (per axis, error e, output v before and u after the actuator model):

    v = K_P e + I + D
    D(s) = K_P T_D s / (1 + s T_D / N) applied to e (or to -y, "derivative on measurement")
    I    = (K_P / T_I) int e dt                       (stored as a force: gain-scaled)

Discretisation, for a sample time dt:

* derivative: backward Euler, ``D_k = (T_f D_{k-1} + K_P T_D (x_k - x_{k-1})) / (T_f + dt)``
  with ``T_f = T_D / N``; stable and free of ringing for every T_f / dt (Tustin rings when
  T_f < dt / 2), and its gain at the Nyquist frequency is bounded by K_P N;
* integral: backward Euler, ``I_k = I_{k-1} + K_P dt / T_I e_k``.

Anti-windup (Fig. 6), with the actuator model ``u = saturate(v)`` that the caller supplies
(the thrust limit, seen through gravity compensation and J_A^-T where needed):

* ``back_calculation``: ``I_k += dt / T_t (u_k - v_k)``, tracking time T_t
  (default sqrt(T_I T_D), Astrom and Hagglund's rule, T_I when T_D = 0);
* ``conditional``: the integral is not advanced on an axis that is saturated while its
  error would drive it further into saturation;
* ``off``.

``conditional`` is the default: the derivative kick of a set-point step saturates the
thrust far beyond the limit, and back-calculation then winds the integrator *backwards*
until v = u, an offset that a long T_I (100-200 s in Table 1) takes minutes to undo.

Edge cases (decided as control_toolbox's users asked): ``dt <= 0`` or non-finite ``dt``,
error or measurement leaves the state untouched and returns the last output; a gain change
never makes the integral term jump; ``reset`` seeds the derivative so that the next update
has no derivative kick.  The derivative acts on the error by default, as eq. (12) is
written (it is what produces the saturating thrust peaks the paper reports at the step);
``derivative='measurement'`` removes the set-point kick.  All quantities are arrays of 3.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

ANTIWINDUP_MODES = ('back_calculation', 'conditional', 'off')
DERIVATIVE_MODES = ('error', 'measurement')


def _triple(name: str, value) -> tuple:
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f'{name} must be 3 numbers, got {value!r}') from exc
    if arr.size == 1:
        arr = np.repeat(arr, 3)
    if arr.size != 3:
        raise ValueError(f'{name} must have 3 values (one per axis), got {arr.size}')
    return tuple(float(v) for v in arr)


@dataclasses.dataclass(frozen=True)
class PidGains:
    """Gains of eq. (12) per axis: K_P [N/m or N m/rad], T_I [s] (inf: no integral), T_D [s]."""

    kp: tuple
    ti: tuple
    td: tuple
    n: float = 10.0

    def __post_init__(self):
        kp, ti, td = _triple('kp', self.kp), _triple('ti', self.ti), _triple('td', self.td)
        for i in range(3):
            if not (math.isfinite(kp[i]) and kp[i] >= 0.0):
                raise ValueError(f'kp[{i}] must be finite and >= 0, got {kp[i]}')
            if not (ti[i] > 0.0):           # also refuses NaN; +inf means no integral action
                raise ValueError(f'ti[{i}] must be > 0 s (inf for none), got {ti[i]}')
            if not (math.isfinite(td[i]) and td[i] >= 0.0):
                raise ValueError(f'td[{i}] must be finite and >= 0 s, got {td[i]}')
        n = float(self.n)
        if not (math.isfinite(n) and n > 0.0):
            raise ValueError(f'derivative filter N must be finite and > 0, got {n}')
        object.__setattr__(self, 'kp', kp)
        object.__setattr__(self, 'ti', ti)
        object.__setattr__(self, 'td', td)
        object.__setattr__(self, 'n', n)


@dataclasses.dataclass(frozen=True)
class PidConfig:
    """Gains plus the anti-windup and derivative options (validated, frozen)."""

    gains: PidGains
    antiwindup: str = 'conditional'
    tracking_time: float | None = None      # [s]; None: sqrt(T_I T_D) per axis
    derivative: str = 'error'

    def __post_init__(self):
        if self.antiwindup not in ANTIWINDUP_MODES:
            raise ValueError(f'antiwindup must be one of {ANTIWINDUP_MODES}, '
                             f'got {self.antiwindup!r}')
        if self.derivative not in DERIVATIVE_MODES:
            raise ValueError(f'derivative must be one of {DERIVATIVE_MODES}, '
                             f'got {self.derivative!r}')
        if self.tracking_time is not None and not (math.isfinite(self.tracking_time)
                                                   and self.tracking_time > 0.0):
            raise ValueError(f'tracking_time must be finite and > 0 s, got {self.tracking_time}')

    def tracking_times(self) -> np.ndarray:
        """Back-calculation time constant T_t per axis [s]."""
        if self.tracking_time is not None:
            return np.full(3, self.tracking_time)
        ti, td = np.array(self.gains.ti), np.array(self.gains.td)
        tt = np.where(td > 0.0, np.sqrt(ti * np.where(td > 0.0, td, 1.0)), ti)
        return np.where(np.isfinite(tt), tt, 1e9)


def _identity(v):
    return v


class Pid:
    """Three independent PID axes (eq. 12 / 14) with the filtered derivative of eq. (15)."""

    def __init__(self, config: PidConfig):
        self.config = config
        self._set_constants(config)
        self.integral = np.zeros(3)          # I, in output units
        self.derivative = np.zeros(3)        # D, in output units
        self.proportional = np.zeros(3)
        self.output = np.zeros(3)            # u, after the actuator model
        self.output_unsat = np.zeros(3)      # v, before it
        self.saturated = np.zeros(3, dtype=bool)
        self._x_prev = None                  # signal the derivative acts on, last sample

    def _set_constants(self, config: PidConfig) -> None:
        g = config.gains
        self.kp, self.ti, self.td = np.array(g.kp), np.array(g.ti), np.array(g.td)
        self.tf = self.td / g.n
        self.tt = config.tracking_times()

    def set_config(self, config: PidConfig) -> None:
        """Change gains or options; the integral and derivative terms carry over (no jump)."""
        self.config = config
        self._set_constants(config)

    def reset(self, error=None, measurement=None, integral=None) -> None:
        """Clear the state; seed the derivative with this sample so the next step has no kick."""
        self.integral = np.zeros(3) if integral is None else np.array(integral, dtype=float)
        self.derivative = np.zeros(3)
        self.saturated = np.zeros(3, dtype=bool)
        self._x_prev = None
        if error is not None:
            x = self._deriv_input(np.asarray(error, dtype=float), measurement)
            if np.all(np.isfinite(x)):
                self._x_prev = x
                self.proportional = self.kp * np.asarray(error, dtype=float)
                self.output_unsat = self.proportional + self.integral
                self.output = self.output_unsat.copy()

    def _deriv_input(self, error, measurement):
        if self.config.derivative == 'measurement' and measurement is not None:
            return -np.asarray(measurement, dtype=float)
        return error

    def update(self, error, dt: float, measurement=None, saturate=None) -> np.ndarray:
        """Advance one sample: returns u = saturate(v) [output units].

        error: (3,) set point minus measurement; dt [s]; measurement: (3,) for
        ``derivative='measurement'``; saturate: the actuator model in output units
        (identity when None).  Invalid dt or non-finite input: state untouched, last u.
        """
        e = np.asarray(error, dtype=float)
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0.0) \
                or e.shape != (3,) or not np.all(np.isfinite(e)):
            return self.output
        x = self._deriv_input(e, measurement)
        if not np.all(np.isfinite(x)):
            return self.output
        if self._x_prev is None:
            self._x_prev = x
        self.derivative = (self.tf * self.derivative
                           + self.kp * self.td * (x - self._x_prev)) / (self.tf + dt)
        self._x_prev = x
        self.proportional = self.kp * e
        step = np.where(np.isfinite(self.ti), self.kp * dt / self.ti, 0.0) * e
        integral = self.integral + step
        v = self.proportional + integral + self.derivative
        sat = _identity if saturate is None else saturate
        u = np.asarray(sat(v), dtype=float)
        excess = u - v
        self.saturated = np.abs(excess) > 1e-9 * (1.0 + np.abs(v))
        mode = self.config.antiwindup
        if mode == 'back_calculation':
            integral = integral + dt / self.tt * excess
        elif mode == 'conditional':
            # saturated and the error pushes further into the limit: do not integrate
            hold = self.saturated & (np.sign(e) == -np.sign(excess))
            integral = np.where(hold, self.integral, integral)
        self.integral = integral
        self.output_unsat = v
        self.output = u
        return u

    def bumpless(self, target_output, error, measurement=None) -> None:
        """Re-initialise so that the output now equals ``target_output`` (controller switch)."""
        e = np.asarray(error, dtype=float)
        self.reset(error=e, measurement=measurement)
        self.integral = np.asarray(target_output, dtype=float) - self.kp * e
        self.output_unsat = np.asarray(target_output, dtype=float).copy()
        self.output = self.output_unsat.copy()
