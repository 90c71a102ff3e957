"""bogie_sim wsp-test: nothing lost, nothing silently wrong.

Output paths checked before the first run, SIGTERM handled as Ctrl-C, a stopped campaign ending
its workers at once with every finished run kept, an earlier report replaced only by a newer
one, brake demands the plant cannot follow refused. The campaigns use
test/data/wsp_pneumatic_scenario.yaml from 3 m/s (stops of about 3 s) with the test controller
``wsp_test_controllers:HangAfterWsp``, whose first runs end and every later one hangs: a stop
that waited for the runs in progress would never end.
"""
import json
import os
import signal
import subprocess
import time

from cli_checks import interruptible_cli_command, one_line_error, run_wsp_cli
import pytest

HERE = os.path.dirname(__file__)
TORQUE = os.path.join(HERE, 'data', 'wsp_torque_scenario.yaml')
PNEUMATIC = os.path.join(HERE, 'data', 'wsp_pneumatic_scenario.yaml')


# ----------------------------------------------------------------- output paths, before a run
@pytest.mark.parametrize('where', ['json', 'report'])
def test_an_unwritable_output_is_refused_before_the_first_run(tmp_path, capsys, where):
    """A JSON file in a missing folder, a report folder below a file: exit 2 before any run.

    Before, the whole test ran and its result was lost at the end ("cannot write"). The one
    line on stderr is the refusal: the line that says the runs have started never comes.
    """
    blocker = tmp_path / 'a_file'
    blocker.write_text('')
    args = {'json': ['--json', str(tmp_path / 'no' / 'such' / 'x.json'),
                     '--report', str(tmp_path / 'rep')],
            'report': ['--report', str(blocker / 'rep'),
                       '--json', str(tmp_path / 'x.json')]}[where]
    status, out, err = run_wsp_cli([TORQUE, '--controller', 'none', *args], capsys)
    assert status == 2
    line = one_line_error(err)
    assert 'cannot' in line and ('x.json' in line if where == 'json' else 'rep' in line)
    assert out == ''
    assert not (tmp_path / 'rep').exists() and not (tmp_path / 'x.json').exists()


# ----------------------------------------------------------------- brake demands
@pytest.mark.parametrize('demand, words', [
    ('pressures: [2000000.0]', 'above the supply pressure 500000 Pa'),
    ('pressures: [0.0]', 'gives no brake force'),
    ('pressures: [40000.0]', 'gives no brake force'),   # below the return spring's 46 kPa
])
def test_a_brake_demand_the_plant_cannot_follow_is_one_line(tmp_path, capsys, demand, words):
    """Above the supply, or no force at all: one line naming the value, exit 2.

    Before: a ValueError of the actuator or a ZeroDivisionError of the closed form.
    """
    text = open(PNEUMATIC, encoding='utf-8').read().replace('pressures: [380000.0]', demand)
    bad = tmp_path / 'bad.yaml'
    bad.write_text(text)
    status, _out, err = run_wsp_cli([str(bad), '--controller', 'none'], capsys)
    assert status == 2
    line = one_line_error(err)
    assert words in line and 'brake.pressures' in line and 'bad.yaml' in line


def test_a_zero_torque_demand_is_one_line(capsys):
    status, _out, err = run_wsp_cli([TORQUE, '--controller', 'none', '--set',
                                  'wsp_test.brake.torques=[0.0]'], capsys)
    assert status == 2 and 'gives no brake force' in one_line_error(err)


# ----------------------------------------------------------------- signals
def _start_campaign(tmp_path, jobs, finishing):
    tickets = tmp_path / 'tickets'
    tickets.mkdir()
    env = dict(os.environ, WSP_TEST_TICKETS=str(tickets), WSP_TEST_FINISHING=str(finishing),
               PYTHONPATH=os.pathsep.join([os.path.join(HERE, '..'), HERE,
                                           os.environ.get('PYTHONPATH', '')]))
    args = ['wsp-test', PNEUMATIC, '--controller', 'wsp_test_controllers:HangAfterWsp',
            '--runs', '12', '--jobs', str(jobs), '--set', 'wsp_test.initial_speed=3.0',
            '--report', str(tmp_path / 'rep'), '--json', str(tmp_path / 'c.json')]
    cmd = interruptible_cli_command(args)   # SIGINT at its default, as in a terminal
    proc = subprocess.Popen(cmd, env=env, stderr=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True)
    return proc, tickets


def _wait_for_hanging(proc, tickets, count):
    """Wait until ``count`` runs hang: every worker busy, so the runs before them finished."""
    deadline = time.monotonic() + 240.0
    while len(list(tickets.glob('hang*'))) < count:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, 'the campaign did not start its runs'
        time.sleep(0.1)   # polling the ticket folder, not a synchronisation


@pytest.mark.parametrize('signum, jobs, status', [
    (signal.SIGINT, 4, 130),
    (signal.SIGTERM, 2, 143),
    (signal.SIGTERM, 1, 143),
])
def test_a_stopped_campaign_keeps_every_finished_run_and_ends_at_once(tmp_path, signum, jobs,
                                                                      status):
    """Ctrl-C or SIGTERM while every worker holds a run that never ends.

    The first 2 runs finish, the others hang; once ``jobs`` runs hang (so both finished ones
    are done) the signal comes. The campaign must exit, with the report and JSON of exactly
    the 2 finished runs marked incomplete. Before: Ctrl-C waited for the runs in progress
    (here for ever; 58 s on a real campaign) and SIGTERM killed the campaign with nothing
    written. 60 s is a hang, not a slow machine.
    """
    proc, tickets = _start_campaign(tmp_path, jobs, finishing=2)
    try:
        _wait_for_hanging(proc, tickets, jobs)
        proc.send_signal(signum)
        _out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == status, err
    assert 'Traceback' not in err
    doc = json.loads((tmp_path / 'c.json').read_text())
    s = doc['summary']
    assert s['interrupted'] and not s['complete']
    assert s['runs'] == s['completed'] == 2 and s['requested'] == 12
    assert all(not r['failed'] and r['stopping_distance'] > 0.0 for r in doc['runs'])
    head = (tmp_path / 'rep' / 'report.md').read_text().splitlines()[0]
    assert 'INCOMPLETE: interrupted after 2 of 12 runs' in head
    assert not (tmp_path / 'rep' / 'IN_PROGRESS.md').exists()


# ----------------------------------------------------------------- an earlier report
@pytest.fixture
def earlier_report(tmp_path, capsys):
    """Write a complete report of a single stop (report.md and run.png) in tmp_path/rep."""
    rep = tmp_path / 'rep'
    status, _, err = run_wsp_cli([TORQUE, '--controller', 'none', '--set',
                               'wsp_test.initial_speed=3.0', '--report', str(rep)], capsys)
    assert status == 0, err
    assert (rep / 'run.png').exists()
    return rep, (rep / 'report.md').read_text()


def test_ctrl_c_before_the_first_run_leaves_the_earlier_report(earlier_report, monkeypatch,
                                                               capsys):
    """Ctrl-C during the reference stop of a new test into the same folder.

    Before, the earlier report.md was replaced by an "in progress" note at the start and that
    note removed on the Ctrl-C: the folder kept only the earlier plots.
    """
    from bogie_sim_ros.wsp import campaign

    rep, text = earlier_report

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(campaign, 'run_stop', interrupted)
    status, _, _ = run_wsp_cli([TORQUE, '--controller', 'none', '--report', str(rep)], capsys)
    assert status == 130
    assert (rep / 'report.md').read_text() == text
    assert (rep / 'run.png').exists()
    assert sorted(os.listdir(rep)) == ['report.md', 'run.png']   # no note, no staging folder


def test_a_newer_partial_report_replaces_the_earlier_whole(earlier_report):
    """The report of an interrupted campaign replaces the earlier single stop's report.

    Its plots go with it: run.png, which the new report does not show, is removed.
    """
    from bogie_sim_ros.wsp import load_scenario, run_wsp_test
    from bogie_sim_ros.wsp.report import write_report

    rep, _ = earlier_report
    seen = []

    def interrupt_after_two(result):
        seen.append(result['index'])
        if len(seen) == 2:
            raise KeyboardInterrupt

    sc = load_scenario(TORQUE, {'wsp_test.initial_speed': 3.0})
    result = run_wsp_test(sc, controller='none', runs=5, jobs=1, seed=1,
                          on_result=interrupt_after_two, progress=False)
    write_report(rep, result)
    text = (rep / 'report.md').read_text()
    assert text.startswith('# WSP test of wsp_torque_scenario.yaml: INCOMPLETE: interrupted '
                           'after 2 of 5 runs')
    assert sorted(os.listdir(rep)) == ['distributions.png', 'report.md']


def test_a_report_that_fails_to_write_leaves_the_earlier(earlier_report, monkeypatch):
    from bogie_sim_ros.physics.errors import ConfigError
    from bogie_sim_ros.wsp import load_scenario, report, run_wsp_test

    rep, text = earlier_report
    sc = load_scenario(TORQUE, {'wsp_test.initial_speed': 3.0})
    result = run_wsp_test(sc, controller='none', jobs=1, progress=False)

    def full_disk(path, *args):
        raise ConfigError(f'{path}: cannot write: No space left on device')

    monkeypatch.setattr(report, '_plot_run', full_disk)
    with pytest.raises(ConfigError, match='No space left'):
        report.write_report(rep, result)
    assert (rep / 'report.md').read_text() == text
    assert sorted(os.listdir(rep)) == ['report.md', 'run.png']
