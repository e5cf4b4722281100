"""A node's parameter table bound to the node: declare, validate on set, apply after set."""
from __future__ import annotations

import array

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.parameter import Parameter

from spm_control.nodes.parameters import TABLES, coerce, defaults


class NodeParameters:
    """A node's parameter table (:mod:`spm_control.nodes.parameters`) bound to the node.

    Declares every parameter (description, range, read-only) with its default from config/;
    a new value is checked in the on-set callback - its type and range, then ``check`` (the
    node's cross-checks, through the core's own validation) on the whole candidate set - and
    refused with the reason, the running values kept; once accepted it is applied in the
    post-set callback (``apply(names)``), never while it is being validated.
    ``values`` holds the applied values, as plain Python numbers, strings and lists.

    The parameters are declared with dynamic typing (so that ``-p rate_hz:=1000`` is the
    1000.0 it means), yet a double stays a double: an integer given for one - on the
    command line, in a params file, or by ``ros2 param set /spm_controller force_limit 150``
    - is stored as the double it stands for (150.0), ``ros2 param describe`` says double.
    """

    def __init__(self, node, table_name: str, check=None, apply=None):
        self._node = node
        self._specs = {p.name: p for p in TABLES[table_name]}
        self._check = check or (lambda cand: '')
        self._apply = apply
        values = {}
        for name, value in defaults(table_name).items():
            spec = self._specs[name]
            desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only,
                                       dynamic_typing=True)
            if spec.choices:
                desc.additional_constraints = 'one of ' + ', '.join(spec.choices)
            elif spec.lo is not None:
                desc.additional_constraints = f'in [{spec.lo:g}, {spec.hi:g}]'
            ignore_override = False
            if spec.kind in DOUBLE_KINDS:
                # what the command line or a params file gives, as its double: rclpy has no
                # public view of the overrides, so a first declaration reads it
                given = node.declare_parameter(name, value, ParameterDescriptor(
                    dynamic_typing=True))
                node.undeclare_parameter(name)
                value, ignore_override = as_declared_type(spec, given).value, True
            node.declare_parameter(name, value, desc, ignore_override)
            values[name] = coerce(spec, _plain(node.get_parameter(name).value))
        reason = self._check(values)
        if reason:
            raise ValueError(f'invalid parameters: {reason}')
        self.values = values
        node.add_pre_set_parameters_callback(self._on_pre_set)
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._on_applied)

    def _candidate(self, params) -> dict:
        cand = dict(self.values)
        for p in params:
            if p.name in self._specs:
                cand[p.name] = coerce(self._specs[p.name], _plain(p.value))
        return cand

    def _on_pre_set(self, params) -> list:
        return [as_declared_type(self._specs[p.name], p) if p.name in self._specs else p
                for p in params]

    def _on_set(self, params) -> SetParametersResult:
        try:
            reason = self._check(self._candidate(params))
        except ValueError as exc:
            reason = str(exc)
        if reason:
            self._node.get_logger().warning(f'parameters refused: {reason}')
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _on_applied(self, params) -> None:
        self.values = self._candidate(params)
        names = [p.name for p in params if p.name in self._specs]
        if self._apply and names:
            self._apply(names)


#: the table's double kinds and the parameter type each is stored as
DOUBLE_KINDS = {'double': Parameter.Type.DOUBLE, 'double[3]': Parameter.Type.DOUBLE_ARRAY,
                'double[6]': Parameter.Type.DOUBLE_ARRAY}


def as_declared_type(spec, param: Parameter) -> Parameter:
    """Return ``param``, an integer (array) given for a double kind as the double(s) it means."""
    if spec.kind == 'double' and param.type_ == Parameter.Type.INTEGER:
        return Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
    if spec.kind in ('double[3]', 'double[6]') and param.type_ == Parameter.Type.INTEGER_ARRAY:
        return Parameter(param.name, Parameter.Type.DOUBLE_ARRAY,
                         [float(v) for v in param.value])
    return param


def _plain(value):
    """Parameter value as plain Python (arrays of the rcl types become lists)."""
    if isinstance(value, (array.array, tuple)) or hasattr(value, 'tolist'):
        return list(value.tolist() if hasattr(value, 'tolist') else value)
    return value
