"""ROS figures: the node in a subprocess at real_time_factor 1.0, observed from this process.

Publish jitter, overruns, command latency, memory, first message.
"""
import contextlib
import math
import os
import random
import re
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

from .common import REPO, load_average, percentile

__all__ = ['bench_node']

# the brake-torque step of the latency probe and its detector (see doc/benchmarks.md)
PROBE_TORQUE = 5000.0       # N m: no skid at 25 m/s, about 5 m/s of speed lost in 30 s
PROBE_ON = 0.1              # s wall the brake is held
PROBE_OFF = 0.4             # s wall released between probes (plus 0-10 ms random)
PROBE_THRESHOLD = 0.006     # rad/s: third difference of omega that counts as the effect

class _NodeClient:
    """The observing and commanding side, in this process (own context, own executor)."""

    def __init__(self, domain_id):
        from diagnostic_msgs.msg import DiagnosticArray
        from nav_msgs.msg import Odometry
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Float64

        self.Float64 = Float64
        # The observer must not be the bottleneck: its DDS threads (they take the receive time
        # stamps) inherit the scheduling of the thread creating them, so they are created
        # under SCHED_FIFO when permitted. Its spin thread (the Python callbacks) is not: at
        # SCHED_FIFO 20, above the node's physics thread (10), the callback of one message
        # can preempt the node while it sends the next when there are few cores, and the
        # figure would be the observer's (doc/benchmarks.md, "Node part").
        self.scheduling = 'normal'
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(20))
            self.scheduling = 'DDS threads SCHED_FIFO 20, callbacks normal'
        except (AttributeError, OSError):
            pass
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('bogie_bench_client', context=self.context)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        self.lock = threading.Lock()
        self.odom = []    # (received ns, source ns, stamp ns), system clock
        self.omega = []   # (received ns, omega)
        self.diag = []    # (received ns, {key: value}) of the simulator status
        self.record = False
        self.node.create_subscription(Odometry, 'wheelset_0/odom', self._on_odom, qos)
        self.node.create_subscription(Float64, 'wheelset_0/angular_velocity', self._on_omega,
                                      qos)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, qos)
        self.brake = self.node.create_publisher(Float64, 'wheelset_0/brake_torque', qos)
        if self.scheduling != 'normal':
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        try:
            self.executor.spin()
        except Exception:  # noqa: BLE001 - shutdown of the context ends the spin
            pass

    @staticmethod
    def _recv_ns(info):
        if info is not None:
            t = info.get('received_timestamp', 0) if isinstance(info, dict) else 0
            if t:
                return int(t), int(info.get('source_timestamp', 0) or t)
        t = time.time_ns()
        return t, t

    def _on_odom(self, msg, info):
        recv, src = self._recv_ns(info)
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        with self.lock:
            if self.record:
                self.odom.append((recv, src, stamp))

    def _on_omega(self, msg, info):
        recv, _ = self._recv_ns(info)
        with self.lock:
            self.omega.append((recv, msg.data))

    def _on_diag(self, msg, info):
        recv, _ = self._recv_ns(info)
        for status in msg.status:
            if status.name.endswith(': simulator'):
                with self.lock:
                    self.diag.append((recv, {kv.key: kv.value for kv in status.values}))

    def publish_brake(self, torque):
        t = time.time_ns()
        self.brake.publish(self.Float64(data=float(torque)))
        return t

    def wait_for(self, predicate, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self.lock:
                if predicate():
                    return True
            time.sleep(0.02)
        return False

    def close(self):
        import rclpy
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            rclpy.try_shutdown(context=self.context)
        self.thread.join(timeout=2.0)


def _proc_status_mb(pid, key: str) -> float:
    """Return a memory figure of /proc/PID/status, MB; NaN if the process is gone.

    ``key`` is ``VmRSS`` or ``VmHWM`` (kB there).
    """
    try:
        with open(f'/proc/{pid}/status', encoding='ascii') as f:
            for line in f:
                if line.startswith(f'{key}:'):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float('nan')


def _vm_hwm_mb(pid) -> float:
    """Peak resident set size (VmHWM), MB."""
    return _proc_status_mb(pid, 'VmHWM')


def _cpu_seconds(pid):
    """Return utime + stime of a process, s (from /proc/PID/stat)."""
    try:
        with open(f'/proc/{pid}/stat', encoding='ascii') as f:
            fields = f.read().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    except (OSError, ValueError, IndexError):
        return float('nan')


def _latency(omega, t_pub, threshold):
    """Return the latency of the brake command published at ``t_pub``; None if none in 100 ms.

    The receive time of the first omega message after ``t_pub`` whose third difference is
    below ``-threshold`` (the brake's deceleration), minus ``t_pub``.
    """
    before = [w for t, w in omega if t < t_pub][-3:]
    if len(before) < 3:
        return None
    hist = list(before)
    for t, w in omega:
        if t < t_pub:
            continue
        if t > t_pub + 100_000_000:
            return None
        d3 = w - 3.0 * hist[-1] + 3.0 * hist[-2] - hist[-3]
        if d3 < -threshold:
            return (t - t_pub) * 1e-6
        hist.append(w)
    return None


def _rss_mb(pid) -> float:
    """Resident set size now (VmRSS, what ``ps -o rss`` shows), MB."""
    return _proc_status_mb(pid, 'VmRSS')


def _diag_int(diag: dict, key: str) -> int:
    return int(float(diag[key]))


class _CpuLoad:
    """One other CPU-bound process (``python3 -c 'while 1: pass'``) while in the block."""

    def __enter__(self):
        self.proc = subprocess.Popen([sys.executable, '-c', 'while 1: pass'])
        return self

    def __exit__(self, *exc):
        self.proc.kill()
        self.proc.wait()


def _window(client, proc, seconds: float) -> dict:
    """Overruns and resyncs counted by the node over ``seconds`` of wall time."""
    n = len(client.diag)
    client.wait_for(lambda: len(client.diag) > n, 3.0)
    with client.lock:
        d0 = client.diag[-1][1]
    time.sleep(seconds)
    n = len(client.diag)
    client.wait_for(lambda: len(client.diag) > n, 3.0)
    with client.lock:
        d1 = client.diag[-1][1]
    return {k: _diag_int(d1, k) - _diag_int(d0, k) for k in ('overruns', 'resyncs')}


def _stop_node(proc) -> None:
    """SIGINT (the node shuts down cleanly), then kill after 10 s."""
    if proc.poll() is None:
        proc.send_signal(2)
        try:
            proc.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _measure(client, proc, duration: float, t_first: float, rep, suffix: str) -> dict:
    """Observe the running node for ``duration`` s; return the raw observations.

    Odom receive times, omega, the simulator diagnostics before and after, the brake-step
    probes, RSS and CPU (raw, for :func:`_report_node`).
    """
    time.sleep(2.0)  # settle: discovery, first-step compile/cache load, resync
    rep.add(f'load_average_1min_before_node{suffix}', load_average())
    with client.lock:
        diag0 = client.diag[-1][1]
        client.record = True
    cpu0 = _cpu_seconds(proc.pid)
    t_end = time.monotonic() + duration
    rng = random.Random(7)
    probes = []
    rss_warm = float('nan')
    time.sleep(0.2)
    while time.monotonic() < t_end - PROBE_ON - 0.2:
        probes.append(client.publish_brake(PROBE_TORQUE))
        time.sleep(PROBE_ON)
        client.publish_brake(0.0)
        time.sleep(PROBE_OFF + rng.uniform(0.0, 0.01))
        if math.isnan(rss_warm) and time.perf_counter() - t_first >= 10.0:
            rss_warm = _rss_mb(proc.pid)  # as `ps` shows it 10 s after start
    while time.monotonic() < t_end:
        time.sleep(0.05)
    with client.lock:
        client.record = False
    cpu = (_cpu_seconds(proc.pid) - cpu0) / (duration - (t_end - time.monotonic()))
    n_diag = len(client.diag)
    client.wait_for(lambda: len(client.diag) > n_diag, 3.0)
    rss_peak = _vm_hwm_mb(proc.pid)
    with client.lock:
        odom = list(client.odom)
        omega = list(client.omega)
        diag1 = client.diag[-1][1]
    return {'odom': odom, 'omega': omega, 'diag0': diag0, 'diag1': diag1, 'probes': probes,
            'rss_warm': rss_warm, 'rss_peak': rss_peak, 'cpu': cpu,
            'load_after': load_average(), 'scheduling': diag1.get('scheduling', '?'),
            'executor_scheduling': diag1.get('executor_scheduling', '?')}


def _report_node(rep, suffix: str, duration: float, obs: dict) -> None:
    """Report the figures of one :func:`_measure` window.

    Publish jitter and lateness, overruns, command latency, memory and CPU.
    """
    odom, diag0, diag1 = obs['odom'], obs['diag0'], obs['diag1']
    recv = np.array([o[0] for o in odom], dtype=np.int64)
    src = np.array([o[1] for o in odom], dtype=np.int64)
    stamp = np.array([o[2] for o in odom], dtype=np.int64)
    period_ms = 10.0
    jitter = np.abs(np.diff(recv) * 1e-6 - period_ms)
    src_jitter = np.abs(np.diff(src) * 1e-6 - period_ms)
    lateness = (recv - stamp) * 1e-6
    lateness -= lateness.min()
    physics_steps = round(duration * 1000)   # duration: a Python float (argparse): an int
    rep.add(f'publish_messages{suffix}', len(odom))
    rep.detail(f'publish_messages_expected{suffix}', round(duration * 100))
    rep.add(f'publish_jitter_ms_p50{suffix}', percentile(jitter, 50), 'ms')
    rep.add(f'publish_jitter_ms_p99{suffix}', percentile(jitter, 99), 'ms')
    rep.add(f'publish_jitter_ms_max{suffix}', float(jitter.max()), 'ms')
    rep.add(f'publish_source_jitter_ms_p99{suffix}', percentile(src_jitter, 99), 'ms')
    rep.add(f'publish_lateness_ms_p99{suffix}', percentile(lateness, 99), 'ms')
    rep.add(f'publish_lateness_ms_max{suffix}', float(lateness.max()), 'ms')
    over = _diag_int(diag1, 'overruns') - _diag_int(diag0, 'overruns')
    rep.add(f'overruns{suffix}', over)
    rep.add(f'overruns_percent_of_steps{suffix}', 100.0 * over / physics_steps, '%')
    rep.add(f'resyncs{suffix}', _diag_int(diag1, 'resyncs') - _diag_int(diag0, 'resyncs'))
    rep.detail(f'overruns_since_start{suffix}', _diag_int(diag1, 'overruns'))
    rep.detail(f'node_max_lag_s{suffix}', float(diag1['max_lag']))
    rep.add(f'node_achieved_rtf{suffix}', float(diag1['achieved_real_time_factor']), 'x')
    rep.add(f'node_scheduling{suffix}', obs['scheduling'])
    rep.add(f'node_executor_scheduling{suffix}', obs['executor_scheduling'])
    lat = [_latency(obs['omega'], t, PROBE_THRESHOLD) for t in obs['probes']]
    found = [v for v in lat if v is not None]
    rep.add(f'command_probes{suffix}', f'{len(found)}/{len(lat)}')
    if found:
        rep.add(f'command_latency_ms_p50{suffix}', percentile(found, 50), 'ms')
        rep.add(f'command_latency_ms_p99{suffix}', percentile(found, 99), 'ms')
        rep.add(f'command_latency_ms_max{suffix}', float(max(found)), 'ms')
    rep.detail(f'command_latency_ms{suffix}', found)
    rep.add(f'node_rss_mb{suffix}', obs['rss_warm'], 'MB')
    rep.add(f'node_peak_rss_mb{suffix}', obs['rss_peak'], 'MB')
    rep.add(f'node_cpu_percent{suffix}', 100.0 * obs['cpu'], '%')
    rep.add(f'load_average_1min_after_node{suffix}', obs['load_after'])


# the node's log lines that end its construction: "simulation ready after ..." (a start over
# a second), then always the configuration line; rcutils stamps them with the system clock
_READY_LINE = re.compile(r'\[INFO\] \[(\d+\.\d+)\] \[[^]]*\]: (simulation ready after |\S+ '
                         r'\(\d+ wheelset\(s\)\) at )')


_PUBLISHED_LINE = re.compile(r'\[INFO\] \[(\d+\.\d+)\] \[[^]]*\]: running: first state '
                             r'published')


def _report_ready_to_first_message(rep, log_path, first_ns: int) -> None:
    """``node_ready_to_first_message_s``: the node's "ready" line to its "first state published".

    What the node does between its construction and its first message (the namesake check,
    the first publish), both lines stamped by rcutils (system clock). The observer's first
    receive (its DDS receive stamp) goes to the details: it also holds the observer's own
    discovery of the node, which is not the node's doing.
    """
    deadline = time.monotonic() + 10.0
    while True:   # the line may still be on its way from the node's process to the file
        with open(log_path, encoding='utf-8', errors='replace') as f:
            text = f.read()
        ready, published = _READY_LINE.search(text), _PUBLISHED_LINE.search(text)
        if (ready and published) or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    if ready is None or published is None:
        rep.detail('node_ready_to_first_message_s', 'no ready or first-state line in the log')
        return
    t_ready = float(ready.group(1))
    rep.add('node_ready_to_first_message_s', float(published.group(1)) - t_ready, 's',
            target=('<=', 1.0))
    rep.detail('observer_first_message_after_ready_s', first_ns * 1e-9 - t_ready)


def bench_node(rep, duration=30.0, prefix=(), loaded=False, flood=False, params=(),
               params_file=None):
    """Observe the node at real_time_factor 1.0, 100 Hz publish, for ``duration`` s.

    ``loaded``: one other CPU-bound process runs for the whole measurement (figures get the
    suffix ``_loaded``). ``flood``: afterwards, overruns in 5 s of quiet and in 5 s of a
    10 000 commands/s flood (``command_flood_*``). ``params``: extra ``NAME:=VALUE``.
    ``params_file``: a parameter file given before them (the rates set here override it).
    """
    suffix = '_loaded' if loaded else ''
    domain = random.randint(201, 230)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1', RCUTILS_COLORIZED_OUTPUT='0')
    env.pop('ROS_LOCALHOST_ONLY', None)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    cmd = [*prefix, sys.executable, '-m', 'bogie_sim_ros', '--ros-args',
           *(('--params-file', os.path.abspath(params_file)) if params_file else ()),
           '-p', 'real_time_factor:=1.0', '-p', 'publish_rate:=100.0',
           '-p', 'physics_rate:=1000.0']
    for p in params:
        cmd += ['-p', p]
    log = tempfile.NamedTemporaryFile(prefix='bogie_bench_node_', suffix='.log', delete=False)
    t_launch = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env, cwd=str(REPO))
    client = None
    load = _CpuLoad() if loaded else contextlib.nullcontext()
    flood_result = None
    try:
        client = _NodeClient(domain)
        if not client.wait_for(lambda: len(client.omega) > 0 and len(client.diag) > 0, 60.0):
            raise RuntimeError('no messages from the node within 60 s')
        t_first = time.perf_counter()
        rep.add(f'node_first_message_s{suffix}', t_first - t_launch, 's')
        if not suffix:
            with client.lock:
                first_ns = min(client.omega[0][0], client.diag[0][0])
            _report_ready_to_first_message(rep, log.name, first_ns)
        rep.detail(f'observer_scheduling{suffix}', client.scheduling)
        with load:
            obs = _measure(client, proc, duration, t_first, rep, suffix)
        if flood:
            flood_result = _flood(client, proc, env)
        if proc.poll() is not None:
            raise RuntimeError(f'node exited with status {proc.returncode}')
    finally:
        if client is not None:
            client.close()
        _stop_node(proc)
        log.close()

    _report_node(rep, suffix, duration, obs)
    if flood_result is not None:
        quiet, flooded, sent = flood_result
        rep.add('command_flood_quiet_overruns', quiet['overruns'])
        rep.add('command_flood_overruns', flooded['overruns'])
        rep.add('command_flood_resyncs', flooded['resyncs'])
        rep.add('command_flood_sent_per_s', sent / 5.0, '1/s')


def _flood(client, proc, env):
    """Overruns in 5 s without, then 5 s with 10 000 commands/s (half NaN, refused)."""
    quiet = _window(client, proc, 5.0)
    flood = subprocess.Popen(
        [sys.executable, '-m', 'bogie_sim_ros.benchmarks.flood', '/wheelset_0/brake_torque',
         '10000', '5.0', '1000.0', 'nan'], env=env, cwd=str(REPO), stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    try:
        time.sleep(0.3)  # it starts once it sees the node's subscription (already there)
        flooded = _window(client, proc, 4.0)
        out, _ = flood.communicate(timeout=30.0)
    finally:
        if flood.poll() is None:
            flood.kill()
            flood.wait()
    try:
        sent = int(out.split()[1])
    except (IndexError, ValueError):
        sent = 0
    client.publish_brake(0.0)
    return quiet, flooded, sent
