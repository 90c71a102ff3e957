"""The contact tables shipped with the package (physics/shipped_tables.py).

* Every profile set of the shipped parameter files has its table, under the key of the current
  sources (the key hashes the builder's sources: a stale table is never used, only slower).
* A shipped table is the builder's: yaw columns rebuilt here equal the shipped ones to the
  contact solver's tolerance.
* A first start with an empty cache uses it: no contact solve, no table build.
* A damaged shipped entry is reported and the table built, as for a damaged cache entry.
"""
import logging
import lzma
import os
from pathlib import Path

import numpy as np
import pytest

from bogie_sim_ros.physics import cache
from bogie_sim_ros.physics import contact_geometry as cg
from bogie_sim_ros.physics import contact_table as ct
from bogie_sim_ros.physics import model_table as mt
from bogie_sim_ros.physics.contact_fields import N_FIELDS
from bogie_sim_ros.physics.params import resolve_params
from bogie_sim_ros.physics.shipped_tables import profile_sets, shipped_name

REPO = Path(__file__).resolve().parents[1]
SHAPES = {'nodes': (N_FIELDS, -1, -1), 'status': (-1, -1), 'y_max': (), 'yaw_max': (),
          'jump_y': (2, -1, -1), 'jump_yaw': (2, -1, -1), 'nodes_dy': (N_FIELDS, -1, -1)}


def test_every_profile_set_of_the_shipped_files_has_its_table():
    sets = profile_sets(REPO / 'config')
    # the default profile set, the four-axle vehicle's wheels (r0 0.46 m), the paper's profile
    assert len(sets) == 3, sets
    wanted = {shipped_name(key): files for key, files in sets.items()}
    missing = {n: f for n, f in wanted.items()
               if not os.path.isfile(os.path.join(ct.SHIPPED_DIR, n))}
    assert not missing, (f'shipped contact tables missing or stale (the contact geometry '
                         f'sources changed?) for {missing}: run python -m '
                         f'bogie_sim_ros.physics.shipped_tables')
    extra = set(os.listdir(ct.SHIPPED_DIR)) - set(wanted)
    assert not extra, f'shipped tables no parameter file uses: {extra}'


def _unpacked(tmp_path, name):
    path = tmp_path / name.removesuffix('.xz')
    z = cache.unpack_entry(os.path.join(ct.SHIPPED_DIR, name), path, SHAPES)
    assert z is not None
    return z


@pytest.mark.parametrize('set_index', [0, 2], ids=['S1002', 'paper_profile'])
def test_shipped_table_is_the_builders(tmp_path, set_index):
    """Columns rebuilt with the builder's own solve equal the shipped ones.

    Tolerance: the Newton-Raphson stops at 1e-11 m (contact_solver._TOL_GAP); a different
    machine's compiled solver may stop at another iterate inside it. The node values are
    positions (m), angles (rad), radii and curvatures: 1e-9 absolute, 1e-9 relative covers
    that. The y-derivatives are differences over 4 um: 1e-11 m / 4e-6 m ~ 3e-6, so 1e-5.
    """
    key = list(profile_sets(REPO / 'config'))[set_index]
    z = _unpacked(tmp_path, shipped_name(key))
    p = resolve_params(dict(zip(('wheel_profile', 'rail_profile', 'rail_inclination',
                                 'wheel_radius', 'track_gauge', 'flange_back_spacing'),
                                key[:6], strict=True)))
    geometry = mt.geometry_from_params(p)
    n_y, n_yaw = z['status'].shape
    ys = np.linspace(-ct.TABLE_Y_MAX, ct.TABLE_Y_MAX, n_y)
    yaw_fine, n_outer = ct._yaw_zones(ct.TABLE_YAW_MAX, n_yaw, None, None)
    ps = ct.yaw_nodes(ct.TABLE_YAW_MAX, n_yaw, yaw_fine, n_outer)
    for j in (0, n_yaw // 2, n_yaw // 2 + 7, n_yaw - 1):   # both ends, centre, in the core
        nodes = np.empty((N_FIELDS, n_y))
        status = np.zeros(n_y, np.int8)
        branch = np.empty((n_y, 7))
        nodes_dy = np.empty((N_FIELDS, n_y))
        ct._solve_column(geometry, ys, ps[j], nodes, status, branch, nodes_dy)
        np.testing.assert_array_equal(status, z['status'][:, j])
        np.testing.assert_allclose(nodes, z['nodes'][:, :, j], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(nodes_dy, z['nodes_dy'][:, :, j], rtol=1e-9, atol=1e-5)


def test_first_start_uses_the_shipped_table(tmp_path, monkeypatch):
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path))

    def refused(*args, **kwargs):
        raise AssertionError('a contact solve on a first start with a shipped profile set')

    monkeypatch.setattr(cg.ContactTable, 'build', refused)
    monkeypatch.setattr(cg.WheelsetGeometry, '__init__', refused)
    meta, data, geometry = mt.build_model_table(resolve_params({}))
    assert geometry is None
    assert data.shape == (int(meta[2]) * int(meta[5]) * 9, mt.N_MODEL_FIELDS)
    names = os.listdir(tmp_path / 'bogie_sim_ros')
    assert any(n.startswith('contact_table_') for n in names), names   # unpacked once
    assert any(n.startswith('model_table_') for n in names), names


def _packed_entry(tmp_path):
    entry = tmp_path / 'entry.npz'
    cache.save_arrays(entry, a=np.arange(1000.0))
    packed = tmp_path / 'entry.npz.xz'
    packed.write_bytes(lzma.compress(entry.read_bytes()))
    entry.unlink()
    return packed


def test_packed_entry_unpacks_into_the_cache(tmp_path):
    packed = _packed_entry(tmp_path)
    target = tmp_path / 'cache' / 'x.npz'
    z = cache.unpack_entry(packed, target, {'a': (1000,)})
    np.testing.assert_array_equal(z['a'], np.arange(1000.0))
    assert target.is_file()
    assert cache.unpack_entry(tmp_path / 'absent.npz.xz', target, {'a': (1000,)}) is None


@pytest.mark.parametrize('how', ['truncated', 'bit_flipped'])
def test_damaged_packed_entry_is_reported_and_absent(tmp_path, caplog, how):
    packed = _packed_entry(tmp_path)
    blob = bytearray(packed.read_bytes())
    if how == 'truncated':
        blob = blob[:len(blob) // 2]
    else:
        blob[len(blob) // 2] ^= 0x10
    packed.write_bytes(bytes(blob))
    target = tmp_path / 'cache' / 'x.npz'
    with caplog.at_level(logging.WARNING, logger='bogie_sim_ros.cache'):
        assert cache.unpack_entry(packed, target, {'a': (1000,)}) is None
    assert len(caplog.records) == 1, caplog.text
    assert 'unusable' in caplog.text
    assert not target.exists()
    assert not list(target.parent.glob('*tmp*'))    # nothing left half-written


def test_packed_entry_with_an_unwritable_cache_still_loads(tmp_path, caplog):
    packed = _packed_entry(tmp_path)
    ro = tmp_path / 'ro'
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if os.access(ro, os.W_OK):
            pytest.skip('running as a user who can write anywhere')
        with caplog.at_level(logging.WARNING, logger='bogie_sim_ros.cache'):
            z = cache.unpack_entry(packed, ro / 'x.npz', {'a': (1000,)})
        np.testing.assert_array_equal(z['a'], np.arange(1000.0))
        assert not caplog.records
    finally:
        ro.chmod(0o700)
