"""Shared helpers of the ROS tests: node subprocesses, an in-test ROS client, waiting.

Every test module picks its own DDS domain (:func:`pick_domain_id`, in 100-200) and restricts
discovery to this machine, so test runs never see other developers' nodes (nor each other).
Nodes run as ``python -m ...`` subprocesses; :class:`NodeProcess` kills them on teardown.
Synchronisation is by waiting on conditions (:meth:`RosClient.wait_for`), never by sleeping.
"""
import contextlib
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import tempfile
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from bogie_sim_ros.ros.util import STATE_RECORD_QOS

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / 'config'

#: s a node may take to show its topics: a first start on an empty cache builds the contact
#: tables and compiles the kernels (tens of seconds on a small machine: a wide margin for a busy
#: one).
NODE_START_TIMEOUT = 120.0

# Reliable, deep enough that a test reading a burst of lock-step messages loses none.
RELIABLE_QOS = STATE_RECORD_QOS
BEST_EFFORT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                             reliability=ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.VOLATILE)

_used_domains = set()


def pick_domain_id() -> int:
    """Return a random DDS domain in 100-200 not yet used by this test session."""
    while True:
        domain = random.randint(100, 200)
        if domain not in _used_domains:
            _used_domains.add(domain)
            return domain


def ros_env(domain_id: int, extra: dict | None = None) -> dict:
    """Environment of a node subprocess: isolated DDS, unbuffered output."""
    env = dict(os.environ)
    env.update({
        'ROS_DOMAIN_ID': str(domain_id),
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'PYTHONUNBUFFERED': '1',
        'RCUTILS_COLORIZED_OUTPUT': '0',
    })
    env.pop('ROS_LOCALHOST_ONLY', None)  # deprecated in Jazzy; the range above replaces it
    env.update(extra or {})
    return env


class NodeProcess:
    """A node (``python -m module args --ros-args ros_args``) in its own process.

    Output goes to a temporary file (a pipe could fill up and block the node); read it with
    :meth:`output`. Use as a context manager or call :meth:`stop`.
    """

    def __init__(self, domain_id: int, args=(), ros_args=(), module: str = 'bogie_sim_ros',
                 env: dict | None = None):
        self.cmd = [sys.executable, '-m', module, *args]
        if ros_args:
            self.cmd += ['--ros-args', *ros_args]
        self._log = tempfile.NamedTemporaryFile(prefix='ros_node_', suffix='.log', delete=False)
        self.proc = subprocess.Popen(self.cmd, stdout=self._log, stderr=subprocess.STDOUT,
                                     env=ros_env(domain_id, env), cwd=str(REPO))
        self.returncode = None

    def output(self) -> str:
        """Return everything the node has written to stdout and stderr so far."""
        with open(self._log.name, encoding='utf-8', errors='replace') as f:
            return f.read()

    def alive(self) -> bool:
        """Return whether the node process is still running."""
        return self.proc.poll() is None

    def stop(self, sig=signal.SIGINT, timeout: float = 10.0) -> int:
        """Send ``sig``, wait for the exit, kill if needed; return the exit status."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5.0)
        self.returncode = self.proc.returncode
        return self.returncode

    def close(self) -> None:
        """Stop the node and delete its output file."""
        self.stop()
        self._log.close()
        try:
            os.unlink(self._log.name)
        except OSError:
            pass

    def __enter__(self):
        """Return the running node process."""
        return self

    def __exit__(self, *exc):
        """Stop the node and delete its output file."""
        self.close()


class RosClient:
    """The test's own ROS participant: one node in a private context and domain.

    Callbacks run only inside :meth:`spin_for` / :meth:`wait_for` (in the test's thread), so
    recorded lists need no locking.
    """

    def __init__(self, domain_id: int, name: str = 'test_client'):
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._clients = {}
        self._publishers = {}

    def close(self) -> None:
        """Shut down the executor, the node and the private context."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    # --- waiting ---
    def wait_for(self, predicate, timeout: float = 20.0, what: str = 'condition') -> None:
        """Spin until ``predicate()`` is true; AssertionError after ``timeout`` s."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out after {timeout:g} s waiting for {what}')
            self.executor.spin_once(timeout_sec=0.01)

    def spin_for(self, seconds: float) -> None:
        """Process callbacks for a fixed time (measurements over a window, not sync)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.01, max(0.0, end - time.monotonic())))

    # --- topics ---
    def record(self, msg_type, topic: str, qos=RELIABLE_QOS) -> list:
        """Subscribe and return the list that will receive ``(wall_time, msg)`` tuples."""
        received = []

        def callback(msg):
            received.append((time.monotonic(), msg))

        self.node.create_subscription(msg_type, topic, callback, qos)
        return received

    def publisher(self, msg_type, topic: str, qos=RELIABLE_QOS):
        """Return a publisher, reused per (topic, QoS).

        A new one would have to be discovered by the node again before its first (best-effort)
        message gets through.
        """
        key = (msg_type, topic, qos.reliability)
        if key not in self._publishers:
            self._publishers[key] = self.node.create_publisher(msg_type, topic, qos)
        return self._publishers[key]

    def publish_until(self, publisher, msg, predicate, timeout: float = 10.0,
                      what: str = 'the effect of a command') -> None:
        """Publish an idempotent command every 50 ms until ``predicate()`` holds.

        Discovery is asymmetric: the publisher may already see the node's subscription while
        the node has not matched the publisher yet, and a best-effort sample sent then is lost.
        """
        deadline = time.monotonic() + timeout
        while True:
            publisher.publish(msg)
            end = time.monotonic() + 0.05
            while time.monotonic() < end:
                if predicate():
                    return
                self.executor.spin_once(timeout_sec=0.01)
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out after {timeout:g} s waiting for {what}')

    def wait_for_subscribers(self, publisher, count: int = 1, timeout: float = 20.0) -> None:
        """Wait until ``publisher`` has at least ``count`` matched subscriptions."""
        self.wait_for(lambda: publisher.get_subscription_count() >= count, timeout,
                      f'a subscriber of {publisher.topic_name}')

    def topic_types(self) -> dict:
        """Return the graph's topics and their types, as seen by this node."""
        return dict(self.node.get_topic_names_and_types())

    def wait_for_topics(self, topics, timeout: float = NODE_START_TIMEOUT) -> None:
        """Wait until every topic of ``topics`` is in the graph."""
        self.wait_for(lambda: all(t in self.topic_types() for t in topics), timeout,
                      f'topics {sorted(topics)}')

    # --- services ---
    def call(self, srv_type, name: str, request=None, timeout: float = 20.0):
        """Call a service (waiting for it to appear) and return the response."""
        client = self._client(srv_type, name)
        self.wait_for(client.service_is_ready, timeout, f'service {name}')
        future = client.call_async(request if request is not None else srv_type.Request())
        self.wait_for(future.done, timeout, f'response of {name}')
        return future.result()

    def _client(self, srv_type, name: str):
        key = (srv_type, name)
        if key not in self._clients:
            self._clients[key] = self.node.create_client(srv_type, name)
        return self._clients[key]

    def set_parameters(self, node_name: str, parameters):
        """Set parameters on a remote node through its service; return the results."""
        from rcl_interfaces.srv import SetParameters

        request = SetParameters.Request(parameters=[p.to_parameter_msg() for p in parameters])
        return self.call(SetParameters, f'{node_name}/set_parameters', request).results

    def get_parameters(self, node_name: str, names):
        """Get parameter values (plain Python) from a remote node."""
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        response = self.call(GetParameters, f'{node_name}/get_parameters',
                             GetParameters.Request(names=list(names)))
        return {n: parameter_value_to_python(v) for n, v in zip(names, response.values,
                                                                 strict=True)}


def wait_process_exit(proc: NodeProcess, timeout: float = 60.0) -> int:
    """Wait for a node process that is expected to exit by itself; return its status."""
    try:
        return proc.proc.wait(timeout)
    except subprocess.TimeoutExpired as exc:
        raise AssertionError(f'{proc.cmd} did not exit within {timeout:g} s') from exc


@contextlib.contextmanager
def started_client(domain: int, topics, *procs):
    """Yield a :class:`RosClient` that has waited for ``topics`` (the nodes ``procs`` started).

    On a timeout the nodes' output is printed and the AssertionError raised. Closed on exit.
    """
    client = RosClient(domain)
    try:
        try:
            client.wait_for_topics(topics)
        except AssertionError:
            for proc in procs:
                print(proc.output()[-3000:])
            raise
        yield client
    finally:
        client.close()
