"""A command publisher for the benchmark and the ROS tests, run as its own process.

``python -m bogie_sim_ros.benchmarks.flood TOPIC RATE DURATION VALUE [VALUE ...]`` publishes
std_msgs/Float64 on TOPIC at RATE messages/s (bursts every 10 ms, cycling through the values)
for DURATION s of wall time (0 = until killed) after waiting (at most 20 s) for a subscriber,
then prints ``sent N in S s``. Used as a command flood and as a controller that is killed and
started again.
"""
import sys
import time


def main(argv=None) -> int:
    """Publish the flood of the module notes; ``argv``: TOPIC RATE DURATION VALUE [VALUE ...]."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from std_msgs.msg import Float64

    argv = sys.argv[1:] if argv is None else argv
    topic, rate, duration = argv[0], float(argv[1]), float(argv[2])
    values = [Float64(data=float(v)) for v in argv[3:]] or [Float64(data=0.0)]
    rclpy.init()
    node = rclpy.create_node('bench_flood')
    pub = node.create_publisher(Float64, topic, 10)
    sent = 0
    try:
        deadline = time.monotonic() + 20.0
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        burst = max(1, round(rate * 0.01))
        start = time.monotonic()
        k = 0
        while duration <= 0.0 or time.monotonic() - start < duration:
            for _ in range(burst):
                pub.publish(values[sent % len(values)])
                sent += 1
            k += 1
            pause = start + k * 0.01 - time.monotonic()
            if pause > 0.0:
                time.sleep(pause)
        print(f'sent {sent} in {time.monotonic() - start:.3f} s', flush=True)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
