"""bogie_sim wsp-test: reference stop, figures, campaigns (1 job, 2 jobs, Dask), bad input.

The scenario test/data/wsp_torque_scenario.yaml is the paper's two-wheelset bogie with the
torque actuator (no valves), 10 m/s, 6 kN m per axle: a demanded adhesion of 0.128, below the
dry rail (0.3), above a wet one (0.05). Stops are short so that campaigns stay cheap.
"""
import contextlib
import json
import os
import time

from cli_checks import interruptible_cli_command, one_line_error, run_wsp_cli
import numpy as np
import pytest

from bogie_sim_ros.cli import main
from bogie_sim_ros.physics.constants import GRAVITY
from bogie_sim_ros.physics.params import load_params_file
from bogie_sim_ros.wsp import (
    closed_form_stopping_distance,
    draw_conditions,
    load_scenario,
    metrics,
    run_wsp_test,
)
from bogie_sim_ros.wsp.controllers import ControllerError, checked_valves

HERE = os.path.dirname(__file__)
TORQUE = os.path.join(HERE, 'data', 'wsp_torque_scenario.yaml')
# two-wheelset bogie, pneumatic disc brake at 3.8 bar (demanded adhesion 0.11), sensors, 12 m/s
PNEUMATIC = os.path.join(HERE, 'data', 'wsp_pneumatic_scenario.yaml')
WET = 'friction_coefficient=0.05'


# ----------------------------------------------------------------- reference stop
def test_dry_rail_no_extension_and_reference_matches_closed_form(tmp_path, capsys):
    """Demand below the dry adhesion.

    The stop is the reference stop (extension 0 within 1 %), and the simulated reference agrees
    with the CEN/TR 17315-style closed form within 2 % (the closed form neglects only the
    micro-slip creep and the suspension's longitudinal oscillation at the demand step, both well
    below 1 % here).
    """
    out_json = tmp_path / 'run.json'
    status, _out, err = run_wsp_cli([TORQUE, '--controller', 'none', '--json', str(out_json),
                                 '--report', str(tmp_path / 'rep')], capsys)
    assert status == 0, err
    doc = json.loads(out_json.read_text())
    run = doc['runs'][0]
    assert not run['failed']
    assert abs(run['extension_percent']) < 1.0
    rel = abs(run['reference_stopping_distance']
              - run['reference_stopping_distance_closed_form']) / run[
        'reference_stopping_distance_closed_form']
    assert rel < 0.02
    assert all(not a['wrm_flag'] and a['time_sliding'] == 0.0 for a in run['axles'])
    # torque actuator: no air figure, reported as null, not as 0
    assert all(a['air_used'] is None for a in run['axles'])
    report = (tmp_path / 'rep' / 'report.md').read_text()
    assert report.startswith('# WSP test of wsp_torque_scenario.yaml: complete')
    assert (tmp_path / 'rep' / 'run.png').stat().st_size > 10_000


def test_closed_form_by_hand():
    """The closed form against the numbers by hand.

    m = 2 * 1200 + 20 000 kg (paper section 5.2), m_eq = m + 2 * 112 / 0.425^2 (paper Table 2 I_yy,
    r0), F = 2 * 6000 / 0.425 N; a linear build-up of 1 s counts half (EN 14531-1 equivalent
    response time).
    """
    sc = load_scenario(TORQUE, {'wsp_test.brake.ramp_time': 1.0})
    from bogie_sim_ros.physics.params import resolve_params

    cf = closed_form_stopping_distance(resolve_params(sc.params), sc.block, sc.num_axles)
    m_eq = 22400.0 + 2 * 112.0 / 0.425 ** 2
    a = 2 * 6000.0 / 0.425 / m_eq
    expected = 10.0 * 0.5 + (10.0 ** 2 - 0.5 ** 2) / (2 * a)
    assert cf['stopping_distance'] == pytest.approx(expected, rel=1e-12)
    assert cf['adhesion_demand'] == pytest.approx(2 * 6000.0 / 0.425 / (22400.0 * GRAVITY))


def test_ramped_demand_reference_matches_closed_form():
    """With a 1 s linear build-up the simulated reference still agrees with the closed form.

    The closed form takes t_e = t_b / 2; agreement within 2 % (the tolerance of the issue; the
    residual is the distance the ramp's deceleration takes off during the build-up,
    a t_b^2 / 24 ~ 0.05 m here).
    """
    sc = load_scenario(TORQUE, {'wsp_test.brake.ramp_time': 1.0})
    result = run_wsp_test(sc, controller='none', jobs=1)
    ref = result['reference']['stopping_distance']
    cf = result['closed_form']['stopping_distance']
    assert abs(ref - cf) / cf < 0.02


# ----------------------------------------------------------------- low adhesion, no WSP
def test_controller_none_locks_and_report_flags_it(tmp_path, capsys):
    """No WSP at mu = 0.05 everywhere: the axles lock and the report flags it.

    mu = 0.05 everywhere, no WSP: 6 kN m exceeds the 0.05 adhesion limit (Eq. 3), the axles lock;
    the lock lasts most of the stop, far past the 1 s WRM limit; the locked stop decelerates at
    mu g (sliding friction, closed form) within 5 % (the wheelset inertia no longer counts once
    locked; the residual is the initial build-up of the slide).
    """
    out_json = tmp_path / 'run.json'
    status, out, err = run_wsp_cli([TORQUE, '--controller', 'none', '--set',
                                 'friction_coefficient=0.05', '--json', str(out_json),
                                 '--report', str(tmp_path / 'rep')], capsys)
    assert status == 0, err
    run = json.loads(out_json.read_text())['runs'][0]
    assert run['extension_percent'] > 100.0   # 0.128 demanded against 0.05 available
    for axle in run['axles']:
        assert axle['wrm_flag']
        assert axle['longest_locked'] > 0.5 * run['stopping_time']
        assert axle['max_slip'] > 0.95
    assert run['mean_deceleration'] == pytest.approx(0.05 * GRAVITY, rel=0.05)
    assert run['adhesion_utilisation'] == pytest.approx(1.0, abs=0.05)
    report = (tmp_path / 'rep' / 'report.md').read_text()
    assert 'FLAGGED' in report and 'axle 0, axle 1' in report
    assert 'WRM flag on axle(s) 0, 1' in out


# ----------------------------------------------------------------- the pneumatic plant
def test_dry_rail_with_the_example_wsp(tmp_path, capsys):
    """Dry rail, 3.8 bar (demanded adhesion 0.11 < 0.3).

    The WSP must not act, extension 0 within 1 %; the simulated reference agrees with the closed
    form within 2 % (the closed form's equivalent-time step is known to overestimate by
    a tau^2 / 2 = 0.8 m here, 1 %: the deceleration during the cylinder's build-up, see
    reference.py).
    """
    out_json = tmp_path / 'run.json'
    status, _, err = run_wsp_cli([PNEUMATIC, '--json', str(out_json)], capsys)
    assert status == 0, err
    run = json.loads(out_json.read_text())['runs'][0]
    assert abs(run['extension_percent']) < 1.0
    cf = run['reference_stopping_distance_closed_form']
    assert abs(run['reference_stopping_distance'] - cf) / cf < 0.02
    # one fill of two 2-litre cylinders to 3.8 bar: 2 * 2e-3 m^3 * 3.8e5 / 101325 Pa (isothermal,
    # the plant's free-air count) within 1 % (the dead time leaves the fill a little short)
    one_fill = 2 * 2.0e-3 * 3.8e5 / 101325.0
    for axle in run['axles']:
        assert axle['air_used'] == pytest.approx(one_fill, rel=0.01)


@pytest.fixture(scope='module')
def wet_stops(tmp_path_factory):
    """Run the stop at mu = 0.05 (wet falling friction) with the example WSP and with none."""
    out = {}
    for controller in ('builtin', 'none'):
        d = tmp_path_factory.mktemp(controller)
        status = main(['wsp-test', PNEUMATIC, '--controller', controller, '--set', WET,
                       '--json', str(d / 'run.json'), '--report', str(d / 'rep')])
        out[controller] = (status, json.loads((d / 'run.json').read_text())['runs'][0],
                           (d / 'rep' / 'report.md').read_text())
    return out


def test_low_adhesion_example_wsp_completes_without_wrm_flag(wet_stops):
    """The stop completes, with an extension (the rail gives 0.05 of the 0.11 demanded).

    No axle stays locked past the 1 s WRM limit; each re-application costs air.
    """
    status, run, report = wet_stops['builtin']
    assert status == 0 and not run['failed']
    assert run['extension_percent'] > 0.0
    assert not any(a['wrm_flag'] for a in run['axles'])
    assert all(a['longest_locked'] < 1.0 for a in run['axles'])
    assert 'FLAGGED' not in report and '| ok |' in report


def test_low_adhesion_without_wsp_locks_and_is_flagged(wet_stops):
    """No WSP: the axles lock for most of the stop (WRM flag).

    With falling friction the locked stop is longer than the example WSP's; one cylinder fill only.
    """
    status, run, report = wet_stops['none']
    assert status == 0
    wsp = wet_stops['builtin'][1]
    assert all(a['wrm_flag'] and a['longest_locked'] > 0.5 * run['stopping_time']
               for a in run['axles'])
    assert run['stopping_distance'] > wsp['stopping_distance']
    assert all(a['air_used'] < b['air_used'] for a, b in zip(run['axles'], wsp['axles'],
                                                              strict=True))
    assert 'FLAGGED' in report


@pytest.mark.parametrize('controller, message', [
    ('wsp_test_controllers:RaisingWsp', 'step raised RuntimeError: sensor bus timeout'),
    ('wsp_test_controllers:NanWsp', 'non-finite'),
])
def test_misbehaving_controller_fails_its_runs_and_the_campaign_goes_on(
        tmp_path, capsys, controller, message):
    out_json = tmp_path / 'c.json'
    status, _out, _err = run_wsp_cli([PNEUMATIC, '--controller', controller, '--runs', '2',
                                 '--jobs', '1', '--set', 'wsp_test.initial_speed=5.0',
                                 '--json', str(out_json), '--report', str(tmp_path / 'rep')],
                                capsys)
    assert status == 1
    doc = json.loads(out_json.read_text())
    assert doc['summary']['runs'] == 2 and doc['summary']['failed'] == 2
    for run in doc['runs']:
        assert run['failed'] and message in run['error']
        assert run['stopping_distance'] is None
    report = (tmp_path / 'rep' / 'report.md').read_text()
    assert report.count('FAILED: ') == 2 and message in report


def test_controller_needs_the_valves(capsys):
    status, _, err = run_wsp_cli([TORQUE, '--controller', 'builtin'], capsys)
    assert status == 2 and "brake.actuator: pneumatic" in one_line_error(err)


# ----------------------------------------------------------------- campaigns
def test_draws_depend_on_seed_and_index_only():
    block = load_scenario(TORQUE).block
    a = [draw_conditions(block, 7, k)['conditions'] for k in range(5)]
    b = [draw_conditions(block, 7, k)['conditions'] for k in reversed(range(5))][::-1]
    assert a == b
    assert len({c['friction_coefficient'] for c in a}) == 5
    lo, hi = block['campaign.friction_coefficient']
    assert all(lo <= c['friction_coefficient'] <= hi for c in a)
    assert draw_conditions(block, 8, 0) != draw_conditions(block, 7, 0)


# the campaign: 20 stops of the example WSP from 5 m/s (short: the machine is shared), mu drawn
# from [0.04, 0.1]
CAMPAIGN = [PNEUMATIC, '--controller', 'builtin', '--runs', '20', '--seed', '3', '--set',
            'wsp_test.initial_speed=5.0']


@pytest.fixture(scope='module')
def campaign_one_job(tmp_path_factory):
    path = tmp_path_factory.mktemp('c1') / 'c.json'
    assert main(['wsp-test', *CAMPAIGN, '--jobs', '1', '--json', str(path)]) == 0
    return path.read_text()


def test_campaign_same_json_on_one_and_two_jobs(campaign_one_job, tmp_path, capsys):
    """20 runs, same seed: bit-identical JSON on 1 and 2 local processes."""
    path = tmp_path / 'c2.json'
    status, _, err = run_wsp_cli([*CAMPAIGN, '--jobs', '2', '--json', str(path), '--report',
                               str(tmp_path / 'rep')], capsys)
    assert status == 0, err
    assert path.read_text() == campaign_one_job
    doc = json.loads(campaign_one_job)
    s = doc['summary']
    assert s['runs'] == s['completed'] == 20 and s['complete']
    ext = [r['extension_percent'] for r in doc['runs']]
    assert s['extension_percent']['max'] == max(ext)
    assert s['extension_percent']['p95'] == pytest.approx(float(np.percentile(ext, 95)))
    assert (tmp_path / 'rep' / 'distributions.png').exists()
    # the run with the largest extension simulated again for its plots (traces stay home)
    assert (tmp_path / 'rep' / 'worst_run.png').exists()
    assert s['air_used']['max'] > 0.0


def test_campaign_same_json_on_a_dask_cluster(campaign_one_job, tmp_path, capsys):
    """The same campaign on a Dask LocalCluster gives the same JSON again.

    Two worker processes, as a real cluster (the tasks and results are pickled), started with
    the package's preload: each holds the compiled step loop before any run (dask_preload),
    and the JSON is the same again.
    """
    distributed = pytest.importorskip('distributed')
    from bogie_sim_ros.wsp import dask_preload

    with distributed.LocalCluster(processes=True, n_workers=2, threads_per_worker=1,
                                  dashboard_address=None,
                                  preload=['bogie_sim_ros.wsp.dask_preload']) as cluster:
        with distributed.Client(cluster) as client:
            assert list(client.run(dask_preload.kernels_loaded).values()) == [True, True]
        path = tmp_path / 'd.json'
        status, _, err = run_wsp_cli([*CAMPAIGN, '--scheduler', cluster.scheduler_address,
                                   '--json', str(path)], capsys)
    assert status == 0, err
    assert path.read_text() == campaign_one_job


def test_interrupted_campaign_reports_runs_done_as_incomplete(tmp_path):
    """Ctrl-C (KeyboardInterrupt while waiting for runs) stops the campaign.

    The runs done are kept and the summary says incomplete.
    """
    from bogie_sim_ros.wsp.report import write_report

    sc = load_scenario(TORQUE, {'wsp_test.initial_speed': 5.0})
    seen = []

    def interrupt_after_two(result):
        seen.append(result['index'])
        if len(seen) == 2:
            raise KeyboardInterrupt

    result = run_wsp_test(sc, controller='none', runs=6, jobs=1, seed=1,
                          on_result=interrupt_after_two)
    s = result['summary']
    assert s['interrupted'] and not s['complete']
    assert s['runs'] == 2 and s['requested'] == 6
    write_report(tmp_path, result)
    head = (tmp_path / 'report.md').read_text().splitlines()[0]
    assert 'INCOMPLETE: interrupted after 2 of 6 runs' in head


# ----------------------------------------------------------------- bad input
def test_unknown_controller(capsys, tmp_path):
    status, _, err = run_wsp_cli([TORQUE, '--controller', 'no_such_module:Wsp', '--report',
                               str(tmp_path / 'rep')], capsys)
    assert status == 2
    assert 'no_such_module' in one_line_error(err)
    assert not (tmp_path / 'rep').exists()   # no report of a test that never ran
    status, _, err = run_wsp_cli([TORQUE, '--controller', 'json:NoSuchClass'], capsys)
    assert status == 2 and 'NoSuchClass' in one_line_error(err)
    status, _, err = run_wsp_cli([TORQUE, '--controller', 'nonsense'], capsys)
    assert status == 2 and 'MODULE:CLASS' in one_line_error(err)


def test_scenario_without_stop_criterion(tmp_path, capsys):
    bad = tmp_path / 'nostop.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    model: two_wheelset\n'
                   'wsp_test:\n  ros__parameters:\n    brake:\n      torques: [6000.0]\n')
    status, _, err = run_wsp_cli([str(bad), '--controller', 'none'], capsys)
    assert status == 2
    assert 'stop criterion' in one_line_error(err)


@pytest.mark.parametrize('extra, words', [
    ('    brake:\n      torques: [6000.0]\n      pressures: [300000.0]\n'
     '    stop:\n      speed: 0.5\n', 'one of them'),
    ('    brake:\n      torques: [1.0, 2.0, 3.0]\n    stop:\n      speed: 0.5\n',
     'one per axle'),
    ('    brake:\n      torques: [6000.0]\n    stop:\n      speed: 0.5\n    wrm_limt: 1.0\n',
     "did you mean 'wrm_limit'"),
    ('    brake:\n      torques: [6000.0]\n    stop:\n      speed: 0.5\n    campaign:\n'
     '      friction_coefficient: [0.2, 0.1]\n', 'range [low, high]'),
])
def test_bad_scenario_block(tmp_path, capsys, extra, words):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    model: two_wheelset\n'
                   'wsp_test:\n  ros__parameters:\n' + extra)
    status, _, err = run_wsp_cli([str(bad), '--controller', 'none'], capsys)
    assert status == 2
    line = one_line_error(err)
    assert words in line and 'bad.yaml' in line


def test_unreachable_scheduler(capsys, tmp_path):
    pytest.importorskip('distributed')
    status, _, err = run_wsp_cli([TORQUE, '--controller', 'none', '--runs', '2',
                               '--scheduler', 'tcp://127.0.0.1:9', '--report',
                               str(tmp_path / 'rep')], capsys)
    assert status == 2
    assert 'cannot reach the Dask scheduler' in one_line_error(err)
    assert not (tmp_path / 'rep' / 'report.md').exists()


def test_runs_without_ranges(tmp_path, capsys):
    bad = tmp_path / 'noranges.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    model: two_wheelset\n'
                   'wsp_test:\n  ros__parameters:\n    brake:\n      torques: [6000.0]\n'
                   '    stop:\n      speed: 0.5\n')
    status, _, err = run_wsp_cli([str(bad), '--controller', 'none', '--runs', '3'], capsys)
    assert status == 2 and 'ranges to draw from' in one_line_error(err)


def test_controller_return_values_checked():
    ok = checked_valves('x', np.zeros((2, 2), dtype=bool), 2)
    assert ok.dtype == bool and ok.shape == (2, 2)
    assert checked_valves('x', [[1, 0], [0, 1]], 2).tolist() == [[True, False], [False, True]]
    with pytest.raises(ControllerError, match='non-finite'):
        checked_valves('x', [[np.nan, 0.0], [0.0, 0.0]], 2)
    with pytest.raises(ControllerError, match='shape'):
        checked_valves('x', [True, False], 2)
    with pytest.raises(ControllerError, match='expected bool'):
        checked_valves('x', [['a', 'b'], ['c', 'd']], 2)


# ----------------------------------------------------------------- files and figures
def test_scenario_file_is_a_parameter_file():
    """The simulator's reader skips the wsp_test section.

    The node's rcl parser accepts the whole file (it parses every section).
    """
    assert 'stop.speed' not in load_params_file(TORQUE)
    rclpy = pytest.importorskip('rclpy')
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(args=['x', '--ros-args', '--params-file', TORQUE], context=ctx)
    rclpy.shutdown(context=ctx)


def test_interval_figures():
    tick = 0.01
    mask = np.array([0, 1, 1, 0, 1, 1, 1, 0, 1], dtype=bool)
    assert metrics.longest_interval(mask, tick) == pytest.approx(0.03)
    assert metrics.time_above(mask, tick) == pytest.approx(0.06)
    assert metrics.longest_interval(np.zeros(4, dtype=bool), tick) == 0.0
    assert metrics.longest_interval(np.ones(4, dtype=bool), tick) == pytest.approx(0.04)
    # constant mu along the stop: its distance-weighted mean is that mu
    assert metrics.distance_weighted_mean([0.1, 0.1], [3.0, 1.0], tick) == pytest.approx(0.1)


# ----------------------------------------------------------------- the scenario files
CONFIG = os.path.join(HERE, '..', 'config')
WSP_CONFIGS = ['wsp_low_adhesion.yaml', 'wsp_sudden_change.yaml', 'wsp_campaign.yaml']


@pytest.mark.parametrize('name', WSP_CONFIGS)
def test_scenario_files_state_the_vehicle_and_brake_of_their_sources(name):
    """The scenarios repeat the vehicle and the brake set; they must say the same.

    The scenarios repeat the vehicle and the brake set of config/four_axle_vehicle.yaml and
    config/brake_pneumatic_passenger.yaml (one file per scenario); they must say the same.

    The reference is the vehicle file with the brake overlay loaded over it (two
    --params-file, the later wins): the vehicle file states the same brake values with
    brake.actuator left at 'torque' (its model tests command torques), the overlay switches it
    to 'pneumatic', which a WSP scenario needs (the valves act on the cylinders).
    """
    given = load_params_file(os.path.join(CONFIG, name))
    sc = load_scenario(os.path.join(CONFIG, name))
    assert sc.num_axles == 4 and sc.block['stop.speed'] > 0.0
    reference = {}
    for source in ('four_axle_vehicle.yaml', 'brake_pneumatic_passenger.yaml'):
        for key, value in load_params_file(os.path.join(CONFIG, source)).items():
            reference[key] = (source, value)
    for key, (source, value) in reference.items():
        if key in given and key not in ('initial_speed', 'friction_coefficient') and not (
                key.startswith('adhesion.')):
            assert given[key] == value, (name, source, key)
    rclpy = pytest.importorskip('rclpy')
    from rclpy.context import Context

    ctx = Context()   # rcl parses every section of the file the node is given
    rclpy.init(args=['x', '--ros-args', '--params-file', os.path.join(CONFIG, name)],
               context=ctx)
    rclpy.shutdown(context=ctx)


def test_low_adhesion_scenario_file_with_the_example_wsp(tmp_path, capsys):
    """config/wsp_low_adhesion.yaml from 12 m/s: the stop completes with an extension.

    config/wsp_low_adhesion.yaml (four-axle coach, 3.8 bar, mu 0.05 zone) from 12 m/s (the file's
    25 m/s stop is the benchmark's): the stop completes, extension > 0, no WRM flag; the reference
    agrees with the closed form within 2 %.
    """
    out_json = tmp_path / 'run.json'
    status, _, err = run_wsp_cli([os.path.join(CONFIG, 'wsp_low_adhesion.yaml'), '--set',
                               'wsp_test.initial_speed=12.0', '--json', str(out_json)], capsys)
    assert status == 0, err
    run = json.loads(out_json.read_text())['runs'][0]
    assert not run['failed'] and run['extension_percent'] > 0.0
    assert not any(a['wrm_flag'] for a in run['axles'])
    cf = run['reference_stopping_distance_closed_form']
    assert abs(run['reference_stopping_distance'] - cf) / cf < 0.02


def test_ctrl_c_writes_the_report_of_the_runs_done(tmp_path):
    """SIGINT to a running campaign (2 processes).

    Exit 130, report and JSON of the runs done, marked incomplete. The signal is sent once the
    command says the runs have started (a line on stderr), not after a sleep, and only once: the
    first Ctrl-C must be acted on.
    """
    import signal
    import subprocess

    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [os.path.join(HERE, '..'), os.environ.get('PYTHONPATH', '')]))
    args = ['wsp-test', TORQUE, '--controller', 'none', '--runs', '200', '--jobs', '2',
            '--set', 'friction_coefficient=0.05',
            '--report', str(tmp_path / 'rep'), '--json', str(tmp_path / 'c.json')]
    cmd = interruptible_cli_command(args)   # SIGINT at its default, as in a terminal
    proc = subprocess.Popen(cmd, env=env, stderr=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True)
    try:
        line = proc.stderr.readline()
        assert 'run(s) on 2 job(s)' in line, line + proc.stderr.read()
        # one Ctrl-C, as a user presses it; the runs in progress (about 2 s each) finish
        # unseen, so 120 s is a hang, not a slow machine
        proc.send_signal(signal.SIGINT)
        _out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert 'Traceback' not in err
    doc = json.loads((tmp_path / 'c.json').read_text())
    assert doc['summary']['interrupted'] and not doc['summary']['complete']
    assert doc['summary']['runs'] < 200
    head = (tmp_path / 'rep' / 'report.md').read_text().splitlines()[0]
    assert 'INCOMPLETE: interrupted after' in head


def _state_and_parent(pid):
    """Return (state letter, parent pid) of process ``pid`` from /proc (Linux); None if gone."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            # "pid (comm) state ppid ...": comm may hold spaces, the last ')' ends it
            state, ppid = f.read().rsplit(')', 1)[1].split()[:2]
    except OSError:
        return None
    return state, int(ppid)


def _alive(pid):
    found = _state_and_parent(pid)
    return found is not None and found[0] != 'Z'


def _children(pid):
    """Return the live (not zombie) processes whose parent is ``pid``."""
    found = ((int(e), _state_and_parent(e)) for e in os.listdir('/proc') if e.isdigit())
    return [child for child, sp in found if sp is not None and sp[0] != 'Z' and sp[1] == pid]


@pytest.mark.skipif(not os.path.isdir('/proc'), reason='reads /proc (Linux)')
def test_killed_campaign_leaves_no_worker_behind(tmp_path):
    """SIGKILL to a campaign on 2 processes: its workers end too.

    Before, they waited on the pool's queue for ever. The workers must end within a few
    polls (PARENT_POLL = 0.5 s); 30 s is a hang, not a slow machine.
    """
    import signal
    import subprocess
    import sys

    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [os.path.join(HERE, '..'), os.environ.get('PYTHONPATH', '')]))
    cmd = [sys.executable, '-m', 'bogie_sim_ros.cli', 'wsp-test', TORQUE, '--controller',
           'none', '--runs', '200', '--jobs', '2', '--set', 'friction_coefficient=0.05',
           '--report', str(tmp_path / 'rep')]
    proc = subprocess.Popen(cmd, env=env, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
                            text=True)
    workers = []
    try:
        line = proc.stderr.readline()
        assert 'run(s) on 2 job(s)' in line, line + proc.stderr.read()
        deadline = time.monotonic() + 60.0
        while len(workers) < 2 and time.monotonic() < deadline:
            workers = _children(proc.pid)
            time.sleep(0.05)   # polling /proc for the pool's start, not a synchronisation
        assert len(workers) >= 2, workers
        proc.kill()
        proc.wait(timeout=20)
        deadline = time.monotonic() + 30.0
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        left = [w for w in workers if _alive(w)]
        assert not left, f'workers {left} outlived their killed campaign'
    finally:
        if proc.poll() is None:
            proc.kill()
        for w in workers:
            if _alive(w):   # only a worker that outlived the test (a dead one's pid is free)
                with contextlib.suppress(OSError):
                    os.kill(w, signal.SIGKILL)


@pytest.mark.parametrize('args, words', [
    (['--runs', '0'], '--runs: 0'),
    (['--jobs', '0'], '--jobs: 0'),
    (['--set', 'wsp_test.stop.speed=-1'], "'stop.speed'"),
    (['--set', 'wsp_test.no_such=1'], "unknown wsp_test parameter 'no_such'"),
    (['--set', 'frction_coefficient=0.1'], "did you mean 'friction_coefficient'"),
    (['--grade', 'x', '--runs', '2'], '--grade grades one recorded stop'),
    (['--controller', 'ros', '--jobs', '2'], 'no --jobs or --scheduler'),
    (['--controller', 'ros', '--namespace', '1bad'], "--namespace: '1bad' is not a ROS"),
    (['--controller', 'ros', '--controller-timeout', '0'], '--controller-timeout: 0'),
    (['--grade', '/no/such/bag'], 'not a rosbag2 bag directory'),
])
def test_bad_options(capsys, args, words):
    if '--controller' not in args:
        args = ['--controller', 'none', *args]
    status, _, err = run_wsp_cli([TORQUE, *args], capsys)
    assert status == 2
    assert words in one_line_error(err)


def test_in_process_runs_say_their_transport(tmp_path, capsys):
    """Each run's JSON says how the controller was reached: 'process', no bag."""
    status, _, _ = run_wsp_cli([TORQUE, '--controller', 'none', '--json',
                             str(tmp_path / 'r.json')], capsys)
    assert status == 0
    run = json.loads((tmp_path / 'r.json').read_text())['runs'][0]
    assert run['transport'] == 'process'
    assert run['bag'] is None and run['refused_commands'] is None


def test_controller_ros_needs_the_valves(capsys):
    status, _, err = run_wsp_cli([TORQUE, '--controller', 'ros'], capsys)
    assert status == 2 and "need 'brake.actuator: pneumatic'" in one_line_error(err)
