"""The Examples of the core's public functions run (numpydoc sections; make check runs them)."""
import doctest
import importlib

import pytest

#: the core modules whose public functions carry Examples: kinematics, dynamics, impedance,
#: the contact law (its public side), the PID
MODULES = ['spm_control.kinematics', 'spm_control.dynamics', 'spm_control.impedance',
           'spm_sim.contact', 'spm_control.pid']
#: functions whose docstring must hold an Examples block
DOCUMENTED = {
    'spm_control.kinematics': ['cardan_rotation', 'cardan_angles', 'base_rotation',
                               'rate_matrix', 'actuator_strokes', 'ipk', 'analytic_jacobian',
                               'dpk'],
    'spm_control.dynamics': ['gravity_forces', 'mass_matrix'],
    'spm_control.impedance': ['rotation_error'],
    'spm_sim.contact': ['contact_force'],
    'spm_control.pid': ['Pid'],
}


@pytest.mark.parametrize('name', MODULES)
def test_the_examples_of_the_module_hold(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0, result
    assert result.attempted > 0


@pytest.mark.parametrize('module, func', [(m, f) for m, fs in DOCUMENTED.items() for f in fs])
def test_the_public_function_has_numpydoc_sections(module, func):
    doc = getattr(importlib.import_module(module), func).__doc__
    assert 'Examples\n    --------' in doc and '>>> ' in doc, func
    assert 'Parameters\n    ----------' in doc, func
