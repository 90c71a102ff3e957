"""``bogie_sim wsp-test --controller ros``: the test procedure over ROS, and ``--grade BAG``.

Real processes over DDS, each module on its own domain: the runner (``bogie_sim wsp-test``,
which starts the simulator node and a recorder itself) and the example controller
(``bogie_wsp_controller -p valves_only:=true``, or one of test/wsp_test_controllers.py's laws in
it). Waits are on conditions (a file appearing, a process ending); the runs are in real time.

Equivalence: the same scenario (config/wsp_low_adhesion.yaml: 25 m/s, 3.8 bar, mu0 = 0.05) and
the same law (SlipWsp) over ROS and in-process. What differs is the loop's timing only: over
ROS a sensor sample reaches the law and its valve command the cylinder through DDS and the
executors (a physics step and more, against nothing in-process; the demand likewise), so the
WSP's cycles shift and the stop differs by a little. The tolerances: 2 % of the stopping
distance, 3 percentage points of extension (what a type test reads as the same stop).
"""
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from ros_harness import REPO, NodeProcess, pick_domain_id, ros_env

from bogie_sim_ros.wsp import load_scenario, run_wsp_test
from bogie_sim_ros.wsp.bag import _read, read_trace

LOW = str(REPO / 'config' / 'wsp_low_adhesion.yaml')
SHORT = ['--set', 'wsp_test.initial_speed=5.0']   # a stop of about 7 s (dry rail up to 20 m)
CONTROLLER = 'bogie_sim_ros.ros.wsp_controller'
RUN_TIMEOUT = 900.0   # s: a cold node start (tables, kernels) plus a 65 s stop on a busy machine

pytestmark = pytest.mark.ros


def _runner(domain, args, log):
    """``bogie_sim wsp-test ... --controller ros`` in its own process (stdout+stderr: log)."""
    env = ros_env(domain, {'PYTHONPATH': os.pathsep.join([str(REPO), str(REPO / 'test')])})
    return subprocess.Popen([sys.executable, '-m', 'bogie_sim_ros.cli', 'wsp-test', *args,
                             '--controller', 'ros'], stdout=log, stderr=subprocess.STDOUT,
                            env=env, cwd=str(REPO))


def _controller(domain, ns, *params, law=None):
    ros_args = ['-r', f'__ns:={ns}', '-p', 'valves_only:=true', *params]
    if law:
        ros_args += ['-p', f'controller:={law}']
    return NodeProcess(domain, ros_args=ros_args, module=CONTROLLER,
                       env={'PYTHONPATH': os.pathsep.join([str(REPO), str(REPO / 'test')])})


def _wait(proc, timeout=RUN_TIMEOUT):
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise AssertionError(f'the runner did not end within {timeout:g} s') from None


def _read_bag_messages(bag):
    """Count the messages of a bag with rosbags alone (it is complete and readable)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        return sum(1 for _ in reader.messages())


@pytest.fixture(scope='module')
def over_ros(tmp_path_factory):
    """Run the example WSP over ROS on the low-adhesion scenario: its JSON, report, wall."""
    domain = pick_domain_id()
    out = tmp_path_factory.mktemp('over_ros')
    with _controller(domain, '/eq') as ctrl, open(out / 'runner.log', 'wb') as log:
        t0 = time.monotonic()
        runner = _runner(domain, [LOW, '--namespace', '/eq', '--json', str(out / 'r.json'),
                                  '--report', str(out / 'rep')], log)
        status = _wait(runner)
        wall = time.monotonic() - t0
        text = (out / 'runner.log').read_text()
        assert status == 0, text + ctrl.output()[-2000:]
    return {'doc': json.loads((out / 'r.json').read_text()), 'out': out, 'wall': wall,
            'log': text}


def test_example_wsp_over_ros_gives_the_in_process_figures(over_ros):
    run = over_ros['doc']['runs'][0]
    assert run['transport'] == 'ros' and Path(run['bag']).is_dir()
    assert over_ros['doc']['controller'] == 'ros'
    local = run_wsp_test(load_scenario(LOW), controller='builtin', progress=False)
    ref = local['runs'][0]
    assert ref['transport'] == 'process'
    d_ros, d_local = run['stopping_distance'], ref['stopping_distance']
    e_ros, e_local = run['extension_percent'], ref['extension_percent']
    print(f'over ROS: {d_ros:.2f} m, extension {e_ros:.2f} %; in-process {d_local:.2f} m, '
          f'{e_local:.2f} %; wall time of the ROS test {over_ros["wall"]:.1f} s (benchmark)')
    assert abs(d_ros - d_local) <= 0.02 * d_local
    assert abs(e_ros - e_local) <= 3.0
    # the same reference stop: it is simulated in-process for both
    assert run['reference_stopping_distance'] == ref['reference_stopping_distance']
    assert (over_ros['out'] / 'rep' / 'report.md').is_file()
    assert run['refused_commands'] == {}


def test_grading_the_bag_again_gives_the_same_figures(over_ros, tmp_path, capsys):
    from bogie_sim_ros.cli import main

    run = over_ros['doc']['runs'][0]
    assert main(['wsp-test', LOW, '--grade', run['bag'], '--json',
                 str(tmp_path / 'g.json')]) == 0
    graded = json.loads((tmp_path / 'g.json').read_text())['runs'][0]
    for key in ('stopping_distance', 'stopping_time', 'extension_percent', 'mean_deceleration',
                'adhesion_utilisation', 'mean_available_friction', 'axles', 'bag'):
        assert graded[key] == run[key], key


def _copy_bag(bag: Path, out: Path, times) -> Path:
    """Copy ``bag`` to ``out``, each message at ``times(topic, message)``.

    ``times`` returns (log time, publish time) in ns, or None to leave the message out.
    """
    import shutil

    from mcap.reader import make_reader
    from mcap.writer import Writer

    out.mkdir()
    shutil.copy(bag / 'metadata.yaml', out / 'metadata.yaml')
    (src,) = sorted(bag.glob('*.mcap'))
    with open(src, 'rb') as f_in, open(out / src.name, 'wb') as f_out:
        writer = Writer(f_out)
        writer.start(profile='ros2')
        schemas, channels = {}, {}
        for schema, channel, msg in make_reader(f_in).iter_messages():
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding,
                                                            schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id])
            at = times(channel.topic, msg)
            if at is not None:
                writer.add_message(channels[channel.id], at[0], msg.data, at[1], msg.sequence)
        writer.finish()
    return out


def _copy_bag_with_receive_lag(bag: Path, out: Path, lag_ns: int, keep_publish: bool) -> Path:
    """Copy ``bag`` as a recorder that lags would log it: state topics ``lag_ns`` late.

    The log time of every message that is not a command is its send time plus ``lag_ns``
    (what a receive-time recorder behind on the busy state topics writes); commands keep
    theirs (a new topic's first message is taken at once). ``keep_publish``: the publish times
    stay the send times (as Jazzy's ``ros2 bag record`` writes them), else they are 0.
    """
    from bogie_sim_ros.wsp.bag import COMMAND_TOPICS

    def times(topic, msg):
        command = topic.rsplit('/', 1)[-1] in COMMAND_TOPICS
        return (msg.log_time + (0 if command else lag_ns),
                msg.log_time if keep_publish else 0)
    return _copy_bag(bag, out, times)


def test_a_bag_logged_at_receive_times_grades_at_its_send_times(over_ros, tmp_path):
    """A rig's bag (``ros2 bag record``: log time = receive time, publish time = send time).

    A recorder 0.2 s behind on the state topics: graded at the publish times, the stop is the
    one of the original bag; graded at the log times (publish times absent) it starts 0.2 s
    before the demand and is longer by about 0.2 s x the initial speed (25 m/s: 5 m).
    """
    from bogie_sim_ros.wsp.bag import grade_bag

    run = over_ros['doc']['runs'][0]
    scenario = load_scenario(LOW)
    lag = 200_000_000
    kept = grade_bag(_copy_bag_with_receive_lag(Path(run['bag']), tmp_path / 'kept', lag, True),
                     scenario, record=False)
    for key in ('stopping_distance', 'stopping_time', 'mean_deceleration',
                'adhesion_utilisation'):
        assert kept[key] == run[key], key
    lost = grade_bag(_copy_bag_with_receive_lag(Path(run['bag']), tmp_path / 'lost', lag, False),
                     scenario, record=False)
    v0 = scenario.block['initial_speed']
    assert lost['stopping_distance'] - run['stopping_distance'] == \
        pytest.approx(0.2 * v0, abs=2 * 0.01 * v0)   # two publish periods of 10 ms


def test_a_bag_without_the_first_demands_fails_the_run_naming_why(over_ros, tmp_path):
    """A recorder that matched the demand topics late misses the demand's first messages.

    Seen in a fresh clone: a recorder that had not yet discovered the runner's demand
    publishers logged the demand from 1.19 s after it began; graded from there, the stop came
    out 30 m (3.6 %) short. The same bag with the demand's first second left out: its
    cylinders are at about half the demand at the bag's first demand (dead time 0.1 s, filling
    time constant 1.3 s), above APPLIED_AT_DEMAND (5 %: reached 0.17 s after the demand), so the
    run fails with that reason instead of being graded.
    """
    from bogie_sim_ros.wsp.bag import grade_bag

    run = over_ros['doc']['runs'][0]
    demand = _read(Path(run['bag']))['/eq/wheelset_0/brake_pressure_demand']
    first = min(t for t, m in demand if m.data > 0.0)

    def times(topic, msg):
        late = topic.endswith('/brake_pressure_demand') and msg.log_time < first + 10**9
        return None if late else (msg.log_time, msg.publish_time)
    graded = grade_bag(_copy_bag(Path(run['bag']), tmp_path / 'late', times),
                       load_scenario(LOW), record=False)
    assert graded['failed'], graded['stopping_distance']
    assert "the brake is applied before the bag's first demand" in graded['error']
    assert 'misses the start of the demand' in graded['error']


def test_no_controller_is_one_line_and_exit_2(tmp_path):
    domain = pick_domain_id()
    with open(tmp_path / 'runner.log', 'wb') as log:
        runner = _runner(domain, [LOW, *SHORT, '--namespace', '/nobody',
                                  '--controller-timeout', '2', '--json',
                                  str(tmp_path / 'r.json')], log)
        status = _wait(runner)
    text = (tmp_path / 'runner.log').read_text()
    assert status == 2, text
    errors = [ln for ln in text.splitlines() if ln.startswith('bogie_sim: error:')]
    assert len(errors) == 1 and 'no controller on the plant topics within 2 s' in errors[0]
    assert 'publisher on /nobody/wheelset_0/hold_valve' in errors[0]
    assert 'Traceback' not in text
    assert not (tmp_path / 'r.json').exists()


def _one_run_with_law(tmp_path, ns, law, expected_status):
    """Run the short stop over ROS with the example node stepping ``law``; return the run."""
    domain = pick_domain_id()
    with _controller(domain, ns, law=f'wsp_test_controllers:{law}'), \
            open(tmp_path / 'runner.log', 'wb') as log:
        runner = _runner(domain, [LOW, *SHORT, '--namespace', ns, '--json',
                                  str(tmp_path / 'r.json')], log)
        status = _wait(runner)
    text = (tmp_path / 'runner.log').read_text()
    assert status == expected_status, text
    assert 'Traceback' not in text
    return json.loads((tmp_path / 'r.json').read_text())['runs'][0]


def test_controller_that_stops_answering_fails_the_run_and_keeps_the_bag(tmp_path):
    """RaisingWsp raises from 1 s of its time on: the example node then sends no valves."""
    run = _one_run_with_law(tmp_path, '/mute', 'RaisingWsp', 1)
    assert run['failed'] and 'the controller stopped answering' in run['error'], run['error']
    assert run['transport'] == 'ros' and _read_bag_messages(run['bag']) > 0


def _simulator_pid(namespace: str) -> int | None:
    """Return the pid of the node the runner started in ``namespace`` (None: not found)."""
    for proc in Path('/proc').iterdir():
        try:
            args = (proc / 'cmdline').read_bytes().split(b'\0')
        except OSError:
            continue
        if b'--paused' in args and f'__ns:={namespace}'.encode() in args:
            return int(proc.name)
    return None


def test_a_node_that_stalls_is_not_a_controller_that_stops_answering(tmp_path):
    """The node stopped for 1 s mid-stop: no samples, so no valve commands, for 1 s of wall time.

    Seen in a fresh clone beside a CPU hog: the node published nothing for 0.67 s, and the
    runner, which then counted the controller's silence in wall time, failed the run as
    'the controller stopped answering'. It counts in simulated time now: the run is whole.
    """
    domain = pick_domain_id()
    with _controller(domain, '/stall'), open(tmp_path / 'runner.log', 'wb') as log:
        runner = _runner(domain, [LOW, *SHORT, '--namespace', '/stall', '--json',
                                  str(tmp_path / 'r.json')], log)
        _wait_for_bag(runner, tmp_path / 'r_bags', tmp_path / 'runner.log')
        pid = _simulator_pid('/stall')
        assert pid is not None
        time.sleep(1.5)             # into the stop (brake.time 0.5 s): when to stall, not a wait
        os.kill(pid, signal.SIGSTOP)
        time.sleep(1.0)             # the stall: twice CONTROLLER_SILENCE, a fifth of STATE_SILENCE
        os.kill(pid, signal.SIGCONT)
        status = _wait(runner)
    text = (tmp_path / 'runner.log').read_text()
    assert status == 0, text
    run = json.loads((tmp_path / 'r.json').read_text())['runs'][0]
    assert not run['failed'], run['error']


def test_free_rolling_restarts_while_the_controller_holds_at_brake_time(tmp_path):
    """HoldingWsp holds every valve for its first 1.2 s: the stop waits, then is the scenario's.

    At brake.time (0.5 s) its valves are still held: the runner resets the node again (at
    the speed it rolls at) until they are released at brake.time, twice here. The stop then
    starts where and when the scenario says and is the one without WSP (it energises nothing
    after): 2 %, as the full stop (the loop's latency at the application). The demand at the
    state of brake.time, or 0.1 s later (ten publish periods of loop latency).
    """
    run = _one_run_with_law(tmp_path, '/hold', 'HoldingWsp', 0)
    scenario = load_scenario(LOW, {'wsp_test.initial_speed': 5.0})
    got = read_trace(Path(run['bag']), scenario)
    brake_time = scenario.block['brake.time']
    assert brake_time - 1e-9 <= got['demand_run_time'] <= brake_time + 0.1, got
    assert got['v0'] == pytest.approx(5.0, rel=0.005)
    x = np.array([m.pose.pose.position.x for _, m in _read(Path(run['bag']))[
        '/hold/wheelset_0/odom']])
    assert np.count_nonzero(np.diff(x) < 0.0) >= 2, 'the free rolling restarted'
    local = run_wsp_test(scenario, controller='none', progress=False)['runs'][0]
    assert abs(run['stopping_distance'] - local['stopping_distance']) <= \
        0.02 * local['stopping_distance'], (run['stopping_distance'], local['stopping_distance'])


def test_controller_that_never_releases_fails_the_run_naming_the_valves(tmp_path):
    run = _one_run_with_law(tmp_path, '/keep', 'NeverReleasingWsp', 1)
    assert run['failed'] and 'active through 10 s of free rolling' in run['error'], run
    assert '/wheelset_0/hold_valve' in run['error']


def _node_pids(domain):
    """Pids of simulator nodes started with ROS_DOMAIN_ID ``domain`` (Linux /proc)."""
    pids = []
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            cmd = Path(f'/proc/{entry}/cmdline').read_bytes().split(b'\0')
            env = Path(f'/proc/{entry}/environ').read_bytes().split(b'\0')
        except OSError:
            continue
        if b'bogie_sim_ros' in cmd and b'--paused' in cmd \
                and f'ROS_DOMAIN_ID={domain}'.encode() in env:
            pids.append(int(entry))
    return pids


@pytest.mark.skipif(not os.path.isdir('/proc'), reason='finds the node in /proc (Linux)')
def test_node_that_dies_fails_the_run_with_the_reason(tmp_path):
    domain = pick_domain_id()
    with _controller(domain, '/dies'), open(tmp_path / 'runner.log', 'wb') as log:
        runner = _runner(domain, [LOW, '--namespace', '/dies', '--json',
                                  str(tmp_path / 'r.json')], log)
        _wait_for_bag(runner, tmp_path / 'r_bags', tmp_path / 'runner.log')
        pids = _node_pids(domain)
        assert len(pids) == 1
        os.kill(pids[0], signal.SIGKILL)
        status = _wait(runner, 120.0)
    text = (tmp_path / 'runner.log').read_text()
    assert status == 1, text
    run = json.loads((tmp_path / 'r.json').read_text())['runs'][0]
    assert run['failed'] and 'the simulator node exited with status -9' in run['error']
    assert _read_bag_messages(run['bag']) > 0
    assert 'Traceback' not in text


def _recording(bags: Path) -> bool:
    """Whether a run's recorder has its first message (the recorder says so in its log)."""
    return bags.is_dir() and any('receiving:' in p.read_text(errors='replace')
                                 for p in bags.glob('*_record.log'))


def _wait_for_bag(runner, bags: Path, log: Path) -> None:
    """Wait until the first run is being recorded (the run is under way)."""
    deadline = time.monotonic() + RUN_TIMEOUT
    while not _recording(bags):
        assert runner.poll() is None, log.read_text()
        assert time.monotonic() < deadline
        time.sleep(0.2)   # polling a file: there is no event to wait on


def test_campaign_over_ros_resets_between_runs_and_counts_refused_commands(tmp_path):
    """Two stops one after another, each with its drawn dry-rail friction, progress shown.

    Meanwhile a third node publishes NaN brake demands: the node refuses them (the last valid
    demand stays, the stops are unchanged) and the runs count them.
    """
    from ros_harness import RosClient
    from std_msgs.msg import Float64

    from bogie_sim_ros.ros.util import COMMAND_QOS

    domain = pick_domain_id()
    draw = ['--set', 'wsp_test.campaign.friction_coefficient=[0.15, 0.3]', '--runs', '2',
            '--seed', '3']
    with _controller(domain, '/camp'), open(tmp_path / 'runner.log', 'wb') as log:
        runner = _runner(domain, [LOW, *SHORT, *draw, '--namespace', '/camp', '--json',
                                  str(tmp_path / 'r.json')], log)
        _wait_for_bag(runner, tmp_path / 'r_bags', tmp_path / 'runner.log')
        client = RosClient(domain)
        try:
            pub = client.publisher(Float64, '/camp/wheelset_0/brake_pressure_demand',
                                   COMMAND_QOS)
            while runner.poll() is None:
                pub.publish(Float64(data=float('nan')))
                client.spin_for(0.05)   # the publishing period, not a synchronisation
        finally:
            client.close()
        status = _wait(runner)
    text = (tmp_path / 'runner.log').read_text()
    assert status == 0, text
    assert 'run 1/2 over ROS' in text and 'min left' in text and 'run 2/2 over ROS' in text
    doc = json.loads((tmp_path / 'r.json').read_text())
    local = run_wsp_test(load_scenario(LOW, {'wsp_test.initial_speed': 5.0,
                                             'wsp_test.campaign.friction_coefficient':
                                             [0.15, 0.3]}),
                         controller='none', runs=2, seed=3, jobs=1, progress=False,
                         trace_worst=False)
    runs = doc['runs']
    assert [r['conditions'] for r in runs] == [r['conditions'] for r in local['runs']]
    assert len({r['bag'] for r in runs}) == 2
    assert doc['summary']['completed'] == 2 and doc['summary']['complete']
    # each stop from the initial speed again (the reset between them): the speed at its
    # demand, 0.5 % (the state's own speed, exact but for the start's few settling steps);
    # after no reset it would be about 0
    scenario = load_scenario(LOW, {'wsp_test.initial_speed': 5.0})
    for r, ref in zip(runs, local['runs'], strict=True):
        got = read_trace(Path(r['bag']), scenario)
        assert got['v0'] == pytest.approx(5.0, rel=0.005)
        # The stop itself, against the local one without WSP: the example controller over
        # ROS only lengthens it. On these rails the last half second slides (the creepage
        # over a speed near zero), where it dumps, a few publish periods later than in
        # process (in process, the builtin law lengthens it by 0.5 %). Up to 15 %: a stop
        # from an 8 % higher speed (distance ~ v^2: 17 % longer) or from none (no reset) is
        # outside.
        assert 0.98 * ref['stopping_distance'] <= r['stopping_distance'] \
            <= 1.15 * ref['stopping_distance'], (r['stopping_distance'], ref['stopping_distance'])
        # The stop starts at the state the runner answered with the demand, never before:
        # the bag is in the order things were published (bogie_sim_record logs send times),
        # not the order a lagging recorder received them in. That state is brake.time's
        # (after the restarts of the free rolling while the controller, not reset with the
        # node, still held a valve), or a later one when the loop lags, then within 0.1 s
        # (ten publish periods) of the controller's last release; no valve is active at the
        # demand.
        at = got['demand_run_time']
        brake_time = scenario.block['brake.time']
        assert brake_time - 1e-9 <= at, (at, brake_time)
        topics = _read(Path(r['bag']))
        demand_log = min(t for t, m in topics['/camp/wheelset_1/brake_pressure_demand']
                         if m.data > 0.0)
        before = {}   # each valve's latest command before the demand: (log time, value)
        for name, entries in topics.items():
            if name.endswith('_valve'):
                sent = [(t, m.data) for t, m in entries if t < demand_log]
                if sent:
                    before[name] = max(sent)
        assert not [n for n, (_, on) in before.items() if on], before
        if at > brake_time + 0.1:   # it waited for the controller: right after its release
            last_on = max(t for name, entries in topics.items() if name.endswith('_valve')
                          for t, m in entries if m.data and t < demand_log)
            assert (demand_log - last_on) * 1e-9 <= 0.1, (at, demand_log, last_on)
    assert runs[-1]['refused_commands'].get('brake_pressure_demand', 0) > 0


@pytest.mark.skipif(not os.path.isdir('/proc'), reason='looks for the node in /proc (Linux)')
def test_ctrl_c_keeps_the_runs_done_and_leaves_no_node_behind(tmp_path):
    domain = pick_domain_id()
    draw = ['--set', 'wsp_test.campaign.friction_coefficient=[0.15, 0.3]', '--runs', '3']
    log_path = tmp_path / 'runner.log'
    with _controller(domain, '/intr'), open(log_path, 'wb') as log:
        runner = _runner(domain, [LOW, *SHORT, *draw, '--namespace', '/intr', '--json',
                                  str(tmp_path / 'r.json')], log)
        deadline = time.monotonic() + RUN_TIMEOUT
        while 'run 1/3 over ROS' not in log_path.read_text():
            assert runner.poll() is None, log_path.read_text()
            assert time.monotonic() < deadline
            time.sleep(0.2)   # polling a file: there is no event to wait on
        runner.send_signal(signal.SIGINT)
        status = _wait(runner, 120.0)
    text = log_path.read_text()
    assert status == 130, text
    doc = json.loads((tmp_path / 'r.json').read_text())
    assert doc['summary']['interrupted'] and not doc['summary']['complete']
    # the run done is kept, whatever its verdict (on a loaded machine a run may fail with its
    # reason, e.g. samples the recorder missed): what is checked here is that Ctrl-C keeps it
    assert doc['summary']['runs'] >= 1 and (not doc['runs'][0]['failed']
                                            or doc['runs'][0]['error'])
    assert _node_pids(domain) == []
    assert 'Traceback' not in text
