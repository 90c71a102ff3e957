"""The offline CLI as a user runs it: `bogie_sim run`, `critical-speed`, `validate`, --help."""
import csv
import os
import subprocess
import sys

from cli_checks import REFUSED_FILES
import pytest

REPO = os.path.join(os.path.dirname(__file__), '..')
CONFIG = os.path.join(REPO, 'config')


def _cli(*args, timeout=300):
    return subprocess.run([sys.executable, '-m', 'bogie_sim_ros.cli', *args],
                          capture_output=True, text=True, timeout=timeout, cwd=REPO)


def test_help_lists_the_sub_commands():
    r = _cli('--help')
    assert r.returncode == 0
    for word in ('run', 'contact', 'critical-speed', 'validate'):
        assert word in r.stdout


def test_run_writes_the_design_csv_columns_and_a_plot(tmp_path):
    """The CSV has DESIGN.md's columns and rows; the plot is written.

    DESIGN.md: `time`, then per wheelset speed, angular_velocity, lateral_displacement,
    yaw, brake_torque, longitudinal_creep_force (both wheels), skid (0/1); rows at
    publish_rate (100 Hz) from t = 0, so 3 s give 301 rows.
    """
    out_csv, out_png = tmp_path / 'run.csv', tmp_path / 'run.png'
    r = _cli('run', os.path.join(CONFIG, 'paper_fig14.yaml'), '--duration', '3',
             '--set', 'brake_schedule.times=[1.0, 1.0]', '--csv', str(out_csv),
             '--plot', str(out_png))
    assert r.returncode == 0, r.stderr
    with open(out_csv, newline='') as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 301
    for i in (0, 1):
        for name in ('speed', 'angular_velocity', 'lateral_displacement', 'yaw',
                     'brake_torque', 'longitudinal_creep_force', 'skid'):
            assert f'wheelset_{i}_{name}' in rows[0]
    last = rows[-1]
    assert float(last['time']) == pytest.approx(3.0)
    # both braked with 25 kN m at t = 1 s: skidding at 3 s, the creep force of each wheelset
    # at its limit -mu N, N = (m_ws + m_frame / 2) g = 11 200 kg x 9.81 (config file; 2 %:
    # the normal loads move with the lateral motion)
    assert last['wheelset_0_skid'] == '1' and last['wheelset_1_skid'] == '1'
    for i in (0, 1):
        assert float(last[f'wheelset_{i}_longitudinal_creep_force']) == pytest.approx(
            -0.3 * 11200 * 9.81, rel=0.02)
    assert float(last['wheelset_0_brake_torque']) > 0
    assert out_png.stat().st_size > 10_000   # a real figure, not an empty file


def test_critical_speed_command_reports_a_speed():
    """A coarse sweep (resolution 1 m/s) of the paper's bogie finds the critical speed.

    It lies in the validated 90-110 km/h (test_validation checks it at 0.05 m/s).
    """
    r = _cli('critical-speed', os.path.join(CONFIG, 'paper_fig07.yaml'), '--v-min', '22.5',
             '--v-max', '32.5', '--resolution', '1.0')
    assert r.returncode == 0, r.stderr
    line = next(x for x in r.stdout.splitlines() if x.startswith('critical speed:'))
    kmh = float(line.split('(')[1].split()[0])
    assert 90.0 <= kmh <= 110.0, line


def test_validate_quick_passes_and_prints_a_table():
    r = _cli('validate', '--quick', '--markdown')
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.startswith('| quantity | reference | source | kind | ours |')
    assert 'FAIL' not in r.stdout


def _read_csv(path):
    with open(path, newline='') as f:
        return list(csv.DictReader(f))


def test_run_keeps_everything_up_to_a_halt(tmp_path):
    """A halt keeps the CSV and the plot up to it (both used to be discarded).

    The testing aid
    fault_injection_time = 0.5 s makes the state non-finite at 0.5 s, so the next 1 ms step
    halts: the CSV holds every 100 Hz sample from 0 to 0.50 s (51 rows, none after the halt),
    the plot is written, the halt is one line on stderr, exit status 1.
    """
    out_csv, out_png = tmp_path / 'run.csv', tmp_path / 'run.png'
    r = _cli('run', os.path.join(CONFIG, 'paper_fig09.yaml'), '--duration', '2',
             '--set', 'fault_injection_time=0.5', '--csv', str(out_csv), '--plot', str(out_png))
    assert r.returncode == 1, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and 'simulation halted at t = 0.501000 s' in lines[0], r.stderr
    rows = _read_csv(out_csv)
    times = [float(row['time']) for row in rows]
    assert len(rows) == 51 and times == pytest.approx([0.01 * k for k in range(51)])
    assert all(v not in ('nan', 'inf', '-inf') for row in rows for v in row.values())
    assert out_png.stat().st_size > 10_000


def test_run_keeps_everything_up_to_a_physical_halt(tmp_path):
    """The issue's own case keeps the CSV up to the halt.

    Friction 0.01 on the Fig. 9 scenario halts at about 8.16 s
    (seen in the issue; the exact instant belongs to the model). Whatever the instant, the CSV
    ends with the last 100 Hz sample before the halt time printed on stderr.
    """
    out_csv = tmp_path / 'run.csv'
    r = _cli('run', os.path.join(CONFIG, 'paper_fig09.yaml'), '--set',
             'friction_coefficient=[0.01]', '--csv', str(out_csv), timeout=900)
    if r.returncode == 0:
        pytest.skip('the model no longer halts in this case')
    assert r.returncode == 1, r.stderr
    (line,) = r.stderr.strip().splitlines()
    t_halt = float(line.split('halted at t = ')[1].split(' s')[0])
    times = [float(row['time']) for row in _read_csv(out_csv)]
    assert len(times) == int(t_halt / 0.01 + 1e-9) + 1
    assert t_halt - 0.01 <= times[-1] < t_halt


@pytest.mark.parametrize('name', sorted(REFUSED_FILES))
def test_run_refuses_a_parameter_set_in_one_line(tmp_path, name):
    body, message = REFUSED_FILES[name]
    path = tmp_path / f'{name}.yaml'
    path.write_text(f'/**:\n  ros__parameters:\n    {body}')
    r = _cli('run', str(path), '--duration', '0.1')
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], r.stderr


def test_run_reads_only_the_sections_that_apply_to_the_node(tmp_path):
    """A section naming another node gives our node nothing, as rcl reads the file."""
    path = tmp_path / 'other.yaml'
    path.write_text('some_other_node:\n  ros__parameters:\n    initial_speed: 9.0\n')
    out = tmp_path / 'run.csv'
    r = _cli('run', str(path), '--duration', '0.01', '--csv', str(out))
    assert r.returncode == 0, r.stderr
    rows = _read_csv(out)
    assert float(rows[0]['wheelset_0_speed']) == 25.0     # the default, not 9 m/s
