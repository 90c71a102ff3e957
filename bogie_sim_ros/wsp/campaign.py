"""A WSP test: one stop, or a campaign of stops drawn from the scenario's ranges.

Every run is the same function (:func:`run_task`) of plain data: the scenario's parameters,
the run index and the conditions drawn for it from (seed, index). Where it runs (this process,
``--jobs`` local processes, or an existing Dask distributed cluster) changes nothing in its
result, so a campaign gives the same JSON for the same seed on any of them. The results are
put in run-index order before anything is written.
"""
import contextlib
import math
import os
import signal
import sys
import threading
import time

from .. import __version__
from ..physics.errors import ConfigError
from .controllers import NONE, check_controller_spec
from .metrics import distribution, extension_percent, summary_figures
from .reference import closed_form_stopping_distance, reference_params
from .runner import AXLE_KEYS, RUN_KEYS, check_runnable, run_stop
from .scenario import draw_conditions

__all__ = ['Terminated', 'WspTestError', 'assemble', 'assemble_result', 'baseline_of',
           'controller_list', 'default_jobs', 'execute', 'reference_of', 'reference_stop',
           'run_cases', 'run_task', 'run_wsp_test', 'sigterm_as_interrupt']


class WspTestError(RuntimeError):
    """The test cannot produce its figures (the reference stop failed, a scheduler was lost)."""


def default_jobs() -> int:
    """All the cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def run_task(task: dict) -> dict:
    """One run of a test (a top-level function of plain data: it pickles for any executor)."""
    params = dict(task['params'])
    params.update(task['overrides'])
    result = run_stop(params, task['block'], task['controller'], task['conditions'],
                      record=task['record'])
    result['index'] = task['index']
    result['transport'] = 'process'   # stepped in this process (the ROS one: ros/wsp_transport)
    return result


PARENT_POLL = 0.5   # s between a worker's looks at whether the campaign's process still runs


def _worker_init():
    # Ctrl-C and SIGTERM are the parent's (a terminal's Ctrl-C and a CI job's timeout reach the
    # whole process group): it stops the campaign, ends the workers and writes the report of
    # the runs done; a worker ended by the signal itself would only break the pool.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    _exit_with_parent()


def _exit_with_parent(poll=PARENT_POLL):
    """End this worker within ``poll`` s of its parent process's end, however that ends.

    A pool's workers wait on a queue whose pipe they hold both ends of, so a parent killed
    without a chance to shut the pool down (SIGKILL, the OOM killer, a CI job's timeout) left
    them waiting for ever, each holding its memory. A parent that ends makes the kernel give
    its children a new parent: the change of ``getppid()`` is the sign, whatever the start
    method (with ``forkserver`` the parent is the server, which ends with the campaign).
    """
    parent = os.getppid()

    def watch():
        while True:
            time.sleep(poll)
            if os.getppid() != parent:
                os._exit(1)   # nothing of a run in progress is worth keeping: no one reads it

    threading.Thread(target=watch, name='exit-with-parent', daemon=True).start()


class _Progress:
    """A one-line progress bar on stderr, only when stderr is a terminal."""

    def __init__(self, total, enabled=None, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.total, self.done, self.failed = total, 0, 0
        self.t0 = time.monotonic()

    def update(self, result):
        self.done += 1
        self.failed += bool(result['failed'])
        if not self.enabled:
            return
        width = 30
        filled = round(width * self.done / self.total)   # Python ints and float: an int
        rate = self.done / max(time.monotonic() - self.t0, 1e-9) * 60.0
        self.stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total}"
                          f' runs, {self.failed} failed, {rate:.1f} runs/min ')
        self.stream.flush()

    def close(self):
        if self.enabled:
            self.stream.write('\n')
            self.stream.flush()


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled as Ctrl-C is (a KeyboardInterrupt, so every Ctrl-C path takes it)."""


def _raise_terminated(signum, frame):
    raise Terminated


@contextlib.contextmanager
def sigterm_as_interrupt():
    """Make SIGTERM raise :class:`Terminated` in the main thread for the duration of the block.

    A CI job's timeout or a scheduler ends a process with SIGTERM, whose default action kills
    it outright: the runs done would be lost. Outside the main thread no handler can be
    installed; a process started with SIGTERM ignored keeps ignoring it.
    """
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGTERM) is signal.SIG_IGN):
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class _StopFlag:
    """Set by Ctrl-C or SIGTERM; ``signum`` says which came first."""

    def __init__(self):
        self.event = threading.Event()
        self.signum = None

    def __call__(self, signum, frame):
        if self.signum is None:
            self.signum = signum
        self.event.set()

    def is_set(self):
        return self.event.is_set()

    def exception(self):
        return Terminated if self.signum == signal.SIGTERM else KeyboardInterrupt


@contextlib.contextmanager
def _stop_signals_as_flag():
    """Turn Ctrl-C and SIGTERM into a flag the run loop polls, for the duration of the block.

    Python raises KeyboardInterrupt wherever the main thread is when the signal lands: inside
    concurrent.futures' own locks (a ``wait`` holding the futures' conditions, a ``submit``
    starting workers) it can leave the pool's manager thread blocked, and inside a finalizer it
    is printed and dropped (CPython gh-125886 describes the family). A flag checked between
    waits stops the pool at a point where its state is whole. Outside the main thread no
    handler can be installed, and a signal the process was started with ignored (``nohup``, a
    job without job control) stays ignored.
    """
    stop = _StopFlag()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return
    previous = {}
    for signum in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(signum) is not signal.SIG_IGN:
            previous[signum] = signal.signal(signum, stop)
    try:
        yield stop
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def _kill_workers(pool):
    """End a process pool's workers now, the runs they hold with them.

    ``shutdown(cancel_futures=True)`` drops only the runs not started and then waits for the
    running ones: up to a whole stop (a minute) after a Ctrl-C. ProcessPoolExecutor has no
    public way to end its workers before Python 3.14 (``kill_workers``).
    """
    kill = getattr(pool, 'kill_workers', None)
    if kill is not None:   # pragma: no cover - Python 3.14
        kill()
        return
    for proc in list((getattr(pool, '_processes', None) or {}).values()):
        with contextlib.suppress(OSError, ValueError, AttributeError):
            proc.kill()


def _execute_local(tasks, jobs, on_result):
    """Run tasks on ``jobs`` local processes (in this process for 1); stop on Ctrl-C/SIGTERM.

    On a stop every run finished by then is passed to ``on_result``, the runs in progress are
    ended with their workers, and KeyboardInterrupt (:class:`Terminated` for SIGTERM) raised.
    """
    if jobs <= 1 or len(tasks) <= 1:
        for task in tasks:
            on_result(run_task(task))
        return
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    with _stop_signals_as_flag() as stop:
        pool = ProcessPoolExecutor(max_workers=min(jobs, len(tasks)), initializer=_worker_init)
        pending = set()
        try:
            pending = {pool.submit(run_task, task) for task in tasks}
            while pending and not stop.is_set():
                # a short timeout so that a Ctrl-C is seen within 0.2 s, not after a run
                done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                for fut in sorted(done, key=id):
                    on_result(fut.result())
            if stop.is_set():
                # the runs that finished while the stop was being noticed are kept too
                finished = {f for f in pending if f.done() and not f.cancelled()}
                pending -= finished
                for fut in finished:
                    if fut.exception() is None:
                        on_result(fut.result())
        finally:
            if pending:   # a stop or an error: the runs in progress are not waited for
                _kill_workers(pool)
            pool.shutdown(wait=True, cancel_futures=True)
    if stop.is_set():
        raise stop.exception()


def _connect_dask(address):
    """Return a client of the Dask scheduler at ``address``; ConfigError if unreachable."""
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError("--scheduler needs dask.distributed: pip install "
                          "'bogie_sim_ros[dask]' (or \"dask[distributed]\")") from None
    try:
        return Client(address, timeout=10)
    except (OSError, TimeoutError, ValueError) as exc:
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ConfigError(f'--scheduler {address}: cannot reach the Dask scheduler: '
                          f'{text}') from None


def _execute_dask(tasks, client, address, on_result):
    """Run tasks on an existing Dask distributed cluster (same task function)."""
    from distributed import as_completed

    futures = []
    try:
        futures = client.map(run_task, tasks, pure=False)
        for fut in as_completed(futures):
            on_result(fut.result())
    except (OSError, TimeoutError) as exc:
        raise WspTestError(f'--scheduler {address}: lost the Dask cluster: {exc}') from None
    finally:
        unfinished = [f for f in futures if not f.done()]
        if unfinished:   # Ctrl-C or a lost cluster: drop what has not run
            client.cancel(unfinished)


def execute(tasks, jobs, client, address, on_result):
    """Run ``tasks`` on the Dask cluster of ``client`` if given, else on ``jobs`` processes."""
    if client is not None:
        _execute_dask(tasks, client, address, on_result)
    else:
        _execute_local(tasks, jobs, on_result)


def _total_air(run):
    air = [a['air_used'] for a in run['axles']]
    return None if not air or any(a is None for a in air) else float(sum(air))


def controller_list(controller) -> list:
    """Return the controllers of a test: one spec or a sequence of them, each named once."""
    names = [controller] if isinstance(controller, str) else list(controller)
    if not names:
        raise ConfigError('--controller: no controller given')
    seen = set()
    for name in names:
        if name in seen:
            raise ConfigError(f'--controller {name}: given twice')
        seen.add(name)
    return names


def baseline_of(controllers) -> str:
    """Return the controller the others are compared with: ``none`` if run, else the first."""
    return NONE if NONE in controllers else controllers[0]


def _summarise(done, requested, interrupted, reference_sliding) -> dict:
    ok = [r for r in done if not r['failed']]
    return {
        'requested': requested, 'runs': len(done), 'completed': len(ok),
        'failed': len(done) - len(ok),
        'wrm_flagged': sum(1 for r in ok if any(a['wrm_flag'] for a in r['axles'])),
        'complete': (not interrupted) and len(done) == requested,
        'interrupted': interrupted,
        'reference_sliding': reference_sliding,
        'extension_percent': distribution([r['extension_percent'] for r in ok]),
        'air_used': distribution([_total_air(r) for r in ok]),
        **summary_figures(ok),
    }


def reference_of(params: dict, block: dict, num_axles: int, record: bool = True) -> dict:
    """Return the reference stop of a condition (simulated, no WSP) and its closed form."""
    from ..physics.params import resolve_params

    closed = closed_form_stopping_distance(resolve_params(params), block, num_axles)
    run = run_stop(reference_params(params, block), block, NONE, record=record)
    if run['failed']:
        raise WspTestError(f"reference stop failed: {run['error']}")
    return {'run': run, 'closed': closed,
            'sliding': any(a['time_sliding'] > 0.0 for a in run['axles'])}


def _with_reference(run, ref):
    """Set a run's reference figures and its extension from the reference it belongs to."""
    run['reference_stopping_distance'] = ref['run']['stopping_distance']
    run['reference_stopping_distance_closed_form'] = ref['closed']['stopping_distance']
    if not run['failed']:
        run['extension_percent'] = extension_percent(run['stopping_distance'],
                                                     ref['run']['stopping_distance'])


def reference_stop(scenario) -> tuple:
    """Return the scenario's reference stop (simulated, with its traces) and its closed form.

    WspTestError if the reference stop fails.
    """
    ref = reference_of(scenario.params, scenario.block, scenario.num_axles)
    return ref['run'], ref['closed']


def assemble_result(scenario, controller: str, runs, seed: int, done: list, reference: dict,  # noqa: PLR0913 - to split
                    closed: dict, interrupted: bool, requested: int) -> dict:
    """Return the result of one controller's runs done elsewhere (index order).

    For runs that did not go through :func:`run_cases` (a stop recorded elsewhere, a
    controller reached another way): their extensions against ``reference`` and the summary,
    in the document :func:`run_wsp_test` gives. The caller sets ``wall_time``, ``jobs`` and
    ``scheduler``.
    """
    ref = {'run': reference, 'closed': closed,
           'sliding': any(a['time_sliding'] > 0.0 for a in reference['axles'])}
    for run in done:
        run.setdefault('labels', {})
        _with_reference(run, ref)
    per = {controller: {'runs': done,
                        'summary': _summarise(done, requested, interrupted, ref['sliding'])}}
    out = {'controllers': per, 'wall_time': 0.0, 'jobs': 1,
           'interrupted': KeyboardInterrupt() if interrupted else None}
    return assemble(out, [controller], scenario=os.path.basename(scenario.path),
                    seed=seed if runs is not None else None, campaign=runs is not None,
                    references=[ref], scheduler=None)


def _tasks(cases, controllers, record):
    """One task per (case, controller), the controllers of a case side by side."""
    tasks = []
    for case in cases:
        for c in controllers:
            tasks.append({'params': case['params'], 'block': case['block'], 'controller': c,
                          'index': len(tasks), 'overrides': case['overrides'],
                          'conditions': case['conditions'], 'record': record})
    return tasks


def run_cases(cases, controllers, jobs, client=None, scheduler=None, single=False,  # noqa: PLR0913 - to split
              progress=None, on_result=None, trace_worst=True) -> dict:
    """Run every case with every controller; return the runs and summaries per controller.

    ``cases``: ``[{'params', 'block', 'overrides', 'conditions', 'reference', 'labels'}]``
    with ``reference`` from :func:`reference_of` (shared by the cases it serves) and
    ``labels`` the keys a case's runs carry into the JSON. ``single``: one case, every run
    with its traces; otherwise the first controller's run with the largest extension is
    simulated again with its traces, for every controller. Closes ``client``.
    """
    nc = len(controllers)
    tasks = _tasks(cases, controllers, record=single)
    results = {}
    bar = _Progress(len(tasks), enabled=progress)

    def collect(result):
        results[result['index']] = result
        bar.update(result)
        if on_result is not None:
            on_result(result)

    interrupted = None
    t_wall = time.monotonic()
    try:
        if progress is not False:   # the runs start (a Ctrl-C from now on keeps the runs done)
            refs = {id(c['reference']): c['reference'] for c in cases}
            what = (f"reference stop {cases[0]['reference']['run']['stopping_distance']:.2f} m"
                    if len(refs) == 1 else f'{len(refs)} reference stops')
            print(f"bogie_sim: {what}; {len(tasks)} run(s) on "
                  f"{1 if client else min(jobs, len(tasks))} job(s)"
                  + (f' of {scheduler}' if client else ''), file=sys.stderr, flush=True)
        execute(tasks, jobs, client, scheduler, collect)
    except KeyboardInterrupt as exc:   # Ctrl-C, or SIGTERM (Terminated)
        interrupted = exc
    finally:
        bar.close()
        if client is not None:
            client.close()
    wall = time.monotonic() - t_wall
    per = {}
    for ci, name in enumerate(controllers):
        done = []
        for k, case in enumerate(cases):
            run = results.get(k * nc + ci)
            if run is None:
                continue
            run['index'] = k
            run['labels'] = dict(case.get('labels') or {})
            _with_reference(run, case['reference'])
            done.append(run)
        sliding = any(c['reference']['sliding'] for c in cases)
        per[name] = {'runs': done,
                     'summary': _summarise(done, len(cases), interrupted is not None, sliding)}
    ok = [r for r in per[controllers[0]]['runs'] if not r['failed']]
    if not single and ok and trace_worst and interrupted is None:
        try:
            _trace_again(max(ok, key=lambda r: r['extension_percent'])['index'], tasks, per,
                         controllers, jobs)
        except KeyboardInterrupt as exc:   # every run is done: only the plots' traces lack
            interrupted = exc
    return {'controllers': per, 'wall_time': wall, 'interrupted': interrupted,
            'jobs': 1 if client else min(jobs, len(tasks))}


def _trace_again(k, tasks, per, controllers, jobs):
    """Simulate case ``k`` again with its traces for every controller (for the plots).

    The controllers' runs go side by side on ``jobs`` local processes. A run is a function of
    its task alone: the run again must give the same stop.
    """
    nc = len(controllers)
    firsts = {}
    for ci, name in enumerate(controllers):
        first = next((r for r in per[name]['runs'] if r['index'] == k), None)
        if first is not None and not first['failed']:
            firsts[k * nc + ci] = (name, first)
    again = {}
    _execute_local([dict(tasks[i], record=True) for i in firsts], jobs,
                   lambda r: again.__setitem__(r['index'], r))
    for i, (name, first) in firsts.items():
        if again[i]['stopping_distance'] != first['stopping_distance']:
            raise WspTestError(f"run {k} ({name}) did not repeat (stopping distance "
                               f"{again[i]['stopping_distance']!r} m, first "
                               f"{first['stopping_distance']!r} m)")
        first['trace'] = again[i]['trace']


def run_wsp_test(scenario, controller='builtin', runs: int | None = None,  # noqa: PLR0913 - to split
                 jobs: int | None = None, seed: int = 0, scheduler: str | None = None,
                 progress: bool | None = None, on_result=None,
                 trace_worst: bool = True) -> dict:
    """Run a WSP test; returns ``{'runs': [...], 'summary': {...}, 'reference': {...}, ...}``.

    ``runs`` None: one stop with the scenario's own adhesion condition; N: a campaign of N stops
    with the conditions drawn from the ranges of ``wsp_test.campaign.*`` with ``seed``.
    ``controller``: one spec, or a list of them run on the same conditions side by side
    (``controllers`` then holds each one's ``{'runs', 'summary'}``; ``runs`` and ``summary``
    are the first one's). ``jobs``: local processes (default: all cores); ``scheduler``: the
    address of a Dask scheduler (``tcp://HOST:PORT``) to run on instead. Ctrl-C or SIGTERM
    stops a campaign: the runs done are returned with ``summary['complete'] = False``.
    ``on_result(result)`` is called as each run finishes (in completion order). A single run
    carries its sampled traces under ``trace`` (not part of the JSON); in a campaign only the
    run with the largest extension does (simulated again, unless ``trace_worst`` is false).
    """
    controllers = controller_list(controller)
    for name in controllers:
        check_controller_spec(name)
        check_runnable(scenario, name)
    block = scenario.block
    if runs is not None:
        if runs < 1:
            raise ConfigError(f'--runs: {runs} must be at least 1')
        if not block['campaign.friction_coefficient']:
            raise ConfigError(f'{scenario.path}: --runs needs ranges to draw from: wsp_test '
                              "'campaign.friction_coefficient' (and 'campaign.zone_start', "
                              "'campaign.zone_length' for a zone)")
    jobs = default_jobs() if jobs is None else jobs
    if jobs < 1:
        raise ConfigError(f'--jobs: {jobs} must be at least 1')
    with sigterm_as_interrupt():
        client = _connect_dask(scheduler) if scheduler else None   # unreachable: before a run
        try:
            reference = reference_of(scenario.params, block, scenario.num_axles)
        except BaseException:
            if client is not None:
                client.close()
            raise
        if runs is None:
            drawn = [{'overrides': {}, 'conditions': {}}]
        else:
            drawn = [draw_conditions(block, seed, k) for k in range(runs)]
        cases = [{'params': scenario.params, 'block': block, 'overrides': d['overrides'],
                  'conditions': d['conditions'], 'reference': reference} for d in drawn]
        out = run_cases(cases, controllers, jobs, client, scheduler, single=runs is None,
                        progress=progress, on_result=on_result, trace_worst=trace_worst)
    return assemble(out, controllers, scenario=os.path.basename(scenario.path),
                    seed=seed if runs is not None else None, campaign=runs is not None,
                    references=[reference], scheduler=scheduler)


def assemble(out, controllers, scenario, seed, campaign, references, scheduler) -> dict:
    """Return the result of a test from :func:`run_cases` (the first controller's on top)."""
    first = out['controllers'][controllers[0]]
    return {'version': __version__, 'scenario': scenario,
            'controller': controllers[0], 'controller_names': list(controllers),
            'baseline': baseline_of(controllers), 'controllers': out['controllers'],
            'seed': seed, 'campaign': campaign, 'runs': first['runs'],
            'summary': first['summary'], 'reference': references[0]['run'],
            'closed_form': references[0]['closed'], 'references': references,
            'wall_time': out['wall_time'], 'jobs': out['jobs'], 'scheduler': scheduler,
            'interrupted_by': out['interrupted']}


def _run_entry(r: dict) -> dict:
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        return v

    entry = {'index': r['index'], **(r.get('labels') or {}),
             'conditions': r.get('conditions') or {}}
    for key in RUN_KEYS:
        if key == 'axles':
            entry['axles'] = [{'index': i, **{k: clean(a[k]) for k in AXLE_KEYS}}
                              for i, a in enumerate(r['axles'])]
        else:
            entry[key] = clean(r[key])
    if 'limits' in r:
        entry['limits'] = r['limits']
        entry['passed'] = r['passed']
    return entry


def json_document(result: dict) -> dict:
    """Return the ``--json`` document: stable keys, SI units, no wall-clock figures.

    The same seed and version give the same document on any executor. A programme's runs are
    its ``cases``; with several controllers ``controllers`` holds each one's ``{runs,
    summary}`` and the top-level runs and summary are the first one's.
    """
    closed = result['closed_form']
    ref = result['reference']
    runs_key = 'cases' if result.get('programme') else 'runs'
    doc = {
        'version': result['version'], 'scenario': result['scenario'],
        'controller': result['controller'], 'seed': result['seed'],
        'reference': {
            'stopping_distance': ref['stopping_distance'],
            'stopping_time': ref['stopping_time'],
            'mean_deceleration': ref['mean_deceleration'],
            'closed_form': {k: closed[k] for k in sorted(closed)},
        },
    }
    if result.get('programme'):
        doc['programme'] = result['programme']
        doc['references'] = result['programme_references']
    doc[runs_key] = [_run_entry(r) for r in result['runs']]
    doc['summary'] = result['summary']
    if len(result.get('controller_names') or ()) > 1:
        doc['baseline'] = result['baseline']
        doc['controllers'] = {name: {'runs': [_run_entry(r) for r in c['runs']],
                                     'summary': c['summary']}
                              for name, c in result['controllers'].items()}
    return doc


__all__ += ['json_document']


def runs_per_minute(scenario_path: str, runs: int | None = None, jobs: int | None = None,
                    controller: str = 'builtin', overrides: dict | None = None,
                    client=None) -> dict:
    """Throughput of WSP test runs (the ``wsp_test_runs_per_minute`` benchmark figure).

    A campaign of ``runs`` stops (default: two per job) of ``scenario_path``'s own condition
    (no draws: every run is the scenario's stop) on ``jobs`` local processes (default: all
    cores), or on the Dask cluster of ``client`` (``jobs`` then only sets the default number
    of runs); the wall time covers the runs only, from the first submitted to the last done
    (process start-up included), not the reference stop. That is run first, in this process,
    as :func:`run_wsp_test` runs it: the local workers then start as a campaign's do, forked
    from a process that has loaded the kernels and the model table. Returns
    ``{'runs_per_minute', 'runs', 'jobs', 'wall_time'}``.
    """
    from .scenario import load_scenario

    scenario = load_scenario(scenario_path, overrides)
    jobs = default_jobs() if jobs is None else jobs
    runs = 2 * jobs if runs is None else runs
    block = scenario.block
    reference_of(scenario.params, block, scenario.num_axles, record=False)
    tasks_done = []
    t0 = time.monotonic()
    tasks = [{'params': scenario.params, 'block': block, 'controller': controller,
              'index': k, 'overrides': {}, 'conditions': {}, 'record': False}
             for k in range(runs)]
    with sigterm_as_interrupt():
        execute(tasks, jobs, client, 'the benchmark\'s cluster', tasks_done.append)
    wall = time.monotonic() - t0
    failed = [r['error'] for r in tasks_done if r['failed']]
    if failed:
        raise WspTestError(f'benchmark run failed: {failed[0]}')
    return {'runs_per_minute': 60.0 * runs / wall, 'runs': runs, 'jobs': jobs,
            'wall_time': wall}


__all__ += ['runs_per_minute']
