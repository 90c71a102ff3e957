"""What several tests of the command lines share.

The refused parameter files, the wsp-test call, the one-line error check and a campaign started
as from a terminal.
"""
import sys

from bogie_sim_ros.cli import main

__all__ = ['REFUSED_FILES', 'interruptible_cli_command', 'one_line_error', 'run_wsp_cli']

#: parameter files the node and `bogie_sim run` refuse alike, with the words of the refusal
#: (test_cli.py: `bogie_sim run`; test_node_cli.py: the node)
REFUSED_FILES = {
    'rates': ('physics_rate: 100.0\n    publish_rate: 1000.0\n',
              "'publish_rate': 1000 Hz does not divide physics_rate 100 Hz"),
    'other_model': ('model: single_wheelset\n    car_body:\n      mass: 40000.0\n',
                    "'car_body.mass': not used by model 'single_wheelset'"),
    'wake_margin': ('publish_rate: 1000.0\n    publish_wake_margin: 0.005\n',
                    "'publish_wake_margin': 0.005 s is more than 0.1 of the publish period"),
}


def run_wsp_cli(args, capsys):
    """``bogie_sim wsp-test ARGS`` in this process: (exit status, stdout, stderr)."""
    status = main(['wsp-test', *args])
    out, err = capsys.readouterr()
    return status, out, err


def one_line_error(err):
    """Return the one non-empty line of ``err`` (asserted: exactly one, no traceback)."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert 'Traceback' not in err
    return lines[0]


def interruptible_cli_command(args):
    """Return the command line of ``bogie_sim ARGS`` with SIGINT at its default, as in a terminal.

    A test runner started without job control (nohup, ``cmd &`` in a script) passes SIGINT on
    ignored, and the child would keep it so: the command restores Python's handler first.
    """
    return [sys.executable, '-c',
            'import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); '
            f'sys.argv = ["bogie_sim", *{list(args)!r}]; '
            'runpy.run_module("bogie_sim_ros.cli", run_name="__main__")']
