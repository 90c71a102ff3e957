"""Recording round trip: the node's topics into a rosbag2 MCAP file and back.

There is no ``ros2 bag`` on PyPI. First this process does what ``ros2 bag record`` would: it
subscribes to the simulator (running in another process, lock-stepped so the content is known),
writes every message with :class:`bogie_sim_ros.ros.record.BagWriter` (``rosbags``), then reads the
bag back with rosbags' ROS 2 Jazzy type store and checks values and stamps against what was
received. Then the recording tool ``bogie_sim_record`` runs in a process of its own, is killed
(SIGINT, SIGTERM) while the simulator streams, and its bag must read back complete.

One paused simulator for the module.
"""
import itertools
import re
import signal
import subprocess
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import pytest
from rclpy.serialization import serialize_message
from ros_harness import RELIABLE_QOS, REPO, NodeProcess, RosClient, pick_domain_id, ros_env
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

from bogie_sim_ros.ros.record import BagWriter, simulator_topics, type_name

pytestmark = pytest.mark.ros

rosbags = pytest.importorskip('rosbags', reason='rosbags is not installed (pip install rosbags)')

TOPICS = {
    '/wheelset_0/speed': Float64,
    '/wheelset_0/angular_velocity': Float64,
    '/wheelset_0/lateral_displacement': Float64,
    '/wheelset_0/odom': Odometry,
    '/wheelset_0/left_contact': WrenchStamped,
    '/wheelset_0/right_contact': WrenchStamped,
    '/joint_states': JointState,
    '/clock': Clock,
    '/diagnostics': DiagnosticArray,
}
N_STEPS = 30
PERIOD_NS = 10_000_000  # one publish period (100 Hz)


def _ns(stamp) -> int:
    return stamp.sec * 10**9 + stamp.nanosec


@pytest.fixture(scope='module')
def sim():
    """(node process, client) of one paused simulator."""
    domain = pick_domain_id()
    node = NodeProcess(domain, ['--paused'])
    client = RosClient(domain)
    try:  # closed however the set-up ends (a paused node never exits by itself)
        try:
            client.wait_for_topics(TOPICS)
            client.wait_for(lambda: all(client.node.count_publishers(t) for t in TOPICS),
                            what='publishers')
        except AssertionError:
            print(node.output())
            raise
        yield node, client, domain
    finally:
        client.close()
        node.close()


def _read_bag(path):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_JAZZY)
    by_topic = {}
    with Reader(path) as reader:
        for conn, t_ns, raw in reader.messages():
            by_topic.setdefault(conn.topic, []).append(
                (t_ns, typestore.deserialize_cdr(raw, conn.msgtype)))
        types = {c.topic: c.msgtype for c in reader.connections}
    return by_topic, types


def test_topic_table_is_the_design_one():
    assert simulator_topics(1) == {t: type_name(m) for t, m in TOPICS.items()}
    two = simulator_topics(2, '/wagon1', commands=True)
    assert two['/wagon1/wheelset_1/left_contact'] == 'geometry_msgs/msg/WrenchStamped'
    assert two['/wagon1/wheelset_0/brake_torque'] == 'std_msgs/msg/Float64'
    assert '/diagnostics' in two and '/wagon1/joint_states' in two


def test_record_to_mcap_and_read_back(sim, tmp_path):
    node, client, _ = sim
    try:
        rec = {topic: client.record(t, topic, RELIABLE_QOS) for topic, t in TOPICS.items()}
        client.wait_for(lambda: all(client.node.count_subscribers(t) >= 1 for t in TOPICS),
                        what='subscriptions')
        # a reader in the graph is not yet one the node's writer delivers to (the writer
        # matches it on its own, later; seen under load): step until every state topic has
        # delivered a message, then start the record from a clean slate
        stepped = [t for t in TOPICS if t != '/diagnostics']
        for _ in range(100):
            assert client.call(Trigger, '/step').success
            try:
                client.wait_for(lambda: all(rec[t] for t in stepped), timeout=0.5)
                break
            except AssertionError:
                pass
        client.wait_for(lambda: all(rec[t] for t in stepped), what='first delivery')
        client.spin_for(0.2)
        for received in rec.values():
            received.clear()
        for _ in range(N_STEPS):
            assert client.call(Trigger, '/step').success
        client.wait_for(lambda: all(len(rec[t]) == N_STEPS for t in TOPICS
                                    if t != '/diagnostics'), what='all stepped states')
        client.wait_for(lambda: rec['/diagnostics'], timeout=5.0, what='diagnostics')
    except AssertionError:
        print(node.output())
        raise

    bag = tmp_path / 'bag'
    with BagWriter(bag, TOPICS) as writer:
        # Float64 has no header: such a message is written at the stamp of the clock message
        # of its period (lock step: the k-th of each list).
        period_ns = [_ns(c.clock) for _, c in rec['/clock']]
        for topic in TOPICS:
            for k, (_, msg) in enumerate(rec[topic]):
                if topic == '/clock':
                    t_ns = _ns(msg.clock)
                elif hasattr(msg, 'header'):
                    t_ns = _ns(msg.header.stamp)
                else:
                    t_ns = period_ns[k]
                writer.write(topic, t_ns, serialize_message(msg))
    assert list(bag.glob('*.mcap')), 'no MCAP file written'

    by_topic, types = _read_bag(bag)
    assert types == {t: type_name(m) for t, m in TOPICS.items()}
    for topic, received in rec.items():
        assert len(by_topic[topic]) == len(received), topic
    first_ns = by_topic['/clock'][0][0]
    for k in range(N_STEPS):
        expected_ns = first_ns + k * PERIOD_NS  # one 10 ms period per step
        odom_t, odom = by_topic['/wheelset_0/odom'][k]
        assert odom_t == expected_ns
        assert odom.header.stamp.sec * 10**9 + odom.header.stamp.nanosec == expected_ns
        assert odom.child_frame_id == 'wheelset_0'
        sent = rec['/wheelset_0/odom'][k][1]
        assert odom.twist.twist.linear.x == sent.twist.twist.linear.x
        assert odom.pose.pose.orientation.w == sent.pose.pose.orientation.w
        joints = by_topic['/joint_states'][k][1]
        assert list(joints.name) == ['wheelset_0_axle']
        assert joints.velocity[0] == rec['/joint_states'][k][1].velocity[0]
        assert joints.effort[0] == 0.0
        speed_t, speed = by_topic['/wheelset_0/speed'][k]
        assert speed_t == expected_ns
        assert speed.data == rec['/wheelset_0/speed'][k][1].data
        left = by_topic['/wheelset_0/left_contact'][k][1]
        assert left.wrench.force.z == rec['/wheelset_0/left_contact'][k][1].wrench.force.z
        assert left.header.frame_id == 'track'
        clock_t, clock = by_topic['/clock'][k]
        assert clock_t == expected_ns == clock.clock.sec * 10**9 + clock.clock.nanosec
    diag = by_topic['/diagnostics'][-1][1]
    assert [s.name for s in diag.status] == ['/bogie_sim: wheelset_0', '/bogie_sim: simulator']


def _check_summary(output: str, by_topic: dict, seconds: float) -> None:
    """Check the recorder's last line: what the bag holds, the longest send-to-take delay.

    The delay is the recorder's lag: no more than the ``seconds`` the recording lasted.
    """
    summary = re.search(r'wrote (\d+) messages to \S+ \(taken at most ([0-9.]+) s after they '
                        r'were sent\)', output)
    assert summary, output
    assert int(summary.group(1)) == sum(len(m) for m in by_topic.values())
    assert 0.0 <= float(summary.group(2)) <= seconds


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_bogie_sim_record_killed_mid_run_leaves_a_complete_bag(sim, tmp_path, sig):
    """The tool records N lock-stepped periods (content known).

    Then the simulator streams in real time and the tool is killed mid-stream: exit 0, the bag
    reads back with every stepped message, stamps of one period apart, log times = send times
    (wall clock).
    """
    _node, client, domain = sim
    out = tmp_path / 'run.mcap'   # a trailing .mcap names the bag directory 'run'
    t_start = time.time_ns()
    tool = subprocess.Popen([sys.executable, '-m', 'bogie_sim_ros.ros.record', '-o', str(out)],
                            env=ros_env(domain), cwd=str(REPO), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(tool.stdout), daemon=True)
    reader.start()
    try:
        def tool_subscribed():
            return all(any(i.node_name == 'bogie_sim_record'
                           for i in client.node.get_subscriptions_info_by_topic(t))
                       for t in TOPICS)

        client.wait_for(tool_subscribed, timeout=30.0, what='the recorder\'s subscriptions')
        # the tool says when its readers have matched the node's writers
        client.wait_for(lambda: any(ln.startswith('ready:') for ln in lines), timeout=30.0,
                        what='the recorder ready')
        # A reader matched by the tool is not yet one the node's writers deliver to (each side
        # matches on its own): step until the tool says its first message is in (each step is
        # a whole period, so a period missed then is simply not in the bag), then N_STEPS more.
        for _ in range(200):
            assert client.call(Trigger, '/step').success
            try:
                client.wait_for(lambda: any(ln.startswith('receiving:') for ln in lines),
                                timeout=0.2, what='the recorder receiving')
                break
            except AssertionError:
                continue
        for _ in range(N_STEPS):
            assert client.call(Trigger, '/step').success
        assert client.call(SetBool, '/pause', SetBool.Request(data=False)).success
        client.spin_for(0.5)                      # streaming at 100 Hz
        tool.send_signal(sig)
        tool.wait(timeout=20.0)
        reader.join(timeout=5.0)
        output = ''.join(lines)
    finally:
        if tool.poll() is None:
            tool.kill()
            tool.wait()
        assert client.call(SetBool, '/pause', SetBool.Request(data=True)).success
    assert tool.returncode == 0, output
    assert 'Traceback' not in output
    assert 'wrote' in output
    bag = tmp_path / 'run'
    assert (bag / 'run.mcap').is_file() and (bag / 'metadata.yaml').is_file()
    by_topic, types = _read_bag(bag)
    assert types == {t: type_name(m) for t, m in TOPICS.items()}
    t_end = time.time_ns()
    _check_summary(output, by_topic, (t_end - t_start) * 1e-9)
    for topic in TOPICS:
        if topic == '/diagnostics':
            continue
        msgs = by_topic.get(topic, [])
        # every stepped period, plus some of the real-time stream (about 50)
        assert len(msgs) > N_STEPS, (topic, len(msgs))
        log_times = [t for t, _ in msgs]
        assert all(t_start <= t <= t_end for t in log_times), topic
        assert log_times == sorted(log_times), topic
    stamps = [_ns(m.header.stamp) for _, m in by_topic['/wheelset_0/odom']]
    steps = [b - a for a, b in itertools.pairwise(stamps)]
    assert steps == [PERIOD_NS] * len(steps)  # no period missing, none twice
    # the topics' readers may have been matched a period apart, and the tool may be stopped
    # between two topics of a period: compare the periods both have
    clock = [_ns(m.clock) for _, m in by_topic['/clock']]
    start = max(clock[0], stamps[0])
    clock = [t for t in clock if t >= start]
    stamps = [t for t in stamps if t >= start]
    n = min(len(clock), len(stamps))
    assert n > N_STEPS and clock[:n] == stamps[:n]
    joints = by_topic['/joint_states'][-1][1]
    assert list(joints.name) == ['wheelset_0_axle'] and len(joints.effort) == 1
