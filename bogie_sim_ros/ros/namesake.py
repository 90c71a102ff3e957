"""The namesake check: of two nodes of one full name, the one that runs first stays.

Two simulators of one full name would publish ``/clock`` and the state topics interleaved.
The graph alone cannot say which of two namesakes should go: each sees the other as its
namesake, and a running node that looked at the graph after its start refused itself as
readily as the newcomer. So each node says when it started running: once, just before its
first state message, it publishes an *instance claim* on ``~/instance`` (std_msgs/String,
reliable, transient-local: a namesake that comes later still receives it). The claim is a JSON
object: ``id`` (random), ``since_ns`` (wall clock, ns since the epoch, when it started
running), ``pid`` and ``host``.

The rule, the same in every node so that two namesakes never disagree: the claim with the
earlier ``since_ns`` (then the smaller ``id``, for a tie) stays; the other node exits with the
one-line refusal, at whatever point it learns of the older claim: before its first message if
the claim arrived during its start-up (the usual case: discovery runs while the simulation is
built), or while running if discovery was slow, in which case what it published in the meantime
went out interleaved with the older node's messages (that is the price of not waiting for
discovery). A node still starting (no claim yet) is younger than any running one. The node that
stays only logs a newcomer whose claim it received (one that got as far as running): the
newcomer refuses itself.

Before the first message the node waits at most :data:`FIRST_LOOK_WAIT` s, and only while the
graph shows a namesake whose claim has not arrived: a running namesake's claim follows its
discovery closely, a namesake still building its simulation sends none (it refuses itself
when it reaches its own check, this node's claim being older by then).

Wall-clock claims compare correctly on one machine; across machines, they are as good as the
clocks' agreement.
"""
import datetime
import json
import os
import secrets
import socket
import threading
import time

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from .commands import NO_EVENTS, PolledGroup

__all__ = ['CLAIM_QOS', 'FIRST_LOOK_WAIT', 'INSTANCE_TOPIC', 'Claim', 'NamesakeGuard']

INSTANCE_TOPIC = '~/instance'   # private: /<namespace>/<node name>/instance, one per full name
FIRST_LOOK_WAIT = 1.0           # s at most before the first message, for a claim under way
POLL = 0.05                     # s between two looks while waiting

# The claim's writer keeps its one message for every late reader. The reader keeps several: its
# history is per topic (String has no key), so claims of several namesakes would replace one
# another before they are taken.
CLAIM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
_READER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=16,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Claim:
    """One node's instance claim (see the module docstring)."""

    __slots__ = ('host', 'id', 'pid', 'since_ns')

    def __init__(self, claim_id: str, since_ns: int, pid: int = 0, host: str = ''):
        self.id, self.since_ns, self.pid, self.host = claim_id, since_ns, pid, host

    def key(self) -> tuple:
        """Return the rule's order: of two claims, the smaller key stays."""
        return (self.since_ns, self.id)

    def to_json(self) -> str:
        """Return the message's text."""
        return json.dumps({'id': self.id, 'since_ns': self.since_ns, 'pid': self.pid,
                           'host': self.host})

    @classmethod
    def from_json(cls, text: str):
        """Parse a claim; None if ``text`` is not one (someone else's message on the topic)."""
        try:
            fields = json.loads(text)
            claim = cls(str(fields['id']), int(fields['since_ns']), int(fields.get('pid', 0)),
                        str(fields.get('host', '')))
        except (ValueError, TypeError, KeyError, AttributeError):
            return None
        return claim

    def describe(self) -> str:
        """Say where and since when, for a log line: ``pid 123 on host h, running since ...``."""
        since = datetime.datetime.fromtimestamp(self.since_ns * 1e-9, datetime.UTC)
        return (f'pid {self.pid} on host {self.host or "?"}, running since '
                f'{since:%Y-%m-%d %H:%M:%S} UTC')


class NamesakeGuard:
    """The instance claim of one node and the claims of its namesakes.

    Create it right after the node (its reader then collects claims while the simulation is
    built). The executor never runs its subscription: :meth:`older_namesake` takes the claims
    in the caller's thread (the main thread, between two spins).

    Parameters
    ----------
    node : rclpy.node.Node
    """

    def __init__(self, node):
        self._node = node
        self._fqn = node.get_fully_qualified_name()
        self._logger = node.get_logger().get_child('namesake')
        self._claims = {}       # id -> Claim of another node of this full name
        self._told = set()      # ids of younger namesakes already logged
        self.own = None         # this node's Claim, once running
        self._own_id = secrets.token_hex(8)
        self._writer = None
        self._reader = node.create_subscription(String, INSTANCE_TOPIC, lambda msg: None,
                                                _READER_QOS, callback_group=PolledGroup(),
                                                event_callbacks=NO_EVENTS)

    def _take(self) -> None:
        reader = self._reader
        while True:
            with reader.handle:
                taken = reader.handle.take_message(String, reader.raw)
            if taken is None:
                break
            claim = Claim.from_json(taken[0].data)
            if claim is not None and claim.id != self._own_id:
                self._claims[claim.id] = claim
        if self._writer is None and reader.get_publisher_count() == 0:
            # every claim's writer is gone (data comes only from a matched writer): those
            # namesakes stopped. Counted only before this node's own writer exists, which
            # the count would include.
            self._claims.clear()

    def _oldest_other(self):
        if not self._claims:
            return None
        oldest = min(self._claims.values(), key=Claim.key)
        if self.own is None or oldest.key() < self.own.key():
            return oldest
        return None

    def older_namesake(self, stop: threading.Event | None = None):
        """Return the claim of a namesake that stays rather than this node, else None.

        Before this node runs, wait (at most :data:`FIRST_LOOK_WAIT` s; a set ``stop`` ends
        it) while the graph shows a namesake whose claim has not come; once running, one
        look, and a younger namesake is logged once (it refuses itself).
        """
        if self.own is None:
            deadline = time.monotonic() + FIRST_LOOK_WAIT
            wait = stop if stop is not None else threading.Event()
            while True:
                self._take()
                older = self._oldest_other()
                if older is not None or time.monotonic() >= deadline:
                    return older
                namesakes = self._node.get_fully_qualified_node_names().count(self._fqn) - 1
                under_way = max(namesakes, self._reader.get_publisher_count())
                if under_way <= len(self._claims) or wait.wait(POLL):
                    return None
        self._take()
        for claim in self._claims.values():
            if claim.id not in self._told and claim.key() > self.own.key():
                self._told.add(claim.id)
                self._logger.info(f'a namesake started after this node ({claim.describe()}): '
                                  f'it refuses itself, this node runs on')
        return self._oldest_other()

    def claim(self) -> None:
        """Publish this node's claim: call it just before the first state message."""
        self.own = Claim(self._own_id, time.time_ns(), os.getpid(), socket.gethostname())
        self._writer = self._node.create_publisher(String, INSTANCE_TOPIC, CLAIM_QOS)
        self._writer.publish(String(data=self.own.to_json()))
