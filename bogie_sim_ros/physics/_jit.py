"""The one place that decides whether the numeric core is compiled with numba.

Every hot-path function of the core is written over flat float arrays and decorated with
:func:`njit` from here. Set ``BOGIE_SIM_DISABLE_JIT=1`` (or numba's own ``NUMBA_DISABLE_JIT=1``)
to run the very same functions as plain Python/numpy: that is the fallback the tests compare
the compiled path against, and what runs where numba cannot be installed.
"""
import contextlib
import hashlib
import io
import logging
import os
import pickle
import sys
import uuid

from . import shipped_kernels
from .cache import cache_root, report_damaged, tree_digest, writing

__all__ = ['CACHE_DIR', 'CPU_NAME', 'JIT_ENABLED', 'SOURCE_DIGEST', 'njit']


def _cache_dir() -> str:
    """Return a numba cache folder keyed by the content of every module of the numeric core.

    numba invalidates a cached function when its own file changes, but not when a function it
    calls (in another module) changes: a stale kernel would run. Keying the folder by a hash
    of all the core's sources (every file below physics/, recursively, with its path: a new or
    moved module counts, see cache.py) makes any edit start from a fresh cache, and keeps
    compiled code out of the installed package (which may be read-only). numba's own
    ``NUMBA_CACHE_DIR``, if set, is where that folder goes (the keyed sub-folder is kept: a
    flat folder would reuse stale kernels after an edit).
    """
    base = os.environ.get('NUMBA_CACHE_DIR') or os.path.join(cache_root(), 'numba')
    return os.path.join(base, SOURCE_DIGEST)


#: The first 16 hex digits of the digest of the numeric core's sources (cache.tree_digest).
SOURCE_DIGEST = tree_digest(os.path.dirname(os.path.abspath(__file__)))[:16]
CACHE_DIR = os.environ.get('BOGIE_SIM_NUMBA_CACHE_DIR') or _cache_dir()


def _jit_wanted() -> bool:
    for name in ('BOGIE_SIM_DISABLE_JIT', 'NUMBA_DISABLE_JIT'):
        if os.environ.get(name, '0') not in ('', '0'):
            return False
    return True


try:  # numba is an install requirement, but the core must still work without it
    import numba as _numba
    # numba reads its cache location when a cached function is first compiled
    _numba.config.CACHE_DIR = CACHE_DIR
except ImportError:  # pragma: no cover - exercised only where numba is missing
    _numba = None

#: The CPU the kernels are compiled for: x86-64-v3 where the host has it, so that the shipped
#: kernels serve it (shipped_kernels.py); else None, numba's default (the host's own CPU).
#: numba reads its target when the first kernel is compiled or loaded, after this import.
CPU_NAME = shipped_kernels.portable_cpu_name() if _numba is not None else None
if CPU_NAME is not None:
    _numba.config.CPU_NAME, _numba.config.CPU_FEATURES = CPU_NAME, ''


if _numba is not None:
    from numba.core import environment as _environment
    from numba.core.caching import (
        CompileResultCacheImpl,
        FunctionCache,
        IndexDataCacheFile,
        UserProvidedCacheLocator,
    )
    from numba.core.runtime import rtsys as _rtsys

    _PACKAGE_PARENT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(
        __file__))))

    class _PackageCacheLocator(UserProvidedCacheLocator):
        """numba's locator of :data:`CACHE_DIR`, its sub-folders named by the package's modules.

        numba names the sub-folder of a source file by a hash of the file's absolute folder, so
        the same sources installed elsewhere (another clone, a reinstall, a colcon install)
        would compile again; the folder is keyed by the sources already (:func:`_cache_dir`)
        and numba checks each file's content (its source stamp is a SHA-256 of the file), so
        the place of the file inside the package is enough.
        """

        @classmethod
        def get_suitable_cache_subpath(cls, py_file):
            """Return e.g. ``bogie_sim_ros_physics`` for a module of bogie_sim_ros/physics."""
            folder = os.path.dirname(os.path.abspath(py_file))
            return os.path.relpath(folder, _PACKAGE_PARENT).replace(os.sep, '_')

    class _OwnFolderCacheImpl(CompileResultCacheImpl):
        """numba's cache implementation that only ever uses :data:`CACHE_DIR`.

        numba falls back, when its cache folder is not writable, to ``__pycache__`` beside the
        source and then to a user-wide folder; neither is keyed by the core's sources
        (:func:`_cache_dir`), so a kernel that calls an edited function in another module
        would load stale machine code from there.
        """

        _locator_classes = (_PackageCacheLocator,)

    class _DamagedEntryError(Exception):
        """A numba cache file that fails its checksum."""

        def __init__(self, path, reason):
            super().__init__(f'{path}: {reason}')
            self.path, self.reason = path, reason

    def _rebuild_environment(modname, consts, env_name):
        """Return the environment of a cached kernel without importing its module.

        numba's own rebuild (``numba.core.environment._rebuild_env``) imports the module that
        defined the function, to give the environment that module's globals. Compiled
        (nopython) code reads only the environment's constants (numba's
        ``EnvironmentManager.read_const``); the globals serve object mode, which no kernel
        here uses. The modules are mostly numba's implementations of what a kernel inlined
        (arrays, sorting, strings), which nothing else of a run imports. A module already
        imported gives its globals, as in numba's.
        """
        env = _environment.lookup_environment(env_name)
        if env is not None:
            return env
        module = sys.modules.get(modname)
        env = _environment.Environment(module.__dict__ if module is not None
                                       else {'__name__': modname})
        env.consts[:] = consts
        env.env_name = env_name
        _environment.Environment._memo[env_name] = env
        return env

    class _KernelUnpickler(pickle.Unpickler):
        """numba's cache data, with the environments rebuilt by :func:`_rebuild_environment`."""

        def find_class(self, module, name):
            """Return the class or function a pickle names (numba's environment rebuild ours)."""
            if module == 'numba.core.environment' and name == '_rebuild_env':
                return _rebuild_environment
            return super().find_class(module, name)

    class _CheckedCacheFile(IndexDataCacheFile):
        """numba's index/data files, each data file headed by a SHA-256 of its content.

        numba unpickles a data file as it is: a truncated file raises EOFError, a damaged one an
        LLVM bitcode error, or loads machine code that nothing has checked. Here a file whose
        checksum does not match is never unpickled; a damaged index reads as an empty one.
        """

        _MAGIC = b'bogie_sim_ros-nbc-1\0'

        @contextlib.contextmanager
        def _open_for_write(self, filepath):
            # numba's (a temporary name renamed into place), whose temporary file is also
            # removed on a KeyboardInterrupt or an immediate exit (cache.writing)
            tmp = f'{filepath}.tmp.{uuid.uuid4().hex[:16]}'
            with writing(tmp):
                with open(tmp, 'wb') as f:
                    yield f
                os.replace(tmp, filepath)

        def _save_data(self, name, data):
            payload = self._dump(data)
            with self._open_for_write(self._data_path(name)) as f:
                f.write(self._MAGIC + hashlib.sha256(payload).digest() + payload)

        def _load_data(self, name):
            path = self._data_path(name)
            with open(path, 'rb') as f:
                blob = f.read()
            head = len(self._MAGIC)
            payload = blob[head + 32:]
            if (blob[:head] != self._MAGIC
                    or blob[head:head + 32] != hashlib.sha256(payload).digest()):
                raise _DamagedEntryError(path, 'checksum mismatch')
            return _KernelUnpickler(io.BytesIO(payload)).load()

        def _load_index(self):
            try:
                return super()._load_index()
            except Exception as exc:  # noqa: BLE001 - a damaged index: any error
                report_damaged(self._index_path, f'{type(exc).__name__}: {exc}')
                try:
                    os.unlink(self._index_path)   # reported once; the next save writes anew
                except OSError:
                    pass
                return {}

    class _CheckedFunctionCache(FunctionCache):
        """numba's per-function disk cache that recompiles instead of failing on a bad entry."""

        _impl_class = _OwnFolderCacheImpl

        def __init__(self, py_func):
            super().__init__(py_func)
            if os.path.commonpath([os.path.abspath(self._cache_path),
                                   os.path.abspath(CACHE_DIR)]) != os.path.abspath(CACHE_DIR):
                # NUMBA_CACHE_LOCATOR_CLASSES overrides _locator_classes: refuse any other
                raise RuntimeError(f'numba chose the cache folder {self._cache_path}')
            f = self._cache_file
            self._cache_file = _CheckedCacheFile(f._cache_path, self._impl.filename_base,
                                                 f._source_stamp)

        def load_overload(self, sig, target_context):
            """Load the cached kernel of ``sig``, or return None (then it is compiled).

            numba's own load first refreshes the whole target context: it imports and installs
            every implementation registry of numba (arrays, linear algebra with scipy, random,
            typed containers...), a large share of a start's time, which only a compile needs.
            numba's compiler refreshes the context itself before it compiles; a cached kernel
            needs the runtime (NRT) only, initialised here as the refresh would.
            """
            _rtsys.initialize(target_context)
            try:
                with self._guard_against_spurious_io_errors():
                    return self._load_overload(sig, target_context)
            except _DamagedEntryError as exc:
                report_damaged(exc.path, exc.reason)
            except Exception as exc:  # noqa: BLE001 - what numba raises on a bad entry
                # e.g. an entry numba itself cannot rebuild (LLVM bitcode error)
                report_damaged(f'{self._cache_path} ({self._name})',
                               f'{type(exc).__name__}: {exc}'.splitlines()[0])
            return None   # compiled afresh; save_overload then overwrites the entry

JIT_ENABLED = _numba is not None and _jit_wanted()

if (JIT_ENABLED and CPU_NAME is not None
        and os.environ.get(shipped_kernels.DISABLE_ENV, '1') not in ('0', '')):
    # before the first kernel looks into the cache: the shipped kernels it lacks
    shipped_kernels.merge_shipped(
        os.path.join(shipped_kernels.SHIPPED_DIR, shipped_kernels.bundle_name(
            SOURCE_DIGEST, _numba.__version__, CPU_NAME)),
        CACHE_DIR)

_cache_refused = []   # the reason the cache folder is unusable, once known


def _disk_cache(dispatcher):
    """Return the checked disk cache of ``dispatcher``, or None if the folder is unusable.

    Unusable (cannot be created or written): one warning per process, and the kernels are
    compiled in memory (at every start) rather than cached anywhere else.
    """
    if _cache_refused:
        return None
    try:
        return _CheckedFunctionCache(dispatcher.py_func)
    except (OSError, RuntimeError) as exc:
        _cache_refused.append(exc)
        logging.getLogger('bogie_sim_ros.cache').warning(
            'bogie_sim_ros: the kernel cache folder %s is not writable; the kernels are '
            'compiled in memory at every start (set XDG_CACHE_HOME or NUMBA_CACHE_DIR to a '
            'writable folder to keep them)', CACHE_DIR)
        return None


def njit(func=None, **options):
    """Compile ``func`` in nopython mode with on-disk caching, or return it unchanged.

    Usable bare (``@njit``) or with numba options (``@njit(inline='always')``).
    """
    def wrap(f):
        if not JIT_ENABLED:
            return f
        cache = options.pop('cache', True)
        # IEEE division (x / 0 gives inf or nan, caught by the kernels' finiteness checks)
        # rather than Python's ZeroDivisionError: a call that may raise keeps numba from
        # removing the reference counts of the caller's arrays around it (an atomic increment
        # and decrement per array per call, in the step's loops)
        options.setdefault('error_model', 'numpy')
        dispatcher = _numba.njit(**options)(f)
        disk = _disk_cache(dispatcher) if cache else None
        if disk is not None:
            # what numba's cache=True does (Dispatcher.enable_caching), with checked files
            dispatcher._cache = disk
        return dispatcher

    if func is not None:
        return wrap(func)
    return wrap
