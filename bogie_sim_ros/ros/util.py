"""Small ROS-side helpers of the node: time stamps, frames, parameter descriptors.

Kept apart from the node (:mod:`.node`) so that they can be unit-tested without starting a
node, and reused by the example controller and the tests.
"""
import array
import math

from builtin_interfaces.msg import Time
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..physics.params import ParamSpec, unit_text

__all__ = [
    'COMMAND_QOS',
    'COMMAND_RECORD_QOS',
    'STATE_QOS',
    'STATE_RECORD_QOS',
    'angular_velocity_from_rates',
    'descriptor_for',
    'plain_value',
    'quaternion_from_roll_spin_yaw',
    'ros_parameter',
    'ros_type_for',
    'seconds_from_stamp',
    'stamp_from_seconds',
]

# State topics are meant for `ros2 topic echo`, `ros2 bag record`, PlotJuggler and controllers:
# reliable/volatile is matched by reliable and best-effort subscribers alike. The depth is what
# makes reliable mean no sample lost: a sample the transport drops (a reader's shared-memory
# queue full on a busy machine) is sent again only when the reader asks, in answer to the
# writer's next heartbeat, and only while the writer still holds it. Fast DDS heartbeats every
# 3 s (WriterTimes.heartbeat_period), more often at high byte rates (piggybacked), so the
# history must span more than that: 1000 samples are 10 s at the default 100 Hz. It costs
# about 6 MB of memory for the four-axle node (45 topics).
STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

# Commands: only the newest value matters (latest wins), and a best-effort subscription is
# matched by both reliable and best-effort publishers; a lost sample is superseded by the next.
COMMAND_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)

# Readers that keep every message (a recording, the graded run over ROS): state reliable as it
# is published, with deep queues so none is lost; commands best effort, because a reliable reader
# does not match the best-effort publishers commands often come from (a best-effort one matches
# both).
STATE_RECORD_QOS = STATE_QOS
COMMAND_RECORD_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000,
    reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)


def stamp_from_seconds(t: float):
    """Convert a simulation time to a ``builtin_interfaces/Time``.

    Parameters
    ----------
    t : float
        Time in s (>= 0).

    Returns
    -------
    builtin_interfaces.msg.Time
        Rounded to the nearest nanosecond, with ``0 <= nanosec < 1e9``.
    """
    ns = round(float(t) * 1e9)   # float(): a numpy scalar's round() is no int on numpy < 2
    sec, nanosec = divmod(ns, 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def seconds_from_stamp(stamp) -> float:
    """Inverse of :func:`stamp_from_seconds` (s, float)."""
    return stamp.sec + stamp.nanosec * 1e-9


def _qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def quaternion_from_roll_spin_yaw(roll: float, spin: float, yaw: float):
    """Orientation quaternion of a wheelset, R = Rz(yaw) Rx(roll) Ry(spin).

    Parameters
    ----------
    roll, spin, yaw : float
        Roll about x, spin (pitch) about the axle y and yaw about z, in rad.

    Returns
    -------
    tuple of float
        ``(x, y, z, w)``, the field order of ``geometry_msgs/Quaternion``.
    """
    qz = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    qx = (math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0)
    qy = (math.cos(spin / 2), 0.0, math.sin(spin / 2), 0.0)
    w, x, y, z = _qmul(_qmul(qz, qx), qy)
    return x, y, z, w


def angular_velocity_from_rates(roll: float, yaw: float, roll_rate: float, spin_rate: float,
                                yaw_rate: float):
    """Angular velocity vector in track axes from the rates of R = Rz(yaw) Rx(roll) Ry(spin).

    omega = yaw_rate e_z + roll_rate Rz e_x + spin_rate Rz Rx e_y (the spin axis is the axle).

    Parameters
    ----------
    roll, yaw : float
        Current roll and yaw angles, rad.
    roll_rate, spin_rate, yaw_rate : float
        Time derivatives of roll, spin and yaw, rad/s.

    Returns
    -------
    tuple of float
        ``(wx, wy, wz)`` in rad/s, track frame.
    """
    cy, sy = math.cos(yaw), math.sin(yaw)
    cr, sr = math.cos(roll), math.sin(roll)
    wx = roll_rate * cy - spin_rate * sy * cr
    wy = roll_rate * sy + spin_rate * cy * cr
    wz = yaw_rate + spin_rate * sr
    return wx, wy, wz


_ROS_TYPES = {
    'float': Parameter.Type.DOUBLE,
    'int': Parameter.Type.INTEGER,
    'bool': Parameter.Type.BOOL,
    'str': Parameter.Type.STRING,
    'float_array': Parameter.Type.DOUBLE_ARRAY,
    'int_array': Parameter.Type.INTEGER_ARRAY,
    'str_array': Parameter.Type.STRING_ARRAY,
}


def ros_type_for(spec: ParamSpec):
    """ROS parameter type of a schema entry (None for 'float_or_array': dynamically typed)."""
    return _ROS_TYPES.get(spec.kind)


def descriptor_for(spec: ParamSpec, default=None) -> ParameterDescriptor:
    """Build the ``ParameterDescriptor`` of one schema entry.

    The description carries the unit and the choices; scalar ranges become
    ``FloatingPointRange`` / ``IntegerRange`` (so ``ros2 param describe`` and rqt show them),
    array ranges go into ``additional_constraints`` because ROS ranges apply to scalars only.

    Parameters
    ----------
    spec : ParamSpec
        The schema entry.
    default : optional
        The default the parameter is declared with. A model default may lie outside the range
        (``wheelbase`` is 0 for the single-wheelset model, where it is unused); rclpy would then
        refuse the declaration, so such a range is stated in ``additional_constraints`` only.
    """
    text = spec.description
    if spec.unit:
        text += f' [{unit_text(spec.unit)}]'
    if spec.choices:
        text += f'; one of: {", ".join(spec.choices)}'
        if spec.allow_path:
            text += ' (or a profile file path)'
    d = ParameterDescriptor(description=text)
    has_range = spec.min is not None and spec.max is not None
    if (has_range and isinstance(default, (int, float)) and not isinstance(default, bool)
            and not spec.min <= default <= spec.max):
        d.additional_constraints = (f'in [{spec.min}, {spec.max}] when used '
                                    f'(the default {default} means unused)')
        return d
    if spec.kind == 'float' and has_range:
        d.floating_point_range = [
            FloatingPointRange(from_value=float(spec.min), to_value=float(spec.max), step=0.0)]
    elif spec.kind == 'int' and has_range:
        d.integer_range = [IntegerRange(from_value=int(spec.min), to_value=int(spec.max), step=1)]
    elif has_range:
        d.additional_constraints = f'each value in [{spec.min}, {spec.max}]'
    if spec.kind == 'float_or_array':
        # One double for all wheelsets or a double array, one per wheelset.
        d.dynamic_typing = True
        d.additional_constraints = (
            f'a double or a double array (one per wheelset), each in [{spec.min}, {spec.max}]')
        if has_range:
            d.floating_point_range = [
                FloatingPointRange(from_value=float(spec.min), to_value=float(spec.max),
                                   step=0.0)]
    if spec.runtime:
        d.additional_constraints += '; may be changed while running'
    return d


def plain_value(value):
    """Parameter value as plain Python (arrays from messages arrive as ``array.array``)."""
    if isinstance(value, (array.array, tuple)):
        return list(value)
    if hasattr(value, 'tolist'):  # numpy arrays
        return value.tolist()
    return value


def ros_parameter(spec: ParamSpec, value) -> Parameter:
    """Return a ``Parameter`` holding ``value`` with the ROS type of ``spec``.

    ``value`` is canonical (from ``validate_value``); a float_or_array value of one element
    stays an array, a bare number a double.
    """
    if spec.kind == 'float_or_array':
        if isinstance(value, (int, float)):
            return Parameter(spec.name, Parameter.Type.DOUBLE, float(value))
        return Parameter(spec.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in value])
    return Parameter(spec.name, ros_type_for(spec), value)
