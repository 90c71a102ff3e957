"""Shared pieces of the benchmarks: the report, scenario files, percentiles, machine load."""
import json
import math
import os
from pathlib import Path
import time

import numpy as np

__all__ = ['REPO', 'Report', 'config_path', 'load_average', 'percentile', 'reference_loop']

REPO = Path(__file__).resolve().parents[2]


def config_path(name: str) -> Path:
    """Return a scenario file of config/: the repository's, else the installed package's."""
    path = REPO / 'config' / name
    if not path.exists():
        try:
            from ament_index_python.packages import get_package_share_directory
            path = Path(get_package_share_directory('bogie_sim_ros')) / 'config' / name
        except Exception:  # noqa: BLE001 - no ament index: report the repository path
            pass
    if not path.exists():
        raise SystemExit(f'bench: error: scenario file {path} not found')
    return path


class Report:
    """Ordered figures; each is printed as soon as it is measured."""

    def __init__(self):
        self.figures = {}
        self.details = {}

    def add(self, name, value, unit='', target=None):
        """Record figure ``name`` (``value`` in ``unit``) and print it as one line.

        ``target``: the figure's target as ``('<=', 33.0)`` or ``('>=', 30.0)`` (same unit),
        printed beside the value with whether it is met (doc/benchmarks.md lists the targets).
        """
        self.figures[name] = {'value': value, 'unit': unit}
        text = _format(value)
        line = f'{name}: {text} {unit}'.rstrip()
        if target is not None:
            sense, bound = target
            met = value <= bound if sense == '<=' else value >= bound
            self.figures[name]['target'] = f'{sense} {bound:g}'
            self.figures[name]['target_met'] = bool(met)
            line += f'   (target {sense} {_format(bound)} {unit}'.rstrip()
            line += f': {"met" if met else "NOT met"})'
        print(line, flush=True)

    def detail(self, name, value):
        """Record ``value`` under ``name`` in the details (JSON only, not printed)."""
        self.details[name] = value

    def write_json(self, path):
        """Write the figures and details to ``path`` as JSON."""
        with open(path, 'w', encoding='utf-8') as f:
            json.dump({'figures': self.figures, 'details': self.details}, f, indent=2)
            f.write('\n')


def _format(value):
    if isinstance(value, float):
        return f'{value:.4g}' if math.isfinite(value) else str(value)
    return str(value)


def percentile(samples, p: float) -> float:
    """Return the ``p``-th percentile of ``samples``."""
    return float(np.percentile(np.asarray(samples, dtype=float), p))


def reference_loop(repeats: int = 3) -> float:
    """Return the CPU seconds of a fixed interpreter workload (the minimum of ``repeats``).

    5 million additions in a Python loop: the machine's speed at the moment, which the load
    average does not show on a virtual machine whose host slows it down (no steal time is
    reported). Compare figures of two runs only at a similar value.
    """
    best = float('inf')
    for _ in range(repeats):
        t0 = time.thread_time()
        total = 0
        for i in range(5_000_000):
            total += i
        best = min(best, time.thread_time() - t0)
    return best


def load_average() -> float:
    """Return the machine's 1-minute load average (/proc/loadavg), nan if unknown."""
    try:
        return os.getloadavg()[0]
    except OSError:
        return float('nan')
