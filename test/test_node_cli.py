"""Entry points, start-up errors, parameter files and the command watchdog.

Start-up errors must be one readable line on stderr with exit status 2 and no traceback. The
watchdog runs in lock step (simulation time passes only through the step service), so the
timeout is exact and the test quick.
"""
from pathlib import Path
import signal
import subprocess
import sys

from cli_checks import REFUSED_FILES
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
from rclpy.context import Context
from ros_harness import (
    CONFIG,
    REPO,
    NodeProcess,
    RosClient,
    pick_domain_id,
    ros_env,
    wait_process_exit,
)
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from bogie_sim_ros.physics.params import load_params_file

pytestmark = pytest.mark.ros  # the nodes created here (even those that then fail) use DDS

# Parameter files of the node; a WSP test programme (wsp_programme.yaml) is read by
# `bogie_sim wsp-test` only, and test_config_files.py loads every scenario it names.
CONFIG_FILES = sorted(p for p in CONFIG.glob('*.yaml') if not p.name.startswith('wsp_programme'))


def _run(args, timeout=60.0, module='bogie_sim_ros'):
    return subprocess.run([sys.executable, '-m', module, *args], capture_output=True,
                          text=True, timeout=timeout, env=ros_env(pick_domain_id()),
                          cwd=str(REPO))


def test_help_prints_usage():
    result = _run(['--help'])
    assert result.returncode == 0
    assert result.stdout.startswith('usage: bogie_sim_node')
    assert '--ros-args' in result.stdout


@pytest.mark.parametrize('module, usage', [
    ('bogie_sim_ros', 'usage: bogie_sim_node'),
    ('bogie_sim_ros.ros.main', 'usage: bogie_sim_node'),   # the bogie_sim_node entry point
    ('bogie_sim_ros.ros.wsp_controller', 'usage: bogie_wsp_controller'),
    ('bogie_sim_ros.ros.record', 'usage: bogie_sim_record'),
    ('bogie_sim_ros.cli', 'usage: bogie_sim'),
    ('bogie_sim_ros.benchmarks', 'usage: python -m bogie_sim_ros.benchmarks'),
])
def test_every_executable_answers_help_and_exits_0(module, usage):
    """--help prints the usage and exits 0 without starting anything (no node, no run)."""
    result = _run(['--help'], module=module)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(usage), result.stdout
    assert 'Traceback' not in result.stderr


def test_prepare_fills_the_caches_and_exits_0():
    """--prepare (run by make install) creates the simulation of the given parameters.

    The table and kernels go into the cache; it exits 0 without starting the physics.
    """
    result = _run(['--prepare', '--ros-args', '--params-file', str(CONFIG / 'paper_fig09.yaml')],
                  timeout=600.0)
    assert result.returncode == 0, result.stderr
    assert 'prepared' in result.stderr
    assert 'Traceback' not in result.stderr


@pytest.mark.parametrize('args, message', [
    (['--bogus'], 'unrecognized arguments: --bogus'),
    (['--ros-args', '-p', 'initial_speed:=500.0'], "'initial_speed': 500.0 is above"),
    (['--ros-args', '-p', 'initial_speed:=fast'], "'initial_speed': expected a number"),
    (['--ros-args', '-p', 'frction_coefficient:=0.2'], "unknown parameter 'frction_coefficient'"),
    (['--ros-args', '-p', 'model:=three_wheelset'], "unknown value 'three_wheelset'"),
    (['--ros-args', '--params-file', '/nonexistent/params.yaml'],
     '/nonexistent/params.yaml: no such parameter file'),
])
def test_startup_errors_are_one_line_with_status_2(args, message):
    result = _run(args)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert message in lines[0]
    assert 'Traceback' not in result.stderr


_PROFILE_POINTS = [(float(x), 0.05 * abs(x)) for x in range(-30, 31, 2)]  # S, F in mm
BAD_FILES = {  # name: text; '{tmp}' is the directory they are written to
    'bad.yaml': '/**:\n  ros__parameters:\n    model: [single\n',
    'unknown.yaml': '/**:\n  ros__parameters:\n    frction_coefficient: 0.3\n',
    'type.yaml': '/**:\n  ros__parameters:\n    initial_speed: fast\n',
    'not_ros.yaml': 'just a string\n',
    'nan.csv': ''.join(f'{x},{"nan" if k == 5 else y}\n'
                       for k, (x, y) in enumerate(_PROFILE_POINTS)),
    'few.csv': ''.join(f'{x},{y}\n' for x, y in _PROFILE_POINTS[:4]),
}


@pytest.mark.parametrize('args, message', [
    (['--params-file', '{tmp}/bad.yaml'], '{tmp}/bad.yaml: invalid YAML (line 4)'),
    (['--params-file', '{tmp}/unknown.yaml'],
     "{tmp}/unknown.yaml: unknown parameter 'frction_coefficient' (did you mean "
     "'friction_coefficient'?)"),
    (['--params-file', '{tmp}/type.yaml'],
     "{tmp}/type.yaml: parameter 'initial_speed': expected a number, got 'fast'"),
    (['--params-file', '{tmp}/not_ros.yaml'], '{tmp}/not_ros.yaml: not a ROS parameter file'),
    (['-p', 'wheel_profile:={tmp}/nan.csv'],
     '{tmp}/nan.csv: profile contains NaN or infinite values'),
    (['-p', 'wheel_profile:={tmp}/few.csv'], '{tmp}/few.csv: too few profile points (4'),
    (['-p', 'rail_profile:={tmp}/few.csv'], '{tmp}/few.csv: too few profile points (4'),
    (['-p', 'wheel_profile:={tmp}/none.csv'], '{tmp}/none.csv: cannot read profile file'),
    (['-p', 'wheel_profile:=S1003'], "unknown value 'S1003'; valid: S1002, conical"),
], ids=['bad_yaml', 'unknown_key', 'wrong_type', 'not_ros', 'profile_nan', 'profile_few',
        'rail_few', 'profile_missing', 'profile_name'])
def test_bad_files_are_one_line_naming_the_file(tmp_path, args, message):
    for name, text in BAD_FILES.items():
        (tmp_path / name).write_text(text, encoding='utf-8')
    result = _run(['--ros-args', *(a.replace('{tmp}', str(tmp_path)) for a in args)])
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith('bogie_sim_node: error: ')
    assert message.replace('{tmp}', str(tmp_path)) in lines[0]
    assert 'Traceback' not in result.stderr


def test_inconsistent_parameter_file_is_one_line(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    brake_schedule:\n      times: [1.0]\n')
    result = _run(['--ros-args', '--params-file', str(bad)])
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1
    assert 'same length' in result.stderr


@pytest.mark.parametrize('path', CONFIG_FILES, ids=[p.name for p in CONFIG_FILES])
def test_every_config_file_loads_into_the_node(path):
    """Declared values equal the file's (whole numbers accepted for doubles, as offline)."""
    import rclpy

    from bogie_sim_ros.ros.node import BogieSimNode

    expected = load_params_file(str(path))
    context = Context()
    rclpy.init(context=context, args=['--ros-args', '--params-file', str(path)],
               domain_id=pick_domain_id())
    try:
        node = BogieSimNode(context=context)
        try:
            for name, value in expected.items():
                got = node.get_parameter(name).value
                got = list(got) if isinstance(got, (list, tuple)) or hasattr(got, 'tolist') \
                    else got
                if name == 'friction_coefficient' and not isinstance(got, list):
                    got = [got]
                assert got == value, name
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def _dump_like_ros2_param_dump(node, path) -> None:
    """Write ``node``'s parameters as ``ros2 param dump`` does (Jazzy ros2param).

    Nested keys under ``<node name>: ros__parameters:``, an empty array as ``[]``.
    """
    import yaml

    tree = {}
    for name in sorted(node._parameters):
        value = node.get_parameter(name).value
        if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
            value = list(value)
        *parents, leaf = name.split('.')
        branch = tree
        for part in parents:
            branch = branch.setdefault(part, {})
        branch[leaf] = value
    with open(path, 'w', encoding='utf-8') as f:
        yaml.safe_dump({node.get_fully_qualified_name(): {'ros__parameters': tree}}, f,
                       default_flow_style=None)


def test_param_dump_file_round_trips_through_params_file(tmp_path):
    """A ``ros2 param dump`` file given back with --params-file gives the same values.

    Empty lists are written as ``times: []``, which rcl's parser reads as no value; the file given
    back with --params-file starts the node with the same values.
    """
    import rclpy

    from bogie_sim_ros.ros.node import BogieSimNode

    def node_from(args):
        context = Context()
        rclpy.init(context=context, args=['--ros-args', *args], domain_id=pick_domain_id())
        return context, BogieSimNode(context=context)

    context, first = node_from(['--params-file', str(CONFIG / 'paper_fig07.yaml')])
    try:
        dump = tmp_path / 'dump.yaml'
        _dump_like_ros2_param_dump(first, dump)
        before = {n: first.get_parameter(n).value for n in first._parameters}
    finally:
        first.destroy_node()
        rclpy.try_shutdown(context=context)
    text = dump.read_text()
    assert 'times: []' in text  # the case that failed: 'expected a list, got None'
    context, again = node_from(['--params-file', str(dump)])
    try:
        for name, value in before.items():
            got = again.get_parameter(name).value
            if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
                value, got = list(value), list(got)
            assert got == value, name
    finally:
        again.destroy_node()
        rclpy.try_shutdown(context=context)


def test_console_script_runs_and_stops_on_sigint():
    script = Path(sys.executable).parent / 'bogie_sim_node'
    if not script.exists():
        pytest.skip(f'{script} not installed (pip install -e .)')
    domain = pick_domain_id()
    proc = subprocess.Popen([str(script)], env=ros_env(domain), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    client = RosClient(domain)
    try:
        joints = client.record(JointState, '/joint_states')
        client.wait_for(lambda: joints, timeout=120.0, what='joint_states')
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=10.0)
        assert proc.returncode == 0, out
        assert 'Traceback' not in out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        client.close()


@pytest.mark.parametrize('action', ['release', 'hold'])
def test_watchdog_releases_or_holds_and_picks_up_again(action):
    domain = pick_domain_id()
    with NodeProcess(domain, ['--paused'], ['-p', 'command_timeout:=0.1', '-p',
                                            f'command_timeout_action:={action}']) as node:
        client = RosClient(domain)
        try:
            joints = client.record(JointState, '/joint_states')
            diag = client.record(DiagnosticArray, '/diagnostics')
            brake = client.publisher(Float64, '/wheelset_0/brake_torque')
            client.wait_for_subscribers(brake, timeout=120.0)

            def step():
                n = len(joints)
                assert client.call(Trigger, '/step').success
                client.wait_for(lambda: len(joints) > n, what='stepped state')
                return joints[-1][1].effort[0]

            def simulator_status():
                return next(s for s in diag[-1][1].status if s.name.endswith('simulator'))

            def brake_is_on():
                return step() > 0.0

            client.publish_until(brake, Float64(data=5000.0), brake_is_on,
                                 what='brake applied')
            for _ in range(12):  # 0.12 s without a command
                effort = step()
            if action == 'release':
                assert effort == 0.0
            else:
                assert effort == pytest.approx(5000.0)
            client.wait_for(lambda: diag and 'controller silent' in simulator_status().message,
                            timeout=5.0, what='the watchdog in the diagnostics')
            assert simulator_status().level == DiagnosticStatus.WARN
            assert node.output().count('no command for') == 1   # logged once
            client.publish_until(brake, Float64(data=7000.0), lambda: step() > 6000.0,
                                 what='the controller picked up again')
            client.wait_for(lambda: 'controller silent' not in simulator_status().message,
                            timeout=5.0, what='the watchdog cleared')
            assert 'commands resumed' in node.output()
        finally:
            client.close()


def test_two_wheelset_model_publishes_both_wheelsets():
    domain = pick_domain_id()
    with NodeProcess(domain, ['--paused'],
                     ['--params-file', str(CONFIG / 'paper_fig14.yaml')]) as node:
        client = RosClient(domain)
        try:
            joints = client.record(JointState, '/joint_states')
            speed1 = client.record(Float64, '/wheelset_1/speed')
            client.wait_for_topics(['/wheelset_1/odom', '/wheelset_1/brake_torque'])
            client.wait_for(lambda: client.node.count_publishers('/joint_states'),
                            what='joint_states publisher')
            client.spin_for(0.2)
            n = len(joints)
            assert client.call(Trigger, '/step').success
            client.wait_for(lambda: len(joints) > n and speed1, what='stepped state')
            js = joints[-1][1]
            assert list(js.name) == ['wheelset_0_axle', 'wheelset_1_axle']
            assert len(js.position) == len(js.velocity) == len(js.effort) == 2
        except AssertionError:
            print(node.output())
            raise
        finally:
            client.close()


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_signal_during_start_up_exits_0_without_traceback(sig):
    """The signal lands while the node builds its simulation.

    Its ROS node already exists in the graph (rclpy has installed its signal handlers), the
    publishers not yet (a start once ended with status 1: publisher creation on the context the
    signal had shut down).
    """
    domain = pick_domain_id()
    client = RosClient(domain)
    with NodeProcess(domain) as node:
        try:
            client.wait_for(lambda: 'bogie_sim' in client.node.get_node_names(), timeout=60.0,
                            what='the node in the graph')
            status = node.stop(sig)
            out = node.output()
            assert status == 0, out
            assert 'Traceback' not in out and 'Exception ignored' not in out
        finally:
            client.close()


def test_controller_restart_is_picked_up_again():
    """A controller process (brake 4000 N m at 100 Hz) is killed.

    The watchdog releases the brake; a new controller process (6000 N m) is picked up again. Lock
    step: the watchdog runs in simulation time, advanced only by the step service.
    """
    domain = pick_domain_id()

    def controller(value):
        return subprocess.Popen([sys.executable, '-m', 'bogie_sim_ros.benchmarks.flood',
                                 '/wheelset_0/brake_torque', '100', '0',
                                 str(value)], env=ros_env(domain), cwd=str(REPO),
                                stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)

    with NodeProcess(domain, ['--paused'], ['-p', 'command_timeout:=0.05', '-p',
                                            'command_timeout_action:=release']) as node:
        client = RosClient(domain)
        procs = []
        try:
            joints = client.record(JointState, '/joint_states')
            client.wait_for_topics(['/joint_states', '/wheelset_0/brake_torque'])

            def step():
                n = len(joints)
                assert client.call(Trigger, '/step').success
                client.wait_for(lambda: len(joints) > n, what='stepped state')
                return joints[-1][1].effort[0]

            def step_until(predicate, what, timeout=20.0):
                client.wait_for(lambda: predicate(step()), timeout=timeout, what=what)

            procs.append(controller(4000.0))
            step_until(lambda e: e == pytest.approx(4000.0), 'the first controller')
            procs[0].kill()                       # no goodbye: the process just dies
            procs[0].wait()
            client.spin_for(0.2)                  # its last messages are delivered or lost
            # commands taken before the kill may still arrive: step until the silence tells
            step_until(lambda e: e == 0.0, 'the watchdog releasing the brake')
            assert 'no command for' in node.output() and 'brake released' in node.output()
            procs.append(controller(6000.0))
            step_until(lambda e: e == pytest.approx(6000.0), 'the restarted controller')
            assert 'commands resumed' in node.output()
        except AssertionError:
            print(node.output())
            raise
        finally:
            for proc in procs:
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
            client.close()


@pytest.mark.parametrize('name', sorted(REFUSED_FILES))
def test_node_refuses_a_parameter_set_in_one_line_as_the_cli_does(tmp_path, name):
    body, message = REFUSED_FILES[name]
    path = tmp_path / f'{name}.yaml'
    path.write_text(f'/**:\n  ros__parameters:\n    {body}')
    result = _run(['--ros-args', '--params-file', str(path)])
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr


def _leftovers(root):
    """Files of the cache below ``root`` that are not complete entries: temporaries, bad npz."""
    from bogie_sim_ros.physics import cache

    bad = [p for p in root.rglob('*') if p.is_file() and '.tmp' in p.name]
    bad += [p for p in root.rglob('*.npz') if cache.load_arrays(p, {}) is None]
    return bad


@pytest.mark.parametrize('phase, sig', [('table', signal.SIGINT), ('mechanics', signal.SIGINT),
                                        ('kernels', signal.SIGTERM)])
def test_signal_during_a_first_start_ends_it_at_once(tmp_path, phase, sig):
    """A signal during the first start's table build or kernel compile ends the node at once.

    Before, the flag it set was looked at after the start: 157 s later on a cold cache. The
    private caches are cold (the table phases), or hold the tables but no kernels (the kernel
    phase: the shared tables are copied in; their keys are content hashes). The table phase
    builds the contact table of a profile set the package does not ship (wheels of 0.44 m);
    the mechanics phase derives the model table from the shipped contact table of the default
    set. The exit must come well inside the minutes the start takes (the wait's bound is not a
    speed measure: it only tells an honoured signal from an ignored one), with status 0, no
    traceback, and a cache of complete entries only.
    """
    import shutil

    from bogie_sim_ros.physics import cache

    root = tmp_path / 'xdg'
    (root / 'bogie_sim_ros').mkdir(parents=True)
    if phase == 'kernels':
        for entry in Path(cache.cache_root()).glob('*_table_*.npz'):
            if cache.load_arrays(entry, {}) is not None:   # not an older version's entry
                shutil.copy(entry, root / 'bogie_sim_ros' / entry.name)
        marker = 'compiling the numeric kernels'
    elif phase == 'mechanics':
        marker = 'deriving the contact mechanics table'
    else:
        marker = 'building contact table'
    ros_args = ['-p', 'wheel_radius:=0.44'] if phase == 'table' else []
    if phase == 'kernels':
        numba_dir = root / 'bogie_sim_ros' / 'numba'
    else:   # the table build runs compiled kernels: compiled (or loaded) here first
        from bogie_sim_ros.physics import _jit, contact_geometry

        contact_geometry.ContactTable.cached(
            contact_geometry.make_geometry('conical', 'UIC60'), y_max=0.004, n_y=9,
            yaw_max=0.01, n_yaw=3, cache_dir=str(tmp_path / 'small'))
        numba_dir = Path(_jit.CACHE_DIR)
    env = {'XDG_CACHE_HOME': str(root), 'BOGIE_SIM_NUMBA_CACHE_DIR': str(numba_dir),
           'BOGIE_SIM_SHIPPED_KERNELS': '0'}   # a start that compiles (none shipped serve)
    domain = pick_domain_id()
    client = RosClient(domain)
    with NodeProcess(domain, env=env, ros_args=ros_args) as node:
        try:
            try:
                client.wait_for(lambda: marker in node.output() or not node.alive(),
                                timeout=120.0, what=marker)
            except AssertionError:
                print(node.output())
                raise
            assert node.alive(), node.output()
            node.proc.send_signal(sig)
            status = wait_process_exit(node, timeout=30.0)
            out = node.output()
            assert status == 0, out
            assert 'Traceback' not in out and 'simulation ready' not in out, out
            assert _leftovers(root) == []
        finally:
            client.close()


@pytest.mark.parametrize('module, prog', [('bogie_sim_ros', 'bogie_sim_node'),
                                          ('bogie_sim_ros.ros.record', 'bogie_sim_record')])
def test_home_unset_is_one_line(tmp_path, module, prog):
    """Without HOME (and no ROS_LOG_DIR / ROS_HOME) rcl cannot place its logs: one line.

    Before: "invalid ROS arguments: failed to initialize logging" after a dump of rcutils'
    error states.
    """
    env = ros_env(pick_domain_id())
    for name in ('HOME', 'ROS_LOG_DIR', 'ROS_HOME'):
        env.pop(name, None)
    args = ['-o', str(tmp_path / 'bag')] if 'record' in module else []
    result = subprocess.run([sys.executable, '-m', module, *args], capture_output=True,
                            text=True, timeout=120, env=env, cwd=str(REPO))
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert result.returncode == 2 and len(lines) == 1, result.stderr
    assert lines[0].startswith(f'{prog}: error: HOME is not set') and 'ROS_LOG_DIR' in lines[0]
    help_text = subprocess.run([sys.executable, '-m', module, '--help'], capture_output=True,
                               text=True, timeout=120, env=env, cwd=str(REPO))
    assert help_text.returncode == 0 and help_text.stderr == '', help_text.stderr


_LOG_TIME = r'\[INFO\] \[(\d+\.\d+)\] \[bogie_sim\]: '


def _log_time(output, message):
    """Wall time (s since the epoch, rcutils' stamp) of the node's first log line ``message``."""
    import re

    match = re.search(_LOG_TIME + re.escape(message), output)
    return float(match.group(1)) if match else None


def test_a_namesake_is_refused_and_the_running_node_stays():
    """A second node of the same name is refused in one line, exit status 2; the first runs on.

    The first node's instance claim is older (bogie_sim_ros.ros.namesake): the second refuses
    itself, the first only logs it.
    """
    domain = pick_domain_id()
    with NodeProcess(domain) as first:
        client = RosClient(domain)
        try:
            client.wait_for(lambda: 'running: first state published' in first.output()
                            or not first.alive(), timeout=120.0, what='the first node running')
            assert first.alive(), first.output()
            with NodeProcess(domain) as second:
                status = wait_process_exit(second, timeout=120.0)
                lines = [ln for ln in second.output().splitlines() if 'error' in ln]
                assert status == 2, second.output()
                assert len(lines) == 1 and 'already running' in lines[0], second.output()
            assert first.alive()
        finally:
            client.close()
