"""The compiled kernels shipped with the package (physics/shipped_kernels.py).

* The bundle shipped is the one of the current sources and numba (a stale one is never used,
  only slower: the kernels are compiled as without it).
* A first start on an empty cache loads the shipped kernels: it compiles nothing, and loads
  none of numba's implementation registries (only a compile needs them).
* Merging keeps what the cache has, is done once, and a damaged bundle is one warning.
* numba's target is the user's where the user set it.
"""
import io
import logging
import os
from pathlib import Path
import subprocess
import sys
import tarfile

import numba
import pytest

from bogie_sim_ros.physics import _jit
from bogie_sim_ros.physics import shipped_kernels as sk

REPO = Path(__file__).resolve().parents[1]


def _bundle():
    return os.path.join(sk.SHIPPED_DIR, sk.bundle_name(_jit.SOURCE_DIGEST, numba.__version__,
                                                       sk.PORTABLE_CPU))


def test_the_bundle_of_these_sources_and_this_numba_is_shipped():
    shipped = sorted(os.listdir(sk.SHIPPED_DIR))
    assert shipped == [os.path.basename(_bundle())], (
        f'shipped kernels {shipped} are not those of these sources and numba '
        f'{numba.__version__} (physics/ edited?): run python -m '
        f'bogie_sim_ros.physics.shipped_kernels')


def _files(folder):
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in Path(folder).rglob('*') if p.is_file()}


@pytest.mark.skipif(_jit.CPU_NAME is None or not _jit.JIT_ENABLED,
                    reason='the shipped kernels are x86-64-v3 code; this host compiles its own')
@pytest.mark.parametrize('argv', [
    ['-m', 'bogie_sim_ros', '--prepare'],
    ['-c', 'from bogie_sim_ros.physics import Simulation\n'
           'sim = Simulation.from_params_file("config/four_axle_vehicle.yaml")\n'
           'sim.step(); sim.advance(0.05)\n'],
], ids=['node_prepare', 'four_axle_run'])
def test_a_first_start_on_an_empty_cache_compiles_nothing(tmp_path, argv):
    """Every kernel file after the start is the shipped one, unchanged: nothing was compiled.

    (A compile writes a data file and rewrites its function's index.)
    """
    env = {k: v for k, v in os.environ.items()
           if k not in ('NUMBA_CACHE_DIR', 'BOGIE_SIM_NUMBA_CACHE_DIR', sk.DISABLE_ENV)}
    env.update(XDG_CACHE_HOME=str(tmp_path), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_DOMAIN_ID=os.environ.get('ROS_DOMAIN_ID', '117'))
    subprocess.run([sys.executable, *argv], env=env, cwd=REPO, check=True,
                   capture_output=True, timeout=900)
    folder = tmp_path / 'bogie_sim_ros' / 'numba' / _jit.SOURCE_DIGEST
    after = _files(folder)
    assert after.pop(sk._MARKER).decode().strip() == os.path.basename(_bundle())
    with tarfile.open(_bundle(), 'r:xz') as tar:
        shipped = {m.name: tar.extractfile(m).read() for m in tar if m.isfile()}
    compiled = sorted(set(after) - set(shipped))
    assert not compiled, f'compiled on a first start despite the shipped kernels: {compiled}'
    changed = sorted(n for n in after if after[n] != shipped[n])
    assert not changed, f'recompiled on a first start: {changed}'


@pytest.mark.skipif(_jit.CPU_NAME is None or not _jit.JIT_ENABLED,
                    reason='the shipped kernels are x86-64-v3 code; this host compiles its own')
def test_a_start_on_cached_kernels_leaves_numbas_compiler_unloaded(tmp_path):
    """Loading cached kernels does not load numba's implementation registries.

    numba's own cache load first refreshes its whole target context (every registry of
    implementations: numba.np.linalg, arraymath, the typed containers...), which only a
    compile needs; the package's cache loads without it (_jit._CheckedFunctionCache). It
    also imports the module of every function a kernel inlined, for globals that compiled
    code does not read (numba.np.arrayobj for the array copies; _jit._rebuild_environment
    does not). A four-axle run, recorded, on the shipped kernels loads none of those modules
    and steps as usual.
    """
    env = {k: v for k, v in os.environ.items()
           if k not in ('NUMBA_CACHE_DIR', 'BOGIE_SIM_NUMBA_CACHE_DIR', sk.DISABLE_ENV)}
    env.update(XDG_CACHE_HOME=str(tmp_path))
    code = ('import sys\n'
            'from bogie_sim_ros.physics import Simulation\n'
            'sim = Simulation.from_params_file("config/four_axle_vehicle.yaml")\n'
            'from bogie_sim_ros.analysis.sampling import record_run\n'
            'sim.step(); record_run(sim, 0.05, 1000.0)\n'
            'print(sim.time, sorted(m for m in ("numba.np.linalg", "numba.np.arraymath",\n'
            '                                   "numba.typed.typeddict", "numba.np.arrayobj",\n'
            '                                   "numba.cpython.unicode") if m in sys.modules))\n')
    out = subprocess.run([sys.executable, '-c', code], env=env, cwd=REPO, check=True,
                         capture_output=True, text=True, timeout=900).stdout.split()
    assert float(out[0]) == pytest.approx(0.051)      # 1 + 50 steps of 1 ms
    assert out[1:] == ['[]']


def _make_bundle(path, files):
    with tarfile.open(path, 'w:xz') as tar:
        for name, data in files.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))


def test_merge_adds_what_the_cache_lacks_keeps_what_it_has_and_runs_once(tmp_path):
    bundle = tmp_path / 'kernels_x.tar.xz'
    _make_bundle(bundle, {'pkg/a.1.nbc': b'shipped a', 'pkg/b.1.nbc': b'shipped b',
                          'pkg/a.nbi': b'index a', '../outside': b'never'})
    cache = tmp_path / 'cache'
    (cache / 'pkg').mkdir(parents=True)
    (cache / 'pkg' / 'a.1.nbc').write_bytes(b'compiled here')
    assert sk.merge_shipped(str(bundle), str(cache)) == 2
    assert _files(cache) == {'pkg/a.1.nbc': b'compiled here', 'pkg/b.1.nbc': b'shipped b',
                             'pkg/a.nbi': b'index a', sk._MARKER: b'kernels_x.tar.xz\n'}
    assert not (tmp_path / 'outside').exists()
    (cache / 'pkg' / 'b.1.nbc').unlink()   # merged once: not again for the same bundle
    assert sk.merge_shipped(str(bundle), str(cache)) == 0
    assert not (cache / 'pkg' / 'b.1.nbc').exists()
    assert sk.merge_shipped(str(tmp_path / 'absent.tar.xz'), str(tmp_path / 'c2')) == 0


def test_a_damaged_bundle_is_one_warning_and_leaves_no_partial_file(tmp_path, caplog):
    bundle = tmp_path / 'kernels_x.tar.xz'
    _make_bundle(bundle, {f'pkg/f{i}.nbc': os.urandom(50_000) for i in range(4)})
    bundle.write_bytes(bundle.read_bytes()[:120_000])   # truncated inside the third file
    cache = tmp_path / 'cache'
    with caplog.at_level(logging.WARNING, logger='bogie_sim_ros.cache'):
        sk.merge_shipped(str(bundle), str(cache))
    assert len(caplog.records) == 1 and 'unusable' in caplog.text, caplog.text
    assert not [n for n in _files(cache) if 'tmp' in n]
    assert sk._MARKER not in _files(cache)   # tried again next time (a new bundle, say)


def test_a_users_numba_target_is_kept(monkeypatch):
    monkeypatch.setenv('NUMBA_CPU_NAME', 'generic')
    assert sk.portable_cpu_name() is None
