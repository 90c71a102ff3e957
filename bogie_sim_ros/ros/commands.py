"""Command intake: the node's command subscriptions, polled by the physics thread.

Commands are ``std_msgs/Float64`` on ``wheelset_<i>/<command>``. A valid value becomes the
"last valid" command of its topic and is handed to the simulation before the next physics step;
a bad one (not finite, out of range) is refused with a rate-limited warning naming the topic,
and the last valid value stays.
"""
from collections.abc import Callable
import math
import threading

from rclpy.callback_groups import CallbackGroup
from rclpy.event_handler import SubscriptionEventCallbacks
from std_msgs.msg import Float64

from ..physics.params import PARAMETERS
from ..ros_util import COMMAND_QOS

__all__ = ['COMMAND_LIMITS', 'COMMANDS', 'NO_EVENTS', 'CommandIntake', 'PolledGroup']

#: Largest brake shoe force a command may ask for, N (the limit of
#: ``Simulation.set_brake_shoe_force``; no parameter carries a shoe force, so the schema has no
#: entry to take it from).
MAX_BRAKE_SHOE_FORCE = 1e6

#: Admissible command values (SI). They are the parameter ranges of the same quantities
#: (physics/params.py), so a command can never ask for more than a parameter file could.
COMMAND_LIMITS = {
    'brake_torque': (0.0, PARAMETERS['brake_schedule.torques'].max),              # N m
    'brake_shoe_force': (0.0, MAX_BRAKE_SHOE_FORCE),                              # N
    'traction_torque': (-PARAMETERS['brake_schedule.torques'].max,
                        PARAMETERS['brake_schedule.torques'].max),                # N m
    'lateral_force': (PARAMETERS['disturbance.lateral_force'].min,
                      PARAMETERS['disturbance.lateral_force'].max),               # N
}
COMMANDS = tuple(COMMAND_LIMITS)

#: No event handlers with the polled subscriptions: their group never runs, so the handlers
#: would never either (and live ones kept the executor busy: :mod:`.graph_watch`).
NO_EVENTS = SubscriptionEventCallbacks(use_default_callbacks=False)

WARN_THROTTLE = 2.0             # s between repeated warnings about refused commands


class PolledGroup(CallbackGroup):
    """A callback group the executor never runs: its subscriptions are polled by the physics
    thread (:meth:`CommandIntake.poll`).

    Command messages thus cost the executor nothing: a flood of them (10 000/s) cannot keep
    its threads busy with per-message overhead (wait sets, takes: ~100 us of Python each,
    holding the GIL the physics thread needs every millisecond). The physics thread takes at
    most one message per topic per step (keep-last 1), so the intake is bounded by the
    physics rate whatever the command rate; DDS drops the rest in its own (C++) threads.
    """

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


def _finite(x: float) -> bool:
    return isinstance(x, float) and math.isfinite(x)


class CommandIntake:
    """The command subscriptions of ``num_wheelsets`` wheelsets and their last valid values.

    Parameters
    ----------
    node : rclpy.node.Node
        The node the subscriptions belong to.
    num_wheelsets : int
        One subscription per wheelset and command of :data:`COMMANDS`.
    sim_time : callable
        Returns the current simulation time, s (stamps the newest command for the watchdog).
    on_change : callable
        Called (no arguments) when a command changes value: the diagnostics publish early.

    Thread use: :meth:`poll` and :meth:`take_pending` run on the physics thread; the lock
    guards the values that diagnostics (same thread) and services read.
    """

    def __init__(self, node, num_wheelsets: int, sim_time: Callable[[], float],
                 on_change: Callable[[], None], refuse=None):
        self._n = num_wheelsets
        # refuse(name, value) -> reason or None: a feature's own refusals (a torque on a
        # pneumatic brake)
        self._refuse = refuse
        self._sim_time = sim_time
        self._on_change = on_change
        self._lock = threading.Lock()
        self._last_valid = [dict.fromkeys(COMMANDS, 0.0) for _ in range(num_wheelsets)]
        self._pending = {}              # (i, command) -> value, not yet handed to the simulation
        self._last_command_time = None  # sim time of the newest valid command (watchdog), s
        group = PolledGroup()
        self._subscriptions = []        # (subscription, callback)
        for i in range(num_wheelsets):
            for name in COMMANDS:
                callback = self._make_callback(node, i, name)
                sub = node.create_subscription(Float64, f'wheelset_{i}/{name}', callback,
                                               COMMAND_QOS, callback_group=group,
                                               event_callbacks=NO_EVENTS)
                self._subscriptions.append((sub, callback))

    def _make_callback(self, node, i: int, name: str):
        # The full name (namespace, remapping applied): the one a user would publish to.
        topic = node.resolve_topic_name(f'wheelset_{i}/{name}')
        lo, hi = COMMAND_LIMITS[name]
        # One logger per topic: throttling is per logger, so a flood of bad values on one topic
        # does not hide a bad value on another.
        logger = node.get_logger().get_child(f'wheelset_{i}_{name}')

        def command_callback(msg: Float64) -> None:
            value = msg.data
            if not _finite(value) or not lo <= value <= hi:
                with self._lock:
                    kept = self._last_valid[i][name]
                logger.warning(
                    f'refused {topic} = {value!r}: expected a finite value in [{lo:g}, {hi:g}]; '
                    f'keeping {kept:g}', throttle_duration_sec=WARN_THROTTLE)
                return
            reason = self._refuse(name, value) if self._refuse is not None else None
            if reason is not None:
                with self._lock:
                    kept = self._last_valid[i][name]
                logger.warning(f'refused {topic} = {value!r}: {reason}; keeping {kept:g}',
                               throttle_duration_sec=WARN_THROTTLE)
                return
            with self._lock:
                changed = self._last_valid[i][name] != value
                self._last_valid[i][name] = value
                self._pending[(i, name)] = value
                self._last_command_time = self._sim_time()
            if changed:
                self._on_change()

        command_callback.__name__ = f'wheelset_{i}_{name}_callback'
        return command_callback

    def poll(self) -> None:
        """Take the newest message of every command topic and handle it (physics thread)."""
        for sub, callback in self._subscriptions:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is not None:
                callback(taken[0])

    def take_pending(self) -> tuple[dict, float | None]:
        """The valid commands received since the last call, {(i, name): value}, and the sim
        time of the newest valid command (None if there was none since start or reset)."""
        with self._lock:
            pending, self._pending = self._pending, {}
            return pending, self._last_command_time

    def last_valid(self) -> list[dict]:
        """A copy of the last valid value of every command, one dict per wheelset."""
        with self._lock:
            return [dict(c) for c in self._last_valid]

    def clear(self) -> None:
        """Forget every command (reset): all zero, nothing pending, no command time."""
        with self._lock:
            self._last_valid = [dict.fromkeys(COMMANDS, 0.0) for _ in range(self._n)]
            self._pending = {}
            self._last_command_time = None


def apply_commands(sim, pending: dict) -> None:
    """Hand commands {(i, name): value} to the simulation's setters."""
    for (i, name), value in pending.items():
        if name == 'brake_torque':
            sim.set_brake_torque(i, value)
        elif name == 'brake_shoe_force':
            sim.set_brake_shoe_force(i, value)
        elif name == 'traction_torque':
            sim.set_traction_torque(i, value)
        else:
            sim.set_lateral_force(i, value)
