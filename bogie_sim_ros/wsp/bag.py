"""Grading a recorded stop: its trace rebuilt from a rosbag2 bag, figures by the runner's code.

A stop run over ROS (``bogie_sim wsp-test --controller ros``) or recorded elsewhere with the
simulator node on the scenario (a rig, ``bogie_sim_record --topics ...``) is graded from the
bag alone: the samples of :class:`.runner._Trace` are rebuilt from the topics and handed to
:func:`.metrics.stop_figures`, the code of the in-process runs. This module reads with rosbags
only (pure Python, no rclpy), so a bag can be graded, and graded again after a change of the
figures, on any machine with the package, ROS or not; it lives beside the figures it feeds.

What comes from where (one sample per publish period, stamped with the simulation time):

- time, per-axle angular velocity and brake torque: ``joint_states`` (stamp, velocity,
  effort); speed and track position per wheelset: ``wheelset_<i>/odom`` (twist.linear.x,
  pose.position.x); creep and normal forces: ``wheelset_<i>/left_contact`` /
  ``right_contact`` (force.x, force.z) -- all matched to the period by their stamp;
- cylinder pressure, available friction (``wheelset_<i>/brake_cylinder_pressure``,
  ``/adhesion``): std_msgs/Float64 carries no stamp; each topic has one message per period,
  matched to the period whose ``joint_states`` was logged closest (the most common index offset
  over the whole topic, so a late delivery of one message does not shift it);
- free air used: ``/diagnostics`` (``brake_air_used`` of ``<node>: wheelset_<i>``, about 1 Hz),
  interpolated in simulation time;
- the demand instant: the first brake demand message (``brake_pressure_demand`` > 0, or
  ``brake_torque`` > 0) with a value the node accepts; sample 0 is the last state logged
  before it, as in-process sample 0 is the state at which the demand is set. Logged means
  sent: grading orders by send time (:func:`_read`); a bag with receive times only (sqlite3)
  puts the demand too early by as much as its recorder lagged behind the state topics at that
  moment, and the stop comes out longer by speed x that lag. A brake already applied at
  sample 0 (above :data:`APPLIED_AT_DEMAND` of the demand) means the bag lacks the demand's
  first messages: the run fails with that reason instead of being graded from a later start;
- slip: (V - omega r0) / sqrt(V^2 + v_min^2) per axle, the kernel's definition
  (physics/integrator.py) with the nominal wheel radius r0 (the contact's rolling radius is
  not on the topics; centred on the tread they agree);
- the demanded torque: the last accepted demand of each axle before the sample, through the
  plant's force chain (``BrakeActuators.torques_from_pressures``), as in-process;
- frictional power per wheel: its longitudinal part, -Fx (V - omega r0) (the lateral and spin
  creepages are not on the topics; under braking the longitudinal part is nearly all of it).
"""
from pathlib import Path
import re

import numpy as np

from ..physics.errors import ConfigError

__all__ = ['bag_topics', 'grade_bag', 'read_trace']

#: Per wheelset, relative to the simulator's namespace: what grading reads (the runner over
#: ROS records these; the valves too, for the figures of the WSP's action).
WHEELSET_TOPICS = {
    'odom': 'nav_msgs/msg/Odometry',
    'left_contact': 'geometry_msgs/msg/WrenchStamped',
    'right_contact': 'geometry_msgs/msg/WrenchStamped',
    'adhesion': 'std_msgs/msg/Float64',
    'brake_cylinder_pressure': 'std_msgs/msg/Float64',
    'brake_pressure_demand': 'std_msgs/msg/Float64',
    'brake_torque': 'std_msgs/msg/Float64',
    'hold_valve': 'std_msgs/msg/Bool',
    'dump_valve': 'std_msgs/msg/Bool',
}
COMMAND_TOPICS = ('brake_pressure_demand', 'brake_torque', 'hold_valve', 'dump_valve')
#: Share of the stop's largest demand above which a brake pressure (torque) at sample 0 shows
#: the demand began before the bag's first demand message. Every stop starts released, and
#: the brake's dead time keeps it there for a tick and more after the demand.
APPLIED_AT_DEMAND = 0.05


def bag_topics(num_wheelsets: int, namespace: str = '') -> dict:
    """{absolute topic: type name} a graded bag holds, for a simulator in ``namespace``."""
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    topics = {f'{ns}/wheelset_{i}/{name}': t for i in range(num_wheelsets)
              for name, t in WHEELSET_TOPICS.items()}
    topics[f'{ns}/joint_states'] = 'sensor_msgs/msg/JointState'
    topics['/diagnostics'] = 'diagnostic_msgs/msg/DiagnosticArray'
    return topics


def _stamp(msg) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


#: What grading reads, by topic name.
_WANTED = re.compile(r'.*/(wheelset_\d+/(' + '|'.join(WHEELSET_TOPICS) + r')|joint_states)$'
                     r'|^/diagnostics$')


def _read(path: Path) -> dict:
    """{topic: [(time ns, message), ...]} of every topic grading uses, in time order.

    The time is each message's send time where the bag has it: MCAP's ``publish_time``
    (``bogie_sim_record`` logs send times; Jazzy's ``ros2 bag record`` writes the middleware's
    send time there and its receive time as the log time), else the log time (a sqlite3 bag, a
    zero publish time). Send times keep the order things were published in; receive times
    carry the recorder's lag, different per topic (bogie_sim_record's module docstring).
    """
    from rosbags.typesys import Stores, get_typestore

    bag = path.parent if path.is_file() else path
    if not (bag / 'metadata.yaml').is_file():
        hint = ' (a recorder that was killed: bogie_sim_record --reindex BAG first)' \
            if any(bag.glob('*.mcap')) else ''
        raise ConfigError(f'--grade {path}: not a rosbag2 bag directory with metadata.yaml'
                          f'{hint}')
    typestore = get_typestore(Stores.ROS2_JAZZY)
    try:
        mcaps = sorted(bag.glob('*.mcap'))
        out = _read_mcap(mcaps, typestore) if mcaps else _read_any(bag, typestore)
    except ConfigError:
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags' and mcap's reader errors: one line
        raise ConfigError(f'--grade {path}: cannot read the bag: '
                          f'{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}'
                          ) from None
    for entries in out.values():
        # a topic with two publishers (a demand, a stray NaN) is in time order per writer
        # only: in time order throughout (stable: equal times keep the bag's order)
        entries.sort(key=lambda e: e[0])
    return out


def _read_mcap(files, typestore) -> dict:
    """Read the wanted topics of MCAP files, at their publish times (log time where 0)."""
    from mcap.reader import make_reader

    out = {}
    for name in files:
        with open(name, 'rb') as stream:
            reader = make_reader(stream)
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                if schema is None or not _WANTED.match(channel.topic):
                    continue
                t_ns = message.publish_time or message.log_time
                out.setdefault(channel.topic, []).append(
                    (t_ns, typestore.deserialize_cdr(message.data, schema.name)))
    return out


def _read_any(bag, typestore) -> dict:
    """Read the wanted topics of any other rosbag2 bag (sqlite3), at their log times."""
    from rosbags.highlevel import AnyReader

    out = {}
    with AnyReader([bag], default_typestore=typestore) as reader:
        connections = [c for c in reader.connections if _WANTED.match(c.topic)]
        for conn, t_ns, raw in reader.messages(connections=connections):
            out.setdefault(conn.topic, []).append((t_ns, reader.deserialize(raw, conn.msgtype)))
    return out


def _namespace_and_axles(topics: dict, path) -> tuple[str, int]:
    odoms = [m for m in (re.match(r'(.*)/wheelset_(\d+)/odom$', t) for t in topics) if m]
    if not odoms:
        raise ConfigError(f'--grade {path}: no wheelset_<i>/odom topic in the bag (record '
                          'the simulator node on the scenario)')
    ns = odoms[0].group(1)
    return ns, 1 + max(int(m.group(2)) for m in odoms if m.group(1) == ns)


def _aligned(ref_log: np.ndarray, entries: list) -> np.ndarray:
    """Period index of each unstamped message: the most common offset to the nearest ref."""
    log = np.array([t for t, _ in entries], dtype=np.int64)
    nearest = np.clip(np.searchsorted(ref_log, log), 1, len(ref_log) - 1)
    nearest -= (log - ref_log[nearest - 1]) < (ref_log[nearest] - log)
    offsets = nearest - np.arange(len(log))
    values, counts = np.unique(offsets, return_counts=True)
    return np.arange(len(log)) + values[np.argmax(counts)]


def _series(n: int, entries: list, index: np.ndarray, value) -> np.ndarray:
    out = np.full(n, np.nan)
    keep = (index >= 0) & (index < n)
    out[index[keep]] = [value(m) for (_, m), k in zip(entries, keep, strict=True) if k]
    return out


def _stamped(n: int, stamp_index: dict, entries: list, value) -> np.ndarray:
    out = np.full(n, np.nan)
    for _, m in entries:
        k = stamp_index.get(_stamp(m))
        if k is not None:
            out[k] = value(m)
    return out


def _air_series(diagnostics: list, ns: str, nw: int):
    """Per wheelset (stamps s, brake_air_used m^3) from the node's diagnostics, or None."""
    names = {f': wheelset_{i}': i for i in range(nw)}
    series = [([], []) for _ in range(nw)]
    for _, msg in diagnostics:
        t = _stamp(msg) * 1e-9
        for status in msg.status:
            node, sep, rest = status.name.partition(': ')
            i = names.get(sep + rest)
            if i is None or not node.startswith(ns + '/') or '/' in node[len(ns) + 1:]:
                continue
            for kv in status.values:
                if kv.key == 'brake_air_used':
                    series[i][0].append(t)
                    series[i][1].append(float(kv.value))
    if not all(s[0] for s in series):
        return None
    return [(np.asarray(ts), np.asarray(vs)) for ts, vs in series]


def _demand_series(accepted: list, ref_log: np.ndarray, n: int) -> np.ndarray:
    """(nw, n): each axle's last accepted demand received before each sample (0 before any)."""
    out = np.zeros((len(accepted), n))
    for i, entries in enumerate(accepted):
        if not entries:
            continue
        entries = sorted(entries)
        log = np.array([t for t, _ in entries], dtype=np.int64)
        values = np.array([d for _, d in entries])
        k = np.searchsorted(log, ref_log, side='right') - 1
        out[i] = np.where(k >= 0, values[np.clip(k, 0, None)], 0.0)
    return out


def _commands(entries_by_name: dict, demand_name: str, pneumatic: bool, supply: float):
    """Return (refused counts by topic name, accepted demands per axle, first demand's log).

    ``entries_by_name``: {command name: per axle [(log time, message), ...]}; the accepted
    demands per axle as [(log time, value), ...]; the first accepted demand above 0's log time
    (None if none).
    """
    refused, demand_log = {}, None
    accepted = [[] for _ in entries_by_name[demand_name]]
    for name, per_axle in entries_by_name.items():
        for i, entries in enumerate(per_axle):
            for t_ns, m in entries:
                value = float(m.data) if name not in ('hold_valve', 'dump_valve') else 0.0
                if _refused(value, name, pneumatic, supply):
                    refused[name] = refused.get(name, 0) + 1
                elif name == demand_name:
                    accepted[i].append((t_ns, value))
                    if value > 0.0 and (demand_log is None or t_ns < demand_log):
                        demand_log = t_ns
    return refused, accepted, demand_log


def _refused(value, name, pneumatic, supply) -> bool:
    """Return whether the node refuses this command (its rule: doc/ros_interface.md)."""
    if name in ('hold_valve', 'dump_valve'):
        return not pneumatic
    if name == 'brake_torque':
        return not np.isfinite(value) or not 0.0 <= value <= 2e5 or (pneumatic and value != 0)
    return not pneumatic or not np.isfinite(value) or not 0.0 <= value <= supply


def _joint_samples(topics, ns, nw, path):
    """One sample per state stamp of ``joint_states``: (stamps, log times, omega, torque)."""
    joints = topics.get(f'{ns}/joint_states', [])
    if len(joints) < 2:
        raise ConfigError(f'--grade {path}: fewer than two joint_states messages')
    # one sample per stamp (the node stamps every state with its own time)
    stamps = np.array([_stamp(m) for _, m in joints], dtype=np.int64)
    first = np.r_[True, np.diff(stamps) > 0]
    joints = [j for j, f in zip(joints, first, strict=True) if f]
    ref_log = np.array([t for t, _ in joints], dtype=np.int64)
    omega = np.array([list(m.velocity)[:nw] for _, m in joints]).T
    torque = np.array([list(m.effort)[:nw] for _, m in joints]).T
    return stamps[first], ref_log, omega, torque


def _wheelset_series(per_wheelset, stamps, ref_log):
    """Speed, track x, creep and normal forces (per rail) and friction at the state samples."""
    n = len(stamps)
    stamp_index = {int(s): k for k, s in enumerate(stamps)}

    def stamped(name, value):
        return np.array([_stamped(n, stamp_index, e, value) for e in per_wheelset(name)])

    def unstamped(name):
        rows = []
        for entries in per_wheelset(name):
            idx = _aligned(ref_log, entries) if entries else np.zeros(0, dtype=int)
            rows.append(_series(n, entries, idx, lambda m: float(m.data)))
        return np.array(rows)

    return {
        'speed': stamped('odom', lambda m: m.twist.twist.linear.x),
        'x': stamped('odom', lambda m: m.pose.pose.position.x),
        'creep': np.array([stamped(side, lambda m: m.wrench.force.x)
                           for side in ('left_contact', 'right_contact')]),
        'normal': np.array([stamped(side, lambda m: m.wrench.force.z)
                            for side in ('left_contact', 'right_contact')]),
        'friction': unstamped('adhesion'),
        'unstamped': unstamped,
    }


def _stop_window(path, stamps, ref_log, demand_log, x, v, block):
    """Return the recorded stop: from the demand's sample to the first below stop.speed.

    Returns k0, k_end, the run's start (after the last reset before the demand), the tick,
    times from the demand, stopped, timed out and the time of the first missing sample.
    """
    n = len(stamps)
    k0 = int(np.searchsorted(ref_log, demand_log, side='right')) - 1
    if k0 < 0:
        raise ConfigError(f'--grade {path}: the demand comes before the first state')
    # the run's start: after the last reset before the demand (its position jumps back)
    back = np.flatnonzero(np.diff(x[0][:k0 + 1]) < 0.0)
    start = int(back[-1]) + 1 if len(back) else 0
    ticks = np.diff(stamps[k0:]) * 1e-9
    tick = float(np.median(ticks)) if len(ticks) else float('nan')
    t_rel = (stamps - stamps[k0]) * 1e-9
    below = np.flatnonzero((v <= block['stop.speed']) & (np.arange(n) > k0))
    late = np.flatnonzero((t_rel >= block['stop.max_time']) & (np.arange(n) > k0))
    stopped = bool(len(below)) and (not len(late) or below[0] <= late[0])
    k_end = int(below[0]) if stopped else int(late[0]) if len(late) else n - 1
    gaps = np.flatnonzero(np.diff(stamps[k0:k_end + 1]) * 1e-9 > 1.5 * tick)
    missing = None if not len(gaps) else float(t_rel[k0 + gaps[0]])
    return {'k0': k0, 'k_end': k_end, 'start': start, 'tick': tick, 't_rel': t_rel,
            'stopped': stopped, 'timed_out': bool(len(late)) and not stopped,
            'missing': missing}


def _demand_torques(p, nw, demand, speed, pneumatic):
    """Return the brake torque each demand sample asks for (a pressure through the chain)."""
    if not pneumatic:
        return demand
    from ..physics.brake_actuator import BrakeActuators

    chain = BrakeActuators(p, nw, 1.0 / p['physics_rate'])
    return chain.torques_from_pressures(demand, np.abs(speed))


def read_trace(path, scenario) -> dict:
    """Rebuild the samples of one stop from the bag at ``path`` (see the module docstring).

    Returns ``{'trace': arrays as runner._Trace has them (from the demand on, up to and with
    the first sample below stop.speed), 'tick', 'v0', 'distance', 'stopped', 'timed_out',
    'refused_commands', 'missing_from', 'incomplete', 'namespace', 'applied_before_demand'
    (the wheelsets braked at sample 0), 'demand_run_time'}`` (the last: simulation time
    from the run's reset to sample 0, s); ConfigError (one
    line) for a bag that cannot hold the scenario's stop (no simulator topics, other axle
    count, no demand).
    """
    from ..physics.params import resolve_params

    path = Path(path)
    topics = _read(path)
    ns, nw = _namespace_and_axles(topics, path)
    if nw != scenario.num_axles:
        raise ConfigError(f'--grade {path}: the bag has {nw} wheelset(s), the scenario '
                          f'{scenario.num_axles}')
    p = resolve_params(scenario.params)
    r0, v_min = p['wheel_radius'], p['adhesion.reference_speed_min']
    pneumatic = p.get('brake.actuator', 'torque') == 'pneumatic'
    supply = float(p.get('brake.supply_pressure', 0.0))
    stamps, ref_log, omega, torque = _joint_samples(topics, ns, nw, path)
    n = len(stamps)

    def per_wheelset(name):
        return [topics.get(f'{ns}/wheelset_{i}/{name}', []) for i in range(nw)]

    ws = _wheelset_series(per_wheelset, stamps, ref_log)
    speed, x, creep = ws['speed'], ws['x'], ws['creep']
    pressure = ws['unstamped']('brake_cylinder_pressure') if pneumatic else torque
    # refused commands, and the demand instant: the first accepted demand above 0
    demand_name = 'brake_pressure_demand' if pneumatic else 'brake_torque'
    refused, accepted, demand_log = _commands(
        {name: per_wheelset(name) for name in COMMAND_TOPICS}, demand_name, pneumatic, supply)
    if demand_log is None:
        raise ConfigError(f'--grade {path}: no brake demand in the bag ({ns}/wheelset_<i>/'
                          f'{demand_name} > 0)')
    v = np.mean(speed, axis=0)
    w = _stop_window(path, stamps, ref_log, demand_log, x, v, scenario.block)
    k0, k_end = w['k0'], w['k_end']
    sl = slice(k0, k_end + 1)
    slip = (speed - omega * r0) / np.sqrt(speed * speed + v_min * v_min)
    air_series = _air_series(topics.get('/diagnostics', []), ns, nw) if pneumatic else None
    t_abs = stamps * 1e-9
    if air_series is not None:
        air = np.array([np.interp(t_abs, ts, vs) for ts, vs in air_series])
    else:
        air = np.full((nw, n), np.nan)
    demand = _demand_series(accepted, ref_log, n)
    demand[:, k0] = demand[:, min(k0 + 1, n - 1)]   # sample 0: the instant of the demand
    demand_torque = _demand_torques(p, nw, demand, speed, pneumatic)
    slip_velocity = speed - omega * r0
    trace = {
        'time': w['t_rel'][sl], 'speed': v[sl],
        'peripheral_speed': omega[:, sl] * r0, 'slip': slip[:, sl], 'brake': pressure[:, sl],
        'brake_demand': demand[:, sl], 'demand_torque': demand_torque[:, sl],
        'air': air[:, sl], 'friction': ws['friction'][:, sl],
        # forces on the wheel oppose the slip: braking gives Fx < 0
        'creep_force': -(creep[0] + creep[1])[:, sl],
        'normal_load': (ws['normal'][0] + ws['normal'][1])[:, sl],
        'frictional_power': np.maximum(-np.stack([creep[0], creep[1]], axis=1)
                                       * slip_velocity[:, None, :], 0.0)[:, :, sl],
        'track_x': x[:, sl] - x[0][w['start']],
    }
    incomplete = [k for k in ('speed', 'friction', 'brake', 'creep_force', 'normal_load')
                  if not np.all(np.isfinite(trace[k]))]
    # a brake already applied at sample 0 was demanded before the bag's first demand message
    # (a recorder that matched the demand topic late): the stop did not begin there
    applied = trace['brake'][:, 0] > APPLIED_AT_DEMAND * np.max(trace['brake_demand'])
    return {'trace': trace, 'tick': w['tick'], 'v0': float(v[k0]),
            'distance': float(x[0][k_end] - x[0][k0]),
            'stopped': w['stopped'], 'timed_out': w['timed_out'],
            'refused_commands': refused, 'missing_from': w['missing'],
            'incomplete': incomplete, 'namespace': ns,
            'applied_before_demand': [int(i) for i in np.flatnonzero(applied)],
            # s of simulation time from the run's start (its reset) to sample 0
            'demand_run_time': float(stamps[k0] - stamps[w['start']]) * 1e-9}


def grade_bag(path, scenario, record: bool = True) -> dict:
    """Return the figures of the stop recorded in the bag at ``path`` (a run's dict).

    The keys of :data:`.runner.RUN_KEYS`, with ``transport`` 'ros' and ``bag`` the path; a
    stop the bag does not hold whole (no stop below ``stop.speed`` in it, samples missing)
    gives ``failed`` with the reason, as a failed in-process run.
    """
    from ..physics.params import resolve_params
    from .metrics import stop_figures
    from .runner import RUN_KEYS, _failed, figure_settings

    got = read_trace(path, scenario)
    tr, block = got['trace'], scenario.block
    common = {'transport': 'ros', 'bag': str(path),
              'refused_commands': got['refused_commands']}
    problem = None
    if got['missing_from'] is not None:
        problem = (f"samples missing from the bag at t = {got['missing_from']:.3f} s after "
                   'the demand (recorder or node overloaded)')
    elif got['incomplete']:
        problem = f"topics missing from the bag: {', '.join(got['incomplete'])}"
    elif got['applied_before_demand']:
        axles = got['applied_before_demand']
        pneumatic = resolve_params(scenario.params).get('brake.actuator') == 'pneumatic'
        unit = (1e5, 'bar') if pneumatic else (1e3, 'kN m')
        problem = (f"the brake is applied before the bag's first demand (wheelset {axles[0]} "
                   f"at {tr['brake'][axles[0], 0] / unit[0]:.2f} {unit[1]}): the bag misses "
                   'the start of the demand (a recorder that matched the demand topic late)')
    elif got['timed_out']:
        problem = (f"no stop within stop.max_time = {block['stop.max_time']:g} s (speed still "
                   f"{tr['speed'][-1]:.2f} m/s)")
    elif not got['stopped']:
        problem = (f"the bag ends {tr['time'][-1]:.2f} s after the demand at "
                   f"{tr['speed'][-1]:.2f} m/s, above stop.speed = {block['stop.speed']:g} "
                   'm/s: the stop is not complete in it')
    if problem is not None:
        out = _failed(problem, trace=tr if record else None)
    else:
        out = {k: None for k in RUN_KEYS}
        settings = figure_settings(resolve_params(scenario.params), block, scenario.num_axles)
        out.update(stop_figures(tr, got['tick'], settings))
        out.update(stopping_distance=got['distance'], failed=False, error=None, conditions={},
                   tick=got['tick'], slide_threshold=block['slide_threshold'],
                   initial_speed_measured=got['v0'])
        if record:
            out['trace'] = tr
    out.update(common)
    assert set(RUN_KEYS) <= set(out)
    return out
