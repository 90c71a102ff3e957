"""Offline figures (no ROS).

Start-up, real-time factor of whole runs, step, contact solve and table look-up costs.
"""
import gc
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from ..physics.shipped_kernels import DISABLE_ENV
from .common import REPO, config_path, percentile

__all__ = ['bench_cold_startup', 'bench_contact', 'bench_rtf', 'bench_startup', 'bench_steps']


def bench_startup(rep):
    """Import, table load, kernel compile (or numba cache load) and the first steps."""
    t0 = time.perf_counter()
    from ..physics import Simulation
    sim = Simulation.from_params_file(config_path('paper_fig07.yaml'))
    sim.step()               # Python-called kernel
    sim.advance(10 * sim.dt)  # compiled loop
    rep.add('startup_s', time.perf_counter() - t0, 's')
    rep.detail('integrator', sim.params['integrator'])
    from ..physics._jit import JIT_ENABLED
    rep.detail('jit', bool(JIT_ENABLED))
    rep.add('integrator', sim.params['integrator'])
    return Simulation


def bench_cold_startup(rep):
    """Start-up with an empty numba cache (a fresh install): compile everything."""
    code = ('import time; t0 = time.perf_counter()\n'
            'from bogie_sim_ros.physics import Simulation\n'
            f'sim = Simulation.from_params_file({str(config_path("paper_fig07.yaml"))!r})\n'
            'sim.step(); sim.advance(10 * sim.dt)\n'
            'print(time.perf_counter() - t0)\n')
    with tempfile.TemporaryDirectory(prefix='bogie_bench_numba_') as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d, **{DISABLE_ENV: '0'})   # not the shipped
        res = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                             text=True, check=False, cwd=str(REPO))
    if res.returncode == 0:
        rep.add('startup_cold_s', float(res.stdout.strip().splitlines()[-1]), 's')
    else:
        print(f'bench: cold start-up failed: {res.stderr.strip()[-300:]}', file=sys.stderr)


def _timed_advance(sim, duration):
    """Advance ``sim`` by ``duration`` s; return (wall s, CPU s of this thread).

    The CPU figure is what the code costs, less sensitive to other processes on a shared
    machine (the wall figure is the one the targets refer to).
    """
    gc.collect()
    c0 = time.thread_time()
    t0 = time.perf_counter()
    sim.advance(duration)
    return time.perf_counter() - t0, time.thread_time() - c0


def bench_rtf(rep, Simulation, name, config, repeats):
    """Real-time factor of the offline run of a whole scenario (after a warm-up run)."""
    path = config_path(config)
    warm = Simulation.from_params_file(path)
    warm.advance(0.05)
    duration = Simulation.from_params_file(path).params['duration']
    ratios = []
    cpu_ratios = []
    for _ in range(repeats):
        wall, cpu = _timed_advance(Simulation.from_params_file(path), duration)
        ratios.append(duration / wall)
        cpu_ratios.append(duration / cpu)
    rep.detail(f'{name}_rtf_runs', ratios)
    rep.detail(f'{name}_duration_s', duration)
    rep.add(f'{name}_rtf', float(np.median(ratios)), 'x')
    rep.add(f'{name}_rtf_cpu', float(np.median(cpu_ratios)), 'x')


def _step_samples(Simulation, config, n):
    sim = Simulation.from_params_file(config_path(config))
    for _ in range(200):  # warm-up (also the Python-called kernel's dispatch)
        sim.step()
    samples = np.empty(n)
    clock = time.perf_counter_ns
    step = sim.step
    gc.collect()
    for k in range(n):
        t0 = clock()
        step()
        samples[k] = clock() - t0
    return samples * 1e-3  # us


def bench_steps(rep, Simulation, quick):
    """Measure one ``Simulation.step()`` call: mean, median, 99th percentile and max, us."""
    s1 = _step_samples(Simulation, 'paper_fig07.yaml', 5000 if quick else 20000)
    rep.add('single_wheelset_step_us_mean', float(s1.mean()), 'us')
    rep.add('single_wheelset_step_us_p50', percentile(s1, 50), 'us')
    rep.add('single_wheelset_step_us_p99', percentile(s1, 99), 'us')
    rep.add('single_wheelset_step_us_max', float(s1.max()), 'us')
    s2 = _step_samples(Simulation, 'paper_fig14.yaml', 4000 if quick else 12000)
    rep.add('two_wheelset_step_us_mean', float(s2.mean()), 'us')
    rep.add('two_wheelset_step_us_p99', percentile(s2, 99), 'us', target=('<=', 60.0))
    rep.add('two_wheelset_step_us_max', float(s2.max()), 'us')


def bench_four_axle(rep, Simulation, quick):
    """``four_axle_rtf``: the four-axle vehicle at 1 kHz offline, with its per-step percentiles.

    Braking at 5 kN m per axle from 30 m/s (config/four_axle_vehicle.yaml), the median of
    three runs (one with ``quick``) as for the other real-time factors; the median and 99th
    percentile of Simulation.step.
    """
    path = config_path('four_axle_vehicle.yaml')
    warm = Simulation.from_params_file(path)
    warm.advance(0.05)
    duration = 5.0 if quick else 20.0
    ratios, cpu_ratios = [], []
    for _ in range(1 if quick else 3):
        sim = Simulation.from_params_file(path)
        for i in range(sim.num_wheelsets):
            sim.set_brake_torque(i, 5000.0)
        wall, cpu = _timed_advance(sim, duration)
        ratios.append(duration / wall)
        cpu_ratios.append(duration / cpu)
    rep.detail('four_axle_rtf_runs', ratios)
    rep.add('four_axle_rtf', float(np.median(ratios)), 'x', target=('>=', 30.0))
    rep.add('four_axle_rtf_cpu', float(np.median(cpu_ratios)), 'x')
    samples = _step_samples(Simulation, 'four_axle_vehicle.yaml', 2000 if quick else 8000)
    rep.add('four_axle_step_us_p50', percentile(samples, 50), 'us', target=('<=', 33.0))
    rep.add('four_axle_step_us_p99', percentile(samples, 99), 'us')


def _table_loop_kernel():
    from ..physics import model as mdl
    from ..physics._jit import njit

    @njit
    def table_loop(n, meta, data, vals, dz, dphi):
        """``n`` look-ups over a sweep of lateral displacement and yaw, inside compiled code."""
        acc = 0.0
        for k in range(n):
            y = 8e-3 * ((k % 1001) / 500.0 - 1.0)
            psi = 2e-3 * ((k % 7) - 3) / 3.0
            mdl.table_interp(meta, data, y, psi, vals, dz, dphi)
            acc += vals[0] + dz[0]
        return acc

    return table_loop


def bench_contact(rep, Simulation, quick):
    """Measure the cost of one direct contact solve and of one table look-up, us."""
    from ..physics import model as mdl
    from ..physics._jit import JIT_ENABLED
    from ..physics.model_table import N_MODEL_FIELDS
    sim = Simulation.from_params_file(config_path('paper_fig07.yaml'))
    geom = sim.model.geometry
    out = np.empty(geom.solve_raw(0.0, 0.0)[1].shape)
    ys = np.linspace(-8e-3, 8e-3, 41 if quick else 161)
    for y in ys[:3]:
        geom.solve_raw(y, 0.0, out)
    t0 = time.perf_counter()
    for y in ys:
        geom.solve_raw(y, 0.0, out)
    rep.add('contact_solve_us', (time.perf_counter() - t0) / len(ys) * 1e6, 'us')

    meta, data = sim.model.table_meta, sim.model.table_data
    vals = np.empty(N_MODEL_FIELDS)
    dz = np.empty(5)
    dphi = np.empty(5)
    loop = _table_loop_kernel()
    loop(10, meta, data, vals, dz, dphi)  # compile (or load from the numba cache)
    n = (50_000 if quick else 200_000) if JIT_ENABLED else 2000
    t0 = time.perf_counter()
    loop(n, meta, data, vals, dz, dphi)
    rep.add('contact_table_us', (time.perf_counter() - t0) / n * 1e6, 'us')

    n = (5000 if quick else 20000) if JIT_ENABLED else 2000
    interp = mdl.table_interp
    yv = [float(v) for v in np.linspace(-8e-3, 8e-3, n)]
    t0 = time.perf_counter()
    for y in yv:
        interp(meta, data, y, 0.0, vals, dz, dphi)
    rep.add('contact_table_python_call_us', (time.perf_counter() - t0) / n * 1e6, 'us')
