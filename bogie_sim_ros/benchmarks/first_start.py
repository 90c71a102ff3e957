"""First-start figures (``--cold``), each from truly empty caches, with what the console said.

Each run gets its own empty ``XDG_CACHE_HOME`` (no contact or model table, no compiled kernels),
as on a machine where the package was just installed; the tables and kernels shipped with the
package are the only ones there are:

* ``node_first_message_cold_s``: the node, launch to its first state message, on an empty
  cache (an install that skipped the preparation; target 30 s);
* ``install_prepare_s``: ``bogie_sim_node --prepare`` on another empty cache, what ``make
  install`` runs after the pip install (the default model table, the compiled kernels), launch
  to exit; with its CPU time and its peak resident set (``install_prepare_peak_rss_mb``, the
  largest of its processes, target 400 MB);
* ``node_first_message_prepared_s``: then the node on that cache, launch to its first message;
* ``make_run_first_message_s``: the two together, what ``make run`` costs after the pip install
  (target 30 s);
* ``first_use_added_s_<file>``: on that prepared cache, ``Simulation.from_params_file`` of a
  shipped parameter file of another profile set and a few steps, in a fresh process, minus the
  same again (warm): what that file's first use adds (target 15 s);
* ``install_prepare_compile_s``: the preparation on another empty cache with the shipped
  kernels disabled (``BOGIE_SIM_SHIPPED_KERNELS=0``): the full compile, what a start costs
  where they do not serve (edited sources, another numba, a CPU without x86-64-v3).

For the node runs, ``<name>_longest_silence_s`` is the longest time the console stayed silent
(between the launch, each line the process printed and the end), with the line before it in
the details: every step that takes more than a second should say what it does. The load
average before each run is reported beside it (the wall times depend on it; the CPU times
less).
"""
import itertools
import os
import random
import subprocess
import sys
import tempfile
import threading
import time

from ..physics.shipped_kernels import DISABLE_ENV
from .common import REPO, config_path, load_average
from .ros_figures import _NodeClient, _stop_node, _vm_hwm_mb

__all__ = ['bench_first_start']


class _Console:
    """The lines a process prints (stdout and stderr), each with its arrival time."""

    def __init__(self, proc, t_launch):
        self.t_launch = t_launch
        self.lines = []             # (perf_counter time, line)
        self._thread = threading.Thread(target=self._read, args=(proc.stdout,), daemon=True)
        self._thread.start()

    def _read(self, stream):
        for line in stream:
            self.lines.append((time.perf_counter(), line.rstrip('\n')))

    def join(self, timeout=10.0):
        self._thread.join(timeout)

    def longest_silence(self, t_end):
        """(seconds, the line printed before the silence) over launch..t_end."""
        times = [(self.t_launch, '<launch>')] + [x for x in self.lines if x[0] <= t_end]
        times.append((t_end, '<end>'))
        gap, before = max(((b[0] - a[0], a[1]) for a, b in itertools.pairwise(times)),
                          key=lambda g: g[0])
        return gap, before

    def text(self):
        return '\n'.join(f'{t - self.t_launch:7.2f} s  {line}' for t, line in self.lines)


def _env(cache, domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), XDG_CACHE_HOME=cache,
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1',
               RCUTILS_COLORIZED_OUTPUT='0')
    for name in ('ROS_LOCALHOST_ONLY', 'BOGIE_SIM_NUMBA_CACHE_DIR', 'NUMBA_CACHE_DIR'):
        env.pop(name, None)
    return env


def _node_command(params, *own_args):
    cmd = [sys.executable, '-m', 'bogie_sim_ros', *own_args, '--ros-args']
    for p in params:
        cmd += ['-p', p]
    return cmd


def _report_console(rep, name, console, t_end):
    gap, before = console.longest_silence(t_end)
    rep.add(f'{name}_longest_silence_s', gap, 's')
    rep.detail(f'{name}_silence_after', before)
    rep.detail(f'{name}_log', console.text()[-4000:])


def _wait_rusage(proc, timeout):
    """Wait for ``proc``; return (exit status, CPU s, peak RSS MB).

    ``os.wait4``: the usage of the process and of the children it reaped (a compile worker),
    the peak RSS that of the largest of them.
    """
    timer = threading.Timer(timeout, proc.kill)
    timer.start()
    try:
        _pid, status, usage = os.wait4(proc.pid, 0)
    finally:
        timer.cancel()
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0


def _prepare(rep, cache, domain, params, name='install_prepare', **env):
    """Run the install's preparation step; ``<name>_s`` and its CPU and memory.

    ``env``: more environment variables (the shipped kernels disabled, for instance).
    """
    rep.add(f'load_average_1min_before_{name}', load_average())
    t_launch = time.perf_counter()
    proc = subprocess.Popen(_node_command(params, '--prepare'), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True,
                            env=dict(_env(cache, domain), **env), cwd=str(REPO))
    console = _Console(proc, t_launch)
    status, cpu, rss = _wait_rusage(proc, 1800)
    t_end = time.perf_counter()
    console.join()
    if status != 0:
        raise RuntimeError(f'bogie_sim_node --prepare failed (status {status}):\n'
                           f'{console.text()[-2000:]}')
    rep.add(f'{name}_s', t_end - t_launch, 's')
    rep.add(f'{name}_cpu_s', cpu, 's')
    rep.add(f'{name}_peak_rss_mb', rss, 'MB',
            target=('<=', 400.0) if name == 'install_prepare' else None)
    _report_console(rep, name, console, t_end)
    return t_end - t_launch


_FIRST_USE = ('import time; t0 = time.perf_counter()\n'
              'from bogie_sim_ros.physics import Simulation\n'
              'sim = Simulation.from_params_file({path!r})\n'
              'sim.step(); sim.advance(10 * sim.dt)\n'
              'print(time.perf_counter() - t0)\n')


def _first_use(rep, cache, name):
    """``first_use_added_s_<name>``: a parameter file's first use on the prepared cache."""
    code = _FIRST_USE.format(path=str(config_path(f'{name}.yaml')))
    times = []
    for _ in range(2):       # first use, then warm
        out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                             env=_env(cache, 0), cwd=str(REPO), check=True, timeout=1800)
        times.append(float(out.stdout.strip().splitlines()[-1]))
    rep.add(f'first_use_s_{name}', times[0], 's')
    rep.add(f'first_use_added_s_{name}', times[0] - times[1], 's', target=('<=', 15.0))


def _first_message(rep, kind, cache, domain, params, target=None):
    """Launch the node on ``cache``; ``node_first_message_<kind>_s``: launch to first message."""
    name = f'node_first_message_{kind}'
    rep.add(f'load_average_1min_before_{name}', load_average())
    t_launch = time.perf_counter()
    proc = subprocess.Popen(_node_command(params), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=_env(cache, domain),
                            cwd=str(REPO))
    console = _Console(proc, t_launch)
    client = None
    try:
        client = _NodeClient(domain)
        if not client.wait_for(lambda: len(client.omega) > 0, 600.0):
            raise RuntimeError(f'no message from the node within 600 s ({name}):\n'
                               f'{console.text()[-2000:]}')
        t_end = time.perf_counter()
        rep.add(f'{name}_s', t_end - t_launch, 's', target=target)
        rep.add(f'node_peak_rss_mb_{kind}', _vm_hwm_mb(proc.pid), 'MB')
    finally:
        if client is not None:
            client.close()
        _stop_node(proc)
        console.join()
    _report_console(rep, name, console, t_end)
    return t_end - t_launch


def bench_first_start(rep, params=()):
    """Measure the first-start figures (module docstring), each on an empty cache."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'   # the observing client's
    domain = random.randint(201, 230)
    with tempfile.TemporaryDirectory(prefix='bogie_bench_cache_') as cache:
        _first_message(rep, 'cold', cache, domain, params, target=('<=', 30.0))
    with tempfile.TemporaryDirectory(prefix='bogie_bench_cache_') as cache:
        prepare = _prepare(rep, cache, domain, params)
        node = _first_message(rep, 'prepared', cache, domain, params)
        rep.add('make_run_first_message_s', prepare + node, 's', target=('<=', 30.0))
        if not params:
            # one parameter file of each profile set besides the default one
            for name in ('paper_fig11', 'four_axle_vehicle'):
                _first_use(rep, cache, name)
    with tempfile.TemporaryDirectory(prefix='bogie_bench_cache_') as cache:
        # where the shipped kernels do not serve (edited sources, another numba, a CPU
        # without x86-64-v3): the compile they spare
        _prepare(rep, cache, domain, params, 'install_prepare_compile', **{DISABLE_ENV: '0'})
