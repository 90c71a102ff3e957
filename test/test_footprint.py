"""Releasing LLVM's pages once the kernels are loaded (bogie_sim_ros.ros.footprint)."""
import sys

import pytest

from bogie_sim_ros.ros.footprint import releasable_mappings, release_llvm_pages

LIB = '/venv/lib/python3.11/site-packages/llvmlite/binding/libllvmlite.so'

# The shape of /proc/PID/smaps (Linux 6.x), trimmed to the keys that matter plus two others;
# the five libllvmlite mappings are those of a running node (ld.so's layout: headers r--p,
# code r-xp, read-only data r--p, RELRO r--p with its relocated pages anonymous, data rw-p).
SMAPS = f"""\
7f0000000000-7f0000360000 r--p 00000000 08:01 42 {LIB}
Size:               3456 kB
Rss:                3400 kB
Anonymous:             0 kB
VmFlags: rd mr mw me
7f0000360000-7f0005360000 r-xp 00360000 08:01 42 {LIB}
Size:              81920 kB
Rss:               51800 kB
Anonymous:             0 kB
VmFlags: rd ex mr mw me
7f0005360000-7f0009560000 r--p 05360000 08:01 42 {LIB}
Size:              67584 kB
Rss:               12400 kB
Anonymous:             0 kB
7f0009560000-7f0009660000 r--p 09560000 08:01 42 {LIB}
Size:               1024 kB
Rss:                1800 kB
Anonymous:          1800 kB
7f0009660000-7f0009670000 rw-p 09660000 08:01 42 {LIB}
Size:                 64 kB
Rss:                 200 kB
Anonymous:           200 kB
7f000a000000-7f000a010000 r-xp 00000000 08:01 43 /usr/lib/libpython3.11.so.1.0
Size:                 64 kB
Rss:                  64 kB
Anonymous:             0 kB
7f000b000000-7f000b001000 r--p 00000000 08:01 44 /opt/my libs/libllvmlite.so
Size:                  4 kB
Rss:                   4 kB
Anonymous:             0 kB
7f000c000000-7f000c001000 r--p 00000000 08:01 45 /opt/libllvmlite.so.bak-helper
Size:                  4 kB
Rss:                   0 kB
Anonymous:             0 kB
7f000d000000-7f000d010000 rw-p 00000000 00:00 0
Rss:                   8 kB
Anonymous:             8 kB
"""


def test_only_read_only_unwritten_mappings_of_the_library_qualify():
    found = releasable_mappings(SMAPS)
    # expected, mapping by mapping (SMAPS above): headers, code and read-only data of the
    # library (no anonymous page); not its RELRO part (1800 kB copied-on-write), not its data
    # (rw-p), not libpython, not a mapping without resident pages, not anonymous memory; a
    # path with a space is still a path
    assert found == [
        (0x7f0000000000, 0x7f0000360000, 3400),
        (0x7f0000360000, 0x7f0005360000, 51800),
        (0x7f0005360000, 0x7f0009560000, 12400),
        (0x7f000b000000, 0x7f000b001000, 4),
    ]


def test_a_private_page_anywhere_in_a_mapping_keeps_all_of_it():
    one_page = SMAPS.replace('Rss:               51800 kB\nAnonymous:             0 kB',
                             'Rss:               51800 kB\nAnonymous:             4 kB')
    starts = [start for start, _, _ in releasable_mappings(one_page)]
    assert 0x7f0000360000 not in starts


def test_other_library_names_are_not_matched():
    assert releasable_mappings(SMAPS, library='libLLVM') == []


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='madvise of /proc/self/smaps')
def test_numba_still_compiles_and_runs_after_the_release():
    numba = pytest.importorskip('numba')

    @numba.njit(cache=False)
    def before(x):
        return 2.0 * x + 1.0

    assert before(3.0) == 7.0              # LLVM has run in this process: its pages are in
    assert release_llvm_pages() > 0.0      # something to release

    @numba.njit(cache=False)
    def after(x):                          # LLVM runs again, from pages read back
        return x * x - 0.5

    assert after(3.0) == 8.5               # exact in binary floating point
    assert before(0.25) == 1.5
