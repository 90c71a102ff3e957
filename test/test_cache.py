"""The cache helper (physics/cache.py) and every cache that uses it.

Two properties, each checked against the behaviour it exists for (no tolerance: a key changes
or it does not, an entry is used, or reported and rebuilt):

* keys follow the code: an edit of a solver source, a new module it imports, a moved module
  change the key (checked on a copy of the package); a module the code does not import does not;
* a damaged or mismatched entry - empty, truncated, bit-flipped, an older format, arrays of the
  wrong shape (a short model table made the step read past its end and segfault, issue 18.1),
  a truncated or damaged numba file - is reported in one line and rebuilt, never a crash. The
  cases that crashed the interpreter, and numba's, run in a subprocess.
"""
import logging
import os
from pathlib import Path
import shutil
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from bogie_sim_ros.physics import cache

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / 'config' / 'paper_fig09.yaml'
CG = 'bogie_sim_ros.physics.contact_geometry'


@pytest.fixture
def package_copy(tmp_path):
    """Copy the bogie_sim_ros package for a test to edit; returns the copy's folder."""
    dst = tmp_path / 'src' / 'bogie_sim_ros'
    shutil.copytree(REPO / 'bogie_sim_ros', dst, ignore=shutil.ignore_patterns('__pycache__'))
    return dst


def _edit(path, old, new):
    text = path.read_text()
    assert old in text, f'{old!r} not in {path}'
    path.write_text(text.replace(old, new, 1))


# ------------------------------------------------------------------------------------- keys
def test_key_follows_solver_edits_new_and_moved_modules(package_copy):
    phys = package_copy / 'physics'

    def key():
        return cache.source_digest(CG, package_dir=package_copy)

    k0 = key()
    assert k0 == cache.source_digest(CG), 'a copy of the package has the same key'
    # a module the contact solver does not import leaves its key alone
    (package_copy / 'node.py').write_text('# edited\n')
    assert key() == k0
    # an edit of the solver (a changed Newton tolerance would be one; any byte counts)
    _edit(phys / 'contact_solver.py', '@njit\ndef solve_kernel(',
          'SOLVER_EDIT = 1\n\n\n@njit\ndef solve_kernel(')
    k1 = key()
    assert k1 != k0
    # a new module that the solver imports: both the import and, later, its content count
    (phys / 'contact_extra.py').write_text('STEP = 1.0\n')
    _edit(phys / 'contact_geometry.py', 'from .errors import ConfigError\n',
          'from .errors import ConfigError\nfrom .contact_extra import STEP\n')
    k2 = key()
    assert k2 != k1
    (phys / 'contact_extra.py').write_text('STEP = 2.0\n')
    k3 = key()
    assert k3 != k2
    # the same module moved into a sub-package (its content unchanged, only the import)
    (phys / 'contact').mkdir()
    (phys / 'contact' / '__init__.py').write_text('')
    shutil.move(phys / 'contact_extra.py', phys / 'contact' / 'extra.py')
    _edit(phys / 'contact_geometry.py', 'from .contact_extra import STEP',
          'from .contact.extra import STEP')
    k4 = key()
    assert k4 != k3
    (phys / 'contact' / 'extra.py').write_text('STEP = 3.0\n')
    assert key() != k4, 'a module in a sub-package is followed too'


def test_tree_digest_sees_new_and_moved_files(package_copy):
    phys = package_copy / 'physics'
    d0 = cache.tree_digest(phys)
    (phys / 'contact').mkdir()
    (phys / 'contact' / 'new_kernel.py').write_text('X = 1\n')
    d1 = cache.tree_digest(phys)
    assert d1 != d0
    shutil.move(phys / 'contact' / 'new_kernel.py', phys / 'new_kernel.py')
    assert cache.tree_digest(phys) not in (d0, d1)


_CACHED_SCRIPT = textwrap.dedent('''
    import sys
    from bogie_sim_ros.physics import contact_geometry as C
    geometry = C.make_geometry('conical', 'UIC60')
    tab = C.ContactTable.cached(geometry, y_max=0.004, n_y=9, yaw_max=0.01, n_yaw=3,
                                cache_dir=sys.argv[1])
    print(tab.build_time > 0.0)
''')


def test_contact_table_rebuilt_after_a_solver_edit(package_copy, tmp_path):
    """A solver edit makes ContactTable.cached build the table afresh.

    Before, with _TABLE_VERSION 1, it hashed no source: a solver edit silently reused old
    geometry. Plain Python (no JIT) keeps the copy from compiling the kernels.
    """
    store = tmp_path / 'store'
    env = dict(os.environ, PYTHONPATH=str(package_copy.parent), BOGIE_SIM_DISABLE_JIT='1')

    def run():
        # cwd: not the repository, whose package python -c would import first
        out = subprocess.run([sys.executable, '-c', _CACHED_SCRIPT, str(store)], env=env,
                             cwd=tmp_path, capture_output=True, text=True, timeout=600,
                             check=True)
        # the entries (not the records of their verification beside them)
        return out.stdout.split()[-1] == 'True', sorted(p.name for p in store.glob('*.npz'))

    built, files = run()
    assert built and len(files) == 1
    assert run() == (False, files), 'second start: loaded from the cache'
    _edit(package_copy / 'physics' / 'contact_solver.py', '@njit\ndef solve_kernel(',
          'SOLVER_EDIT = 1\n\n\n@njit\ndef solve_kernel(')
    built, files2 = run()
    assert built and len(files2) == 2, 'after the edit: built afresh under a new key'


# ---------------------------------------------------------------------------------- entries
def _damage(path, how):
    blob = path.read_bytes()
    if how == 'empty':
        path.write_bytes(b'')
    elif how == 'truncated':
        path.write_bytes(blob[:len(blob) // 2])
    elif how == 'bit-flipped':
        # in the middle of the largest array's bytes: the middle of the file may fall on a zip
        # header field nobody reads (a timestamp), depending on the arrays' sizes
        import zipfile
        at = len(blob) // 2
        if zipfile.is_zipfile(path):
            with zipfile.ZipFile(path) as zf:
                info = max(zf.infolist(), key=lambda i: i.file_size)
            h = info.header_offset
            name_len = int.from_bytes(blob[h + 26:h + 28], 'little')
            extra_len = int.from_bytes(blob[h + 28:h + 30], 'little')
            at = h + 30 + name_len + extra_len + info.file_size // 2
        b = bytearray(blob)
        b[at] ^= 0x04
        path.write_bytes(bytes(b))
    else:
        raise ValueError(how)


@pytest.mark.parametrize('mapped', [(), ('a',)], ids=['read', 'mapped'])
@pytest.mark.parametrize('how', ['empty', 'truncated', 'bit-flipped'])
def test_damaged_entry_is_reported_removed_and_absent(tmp_path, caplog, how, mapped):
    path = tmp_path / 'entry.npz'
    assert cache.save_arrays(path, a=np.arange(4000.0), b=np.zeros((3, 2)))
    _damage(path, how)
    with caplog.at_level(logging.WARNING, logger='bogie_sim_ros.cache'):
        assert cache.load_arrays(path, {'a': (4000,), 'b': (3, 2)}, mapped=mapped) is None
    assert len(caplog.records) == 1 and str(path) in caplog.records[0].getMessage()
    assert '\n' not in caplog.records[0].getMessage()
    assert not path.exists()


def _aged(path, seconds=10.0):
    """Set ``path``'s mtime ``seconds`` back: an entry written that long ago."""
    t = time.time() - seconds
    os.utime(path, (t, t))


def test_verified_entry_is_mapped_without_reading_it_through(tmp_path, monkeypatch, caplog):
    """The first load checks the checksum and records it; the next ones trust the record.

    Trusted: the mapped array is not read (no chunk of it), the arrays are the same. A write
    into the file after that (a bit flipped, same size and inode) is verified again and
    caught; a file written less than VERIFY_AGE ago is not recorded (a coarse file-system
    clock could give a write right after it the same mtime).
    """
    path = tmp_path / 'entry.npz'
    data = np.linspace(0.0, 1.0, 50_000)
    shapes = {'meta': (6,), 'data': (50_000,)}
    assert cache.save_arrays(path, meta=np.arange(6.0), data=data)
    record = tmp_path / 'entry.npz.verified'
    assert cache.load_arrays(path, shapes, mapped=('data',)) is not None
    assert not record.exists(), 'written just now: not recorded'
    _aged(path)
    read = []
    real = cache._file_chunks
    monkeypatch.setattr(cache, '_file_chunks', lambda *a: read.append(a[2]) or real(*a))
    first = cache.load_arrays(path, shapes, mapped=('data',))
    assert read == ['data'] and record.exists()
    second = cache.load_arrays(path, shapes, mapped=('data',))
    assert read == ['data'], 'trusted: not read through again'
    assert _is_mapped(second['data']) and np.array_equal(second['data'], first['data'])
    _damage(path, 'bit-flipped')
    with caplog.at_level(logging.WARNING, logger='bogie_sim_ros.cache'):
        assert cache.load_arrays(path, shapes, mapped=('data',)) is None
    assert 'checksum mismatch' in caplog.records[0].getMessage()
    assert not path.exists() and not record.exists()


def test_streamed_array_is_written_as_the_whole_array_would_be(tmp_path):
    """An array written part by part (the model table's data) is the whole array's entry.

    Same member bytes as np.savez writes for the whole array, the same checksum, mappable;
    parts that do not add up to its shape are refused, and nothing is left behind.
    """
    import zipfile

    whole = np.arange(12.0).reshape(3, 4)
    a, b = tmp_path / 'whole.npz', tmp_path / 'streamed.npz'
    assert cache.save_arrays(a, meta=np.ones(2), data=whole, y_max=0.004)
    parts = cache.Streamed(np.float64, (3, 4), (whole.reshape(-1)[i:i + 5] for i in (0, 5, 10)))
    assert cache.save_arrays(b, meta=np.ones(2), data=parts, y_max=0.004)
    with zipfile.ZipFile(a) as za, zipfile.ZipFile(b) as zb:
        assert sorted(za.namelist()) == sorted(zb.namelist())
        for name in za.namelist():
            assert za.read(name) == zb.read(name), name
    np.savez(tmp_path / 'np.npz', data=whole)
    with zipfile.ZipFile(tmp_path / 'np.npz') as zn, zipfile.ZipFile(b) as zb:
        assert zn.read('data.npy') == zb.read('data.npy')
    for entry in (a, b):   # the checksums as the reader computes them (scalars too)
        z = cache.load_arrays(entry, {'data': (3, 4), 'meta': (2,), 'y_max': ()},
                              mapped=('data',))
        np.testing.assert_array_equal(z['data'], whole)
        assert float(z['y_max']) == 0.004
    short = cache.Streamed(np.float64, (3, 4), [np.zeros(11)])
    with pytest.raises(ValueError, match='bytes given'):
        cache.save_arrays(tmp_path / 'short.npz', data=short)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['np.npz', 'streamed.npz',
                                                          'whole.npz']


def test_mismatched_entries_are_refused(tmp_path, caplog):
    path = tmp_path / 'entry.npz'
    cache.save_arrays(path, a=np.arange(10.0))
    assert cache.load_arrays(path, {'a': (10,)})['a'][9] == 9.0
    assert cache.load_arrays(path, {'a': (12,)}) is None, 'shape other than expected'
    np.savez(path, a=np.arange(10.0))      # the format written before cache.py: no checksum
    assert cache.load_arrays(path, {'a': (10,)}) is None
    cache.save_arrays(path, a=np.arange(10.0))
    assert cache.load_arrays(path, {'a': (10,), 'b': ()}) is None, 'array missing'
    assert len(caplog.records) == 3


def _is_mapped(a):
    """Whether ``a`` is a view of a memory map (the chain of bases ends in an mmap)."""
    import mmap
    while isinstance(a, np.ndarray):
        a = a.base
    return isinstance(a.obj if isinstance(a, memoryview) else a, mmap.mmap)


def test_mapped_array_is_the_file_and_survives_a_rebuild(tmp_path):
    """A mapped array reads the entry's bytes, and survives a rewrite of the entry.

    The rewrite is save_arrays by another process: a new file renamed over the old one, which
    leaves the mapping on the old file intact.
    """
    path = tmp_path / 'entry.npz'
    old, new = np.linspace(0.0, 1.0, 50_000), np.linspace(2.0, 3.0, 50_000)
    assert cache.save_arrays(path, meta=np.arange(6.0), data=old)
    entry = cache.load_arrays(path, {'meta': (6,), 'data': (50_000,)}, mapped=('data',))
    assert _is_mapped(entry['data']) and not _is_mapped(entry['meta'])
    assert type(entry['data']) is np.ndarray, 'numba must see a plain ndarray'
    assert entry['data'].flags.writeable, 'writable: the signature the kernels compiled for'
    assert np.array_equal(entry['data'], old)
    assert cache.save_arrays(path, meta=np.arange(6.0), data=new)   # the concurrent writer
    assert np.array_equal(entry['data'], old)
    again = cache.load_arrays(path, {'meta': (6,), 'data': (50_000,)}, mapped=('data',))
    assert np.array_equal(again['data'], new)


@pytest.fixture(scope='module')
def fig09_cache(tmp_path_factory):
    """Make a private cache root holding the contact and model tables of paper_fig09.yaml."""
    from bogie_sim_ros.physics import model_table
    from bogie_sim_ros.physics.constants import (
        TABLE_N_YAW,
        TABLE_N_YAW_OUTER,
        TABLE_YAW_FINE,
        TABLE_YAW_MAX,
    )
    from bogie_sim_ros.physics.params import load_params_file, resolve_params

    root = tmp_path_factory.mktemp('xdg')
    params = resolve_params(load_params_file(str(CONFIG)))
    # seed the private root with the user's contact tables (keys are content hashes, so a
    # matching one is valid): the model table is then built without solving the geometry
    (root / 'bogie_sim_ros').mkdir()
    for entry in Path(cache.cache_root()).glob('contact_table_*.npz'):
        shutil.copy(entry, root / 'bogie_sim_ros' / entry.name)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv('XDG_CACHE_HOME', str(root))
        # the table as built, in memory (the entry is written, but a save reported as failed
        # makes build_model_table return its own arrays instead of mapping the entry): the
        # tests below damage the entry in place, which a mapping of it would not survive
        real_save = model_table.save_arrays
        mp.setattr(model_table, 'save_arrays', lambda *a, **k: real_save(*a, **k) and False)
        meta, data, _ = model_table.build_model_table(params)
        grid = (0.015, 301, TABLE_YAW_MAX, TABLE_N_YAW, TABLE_YAW_FINE, TABLE_N_YAW_OUTER)
        path = Path(cache.cache_root()) / f'model_table_{model_table._cache_key(params, grid)}.npz'
    assert path.is_file()
    return root, path, params, meta, data


def test_loaded_model_table_gives_the_lookups_of_the_built_one(fig09_cache, monkeypatch):
    """The cached S1002 table, memory-mapped, is the built one.

    The same bytes, and the look-up kernel gives bit-identical values at points spread over the
    grid (no tolerance: the same arithmetic on the same numbers).
    """
    from bogie_sim_ros.physics import contact_geometry as cg
    from bogie_sim_ros.physics import model_table

    root, _, params, meta, data = fig09_cache
    monkeypatch.setenv('XDG_CACHE_HOME', str(root))
    meta2, data2, geometry = model_table.build_model_table(params)
    assert geometry is None, 'loaded from the cache'
    assert _is_mapped(data2) and not _is_mapped(data)
    assert np.array_equal(meta2, meta) and np.array_equal(data2, data)
    rng = np.random.default_rng(17)
    y0, dy, n_y, yaw0, dyaw, n_yaw, yaw_fine, stretch = meta
    y_max, yaw_max = model_table.table_bounds(meta)
    points = np.column_stack([rng.uniform(-y_max, y_max, 200),
                              rng.uniform(-yaw_max, yaw_max, 200)])
    for y, yaw in np.vstack([points, [[0.0, 0.0], [y_max, yaw_max], [2 * y_max, 0.0]]]):
        out = []
        for table in (data, data2):
            values, dz, droll = np.empty(model_table.N_MODEL_FIELDS), np.empty(5), np.empty(5)
            flag = cg.table_lookup_kernel(y, yaw, y0, dy, int(n_y), yaw0, dyaw, int(n_yaw),
                                          table, values, dz, droll, yaw_fine, stretch)
            out.append((flag, values, dz, droll))
        assert out[0][0] == out[1][0]
        for built, loaded in zip(out[0][1:], out[1][1:], strict=True):
            np.testing.assert_array_equal(loaded, built)


def _short_entry(path, meta, data, checksum):
    if checksum:   # a consistent entry of the wrong size: only the shape check catches it
        cache.save_arrays(path, meta=meta, data=data[:1000])
    else:
        np.savez(path, meta=meta, data=data[:1000])


@pytest.mark.parametrize('how', ['empty', 'truncated', 'bit-flipped', 'short', 'short+checksum'])
def test_damaged_model_table_is_rebuilt(fig09_cache, monkeypatch, caplog, how):
    from bogie_sim_ros.physics import model_table

    root, path, params, meta, data = fig09_cache
    monkeypatch.setenv('XDG_CACHE_HOME', str(root))
    if how.startswith('short'):
        _short_entry(path, meta, data, checksum=how.endswith('checksum'))
    else:
        _damage(path, how)
    # a rebuild derives the table (from the stored contact table: no geometry is returned)
    derived = []
    real = model_table._table_data_parts
    monkeypatch.setattr(model_table, '_table_data_parts',
                        lambda tab: derived.append(1) or real(tab))
    with caplog.at_level(logging.WARNING, logger='bogie_sim_ros.cache'):
        meta2, data2, _ = model_table.build_model_table(params)
    assert derived == [1], 'rebuilt'
    assert np.array_equal(meta2, meta) and np.array_equal(data2, data)
    assert [r.name for r in caplog.records] == ['bogie_sim_ros.cache']
    caplog.clear()
    _, data3, geometry = model_table.build_model_table(params)
    assert derived == [1] and geometry is None and np.array_equal(data3, data), \
        'the rebuilt entry is used'
    assert not caplog.records


@pytest.mark.parametrize('how', ['empty', 'truncated', 'bit-flipped', 'short'])
def test_damaged_contact_table_is_rebuilt(tmp_path, caplog, how):
    from bogie_sim_ros.physics import contact_geometry as cg

    # a conical wheel: no contact jumps on this coarse grid (the table refuses two jumps
    # closer than two cells, as S1002's tread/flange jumps are at 2 mm spacing)
    geometry = cg.make_geometry('conical', 'UIC60')
    grid = dict(y_max=0.004, n_y=9, yaw_max=0.01, n_yaw=3, cache_dir=str(tmp_path))
    tab = cg.ContactTable.cached(geometry, **grid)
    (path,) = tmp_path.iterdir()
    if how == 'short':
        np.savez(path, nodes=tab.nodes[:, :2], status=tab.status[:2], y_max=0.004,
                 yaw_max=0.01, jump_y=tab.jump_y, jump_yaw=tab.jump_yaw, nodes_dy=tab.nodes_dy)
    else:
        _damage(path, how)
    with caplog.at_level(logging.WARNING, logger='bogie_sim_ros.cache'):
        tab2 = cg.ContactTable.cached(geometry, **grid)
    assert tab2.build_time > 0.0 and np.array_equal(tab2.data, tab.data)
    assert len(caplog.records) == 1
    assert cg.ContactTable.cached(geometry, **grid).build_time == 0.0


@pytest.mark.parametrize('rows', [1, 2, 3])
def test_model_table_data_made_by_parts_is_the_whole_tables(tmp_path, monkeypatch, rows):
    """The model table's look-up data made a few y node rows at a time is the whole table's.

    (hermite_table_data of the whole table at once, bit for bit: a node's slopes read the
    node values within model_table._SLOPE_REACH of it.) The parts are what build_model_table
    streams to the cache; parts of 1, 2 and 3 rows put every node at a part's edge.
    """
    from bogie_sim_ros.physics import contact_geometry as cg
    from bogie_sim_ros.physics import model_table

    geometry = cg.make_geometry('conical', 'UIC60')
    tab = cg.ContactTable.cached(geometry, y_max=0.004, n_y=9, yaw_max=0.01, n_yaw=3,
                                 cache_dir=str(tmp_path))
    monkeypatch.setattr(model_table, '_ROWS_AT_ONCE', rows)
    parts = list(model_table._table_data_parts(tab))
    assert len(parts) == -(-9 // rows)
    np.testing.assert_array_equal(np.concatenate(parts), tab.data)
    np.testing.assert_array_equal(model_table._table_data(tab), tab.data)


_RUN_SCRIPT = textwrap.dedent('''
    from bogie_sim_ros.physics import Simulation
    sim = Simulation.from_params_file(%r)
    sim.advance(0.05)
    print('time', sim.time)
''')


@pytest.mark.parametrize('checksum', [False, True])
def test_short_model_table_does_not_segfault(fig09_cache, checksum):
    """A short model table is reported and rebuilt; the run goes on.

    Before: exit status 139 (SIGSEGV) in the first step.
    """
    from bogie_sim_ros.physics import _jit

    root, path, _, meta, data = fig09_cache
    _short_entry(path, meta, data, checksum)
    env = dict(os.environ, XDG_CACHE_HOME=str(root), BOGIE_SIM_NUMBA_CACHE_DIR=_jit.CACHE_DIR,
               PYTHONPATH=str(REPO))
    out = subprocess.run([sys.executable, '-c', _RUN_SCRIPT % str(CONFIG)], env=env,
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-2000:]
    assert 'time' in out.stdout
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and str(path) in lines[0], out.stderr


# ------------------------------------------------------------------------------------ numba
_KERNEL = textwrap.dedent('''
    from bogie_sim_ros.physics._jit import njit


    @njit
    def twice_plus_one(x):
        return 2.0 * x + 1.0


    print(twice_plus_one(3.0))
''')


@pytest.mark.parametrize('target, how', [('nbc', 'truncated'), ('nbc', 'empty'),
                                         ('nbc', 'bit-flipped'), ('nbi', 'truncated'),
                                         ('nbi', 'empty')])
def test_damaged_numba_cache_recompiles(tmp_path, target, how):
    """A damaged numba file is one line and a recompile; the next start is silent.

    Before: a truncated .nbc raised EOFError or UnpicklingError (a damaged one an LLVM
    bitcode error) at every start.
    """
    pytest.importorskip('numba')
    (tmp_path / 'kern.py').write_text(_KERNEL)
    env = dict(os.environ, PYTHONPATH=f'{REPO}{os.pathsep}{tmp_path}',
               BOGIE_SIM_NUMBA_CACHE_DIR=str(tmp_path / 'numba'),
               BOGIE_SIM_SHIPPED_KERNELS='0')   # this kernel's files alone in the folder
    env.pop('BOGIE_SIM_DISABLE_JIT', None)
    env.pop('NUMBA_DISABLE_JIT', None)

    def run():
        out = subprocess.run([sys.executable, str(tmp_path / 'kern.py')], env=env,
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0 and out.stdout.strip() == '7.0', out.stderr[-2000:]
        return [ln for ln in out.stderr.splitlines() if ln.strip()]

    assert run() == []
    (entry,) = (tmp_path / 'numba').rglob(f'*.{target}')
    _damage(entry, how)
    lines = run()
    assert len(lines) == 1 and 'cache entry' in lines[0], lines
    assert run() == [], 'the entry was written again'


@pytest.mark.parametrize('how', ['under a file', 'NUMBA_CACHE_DIR under a file'])
def test_unwritable_numba_cache_compiles_in_memory(tmp_path, how):
    """An unusable cache folder: one warning, kernels in memory, nothing beside the sources.

    numba, whose own cache folder is unwritable, falls back to ``__pycache__`` beside the
    source: an edit of a module the kernel calls then left stale machine code running.
    The folder is made unusable by putting it below a regular file (mkdir fails with
    ENOTDIR for root too, where a read-only mode would not stop root).
    """
    pytest.importorskip('numba')
    src = tmp_path / 'src'
    src.mkdir()
    (src / 'kern.py').write_text(_KERNEL)
    (tmp_path / 'a_file').write_text('')
    env = dict(os.environ, PYTHONPATH=f'{REPO}{os.pathsep}{src}')
    for name in ('BOGIE_SIM_DISABLE_JIT', 'NUMBA_DISABLE_JIT', 'BOGIE_SIM_NUMBA_CACHE_DIR',
                 'NUMBA_CACHE_DIR'):
        env.pop(name, None)
    if how == 'under a file':
        env['BOGIE_SIM_NUMBA_CACHE_DIR'] = str(tmp_path / 'a_file' / 'numba')
    else:
        env['NUMBA_CACHE_DIR'] = str(tmp_path / 'a_file' / 'numba')
    for _ in range(2):
        out = subprocess.run([sys.executable, str(src / 'kern.py')], env=env, cwd=tmp_path,
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0 and out.stdout.strip() == '7.0', out.stderr[-2000:]
        lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and 'compiled in memory' in lines[0], lines
    written = [p for p in src.rglob('*') if p.suffix in ('.nbi', '.nbc')]
    assert written == [], 'numba wrote kernels beside the sources'


def test_numba_cache_serves_a_copy_of_the_package_elsewhere(package_copy, tmp_path):
    """Compiled kernels are found by the same sources installed at another path.

    numba names a source file's cache folder by its absolute folder: another clone or a
    reinstall compiled everything again. Two copies of the package at two paths share one
    cache folder here: the first compiles (a miss), the second loads (a hit).
    """
    other = tmp_path / 'elsewhere' / 'bogie_sim_ros'
    shutil.copytree(package_copy, other)
    code = ('from bogie_sim_ros.physics.contact_table import yaw_of_u as f\n'
            'f(0.1, 0.05, 1.0)\n'
            'print(sum(f.stats.cache_hits.values()), sum(f.stats.cache_misses.values()))\n')
    counts = []
    for copy in (package_copy, other):
        env = dict(os.environ, PYTHONPATH=str(copy.parent),
                   BOGIE_SIM_NUMBA_CACHE_DIR=str(tmp_path / 'numba'),
                   BOGIE_SIM_SHIPPED_KERNELS='0')   # the first copy compiles
        env.pop('BOGIE_SIM_DISABLE_JIT', None)
        env.pop('NUMBA_DISABLE_JIT', None)
        out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                             env=env, cwd=str(tmp_path), timeout=300, check=True)
        counts.append(out.stdout.split())
    assert counts == [['0', '1'], ['1', '0']], counts
