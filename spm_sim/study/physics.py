"""The physics a run depends on, sent with every task (a worker never reads its config/)."""
from __future__ import annotations

import dataclasses
import hashlib
import json

import numpy as np

from spm_control.config import RobotModel, case_studies, controller_parameters, default_robot


@dataclasses.dataclass(frozen=True, eq=False)
class Physics:
    """The nominal robot, the cases and the controller parameters of a study, as data.

    Read once where the study starts (:func:`physics_from_config`) and sent with every task,
    so every worker simulates the same robot whatever its own ``config/`` holds.  ``cases``:
    {name: phi_D [deg] (3,)}; ``step_time`` [s]; ``params``: the ``spm_controller``
    parameters (spm.yaml) with the thrust limit ``force_limit`` [N] of robot.yaml.
    """

    robot: RobotModel
    cases: dict
    step_time: float
    params: dict

    def set_point(self, case: str) -> np.ndarray:
        """Set point phi_D [rad] of ``case``."""
        if case not in self.cases:
            raise ValueError(f'case must be one of {sorted(self.cases)}, got {case!r}')
        return np.radians(np.asarray(self.cases[case], dtype=float))

    def with_gains(self, controller: str, gains: dict) -> 'Physics':
        """Return a copy whose ``controller`` has ``gains`` instead (its other parameters kept).

        ``gains``: {name: value} as the controller node reads them, e.g. C1-C3's {kp, ti, td:
        (3,)}, C5's {natural_frequency, damping_ratio: (3,)}; a name the controller does not
        have is a ValueError.
        """
        own = dict(self.params[controller])
        unknown = sorted(set(gains) - set(own))
        if unknown:
            raise ValueError(f'{controller} has no gains {unknown}; its parameters: {sorted(own)}')
        for k, v in gains.items():
            own[k] = ([float(x) for x in v] if isinstance(v, (list, tuple, np.ndarray))
                      else float(v))
        return dataclasses.replace(self, params={**self.params, controller: own})

    def as_plain(self) -> dict:
        """Return everything as JSON-ready lists, numbers and strings (the hashed content)."""
        return {'robot': _plain(self.robot), 'cases': _plain(self.cases),
                'step_time': float(self.step_time), 'params': _plain(self.params)}

    def digest(self) -> str:
        """SHA-256 of :meth:`as_plain` (floats in full precision, keys sorted)."""
        text = json.dumps(self.as_plain(), sort_keys=True, separators=(',', ':'))
        return hashlib.sha256(text.encode()).hexdigest()


def _plain(x):
    """Dataclasses, arrays, tuples, dicts as plain JSON values (floats exact)."""
    if dataclasses.is_dataclass(x):
        return {f.name: _plain(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (bool, str)) or x is None:
        return x
    if isinstance(x, (int, np.integer)):
        return int(x)
    return float(x)


def physics_from_config() -> Physics:
    """Return the physics of ``config/`` (robot.yaml, cases.yaml, spm.yaml's controller)."""
    robot = default_robot()
    cases, step_time = case_studies()
    params = controller_parameters()
    return Physics(robot=robot, cases=dict(cases), step_time=float(step_time), params=params)
