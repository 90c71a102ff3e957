"""A first start that talks: progress on the console for every start-up step over a second.

On a first start (empty caches) the node builds the contact table of its profiles (seconds)
and numba compiles the numeric kernels (tens of seconds); later starts load both from the cache
in about a second. :class:`StartupProgress` wraps the creation of the simulation: the table
build reports its fraction done (:mod:`bogie_sim_ros.physics.progress`, printed every 10 %),
and a ticker says what is going on every few seconds while the kernels compile.
"""
import os
import threading
import time

from ..physics import progress

__all__ = ['StartupProgress', 'kernels_cached']

TICK = 5.0          # s between "still compiling" lines
FIRST_WORDS = 1.0   # s: a step shorter than this says nothing


def kernels_cached() -> bool:
    """Return True when numba's cache for the current sources holds compiled kernels."""
    from ..physics._jit import CACHE_DIR, JIT_ENABLED

    if not JIT_ENABLED:
        return True  # nothing to compile
    for _root, _dirs, files in os.walk(CACHE_DIR):
        if any(f.endswith('.nbi') for f in files):
            return True
    return False


class StartupProgress:
    """Context manager around the simulation's creation; ``say(text)`` prints a line.

    Parameters
    ----------
    say : callable
        Prints one line (the node's logger ``info``).
    """

    def __init__(self, say):
        self._say = say
        self._lock = threading.Lock()
        self._done = threading.Event()
        self._table_step = {}       # what -> last 10 % step printed
        self._busy_with = None      # what the table build is doing, while it does
        self._cold_kernels = not kernels_cached()

    def _on_progress(self, what: str, fraction: float) -> None:
        step = int(fraction * 10.0 + 1e-9)
        with self._lock:
            self._busy_with = what if fraction < 1.0 else None
            if self._table_step.get(what, -1) >= step:
                return
            self._table_step[what] = step
        self._say(f'{what} (first start only): {10 * step} %')

    def _ticker(self) -> None:
        t0 = time.monotonic()
        if self._done.wait(FIRST_WORDS):
            return
        if self._cold_kernels:
            self._say('compiling the numeric kernels (first start only; later starts load '
                      'them from the cache)')
        while not self._done.wait(TICK):
            with self._lock:
                busy = self._busy_with
            if busy is None and self._cold_kernels:
                self._say(f'still compiling the numeric kernels: {time.monotonic() - t0:.0f} s')
            elif busy is None:
                self._say(f'still starting: {time.monotonic() - t0:.0f} s')

    def __enter__(self):
        """Start reporting progress (a ticker thread) for the ``with`` block."""
        self._t0 = time.monotonic()
        progress.set_reporter(self._on_progress)
        self._thread = threading.Thread(target=self._ticker, name='bogie_sim_startup',
                                        daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        """Stop the ticker; say how long the start took if it was slow and succeeded."""
        self._done.set()
        progress.set_reporter(None)
        self._thread.join(timeout=1.0)
        elapsed = time.monotonic() - self._t0
        if elapsed > FIRST_WORDS and exc[0] is None:
            self._say(f'simulation ready after {elapsed:.1f} s')
