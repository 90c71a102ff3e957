"""Two nodes of one full name: the instance claims decide which one stays, not the graph.

The rule (bogie_sim_ros.ros.namesake): the node whose claim is older (it started running first;
a random id breaks a tie) stays, the other exits with the one-line refusal (status 2), before
its first message or, if it learnt of the older claim late, while running. A node in the graph
without a claim (a namesake still building its simulation) does not hold a node back.
The refusal of a namesake started after a running one: test_node_cli.py.
"""
import time

import pytest
import rclpy
from ros_harness import (
    NODE_START_TIMEOUT,
    NodeProcess,
    RosClient,
    pick_domain_id,
    wait_process_exit,
)
from std_msgs.msg import Float64, String

from bogie_sim_ros.ros.namesake import CLAIM_QOS, INSTANCE_TOPIC, Claim

RUNNING = 'running: first state published'


def _refusal(proc) -> list:
    return [ln for ln in proc.output().splitlines() if 'error' in ln]


def test_claims_are_ordered_by_start_then_id_and_foreign_text_is_no_claim():
    """The order every node applies alike: earlier start first, the id for a tie."""
    early, late = Claim('b', 100), Claim('a', 200)
    assert early.key() < late.key()
    assert Claim('a', 100).key() < Claim('b', 100).key()
    parsed = Claim.from_json(Claim('c0ffee', 123, 45, 'h').to_json())
    assert (parsed.id, parsed.since_ns, parsed.pid, parsed.host) == ('c0ffee', 123, 45, 'h')
    for text in ('hello', '[]', '{"id": "x"}', '{"id": "x", "since_ns": "soon"}'):
        assert Claim.from_json(text) is None, text


@pytest.mark.ros
def test_the_claim_decides_a_running_node_stays_for_a_younger_and_goes_for_an_older():
    """A namesake without a claim, then a younger claim, then an older one reach a running node.

    The namesake is this test's own node named ``bogie_sim`` (default namespace). Without a
    claim (a namesake still building) it does not hold the node back (before: refused, the
    graph alone decided); its younger claim is logged and the node runs on; an older claim
    arriving while the node runs (the slow-discovery case) makes it exit with the one-line
    refusal, status 2 (before: never looked at again once running).
    """
    domain = pick_domain_id()
    client = RosClient(domain)
    namesake = rclpy.create_node('bogie_sim', context=client.context)
    try:
        with NodeProcess(domain) as node:
            client.wait_for(lambda: client.node.get_node_names().count('bogie_sim') >= 2
                            or not node.alive(), timeout=NODE_START_TIMEOUT,
                            what='the node beside its claimless namesake in the graph')
            client.wait_for(lambda: RUNNING in node.output() or not node.alive(),
                            timeout=NODE_START_TIMEOUT, what='the node running')
            assert node.alive(), node.output()
            claims = namesake.create_publisher(String, INSTANCE_TOPIC, CLAIM_QOS)
            client.wait_for(lambda: claims.get_subscription_count() >= 1, timeout=60.0,
                            what="the node's claim reader")
            younger = Claim('f' * 16, time.time_ns(), 1, 'test')   # after the node's start
            claims.publish(String(data=younger.to_json()))
            client.wait_for(lambda: 'a namesake started after this node' in node.output()
                            or not node.alive(), timeout=60.0, what='the younger one logged')
            assert node.alive(), node.output()
            older = Claim('0' * 16, time.time_ns() - 3600 * 10**9, 2, 'test')  # an hour ago
            claims.publish(String(data=older.to_json()))
            status = wait_process_exit(node, timeout=60.0)
            lines = _refusal(node)
            assert status == 2, node.output()
            assert len(lines) == 1 and 'already running' in lines[0], node.output()
            assert 'pid 2 on host test' in lines[0], lines[0]
    finally:
        namesake.destroy_node()
        client.close()


@pytest.mark.ros
def test_two_namesakes_started_together_leave_exactly_one_running():
    """Started at the same moment, one refuses itself (one line, status 2), the other runs on.

    Before: both waited for discovery, each saw the other and both were refused.
    """
    domain = pick_domain_id()
    client = RosClient(domain)
    speeds = client.record(Float64, '/wheelset_0/speed')
    try:
        with NodeProcess(domain) as a, NodeProcess(domain) as b:
            client.wait_for(lambda: not a.alive() or not b.alive(),
                            timeout=NODE_START_TIMEOUT + 60.0, what='one of the two refused')
            loser, survivor = (a, b) if not a.alive() else (b, a)
            status = wait_process_exit(loser, timeout=10.0)
            assert status == 2, loser.output()
            lines = _refusal(loser)
            assert len(lines) == 1 and 'already running' in lines[0], loser.output()
            # the survivor publishes on after the other's exit
            client.wait_for(lambda: RUNNING in survivor.output() or not survivor.alive(),
                            timeout=NODE_START_TIMEOUT, what='the survivor running')
            seen = len(speeds)
            client.wait_for(lambda: len(speeds) >= seen + 20 or not survivor.alive(),
                            timeout=60.0, what="the survivor's state messages")
            assert survivor.alive(), survivor.output()
            assert not _refusal(survivor), survivor.output()
    finally:
        client.close()
