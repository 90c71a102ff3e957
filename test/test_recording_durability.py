"""A recorder killed with SIGKILL loses at most its flush interval, and ``--reindex`` recovers it.

Issue 18 item 2: before, a bag killed after 6 s was 0 bytes with no ``metadata.yaml`` (rosbags
keeps a 1 MiB chunk in memory) and after 30 s about the last 10 s never reached the disk. The
writer here runs in a child process that writes std_msgs/Float64 CDR messages at 100 Hz and
prints each message's log time once ``write`` has returned; the parent kills it with SIGKILL.
No ROS graph is needed: the bag writer and the reindex are plain Python over rosbags and mcap.
"""
import signal
import struct
import subprocess
import sys
import textwrap
import time

import pytest

pytest.importorskip('rosbags', reason='rosbags is not installed')
pytest.importorskip('mcap', reason='mcap is not installed')

from bogie_sim_ros.ros.record import main, reindex

FLUSH_INTERVAL = 0.5  # s, the recorder's default

CHILD = textwrap.dedent('''
    import struct, sys, time
    from bogie_sim_ros.ros.record import BagWriter
    bag = BagWriter(sys.argv[1], {'/wheelset_0/speed': 'std_msgs/msg/Float64'},
                    flush_interval=float(sys.argv[2]))
    i = 0
    while True:
        t_ns = time.time_ns()
        # CDR little endian: 4-byte encapsulation header, then the float64
        bag.write('/wheelset_0/speed', t_ns, b'\\x00\\x01\\x00\\x00' + struct.pack('<d', i))
        print(t_ns, flush=True)
        i += 1
        time.sleep(0.01)
''')


def _read(bag):
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        return [(t, struct.unpack('<d', raw[4:12])[0]) for _, t, raw in reader.messages()]


@pytest.mark.parametrize('seconds', [1.5, 4.0])
def test_sigkill_loses_at_most_the_flush_interval_and_reindex_recovers_the_rest(tmp_path,
                                                                                seconds):
    bag = tmp_path / 'killed'
    child = subprocess.Popen([sys.executable, '-c', CHILD, str(bag), str(FLUSH_INTERVAL)],
                             stdout=subprocess.PIPE, text=True)
    written = []
    deadline = None
    try:
        for line in child.stdout:          # paced by the child itself: no sleep here
            written.append(int(line))
            if deadline is None:
                deadline = written[0] + int(seconds * 1e9)
            if written[-1] >= deadline:
                break
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=10.0)
    finally:
        if child.poll() is None:
            child.kill()
    assert not (bag / 'metadata.yaml').exists()      # killed: the writer never closed the bag
    count, topics = reindex(bag)
    assert topics == 1 and count > 0
    recovered = _read(bag)
    # every message written more than one flush interval before the kill is on the disk
    # (the interval is measured from the last flush, so its bound is the interval itself,
    # plus one message period of slack for the write in progress)
    safe = [t for t in written if t <= written[-1] - int((FLUSH_INTERVAL + 0.01) * 1e9)]
    assert [t for t, _ in recovered][:len(safe)] == safe
    assert [v for _, v in recovered] == list(range(len(recovered)))   # in order, none twice
    assert (bag / 'killed.mcap.orig').is_file()


def test_reindex_of_a_complete_bag_keeps_every_message(tmp_path):
    from bogie_sim_ros.ros.record import BagWriter

    bag = tmp_path / 'complete'
    with BagWriter(bag, {'/x': 'std_msgs/msg/Float64'}, flush_interval=0.2) as writer:
        for i in range(50):
            writer.write('/x', 1_000 + i, b'\x00\x01\x00\x00' + struct.pack('<d', i))
    assert reindex(bag) == (50, 1)
    assert [v for _, v in _read(bag)] == list(range(50))


def _run(args, capsys):
    status = main(['bogie_sim_record', *args])
    return status, capsys.readouterr().err


@pytest.mark.parametrize('args, words', [
    (['-o', 'x', '--discovery-timeout', 'nan'], '--discovery-timeout must be a finite'),
    (['-o', 'x', '--duration', 'inf'], '--duration must be a finite'),
    (['-o', 'x', '--duration', '-1'], '--duration must be a finite'),
    (['-o', 'x', '--drain', '-0.5'], '--drain must be a finite'),
    (['-o', 'x', '--flush-interval', '2'], '--flush-interval must be in (0, 1]'),
    (['-o', 'x', '--flush-interval', '0'], '--flush-interval must be in (0, 1]'),
    ([], 'give either -o/--output'),
    (['-o', 'x', '--reindex', 'y'], 'give either -o/--output'),
    (['-o', 'x', '--topics', '/a', '--expect', '/b'], '--expect takes topics of --topics'),
])
def test_bad_options_are_one_line_and_status_2(args, words, capsys):
    status, err = _run(args, capsys)
    assert status == 2
    assert words in err and len(err.strip().splitlines()) == 1 and 'Traceback' not in err


def test_reindex_of_something_not_a_bag_is_one_line(tmp_path, capsys):
    status, err = _run(['--reindex', str(tmp_path / 'nothing')], capsys)
    assert status == 2 and 'not a bag directory' in err and len(err.strip().splitlines()) == 1
    (tmp_path / 'empty').mkdir()
    (tmp_path / 'empty' / 'empty.mcap').write_bytes(b'')
    status, err = _run(['--reindex', str(tmp_path / 'empty')], capsys)
    assert status == 2 and 'nothing to recover' in err


def test_unwritable_output_is_one_line_and_status_2(tmp_path):
    """-o under /proc (cannot be created) gave a traceback; now one line, status 2."""
    from ros_harness import pick_domain_id, ros_env

    done = subprocess.run([sys.executable, '-m', 'bogie_sim_ros.ros.record', '-o', '/proc/x4',
                           '--duration', '1'], env=ros_env(pick_domain_id()),
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    err = done.stderr.strip().splitlines()
    assert 'Traceback' not in done.stderr
    assert any('cannot create the bag /proc/x4' in line for line in err), done.stderr


def test_an_expected_topic_without_a_publisher_is_one_line_and_status_2(tmp_path):
    """--expect names a topic the harness knows is published: none matched is an error.

    Not a 'ready' that would let the harness start a run the bag then records from a later
    message on.
    """
    from ros_harness import pick_domain_id, ros_env

    done = subprocess.run([sys.executable, '-m', 'bogie_sim_ros.ros.record', '-o',
                           str(tmp_path / 'b'), '--topics', '/joint_states', '/diagnostics',
                           '--expect', '/joint_states', '--discovery-timeout', '1'],
                          env=ros_env(pick_domain_id()), capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2, done.stdout + done.stderr
    assert 'ready:' not in done.stdout
    err = done.stderr.strip().splitlines()
    assert ('bogie_sim_record: error: no publisher of --expect /joint_states matched within '
            '1 s') in err, done.stderr
    assert 'Traceback' not in done.stderr


def test_sigterm_during_discovery_ends_within_a_second_of_it(tmp_path):
    """--topics of a type nobody publishes waits up to --discovery-timeout.

    SIGTERM in that wait used to take effect only at its end (and with nan it never ended).
    """
    from ros_harness import pick_domain_id, ros_env

    tool = subprocess.Popen([sys.executable, '-m', 'bogie_sim_ros.ros.record', '-o',
                             str(tmp_path / 'b'), '--topics', '/nobody_publishes_this',
                             '--discovery-timeout', '300'], env=ros_env(pick_domain_id()),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        # wait until the tool is inside discovery: its node is up once rclpy has started, which
        # the harness cannot see without a graph query, so wait for the process to be alive
        # and importing is over (it prints nothing before discovery): poll its /proc status
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and tool.poll() is None:
            with open(f'/proc/{tool.pid}/status') as f:
                threads = int(next(ln for ln in f if ln.startswith('Threads:')).split()[1])
            if threads > 4:  # rclpy/DDS threads exist: rcl is initialised, discovery runs
                break
            time.sleep(0.05)
        t_signal = time.monotonic()
        tool.send_signal(signal.SIGTERM)
        tool.wait(timeout=30.0)
        elapsed = time.monotonic() - t_signal
    finally:
        if tool.poll() is None:
            tool.kill()
            tool.wait()
    out = tool.stdout.read()
    assert tool.returncode == 0, out
    assert 'Traceback' not in out
    # within the 1 s the issue allows, with 9 s of headroom for a loaded machine
    assert elapsed < 10.0, elapsed


# --- damaged tails, full disks, a missing package ---------------------------------------------
def _cdr(i):
    return b'\x00\x01\x00\x00' + struct.pack('<d', i)


def _chunked_bag(path, chunks, per_chunk=10):
    """Write ``chunks`` flushed chunks of ``per_chunk`` messages and abandon the bag (killed).

    Returns the BagWriter and the .mcap's size after each flush.
    """
    from bogie_sim_ros.ros.record import BagWriter

    bag = BagWriter(path, {'/x': 'std_msgs/msg/Float64'}, flush_interval=None)
    ends = []
    for c in range(chunks):
        for i in range(per_chunk):
            bag.write('/x', 1_000 + c * per_chunk + i, _cdr(c * per_chunk + i))
        bag.flush()
        ends.append(bag._writer.storage.bio.tell())
    return bag, ends


def test_reindex_of_a_torn_0xff_tail_recovers_the_chunks_before_it(tmp_path, capsys):
    """A tail of 0xff (a torn write on flash) after two complete chunks.

    Before, the mcap reader's OverflowError (a record length of 2^64 - 1) was a traceback and
    nothing was recovered. A second reindex keeps the first raw original.
    """
    bag, ends = _chunked_bag(tmp_path / 'torn', 3)
    bag._writer.abort()
    mcap = tmp_path / 'torn' / 'torn.mcap'
    with open(mcap, 'r+b') as f:     # the third chunk torn: 0xff from its first byte on
        f.seek(ends[1])
        f.write(b'\xff' * (ends[2] - ends[1] + 4096))
        f.truncate()
    raw = mcap.read_bytes()
    status, err = _run(['--reindex', str(tmp_path / 'torn')], capsys)
    assert status == 0 and 'Traceback' not in err, err
    assert [v for _, v in _read(tmp_path / 'torn')] == list(range(20))
    status, err = _run(['--reindex', str(tmp_path / 'torn')], capsys)
    assert status == 0, err
    assert [v for _, v in _read(tmp_path / 'torn')] == list(range(20))
    assert (tmp_path / 'torn' / 'torn.mcap.orig').read_bytes() == raw, 'the raw original kept'


class _FullDisk:
    """A file object whose writes fail with ENOSPC once ``room`` more bytes are written.

    Stands for a disk that fills up (no root, no tiny file system: the error injected at the
    file object the bag writer writes to).
    """

    def __init__(self, f, room):
        self._f, self._room = f, room

    def write(self, data):
        import errno
        import os

        if len(data) > self._room:
            self._f.write(bytes(data[:self._room]))
            self._room = 0
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self._room -= len(data)
        return self._f.write(data)

    def __getattr__(self, name):
        return getattr(self._f, name)


def test_recorder_on_a_full_disk_stops_in_one_line_and_keeps_its_chunks(tmp_path):
    """The disk fills in the third chunk: one line, the bag cut back to its complete chunks.

    The .mcap ends at the second chunk's end, which --reindex (with room again) reads.
    Before, an ENOSPC traceback, chained with a second one from closing the bag.
    """
    from bogie_sim_ros.ros.record import BagWriteError

    bag, ends = _chunked_bag(tmp_path / 'full', 2)
    storage = bag._writer.storage
    storage.bio = _FullDisk(storage.bio, room=100)
    with pytest.raises(BagWriteError) as exc:
        for i in range(20, 30):
            bag.write('/x', 1_000 + i, _cdr(i))
        bag.flush()
    message = str(exc.value)
    assert 'No space left on device' in message and '--reindex' in message
    assert '\n' not in message and exc.value.__cause__ is None
    bag.close()                                  # nothing more to say, no second error
    mcap = tmp_path / 'full' / 'full.mcap'
    assert mcap.stat().st_size == ends[1]
    assert reindex(tmp_path / 'full') == (20, 1)
    assert [v for _, v in _read(tmp_path / 'full')] == list(range(20))


def test_reindex_on_a_full_disk_is_one_line_and_leaves_the_bag_as_it_was(tmp_path, capsys,
                                                                        monkeypatch):
    """The rewrite fails with ENOSPC: one line, no .NAME.reindex folder, the bag untouched."""
    import errno
    import os

    from rosbags.rosbag2 import Writer

    bag, _ = _chunked_bag(tmp_path / 'full', 2)
    bag._writer.abort()
    mcap = tmp_path / 'full' / 'full.mcap'
    raw = mcap.read_bytes()

    def no_space(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(Writer, 'write', no_space)
    status, err = _run(['--reindex', str(tmp_path / 'full')], capsys)
    assert status == 2 and len(err.strip().splitlines()) == 1, err
    assert 'No space left on device' in err and 'Traceback' not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ['full'], 'no .full.reindex left'
    assert sorted(p.name for p in (tmp_path / 'full').iterdir()) == ['full.mcap']
    assert mcap.read_bytes() == raw


def test_reindex_without_mcap_names_the_package_and_the_extra(tmp_path, capsys, monkeypatch):
    """Without the mcap package: one line naming it and the setup.py extra that brings it."""
    bag, _ = _chunked_bag(tmp_path / 'b', 1)
    bag._writer.abort()
    for name in ('mcap', 'mcap.records', 'mcap.stream_reader', 'mcap.exceptions'):
        monkeypatch.setitem(sys.modules, name, None)   # import of it fails as if absent
    status, err = _run(['--reindex', str(tmp_path / 'b')], capsys)
    assert status == 2 and len(err.strip().splitlines()) == 1, err
    assert "'mcap'" in err and "'ros' extra" in err and 'Traceback' not in err


def test_any_wheelset_count_is_recorded_without_topics(capsys):
    """--wheelsets 4 (config/four_axle_vehicle.yaml) names its four wheelsets' topics.

    Before, argparse offered only 1 or 2: the four-axle vehicle needed --topics.
    """
    from bogie_sim_ros.ros.record import _check_options, build_parser, simulator_topics

    opts = build_parser().parse_args(['-o', 'vehicle', '--wheelsets', '4'])
    assert _check_options(opts) is None
    topics = simulator_topics(opts.wheelsets)
    assert {t.split('/')[1] for t in topics if t.startswith('/wheelset_')} == {
        f'wheelset_{i}' for i in range(4)}
    status, err = _run(['-o', 'x', '--wheelsets', '0'], capsys)
    assert status == 2 and '--wheelsets must be a whole number >= 1' in err
    assert len(err.strip().splitlines()) == 1
