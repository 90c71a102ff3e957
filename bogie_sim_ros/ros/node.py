"""The ROS 2 node ``bogie_sim``: a thin real-time shell around :class:`Simulation`.

Threads: the simulation is touched only by the physics thread (:mod:`.runner`), which also
polls the command subscriptions (:mod:`.commands`) and publishes the state (topic groups such
as :mod:`.wheelset_topics`) and ``/diagnostics`` (:mod:`.diagnostics`). The executor (started
by :func:`.main.main`) runs the services and parameter changes; they hand their work to the
physics thread, so it happens between two steps.
"""
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from std_srvs.srv import SetBool, Trigger

from ..physics.adhesion import RUNTIME_PARAMETERS as ADHESION_RUNTIME_PARAMETERS
from ..physics.errors import ConfigError
from ..physics.params import DEFAULT_NODE_NAME, PARAMETERS, brief, resolve_params
from .adhesion_topics import AdhesionTopics
from .commands import COMMANDS, CommandIntake, torque_commands
from .diagnostics import Diagnostics
from .graph_watch import GraphWatch
from .namesake import NamesakeGuard
from .parameters import accept_parameters, declare_simulation_parameters
from .plant_topics import PLANT_COMMANDS, PlantTopics
from .runner import PhysicsRunner, RunnerHooks, executor_priority, use_realtime_scheduling
from .startup import StartupProgress
from .util import plain_value, stamp_from_seconds
from .vehicle_topics import VehicleTopics
from .watchdog import Watchdog
from .wheelset_topics import WheelsetTopics

__all__ = ['DEFAULT_NODE_NAME', 'BogieSimNode']


class _PublishView:
    """The simulation as the topic groups of one publish period read it.

    The wheelset states are built once for all groups (``Simulation.wheelsets`` builds them
    anew at every access; in the four-axle vehicle's period they were built twice, about a
    tenth of its publish cost); everything else is the simulation's own attribute.
    """

    def __init__(self, sim):
        self._sim = sim
        self.wheelsets = sim.wheelsets

    def __getattr__(self, name: str):
        return getattr(self._sim, name)


class BogieSimNode(Node):
    """ROS 2 node simulating a railway bogie under braking in real time.

    Parameters
    ----------
    node_name : str
        Default ``bogie_sim`` (remappable with ``--ros-args -r __node:=...``).
    start_paused : bool
        Start with the physics paused (lock step from t = 0 through the ``step`` service).
    param_sources : dict, optional
        {parameter name: parameter file} (:func:`.main.params_file_sources`): a refused
        start-up value then names the file it came from.
    **kwargs
        Passed to :class:`rclpy.node.Node` (``namespace``, ``context``, ``parameter_overrides``).

    Raises
    ------
    ConfigError
        A parameter value (file, command line) is invalid; the message gives the reason.
    """

    def __init__(self, node_name: str = DEFAULT_NODE_NAME, *, start_paused: bool = False,
                 param_sources: dict | None = None, **kwargs):
        super().__init__(node_name, **kwargs)
        # first: a running namesake's claim then comes in while the simulation is built
        self._namesakes = NamesakeGuard(self)
        self._running = False  # parameters other than runtime ones are frozen once True
        self._last_published = None  # s, simulation time of the newest published state
        given = declare_simulation_parameters(self, dict(param_sources or {}))
        params = resolve_params(given)  # raises ConfigError on inconsistent values

        # Imported here, not at module level: `--help` should not pay for compiling the core.
        from ..physics import Simulation

        # Only the given values: the simulation resolves them itself. On a first start this
        # builds the contact table and compiles the kernels: say so while it happens.
        with StartupProgress(self.get_logger().info):
            self._sim = sim = Simulation.from_params(given)  # (compiles the step kernels too)
        n = sim.num_wheelsets
        # a whole number: resolve_params refuses a publish rate that does not divide it
        steps_per_publish = round(params['physics_rate'] / params['publish_rate'])

        hooks = RunnerHooks(before_step=self._before_step, prepare_state=self.prepare_state,
                            send_state=self.send_state, housekeeping=self._housekeeping,
                            idle_poll=self._idle_poll, context_ok=self.context.ok)
        self._runner = PhysicsRunner(
            sim, steps_per_publish, params['real_time_factor'], hooks,
            logger=self.get_logger(), paused=start_paused,
            realtime_priority=params['realtime_priority'],
            publish_wake_margin=params['publish_wake_margin'])
        # brake cylinders, valves and tooth-wheel sensors
        self._plant = PlantTopics(self, sim, self._command_changed)
        self._intake = CommandIntake(self, n, sim, lambda: self._runner.sim_time,
                                     self._command_changed, specs=torque_commands())
        self._intakes = (self._intake, self._plant.intake)
        self._watchdog = Watchdog(params['command_timeout'], params['command_timeout_action'])
        # Topic groups: one per feature, each publishes once per publish period.
        self._topic_groups = [WheelsetTopics(self, n, params['publish_clock']),
                              AdhesionTopics(self, n), self._plant]
        if VehicleTopics.wanted(sim):
            self._topic_groups.append(VehicleTopics(self, sim))
        self._diagnostics = Diagnostics(self, sim, self._runner, self._intake, self._watchdog,
                                        extra_values=self._plant.diagnostic_values)

        # Command publishers the node cannot hear (wrong type, missing wheelset): warned. No
        # event handlers on the polled command subscriptions (graph_watch: why).
        self._graph_watch = GraphWatch(self, n, COMMANDS + PLANT_COMMANDS)

        # Services: serialised among themselves, each waits for the physics thread.
        services = MutuallyExclusiveCallbackGroup()
        self._srv_reset = self.create_service(Trigger, 'reset', self.reset_callback,
                                              callback_group=services)
        self._srv_pause = self.create_service(SetBool, 'pause', self.pause_callback,
                                              callback_group=services)
        self._srv_step = self.create_service(Trigger, 'step', self.step_callback,
                                             callback_group=services)

        self.get_logger().info(
            f'{params["model"]} ({n} wheelset(s)) at {params["initial_speed"]:g} m/s, '
            f'physics {params["physics_rate"]:g} Hz, publish {params["publish_rate"]:g} Hz, '
            f'real_time_factor {params["real_time_factor"]:g}'
            + (', paused' if start_paused else ''))

    @property
    def error(self) -> BaseException | None:
        """The unexpected exception that stopped the physics thread, if any."""
        return self._runner.error

    # ------------------------------------------------------------------ lifecycle
    def refuse_namesake(self, stop=None) -> None:
        """Raise ConfigError if a node of this full name runs and stays rather than this one.

        Two nodes of one name interleave their /clock and state topics; the one that started
        running first stays (:mod:`.namesake`). Before :meth:`start`, waits at most
        :data:`.namesake.FIRST_LOOK_WAIT` s for a claim under way (``stop``, set by a signal,
        ends the wait); once running, one look: call it again and again.
        """
        older = self._namesakes.older_namesake(stop)
        if older is not None:
            fqn = self.get_fully_qualified_name()
            raise ConfigError(
                f"a node named '{fqn}' is already running in ROS domain "
                f'{self.context.get_domain_id()} ({older.describe()}): stop it, or start this '
                f'one under another name or namespace (--ros-args -r __node:=<name> or '
                f'-r __ns:=/<namespace>)')

    def start(self) -> None:
        """Publish the initial state and start the physics thread."""
        self._running = True
        self._namesakes.claim()
        self.publish_state()
        self._runner.start()

    def use_realtime_executor(self) -> str:
        """Put the thread that spins the executor under SCHED_FIFO one below the physics thread.

        :func:`.runner.executor_priority` says why; return what the thread runs with.

        Call it from the spinning thread before its first spin: the executor's worker threads,
        created by it, inherit its scheduling. Nothing is done with ``realtime_priority`` 0
        or at ``real_time_factor`` 0, as for the physics thread.
        """
        runner = self._runner
        if runner.realtime_priority <= 0 or runner.pacer.rtf <= 0.0:
            return 'normal'
        runner.executor_scheduling = use_realtime_scheduling(
            executor_priority(runner.realtime_priority), self.get_logger(), warn=False)
        return runner.executor_scheduling

    def stop(self) -> None:
        """Stop the physics thread and wait for it."""
        self._runner.stop()

    # ------------------------------------------------------------------ physics thread hooks
    def _before_step(self) -> None:
        self.send_state(self._plant.sample_messages())   # sensor samples of the previous step
        received, last = False, None
        for intake in self._intakes:
            intake.poll()
            pending, newest = intake.take_pending()   # taken by the simulation in poll()
            received = received or bool(pending)
            if newest is not None and (last is None or newest > last):
                last = newest
        if self._watchdog.update(self._sim, self.get_logger(), received, last):
            self._diagnostics.event()

    def _idle_poll(self) -> None:
        for intake in self._intakes:
            intake.poll()

    def _housekeeping(self) -> None:
        self._diagnostics.maybe_publish()

    def _command_changed(self) -> None:
        self._diagnostics.event()

    def prepare_state(self) -> list:
        """Build every topic group's messages of the current simulation time (not sent).

        Returns ``[(publisher, message), ...]`` for :meth:`send_state`; the physics runner
        sends them at the wall time of their stamp.
        """
        self._last_published = self._sim.time
        stamp = stamp_from_seconds(self._sim.time)
        view = _PublishView(self._sim)
        return [pair for group in self._topic_groups for pair in group.messages(view, stamp)]

    @staticmethod
    def send_state(messages: list) -> None:
        """Publish what :meth:`prepare_state` built, in its order."""
        for publisher, message in messages:
            publisher.publish(message)

    def publish_state(self) -> None:
        """Build and publish every topic group's state at the current simulation time."""
        self.send_state(self.prepare_state())

    # ------------------------------------------------------------------ parameters
    def _accept(self, parameters):
        """Check a change once (:func:`.parameters.accept_parameters`); apply it if running.

        Run-time changes are applied by the physics thread (it builds adhesion zones there)
        before rclpy stores them, so a value the simulation refuses is refused to the caller.
        """
        def apply(changes):
            return self._runner.call(lambda: self._sim.set_runtime_parameters(changes))

        result, converted = accept_parameters(parameters, self._running, apply)
        if result.successful and self._running:
            for param in converted:
                if param.name in PARAMETERS:
                    self._log_change(param.name, plain_value(param.value))
        return result, converted

    def _log_change(self, name: str, value) -> None:
        if name == 'fault_injection':
            if value:
                self.get_logger().warning('fault_injection: making the state non-finite')
        elif name in ADHESION_RUNTIME_PARAMETERS:
            self.get_logger().info(f'adhesion changed (rails start uncleaned): {name} = '
                                   f'{brief(value)}')
        else:
            self.get_logger().info(f'{name} set to {brief(value)}')

    def set_parameters(self, parameter_list):
        """Set parameters one by one, each first checked against the schema.

        Why an override and not the public callbacks: Jazzy's rclpy checks the descriptors
        (static type, FloatingPointRange / IntegerRange) in
        ``_set_parameters_atomically_common`` before it calls any on-set callback, so its
        generic reason ("Wrong parameter type, expected 'Type.DOUBLE'", "out of range Min: ...")
        would pre-empt the schema's; a pre-set callback (``add_pre_set_parameters_callback``)
        may only rewrite the list, and an emptied list is refused with rclpy's own words
        ("parameter list cannot be empty"). Dropping the ranges and types from the descriptors
        would lose what ``ros2 param describe`` and rqt show. So the public entries the
        parameter service calls are wrapped: a refused value gets the schema's one line; an
        accepted one goes to rclpy in its declared type (descriptors, parameter events).
        """
        results = []
        for param in parameter_list:
            result, converted = self._accept([param])
            results.append(result if not result.successful
                           else super().set_parameters(converted)[0])
        return results

    def set_parameters_atomically(self, parameter_list):
        """Set parameters all or none, first checked against the schema (the service path)."""
        result, converted = self._accept(parameter_list)
        if not result.successful:
            return result
        return super().set_parameters_atomically(converted)

    # ------------------------------------------------------------------ services
    def reset_callback(self, request, response):
        """``reset`` (std_srvs/Trigger): initial state, commands cleared, time keeps going."""
        def do_reset():
            sim = self._sim
            sim.reset()
            if self._last_published is not None and sim.time <= self._last_published:
                # Paused (or at the end of a publish period) the state before the reset was
                # published at this very time: the initial state gets the next period's stamp
                # instead, so that every stamp names one state.
                sim.time_offset = (self._last_published
                                   + sim.dt * self._runner.steps_per_publish)
            self._intake.clear()
            self._plant.clear()
            self._watchdog.timed_out = False
            self._runner.restart()
            self.publish_state()
            self._diagnostics.event()
            return self._sim.time

        t = self._runner.call(do_reset)
        self.get_logger().info(f'reset at t = {t:.6f} s')
        response.success = True
        response.message = f'reset at t = {t:.6f} s'
        return response

    def pause_callback(self, request, response):
        """``pause`` (std_srvs/SetBool): true pauses the physics, false resumes it."""
        runner = self._runner

        def do_pause():
            if request.data and not runner.paused and self._sim.fault is None:
                runner.complete_period()
            if runner.paused and not request.data:
                runner.pacer.restart()  # no catch-up burst for the time spent paused
            runner.paused = bool(request.data)
            self._diagnostics.event()
            return self._sim.time

        t = runner.call(do_pause)
        response.success = True
        response.message = f'{"paused" if request.data else "running"} at t = {t:.6f} s'
        return response

    def step_callback(self, request, response):
        """``step`` (std_srvs/Trigger): one publish period while paused, state published."""
        runner = self._runner

        def do_step():
            if not runner.paused:
                return False, 'not paused: call pause (true) first'
            if self._sim.fault is not None:
                return False, f'simulation halted: {self._sim.fault}'
            if not runner.step_period():
                return False, f'simulation halted: {self._sim.fault}'
            return True, f't = {self._sim.time:.6f} s'

        response.success, response.message = runner.call(do_step)
        return response
