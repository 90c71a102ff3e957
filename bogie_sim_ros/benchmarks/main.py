"""``python -m bogie_sim_ros.benchmarks [--quick] [--no-node] [--cold] [--json FILE]``.

Performance figures of the simulator, one per line as ``name: value unit`` (the machine's core
count first). What each figure means, how it is measured and the targets: doc/benchmarks.md.
This is a measurement, not a test: nothing here asserts a timing.

Parts (in this order), one module each:

* :mod:`.offline`: start-up, real-time factor of ``Simulation.advance`` (compiled loop) for
  three paper scenarios, cost of one ``Simulation.step()`` call (what the node does), contact
  solve and table look-up costs;
* :mod:`.baseline`: the single-wheelset case with ``scipy.integrate.solve_ivp`` (RK45) at the
  same accuracy, as the wall-time ratio baseline / ours;
* :mod:`.wsp_test`: throughput of ``bogie_sim wsp-test`` stops on all cores and on a Dask
  ``LocalCluster`` of one and two workers;
* :mod:`.first_stage` (``--first-stage TREE``): whole-process ``bogie_sim run`` of each paper
  case side by side with an older tree, as the speed-up over it;
* :mod:`.ros_figures` (skipped with ``--quick`` or ``--no-node``): the ROS node in a
  subprocess at real_time_factor 1.0, observed from this process: publish jitter, overruns,
  command latency, peak memory;
* :mod:`.first_start` (``--cold``): the node's first message from empty caches, with and
  without the install's preparation step, and the first use of other profile sets.
"""
import argparse
import os

from .baseline import bench_baseline
from .common import Report, load_average, reference_loop
from .first_stage import bench_first_stage
from .first_start import bench_first_start
from .offline import (
    bench_cold_startup,
    bench_contact,
    bench_four_axle,
    bench_rtf,
    bench_startup,
    bench_steps,
)
from .ros_figures import bench_node
from .wsp_test import bench_wsp_test, bench_wsp_test_dask

__all__ = ['build_parser', 'main']


def build_parser():
    """Return the argument parser of ``python -m bogie_sim_ros.benchmarks``."""
    p = argparse.ArgumentParser(prog='python -m bogie_sim_ros.benchmarks',
                                description='Performance figures (doc/benchmarks.md).')
    p.add_argument('--quick', action='store_true',
                   help='shorter runs, no node part (about 15 s)')
    p.add_argument('--no-node', action='store_true', help='skip the ROS node part')
    p.add_argument('--node-only', action='store_true',
                   help='only the ROS node part (quiet and loaded runs, command flood)')
    p.add_argument('--no-loaded', action='store_true',
                   help='skip the node run with one other CPU-bound process')
    p.add_argument('--cold', action='store_true',
                   help='also measure the first start from empty caches: the node without '
                        'and after the install\'s preparation, other profile sets\' first use '
                        '(several minutes)')
    p.add_argument('--node-duration', type=float, default=30.0, help=argparse.SUPPRESS)
    p.add_argument('--node-prefix', default='', metavar='CMD',
                   help='run the node under CMD, e.g. "chrt -f 10" or "taskset -c 1"')
    p.add_argument('--node-param', action='append', default=[], metavar='NAME:=VALUE',
                   help='a parameter of the node runs (repeatable)')
    p.add_argument('--node-params-file', metavar='FILE',
                   help='a parameter file of the node runs, e.g. config/four_axle_vehicle.yaml '
                        '(the benchmark\'s own rates and real_time_factor 1 stay)')
    p.add_argument('--first-stage', metavar='TREE',
                   default=os.environ.get('BOGIE_SIM_FIRST_STAGE'),
                   help='also run the paper cases side by side with the older tree TREE '
                        '(a checkout; default: $BOGIE_SIM_FIRST_STAGE), see first_stage.py')
    p.add_argument('--json', metavar='FILE', help='also write the figures to FILE (JSON)')
    return p


def main(argv=None):
    """Measure and print the figures of the parts the options select."""
    args = build_parser().parse_args(argv)
    rep = Report()
    cores = len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else os.cpu_count()
    rep.add('cores', cores)
    rep.add('load_average_1min', load_average())
    rep.add('reference_loop_s', reference_loop(), 's')
    if not args.node_only:
        Simulation = bench_startup(rep)
        if args.cold:
            bench_cold_startup(rep)
        repeats = 1 if args.quick else 3
        bench_rtf(rep, Simulation, 'single_wheelset', 'paper_fig07.yaml', repeats)
        bench_rtf(rep, Simulation, 'braking', 'paper_fig09.yaml', repeats)
        bench_rtf(rep, Simulation, 'two_wheelset', 'paper_fig14.yaml', repeats)
        bench_steps(rep, Simulation, args.quick)
        bench_four_axle(rep, Simulation, args.quick)
        bench_contact(rep, Simulation, args.quick)
        bench_baseline(rep, Simulation, args.quick)
        bench_wsp_test(rep, args.quick)
        bench_wsp_test_dask(rep, args.quick)
        if args.first_stage:
            bench_first_stage(rep, args.first_stage, repeats=1 if args.quick else 3)
    if args.node_only or not (args.quick or args.no_node):
        prefix = tuple(args.node_prefix.split())
        params = tuple(args.node_param)
        if args.cold:
            bench_first_start(rep, params)
        bench_node(rep, args.node_duration, prefix, flood=True, params=params,
                   params_file=args.node_params_file)
        if not args.no_loaded:
            bench_node(rep, args.node_duration, prefix, loaded=True, params=params,
                       params_file=args.node_params_file)
    rep.add('reference_loop_s_after', reference_loop(), 's')
    if args.json:
        rep.write_json(args.json)
    return 0
