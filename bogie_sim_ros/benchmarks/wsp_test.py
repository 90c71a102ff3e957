"""WSP test throughput: ``wsp_test_runs_per_minute`` (see doc/wsp_test.md)."""
import sys

from .common import config_path

__all__ = ['bench_wsp_test', 'bench_wsp_test_dask']

TARGET_RUNS_PER_MINUTE = 40.0
SCENARIO = 'wsp_low_adhesion.yaml'


def bench_wsp_test(rep, quick):
    """Measure the wsp-test throughput: runs per minute of wall time on all cores.

    Stops of ``config/wsp_low_adhesion.yaml`` (the four-axle vehicle's 25 m/s stop on mu 0.05
    with the example WSP), two per core (one with ``--quick``); process start-up included, the
    reference stop not.
    """
    from ..wsp.campaign import default_jobs, runs_per_minute

    jobs = default_jobs()
    res = runs_per_minute(str(config_path(SCENARIO)), runs=jobs if quick else 2 * jobs,
                          jobs=jobs)
    rep.detail('wsp_test_runs', res['runs'])
    rep.detail('wsp_test_jobs', res['jobs'])
    rep.detail('wsp_test_wall_s', res['wall_time'])
    rep.add('wsp_test_runs_per_minute', res['runs_per_minute'], 'runs/min',
            target=('>=', TARGET_RUNS_PER_MINUTE))


def bench_wsp_test_dask(rep, quick, workers=(1, 2)):
    """``wsp_test_runs_per_minute_dask_<k>``: the same stops on a Dask LocalCluster of k workers.

    One single-threaded worker process per core given; two runs per worker (one with
    ``--quick``). The workers start with the preload ``bogie_sim_ros.wsp.dask_preload``, as a
    campaign's cluster does (``dask worker --preload``), so they load the kernels while the
    cluster starts, as :func:`bench_wsp_test`'s workers are forked with them loaded: the
    figure is the campaign's throughput, the cluster's start not included. The same without
    the preload (each worker's imports and kernel load in its first run) is the detail
    ``wsp_test_runs_per_minute_dask_<k>_no_preload``. The target applies to the two-worker
    figure (the machine's two cores).
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        print('bench: wsp_test_runs_per_minute_dask: dask.distributed is not installed',
              file=sys.stderr)
        return
    from ..wsp.campaign import runs_per_minute

    for k in workers:
        runs = k if quick else 2 * k
        for preload in (['bogie_sim_ros.wsp.dask_preload'], []):
            with LocalCluster(n_workers=k, threads_per_worker=1, processes=True,
                              dashboard_address=None, preload=preload) as cluster, \
                    Client(cluster) as client:
                res = runs_per_minute(str(config_path(SCENARIO)), runs=runs, jobs=k,
                                      client=client)
            if preload:
                rep.detail(f'wsp_test_dask_{k}_wall_s', res['wall_time'])
                rep.add(f'wsp_test_runs_per_minute_dask_{k}', res['runs_per_minute'],
                        'runs/min', target=('>=', TARGET_RUNS_PER_MINUTE) if k == 2 else None)
            else:
                rep.detail(f'wsp_test_runs_per_minute_dask_{k}_no_preload',
                           res['runs_per_minute'])
