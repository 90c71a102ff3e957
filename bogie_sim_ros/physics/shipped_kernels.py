"""The compiled kernels shipped with the package: which ones, how they are used and rebuilt.

A first start compiles the step kernels with numba (over a minute of CPU, several hundred MB
of memory). The package therefore ships numba's own cache files of the kernels that the node,
``bogie_sim run`` and ``bogie_sim wsp-test`` compile for the shipped parameter files
(``config/*.yaml`` and the defaults), as one xz-compressed tar in :data:`SHIPPED_DIR`. On a
start, :func:`merge_shipped` copies its files into the kernel cache folder (``_jit.CACHE_DIR``)
where that folder lacks them; numba then loads them as kernels it compiled itself.

The bundle is used only where it holds what this process would compile:

* the sources: its name carries the digest of the numeric core's sources that names the cache
  folder (``_jit._cache_dir``), and numba checks each module's content again (its source stamp);
* numba: its name carries numba's version, which numba checks in every index;
* the machine code: the kernels are compiled for the x86-64-v3 instruction set (AVX2, FMA),
  not for the host's own CPU, wherever the host has it (:func:`portable_cpu_name`), so that
  the same files serve every such machine; numba keys each compiled signature by that target.

After an edit of the core the digest changes, the bundle is not used (the kernels are compiled
as before), and ``test_shipped_kernels`` says that it is stale. Rebuild it with::

    python -m bogie_sim_ros.physics.shipped_kernels [CONFIG_DIR]

which runs the node's preparation, each shipped parameter file's first steps and a WSP test
stop in fresh processes on an empty cache, then packs what they compiled.
"""
import contextlib
import glob
import io
import logging
import lzma
import os
import subprocess
import sys
import tarfile
import tempfile
import uuid

from .cache import report_damaged, writing

__all__ = ['PORTABLE_CPU', 'SHIPPED_DIR', 'bundle_name', 'merge_shipped', 'portable_cpu_name',
           'write_shipped']

SHIPPED_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'data', 'kernels')

#: The instruction set of the shipped kernels (LLVM's CPU name) and the host features it needs:
#: the x86-64-v3 level of the x86-64 psABI, in LLVM's feature names (v1 and v2 included).
PORTABLE_CPU = 'x86-64-v3'
_PORTABLE_FEATURES = ('cmov', 'cx8', 'fxsr', 'mmx', 'sse', 'sse2', 'cx16', 'sahf', 'popcnt',
                      'sse3', 'sse4.1', 'sse4.2', 'ssse3', 'avx', 'avx2', 'bmi', 'bmi2',
                      'f16c', 'fma', 'lzcnt', 'movbe', 'xsave')

#: Set to 0 to neither use nor look for the bundle (a full compile, as the builder needs).
DISABLE_ENV = 'BOGIE_SIM_SHIPPED_KERNELS'
_MARKER = '.shipped'

_log = logging.getLogger('bogie_sim_ros.cache')


def portable_cpu_name() -> str | None:
    """Return :data:`PORTABLE_CPU` if this host runs its code, else None (compile for the host).

    None too where the user chose numba's target (``NUMBA_CPU_NAME``/``NUMBA_CPU_FEATURES``).
    """
    if os.environ.get('NUMBA_CPU_NAME') or os.environ.get('NUMBA_CPU_FEATURES'):
        return None
    try:
        import llvmlite.binding as ll
        if not ll.get_process_triple().startswith('x86_64'):
            return None
        host = ll.get_host_cpu_features()
        return PORTABLE_CPU if all(host.get(f, False) for f in _PORTABLE_FEATURES) else None
    except Exception:   # noqa: BLE001 - no llvmlite, or no feature query: the host's target
        return None


def bundle_name(source_digest: str, numba_version: str, cpu_name: str) -> str:
    """File name (in SHIPPED_DIR) of the bundle of those sources, numba and target CPU."""
    return f'kernels_{source_digest}_numba-{numba_version}_{cpu_name}.tar.xz'


def _copy_member(tar, member, target):
    """Write ``member`` to ``target`` atomically unless ``target`` exists; True if written."""
    if os.path.exists(target):
        return False
    os.makedirs(os.path.dirname(target), exist_ok=True)
    tmp = f'{target}.tmp.{uuid.uuid4().hex[:16]}'
    with writing(tmp):
        with open(tmp, 'wb') as f:
            f.write(tar.extractfile(member).read())
        try:
            os.link(tmp, target)   # never over a file another process has just written
        except FileExistsError:
            pass
        os.unlink(tmp)
    return True


def merge_shipped(bundle: str, cache_dir: str) -> int:
    """Copy the files of ``bundle`` that ``cache_dir`` lacks into it; return how many.

    Done once per cache folder and bundle (a marker file names the bundle merged). A missing
    bundle merges nothing; a damaged one is reported in one line, and what it could not give
    is compiled as without it (numba's data files come before its index files in the bundle,
    and each data file carries its checksum, ``_jit._CheckedCacheFile``). An unwritable cache
    folder merges nothing (``_jit`` then compiles in memory).
    """
    marker = os.path.join(cache_dir, _MARKER)
    name = os.path.basename(bundle)
    with contextlib.suppress(OSError):
        with open(marker, encoding='utf-8') as f:
            if f.read().strip() == name:
                return 0
    if not os.path.isfile(bundle):
        return 0
    written = 0
    try:
        with tarfile.open(bundle, 'r:xz') as tar:
            for member in tar:
                parts = member.name.split('/')
                if not member.isfile() or '..' in parts or member.name.startswith('/'):
                    continue
                written += _copy_member(tar, member, os.path.join(cache_dir, *parts))
        tmp = f'{marker}.tmp.{uuid.uuid4().hex[:16]}'
        with writing(tmp):
            with open(tmp, 'w', encoding='utf-8') as f:
                f.write(name + '\n')
            os.replace(tmp, marker)
    except (tarfile.TarError, lzma.LZMAError, EOFError) as exc:
        report_damaged(bundle, f'{type(exc).__name__}: {exc}')
    except OSError as exc:
        _log.debug('shipped kernels not merged into %s: %s', cache_dir, exc)
    return written


# ------------------------------------------------------------------------------ the builder
_FIRST_STEPS = ('from bogie_sim_ros.physics import Simulation\n'
                'from bogie_sim_ros.analysis.sampling import record_run\n'
                'sim = Simulation.from_params_file({path!r})\n'
                'sim.step(); sim.advance(10 * sim.dt); sim.wheelset_arrays()\n'
                'record_run(sim, 3 * sim.dt, 1.0 / sim.dt)\n')


def _build_steps(config_dir):
    """Return the commands whose compiles the bundle holds: (what, argv).

    The node's preparation (the defaults), then each parameter file's first steps, recorded as
    ``bogie_sim run`` records them; a WSP test scenario (a file with a ``wsp_test`` section) is
    run as ``bogie_sim wsp-test`` runs it (the reference stop and the stop under the example
    controller). A programme of such scenarios (not a parameter file) adds nothing of its own.
    """
    import yaml

    py = sys.executable
    steps = [('the node (defaults)', [py, '-m', 'bogie_sim_ros', '--prepare'])]
    for path in sorted(glob.glob(os.path.join(config_dir, '*.yaml'))):
        with open(path, encoding='utf-8') as f:
            sections = yaml.safe_load(f) or {}
        if '/**' not in sections:
            continue   # not a parameter file
        argv = ([py, '-m', 'bogie_sim_ros.cli', 'wsp-test', path] if 'wsp_test' in sections
                else [py, '-c', _FIRST_STEPS.format(path=path)])
        steps.append((os.path.basename(path), argv))
    return steps


def _pack(folder, target):
    """Write the files below ``folder`` to the tar.xz ``target``: data files, then indexes."""
    files = sorted((os.path.relpath(os.path.join(d, f), folder)
                    for d, _, names in os.walk(folder) for f in names
                    if f.endswith(('.nbi', '.nbc'))),
                   key=lambda rel: (rel.endswith('.nbi'), rel))
    tmp = f'{target}.tmp'
    with tarfile.open(tmp, 'w:xz', preset=9) as tar:
        for rel in files:
            with open(os.path.join(folder, rel), 'rb') as f:
                data = f.read()
            info = tarfile.TarInfo(rel.replace(os.sep, '/'))
            info.size, info.mtime, info.mode = len(data), 0, 0o644
            tar.addfile(info, io.BytesIO(data))
    os.replace(tmp, target)
    return len(files)


def write_shipped(config_dir, out_dir=SHIPPED_DIR, say=print):
    """Compile what the shipped files need on an empty cache, pack it into ``out_dir``."""
    import numba

    from . import _jit

    cpu = portable_cpu_name()
    if cpu is None:
        raise SystemExit(f'this machine does not run {PORTABLE_CPU} code (or NUMBA_CPU_NAME '
                         f'is set): the shipped kernels are built on one that does')
    digest = _jit.SOURCE_DIGEST
    name = bundle_name(digest, numba.__version__, cpu)
    os.makedirs(out_dir, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix='bogie_sim_kernels_') as tmp:
        env = dict(os.environ, XDG_CACHE_HOME=os.path.join(tmp, 'xdg'),
                   NUMBA_CACHE_DIR=os.path.join(tmp, 'numba'), **{DISABLE_ENV: '0'})
        env.pop('BOGIE_SIM_NUMBA_CACHE_DIR', None)
        env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        for what, argv in _build_steps(os.fspath(config_dir)):
            say(f'compiling for {what}')
            subprocess.run(argv, env=env, check=True, stdout=subprocess.DEVNULL)
        folder = os.path.join(tmp, 'numba', digest)
        n = _pack(folder, os.path.join(out_dir, name))
    say(f'{name}: {n} files, {os.path.getsize(os.path.join(out_dir, name)) / 1e6:.1f} MB')
    for old in glob.glob(os.path.join(out_dir, 'kernels_*.tar.xz')):
        if os.path.basename(old) != name:
            say(f'{os.path.basename(old)}: removed (other sources)')
            os.unlink(old)
    return name


if __name__ == '__main__':
    here = os.path.dirname(os.path.abspath(__file__))
    write_shipped(sys.argv[1] if len(sys.argv) > 1
                  else os.path.join(here, '..', '..', 'config'))
