"""The one cache scheme of the numeric core: keys from the sources, entries that check themselves.

Three things are kept on disk between runs, all under :func:`cache_root`
(``$XDG_CACHE_HOME/bogie_sim_ros`` or ``~/.cache/bogie_sim_ros``):

* ``contact_table_<key>.npz`` - the contact geometry on its (y, yaw) grid
  (:meth:`contact_geometry.ContactTable.cached`);
* ``model_table_<key>.npz`` - that table with the contact mechanics appended
  (:func:`model_table.build_model_table`);
* ``numba/<digest>/`` - numba's compiled kernels (:mod:`._jit`).

Keys. A cached result is only as valid as the code that made it, so every key contains a hash
of that code: :func:`source_digest` follows the imports of the modules named, recursively,
through the package, and hashes each file found with its path inside the package. An edit, a
renamed or moved module, or a new module that the code imports all change the key; a module
that the code does not import (the ROS node, say) does not. :func:`tree_digest` hashes every
file below a folder (numba's folder: every kernel module of the core, present or future).

Entries. :func:`save_arrays` writes an npz atomically with a format version and a SHA-256 of
the arrays; :func:`load_arrays` checks the version, the checksum and the shapes the caller
expects before anything reads the data (the checksum once per file: a verified file is
recorded beside it by its identity, and trusted while it is unchanged). Whatever is wrong with
an entry (empty, truncated,
bit-flipped, from an older format, arrays of the wrong shape: a short table once made the
look-up kernel read past its end and segfault) is reported in one line on the
``bogie_sim_ros.cache`` logger, the file is removed and ``None`` is returned, so the caller
rebuilds. numba's own files get the same treatment in :class:`CheckedFunctionCache`.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
import contextlib
import hashlib
import logging
import lzma
import math
import mmap
import os
from pathlib import Path
import re
import shutil
import struct
import tempfile
import time
import zipfile

import numpy as np

__all__ = [
    'FORMAT_VERSION',
    'Streamed',
    'cache_root',
    'discard_partial_writes',
    'load_arrays',
    'report_damaged',
    'save_arrays',
    'source_digest',
    'source_files',
    'tree_digest',
    'unpack_entry',
    'writing',
]

# Version of the entry layout written by save_arrays (not of the physics: the sources are hashed).
FORMAT_VERSION = 1
#: s since its last write after which a verified entry's checksum is recorded (load_arrays).
VERIFY_AGE = 1.0
_PACKAGE_DIR = Path(__file__).resolve().parents[1]      # .../bogie_sim_ros
_PACKAGE = _PACKAGE_DIR.name
_log = logging.getLogger('bogie_sim_ros.cache')


def cache_root() -> str:
    """Return the folder of every cache of the package.

    ``$XDG_CACHE_HOME/bogie_sim_ros`` (XDG base directory specification) or
    ``~/.cache/bogie_sim_ros``.
    """
    base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    return os.path.join(base, 'bogie_sim_ros')


def report_damaged(path: str | os.PathLike, reason: str) -> None:
    """Say in one line that a cache entry is unusable and will be rebuilt."""
    _log.warning('bogie_sim_ros: cache entry %s is unusable (%s); rebuilding it',
                 os.fspath(path), reason)


# Temporary files this process is writing, to be renamed into place: a process that must leave
# at once (a signal during a first start) removes them instead of leaving orphans behind.
_partial: set[str] = set()


@contextlib.contextmanager
def writing(tmp: str):
    """Around the writing of the temporary file ``tmp`` and its rename into place.

    Whatever interrupts the block (an OSError, a KeyboardInterrupt) removes ``tmp`` and goes on;
    :func:`discard_partial_writes` removes it too while the block runs.
    """
    _partial.add(tmp)
    try:
        yield tmp
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    finally:
        _partial.discard(tmp)


def discard_partial_writes() -> None:
    """Remove the temporary files of the writes under way (before an immediate exit)."""
    for tmp in list(_partial):
        with contextlib.suppress(OSError):
            os.unlink(tmp)


# ------------------------------------------------------------------------------------- keys
def _module_file(name: str, package_dir: Path) -> Path | None:
    """File of module ``name`` (dotted, starting with the package name) below ``package_dir``."""
    parts = name.split('.')
    if parts[0] != _PACKAGE:
        return None
    base = package_dir.joinpath(*parts[1:])
    for candidate in (base.with_suffix('.py'), base / '__init__.py'):
        if candidate.is_file():
            return candidate
    return None


# Import statements, at any indentation (function-level imports count: the core imports scipy
# and friends lazily). A regular expression rather than ast.parse, which costs ~50 ms at every
# start for the core's files; a line inside a docstring that reads like an import can only add
# a file to the hash (a needless rebuild), never drop one.
_IMPORT = re.compile(r'^[ \t]*(?:from[ \t]+(\.*)([\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n#]*)'
                     r'|import[ \t]+([^\n#]+))', re.MULTILINE)


def _imports(path: Path, module: str, is_package: bool) -> set[str]:
    """Return the dotted names of everything ``path`` imports.

    ``from . import x`` gives both the package and ``package.x``: the names may be modules.
    """
    package = module if is_package else module.rpartition('.')[0]
    found = set()
    for dots, name, names, plain in _IMPORT.findall(path.read_text(encoding='utf-8')):
        if plain:
            found.update(part.split()[0] for part in plain.split(',') if part.strip())
            continue
        if dots:
            base = package.split('.')
            base = '.'.join(base[:len(base) - (len(dots) - 1)] + ([name] if name else []))
        else:
            base = name
        found.add(base)
        for part in names.strip('()').replace('\n', ' ').split(','):
            if part.strip():
                found.add(f'{base}.{part.split()[0]}')
    return found


def source_files(*modules: str, package_dir: str | os.PathLike | None = None) -> list[Path]:
    """Return the source files behind ``modules``.

    ``modules`` are dotted names such as ``'bogie_sim_ros.physics.model_table'``; the files are
    theirs, those of every package module they import, recursively, and the ``__init__.py`` of
    each package on the way (it runs on import).

    ``package_dir`` is the folder of the ``bogie_sim_ros`` package to read (default: this one;
    a test passes a copy). Sorted, without duplicates.
    """
    root = Path(package_dir) if package_dir is not None else _PACKAGE_DIR
    seen: dict[str, Path] = {}
    todo = list(modules)
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        path = _module_file(name, root)
        if path is None:
            continue
        seen[name] = path
        parts = name.split('.')
        todo.extend('.'.join(parts[:k]) for k in range(1, len(parts)))
        todo.extend(_imports(path, name, path.name == '__init__.py'))
    return sorted(set(seen.values()))


def _hash_files(files: Iterable[Path], root: Path) -> str:
    h = hashlib.sha256()
    for path in files:
        # the path inside the package is hashed too: a moved module changes the key
        h.update(path.relative_to(root).as_posix().encode() + b'\0')
        h.update(hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()


def source_digest(*modules: str, package_dir: str | os.PathLike | None = None,
                  data: Iterable[str | os.PathLike] = ()) -> str:
    """Hash the :func:`source_files` of ``modules`` and every file below the folders ``data``.

    ``data`` holds what the code reads besides its sources (profile tables, for example).
    Returns the SHA-256 in hex.
    """
    root = Path(package_dir) if package_dir is not None else _PACKAGE_DIR
    files = source_files(*modules, package_dir=root)
    for folder in data:
        files += sorted(p for p in Path(folder).rglob('*')
                        if p.is_file() and '__pycache__' not in p.parts)
    return _hash_files(files, root.parent)


def tree_digest(folder: str | os.PathLike, suffixes: tuple[str, ...] = ('.py',)) -> str:
    """Hash every file ending in ``suffixes`` below ``folder``, recursively, with its path.

    The paths are relative to ``folder``; returns the SHA-256 in hex.
    """
    folder = Path(folder)
    files = sorted(p for p in folder.rglob('*')
                   if p.is_file() and p.name.endswith(suffixes) and '__pycache__' not in p.parts)
    return _hash_files(files, folder)


# ---------------------------------------------------------------------------------- entries
def _checksum_update(h, name: str, dtype: np.dtype, shape: tuple, chunks: Iterable) -> None:
    h.update(f'{name}\0{dtype.str}\0{shape}\0'.encode())
    for chunk in chunks:
        h.update(chunk)


class Streamed:
    """An array that :func:`save_arrays` writes part by part, never whole in memory.

    ``parts`` yields arrays whose elements, in C order one after the other, are the array's
    (``dtype``, ``shape``); each part is made when it is written.
    """

    def __init__(self, dtype, shape, parts: Iterable[np.ndarray]):
        self.dtype, self.shape, self.parts = np.dtype(dtype), tuple(int(n) for n in shape), parts


def _write_member(zf: zipfile.ZipFile, name: str, a: Streamed, h) -> None:
    """Write ``a`` as the stored member ``name.npy`` (as np.savez does); hash it into ``h``.

    The member is what ``np.lib.format.write_array`` writes for the whole array: the header of
    its dtype and shape, then its bytes.
    """
    expected = math.prod(a.shape) * a.dtype.itemsize
    # as the reader hashes it (_read_entry: np.ascontiguousarray makes a 0-d array 1-d), its
    # bytes below as they are written
    _checksum_update(h, name, a.dtype, a.shape or (1,), ())
    with zf.open(f'{name}.npy', 'w', force_zip64=True) as fid:
        np.lib.format.write_array_header_1_0(
            fid, {'descr': np.lib.format.dtype_to_descr(a.dtype), 'fortran_order': False,
                  'shape': a.shape})
        written = 0
        for part in a.parts:
            raw = np.ascontiguousarray(part, dtype=a.dtype).reshape(-1).view(np.uint8)
            h.update(raw)
            fid.write(raw.data)
            written += raw.size
    if written != expected:
        raise ValueError(f'cache entry array {name!r}: {written} bytes given, {expected} '
                         f'for its shape {a.shape}')


def save_arrays(path: str | os.PathLike, **arrays: np.ndarray | Streamed) -> bool:
    """Write ``arrays`` to the npz ``path`` with the format version and their checksum.

    Uncompressed (as ``np.savez``: every array is a stored ``.npy`` member, which
    :func:`load_arrays` can memory-map); a :class:`Streamed` array is written a part at a
    time. Atomic (a temporary file renamed into place): a concurrent reader sees the old entry
    or the new one, never half of one, and a process that has mapped the old entry keeps
    reading the old file (the rename never writes into it). Returns False if the folder is
    not writable (a read-only cache only makes the next start slower).
    """
    path = os.fspath(path)
    arrays = {k: v if isinstance(v, Streamed) else Streamed(np.asarray(v).dtype,
                                                            np.shape(v), [np.asarray(v)])
              for k, v in arrays.items()}
    for name, a in arrays.items():
        if a.dtype.hasobject:
            # np.lib.format would pickle it and load_arrays (no pickles) would refuse it
            raise TypeError(f'cache entry array {name!r} has dtype object (None or mixed?)')
    tmp = f'{path}.{os.getpid()}.tmp.npz'
    try:
        os.makedirs(os.path.dirname(path) or '.', exist_ok=True)
        with writing(tmp):
            h = hashlib.sha256()
            with zipfile.ZipFile(tmp, 'w', zipfile.ZIP_STORED, allowZip64=True) as zf:
                for name in sorted(arrays):   # the order of the checksum (_checksum)
                    _write_member(zf, name, arrays[name], h)
                for name, value in (('_format', np.int64(FORMAT_VERSION)),
                                    ('_checksum', np.array(h.hexdigest()))):
                    with zf.open(f'{name}.npy', 'w', force_zip64=True) as fid:
                        np.lib.format.write_array(fid, np.asarray(value), allow_pickle=False)
            # on disk before the rename: a crash leaves the old entry or the whole new one,
            # and clean pages can be dropped from the page cache by a reader that maps it
            with open(tmp, 'rb') as written:
                os.fsync(written.fileno())
            os.replace(tmp, path)
        return True
    except OSError:
        return False


_CHUNK = 1 << 20   # bytes read at a time while checksumming a mapped array


def _member_array_offset(f, info: zipfile.ZipInfo) -> tuple[int, np.dtype, tuple, bool]:
    """Return the file offset of the array data of the stored ``.npy`` member ``info``.

    Also its dtype, shape and Fortran order. Zip local file header (PKWARE APPNOTE.TXT 4.3.7):
    30 bytes, then the name and the extra field; then the .npy header (numpy.lib.format).
    """
    if info.compress_type != zipfile.ZIP_STORED:
        raise ValueError(f'member {info.filename} is compressed')
    f.seek(info.header_offset)
    header = f.read(30)
    if len(header) != 30 or header[:4] != b'PK\x03\x04':
        raise ValueError(f'member {info.filename}: bad local header')
    name_len, extra_len = struct.unpack('<HH', header[26:30])
    f.seek(info.header_offset + 30 + name_len + extra_len)
    version = np.lib.format.read_magic(f)
    read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                   else np.lib.format.read_array_header_2_0)
    shape, fortran, dtype = read_header(f)
    return f.tell(), dtype, shape, fortran


def _file_chunks(f, nbytes: int, name: str):
    """Yield the next ``nbytes`` bytes of ``f`` in chunks; ValueError if the file ends first."""
    while nbytes > 0:
        chunk = f.read(min(nbytes, _CHUNK))
        if not chunk:
            raise ValueError(f'array {name!r} is truncated')
        nbytes -= len(chunk)
        yield chunk


def _file_identity(st: os.stat_result) -> str:
    """Return what tells one file's content from another's without reading it.

    Device, inode, size, and the modification and status-change times (ns): an entry is
    replaced by a rename (another inode), and a write into a file moves its ctime, which no
    program can set back.
    """
    return f'{st.st_dev}:{st.st_ino}:{st.st_size}:{st.st_mtime_ns}:{st.st_ctime_ns}'


def _verified_path(path: str) -> str:
    return f'{path}.verified'


def _verified_checksum(path: str, identity: str) -> str | None:
    """Return the checksum recorded when the file of ``identity`` at ``path`` was verified.

    None if it was not (no record, or the record of another file or of a changed one).
    """
    try:
        with open(_verified_path(path), encoding='ascii') as f:
            recorded, checksum = f.read().split()
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    return checksum if recorded == identity else None


def _record_verified(path: str, identity: str, checksum: str) -> None:
    """Record that the file of ``identity`` at ``path`` has the right ``checksum`` (atomic).

    A later load then maps the entry without reading it through; a cache folder that is not
    writable only keeps every load verifying.
    """
    tmp = f'{_verified_path(path)}.{os.getpid()}.tmp'
    try:
        with writing(tmp):
            with open(tmp, 'w', encoding='ascii') as f:
                f.write(f'{identity} {checksum}\n')
            os.replace(tmp, _verified_path(path))
    except OSError:
        pass


def _open_entry(path: str, random_access: bool):
    """Open ``path`` for reading; with ``random_access``, drop its cached pages, read-ahead off.

    Dropped: those no process maps (:func:`_read_entry` says why).
    """
    f = open(path, 'rb')
    if random_access and hasattr(os, 'posix_fadvise'):
        os.posix_fadvise(f.fileno(), 0, 0, os.POSIX_FADV_DONTNEED)
        os.posix_fadvise(f.fileno(), 0, 0, os.POSIX_FADV_RANDOM)
    return f


def _read_entry(path: str, mapped: Iterable[str]) -> tuple[dict[str, np.ndarray], str,
                                                            os.stat_result, bool]:
    """Arrays of the entry (those named in ``mapped`` memory-mapped), checksum, stat, recorded.

    The stat is that of the file read (:func:`_file_identity`). A file this process or an
    earlier one verified already (:func:`_verified_checksum`; ``recorded`` True) is not read
    through again: the checksum returned is the one recorded when it was verified.

    A mapped array is checksummed by reading the file, not through its mapping, so that the
    process's resident set holds only the pages the simulation touches later (``ps -o rss``
    counts a mapped page once touched). Two kernel behaviours would otherwise map far more:
    a file read sequentially sits in the page cache as large folios (up to MBs), and a fault
    on a mapped page maps its whole folio (the S1002 table, whose look-up touches 4 nodes in
    each of 65 fields spread over 85 MB, was then 73 MB resident after one look-up). So the
    file's unmapped cached pages are dropped first (POSIX_FADV_DONTNEED) and read back without
    read-ahead (POSIX_FADV_RANDOM: small folios), and the mapping is MADV_RANDOM: a fault
    maps the 64 KB fault-around window (7 MB after 119 touches one field apart, measured).
    """
    mapped = set(mapped)
    content, h = {}, hashlib.sha256()
    # every read through this one descriptor: another one would read ahead at full size
    with _open_entry(path, random_access=bool(mapped)) as f, zipfile.ZipFile(f) as zf:
        st = os.fstat(f.fileno())
        verified = _verified_checksum(path, _file_identity(st))
        if verified is not None:
            h = None   # verified before: the checksum is not computed again
        infos = {i.filename[:-4]: i for i in zf.infolist() if i.filename.endswith('.npy')}
        whole_file = None
        for name in sorted(infos):
            if name not in mapped or name.startswith('_'):
                with zf.open(infos[name]) as member:
                    content[name] = np.lib.format.read_array(member, allow_pickle=False)
                if h is not None and not name.startswith('_'):
                    a = np.ascontiguousarray(content[name])
                    _checksum_update(h, name, a.dtype, a.shape, [a.reshape(-1).view(np.uint8)])
                continue
            offset, dtype, shape, fortran = _member_array_offset(f, infos[name])
            if dtype.hasobject or fortran:
                raise ValueError(f'array {name!r} is not a plain C-order array')
            count = math.prod(shape)
            if h is not None:
                f.seek(offset)
                _checksum_update(h, name, dtype, shape,
                                 _file_chunks(f, dtype.itemsize * count, name))
            if whole_file is None:
                # ACCESS_COPY (a private copy-on-write map): writable, so numba types the array
                # as the ordinary one it compiled the kernels for; a write stays in this process
                whole_file = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_COPY)
                if hasattr(whole_file, 'madvise'):
                    whole_file.madvise(mmap.MADV_RANDOM)
            # a plain ndarray (numba sees an ndarray), whose base keeps the map open
            content[name] = np.frombuffer(whole_file, dtype=dtype, count=count,
                                          offset=offset).reshape(shape)
    if h is None:
        return content, verified, st, True
    return content, h.hexdigest(), st, False


def load_arrays(path: str | os.PathLike, shapes: Mapping[str, tuple[int, ...]],
                mapped: Iterable[str] = (), remember: bool = True) -> dict[str, np.ndarray] | None:
    """Read a :func:`save_arrays` entry; None if it is absent or unusable.

    ``shapes`` names every array the caller will read with its expected shape (``()`` for a
    scalar); a dimension given as -1 is not checked. An entry that cannot be read, has another
    format version, a wrong checksum or an array of another shape is reported
    (:func:`report_damaged`) and removed.

    The arrays named in ``mapped`` are memory-mapped from the file instead of read: only the
    pages used count in the resident set. The file is never written in place (save_arrays
    renames a new file over it), so a mapping stays valid while other processes rebuild the
    entry; a file truncated in place under a mapping would raise SIGBUS on the next read of a
    lost page.

    The checksum is computed at the first load of a file (reading it through: a model table
    is over 100 MB) and, with ``remember``, recorded beside it (``<entry>.verified``, with the
    file's identity: :func:`_file_identity`; only for a file last written more than
    :data:`VERIFY_AGE` ago). A later load of the same, unchanged file trusts that record and
    reads only what it does not map; a replaced or rewritten file is verified again.
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        return None
    try:
        # any exception while reading a cache file means a damaged file (zipfile, zlib,
        # pickle-free npy header parsing and OS errors all raise different types)
        content, digest, st, recorded = _read_entry(path, mapped)
        reason = _check(content, shapes, digest)
    except Exception as exc:  # noqa: BLE001 - whatever a damaged file raises: rebuild it
        reason = f'{type(exc).__name__}: {exc}'.splitlines()[0]
    if reason is None:
        # only a file last written VERIFY_AGE ago: a write into it after the record then has
        # a later mtime even where the file system's clock is coarse (a few ms)
        if remember and not recorded and time.time_ns() - st.st_mtime_ns > VERIFY_AGE * 1e9:
            _record_verified(path, _file_identity(st), digest)
        return {k: content[k] for k in shapes}
    report_damaged(path, reason)
    for name in (path, _verified_path(path)):
        with contextlib.suppress(OSError):
            os.unlink(name)
    return None


def _check(content: Mapping[str, np.ndarray], shapes: Mapping[str, tuple[int, ...]],
           digest: str) -> str | None:
    """Say why ``content`` is not a valid entry with arrays of ``shapes``, or return None.

    ``digest`` is the checksum of its arrays, as read.
    """
    if '_format' not in content or int(content['_format']) != FORMAT_VERSION:
        return f'not cache format {FORMAT_VERSION}'
    arrays = {k: v for k, v in content.items() if not k.startswith('_')}
    if str(content.get('_checksum', '')) != digest:
        return 'checksum mismatch'
    for name, shape in shapes.items():
        if name not in arrays:
            return f'no array {name!r}'
        got = arrays[name].shape
        if len(got) != len(shape) or any(
                s not in (-1, g) for s, g in zip(shape, got, strict=True)):
            return f'array {name!r} has shape {got}, expected {shape}'
    return None


def unpack_entry(packed: str | os.PathLike, path: str | os.PathLike,
                 shapes: Mapping[str, tuple[int, ...]],
                 mapped: Iterable[str] = ()) -> dict[str, np.ndarray] | None:
    """Unpack the xz-compressed :func:`save_arrays` entry ``packed`` to ``path`` and load it.

    ``packed`` is an entry shipped with the package; None if there is none (or it is unusable,
    reported as any entry by :func:`load_arrays`). Written atomically as :func:`save_arrays`
    writes; where the cache folder is not writable, unpacked to a temporary file, read and
    removed (the arrays in ``mapped`` keep the removed file's pages mapped). A truncated or
    damaged ``packed`` is reported in one line.
    """
    packed, path = os.fspath(packed), os.fspath(path)
    if not os.path.isfile(packed):
        return None
    tmp = f'{path}.{os.getpid()}.tmp.npz'
    try:
        os.makedirs(os.path.dirname(path) or '.', exist_ok=True)
        with writing(tmp):
            _unpack(packed, tmp)
            os.replace(tmp, path)
        return load_arrays(path, shapes, mapped)
    except (OSError, EOFError, lzma.LZMAError):
        pass
    fd, tmp = tempfile.mkstemp(suffix='.npz', prefix='bogie_sim_ros_')
    os.close(fd)
    try:
        with writing(tmp):
            _unpack(packed, tmp)
            return load_arrays(tmp, shapes, mapped, remember=False)
    except (OSError, EOFError, lzma.LZMAError) as exc:
        report_damaged(packed, f'{type(exc).__name__}: {exc}')
        return None
    finally:
        with contextlib.suppress(OSError):
            os.unlink(tmp)


def _unpack(packed: str, tmp: str) -> None:
    with lzma.open(packed, 'rb') as src, open(tmp, 'wb') as dst:
        shutil.copyfileobj(src, dst, _CHUNK)
        dst.flush()
        os.fsync(dst.fileno())
