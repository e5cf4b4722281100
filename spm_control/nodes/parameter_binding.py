"""A node's parameter table bound to the node: declare, validate on set, apply after set."""
from __future__ import annotations

import array

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult

from spm_control.nodes.parameters import TABLES, coerce, defaults


class NodeParameters:
    """A node's parameter table (:mod:`spm_control.nodes.parameters`) bound to the node.

    Declares every parameter (description, range, read-only) with its default from config/;
    a new value is checked in the on-set callback - its type and range, then ``check`` (the
    node's cross-checks, through the core's own validation) on the whole candidate set - and
    refused with the reason, the running values kept; once accepted it is applied in the
    post-set callback (``apply(names)``), never while it is being validated.
    ``values`` holds the applied values, as plain Python numbers, strings and lists.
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
            node.declare_parameter(name, value, desc)
            values[name] = coerce(spec, _plain(node.get_parameter(name).value))
        reason = self._check(values)
        if reason:
            raise ValueError(f'invalid parameters: {reason}')
        self.values = values
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._on_applied)

    def _candidate(self, params) -> dict:
        cand = dict(self.values)
        for p in params:
            if p.name in self._specs:
                cand[p.name] = coerce(self._specs[p.name], _plain(p.value))
        return cand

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


def _plain(value):
    """Parameter value as plain Python (arrays of the rcl types become lists)."""
    if isinstance(value, (array.array, tuple)) or hasattr(value, 'tolist'):
        return list(value.tolist() if hasattr(value, 'tolist') else value)
    return value
