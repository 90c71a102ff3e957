"""bogie_sim wsp-test: a test programme (families x speeds, limits), controllers side by side.

The runs use test/data/wsp_pneumatic_scenario.yaml (two-wheelset bogie, pneumatic disc brake
at 3.8 bar: a demanded adhesion of 0.11) from 3 and 4 m/s, stops of a few seconds.
"""
import json
import os

from cli_checks import one_line_error, run_wsp_cli
import pytest

from bogie_sim_ros.cli import main
from bogie_sim_ros.physics.errors import ConfigError
from bogie_sim_ros.wsp import load_scenario, run_wsp_test
from bogie_sim_ros.wsp.programme import evaluate_limits, figure_value, load_programme
from bogie_sim_ros.wsp.runner import AXLE_KEYS

HERE = os.path.dirname(__file__)
PNEUMATIC = os.path.join(HERE, 'data', 'wsp_pneumatic_scenario.yaml')
SHIPPED = os.path.join(HERE, '..', 'config', 'wsp_programme.yaml')

SMALL = f"""
wsp_programme:
  scenario: {PNEUMATIC}
  initial_speeds: [3.0, 4.0]
  limits:
    longest_locked: 1.0
    air_used.total: 0.5
  families:
    dry: {{}}
    wet:
      set:
        friction_coefficient: [0.05]
      limits:
        extension_percent: 50.0
"""


@pytest.fixture(scope='module')
def small_programme(tmp_path_factory):
    """Run the small programme with the example WSP and without one, its JSON and report."""
    d = tmp_path_factory.mktemp('prog')
    path = d / 'prog.yaml'
    path.write_text(SMALL)
    status = main(['wsp-test', str(path), '--controller', 'builtin', '--controller', 'none',
                   '--jobs', '1', '--json', str(d / 'p.json'), '--report', str(d / 'rep')])
    return status, json.loads((d / 'p.json').read_text()), d / 'rep'


def test_programme_runs_every_family_at_every_speed(small_programme):
    """4 cases (2 families x 2 speeds), each with its family, speed and figures."""
    _status, doc, _rep = small_programme
    cases = doc['cases']
    assert [(c['family'], c['initial_speed']) for c in cases] == [
        ('dry', 3.0), ('dry', 4.0), ('wet', 3.0), ('wet', 4.0)]
    assert all(not c['failed'] and c['stopping_distance'] > 0.0 for c in cases)
    # one reference stop per initial speed, shared by the families; the faster one longer
    refs = doc['references']
    assert [r['initial_speed'] for r in refs] == [3.0, 4.0]
    assert refs[1]['stopping_distance'] > refs[0]['stopping_distance']
    for c in cases:
        ref = refs[[3.0, 4.0].index(c['initial_speed'])]
        assert c['reference_stopping_distance'] == ref['stopping_distance']
        assert c['extension_percent'] == pytest.approx(
            100.0 * (c['stopping_distance'] / ref['stopping_distance'] - 1.0), rel=1e-12)
    # the dry rail (0.3) gives more than the demand (0.11): no extension within 1 %
    assert all(abs(c['extension_percent']) < 1.0 for c in cases if c['family'] == 'dry')


def test_programme_judges_every_case_against_its_limits(small_programme):
    """The verdicts follow from the figures in the JSON, with the family's limits added.

    The wet rail (0.05 of the 0.11 demanded) gives an extension above 50 %: those cases fail,
    and the exit status says so (1).
    """
    status, doc, rep = small_programme
    assert status == 1
    for c in doc['cases']:
        air = sum(a['air_used'] for a in c['axles'])
        assert c['limits']['air_used.total']['value'] == pytest.approx(air, rel=1e-12)
        locked = max(a['longest_locked'] for a in c['axles'])
        assert c['limits']['longest_locked']['value'] == locked
        expected = {'longest_locked': locked <= 1.0, 'air_used.total': air <= 0.5}
        if c['family'] == 'wet':
            expected['extension_percent'] = c['extension_percent'] <= 50.0
            assert not expected['extension_percent']
        else:
            assert 'extension_percent' not in c['limits']
        assert {k: v['passed'] for k, v in c['limits'].items()} == expected
        assert c['passed'] == all(expected.values())
    s = doc['summary']
    assert s['passed'] == sum(c['passed'] for c in doc['cases']) == 2
    report = (rep / 'report.md').read_text()
    assert report.startswith('# WSP test programme prog.yaml (scenario '
                             'wsp_pneumatic_scenario.yaml): complete')
    assert '## Programme' in report and '**FAIL**' in report


def test_controllers_side_by_side_on_the_same_cases(small_programme):
    """Both controllers ran every case; none is the baseline; the report compares them."""
    _status, doc, rep = small_programme
    assert doc['baseline'] == 'none'
    assert set(doc['controllers']) == {'builtin', 'none'}
    builtin, none = doc['controllers']['builtin'], doc['controllers']['none']
    assert builtin['runs'] == doc['cases'] and builtin['summary'] == doc['summary']
    assert [(r['family'], r['initial_speed']) for r in none['runs']] == [
        (r['family'], r['initial_speed']) for r in builtin['runs']]
    # wet rail without WSP: the axles lock for longer than the WRM limit
    assert all(r['axles'][0]['wrm_flag'] for r in none['runs'] if r['family'] == 'wet')
    report = (rep / 'report.md').read_text()
    assert '## Controllers side by side' in report and 'baseline is `none`' in report
    assert (rep / 'compare_extension.png').stat().st_size > 10_000
    assert (rep / 'compare_run.png').stat().st_size > 10_000


def test_one_stop_with_two_controllers_is_each_ones_own_stop(tmp_path, capsys):
    """``--controller builtin --controller none`` gives each the run it gives alone.

    A run is a function of its task alone, so the figures are bit-identical.
    """
    sets = ['--set', 'friction_coefficient=0.05', '--set', 'wsp_test.initial_speed=4.0']
    status, _, err = run_wsp_cli([PNEUMATIC, '--controller', 'builtin', '--controller', 'none',
                               *sets, '--jobs', '1', '--json', str(tmp_path / 'both.json'),
                               '--report', str(tmp_path / 'rep')], capsys)
    assert status == 0, err
    both = json.loads((tmp_path / 'both.json').read_text())
    sc = load_scenario(PNEUMATIC, {'friction_coefficient': [0.05],
                                   'wsp_test.initial_speed': 4.0})
    alone = run_wsp_test(sc, controller='none', jobs=1, progress=False)
    from bogie_sim_ros.wsp.campaign import json_document

    assert both['controllers']['none']['runs'] == json_document(alone)['runs']
    assert both['runs'] == both['controllers']['builtin']['runs']
    assert (tmp_path / 'rep' / 'compare_run.png').stat().st_size > 10_000
    assert 'shorter than `none`' in (tmp_path / 'rep' / 'report.md').read_text()


def test_a_controller_given_twice_is_refused(capsys):
    status, _, err = run_wsp_cli([PNEUMATIC, '--controller', 'none', '--controller', 'none'],
                              capsys)
    assert status == 2 and 'given twice' in one_line_error(err)


# ----------------------------------------------------------------- the programme file
def test_shipped_programme_has_the_type_test_families():
    """config/wsp_programme.yaml: low, extremely low, high->low, low->high, one rail.

    Each at three initial speeds; every case's scenario is valid (loading checks it).
    """
    prog = load_programme(SHIPPED)
    assert list(prog.families) == ['low_adhesion', 'extremely_low_adhesion', 'high_to_low',
                                   'low_to_high', 'one_rail']
    assert len(prog.initial_speeds) >= 3
    assert len(prog.cases) == 5 * len(prog.initial_speeds)
    one_rail = next(c for c in prog.cases if c['family'] == 'one_rail')['scenario']
    assert one_rail.params['adhesion_zones.rail'] == ['left']
    for case in prog.cases:
        assert case['scenario'].block['initial_speed'] == case['initial_speed']
        assert case['limits']['longest_locked'] == 1.0


@pytest.mark.parametrize('text, words', [
    ('  limits: {extenion_percent: 1.0}\n', "did you mean 'extension_percent'"),
    ('  limits: {max_slip: yes}\n', 'expected a finite number'),
    ('  set: {wsp_test.initial_speed: 3.0}\n', 'set by initial_speeds'),
    ('  sett: {}\n', "unknown wsp_programme key 'sett'"),
    ('  set: {wsp_test.brake.pressures: [2000000.0]}\n', 'above the supply pressure'),
])
def test_bad_programme_is_one_line(tmp_path, capsys, text, words):
    path = tmp_path / 'bad.yaml'
    path.write_text(f'wsp_programme:\n  scenario: {PNEUMATIC}\n  initial_speeds: [3.0]\n'
                    f'  families: {{dry: {{}}}}\n' + text)
    status, _, err = run_wsp_cli([str(path), '--controller', 'none'], capsys)
    assert status == 2
    line = one_line_error(err)
    assert words in line and 'bad.yaml' in line


def test_programme_refuses_runs(capsys):
    status, _, err = run_wsp_cli([SHIPPED, '--runs', '3'], capsys)
    assert status == 2 and 'a programme runs its own cases' in one_line_error(err)


def test_limit_figures_are_the_runs_own():
    """A limit names any figure of a run or of an axle; an object figure by its key."""
    run = {'failed': False, 'extension_percent': 12.0, 'axles': [
        {'air_used': 0.1, 'longest_locked': 0.2, 'time_above_slip': {'0.05': 1.5}},
        {'air_used': 0.3, 'longest_locked': 0.7, 'time_above_slip': {'0.05': 2.5}}]}
    assert figure_value(run, 'extension_percent') == 12.0
    assert figure_value(run, 'longest_locked') == 0.7
    assert figure_value(run, 'air_used.total') == pytest.approx(0.4)
    verdicts, passed = evaluate_limits(run, {'extension_percent': 10.0, 'air_used': 0.5})
    assert not verdicts['extension_percent']['passed'] and verdicts['air_used']['passed']
    assert not passed
    with pytest.raises(ConfigError, match="no such figure"):
        figure_value(run, 'no_such_figure')
    failed = {'failed': True, 'axles': []}
    assert evaluate_limits(failed, {'air_used': 1.0}) == (
        {'air_used': {'limit': 1.0, 'value': None, 'passed': False}}, False)
    if 'time_above_slip' in AXLE_KEYS:   # an object keyed by the slip level
        assert figure_value(run, 'time_above_slip.0.05') == 2.5
        assert figure_value(run, 'time_above_slip.0.05.total') == 4.0
    if 'sliding_energy' in AXLE_KEYS:   # the slide energy limit of a type test
        assert figure_value({'axles': [{'sliding_energy': 5.0}, {'sliding_energy': 7.0}]},
                            'sliding_energy') == 7.0


def test_runs_done_elsewhere_give_the_same_document():
    """Runs done elsewhere (not by the local executor) give run_wsp_test's document.

    The same run and reference through assemble_result: the same JSON.
    """
    from bogie_sim_ros.wsp.campaign import assemble_result, json_document

    sc = load_scenario(PNEUMATIC, {'wsp_test.initial_speed': 3.0})
    result = run_wsp_test(sc, controller='none', jobs=1, progress=False)
    run = {k: v for k, v in result['runs'][0].items()
           if not k.startswith(('reference_', 'extension_'))}
    again = assemble_result(sc, 'none', None, 0, [run], result['reference'],
                            result['closed_form'], False, requested=1)
    assert json_document(again) == json_document(result)
