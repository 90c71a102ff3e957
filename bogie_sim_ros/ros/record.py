"""``bogie_sim_record``: record the simulator's topics into a rosbag2 MCAP bag, without ``ros2``.

PyPI has no ``ros2 bag``; this does the part of ``ros2 bag record`` that a user of the
simulator needs, with the ``rosbags`` library::

    bogie_sim_record -o braking                     # the DESIGN.md topics of 1 wheelset
    bogie_sim_record --wheelsets 2 --namespace /wagon1 -o wagon1.mcap
    bogie_sim_record --wheelsets 4 -o vehicle       # config/four_axle_vehicle.yaml
    bogie_sim_record --topics /wheelset_0/speed /joint_states -o speed

``-o NAME`` (or ``NAME.mcap``) writes the bag directory ``NAME/`` holding ``NAME.mcap`` and
``metadata.yaml``, as ``ros2 bag record -o NAME -s mcap`` would; ``ros2 bag``, rosbags,
Foxglove and PlotJuggler read it. SIGINT or SIGTERM ends the recording and closes the bag
(the MCAP summary and ``metadata.yaml`` are written), so the bag is complete.

Durability
----------
A process killed with SIGKILL (or a power loss) cannot close its bag. So that at most
``--flush-interval`` seconds (default 0.5 s, at most 1 s) of data are lost, the writer closes
the MCAP chunk it is filling and flushes it to the disk (``fsync``) at least that often, even
when no message arrives. Such a bag has no summary and no ``metadata.yaml``;
``bogie_sim_record --reindex BAG`` (what ``ros2 bag reindex`` is to rosbag2) rewrites it from
every complete chunk on the disk, readable by rosbags, ``ros2 bag`` and Foxglove.

Log time
--------
Each message is logged at its **send time**: the DDS source timestamp its publisher gave it
(wall clock, ns since the epoch), the receive time where the middleware gives none. It is
defined for every message, including the header-less std_msgs/Float64 topics, and orders the
bag as the messages were published, whatever this recorder's backlog. The receive time would
not: a reader behind on the busy state topics takes a new topic's first message (a brake demand)
at once and the states published before it later, so by receive time the demand would seem to
come a fraction of a second earlier than it did. ``ros2 bag record`` logs the receive time.
On one machine all publishers share the clock; across machines the send times are as good as
the clocks agree. The simulation time stays in the messages (``header.stamp``, ``/clock``):
plot against it with "use timestamp in header".

Messages are written as received on the wire (``raw`` subscriptions: the CDR bytes, no
deserialisation); :meth:`BagWriter.write` also takes message objects and serialises them with
``rclpy.serialization.serialize_message``. They are taken by :class:`MessageIntake`, not by an
rclpy executor: at each wake-up it takes everything every reader holds, in one pass. The
Python executor rebuilds its wait set and makes a task for every message, many times the cost
of writing it, and a recorder that falls behind loses samples once its readers' queues
overflow. The last line the recorder prints says how far behind it ever was.
"""
import argparse
import contextlib
import math
import os
from pathlib import Path
import shutil
import signal
import sys
import threading
import time

__all__ = [
    'COMMAND_TOPICS',
    'STATE_TOPICS',
    'BagWriteError',
    'BagWriter',
    'MessageIntake',
    'bag_directory',
    'main',
    'reindex',
    'simulator_topics',
    'type_name',
]

#: Longest time (s) a received message may wait in memory before it is on the disk.
MAX_FLUSH_INTERVAL = 1.0
#: Longest time (s) ``--drain`` keeps a stopped recorder writing what it had queued.
MAX_DRAIN = 30.0

# Per wheelset, relative to the simulator's namespace (DESIGN.md). Type names as 'pkg/msg/Type'.
STATE_TOPICS = {
    'speed': 'std_msgs/msg/Float64',
    'angular_velocity': 'std_msgs/msg/Float64',
    'lateral_displacement': 'std_msgs/msg/Float64',
    'odom': 'nav_msgs/msg/Odometry',
    'left_contact': 'geometry_msgs/msg/WrenchStamped',
    'right_contact': 'geometry_msgs/msg/WrenchStamped',
}
COMMAND_TOPICS = {
    'brake_torque': 'std_msgs/msg/Float64',
    'brake_shoe_force': 'std_msgs/msg/Float64',
    'traction_torque': 'std_msgs/msg/Float64',
    'lateral_force': 'std_msgs/msg/Float64',
}
GLOBAL_TOPICS = {  # absolute whatever the namespace
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/clock': 'rosgraph_msgs/msg/Clock',
}


def type_name(msg_type) -> str:
    """'std_msgs/msg/Float64' for the class std_msgs.msg.Float64."""
    module = msg_type.__module__.split('.')[0]
    return f'{module}/msg/{msg_type.__name__}'


def _message_class(name: str):
    """Return the rclpy message class of 'pkg/msg/Type' (rosidl_runtime_py is not on PyPI)."""
    import importlib

    package, kind, cls = name.split('/')
    try:
        return getattr(importlib.import_module(f'{package}.{kind}'), cls)
    except (ImportError, AttributeError):
        raise ValueError(f'message type {name} is not installed') from None


def simulator_topics(wheelsets: int = 1, namespace: str = '', commands: bool = False) -> dict:
    """{absolute topic: type name} of a simulator with ``wheelsets`` wheelsets.

    The state topics of each wheelset, ``joint_states``, ``/diagnostics`` and ``/clock``;
    with ``commands`` also the command topics (what a controller sent).
    """
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    topics = {}
    for i in range(wheelsets):
        per = dict(STATE_TOPICS, **(COMMAND_TOPICS if commands else {}))
        topics.update({f'{ns}/wheelset_{i}/{name}': t for name, t in per.items()})
    topics[f'{ns}/joint_states'] = 'sensor_msgs/msg/JointState'
    topics.update(GLOBAL_TOPICS)
    return topics


def bag_directory(output: str) -> Path:
    """Return the bag directory of ``-o``: a trailing ``.mcap`` names the directory, not a file."""
    path = Path(output)
    return path.with_suffix('') if path.suffix == '.mcap' else path


class BagWriteError(OSError):
    """Writing the bag failed (a full disk): the recording has stopped; one line."""


class BagWriter:
    """A rosbag2 (version 9) MCAP bag with one connection per topic; a context manager.

    ``topics`` maps topic names to type names ('std_msgs/msg/Float64') or message classes.
    ``flush_interval`` (s): the chunk being filled is closed and written to the disk (fsync) at
    least this often (:meth:`flush_if_due`, called by :meth:`write` and by the spin loop), so a
    killed process loses at most that much; None keeps rosbags' 1 MiB chunks only.
    """

    def __init__(self, path, topics: dict, flush_interval: float | None = None):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        self.path = Path(path)
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        storage = self._writer.storage
        if not (hasattr(storage, 'close_chunk') and hasattr(storage, 'bio')
                and hasattr(storage, 'chunk')):
            self._writer.close()
            raise RuntimeError('this rosbags version has no MCAP chunk flush: pin rosbags 0.11')
        typestore = get_typestore(Stores.ROS2_JAZZY)
        self._connections = {}
        try:
            for topic, msg_type in topics.items():
                name = msg_type if isinstance(msg_type, str) else type_name(msg_type)
                self._connections[topic] = self._writer.add_connection(
                    topic, name, typestore=typestore)
        except Exception:
            self._writer.close()
            raise
        self.counts = dict.fromkeys(topics, 0)
        self._closed = False
        self._mcap = Path(storage.bio.name)
        self._complete = 0   # bytes of the .mcap on the disk at the last flush
        self.error = None    # the OSError that stopped the recording
        self.flush_interval = flush_interval
        self._last_flush = time.monotonic()
        self._pending = 0  # messages written since the last flush
        self.flush()  # the MCAP header on the disk before the first message

    def write(self, topic: str, t_ns: int, data) -> None:
        """Write one message (CDR bytes, or a message object) at log time ``t_ns``."""
        if not isinstance(data, (bytes, bytearray, memoryview)):
            from rclpy.serialization import serialize_message

            data = serialize_message(data)
        if self._closed:
            return
        try:
            self._writer.write(self._connections[topic], int(t_ns), data)
        except OSError as exc:
            self._fail(exc)
        self.counts[topic] += 1
        self._pending += 1
        self.flush_if_due()

    def flush_if_due(self) -> None:
        """:meth:`flush` when ``flush_interval`` has passed since the last one."""
        if (self.flush_interval is not None and not self._closed
                and time.monotonic() - self._last_flush >= self.flush_interval):
            self.flush()

    def flush(self) -> None:
        """Close the MCAP chunk being filled and put everything written so far on the disk.

        rosbags (0.11) closes a chunk only at 1 MiB and has no public flush: this uses its MCAP
        storage's ``close_chunk`` and file object, checked to exist (an upgrade that drops them
        makes the recorder refuse to start, not lose data silently).
        """
        self._last_flush = time.monotonic()
        storage = self._writer.storage
        try:
            if self._pending:  # schemas and channels go out with the first messages' chunk
                storage.close_chunk()
            storage.bio.flush()
            os.fsync(storage.bio.fileno())
        except OSError as exc:
            self._fail(exc)
        self._complete = storage.bio.tell()
        self._pending = 0

    def _fail(self, exc: OSError):
        """Stop at a failed write (a full disk); raise :class:`BagWriteError`.

        The .mcap is cut back to its size at the last flush: it then ends with the last
        complete chunk, which ``--reindex`` reads (the space of the cut part is free again).
        """
        self._closed = True
        self.error = exc
        with contextlib.suppress(Exception):   # its buffer cannot be written either
            self._writer.abort()
        with contextlib.suppress(OSError):
            os.truncate(self._mcap, self._complete)
        raise BagWriteError(
            f'cannot write the bag {self.path}: {exc.strerror or exc}; recording stopped, '
            f'the bag holds what was written before (make it readable with '
            f'bogie_sim_record --reindex {self.path})') from None

    def close(self) -> None:
        """Finish the MCAP file and write metadata.yaml (idempotent)."""
        if not self._closed:
            self._closed = True
            try:
                self._writer.close()
            except OSError as exc:
                self._fail(exc)

    def __enter__(self):
        """Return the writer itself (``with BagWriter(...) as bag``)."""
        return self

    def __exit__(self, *exc):
        """Close the bag (:meth:`close`) on leaving the ``with`` block."""
        self.close()


class MessageIntake:
    """The recorder's readers, and the loop that takes what they hold; in place of an executor.

    :meth:`add` a raw subscription whose callback takes ``(data, info)`` (CDR bytes, the
    message info of ``take_message``: ``source_timestamp``, ``received_timestamp`` in ns).
    :meth:`spin_once` waits for any reader to hold a message, then takes every message of
    every ready reader. One wait set serves the whole recording; no task per message. This
    is rclpy's own ``wait_for_message`` loop (its WaitSet), over many subscriptions.
    ``lag`` is the longest time (s) a message waited between its send and its take.
    """

    def __init__(self, node):
        from rclpy.impl.implementation_singleton import rclpy_implementation

        self._rclpy = rclpy_implementation
        self._node = node
        self._readers = []     # raw subscriptions with message-info callbacks
        self._wait_set = None
        self._handles = contextlib.ExitStack()
        self.lag = 0.0

    def add(self, subscription) -> None:
        """Take ``subscription``'s messages (raw, with their info) into its callback."""
        self._handles.enter_context(subscription.handle)   # valid while the intake lives
        self._readers.append(subscription)
        self._wait_set = None

    def spin_once(self, timeout_sec: float) -> None:
        """Wait up to ``timeout_sec`` for a message; take all there are."""
        if not self._readers:
            time.sleep(timeout_sec)   # nothing to wait on yet (rcl refuses an empty wait set)
            return
        if self._wait_set is None:
            self._wait_set = self._rclpy.WaitSet(len(self._readers), 0, 0, 0, 0, 0,
                                                 self._node.context.handle)
        wait_set = self._wait_set
        wait_set.clear_entities()
        for subscription in self._readers:
            wait_set.add_subscription(subscription.handle)
        wait_set.wait(round(timeout_sec * 1e9))
        ready = set(wait_set.get_ready_entities('subscription'))
        now = time.time_ns()
        for subscription in self._readers:
            handle = subscription.handle
            if handle.pointer not in ready:
                continue
            while (message := handle.take_message(subscription.msg_type, True)) is not None:
                data, info = message
                sent = info.get('source_timestamp') or now
                self.lag = max(self.lag, (now - sent) * 1e-9)
                subscription.callback(data, info)

    def close(self) -> None:
        """Release the subscriptions' handles (before the node is destroyed)."""
        self._handles.close()
        self._readers = []
        self._wait_set = None


def _recoverable_records(mcap_file: Path):
    """(schemas, channels, messages) of every complete record of an MCAP file, in file order.

    Reads with the ``mcap`` library's stream reader, chunk by chunk, and stops at the first
    record the file does not hold whole or intact: a writer killed mid-write leaves a truncated
    tail, a torn write on flash a tail of 0xff or zero bytes (a record length of 2^64 - 1, on
    which the reader raises OverflowError), a full disk a chunk cut short.
    """
    from mcap.records import Channel, Chunk, Message, Schema
    from mcap.stream_reader import StreamReader, breakup_chunk

    schemas, channels, messages = {}, {}, []
    with open(mcap_file, 'rb') as stream:
        reader = StreamReader(stream, emit_chunks=True, record_size_limit=2**31)
        try:
            for record in reader.records:
                for item in breakup_chunk(record) if isinstance(record, Chunk) else (record,):
                    if isinstance(item, Schema):
                        schemas[item.id] = item
                    elif isinstance(item, Channel):
                        channels[item.id] = item
                    elif isinstance(item, Message):
                        messages.append(item)
        except Exception:  # noqa: BLE001 - whatever the damaged tail makes the reader raise
            pass  # everything before the damage has been read
    return schemas, channels, messages


def reindex(bag) -> tuple[int, int]:
    """Make a bag whose recorder was killed readable again; return (messages, topics).

    What ``ros2 bag reindex`` is to rosbag2: the bag's ``.mcap`` has no summary, footer or
    ``metadata.yaml`` (or a truncated last chunk). Every complete chunk is read back and the bag
    is written anew with rosbags (summary, ``metadata.yaml``), in log-time order; the original
    file is kept beside it as ``<name>.mcap.orig``.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    bag_path = bag_directory(str(bag))
    files = sorted(bag_path.glob('*.mcap')) if bag_path.is_dir() else []
    if len(files) != 1:
        raise ValueError(f'{bag_path}: not a bag directory with one .mcap file '
                         f'(found {len(files)})')
    schemas, channels, messages = _recoverable_records(files[0])
    if not channels:
        raise ValueError(f'{files[0]}: no complete chunk on the disk, nothing to recover')
    typestore = get_typestore(Stores.ROS2_JAZZY)
    work = bag_path.parent / f'.{bag_path.name}.reindex'
    shutil.rmtree(work, ignore_errors=True)
    try:
        writer = Writer(work / bag_path.name, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        try:
            _write_recovered(writer, typestore, schemas, channels, messages)
        finally:
            writer.close()
        original = files[0]
        raw = original.with_name(original.name + '.orig')
        if not raw.exists():
            # the first reindex keeps the raw file; a later one has only its own output
            # to replace, and the raw original is what a second look would need
            os.replace(original, raw)
        for item in (work / bag_path.name).iterdir():
            os.replace(item, bag_path / item.name)
    except OSError as exc:
        # a full disk, say: the bag stays as it was, nothing half-written beside it
        raise OSError(exc.errno, f'cannot rewrite {bag_path}: {exc.strerror or exc} (the bag '
                                 f'is left as it was)') from None
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return len(messages), len(channels)


def _write_recovered(writer, typestore, schemas, channels, messages) -> None:
    """Write the recovered connections and messages (log-time order) into ``writer``."""
    connections = {}
    for cid, channel in sorted(channels.items()):
        schema = schemas[channel.schema_id]
        known = schema.name in typestore.fielddefs
        connections[cid] = writer.add_connection(
            channel.topic, schema.name, typestore=typestore if known else None,
            msgdef=None if known else schema.data.decode(),
            serialization_format=channel.message_encoding)
    for message in sorted(messages, key=lambda m: m.log_time):
        writer.write(connections[message.channel_id], message.log_time, message.data)


class _OneLineParser(argparse.ArgumentParser):
    def error(self, message):
        self.exit(2, f'{self.prog}: error: {message} (see --help)\n')


def build_parser() -> argparse.ArgumentParser:
    parser = _OneLineParser(
        prog='bogie_sim_record',
        description='Record the bogie simulator\'s topics into a rosbag2 MCAP bag (no ros2 '
                    'command needed). Ends, closing the bag, on SIGINT or SIGTERM.',
        epilog='Log time = send time (DDS source timestamp, wall clock); simulation time is in '
               'the messages. '
               'ROS arguments (remapping, ...) after --ros-args.')
    parser.add_argument('-o', '--output',
                        help='bag to create: directory NAME (a trailing .mcap is dropped) '
                             'with NAME.mcap and metadata.yaml; must not exist')
    parser.add_argument('--reindex', metavar='BAG',
                        help='make BAG, left by a recorder that was killed (no metadata.yaml, '
                             'truncated .mcap), readable again from every complete chunk on '
                             'the disk, and exit (keeps the original as NAME.mcap.orig)')
    parser.add_argument('--flush-interval', type=float, default=0.5,
                        help='seconds between writes of the data to the disk (0 < s <= 1; '
                             'a killed recorder loses at most this much; default 0.5)')
    parser.add_argument('--wheelsets', type=int, default=1,
                        help='wheelsets of the simulator: 1 (single_wheelset), 2 (bogie), '
                             '4 (four_axle_vehicle), any count >= 1 (default 1)')
    parser.add_argument('--namespace', default='',
                        help="the simulator's namespace, e.g. /wagon1 (default: none)")
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        help='record only these (absolute names; simulator topics, or any '
                             'topic whose type is discovered within --discovery-timeout)')
    parser.add_argument('--commands', action='store_true',
                        help='also record the command topics (what the controller sent)')
    parser.add_argument('--duration', type=float, default=0.0,
                        help='stop after this many seconds of wall time (0 = until a signal)')
    parser.add_argument('--drain', type=float, default=0.0, metavar='S',
                        help='on SIGINT/SIGTERM, first write the messages still queued, until '
                             'S seconds pass without one, at most 30 s (a recorder behind on a '
                             'busy machine; default 0: stop at once)')
    parser.add_argument('--discovery-timeout', type=float, default=5.0,
                        help='seconds to wait for the types of --topics not of the simulator, '
                             'and for the publishers of --expect')
    parser.add_argument('--expect', nargs='+', metavar='TOPIC', default=[],
                        help="topics of --topics known to have a publisher: 'ready' only once "
                             'each has one matched (none within --discovery-timeout: exit '
                             'status 2)')
    return parser


class _StoppedError(Exception):
    """A signal arrived while the recorder was still setting up."""


def _check_options(opts) -> str | None:
    """Return the reason the options cannot be used, or None."""
    if (opts.output is None) == (opts.reindex is None):
        return 'give either -o/--output (record) or --reindex BAG'
    if opts.expect and not set(opts.expect) <= set(opts.topics or ()):
        return '--expect takes topics of --topics'
    if opts.wheelsets < 1:
        return f'--wheelsets must be a whole number >= 1, got {opts.wheelsets}'
    for name in ('duration', 'discovery_timeout', 'drain'):
        value = getattr(opts, name)
        if not math.isfinite(value) or value < 0.0:
            return f'--{name.replace("_", "-")} must be a finite number of seconds >= 0, ' \
                   f'got {value:g}'
    if not (math.isfinite(opts.flush_interval)
            and 0.0 < opts.flush_interval <= MAX_FLUSH_INTERVAL):
        return f'--flush-interval must be in (0, {MAX_FLUSH_INTERVAL:g}] s, ' \
               f'got {opts.flush_interval:g}'
    return None


def _resolve_types(node, intake, wanted: list, known: dict, timeout: float,
                   stop: threading.Event) -> dict:
    """{topic: type name}: known simulator types, others discovered from the ROS graph.

    Raises _StoppedError as soon as ``stop`` is set (a signal during discovery).
    """
    topics = {t: known[t] for t in wanted if t in known}
    unknown = [t for t in wanted if t not in known]
    deadline = time.monotonic() + timeout
    while unknown:
        if stop.is_set():
            raise _StoppedError
        graph = dict(node.get_topic_names_and_types())
        for t in list(unknown):
            if graph.get(t):
                topics[t] = graph[t][0]
                unknown.remove(t)
        if not unknown:
            break
        if time.monotonic() > deadline:
            raise ValueError(f'no publisher of {", ".join(unknown)} within {timeout:g} s '
                             f'(type unknown)')
        intake.spin_once(timeout_sec=0.1)
    return {t: topics[t] for t in wanted}


def _reindex_command(bag: str, prog: str) -> int:
    """``--reindex BAG``: recover a killed bag; one line on stderr; the exit status."""
    try:
        count, topics = reindex(bag)
    except ImportError as exc:
        name = exc.name or 'mcap'
        print(f"{prog}: error: --reindex needs the Python package '{name.split('.')[0]}', "
              f"which is not installed: pip install {name.split('.')[0]} (or install "
              f"bogie_sim_ros with its 'ros' extra, which brings it)", file=sys.stderr)
        return 2
    except OSError as exc:
        where = f'{exc.filename}: ' if exc.filename else ''
        print(f'{prog}: error: {where}{exc.strerror or exc}'.splitlines()[0], file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f'{prog}: error: {exc}'.splitlines()[0], file=sys.stderr)
        return 2
    print(f'{prog}: {bag_directory(bag)}: {count} messages on {topics} topics recovered',
          file=sys.stderr)
    return 0


def _say_ready_when_matched(node, intake, opts, stop: threading.Event) -> None:
    """Print 'ready' once every topic with a publisher in the graph has it matched.

    So a harness can start the run then instead of sleeping (stdout, one line, flushed).
    Discovery announces a participant's endpoints one by one: a simulator seen on some of its
    state topics is about to be seen on all of them, so once any is seen, every state topic it
    always publishes (not /clock: publish_clock may be off; not the commands) must match too
    -- else 'ready' could come before a topic's reader matched and its first messages would be
    lost (seen under load). The same holds for a publisher this new participant has not yet
    discovered at all: a harness names those it knows of with ``--expect`` (ValueError when
    one has none matched within the discovery timeout).
    """
    always = set() if opts.topics else {
        t for t in simulator_topics(opts.wheelsets, opts.namespace) if t != '/clock'}
    subs = list(node.subscriptions)
    deadline = time.monotonic() + opts.discovery_timeout
    while time.monotonic() < deadline and not stop.is_set():
        in_graph = {sub.topic_name for sub in subs
                    if node.get_publishers_info_by_topic(sub.topic_name)}
        expected = in_graph | set(opts.expect) | (always if in_graph & always else set())
        waiting = [sub for sub in subs if sub.get_publisher_count() == 0
                   and sub.topic_name in expected]
        if not waiting:
            break
        intake.spin_once(timeout_sec=0.05)
    unmatched = [] if stop.is_set() else [
        sub.topic_name for sub in subs
        if sub.get_publisher_count() == 0 and sub.topic_name in opts.expect]
    if unmatched:
        raise ValueError(f'no publisher of --expect {", ".join(unmatched)} matched within '
                         f'{opts.discovery_timeout:g} s')
    matched = sum(1 for sub in subs if sub.get_publisher_count() > 0)
    print(f'ready: {matched}/{len(subs)} topics matched', flush=True)


def _recording_problem(opts, bag_path: Path) -> str | None:
    """Return why a recording into ``bag_path`` cannot start, or None."""
    from .startup import ros_log_folder_problem

    if bag_path.exists():
        return f'{bag_path} exists already (not overwriting)'
    if opts.topics and not all(t.startswith('/') for t in opts.topics):
        return '--topics takes absolute names (starting with /)'
    return ros_log_folder_problem()


def _close_bag(bag, bag_path, prog: str, status: int, lag: float) -> int:
    """Close ``bag`` and say what it holds and the recorder's ``lag`` (s); the exit status."""
    if bag.error is None:
        try:
            bag.close()
        except BagWriteError as exc:
            print(f'{prog}: error: {exc}', file=sys.stderr)
            status = 1
    if bag.error is None:
        total = sum(bag.counts.values())
        print(f'{prog}: wrote {total} messages to {bag_path} (taken at most {lag:.3f} s '
              f'after they were sent)', file=sys.stderr)
    return status


def _subscribe_all(node, intake, bag, topics, known, last_write):
    """Subscribe to every topic of ``topics``, each message taken by ``intake`` into ``bag``."""
    from rclpy.qos import ReliabilityPolicy

    from .plant_topics import PLANT_COMMANDS
    from .util import COMMAND_RECORD_QOS, STATE_RECORD_QOS

    receiving = []
    for topic, name in topics.items():
        def callback(data, info, topic=topic):
            # the send time (module docstring, "Log time"); 0 where the rmw gives none
            bag.write(topic, info.get('source_timestamp') or time.time_ns(), data)
            last_write[0] = time.monotonic()
            if not receiving:
                # one line when the first message is in: a matched reader is not yet a
                # delivering one (the writer matches it on its own, later), so a harness
                # waits for this before counting on the recording
                receiving.append(topic)
                print(f'receiving: first message on {topic}', flush=True)
        # a command topic by its name, whatever is discovered by now: its publishers are
        # often best effort, which a reliable reader does not match (the plant's commands
        # included: deciding those by the publishers seen so far was a race that a
        # publisher discovered late lost, and its messages never reached the bag)
        leaf = topic.rsplit('/', 1)[-1]
        command = leaf in COMMAND_TOPICS or leaf in PLANT_COMMANDS
        others_best_effort = topic not in known and any(
            info.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
            for info in node.get_publishers_info_by_topic(topic))
        sub_qos = COMMAND_RECORD_QOS if command or others_best_effort else STATE_RECORD_QOS
        # taken by the intake, which calls the callback (no executor spins this node)
        intake.add(node.create_subscription(_message_class(name), topic, callback,
                                            sub_qos, raw=True))


def _record(node, intake, opts, bag_path, stop, on_bag):
    """Record until ``stop``, --duration, then the --drain; ``on_bag(bag)`` once it exists."""
    known = simulator_topics(opts.wheelsets, opts.namespace, commands=True)
    if opts.topics:
        topics = _resolve_types(node, intake, opts.topics, known, opts.discovery_timeout,
                                stop)
    else:
        topics = simulator_topics(opts.wheelsets, opts.namespace, commands=opts.commands)
    try:
        bag = BagWriter(bag_path, topics, flush_interval=opts.flush_interval)
    except Exception as exc:  # noqa: BLE001 - rosbags' WriterError, OSError...: one line
        raise ValueError(f'cannot create the bag {bag_path}: {exc}') from None
    on_bag(bag)
    last_write = [time.monotonic()]
    _subscribe_all(node, intake, bag, topics, known, last_write)
    node.get_logger().info(f'recording {len(topics)} topics into {bag_path}')
    _say_ready_when_matched(node, intake, opts, stop)
    end = time.monotonic() + opts.duration if opts.duration > 0.0 else float('inf')
    while not stop.is_set() and time.monotonic() < end:
        intake.spin_once(timeout_sec=min(0.1, max(0.0, end - time.monotonic())))
        bag.flush_if_due()
    # --drain: what the readers hold already goes into the bag before it closes (bounded:
    # a publisher that never pauses must not keep the recorder from ending)
    drain_end = time.monotonic() + MAX_DRAIN
    while (opts.drain > 0.0 and time.monotonic() - last_write[0] < opts.drain
           and time.monotonic() < drain_end):
        intake.spin_once(timeout_sec=0.01)
        bag.flush_if_due()


def _parse_command_line(argv, prog):
    """Return (options, None) or (None, exit status) after a one-line error."""
    from rclpy.utilities import remove_ros_args

    try:
        own = remove_ros_args(argv)[1:]
    except Exception as exc:  # noqa: BLE001 - rcl's parse errors: one line, exit 2
        print(f'{prog}: error: invalid ROS arguments: {exc}'.splitlines()[0], file=sys.stderr)
        return None, 2
    opts = build_parser().parse_args(own)
    problem = _check_options(opts)
    if problem:
        print(f'{prog}: error: {problem}', file=sys.stderr)
        return None, 2
    return opts, None


def main(args=None) -> int:
    """Record until SIGINT/SIGTERM (or --duration); return the exit status."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    argv = list(sys.argv if args is None else args)
    prog = 'bogie_sim_record'
    opts, status = _parse_command_line(argv, prog)
    if opts is None:
        return status
    if opts.reindex is not None:
        return _reindex_command(opts.reindex, prog)
    bag_path = bag_directory(opts.output)
    problem = _recording_problem(opts, bag_path)
    if problem:
        print(f'{prog}: error: {problem}', file=sys.stderr)
        return 2
    # The tool owns SIGINT/SIGTERM (a stop flag; rclpy's handlers off): a signal must end the
    # recording between two spins, never shut the context down under a wait in progress.
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('bogie_sim_record')
    intake = MessageIntake(node)
    bags = []
    status = 0
    try:
        _record(node, intake, opts, bag_path, stop, bags.append)
    except (KeyboardInterrupt, ExternalShutdownException, _StoppedError):
        pass
    except ValueError as exc:
        print(f'{prog}: error: {exc}', file=sys.stderr)
        status = 2
    except BagWriteError as exc:
        print(f'{prog}: error: {exc}', file=sys.stderr)
        status = 1
    finally:
        if bags:
            status = _close_bag(bags[0], bag_path, prog, status, intake.lag)
        intake.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return status

if __name__ == '__main__':
    sys.exit(main())
