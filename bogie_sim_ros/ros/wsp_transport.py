"""``bogie_sim wsp-test SCENARIO --controller ros``: the test procedure over ROS.

The controller under test lives outside this process (a ROS node of its own, or an ECU behind
a bridge) and talks to the simulator over the plant topics. The runner:

1. starts the simulator node (``python -m bogie_sim_ros --paused``) with the scenario's
   parameter file in the namespace, paced by the wall clock (``real_time_factor`` 1);
2. waits for the controller: publishers on every axle's ``hold_valve`` and ``dump_valve``,
   a subscriber (other than itself) on every ``sensor/angular_velocity``; none within the
   timeout is :class:`ControllerAbsentError` (one line, exit status 2);
3. per run: sets the run's drawn conditions through the node's parameters, resets it and lets
   it roll freely; from ``brake.time`` (simulation time since the reset) it publishes the
   brake demand on every axle each publish period, as a driver's brake valve would (a
   controller with a valve still active then gets the free rolling again, after another
   reset: :data:`CONTROLLER_SETTLE`); it ends
   the stop below ``stop.speed`` by pausing the node. Everything the grading reads is recorded
   as it arrives into one MCAP bag per run, and the figures are computed from that bag
   (:func:`bogie_sim_ros.wsp.bag.grade_bag`), so ``--grade`` on it gives the same figures.

Faults are results: a controller that stops answering mid-stop (no valve command through
:data:`CONTROLLER_SILENCE` s of simulated time) fails the run with that reason, its bag kept;
a node that dies or stops publishing fails the run and ends the campaign
(:class:`SimulatorLostError`); the commands the node refuses are counted from the bag.
"""
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
import rclpy
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64
from std_srvs.srv import SetBool, Trigger

from ..physics.errors import ConfigError
from ..wsp.bag import bag_topics
from .util import COMMAND_QOS, COMMAND_RECORD_QOS, STATE_RECORD_QOS

__all__ = ['CONTROLLER_SILENCE', 'ControllerAbsentError', 'RosProcedure', 'SimulatorLostError',
           'SimulatorProcess']

#: s of simulated time without a valve command after which the controller counts as having
#: stopped answering (a WSP unit commands its valves every cycle). Simulated, not wall time:
#: a node that stalls publishes no samples to answer, and its stall is not the controller's.
CONTROLLER_SILENCE = 0.5
#: s of wall time without a state from the running node: it is stuck.
STATE_SILENCE = 5.0
#: s of simulated free rolling (over the restarts) through which the controller may keep a
#: valve active after the node's reset: the stop begins with all valves released, so
#: the free rolling is restarted, by another reset, until they are (the controller is not
#: reset with the node: it sees the sensors jump from the last stop's standstill back to the
#: initial speed); a controller still holding then fails the run.
CONTROLLER_SETTLE = 10.0
#: s the node may take to come up: a first start builds its tables and compiles its kernels
#: (minutes on a busy machine).
NODE_START_TIMEOUT = 600.0
#: s to wait for a service answer (the node answers between two physics steps).
SERVICE_TIMEOUT = 10.0
RUNNER_NODE = 'wsp_test_runner'
#: s the recorder may take to start and match its topics.
RECORDER_START_TIMEOUT = 30.0
#: s without a message after which a stopped recorder has written all it had queued (the
#: node is paused by then; a recorder on a busy machine may be seconds behind).
RECORDER_DRAIN = 0.5
#: s a stopped recorder may take to write its queue and close the bag.
RECORDER_STOP_TIMEOUT = 60.0
#: SCHED_FIFO priority of the recorder: above everything of normal priority, so that it keeps
#: up with the node on a busy machine (where permitted; as the node's own threads, nothing
#: changes where it is not), and below what is in the loop (the node's physics 10 and
#: executor 9, the example controller 8, this runner 6): its lag costs nothing (the samples
#: carry their stamps), theirs delays the loop.
RECORDER_PRIORITY = 5


#: SCHED_FIFO priority of the runner's thread during a stop: it gives the demand at the state
#: of brake.time and watches the stop's end; below the controller, above the recorder.
RUNNER_PRIORITY = 6


#: SCHED_FIFO priority given to the started node's threads of normal priority (its DDS
#: threads, which take the valve commands in): that of its executor.
NODE_THREADS_PRIORITY = 9


def realtime_process(pid: int, priority: int, only_normal: bool = True) -> int:
    """Put the threads of process ``pid`` under SCHED_FIFO ``priority`` (0: back to normal).

    Why every thread: the middleware's threads (DDS receive and event threads, created with
    the ROS context) deliver the samples; one of normal priority on a busy machine delivers
    them when the fair scheduler's turn comes, tens of ms late, however high the thread that
    waits for them. ``only_normal``: leave threads already real-time (a node's physics and
    executor threads) as they are. Linux only, where permitted (CAP_SYS_NICE, rtprio); returns
    the number of threads changed (0 elsewhere).
    """
    try:
        tids = [int(t) for t in os.listdir(f'/proc/{pid}/task')]
    except OSError:
        return 0
    changed = 0
    for tid in tids:
        try:
            if priority > 0:
                if only_normal and os.sched_getscheduler(tid) != os.SCHED_OTHER:
                    continue
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
            else:
                os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
            changed += 1
        except (AttributeError, OSError):
            continue
    return changed


def _scheduling(realtime: bool) -> None:
    """Put this process under SCHED_FIFO (during a stop) or back to normal (where permitted)."""
    realtime_process(os.getpid(), RUNNER_PRIORITY if realtime else 0, only_normal=False)


def _recorder_priority() -> None:
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(RECORDER_PRIORITY))
    except (AttributeError, OSError):
        pass



class ControllerAbsentError(ConfigError):
    """No external controller on the plant topics within the timeout (exit status 2)."""


class SimulatorLostError(RuntimeError):
    """The simulator node exited or stopped answering: no further run is possible."""


class RunAbortedError(Exception):
    """A run ended before its stop (the message says why); its bag is closed and kept."""


def _ros_value(value) -> str:
    """Return a ``-p NAME:=VALUE`` value: YAML, which rcl parses (JSON is YAML)."""
    return json.dumps(value)


class SimulatorProcess:
    """The simulator node in a subprocess; its output goes to ``log_path``."""

    def __init__(self, scenario, namespace: str, overrides: dict, log_path: Path):
        ros_args = ['--params-file', str(scenario.path), '-r', f'__ns:={namespace}',
                    '-p', f"initial_speed:={_ros_value(scenario.block['initial_speed'])}",
                    '-p', 'real_time_factor:=1.0']
        for name, value in overrides.items():
            ros_args += ['-p', f'{name}:={_ros_value(value)}']
        self.cmd = [sys.executable, '-m', 'bogie_sim_ros', '--paused', '--ros-args', *ros_args]
        self.log_path = Path(log_path)
        self._log = open(self.log_path, 'wb')   # closed in stop()
        # its own process group: a Ctrl-C at the terminal is the runner's to handle
        self.proc = subprocess.Popen(self.cmd, stdout=self._log, stderr=subprocess.STDOUT,
                                     env=dict(os.environ, PYTHONUNBUFFERED='1'),
                                     start_new_session=True)

    def alive(self) -> bool:
        """Return whether the node still runs."""
        return self.proc.poll() is None

    def last_line(self) -> str:
        """Return the last line the node wrote (its error, when it exited)."""
        try:
            lines = self.log_path.read_text(errors='replace').strip().splitlines()
        except OSError:
            return ''
        return lines[-1] if lines else ''

    def exit_reason(self) -> str:
        """One line: the node's exit status and last output line."""
        return (f'the simulator node exited with status {self.proc.returncode}'
                + (f' ({self.last_line()})' if self.last_line() else '')
                + f'; its output: {self.log_path}')

    def stop(self, timeout: float = 10.0) -> None:
        """SIGINT, wait, kill if needed (idempotent)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5.0)
        self._log.close()


class Recorder:
    """``bogie_sim_record --topics ...`` of one run in its own process (rosbags MCAP)."""

    def __init__(self, path: Path, topics: dict, expect: list):
        """Start it on ``topics``; ``expect``: those of them known to have a publisher."""
        self.path = Path(path)
        self.log_path = self.path.with_name(self.path.name + '_record.log')
        self._log = open(self.log_path, 'wb')   # closed in stop()
        cmd = [sys.executable, '-m', 'bogie_sim_ros.ros.record', '-o', str(self.path),
               '--discovery-timeout', '10', '--drain', str(RECORDER_DRAIN), '--topics', *topics]
        if expect:
            cmd += ['--expect', *expect]
        self.proc = subprocess.Popen(cmd, stdout=self._log, stderr=subprocess.STDOUT,
                                     env=dict(os.environ, PYTHONUNBUFFERED='1'),
                                     start_new_session=True, preexec_fn=_recorder_priority)

    def ready(self) -> bool:
        """Return whether it has matched its topics (its 'ready:' line); raise if it exited."""
        if self.proc.poll() is not None:
            raise RunAbortedError(f'the recorder exited with status {self.proc.returncode}; '
                                  f'its output: {self.log_path}')
        try:
            return b'ready:' in self.log_path.read_bytes()
        except OSError:
            return False

    def stop(self) -> None:
        """SIGINT: the recorder writes what it holds, then closes the bag (summary, metadata)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(RECORDER_STOP_TIMEOUT)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5.0)
        self._log.close()


class RosProcedure:
    """The runner's ROS participant: records the plant topics, gives the demand, ends stops.

    ``stop`` (threading.Event, set by Ctrl-C / SIGTERM) ends any wait with KeyboardInterrupt.
    Callbacks run only inside this object's spins (one thread), so its state needs no lock.
    """

    def __init__(self, scenario, namespace: str, stop: threading.Event):
        from ..physics.params import resolve_params

        self.scenario, self.block, self.stop_event = scenario, scenario.block, stop
        self.ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
        self.nw = nw = scenario.num_axles
        self.pneumatic = resolve_params(scenario.params).get('brake.actuator') == 'pneumatic'
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(RUNNER_NODE, context=self.context)
        # rclpy's C++ events executor: the runner follows 13 topics of a four-axle vehicle at
        # 100 Hz on the machine that runs the loop; the Python executor's wait-set rebuild
        # and task per message would cost it several times what the messages do
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.topics = bag_topics(nw, self.ns)
        self.recorder = None
        self.sim = None             # the node's process, once waited for
        self.last_stamp = None      # ns, newest joint_states stamp
        self.last_state_wall = None
        self.last_valve_stamp = None   # ns, the newest state's stamp when a valve command came
        self.speeds = [None] * nw
        self.diagnostics_stamps = []
        # What the procedure itself follows (the bag is written by the recorder's process:
        # one process could not take all the topics of a four-axle vehicle at 100 Hz): the
        # states' stamps, the speeds, the controller's valves, the node's diagnostics.
        follow = {f'{self.ns}/joint_states': JointState, '/diagnostics': DiagnosticArray}
        follow.update({f'{self.ns}/wheelset_{i}/{valve}': Bool
                       for i in range(nw) for valve in ('hold_valve', 'dump_valve')})
        follow.update({f'{self.ns}/wheelset_{i}/speed': Float64 for i in range(nw)})
        self.valves = {}            # valve topic (relative) -> its latest command, as latched
        for topic, msg_type in follow.items():
            self.node.create_subscription(
                msg_type, topic, self._make_callback(topic),
                COMMAND_RECORD_QOS if msg_type is Bool else STATE_RECORD_QOS)
        name = 'brake_pressure_demand' if self.pneumatic else 'brake_torque'
        self.demand_topics = [f'{self.ns}/wheelset_{i}/{name}' for i in range(nw)]
        self._demand_pubs = [self.node.create_publisher(Float64, t, COMMAND_QOS)
                             for t in self.demand_topics]
        node_name = f'{self.ns}/bogie_sim'
        # the node's services are relative to its namespace, its parameters to its name
        self._pause = self.node.create_client(SetBool, f'{self.ns}/pause')
        self._reset = self.node.create_client(Trigger, f'{self.ns}/reset')
        from rcl_interfaces.srv import SetParameters

        self._set_params = self.node.create_client(SetParameters,
                                                   f'{node_name}/set_parameters')

    def close(self) -> None:
        """Close a bag still open, the node and the private context."""
        self.close_bag()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    # ------------------------------------------------------------------ messages
    def _make_callback(self, topic):
        suffix = topic[len(self.ns):]
        speed_index = {f'/wheelset_{i}/speed': i for i in range(self.nw)}.get(suffix)

        def callback(msg):
            if suffix == '/joint_states':
                stamp = msg.header.stamp
                self.last_stamp = stamp.sec * 1_000_000_000 + stamp.nanosec
                self.last_state_wall = time.monotonic()
            elif speed_index is not None:
                self.speeds[speed_index] = msg.data
            elif topic == '/diagnostics':
                if any(s.name.startswith(f'{self.ns}/bogie_sim: ') for s in msg.status):
                    st = msg.header.stamp
                    self.diagnostics_stamps.append(st.sec * 1_000_000_000 + st.nanosec)
            else:
                self.last_valve_stamp = self.last_stamp
                self.valves[suffix] = bool(msg.data)
        return callback

    def active_valves(self) -> list:
        """Return the valve topics whose latest command is active (none received: released)."""
        return sorted(name for name, on in self.valves.items() if on)

    def spin(self, seconds: float = 0.005) -> None:
        """Handle what arrived (up to ``seconds``); KeyboardInterrupt once stopped."""
        if self.stop_event.is_set():
            raise KeyboardInterrupt
        self.executor.spin_once(timeout_sec=seconds)

    def wait(self, predicate, timeout: float) -> bool:
        """Spin until ``predicate()``; False after ``timeout`` s."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.spin(0.01)
        return True

    # ------------------------------------------------------------------ the graph
    def _others(self, infos) -> list:
        # neither this runner nor a recorder counts as the controller
        return [i for i in infos if i.node_name not in (RUNNER_NODE, 'bogie_sim_record')]

    def missing_controller(self) -> list:
        """Topics the controller has not yet appeared on (empty: it is there)."""
        missing = []
        for i in range(self.nw):
            ws = f'{self.ns}/wheelset_{i}'
            for valve in ('hold_valve', 'dump_valve'):
                if not self.node.get_publishers_info_by_topic(f'{ws}/{valve}'):
                    missing.append(f'publisher on {ws}/{valve}')
            sensor = f'{ws}/sensor/angular_velocity'
            if not self._others(self.node.get_subscriptions_info_by_topic(sensor)):
                missing.append(f'subscriber on {sensor}')
        return missing

    def foreign_demand(self) -> list:
        """Demand topics that another node publishes on (the demand is the runner's)."""
        return [t for t in self.demand_topics
                if self._others(self.node.get_publishers_info_by_topic(t))]

    def wait_for_simulator(self, sim: SimulatorProcess) -> None:
        """Wait until the node's services and state topics are up; ConfigError if it exits."""
        self.sim = sim
        def up():
            if not sim.alive():
                raise ConfigError(sim.exit_reason())
            state = [s for s in self.node.subscriptions
                     if s.topic_name.rsplit('/', 1)[-1] in ('joint_states', 'speed')]
            return (self._pause.service_is_ready() and self._reset.service_is_ready()
                    and all(s.get_publisher_count() > 0 for s in state))
        if not self.wait(up, NODE_START_TIMEOUT):
            raise ConfigError(f'the simulator node did not come up within '
                              f'{NODE_START_TIMEOUT:g} s; its output: {sim.log_path}')
        # up (its tables built, its kernels compiled): its middleware threads real-time too
        realtime_process(sim.proc.pid, NODE_THREADS_PRIORITY)

    def wait_for_controller(self, timeout: float) -> None:
        """Wait for the external controller; ControllerAbsentError after ``timeout`` s."""
        if not self.wait(lambda: not self.missing_controller(), timeout):
            missing = self.missing_controller()
            raise ControllerAbsentError(
                f'no controller on the plant topics within {timeout:g} s: no '
                f"{', '.join(missing[:3])}{' ...' if len(missing) > 3 else ''} (start it in "
                f"namespace {self.ns or '/'}, e.g. bogie_wsp_controller --ros-args -r "
                f"__ns:={self.ns or '/'} -p valves_only:=true)")
        foreign = self.foreign_demand()
        if foreign:
            raise ConfigError(f'another node publishes {foreign[0]}: the brake demand is the '
                              "runner's (start the controller with -p valves_only:=true)")

    # ------------------------------------------------------------------ services
    def _call(self, client, request, what: str):
        future = client.call_async(request)
        sim = self.sim
        done = self.wait(lambda: future.done() or (sim is not None and not sim.alive()),
                         SERVICE_TIMEOUT)
        if sim is not None and not sim.alive():
            raise SimulatorLostError(sim.exit_reason())
        if not done:
            raise SimulatorLostError(f'the simulator node did not answer {what} within '
                                     f'{SERVICE_TIMEOUT:g} s')
        return future.result()

    def pause(self, on: bool) -> None:
        """Pause (True) or resume the node's physics."""
        self._call(self._pause, SetBool.Request(data=on), 'pause')

    def set_conditions(self, overrides: dict) -> None:
        """Set a run's drawn conditions (runtime parameters) on the node."""
        from rcl_interfaces.srv import SetParameters

        from ..physics.params import PARAMETERS
        from .util import ros_parameter

        if not overrides:
            return
        params = [ros_parameter(PARAMETERS[k], v).to_parameter_msg()
                  for k, v in overrides.items()]
        response = self._call(self._set_params, SetParameters.Request(parameters=params),
                              'set_parameters')
        refused = [r.reason for r in response.results if not r.successful]
        if refused:
            raise RunAbortedError(f'the node refused the run\'s conditions: {refused[0]}')

    # ------------------------------------------------------------------ a run
    def open_bag(self, path: Path) -> None:
        """Start the recorder of every graded topic into a new bag at ``path``; wait for it.

        Ready means matched both ways on what grading cannot do without. The recorder's
        readers: it waits for a publisher on every topic that has one in this runner's graph
        (a new participant discovers the others' endpoints one by one: a demand topic not
        yet seen would be recorded from a later message, and the stop graded from there).
        The demand's writers: this runner's, each matched with one reader more than before
        (the recorder's), so that the first demand reaches the bag; a reader that has left
        the graph since (the last run's recorder, once its departure is known) counts as
        one fewer before.
        """
        published = [t for t in self.topics if self.node.get_publishers_info_by_topic(t)]

        def readers(topic):
            return {bytes(i.endpoint_gid) for i in
                    self.node.get_subscriptions_info_by_topic(topic)}
        before = [(pub.get_subscription_count(), readers(t))
                  for pub, t in zip(self._demand_pubs, self.demand_topics, strict=True)]
        self.recorder = Recorder(path, self.topics, published)

        def matched():
            return self.recorder.ready() and all(
                pub.get_subscription_count() + len(known - readers(t)) > count
                for pub, t, (count, known) in zip(self._demand_pubs, self.demand_topics,
                                                   before, strict=True))
        if not self.wait(matched, RECORDER_START_TIMEOUT):
            recorder_log = self.recorder.log_path
            self.close_bag()
            raise RunAbortedError(f'the recorder did not match its topics within '
                                  f'{RECORDER_START_TIMEOUT:g} s; its output: {recorder_log}')

    def close_bag(self) -> None:
        """Let the recorder take what is in flight, then end it (the bag is closed whole)."""
        if self.recorder is not None:
            recorder, self.recorder = self.recorder, None
            recorder.stop()

    def publish_demand(self, share: float = 1.0) -> None:
        """Publish the demand on every axle (``share``: of a torque ramp)."""
        block = self.block
        values = block['brake.pressures'] or block['brake.torques']
        values = list(values) * self.nw if len(values) == 1 else list(values)
        for pub, value in zip(self._demand_pubs, values, strict=True):
            pub.publish(Float64(data=float(share * value)))


def _wait_end_of_period(ros: RosProcedure) -> None:
    """After the pause: wait for the diagnostics of the final state (the bag's last air)."""
    final = ros.last_stamp
    ros.wait(lambda: any(s >= final for s in ros.diagnostics_stamps), 2.0)


def _reset_and_resume(ros: RosProcedure) -> int:
    """Reset the (paused) node, resume it; return the stamp (ns) of its state after the reset.

    The node's stamps go on increasing through a reset (its position jumps back).
    """
    before = ros.last_stamp if ros.last_stamp is not None else -1
    ros._call(ros._reset, Trigger.Request(), 'reset')
    if not ros.wait(lambda: ros.last_stamp is not None and ros.last_stamp > before, 5.0):
        raise SimulatorLostError('the simulator node published no state after its reset')
    t_start, ros.speeds = ros.last_stamp, [None] * ros.nw
    ros.pause(False)
    return t_start


def drive_stop(ros: RosProcedure, sim: SimulatorProcess, bag_path: Path,
               overrides: dict) -> str | None:
    """Run one stop over ROS, recorded into a new bag at ``bag_path``.

    Return None when the stop ended (below ``stop.speed``, or past ``stop.max_time``: the
    grading says which), else why the run ended early (the controller stopped answering).
    SimulatorLostError when the node exits or goes silent; the bag is closed in every case.
    """
    block = ros.block
    ros.set_conditions(overrides)
    ros.open_bag(bag_path)
    _scheduling(realtime=True)
    try:
        t_start = _reset_and_resume(ros)
        resumed = time.monotonic()
        ros.last_valve_stamp = None
        demand_stamp = None
        brake_time, ramp = block['brake.time'], block['brake.ramp_time']
        t_demand = None   # s since the (last) reset of the first demand: brake.time
        settling = 0.0    # s of free rolling of the restarted ones
        while True:
            ros.spin(0.005)
            now = time.monotonic()
            if not sim.alive():
                raise SimulatorLostError(sim.exit_reason())
            if now - max(ros.last_state_wall, resumed) > STATE_SILENCE:
                raise SimulatorLostError(f'the simulator node stopped publishing its state '
                                         f'(none for {STATE_SILENCE:g} s)')
            t = (ros.last_stamp - t_start) * 1e-9
            if t_demand is None and t >= brake_time - 1e-6:
                # the stop begins with every valve released, as in process (a fresh
                # controller for every run). A controller that holds on through the reset is
                # given the free rolling again: the node is reset once more (at the speed it
                # rolls at, so the sensors do not jump this time), and the stop starts where
                # and when the scenario says
                active = ros.active_valves()
                if not active:
                    t_demand = t
                elif settling + t > CONTROLLER_SETTLE:
                    reason = (f'the controller kept {", ".join(active)} active through '
                              f'{CONTROLLER_SETTLE:g} s of free rolling: no demand given')
                    break
                else:
                    settling += t
                    ros.pause(True)
                    t_start = _reset_and_resume(ros)
                    resumed = time.monotonic()
                    continue
            if t_demand is not None and ros.last_stamp != demand_stamp:
                # the demand at every state from then on, as a brake valve holds it
                demand_stamp = ros.last_stamp
                share = 1.0 if ramp <= 0.0 else min(1.0, (t - t_demand) / ramp)
                ros.publish_demand(share)
            answered = ros.last_valve_stamp
            if (ros.last_stamp - max(t_start, answered or t_start)) * 1e-9 > CONTROLLER_SILENCE:
                when = (f'{t - t_demand:.2f} s after the demand' if t_demand is not None
                        else f'{t:.2f} s into the free rolling')
                reason = (f'the controller stopped answering: no valve command for '
                          f'{CONTROLLER_SILENCE:g} s of simulated time ({when})')
                break
            if t_demand is not None and None not in ros.speeds and (
                    sum(ros.speeds) / ros.nw <= block['stop.speed']
                    or t - t_demand > block['stop.max_time']):
                reason = None
                break
        ros.pause(True)
        _wait_end_of_period(ros)
    finally:
        _scheduling(realtime=False)   # the grading that follows is a long computation
        ros.close_bag()
    return reason


def _bag_dir(report: str | None, json_path: str | None) -> Path:
    """Where the runs' bags go: the report folder, or beside the JSON, or ./wsp_test_bags."""
    if report:
        return Path(report) / 'bags'
    if json_path:
        p = Path(json_path)
        return p.parent / f'{p.stem}_bags'
    return Path('wsp_test_bags')


def _failed_run(reason: str, bag_path: Path, scenario) -> dict:
    """Return a run that ended early: failed with ``reason``, its bag's trace kept."""
    from ..wsp.bag import grade_bag
    from ..wsp.runner import _failed

    try:
        out = grade_bag(bag_path, scenario, record=True)
    except Exception:  # noqa: BLE001 - what a cut-short bag holds is a bonus, the reason is not
        out = _failed(reason)
        out.update(transport='ros', bag=str(bag_path), refused_commands={})
    trace = out.get('trace')
    keep = {k: out.get(k) for k in ('transport', 'bag', 'refused_commands')}
    out = _failed(reason, trace=trace)
    out.update(keep)
    return out


class _SignalsAsFlag:
    """SIGINT and SIGTERM set an event the run loop polls (main thread only)."""

    def __init__(self):
        self.event = threading.Event()
        self._previous = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._previous[sig] = signal.signal(sig, lambda *_: self.event.set())
        return self.event

    def __exit__(self, *exc):
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def _progress_line(k: int, total: int, result: dict, per_run: float) -> str:
    what = (f"FAILED: {result['error']}" if result['failed']
            else f"stopping distance {result['stopping_distance']:.2f} m")
    left = (total - k - 1) * per_run
    return (f"bogie_sim: run {k + 1}/{total} over ROS: {what} ({result['wall_time']:.0f} s)"
            + (f'; about {left / 60.0:.1f} min left' if left > 0 else ''))


def _graded_stop(ros, sim, scenario, overrides: dict, bag_path: Path, record: bool):
    """Drive one stop over ROS into ``bag_path`` and grade its bag: ``(result, lost)``.

    ``lost``: why the simulator node was lost (the campaign ends), else None. A stop cut
    short or a bag that cannot be graded gives a failed run with the reason.
    """
    from ..wsp.bag import grade_bag

    reason = lost = None
    try:
        reason = drive_stop(ros, sim, bag_path, overrides)
    except RunAbortedError as exc:
        reason = str(exc)
    except SimulatorLostError as exc:
        reason = lost = str(exc)
    if reason is None:
        try:
            return grade_bag(bag_path, scenario, record=record), None
        except ConfigError as exc:   # the bag lacks the demand, a topic...
            reason = f'the recorded bag cannot be graded: {exc}'
    return _failed_run(reason, bag_path, scenario), lost


def run_wsp_test_ros(scenario, namespace: str = '', runs: int | None = None, seed: int = 0,
                     controller_timeout: float = 30.0, bag_dir: Path | None = None,
                     overrides: dict | None = None, progress: bool = True) -> dict:
    """Run the WSP test over ROS against the external controller; the result as in-process.

    ``overrides``: the simulator's ``--set`` values (given to the node as ``-p``); the runs'
    drawn conditions are set through its parameters before each reset. Raises ConfigError
    (ControllerAbsentError) when the node cannot start or no controller appears; a fault
    later is a failed run (the campaign ends when the node is lost). Ctrl-C / SIGTERM end
    it with the runs done (``summary['interrupted']``).
    """
    from ..wsp.bag import grade_bag
    from ..wsp.campaign import assemble_result, reference_stop
    from ..wsp.scenario import draw_conditions

    reference, closed = reference_stop(scenario)
    block = scenario.block
    drawn = ([{'overrides': {}, 'conditions': {}}] if runs is None
             else [draw_conditions(block, seed, k) for k in range(runs)])
    bag_dir = Path(bag_dir or 'wsp_test_bags')
    bag_dir.mkdir(parents=True, exist_ok=True)
    stem = Path(scenario.path).stem
    stamp = time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())
    per_run = block['brake.time'] + reference['stopping_time'] + 2.0   # a first guess
    done, interrupted, lost = [], False, None
    t_wall = time.monotonic()
    with _SignalsAsFlag() as stop:
        sim = SimulatorProcess(scenario, namespace or '/', overrides or {},
                               bag_dir / f'{stem}_{stamp}_bogie_sim_node.log')
        ros = None
        try:
            ros = RosProcedure(scenario, namespace, stop)
            ros.wait_for_simulator(sim)
            ros.wait_for_controller(controller_timeout)
            if progress:
                print(f"bogie_sim: reference stop {reference['stopping_distance']:.2f} m; "
                      f'{len(drawn)} run(s) over ROS in namespace {ros.ns or "/"}, in real '
                      f'time: at least {len(drawn) * per_run / 60.0:.1f} min', file=sys.stderr,
                      flush=True)
            for k, d in enumerate(drawn):
                if k > 0 and ros.missing_controller():
                    try:
                        ros.wait_for_controller(controller_timeout)
                    except ConfigError as exc:
                        lost = f'campaign ended after run {k - 1}: {exc}'
                        break
                t_run = time.monotonic()
                result, lost = _graded_stop(ros, sim, scenario, d['overrides'],
                                            bag_dir / f'{stem}_{stamp}_run{k:03d}',
                                            record=runs is None)
                result.update(index=k, conditions=d['conditions'],
                              wall_time=time.monotonic() - t_run)
                done.append(result)
                per_run = sum(r['wall_time'] for r in done) / len(done)
                if progress:
                    print(_progress_line(k, len(drawn), result, per_run), file=sys.stderr,
                          flush=True)
                if lost is not None:
                    break
        except KeyboardInterrupt:
            interrupted = True
        finally:
            if ros is not None:
                ros.close()
            sim.stop()
    ok = [r for r in done if not r['failed']]
    if runs is not None and ok and not interrupted:
        worst = max(ok, key=lambda r: r['stopping_distance'])
        worst['trace'] = grade_bag(worst['bag'], scenario, record=True)['trace']
    out = assemble_result(scenario, 'ros', runs, seed, done, reference, closed,
                          interrupted or lost is not None, requested=len(drawn))
    out['summary']['interrupted'] = interrupted
    # incomplete for a lost node or controller is a failure, not a signal
    out['interrupted_by'] = out['interrupted_by'] if interrupted else None
    out.update(wall_time=time.monotonic() - t_wall, jobs=1, scheduler=None, ended=lost,
               namespace=namespace or '/', node_log=str(sim.log_path))
    return out


__all__ += ['drive_stop', 'run_wsp_test_ros']
