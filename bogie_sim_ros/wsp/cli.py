"""``bogie_sim wsp-test SCENARIO.yaml ...``: the sub-command's arguments and its action.

Exit status: 0 every run completed, 1 a run failed (controller fault, numerical fault, no stop),
the reference stop failed or a programme's case exceeded a limit (for the first controller),
2 bad input (arguments, scenario or programme, controller, scheduler, output paths; one line on
stderr, nothing run, no report), 130 interrupted by Ctrl-C and 143 by SIGTERM (the report of
the runs done is written, marked incomplete).
"""
import signal
import sys
import time

from ..physics.errors import ConfigError
from ..physics.params import parse_set

__all__ = ['ROS', 'add_arguments', 'run']

ROS = 'ros'   # --controller ros: an external controller over the plant topics


def add_arguments(p):
    """Add the ``bogie_sim wsp-test`` arguments to the sub-command parser ``p``."""
    p.add_argument('scenario', help='WSP test scenario: parameter file with a wsp_test section '
                   '(config/wsp_*.yaml), or a programme (config/wsp_programme.yaml)')
    p.add_argument('--controller', action='append', metavar='builtin|none|ros|MODULE:CLASS',
                   help='WSP control law: the example WSP (default), none (valves never '
                   'energised), a WspController subclass, or ros: an external controller '
                   'node on the plant topics (the runner starts the simulator node); repeat '
                   'it to run the same conditions with each and compare them (none is the '
                   'baseline; in-process controllers)')
    p.add_argument('--namespace', default='/', metavar='NS',
                   help='with --controller ros: namespace of the simulator node (default /)')
    p.add_argument('--controller-timeout', type=float, default=30.0, metavar='S',
                   help='with --controller ros: seconds to wait for the controller to appear '
                   '(default 30)')
    p.add_argument('--grade', metavar='BAG',
                   help='grade the stop recorded in BAG (a rosbag2 MCAP bag of the node on '
                   'this scenario) instead of running one')
    p.add_argument('--runs', type=int, metavar='N',
                   help='campaign: N stops with conditions drawn from wsp_test.campaign.*')
    p.add_argument('--jobs', type=int, metavar='J', help='local processes (default: all cores)')
    p.add_argument('--seed', type=int, default=0, metavar='S',
                   help='seed of the campaign draws (default 0)')
    p.add_argument('--set', action='append', metavar='NAME=VALUE',
                   help='override a parameter, or wsp_test.NAME=VALUE (repeatable)')
    p.add_argument('--report', metavar='DIR', help='write DIR/report.md and its plots')
    p.add_argument('--json', metavar='FILE', help='write the figures as JSON')
    p.add_argument('--scheduler', metavar='ADDRESS',
                   help='run on an existing Dask distributed cluster (tcp://HOST:PORT)')


def _parse_set(items):
    """``--set`` pairs: simulator names as for ``bogie_sim run``, ``wsp_test.*`` for the block."""
    import yaml

    from .scenario import validate_block_value

    sim_items, out = [], {}
    for item in items or []:
        name, _, text = item.partition('=')
        if not name.strip().startswith('wsp_test.'):
            sim_items.append(item)
            continue
        name = name.strip()
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            raise ConfigError(f'--set {name}: cannot parse value {text!r}') from None
        try:
            out[name] = validate_block_value(name[len('wsp_test.'):], value)
        except ConfigError as exc:
            raise ConfigError(f'--set {name}={text}: {exc}') from None
    out.update(parse_set(sim_items))
    return out


def _run_line(r):
    what = f"run {r['index']}"
    labels = r.get('labels') or {}
    if 'family' in labels:
        what = f"case {r['index']} ({labels['family']} at {labels['initial_speed']:g} m/s)"
    if r['failed']:
        return f"{what}: FAILED: {r['error']}"
    flags = [i for i, a in enumerate(r['axles']) if a['wrm_flag']]
    verdict = ''
    if 'passed' in r:
        failed = [k for k, v in r['limits'].items() if not v['passed']]
        verdict = ', PASS' if r['passed'] else f", FAIL ({', '.join(failed)})"
    util = r['adhesion_utilisation']
    return (f"{what}: stopping distance {r['stopping_distance']:.2f} m, extension "
            f"{r['extension_percent']:.2f} %, mean deceleration {r['mean_deceleration']:.3f} "
            "m/s^2, adhesion utilisation " + ('not limited' if util is None else f'{util:.3f}')
            + (f", WRM flag on axle(s) {', '.join(map(str, flags))}" if flags else '')
            + verdict)


def _summary_lines(result):
    names = result.get('controller_names') or [result['controller']]
    lines = []
    if result.get('programme'):
        for r in result['programme_references']:
            lines.append(f"reference stop at {r['initial_speed']:g} m/s: "
                         f"{r['stopping_distance']:.2f} m simulated, "
                         f"{r['closed_form_stopping_distance']:.2f} m closed form")
    else:
        ref, closed = result['reference'], result['closed_form']
        lines.append(f"reference stop: {ref['stopping_distance']:.2f} m simulated, "
                     f"{closed['stopping_distance']:.2f} m closed form")
    for name in names:
        per = result['controllers'][name]
        s = per['summary']
        prefix = f'{name}: ' if len(names) > 1 else ''
        lines += [prefix + _run_line(r) for r in per['runs']]
        ext = s['extension_percent']
        if result['campaign'] and ext['mean'] is not None:
            lines.append(f"{prefix}extension mean {ext['mean']:.2f} %, p95 {ext['p95']:.2f} %, "
                         f"max {ext['max']:.2f} %")
        noun = 'cases' if result.get('programme') else 'runs'
        lines.append(f"{prefix}{s['runs']} of {s['requested']} {noun} done, {s['failed']} "
                     f"failed, {s['wrm_flagged']} WRM flagged"
                     + (f", {s['passed']} passed the limits" if 'passed' in s else '')
                     + ('' if s['complete'] else ': INCOMPLETE'))
    return lines


def _load(args):
    """Return the programme or the scenario named on the command line, and the controllers."""
    from .campaign import controller_list
    from .programme import is_programme_file, load_programme
    from .scenario import load_scenario

    controllers = controller_list(args.controller or ['builtin'])
    if is_programme_file(args.scenario):
        if args.runs is not None:
            raise ConfigError(f'{args.scenario}: --runs draws a campaign from a scenario; a '
                              'programme runs its own cases')
        return load_programme(args.scenario, _parse_set(args.set)), None, controllers
    return None, load_scenario(args.scenario, _parse_set(args.set)), controllers


def _check_outputs(args):
    """Every output path is checked before the first run: a result must not be lost at the end."""
    from .report import check_output_dir, check_output_file

    if args.json:
        check_output_file(args.json, '--json')
    if args.report:
        check_output_dir(args.report)


def _check_args(args, controllers, programme):
    """ConfigError (one line) for options that do not go together or are out of range."""
    import math

    if args.runs is not None and args.runs < 1:
        raise ConfigError(f'--runs: {args.runs} must be at least 1')
    if args.jobs is not None and args.jobs < 1:
        raise ConfigError(f'--jobs: {args.jobs} must be at least 1')
    ros = ROS in controllers
    if ros and (len(controllers) > 1 or programme):
        raise ConfigError('--controller ros runs one controller over ROS on a scenario: not '
                          'side by side with others, nor a programme')
    if args.grade is not None and (len(controllers) > 1 or programme):
        raise ConfigError('--grade grades one recorded stop of a scenario: one --controller, '
                          'no programme')
    if not (math.isfinite(args.controller_timeout) and args.controller_timeout > 0.0):
        raise ConfigError(f'--controller-timeout: {args.controller_timeout:g} must be a '
                          'positive number of seconds')
    if args.grade is not None and (args.runs is not None or ros or args.scheduler
                                   or args.jobs is not None):
        raise ConfigError('--grade grades one recorded stop: no --runs, --jobs, --scheduler '
                          'or --controller ros with it')
    if ros and (args.scheduler or args.jobs is not None):
        raise ConfigError('--controller ros runs in real time, one run after another: no '
                          '--jobs or --scheduler')
    import re

    # a ROS namespace: tokens of letters, digits and underscores, not starting with a digit
    if not re.fullmatch(r'/?([A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*)?/?',
                        args.namespace):
        raise ConfigError(f'--namespace: {args.namespace!r} is not a ROS namespace (e.g. '
                          '/wagon1)')


def _sim_overrides(args):
    """Return the ``--set`` values of simulator parameters (for the node's ``-p``)."""
    return {k: v for k, v in _parse_set(args.set).items() if not k.startswith('wsp_test.')}


def _execute(args, programme, scenario, controllers):
    """Run (or grade) the test the options ask for; return its result."""
    if args.grade is not None:
        from .bag import grade_bag
        from .campaign import assemble_result, reference_stop

        reference, closed = reference_stop(scenario)
        run = grade_bag(args.grade, scenario)
        run.update(index=0)
        # a recorded stop: its controller was reached over ROS, whatever it was
        out = assemble_result(scenario, ROS, None, args.seed, [run], reference, closed,
                              False, requested=1)
        out.update(wall_time=0.0, jobs=1, scheduler=None)
        return out
    if controllers == [ROS]:
        # Imported here, not at module level: it keeps rclpy (and DDS) out of the in-process
        # runs, which must work where no ROS is installed.
        from ..ros.wsp_transport import run_wsp_test_ros

        return run_wsp_test_ros(
            scenario, namespace=args.namespace, runs=args.runs, seed=args.seed,
            controller_timeout=args.controller_timeout,
            bag_dir=_bag_dir(args.report, args.json), overrides=_sim_overrides(args))
    if programme is not None:
        from .programme import run_programme

        return run_programme(programme, controller=controllers, jobs=args.jobs,
                             scheduler=args.scheduler)
    from .campaign import run_wsp_test

    return run_wsp_test(scenario, controller=controllers, runs=args.runs, jobs=args.jobs,
                        seed=args.seed, scheduler=args.scheduler)


def _bag_dir(report, json_path):
    """Where the runs' bags go: the report folder, beside the JSON, or ./wsp_test_bags."""
    import os

    if report:
        return os.path.join(report, 'bags')
    if json_path:
        stem = os.path.splitext(os.path.basename(json_path))[0]
        return os.path.join(os.path.dirname(json_path) or '.', f'{stem}_bags')
    return 'wsp_test_bags'


def run(args):
    """Run the sub-command (``args`` from :func:`add_arguments`)."""
    started = time.monotonic()   # the report's wall time is the command's, not the runs'
    from .campaign import Terminated, WspTestError
    from .report import clear_in_progress, command_wall_time, mark_in_progress

    programme, scenario, controllers = _load(args)
    _check_before_runs(args, programme, scenario, controllers)
    if args.report:
        mark_in_progress(args.report, args.scenario)
    try:
        result = _execute(args, programme, scenario, controllers)
    except WspTestError as exc:
        if args.report:
            clear_in_progress(args.report)
        print(f'bogie_sim: {exc}', file=sys.stderr)
        return 1
    except (ConfigError, KeyboardInterrupt) as exc:
        # an input error found late (scheduler), or Ctrl-C / SIGTERM before the first run
        # (during the reference stop): no run was done, the earlier report stays as it was
        if args.report:
            clear_in_progress(args.report)
        if isinstance(exc, Terminated):
            return 128 + signal.SIGTERM
        raise
    result['command_wall_time'] = command_wall_time(started)
    _write_outputs(args, result)
    return _finish(result)


def _check_before_runs(args, programme, scenario, controllers) -> None:
    """Refuse (ConfigError) what would fail only after the runs: options, controllers, outputs."""
    from .controllers import check_controller_spec
    from .runner import check_runnable

    _check_args(args, controllers, programme)
    for name in controllers:
        if name != ROS:
            check_controller_spec(name)
        if args.grade is None:
            for sc in ([c['scenario'] for c in programme.cases] if programme else [scenario]):
                check_runnable(sc, name)
    _check_outputs(args)


def _write_outputs(args, result) -> None:
    """Write the report and the JSON; the in-progress mark goes whatever happens."""
    from .report import clear_in_progress, write_json, write_report

    try:
        if args.report:
            write_report(args.report, result)
        if args.json:
            write_json(args.json, result)
    finally:
        if args.report:
            clear_in_progress(args.report)


def _finish(result) -> int:
    """Print the summary and the ending; return the exit status."""
    from .campaign import Terminated

    for line in _summary_lines(result):
        print(line)
    s = result['summary']
    if result.get('ended'):
        print(f"bogie_sim: {result['ended']}", file=sys.stderr)
    if s['interrupted'] or result.get('interrupted_by') is not None:
        print('bogie_sim: interrupted: the report covers the runs done and is marked '
              'incomplete', file=sys.stderr)
        return (128 + signal.SIGTERM if isinstance(result.get('interrupted_by'), Terminated)
                else 130)
    failed = any(c['summary']['failed'] for c in result['controllers'].values())
    return 1 if failed or s.get('limits_exceeded') or result.get('ended') else 0
