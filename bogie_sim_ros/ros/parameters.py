"""The node's ROS parameters: declared from the schema, checked with the schema's reasons.

Every entry of :data:`~bogie_sim_ros.physics.params.PARAMETERS` is a ROS parameter of the same
name, declared with a typed default and a descriptor (unit, range, choices). Values given at
start-up (``--params-file``, ``-p``) are validated with the schema before rclpy sees them, and
every later change is checked by :func:`accept_parameters`, so that a refused value gets the same
one-line reason as the offline CLI would give.
"""
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter

from ..physics.errors import ConfigError
from ..physics.params import MODEL_DEFAULTS, PARAMETERS, resolve_params, validate_value
from .util import descriptor_for, plain_value, ros_parameter, ros_type_for

__all__ = ['accept_parameters', 'declare_simulation_parameters']

# Parameters rclpy declares by itself, and prefixes that configure rclpy rather than us.
_ROS_OWN_PARAMETERS = ('use_sim_time', 'start_type_description_service')
_ROS_OWN_PREFIXES = ('qos_overrides.',)


def _checked_overrides(node, sources: dict) -> dict:
    """Validate the node's parameter overrides (files, ``-p``) with the schema, in place.

    Returns {name: canonical value} of the ones that are ours. rclpy would otherwise report a
    wrong type with its own wording, refuse ``25`` for a double (YAML writes whole numbers
    without a point; the offline CLI accepts them), and silently ignore a misspelt key. An
    empty list, as ``ros2 param dump`` writes it (``times: []``), reaches us as no value (rcl's
    parser gives it no type): it is taken as the empty list it was.

    Why the private ``Node._parameter_overrides``: a misspelt key is found only by listing the
    names given, and Jazzy's rclpy has no public accessor for them (``list_parameters`` and
    ``get_parameters_by_prefix`` see declared parameters only; ``declare_parameter`` takes an
    override of a wrong type with rclpy's own wording, or raises on it). Declaring every
    override automatically (``automatically_declare_parameters_from_overrides``) would list
    them, but refuses exactly the typeless empty lists ``ros2 param dump`` writes. The
    attribute is read with ``getattr``: if it ever goes away, declaration still works and only
    these one-line messages and the misspelt-key check are lost.
    """
    overrides = getattr(node, '_parameter_overrides', None)
    if not isinstance(overrides, dict):
        return {}
    checked = {}
    for name, param in list(overrides.items()):
        if name in _ROS_OWN_PARAMETERS or name.startswith(_ROS_OWN_PREFIXES):
            continue
        source = sources.get(name)
        raw = plain_value(param.value)
        spec = PARAMETERS.get(name)
        if raw is None and spec is not None and spec.kind.endswith('_array'):
            raw = []
        try:
            # validate_value also refuses unknown names, suggesting the closest one
            value = validate_value(name, raw)
        except ConfigError as exc:
            raise ConfigError(f'{source}: {exc}' if source else str(exc)) from None
        if spec.kind == 'float_or_array' and isinstance(raw, (int, float)):
            value = float(raw)
        if value == [] and spec.kind.endswith('_array'):
            # rclpy would type an empty override from its value (a byte array) and refuse it:
            # declared from its type instead (declare_simulation_parameters)
            del overrides[name]
        else:
            overrides[name] = ros_parameter(spec, value)
        checked[name] = value
    return checked


def declare_simulation_parameters(node, sources: dict) -> dict:
    """Declare every parameter of :data:`PARAMETERS` on ``node``.

    Parameters
    ----------
    node : rclpy.node.Node
        The node; its overrides (files, ``-p``) are validated first.
    sources : dict
        {parameter name: parameter file}: a refused value names the file it came from.

    Returns
    -------
    dict
        The given (non-default) values, canonical, {name: value}.

    Raises
    ------
    ConfigError
        A given value is invalid (one line, with the file when known).
    """
    overrides = _checked_overrides(node, sources)
    model = overrides.get('model', PARAMETERS['model'].default)
    # What the run uses where a value not given follows from others (a named
    # adhesion.characteristic's set, the wake margin bounded by the publish period): declared
    # so, `ros2 param get` shows the value in use, not the schema's default.
    resolved = resolve_params(overrides)
    for name, spec in PARAMETERS.items():
        default = spec.default if spec.default is not None else MODEL_DEFAULTS[model][name]
        if name not in overrides:
            default = resolved[name]
        descriptor = descriptor_for(spec, default)
        if isinstance(default, list) and not default:
            # An empty list carries no element type: declare the type, then set [] so that
            # `ros2 param get` shows an empty array rather than "not set".
            param = node.declare_parameter(name, ros_type_for(spec), descriptor)
            if param.type_ == Parameter.Type.NOT_SET:
                node.set_parameters([Parameter(name, ros_type_for(spec), [])])
        elif spec.kind == 'float_or_array':
            node.declare_parameter(name, list(default), descriptor)
        else:
            node.declare_parameter(name, default, descriptor)
        if overrides.get(name) == [] and plain_value(node.get_parameter(name).value) != []:
            node.set_parameters([Parameter(name, ros_type_for(spec), [])])
    return overrides


def _node_rule(name: str, value, running: bool) -> str | None:
    """Return the node's reason to refuse a change, or None (values are the schema's to check)."""
    if name == 'use_sim_time':
        if value:
            return ('use_sim_time must stay false: the simulator is the clock source '
                    '(it publishes /clock)')
        return None
    spec = PARAMETERS.get(name)
    if running and spec is not None and not spec.runtime:
        try:
            validate_value(name, value)   # a bad value is told why it is bad, first
        except ConfigError as exc:
            return str(exc)
        return (f"parameter '{name}' cannot be changed while the simulation runs; "
                f'restart the node with the new value')
    return None


def _as_declared(spec, raw, value) -> Parameter:
    """Return the checked ``value`` as a Parameter of the type it is declared with.

    An integer given for a double (``cleaning_energy:=2000``) becomes a double, as it does
    from a parameter file; a bare number for a one-or-per-wheelset value stays a double.
    """
    if spec.kind == 'float_or_array' and isinstance(raw, (int, float)):
        value = float(raw)
    return ros_parameter(spec, value)


def accept_parameters(parameters, running: bool, apply=None):
    """Check a parameter change once: the node's rules, then the schema.

    Parameters
    ----------
    parameters : list of rclpy.parameter.Parameter
        The requested values, all or none accepted.
    running : bool
        The simulation runs: only parameters the schema marks ``runtime`` may change.
    apply : callable, optional
        While running, ``apply({name: value}) -> {name: canonical value}`` hands the changes
        to the simulation (``Simulation.set_runtime_parameters`` on its thread), which checks
        them with the schema and raises ConfigError to refuse; before the start the values
        are checked with :func:`validate_value` alone.

    Returns
    -------
    (SetParametersResult, list of Parameter)
        The verdict, and on success the parameters as rclpy should store them (ours in their
        declared type, others untouched).
    """
    changes = {}
    for param in parameters:
        raw = plain_value(param.value)
        reason = _node_rule(param.name, raw, running)
        if reason is not None:
            return SetParametersResult(successful=False, reason=reason), []
        if param.name in PARAMETERS:
            changes[param.name] = raw
    try:
        if running and changes and apply is not None:
            values = apply(changes)
        else:
            values = {name: validate_value(name, raw) for name, raw in changes.items()}
    except ConfigError as exc:
        return SetParametersResult(successful=False, reason=str(exc)), []
    converted = [param if param.name not in changes else
                 _as_declared(PARAMETERS[param.name], changes[param.name], values[param.name])
                 for param in parameters]
    return SetParametersResult(successful=True), converted
