"""Adhesion in `bogie_sim run`.

The CSV shows the friction coefficient each contact had; bad zone input is one line and exit status
2.
"""
import csv
import os
import subprocess
import sys

REPO = os.path.join(os.path.dirname(__file__), '..')
CONFIG = os.path.join(REPO, 'config', 'two_wheelset_bogie.yaml')


def _cli(*args):
    return subprocess.run([sys.executable, '-m', 'bogie_sim_ros.cli', *args],
                          capture_output=True, text=True, timeout=300, cwd=REPO)


def test_csv_has_both_rails_friction_coefficients(tmp_path):
    out = tmp_path / 'run.csv'
    # a zone on the left rail where both wheelsets start (track x 0 and -1.8 m)
    r = _cli('run', CONFIG, '--duration', '0.5', '--set', 'adhesion_zones.start=[-5.0]',
             '--set', 'adhesion_zones.end=[50.0]',
             '--set', 'adhesion_zones.friction_coefficient=[0.05]',
             '--set', 'adhesion_zones.rail=[left]', '--csv', str(out))
    assert r.returncode == 0, r.stderr
    with open(out, newline='') as f:
        rows = list(csv.DictReader(f))
    last = rows[-1]
    for i in (0, 1):
        assert float(last[f'wheelset_{i}_friction_coefficient_left']) == 0.05
        assert float(last[f'wheelset_{i}_friction_coefficient_right']) == 0.3


def test_bad_zone_is_one_line_and_status_2():
    r = _cli('run', CONFIG, '--duration', '0.1', '--set', 'adhesion_zones.start=[100.0]',
             '--set', 'adhesion_zones.end=[50.0]',
             '--set', 'adhesion_zones.friction_coefficient=[0.05]')
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in r.stderr
    assert "'adhesion_zones.end'" in lines[0] and '50.0' in lines[0]
    r = _cli('run', CONFIG, '--duration', '0.1', '--set', 'adhesion_zones.rail=[middle]')
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "'middle'" in r.stderr
