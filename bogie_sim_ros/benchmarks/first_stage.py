"""Whole-process ``bogie_sim run`` of the paper cases, side by side with an older tree.

Run as ``python -m bogie_sim_ros.benchmarks.first_stage --first-stage TREE [--duration S]
[--repeats N]`` (or through ``python -m bogie_sim_ros.benchmarks --first-stage TREE``;
``BOGIE_SIM_FIRST_STAGE=TREE`` is the default of the option). ``TREE`` is a checkout of the
older version (``git worktree add /tmp/first_stage <commit>``) run with this interpreter and
``PYTHONPATH=TREE``; its numba and table caches are its own (keyed by its sources).

Each paper case that both trees ship (``config/paper_fig*.yaml`` of the same name) is run as a
whole process (``bogie_sim run FILE --duration S``: start-up, table and numba cache loads, the
run and its summary), alternating old and new, ``repeats`` times each after one untimed
warm-up run of each (which fills the caches). The figure ``first_stage_speedup_<case>`` is the
median wall time of the old tree over that of this one; the CPU time (user + sys of the child)
ratio is in the details. A measurement, not a test.
"""
import argparse
import os
from pathlib import Path
import resource
import subprocess
import sys
import time

import numpy as np

from .common import REPO, Report, load_average, reference_loop

__all__ = ['bench_first_stage', 'main', 'paper_cases']

TARGET_SPEEDUP = 1.5

# the module whose main() is `bogie_sim`, by the tree's layout (older trees had cli.py)
_CLI_MODULES = (('bogie_sim_ros/cli/bogie_sim.py', 'bogie_sim_ros.cli.bogie_sim'),
                ('bogie_sim_ros/cli.py', 'bogie_sim_ros.cli'))


def _cli_module(tree: Path) -> str:
    for path, module in _CLI_MODULES:
        if (tree / path).exists():
            return module
    raise SystemExit(f'bench: error: {tree} has no bogie_sim command (bogie_sim_ros/cli)')


def paper_cases(old_tree: Path) -> list:
    """Return the names of the paper cases (config/paper_fig*.yaml) both trees ship."""
    new = {p.name for p in (REPO / 'config').glob('paper_fig*.yaml')}
    old = {p.name for p in (old_tree / 'config').glob('paper_fig*.yaml')}
    return sorted(new & old)


def _run(tree: Path, case: str, duration: float) -> tuple:
    """One whole-process run of ``case`` with the tree's code; returns (wall s, CPU s)."""
    code = f'import sys; from {_cli_module(tree)} import main; sys.exit(main())'
    env = dict(os.environ, PYTHONPATH=str(tree))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, '-c', code, 'run', str(tree / 'config' / case),
                          '--duration', repr(duration)], env=env, cwd=str(tree),
                         capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if res.returncode != 0:
        raise SystemExit(f'bench: error: {tree}: bogie_sim run {case} failed: '
                         f'{res.stderr.strip()[-300:]}')
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def bench_first_stage(rep, old_tree, duration=120.0, repeats=3, cases=None):
    """Add ``first_stage_speedup_<case>`` (old wall / new wall, median) for each paper case."""
    old_tree = Path(old_tree).resolve()
    if not (old_tree / 'bogie_sim_ros').is_dir():
        raise SystemExit(f'bench: error: --first-stage {old_tree}: not a bogie_sim_ros tree')
    rep.detail('first_stage_tree', str(old_tree))
    rep.detail('first_stage_duration_s', duration)
    for case in cases or paper_cases(old_tree):
        name = case[:-len('.yaml')]
        for tree in (old_tree, REPO):      # warm-up: fills each tree's caches
            _run(tree, case, 0.1)
        runs = {'old': [], 'new': []}
        for _ in range(repeats):
            runs['old'].append(_run(old_tree, case, duration))
            runs['new'].append(_run(REPO, case, duration))
        old = np.array(runs['old'])
        new = np.array(runs['new'])
        rep.detail(f'first_stage_{name}_runs', {k: [list(r) for r in v] for k, v in runs.items()})
        rep.detail(f'first_stage_{name}_cpu_speedup',
                   float(np.median(old[:, 1]) / np.median(new[:, 1])))
        rep.add(f'first_stage_{name}_wall_s', float(np.median(new[:, 0])), 's')
        rep.add(f'first_stage_speedup_{name}', float(np.median(old[:, 0]) / np.median(new[:, 0])),
                'x', target=('>=', TARGET_SPEEDUP))


def main(argv=None):
    """Print the side-by-side figures; returns the exit status."""
    ap = argparse.ArgumentParser(prog='python -m bogie_sim_ros.benchmarks.first_stage',
                                 description=__doc__.splitlines()[0])
    ap.add_argument('--first-stage', metavar='TREE',
                    default=os.environ.get('BOGIE_SIM_FIRST_STAGE'),
                    help='checkout of the older tree (default: $BOGIE_SIM_FIRST_STAGE)')
    ap.add_argument('--duration', type=float, default=120.0, help='simulated s per run')
    ap.add_argument('--repeats', type=int, default=3, help='timed runs per tree and case')
    ap.add_argument('--case', action='append', metavar='FILE',
                    help='paper case file name(s), e.g. paper_fig11.yaml (default: all)')
    ap.add_argument('--json', metavar='FILE', help='also write the figures to FILE (JSON)')
    args = ap.parse_args(argv)
    if not args.first_stage:
        ap.error('--first-stage TREE (or BOGIE_SIM_FIRST_STAGE) is needed')
    rep = Report()
    rep.add('load_average_1min', load_average())
    rep.add('reference_loop_s', reference_loop(), 's')
    bench_first_stage(rep, args.first_stage, args.duration, args.repeats, args.case)
    rep.add('load_average_1min_after', load_average())
    rep.add('reference_loop_s_after', reference_loop(), 's')
    if args.json:
        rep.write_json(args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
