"""The contact tables shipped with the package: which ones, and how they are rebuilt.

A first start needs the contact table of its profile set; building one solves the contact
constraints at every node of the grid (minutes of CPU, plus the compile of the solver). The
profile sets of the shipped parameter files (``config/*.yaml``, the default parameters
included) are therefore shipped as package data: each table is the exact cache entry
(:meth:`contact_table.ContactTable.cached`) compressed with xz, under its cache key, in
:data:`contact_table.SHIPPED_DIR`. The key hashes the sources of the builder, so a shipped
table is only ever used by the sources that made it; after an edit of the contact geometry the
key changes, the table is built as for any other profile set, and ``test_shipped_tables`` says
that the shipped ones are stale. Rebuild them with::

    python -m bogie_sim_ros.physics.shipped_tables [CONFIG_DIR]

This module is not imported by the simulation (the look-up is in contact_table.py).
"""
import glob
import lzma
import os
import sys
import tempfile

from .cache import save_arrays
from .contact_table import SHIPPED_DIR, ContactTable
from .errors import ConfigError
from .model_table import _profiles, geometry_from_params
from .params import load_params_file, resolve_params

__all__ = ['profile_sets', 'shipped_name', 'write_shipped']

#: Parameters that decide the contact table (model_table's geometry; conicity only counts for
#: the conical wheel).
GEOMETRY_PARAMS = ('wheel_profile', 'rail_profile', 'rail_inclination', 'wheel_radius',
                   'track_gauge', 'flange_back_spacing', 'conicity')


def profile_sets(config_dir):
    """Return {geometry parameter tuple: [files using it]} of ``config_dir``'s parameter files.

    The default parameters (no file) count as the file ``'(defaults)'``.
    """
    sets = {}
    files = [None, *sorted(glob.glob(os.path.join(os.fspath(config_dir), '*.yaml')))]
    for path in files:
        try:
            p = resolve_params({} if path is None else load_params_file(path))
        except ConfigError:
            continue   # not a node's parameter file (the WSP test's programme)
        key = tuple(p[k] for k in GEOMETRY_PARAMS)
        if p['wheel_profile'] != 'conical':
            key = (*key[:-1], None)
        sets.setdefault(key, []).append('(defaults)' if path is None
                                        else os.path.basename(path))
    return sets


def _params_of(key):
    p = dict(zip(GEOMETRY_PARAMS, key, strict=True))
    if p['conicity'] is None:
        p['conicity'] = resolve_params({})['conicity']   # not read for this wheel
    return p


def shipped_name(key) -> str:
    """File name (in SHIPPED_DIR) of the shipped table of a :func:`profile_sets` key."""
    from .contact_geometry import geometry_digest

    p = _params_of(key)
    digest = geometry_digest(*_profiles(p), p['track_gauge'], p['flange_back_spacing'],
                             p['wheel_radius'])
    return f'contact_table_{ContactTable.cache_key(digest)}.npz.xz'


def write_shipped(config_dir, out_dir=SHIPPED_DIR, say=print):
    """Build the table of every profile set of ``config_dir`` into ``out_dir``; drop the rest."""
    os.makedirs(out_dir, exist_ok=True)
    wanted = {}
    for key, files in profile_sets(config_dir).items():
        name = shipped_name(key)
        wanted[name] = files
        target = os.path.join(out_dir, name)
        if os.path.exists(target):
            say(f'{name}: up to date ({", ".join(files)})')
            continue
        say(f'{name}: building ({", ".join(files)})')
        tab = ContactTable.build(geometry_from_params(_params_of(key)))
        with tempfile.TemporaryDirectory() as tmp:
            entry = os.path.join(tmp, 'entry.npz')
            save_arrays(entry, nodes=tab.nodes, status=tab.status, y_max=tab.y_max,
                        yaw_max=tab.yaw_max, jump_y=tab.jump_y, jump_yaw=tab.jump_yaw,
                        nodes_dy=tab.nodes_dy)
            with open(entry, 'rb') as src, lzma.open(target + '.tmp', 'wb', preset=9) as dst:
                dst.write(src.read())
        os.replace(target + '.tmp', target)
    for old in glob.glob(os.path.join(out_dir, 'contact_table_*.npz.xz')):
        if os.path.basename(old) not in wanted:
            say(f'{os.path.basename(old)}: removed (no shipped file uses it)')
            os.unlink(old)
    return wanted


if __name__ == '__main__':
    here = os.path.dirname(os.path.abspath(__file__))
    write_shipped(sys.argv[1] if len(sys.argv) > 1
                  else os.path.join(here, '..', '..', 'config'))
