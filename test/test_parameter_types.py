"""A double parameter stays a double: ``ros2 param set /spm_controller force_limit 150``.

The request is the one ``ros2 param set`` sends for ``150`` (SetParameters, ParameterValue of
type PARAMETER_INTEGER), to real node processes; then GetParameters and DescribeParameters
say double.  Every double parameter of every node: the settable ones by SetParameters, the
read-only ones by an integer on the command line (``-p rate_hz:=1000``).
"""
import math

import pytest

rclpy = pytest.importorskip('rclpy')
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue  # noqa
from rcl_interfaces.srv import (DescribeParameters, GetParameters,  # noqa: E402
                                SetParameters)

from spm_control.nodes.parameters import TABLES, defaults  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]

EXE = {'spm_plant': 'plant', 'spm_controller': 'controller', 'spm_commander': 'commander',
       'spm_kinematics': 'kinematics', 'spm_visualizer': 'visualizer'}
DOUBLE = {'double': ParameterType.PARAMETER_DOUBLE,
          'double[3]': ParameterType.PARAMETER_DOUBLE_ARRAY,
          'double[6]': ParameterType.PARAMETER_DOUBLE_ARRAY}
#: no integer value passes the node's own checks (an integer stroke is no reachable pose)
NO_INTEGER = {('spm_plant', 'initial_strokes')}


def _no_integer(node, p) -> bool:
    """True when no integer can be a valid value of p (the node's checks, or its range)."""
    return (node, p.name) in NO_INTEGER or (p.lo is not None and math.ceil(p.lo) > p.hi)


def test_every_node_with_doubles_is_covered():
    with_doubles = {n for n, t in TABLES.items() if any(p.kind in DOUBLE for p in t)}
    assert with_doubles == set(EXE)


def _integer(p, value) -> int:
    """An integer near ``value`` within the parameter's range."""
    lo = -math.inf if p.lo is None else p.lo
    hi = math.inf if p.hi is None else p.hi
    return int(min(max(round(value), math.ceil(lo)), math.floor(min(hi, 2**62))))


def _integers(p, value):
    return [_integer(p, v) for v in value] if p.kind != 'double' else _integer(p, value)


def _integer_msg(name, value) -> ParameterMsg:
    """What ``ros2 param set <node> <name> <value>`` sends for an integer (array)."""
    if isinstance(value, list):
        pv = ParameterValue(type=ParameterType.PARAMETER_INTEGER_ARRAY, integer_array_value=value)
    else:
        pv = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    return ParameterMsg(name=name, value=pv)


def _call(ros_node, client, request, what):
    assert client.wait_for_service(timeout_sec=60.0), f'{what}: no service'
    future = client.call_async(request)
    assert ros_node.spin_until(future.done, 30.0), f'{what}: no answer'
    return future.result()


@pytest.mark.parametrize('node', sorted(EXE))
def test_an_integer_for_a_double_is_stored_as_a_double(node, start_node, ros_node):
    specs = [p for p in TABLES[node] if p.kind in DOUBLE]
    values = defaults(node)
    fixed = [p for p in specs if p.read_only]
    settable = [p for p in specs if not p.read_only]
    args = ['--ros-args', *(w for p in fixed for w in
                            ('-p', f'{p.name}:={_integers(p, values[p.name])}'.replace(' ', '')))]
    if node == 'spm_plant':
        args += ['-p', 'mode:=lockstep']                      # quiet: no 1 kHz stream
    proc = start_node(EXE[node], args)
    srv = f'/{node}/'
    set_client = ros_node.create_client(SetParameters, srv + 'set_parameters')
    get_client = ros_node.create_client(GetParameters, srv + 'get_parameters')
    describe = ros_node.create_client(DescribeParameters, srv + 'describe_parameters')
    outcome = {}
    for p in settable:
        value = _integers(p, values[p.name])
        res = _call(ros_node, set_client, SetParameters.Request(
            parameters=[_integer_msg(p.name, value)]), f'{node} set {p.name}')
        outcome[p.name] = (res.results[0].successful, res.results[0].reason, value)
    names = [p.name for p in specs]
    got = _call(ros_node, get_client, GetParameters.Request(names=names), f'{node} get')
    desc = _call(ros_node, describe, DescribeParameters.Request(names=names), f'{node} describe')
    assert proc.alive(), proc.log()[-2000:]
    for p, value, d in zip(specs, got.values, desc.descriptors):
        assert value.type == DOUBLE[p.kind], (p.name, value, proc.log()[-2000:])
        assert d.type == DOUBLE[p.kind], (p.name, d)
        stored = list(value.double_array_value) if p.kind != 'double' else value.double_value
        if p.read_only:
            assert stored == _integers(p, values[p.name]), p.name
            continue
        ok, reason, sent = outcome[p.name]
        if _no_integer(node, p):
            assert not ok and reason, (p.name, reason)
            assert stored == values[p.name], p.name                 # the old value kept
        else:
            assert ok, (p.name, sent, reason)
            assert stored == sent, p.name
