"""
``suspension study``: a Monte Carlo robustness atlas, scheduled on Dask distributed.

The study of ``study.yaml`` (:mod:`suspension_sim.app.study_config`) is split into tasks,
each a batch of runs of one controller (:mod:`suspension_sim.evaluation.study_runs`),
submitted to a Dask cluster: by default an embedded ``LocalCluster`` with one
single-threaded worker process per core, or the scheduler of ``--scheduler
tcp://HOST:PORT``. Dask is used rather than a process pool of our own for what a study on
a cluster needs and is hard to get right: a scheduler that reschedules the tasks of a
worker that dies, retries, remote workers, and a dashboard when wanted.

Each finished task's rows are appended to ``results.csv`` at once (flushed and synced), so
an interrupted study keeps what it has done; run the same command again and only the
missing runs are computed (``study.json`` holds the study's fingerprint, and a folder of
another study is refused). At the end ``results.csv`` is rewritten in run order: the file
does not depend on the number of workers nor on the order tasks finished. The figures and
``study.md`` are written from it (:mod:`suspension_sim.app.study_report`).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import csv
from dataclasses import replace
import hashlib
import io
import json
import logging
import os
from pathlib import Path
import sys
import time
from typing import Any, Callable, Iterator

from suspension_control.estimators import load_loop
from suspension_control.registry import gains_over_printed, load_gains
from suspension_control.vehicle_registry import is_vehicle_law, load_vehicle_gains
from suspension_msgs_py import topics
from suspension_msgs_py.config import ConfigError
from suspension_sim.app.dask_config import load_dask_settings
from suspension_sim.app.progress import Progress
from suspension_sim.app.study_config import (AXES, fingerprint, law_of, load_study,
                                             plan_study, QUARTER_CAR, SHARED_GAINS,
                                             shared_label, StudyConfig, tasks)
from suspension_sim.app.study_report import write_report
from suspension_sim.evaluation.criteria import load_criteria
from suspension_sim.evaluation.model_study_runs import (model_columns, ModelTask,
                                                        run_model_task)
from suspension_sim.evaluation.study_runs import (columns, INTEGER_COLUMNS, NOISY_SENSORS,
                                                  run_task, SCORE_COLUMNS, Task)
from suspension_sim.models.registry import load_model_params
from suspension_sim.params import load_plant
from suspension_sim.scenario import load_scenario
from suspension_sim.sensors import load_sensors

RESULTS = 'results.csv'
META = 'study.json'
#: The scenario whose random road (its spectrum, cut-off, grid) every study run varies.
BASE_SCENARIO = 'random_d'


class StudyError(RuntimeError):
    """The study could not finish (timeout, a task that kept failing); one-line message."""


#: s a worker of the embedded cluster may take to close at the end before it is killed.
WORKER_STOP_WAIT = 30.0
#: The only interface the embedded cluster listens on: nothing is reachable from the network.
LOCALHOST = topics.LOCALHOST


def dashboard_address(text: str | None) -> str:
    """
    Return the Dask dashboard address of ``--dashboard [HOST:]PORT``.

    Left out, ``127.0.0.1:0``: localhost, a free port. (The scheduler always serves its
    HTTP routes; with no address Dask would take port 8787, and with a bare port every
    interface.) A port alone listens on localhost too; another interface only when it is
    named.
    """
    if text is None:
        return f'{LOCALHOST}:0'
    host, sep, port = str(text).rpartition(':')
    host = host if sep and host else LOCALHOST
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ConfigError(f'--dashboard {text}: expected [HOST:]PORT with PORT in 0..65535')
    return f'{host}:{int(port)}'


@contextlib.contextmanager
def embedded_cluster(workers: int | None = None,
                     settings_file: str | os.PathLike | None = None,
                     dashboard: str | None = None) -> Iterator[Any]:
    """
    Start a LocalCluster of ``workers`` one-thread processes (default: one per core).

    It runs under ``config/dask.yaml``'s settings (:func:`load_dask_settings`: Dask's
    background diagnostics off or slowed, for the cores the workers need); closed on exit.
    The scheduler, the workers and the dashboard listen on localhost only, the dashboard on
    another interface only when ``dashboard`` names it (:func:`dashboard_address`).
    """
    import dask
    from distributed import LocalCluster

    settings = load_dask_settings(settings_file)
    # The workers are spawned inside the block, so they inherit the settings too.
    with dask.config.set(settings), \
            LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                         processes=True, host=LOCALHOST,
                         dashboard_address=dashboard_address(dashboard),
                         silence_logs=logging.ERROR) as cluster:
        yield cluster


def _close_workers(client: Any, cluster: Any) -> None:
    """
    Stop the workers through their nannies while the scheduler still runs; wait for them.

    Two endings left a traceback on a busy machine. The cluster's own close has the
    scheduler drop its workers before they are stopped, and a worker's heartbeat then met a
    closed scheduler ("Failed to communicate with scheduler during heartbeat", a
    CommClosedError). A worker retired by the scheduler closes itself instead, and its
    process exits with its nanny's stop-queue reader still blocked: the reader failed as the
    queue closed under it ("Worker process died unexpectedly", a TypeError). A nanny asked
    to close sends its worker the stop message that reader waits for; the worker then closes
    and unregisters from the running scheduler, and the nanny waits for its process to end
    (killing it after :data:`WORKER_STOP_WAIT`). The cluster's close finds them closed.
    """
    with contextlib.suppress(Exception):   # a worker already gone: the cluster closes it
        # Each worker logs an INFO line as its stream from the scheduler closes: no news.
        client.run(_quiet_shutdown)
        cluster.sync(_close_all, list(cluster.workers.values()),
                     callback_timeout=2 * WORKER_STOP_WAIT)


async def _close_all(nannies: list[Any]) -> None:
    """Close every one of ``nannies`` (Dask's): each stops its worker and waits for it."""
    await asyncio.gather(*(nanny.close(timeout=WORKER_STOP_WAIT, reason='study-finished')
                           for nanny in nannies))


def _quiet_shutdown() -> None:
    """
    In a worker about to be retired: its closing connections log from warnings up.

    Its heartbeat to the scheduler may still be in flight when a starved machine lets the
    ordered close run late (past ``WORKER_STOP_WAIT``, the cluster's own close then ends
    it): the heartbeat's expected failure, logged with a traceback, is not reported.
    """
    logging.getLogger('distributed.core').setLevel(logging.WARNING)
    logging.getLogger('distributed.worker').setLevel(logging.CRITICAL)


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int | None,
                dashboard: str | None = None) -> Iterator[Any]:
    """
    Return a Dask client: to ``scheduler``, or to an :func:`embedded_cluster` closed on exit.

    The embedded cluster closes in order: its workers (stopped by their nannies, waited
    for until their processes have ended), the client, then the scheduler.
    """
    # Dask is imported here: only study needs it, and it takes a while to import.
    from distributed import Client

    if scheduler:
        with Client(scheduler, timeout='30s') as client:
            yield client
        return
    with embedded_cluster(workers, dashboard=dashboard) as cluster:
        with Client(cluster) as client:
            try:
                yield client
            finally:
                _close_workers(client, cluster)


def study_gains(config: StudyConfig, path: str | os.PathLike | None = None,
                ) -> dict[str, dict]:
    """
    Return each controller label's gains: those of ``path`` where it has a section, else printed.

    ``path`` is a gains file as ``suspension tune`` writes it (``--gains``); a controller
    without a section there keeps the gains of ``controllers.yaml``. A shared setting
    (``tdc_shared``) is its law's gains with ``shared_from``'s Lambda_p, Lambda_d and M_bar
    (:data:`SHARED_GAINS`) from the same source: the paper's setting of its comparison.
    """
    if config.model != QUARTER_CAR:
        return _model_gains(config, path)
    chosen = gains_over_printed(path) if path is not None else {}
    gains = {name: chosen[name] if name in chosen else load_gains(name)
             for name in config.controllers}
    donor = gains.get(config.shared_from, {})
    for law in config.shared:
        taken = {k: donor[k] for k in SHARED_GAINS if k in donor and k in gains[law]}
        gains[shared_label(law)] = dict(gains[law], **taken)
    return gains


def _model_gains(config: StudyConfig, path: str | os.PathLike | None) -> dict[str, dict]:
    """
    Return each law's printed gains on a model other than the quarter car (its fingerprint).

    Every corner runs them with its own share of M_bar; a gains file is the quarter car's
    tuning and is refused.
    """
    if path is not None:
        raise ConfigError(f'--gains {path}: the {config.model} runs the printed gains '
                          '(per corner with its own M_bar); tuned gains are the quarter '
                          "car's")
    return {name: load_vehicle_gains(name) if is_vehicle_law(name) else load_gains(name)
            for name in config.controllers}


def _digest(config: StudyConfig, gains: dict[str, dict]) -> str:
    """Return the fingerprint of the study plus the plant, gains, loop and sensors it uses."""
    gains_text = json.dumps(gains, sort_keys=True, default=list)
    if config.model != QUARTER_CAR:     # the model's parameters, the gains and the loop
        params = load_model_params(config.model)
        parts = (repr(params), gains_text, repr(load_loop(params.step)))
    else:
        criteria = load_criteria()
        plant = criteria.plant(load_plant())
        # Without the file's path: the same study run from another checkout resumes.
        parts = (repr(plant), repr(replace(criteria, source='')), gains_text,
                 repr(load_loop(plant.step)), repr(load_sensors(NOISY_SENSORS)))
    return hashlib.sha256((fingerprint(config) + ''.join(parts)).encode()).hexdigest()[:16]


def _format(value: Any) -> str:
    return repr(value) if isinstance(value, float) else str(value)


def _parse(name: str, text: str) -> Any:
    if name in ('controller', 'road_class'):
        return text
    if name in INTEGER_COLUMNS and text != 'nan':   # a refused run has no counts
        return int(text)
    return float(text)


def read_rows(path: Path, names: list[str]) -> dict[int, dict[str, Any]]:
    """Return the complete rows of ``results.csv`` by run index (a torn last line is dropped)."""
    if not path.is_file():
        return {}
    rows: dict[int, dict[str, Any]] = {}
    with path.open(newline='') as handle:
        reader = csv.reader(handle)
        if next(reader, None) != names:
            raise ConfigError(f'{path}: not the results of this study (other columns)')
        for cells in reader:
            if len(cells) != len(names):
                continue
            try:
                row = {n: _parse(n, c) for n, c in zip(names, cells)}
            except ValueError:
                continue
            rows.setdefault(row['index'], row)
    return rows


def _append(path: Path, names: list[str], rows: list[dict[str, Any]]) -> None:
    """Append rows in one write, flushed and synced: a crash loses at most this task."""
    new = not path.exists()
    buffer = io.StringIO()
    if not new and path.stat().st_size:
        with path.open('rb') as handle:
            handle.seek(-1, os.SEEK_END)
            if handle.read(1) != b'\n':
                buffer.write('\n')  # end a line torn by a crash: it stays unreadable
    writer = csv.writer(buffer, lineterminator='\n')
    if new:
        writer.writerow(names)
    for row in rows:
        writer.writerow([_format(row[n]) for n in names])
    with path.open('a', newline='') as handle:
        handle.write(buffer.getvalue())
        handle.flush()
        os.fsync(handle.fileno())


def _rewrite(path: Path, names: list[str], rows: dict[int, dict[str, Any]]) -> None:
    tmp = path.with_name(path.name + '.tmp')
    with tmp.open('w', newline='') as handle:
        writer = csv.writer(handle, lineterminator='\n')
        writer.writerow(names)
        for index in sorted(rows):
            writer.writerow([_format(rows[index][n]) for n in names])
    tmp.replace(path)


def _prepare(config: StudyConfig, out: Path,
             gains: dict[str, dict]) -> tuple[list[str], dict[int, dict]]:
    """Check (or write) the folder's fingerprint; the rows already done."""
    out.mkdir(parents=True, exist_ok=True)
    digest = _digest(config, gains)
    meta = out / META
    if meta.is_file():
        previous = json.loads(meta.read_text()).get('fingerprint')
        if previous != digest:
            raise ConfigError(f'{out}: holds another study (fingerprint {previous}, this one '
                              f'{digest}); use another --out or remove the folder')
    elif (out / RESULTS).exists():
        raise ConfigError(f'{out / RESULTS}: exists without {META}; use another --out')
    meta.write_text(json.dumps({'fingerprint': digest, 'config': config.source,
                                'runs': len(plan_study(config))}, indent=1))
    names = result_columns(config)
    return names, read_rows(out / RESULTS, names)


def result_columns(config: StudyConfig) -> list[str]:
    """Return the columns of the study's ``results.csv`` (its model's scores)."""
    if config.model == QUARTER_CAR:
        return columns(list(AXES))
    return model_columns(config.model, load_model_params(config.model), config.axis_names)


def task_runner(config: StudyConfig) -> Callable[[Any], list[dict[str, Any]]]:
    """Return the function a worker runs a task of the study's model with."""
    return run_task if config.model == QUARTER_CAR else run_model_task


def pending_tasks(config: StudyConfig, done: dict[int, dict],
                  gains: dict[str, dict]) -> list[Task]:
    """Return the tasks with a run not yet in ``results.csv``, as picklable :class:`Task`."""
    scenario = load_scenario(BASE_SCENARIO)
    if config.model != QUARTER_CAR:
        params = load_model_params(config.model)
        return [ModelTask(batch[0].controller, tuple(batch), config.model, params, scenario,
                          config.duration, config.seed, gains[batch[0].controller])
                for batch in tasks(config, plan_study(config))
                if any(run.index not in done for run in batch)]
    criteria = load_criteria()
    plant = criteria.plant(load_plant())
    sensors = load_sensors(NOISY_SENSORS)
    return [Task(batch[0].controller, tuple(batch), scenario, plant, config.duration,
                 config.seed, sensors, gains[batch[0].controller], criteria,
                 law_of(batch[0].controller))
            for batch in tasks(config, plan_study(config))
            if any(run.index not in done for run in batch)]


def run_study(config: StudyConfig, out: str | os.PathLike, scheduler: str | None = None,
              workers: int | None = None, show_progress: bool = True,
              on_task: Callable[[int, Any], None] | None = None,
              report: bool = True,
              gains_file: str | os.PathLike | None = None,
              dashboard: str | None = None) -> dict[str, Any]:
    """
    Run (or resume) the study into ``out``; return what was written.

    ``on_task(done, client)`` is called after each finished task (tests use it to kill a
    worker or interrupt the study mid-way); ``report=False`` writes ``results.csv`` only;
    ``gains_file``: the controllers it has a section for run with its gains
    (:func:`study_gains`), part of the study's fingerprint; ``dashboard``: the embedded
    cluster's dashboard address (:func:`dashboard_address`; default localhost).
    """
    out = Path(out)
    gains = study_gains(config, gains_file)
    names, done = _prepare(config, out, gains)
    pending = pending_tasks(config, done, gains)
    total = len(plan_study(config))
    progress = Progress('study', sum(len(t.runs) for t in pending), 'runs') \
        if show_progress else None
    started = time.monotonic()
    if pending:
        _schedule(config, pending, out / RESULTS, names, (scheduler, workers, dashboard),
                  _digest(config, gains), progress, on_task)
    rows = read_rows(out / RESULTS, names)
    missing = total - len(rows)
    if missing:
        raise StudyError(f'{missing} of {total} runs missing from {out / RESULTS}')
    _rewrite(out / RESULTS, names, rows)
    written = write_report([rows[i] for i in sorted(rows)], config, out) if report else {}
    return {'runs': total, 'computed': sum(len(t.runs) for t in pending),
            'seconds': time.monotonic() - started, 'results': out / RESULTS, **written}


def _schedule(config, pending, path, names, cluster, digest, progress, on_task) -> None:
    from distributed import as_completed

    with dask_client(*cluster) as client:
        futures = [client.submit(task_runner(config), task, pure=False,
                                 retries=config.retries,
                                 key=f'suspension-study-{digest}-{task.runs[0].index}')
                   for task in pending]
        finished = 0
        try:
            for future in as_completed(futures, timeout=config.timeout):
                rows = future.result()
                _append(path, names, rows)
                finished += 1
                if progress is not None:
                    progress.advance(len(rows))
                if on_task is not None:
                    on_task(finished, client)
        except TimeoutError:
            raise StudyError(f'the study did not finish within {config.timeout:g} s '
                             f'({finished} of {len(pending)} tasks); run again to resume'
                             ) from None
        finally:
            client.cancel(futures)


def cmd_study(args: argparse.Namespace) -> int:
    config = load_study(args.config, quick=args.quick, model=getattr(args, 'model', None))
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f'--workers {args.workers}: must be at least 1')
    if args.dashboard is not None:
        dashboard_address(args.dashboard)       # refused before the cluster starts
    try:
        written = run_study(config, args.out, args.scheduler, args.workers,
                            gains_file=args.gains, dashboard=args.dashboard)
    except StudyError as exc:
        print(f'suspension study: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f'suspension study: interrupted; finished runs are in {args.out}/{RESULTS} '
              '(the same command resumes)', file=sys.stderr)
        return 130
    print(f"study: {written['runs']} runs ({written['computed']} computed now) in "
          f"{written['seconds']:.1f} s; wrote {written['results']}, {written['markdown']}, "
          f"{', '.join(str(p) for p in written['figures'])}")
    return 0


def add_parser(commands: Any, handler: Callable | None = None) -> argparse.ArgumentParser:
    """Register ``suspension study`` on the CLI's subcommands."""
    study = commands.add_parser(
        'study', help='Monte Carlo robustness atlas of every controller on Dask distributed '
                      '(resumable)')
    study.add_argument('--quick', action='store_true',
                       help="study.yaml's quick sweep: two values per axis, short runs")
    study.add_argument('--scheduler', default=None, metavar='tcp://HOST:PORT',
                       help='an existing Dask scheduler (default: an embedded LocalCluster)')
    study.add_argument('--workers', type=int, default=None,
                       help='LocalCluster worker processes (default: one per core)')
    study.add_argument('--dashboard', default=None, metavar='[HOST:]PORT',
                       help="the embedded cluster's Dask dashboard (default: 127.0.0.1 on a "
                            'free port; another interface only when HOST names it)')
    study.add_argument('--config', default=None, metavar='FILE',
                       help='study settings (default: config/study.yaml, with --model '
                            'config/study_MODEL.yaml)')
    study.add_argument('--model', default=None, metavar='NAME',
                       help="the vehicle model (quarter_car, half_car); the file's model "
                            "field must match (default: the file's, the quarter car)")
    study.add_argument('--gains', default=None, metavar='FILE',
                       help='gains YAML (as suspension tune writes it) for the controllers '
                            'it has a section for (default: controllers.yaml)')
    study.add_argument('--out', default=os.path.join('results', 'study'), metavar='DIR',
                       help='output folder; an unfinished study there is resumed '
                            '(default: results/study)')
    study.set_defaults(handler=handler or cmd_study)
    return study


__all__ = ['LOCALHOST', 'SCORE_COLUMNS', 'StudyError', 'dashboard_address', 'dask_client',
           'embedded_cluster', 'pending_tasks', 'read_rows', 'result_columns', 'run_study',
           'task_runner']
