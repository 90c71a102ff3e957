"""The four-axle vehicle through the node.

``bogie_<j>/odom`` and ``car_body/odom`` (DESIGN.md "Second stage"), next to the four wheelsets'
topics.
"""
from nav_msgs.msg import Odometry
import pytest
from ros_harness import CONFIG, RELIABLE_QOS, NodeProcess, RosClient, pick_domain_id
from std_srvs.srv import Trigger

from bogie_sim_ros.physics.params import load_params_file

pytestmark = pytest.mark.ros

PARAMS = CONFIG / 'four_axle_vehicle.yaml'
BODIES = ['bogie_0', 'bogie_1', 'car_body']


def test_four_axle_vehicle_publishes_bogie_and_car_body_odometry():
    domain = pick_domain_id()
    spacing = load_params_file(str(PARAMS)).get('bogie_spacing', 19.0)
    with NodeProcess(domain, ['--paused'], ['--params-file', str(PARAMS)]) as node:
        client = RosClient(domain)
        try:
            rec = {b: client.record(Odometry, f'/{b}/odom', RELIABLE_QOS) for b in BODIES}
            wheelsets = client.record(Odometry, '/wheelset_3/odom', RELIABLE_QOS)
            try:
                # (the topics exist as soon as this client subscribes: wait for the node's
                # publishers; a first start builds this vehicle's contact table, 0.46 m wheels)
                client.wait_for(lambda: all(client.node.count_publishers(f'/{t}/odom')
                                            for t in [*BODIES, 'wheelset_3']),
                                timeout=600.0, what='the node\'s publishers')
                client.wait_for(lambda: client.node.count_subscribers('/wheelset_0/brake_torque'),
                                what='the node\'s services and subscriptions')
            except AssertionError:
                print(node.output())
                raise
            assert client.call(Trigger, '/step').success
            client.wait_for(lambda: all(rec.values()) and wheelsets, what='a stepped state')
            odom = {b: rec[b][-1][1] for b in BODIES}
            for b, msg in odom.items():
                assert msg.child_frame_id == b and msg.header.frame_id == 'track'
            x = {b: odom[b].pose.pose.position.x for b in BODIES}
            # bogie centres bogie_spacing apart (config/four_axle_vehicle.yaml), the car body
            # midway, bogie 0 leading; 1 mm covers the suspension's static settling along x
            assert x['bogie_0'] - x['bogie_1'] == pytest.approx(spacing, abs=1e-3)
            assert x['car_body'] == pytest.approx(0.5 * (x['bogie_0'] + x['bogie_1']), abs=1e-3)
            # all bodies move at the initial speed (30 m/s in that file) after one period
            for b in BODIES:
                assert odom[b].twist.twist.linear.x == pytest.approx(30.0, rel=1e-3), b
        finally:
            client.close()
