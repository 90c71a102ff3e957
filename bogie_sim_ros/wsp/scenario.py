"""WSP test scenarios: a simulator parameter file plus a ``wsp_test`` block.

A scenario file is a ROS 2 parameter file that the node reads unchanged: the simulator's
parameters sit under ``/**: ros__parameters:`` (vehicle, brake plant, speed sensors, adhesion
zones and schedules, as for ``bogie_sim run``); the test procedure sits under its own node key
``wsp_test: ros__parameters:``. rcl applies a section only to the node of that name, so the
simulator node ignores the ``wsp_test`` section, and :func:`load_params_file` skips it.

The block (names flattened with dots, SI units; :data:`WSP_TEST_PARAMETERS` is the schema)::

    wsp_test:
      ros__parameters:
        initial_speed: 25.0          # m/s at the brake demand (default: initial_speed above)
        brake:
          time: 1.0                  # s, instant of the brake demand
          pressures: [380000.0]      # Pa per axle (one value: all); brake.actuator pneumatic
          # torques: [8000.0]        # N m per axle instead, for brake.actuator torque
          ramp_time: 0.0             # s, linear build-up of a torque demand
        stop:
          speed: 0.5                 # m/s: the stop ends when the vehicle is below it (required)
          max_time: 300.0            # s after the demand: a stop not ended by then fails
        reference:
          friction_coefficient: 0.3  # dry rail of the reference stop
        slip_levels: [0.05, 0.1, 0.2]  # slide exposure: time and distance above each
        wrm_limit: 1.0               # s, longest admissible locked interval of one axle
        wrm_min_speed: 1.5           # m/s, WRM watches above this vehicle speed only
        campaign:                    # ranges to draw from with --runs N (uniform, [low, high])
          zone_start: [50.0, 150.0]  # m, track coordinate of the low-adhesion zone's start
          zone_length: [100.0, 400.0]
          friction_coefficient: [0.03, 0.08]

Every list is flat and of one element type (whole numbers written with a point), because rcl
parses the whole file, the ``wsp_test`` section too, whenever the node is given it.
"""
from dataclasses import dataclass, field
import math
from typing import Any

from ..physics.errors import ConfigError
from ..physics.params import PARAMETERS, ParamSpec, read_params_sections, validate_value
from .metrics import level_key

__all__ = [
    'RAILS',
    'WSP_TEST_PARAMETERS',
    'WSP_TEST_SECTION',
    'Scenario',
    'draw_conditions',
    'load_scenario',
    'validate_block_value',
]

WSP_TEST_SECTION = 'wsp_test'
RAILS = ('both', 'left', 'right')


def _p(name, kind, default, unit, description, **kw):
    return ParamSpec(name, kind, default, unit, description, **kw)


# The schema of the wsp_test block. default None = not set (required, or taken from the
# simulator's parameters, as the description says).
_SPECS = [
    _p('initial_speed', 'float', None, 'm/s',
       'vehicle speed at the brake demand (default: the simulator parameter initial_speed)',
       min=0.5, max=100.0),
    _p('brake.time', 'float', 0.5, 's', 'instant of the brake demand (free rolling before)',
       min=0.0, max=1e4),
    _p('brake.torques', 'float_array', [], 'N m',
       'brake torque demand per axle (one value: every axle); brake.actuator torque',
       min=0.0, max=2e5),
    _p('brake.pressures', 'float_array', [], 'Pa',
       'brake cylinder pressure demand per axle (one value: every axle); brake.actuator '
       'pneumatic', min=0.0, max=2e6),
    _p('brake.ramp_time', 'float', 0.0, 's',
       'linear build-up time of a torque demand (0 = step)', min=0.0, max=60.0),
    _p('stop.speed', 'float', None, 'm/s',
       'the stop ends when the vehicle speed falls below this (required)', min=0.01, max=20.0),
    _p('stop.max_time', 'float', 300.0, 's',
       'a stop not ended this long after the demand fails', min=1.0, max=1e4),
    _p('reference.friction_coefficient', 'float', 0.3, '1',
       'friction coefficient of the dry rail of the reference stop (no zones, no schedule)',
       min=0.01, max=1.0),
    _p('slide_threshold', 'float', None, '1',
       'slip (V - omega r0)/V above which an axle counts as sliding (default: the simulator '
       'parameter skid_slip_threshold)', min=0.001, max=1.0),
    _p('slip_levels', 'float_array', [0.05, 0.1, 0.2], '1',
       'slip levels of the slide exposure: time and distance above each, per axle',
       min=0.001, max=1.0),
    _p('locked_slip', 'float', 0.95, '1',
       'slip at or above which an axle counts as locked (omega r0 at most 5 % of V)',
       min=0.5, max=1.0),
    _p('wrm_limit', 'float', 1.0, 's',
       'wheel rotation monitoring: a locked interval longer than this is flagged (set it to '
       'the value of the WSP specification under test)', min=0.0, max=1e4),
    _p('wrm_min_speed', 'float', 0.0, 'm/s',
       'wheel rotation monitoring watches locked axles only while the vehicle is faster than '
       'this (a WSP is inactive near standstill; 0 = down to the stop speed)',
       min=0.0, max=20.0),
    _p('sample_period', 'float', 0.01, 's',
       'period at which the runner samples the wheelsets without a controller (with one: its '
       'own period)', min=1e-4, max=1.0),
    _p('campaign.zone_start', 'float_array', [], 'm',
       'range [low, high] of the low-adhesion zone start, track coordinate', min=-1e5, max=1e6),
    _p('campaign.zone_length', 'float_array', [], 'm',
       'range [low, high] of the low-adhesion zone length', min=0.1, max=1e6),
    _p('campaign.friction_coefficient', 'float_array', [], '1',
       'range [low, high] of the zone friction coefficient (without zone ranges: of the '
       'friction coefficient of the whole track)', min=0.01, max=1.0),
    _p('campaign.rail', 'str', 'both', '', 'rail(s) of the drawn zone', choices=RAILS),
]

WSP_TEST_PARAMETERS: dict[str, ParamSpec] = {s.name: s for s in _SPECS}


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _in_range(spec, x):
    if not math.isfinite(x):
        raise ConfigError(f"wsp_test parameter '{spec.name}': {x!r} is not a finite number")
    if spec.min is not None and x < spec.min:
        raise ConfigError(f"wsp_test parameter '{spec.name}': {x!r} is below the minimum "
                          f'{spec.min:g} {spec.unit}'.rstrip())
    if spec.max is not None and x > spec.max:
        raise ConfigError(f"wsp_test parameter '{spec.name}': {x!r} is above the maximum "
                          f'{spec.max:g} {spec.unit}'.rstrip())


def validate_block_value(name: str, value: Any) -> Any:
    """Check one value of the ``wsp_test`` block; ConfigError naming it and the reason."""
    spec = WSP_TEST_PARAMETERS.get(name)
    if spec is None:
        import difflib

        close = difflib.get_close_matches(name, WSP_TEST_PARAMETERS, n=1, cutoff=0.7)
        hint = f" (did you mean '{close[0]}'?)" if close else ''
        raise ConfigError(f"unknown wsp_test parameter '{name}'{hint}")
    if spec.kind == 'float':
        if not _number(value):
            raise ConfigError(f"wsp_test parameter '{name}': expected a number, got {value!r}")
        value = float(value)
        _in_range(spec, value)
        return value
    if spec.kind == 'str':
        if not isinstance(value, str) or (spec.choices and value not in spec.choices):
            raise ConfigError(f"wsp_test parameter '{name}': {value!r} is not one of "
                              f"{', '.join(spec.choices)}")
        return value
    if spec.kind == 'float_array':
        if _number(value):
            value = [value]
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"wsp_test parameter '{name}': expected a list, got {value!r}")
        out = []
        for v in value:
            if not _number(v):
                raise ConfigError(f"wsp_test parameter '{name}': expected numbers, got {v!r}")
            _in_range(spec, float(v))
            out.append(float(v))
        return out
    raise AssertionError(spec.kind)  # pragma: no cover


@dataclass
class Scenario:
    """A WSP test scenario, validated.

    ``params`` are the simulator's flat parameters (file, then ``--set`` overrides; not yet
    resolved against the defaults); ``block`` the complete ``wsp_test`` block (every name of
    :data:`WSP_TEST_PARAMETERS`, defaults filled in).
    """

    path: str
    params: dict
    block: dict
    num_axles: int = 0
    notes: list = field(default_factory=list)


def _split_overrides(overrides):
    sim, block = {}, {}
    for name, value in (overrides or {}).items():
        if name.startswith(WSP_TEST_SECTION + '.'):
            block[name[len(WSP_TEST_SECTION) + 1:]] = value
        else:
            sim[name] = value
    return sim, block


def load_scenario(path: str, overrides: dict | None = None) -> Scenario:
    """Read and check a scenario file.

    ``overrides``: ``{name: value}`` of ``--set`` (simulator names, or ``wsp_test.<name>``
    for the block; values already parsed).

    Raises ConfigError (one line naming the file or option) for every problem: missing stop
    criterion, no or two kinds of brake demand, a demand list longer than the axles, a
    pressure demand on a torque-actuated model, ranges that are not [low, high].
    """
    from ..physics.params import resolve_params

    params, given = _read_sections(path, overrides)
    if not given:
        raise ConfigError(f"{path}: no '{WSP_TEST_SECTION}' section (a WSP test scenario needs "
                          "'wsp_test: ros__parameters:' with the brake demand and the stop "
                          'criterion)')
    block = {name: (list(spec.default) if isinstance(spec.default, list) else spec.default)
             for name, spec in WSP_TEST_PARAMETERS.items()}
    block.update(given)
    try:
        resolved = resolve_params(params)
    except ConfigError as exc:
        raise ConfigError(f'{path}: {exc}') from None
    if block['initial_speed'] is None:
        block['initial_speed'] = resolved['initial_speed']
    if block['slide_threshold'] is None:
        block['slide_threshold'] = resolved['skid_slip_threshold']
    _check_stop(path, block)
    num_axles = _num_axles(resolved)
    _check_demand_kind(path, resolved, block, num_axles)
    _check_demand(path, resolved, block, num_axles)
    _check_levels_and_ranges(path, block)
    return Scenario(path=str(path), params=params, block=block, num_axles=num_axles)


def _read_sections(path, overrides):
    """Return (simulator parameters, given wsp_test values) of the file and ``--set``, checked."""
    sim_over, block_over = _split_overrides(overrides)
    params, given = {}, {}
    for node_key, section in read_params_sections(path):
        check = validate_block_value if node_key == WSP_TEST_SECTION else validate_value
        into = given if node_key == WSP_TEST_SECTION else params
        for name, value in section.items():
            try:
                into[name] = check(name, value)
            except ConfigError as exc:
                raise ConfigError(f'{path}: {exc}') from None
    for name, value in sim_over.items():
        params[name] = validate_value(name, value)
    for name, value in block_over.items():
        try:
            given[name] = validate_block_value(name, value)
        except ConfigError as exc:
            raise ConfigError(f'--set wsp_test.{name}: {exc}') from None
    return params, given


def _check_stop(path, block: dict) -> None:
    """Refuse a scenario without a stop criterion below its initial speed."""
    if block['stop.speed'] is None:
        raise ConfigError(f"{path}: no stop criterion: set wsp_test 'stop.speed' (m/s; the "
                          'stop ends when the vehicle speed falls below it)')
    if block['stop.speed'] >= block['initial_speed']:
        raise ConfigError(f"{path}: wsp_test 'stop.speed' {block['stop.speed']:g} m/s is not "
                          f"below the initial speed {block['initial_speed']:g} m/s")


def _check_demand_kind(path, resolved: dict, block: dict, num_axles: int) -> None:
    """Refuse a demand of neither or both kinds, of the wrong length or for the other actuator."""
    torques, pressures = block['brake.torques'], block['brake.pressures']
    if bool(torques) == bool(pressures):
        raise ConfigError(f"{path}: give the brake demand as wsp_test 'brake.torques' (N m) "
                          "or 'brake.pressures' (Pa), one of them")
    demand_name = 'brake.torques' if torques else 'brake.pressures'
    demand = torques or pressures
    if len(demand) not in (1, num_axles):
        raise ConfigError(f"{path}: wsp_test '{demand_name}': give one value or {num_axles} "
                          f'(one per axle), got {len(demand)}')
    actuator = resolved.get('brake.actuator', 'torque')
    if pressures and actuator != 'pneumatic':
        raise ConfigError(f"{path}: wsp_test 'brake.pressures' needs 'brake.actuator: "
                          f"pneumatic' (the model's actuator is '{actuator}'); give "
                          "'brake.torques' instead")
    if torques and actuator == 'pneumatic':
        raise ConfigError(f"{path}: wsp_test 'brake.torques' needs 'brake.actuator: torque' "
                          "(the model's actuator is 'pneumatic'); give 'brake.pressures'")


def _check_levels_and_ranges(path, block: dict) -> None:
    """Refuse repeated slip levels and campaign ranges that are not [low, high] or incomplete."""
    levels = block['slip_levels']
    keys = [level_key(v) for v in levels]   # the JSON keys
    if not levels or len(set(keys)) != len(keys):
        raise ConfigError(f"{path}: wsp_test 'slip_levels': give one or more distinct slip "
                          f'levels (6 significant digits), got {levels}')
    for name in ('campaign.zone_start', 'campaign.zone_length', 'campaign.friction_coefficient'):
        rng = block[name]
        if rng and (len(rng) != 2 or rng[0] > rng[1]):
            raise ConfigError(f"{path}: wsp_test '{name}': expected a range [low, high], "
                              f'got {rng}')
    zone_ranges = [bool(block['campaign.zone_start']), bool(block['campaign.zone_length'])]
    if any(zone_ranges) and not (all(zone_ranges) and block['campaign.friction_coefficient']):
        raise ConfigError(f"{path}: wsp_test campaign ranges: a drawn zone needs "
                          "'campaign.zone_start', 'campaign.zone_length' and "
                          "'campaign.friction_coefficient'")
    if any(zone_ranges) and 'adhesion_zones.start' not in PARAMETERS:
        raise ConfigError(f'{path}: wsp_test campaign zones need the adhesion zones '
                          '(parameters adhesion_zones.*), which this version lacks')


def _check_demand(path, resolved: dict, block: dict, num_axles: int) -> None:
    """Refuse a brake demand the plant cannot follow or that gives no brake force.

    A cylinder fills from the supply reservoir, so it cannot reach a pressure above
    ``brake.supply_pressure``; a demand with no brake force at all never stops the vehicle,
    and the reference calculation divides by that force.
    """
    from .reference import _brake_torques

    pressures = block['brake.pressures']
    if pressures:
        supply = resolved['brake.supply_pressure']
        above = [p for p in pressures if p > supply]
        if above:
            raise ConfigError(f"{path}: wsp_test 'brake.pressures': {above[0]:g} Pa is above "
                              f"the supply pressure {supply:g} Pa (brake.supply_pressure): "
                              'the cylinder cannot reach it')
    if sum(_brake_torques(resolved, block, num_axles)) <= 0.0:
        if pressures:
            spring = resolved['brake.return_spring_force'] / resolved['brake.cylinder_area']
            raise ConfigError(f"{path}: wsp_test 'brake.pressures' {pressures} gives no brake "
                              f'force: at or below the return spring\'s {spring:.0f} Pa '
                              '(brake.return_spring_force / brake.cylinder_area) on every axle')
        raise ConfigError(f"{path}: wsp_test 'brake.torques' {block['brake.torques']} gives "
                          'no brake force: the vehicle never stops')


def _num_axles(resolved: dict) -> int:
    """Return the number of wheelsets of the model chosen (read from the model, not guessed)."""
    from ..physics import model as mdl

    counts = getattr(mdl, 'MODEL_WHEELSETS', None)
    if counts is not None and resolved['model'] in counts:
        return int(counts[resolved['model']])
    return {'single_wheelset': 1, 'two_wheelset': 2, 'four_axle_vehicle': 4}[resolved['model']]


def draw_conditions(block: dict, seed: int, run_index: int) -> dict:
    """Draw the adhesion condition of run ``run_index`` of a campaign from the block's ranges.

    The generator is seeded from (seed, run index) alone (numpy SeedSequence), never from
    process state: the same seed gives the same draws on any number of processes or hosts.
    Returns simulator parameter overrides and the drawn values, ``{'overrides': {...},
    'conditions': {...}}``.
    """
    import numpy as np

    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(run_index)]))
    mu_lo, mu_hi = block['campaign.friction_coefficient']
    if block['campaign.zone_start']:
        start = float(rng.uniform(*block['campaign.zone_start']))
        length = float(rng.uniform(*block['campaign.zone_length']))
        mu = float(rng.uniform(mu_lo, mu_hi))
        conditions = {'zone_start': start, 'zone_end': start + length,
                      'zone_friction_coefficient': mu, 'zone_rail': block['campaign.rail']}
        overrides = {'adhesion_zones.start': [start], 'adhesion_zones.end': [start + length],
                     'adhesion_zones.friction_coefficient': [mu],
                     'adhesion_zones.rail': [block['campaign.rail']]}
    else:
        mu = float(rng.uniform(mu_lo, mu_hi))
        conditions = {'friction_coefficient': mu}
        overrides = {'friction_coefficient': [mu]}
    return {'overrides': overrides, 'conditions': conditions}
