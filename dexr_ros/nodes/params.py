"""Declaring parameters with descriptors, and accepting what `ros2 param set` really sends.

`ros2 param set /learner beta 10000` parses the value as YAML and sends an integer; `1e-3`
arrives as a string. A pre-set callback turns both into a double for double parameters (and a
whole 1e5 or 50000.0 into an integer for integer ones), so the descriptor's range check and the
node's validation then see the declared type. Validation (refuse with a
reason) runs in the on-set callback; state changes happen in the post-set callback only.
"""
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.parameter import Parameter


def float_param(node, name, default, description, low=None, high=None, read_only=False):
    rng = []
    if low is not None or high is not None:
        rng = [FloatingPointRange(from_value=float(-1e308 if low is None else low),
                                  to_value=float(1e308 if high is None else high), step=0.0)]
    desc = ParameterDescriptor(type=ParameterType.PARAMETER_DOUBLE, description=description,
                               floating_point_range=rng, read_only=read_only)
    return node.declare_parameter(name, float(default), desc).value


def int_param(node, name, default, description, low=None, high=None, read_only=True):
    rng = []
    if low is not None or high is not None:
        rng = [IntegerRange(from_value=int(-2 ** 62 if low is None else low),
                            to_value=int(2 ** 62 if high is None else high), step=0)]
    desc = ParameterDescriptor(type=ParameterType.PARAMETER_INTEGER, description=description,
                               integer_range=rng, read_only=read_only)
    return node.declare_parameter(name, int(default), desc).value


def str_param(node, name, default, description, choices=None, read_only=True):
    text = description + (f' (one of: {", ".join(choices)})' if choices else '')
    desc = ParameterDescriptor(type=ParameterType.PARAMETER_STRING, description=text,
                               read_only=read_only)
    value = node.declare_parameter(name, str(default), desc).value
    if choices and value not in choices:
        raise ValueError(f'parameter {name}={value!r} is not one of {", ".join(choices)}')
    return value


def task_param(node, default='PointMaze-MediumUMaze'):
    """The read-only 'task' parameter: a registered task id, gym:<EnvId> or module:callable,
    refused (ValueError, with the reason) if the core cannot build it."""
    from ..core.tasks import EXTERNAL_HELP, task_info
    value = str_param(node, 'task', default, f'task id: {EXTERNAL_HELP}')
    task_info(value)
    return value


def int_list_param(node, name, default, description, read_only=True):
    desc = ParameterDescriptor(type=ParameterType.PARAMETER_INTEGER_ARRAY,
                               description=description, read_only=read_only)
    return [int(v) for v in node.declare_parameter(name, list(default), desc).value]


def coerce_yaml_numbers(node):
    """Install the pre-set callback that lets a double parameter take 10000 or '1e-3', and an
    integer one 1e5 (a string to YAML) or 50000.0."""

    def pre_set(parameters):
        out = []
        for p in parameters:
            declared = node.get_parameter(p.name).type_ if node.has_parameter(p.name) else None
            if declared == Parameter.Type.DOUBLE and p.type_ in (Parameter.Type.INTEGER,
                                                                  Parameter.Type.STRING):
                try:
                    p = Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
                except ValueError:
                    pass  # left a string: the type check refuses it with rclpy's reason
            elif declared == Parameter.Type.INTEGER and p.type_ in (Parameter.Type.DOUBLE,
                                                                     Parameter.Type.STRING):
                try:
                    value = float(p.value)
                    if value.is_integer():
                        p = Parameter(p.name, Parameter.Type.INTEGER, int(value))
                except (ValueError, OverflowError):
                    pass  # not a whole number: the type check refuses it
            out.append(p)
        return out

    node.add_pre_set_parameters_callback(pre_set)


def refuse(reason):
    return SetParametersResult(successful=False, reason=reason)


def accept():
    return SetParametersResult(successful=True)


def tell_values(node, values):
    """Set declared parameters to the values the node already uses (restored after a respawn
    or --resume), so that `ros2 param get` tells them; node.telling_values is True meanwhile,
    for its post-set callback to change and record nothing. Returns the refused ones' reasons."""
    from rclpy.parameter import Parameter
    node.telling_values = True
    try:
        results = node.set_parameters([Parameter(k, value=v) for k, v in values.items()])
    finally:
        node.telling_values = False
    return [f'{k}: {r.reason}' for k, r in zip(values, results) if not r.successful]


def bool_param(node, name, default, description, read_only=True):
    desc = ParameterDescriptor(type=ParameterType.PARAMETER_BOOL, description=description,
                               read_only=read_only)
    return bool(node.declare_parameter(name, bool(default), desc).value)


def declare_options(node, options, defaults=None, choices=None, record_only=False):
    """Declare each run option (core/options.py) as a parameter, its descriptor from the
    option's help, type and range (read-only unless the option changes at runtime); returns
    {parameter: value}. defaults / choices: {parameter: ...} where this node differs.
    record_only: another node's options, held here read-only for this node's record."""
    defaults, choices = defaults or {}, choices or {}
    values = {}
    for o in options:
        default = defaults.get(o.param, o.default())
        read_only = record_only or not o.runtime
        help = o.help + (f' (as the {o.node} node started with it, for the run record; the '
                         f'{o.node} node acts on it)' if record_only else '')
        if isinstance(default, (tuple, list)):
            values[o.param] = int_list_param(node, o.param, list(default), help, read_only)
        elif isinstance(default, str):
            values[o.param] = str_param(node, o.param, default, help,
                                        choices.get(o.param, o.choices) or None, read_only)
        elif isinstance(default, int):
            values[o.param] = int_param(node, o.param, default, help, o.low, o.high,
                                        read_only)
        else:
            values[o.param] = float_param(node, o.param, default, help, o.low, o.high,
                                          read_only)
    return values
