"""What the ROS graph tells about commands that cannot arrive, and about a namesake node.

* A publisher of another message type on a command topic (``std_msgs/String`` on
  ``wheelset_0/brake_torque``): DDS does not match the two, so the node never sees one of its
  messages. :class:`GraphWatch` looks at the publishers' types in the graph once a second.
  The subscription's ``incompatible_type`` event is not used: rmw_fastrtps_cpp of Jazzy does
  not raise it, and event handlers on the polled command subscriptions keep the executor in a
  busy loop once a command publisher matches (its wait set stays ready for events that no
  callback takes), holding the GIL the physics thread needs every millisecond.
* A publisher on a command topic of a wheelset the model lacks (``wheelset_5/brake_torque`` on
  a one-wheelset model): nothing subscribes there; :class:`GraphWatch` warns once per topic.

A node of the same full name already running is :mod:`.namesake`'s concern.
"""
import re

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup

__all__ = ['GRAPH_PERIOD', 'GraphWatch', 'type_name']

GRAPH_PERIOD = 1.0          # s wall between two looks at the graph

_WHEELSET_TOPIC = re.compile(r'wheelset_(\d+)/([A-Za-z0-9_]+)')


def type_name(msg_type) -> str:
    """ROS type name of a message class, e.g. ``std_msgs/msg/Float64``."""
    return f'{msg_type.__module__.split(".")[0]}/msg/{msg_type.__name__}'


def _wrong_type_warning(topic: str, sent: list, expected: str) -> str:
    return (f'wrong message type on {topic}: {" and ".join(sent)} published, the node expects '
            f'{expected}; those messages are not received')


class GraphWatch:
    """Warn about command publishers the node cannot hear.

    A timer (executor thread, its own callback group) looks for publishers of a wrong type,
    or for a wheelset the model lacks.

    Parameters
    ----------
    node : rclpy.node.Node
        The node; its command subscriptions are those of ``commands``.
    num_wheelsets : int
        Wheelsets of the model (named in the missing-wheelset warning).
    commands : iterable of str
        Command names (``brake_torque``...): the last part of a command topic.
    """

    def __init__(self, node, num_wheelsets: int, commands):
        self._node = node
        self._n = num_wheelsets
        self._commands = frozenset(commands)
        self._logger = node.get_logger().get_child('graph')
        # resolved command topic -> the type the node subscribes with
        self._namespace = node.get_namespace().rstrip('/') + '/'
        self._expected = {sub.topic_name: type_name(sub.msg_type)
                          for sub in node.subscriptions
                          if self._command_index(sub.topic_name) is not None}
        self._warned = set()   # (topic, types) warned about, while the publisher stays
        self.group = MutuallyExclusiveCallbackGroup()
        self._timer = node.create_timer(GRAPH_PERIOD, self.check, callback_group=self.group)

    def _command_index(self, topic: str):
        """Wheelset index of a command topic in the node's namespace, else None."""
        if not topic.startswith(self._namespace):
            return None
        match = _WHEELSET_TOPIC.fullmatch(topic[len(self._namespace):])
        if match is None or match.group(2) not in self._commands:
            return None
        return int(match.group(1))

    def check(self) -> None:
        """Look at the graph once; warn about each new unheard command publisher."""
        node = self._node
        seen = set()
        for topic, types in node.get_topic_names_and_types():
            index = self._command_index(topic)
            if index is None:
                continue
            expected = self._expected.get(topic)
            if expected is None and index < self._n:
                continue    # a command of a feature this model does not subscribe to
            if expected is not None and set(types) <= {expected}:
                continue
            publishers = node.get_publishers_info_by_topic(topic)
            if expected is None:
                if not publishers:
                    continue
                key = (topic, 'missing')
                message = (f'command topic {topic} is not subscribed: the model has '
                           f'{self._n} wheelset(s) (wheelset_0 to wheelset_{self._n - 1}); '
                           f'its messages are ignored')
            else:
                sent = sorted({p.topic_type for p in publishers} - {expected})
                if not sent:
                    continue    # a subscriber of another type (an echo): not a command
                key = (topic, tuple(sent))
                message = _wrong_type_warning(topic, sent, expected)
            seen.add(key)
            if key not in self._warned:
                self._logger.warning(message)
        # a publisher that went and comes back is warned about again
        self._warned = seen

