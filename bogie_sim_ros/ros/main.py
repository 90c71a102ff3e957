"""Entry point of ``bogie_sim_node`` (also ``python -m bogie_sim_ros``)."""
import argparse
import gc
import sys
import threading
import time

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

from ..physics.errors import ConfigError
from ..physics.params import read_params_sections
from .footprint import release_llvm_pages
from .startup import StartupInterrupted, StartupSignals, ros_log_folder_problem

__all__ = ['build_parser', 'main', 'params_file_sources']

PROG = 'bogie_sim_node'


class OneLineParser(argparse.ArgumentParser):
    """argparse with a one-line error message (usage stays available under --help)."""

    def error(self, message):
        self.exit(2, f'{self.prog}: error: {message} (see --help)\n')


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    """Return the parser of the node's own options (ROS arguments follow ``--ros-args``)."""
    parser = OneLineParser(
        prog=prog,
        description='Real-time railway bogie braking simulator (ROS 2 node). Without '
                    'arguments: the single-wheelset bogie at 25 m/s, no brake until commanded. '
                    'Parameters, remapping and namespaces as usual after --ros-args, e.g. '
                    '--ros-args --params-file config/paper_fig09.yaml -r __ns:=/wagon1.',
        epilog='Topics, services and parameters: doc/ros_interface.md.')
    parser.add_argument('--paused', action='store_true',
                        help='start with the physics paused (advance with the step service)')
    parser.add_argument('--prepare', action='store_true',
                        help='build the contact table and compile the kernels of the given '
                             'parameters into the cache, then exit (the install step runs it, '
                             'so that the first start is quick)')
    return parser


def _quiet_keyboard_interrupt(unraisable) -> None:
    """``sys.unraisablehook`` that drops a KeyboardInterrupt raised inside a C callback.

    A SIGINT during start-up can land in numba/llvmlite's ctypes callbacks, where Python can
    only print it as "Exception ignored ... Traceback"; the interrupt itself is already acted
    upon (rclpy shuts the context down), so the print is only noise on a clean exit.
    """
    if not isinstance(unraisable.exc_value, (KeyboardInterrupt, StartupInterrupted)):
        sys.__unraisablehook__(unraisable)


def _ros_argument_values(argv, flags) -> list:
    """Values following any of ``flags`` inside ``--ros-args`` sections, in order."""
    values, inside, k = [], False, 0
    while k < len(argv):
        arg = argv[k]
        if arg == '--ros-args':
            inside = True
        elif arg == '--':
            inside = False
        elif inside and arg in flags and k + 1 < len(argv):
            values.append(argv[k + 1])
            k += 1
        k += 1
    return values


def params_file_sources(argv) -> dict:
    """Check every ``--params-file`` of ``argv``; return {parameter name: file} (last wins).

    Raises ConfigError naming the file for a missing or unreadable file, bad YAML or a file
    that is not a ROS parameter file (rcl's own message for these is long and names its C
    sources). The names are those of the flattened ``ros__parameters`` sections, so that a
    refused value can name the file it came from. ``-p`` overrides take precedence over files
    (as in rcl), so a name also given with ``-p`` is attributed to the command line.
    """
    sources = {}
    for path in _ros_argument_values(argv, ('--params-file',)):
        for _, section in read_params_sections(path):
            sources.update(dict.fromkeys(section, path))
    for override in _ros_argument_values(argv, ('-p', '--param')):
        sources.pop(override.split(':=', 1)[0], None)
    return sources


def _stop_all(running: dict) -> None:
    """Stop the executor, the physics thread, the node and rclpy; each once."""
    if 'executor' in running:
        running['executor'].shutdown(timeout_sec=1.0)
        del running['executor']
    if 'node' in running:
        running['node'].stop()
        running['node'].destroy_node()
        del running['node']
    rclpy.try_shutdown()


def main(args=None) -> int:
    """Run the node until SIGINT/SIGTERM; return the exit status (2 = bad arguments/config).

    The node owns its signals: SIGINT and SIGTERM only set a stop flag (rclpy's own handlers
    are not installed), so no KeyboardInterrupt can surface at an arbitrary bytecode - during
    start-up (the contact table may take seconds to build), in the middle of a shutdown, or
    after main() returned. The main thread spins the executor in short slices and checks the
    flag; a signal at any time after this module is imported ends the node with status 0.
    During start-up (the contact table build and the kernel compile take minutes on a first
    start) a signal ends it at once (:class:`.startup.StartupSignals`).
    """
    t_start = time.monotonic()
    argv = list(sys.argv if args is None else args)
    sys.unraisablehook = _quiet_keyboard_interrupt
    stop = threading.Event()
    signals = StartupSignals(stop, PROG)
    signals.install()
    try:
        return _main(argv, stop, signals, t_start)
    except StartupInterrupted:
        return 0   # a signal during start-up: what was started is stopped (finally clauses)


def _init_rcl(argv):
    """Check the arguments and initialise rcl: ``(param sources, own args)``, or an exit status.

    Errors are one line on stderr (status 2); ``--help`` prints the help and exits.
    """
    try:
        sources = params_file_sources(argv)
    except ConfigError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return 2
    try:
        own_args = remove_ros_args(argv)[1:]
        if {'-h', '--help'} & set(own_args):
            build_parser().parse_args(own_args)   # prints the help and exits, rcl unused
        problem = ros_log_folder_problem()
        if problem:
            print(f'{PROG}: error: {problem}', file=sys.stderr)
            return 2
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: BLE001 - rcl's parse errors (bad --ros-args): one line, exit 2
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        first = first.split(', at /')[0]  # drop rcl's C source locations
        print(f'{PROG}: error: invalid ROS arguments: {first}', file=sys.stderr)
        return 2
    return sources, own_args


def _go_live(node, signals) -> None:
    """Start the physics and publish; then what the running node no longer needs goes."""
    node.start()
    signals.disarm()
    node.get_logger().info('running: first state published')
    node.use_realtime_executor()  # before the first spin: its workers inherit it
    # every kernel is loaded now (the last one by start's first publish): LLVM's pages
    # are not needed any more (footprint.py; ~10 ms, the GIL held for 1 ms of it)
    released = release_llvm_pages()
    node.get_logger().debug(f'released {released:.1f} MB of LLVM pages')
    # The start-up's objects (numba's, scipy's, the modules': hundreds of thousands)
    # live as long as the node: moved out of the collector's reach, a full collection
    # no longer scans them. It took 20-67 ms here, with the physics thread waiting;
    # a flood of commands (Python objects each) makes such collections frequent.
    gc.freeze()


def _main(argv, stop, signals, t_start) -> int:
    """Start (a signal ends the start at once, :class:`.startup.StartupSignals`), then spin."""
    started = _init_rcl(argv)
    if isinstance(started, int):
        return started
    sources, own_args = started
    try:
        opts = build_parser().parse_args(own_args)
    except SystemExit:  # --help, or a one-line argument error
        rclpy.try_shutdown()
        raise
    # Imported after the arguments are checked: --help answers without loading the node.
    from .node import BogieSimNode

    running = {}  # what to stop, removed once stopped
    status = 0
    try:
        # the table build and the kernel compile take minutes on a first start
        signals.arm()
        if stop.is_set():
            return 0   # a signal before it was armed
        running['executor'] = MultiThreadedExecutor(num_threads=2)
        running['node'] = node = BogieSimNode(start_paused=opts.paused, param_sources=sources)
        running['executor'].add_node(node)
        if opts.prepare:
            from ..physics.cache import cache_root
            print(f'{PROG}: prepared in {time.monotonic() - t_start:.0f} s: contact table and '
                  f'compiled kernels are in {cache_root()}', file=sys.stderr)
            return 0  # (the finally clause stops what was started)
        if not stop.is_set():
            # A namesake running already: refused before the first message if its claim came
            # during the build (or within about a second); else while running (below).
            node.refuse_namesake(stop)
        if not stop.is_set():
            _go_live(node, signals)
        while not stop.is_set() and rclpy.ok() and node.error is None:
            running['executor'].spin_once(timeout_sec=0.1)
            node.refuse_namesake()  # an older namesake seen late (slow discovery): exit 2
        if node.error is not None:
            # the physics thread died: do not keep a node up that only looks alive
            print(f'{PROG}: error: physics thread stopped: {node.error!r}', file=sys.stderr)
            status = 1
    except ConfigError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        status = 2
    except ExternalShutdownException:
        pass
    except Exception:
        if rclpy.ok() and not stop.is_set():
            raise  # a real error: keep its traceback
        # else: a shutdown under way made an rclpy call fail
    finally:
        _stop_all(running)
    return status

if __name__ == '__main__':
    sys.exit(main())
