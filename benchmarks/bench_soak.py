"""
Soak: memory of long runs, bag size per simulated minute, and scoring the long bag.

Run: ``.venv/bin/python benchmarks/bench_soak.py [--duration 3600] [--realtime 1800]
[--study full|quick|none] [--out FILE]`` (the defaults are the issue's soak: an hour of
lockstep, half an hour in real time, the study of ``study.yaml``; hours of wall time).
``--duration 5 --realtime 0 --study quick`` is the short version ``tests/test_bench_soak.py``
runs.

Measures, on this machine:

- a lockstep graph run of ``--duration`` s of sim time on the random road with TDANNC,
  recorded: the resident set size (RSS) of the supervisor (this process, which runs
  :func:`~suspension_sim.app.graph.run_graph`) and of every node process at 10 % and at
  100 % of the sim time (read from ``/proc`` through psutil as the states arrive), the
  bag's size per simulated minute;
- ``suspension score`` of that bag as a user runs it (a subprocess): wall time and peak
  RSS (the child's ``VmHWM``, read every 10 ms while it runs);
- with ``--realtime S``: the same in real time with the recorder, plus the plant's missed
  and late steps over the whole run (its ``finished`` event), its missed steps per minute
  over the first and the last ten minutes (a third of the run each when it is shorter
  than 30 minutes; from the cumulative counts of its ``realtime_stats`` events, one a
  second, as the bag recorded them), the controller's deadline misses apart, and whether
  the recorder got every message (its ``recorder_summary``: no gap, nothing missing at the
  end);
- with ``--study``: a study through the embedded Dask cluster, the client's (this
  process's) RSS after 10 % and 100 % of its tasks; ``--study-runs N`` raises the study's
  replicates until it has at least N runs (the issue's soak: 20,000).

Nothing is asserted; the figures are printed as a markdown table (and written to
``--out``).
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import psutil

REPO = Path(__file__).resolve().parents[1]
MB = 1024 * 1024


def rss(pid: int | None = None) -> int | None:
    """Return the RSS of ``pid`` (default: this process) in bytes; None if it is gone."""
    try:
        return psutil.Process(pid).memory_info().rss
    except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
        return None


def graph_soak(duration: float, mode: str, folder: Path) -> dict:
    """Run the recorded graph; return its RSS samples, the bag and the plant's counts."""
    from suspension_msgs_py.bag import BagReader
    from suspension_sim.app.graph import run_graph
    from suspension_sim.evaluation.model_bags import read_events

    samples: dict[str, dict[str, int | None]] = {'10 %': {}, '100 %': {}}
    started = time.monotonic()

    def sample(which: str, processes) -> None:
        taken = samples[which]
        taken['supervisor'] = rss()
        for name, process in processes.items():
            # The look at 100 % is repeated to the end: a node that ended in between (the
            # controller once the plant said 'finished') keeps its last reading.
            value = rss(process.pid)
            if value is not None or name not in taken:
                taken[name] = value

    tenths = [0]

    def on_progress(sim_time: float, processes) -> None:
        if not samples['10 %'] and sim_time >= 0.1 * duration:
            sample('10 %', processes)
        tenth = int(sim_time * 10.0 / duration + 1e-6)
        if tenth > tenths[0]:          # a progress line at each tenth of the run
            tenths[0] = tenth
            print(f'soak: {mode} {sim_time:.1f} / {duration:g} s of sim time, '
                  f'{time.monotonic() - started:.0f} s of wall time', file=sys.stderr,
                  flush=True)
        # The last look before the plant ends: 99.9 % or later of the sim time.
        if sim_time >= 0.999 * duration - 0.002:
            sample('100 %', processes)

    bag = folder / f'soak_{mode}'
    result = run_graph('random_d', 'tdannc', mode=mode, duration=duration,
                       timeout=duration * 20 + 600, progress=False, on_progress=on_progress,
                       bag=str(bag), keep_states=False)
    wall = time.monotonic() - started
    size = sum(p.stat().st_size for p in bag.iterdir())
    return {'mode': mode, 'duration': duration, 'ok': result.ok, 'wall': wall,
            'samples': samples, 'bag': bag, 'bag_bytes': size,
            'bag_mb_per_min': size / MB / (duration / 60.0),
            'finished': result.finished or {}, 'per_minute': missed_per_minute(
                read_events(BagReader(bag))),
            'recorder': result.recorder_complete}


def missed_per_minute(events: list[dict]) -> tuple[float, float, float] | None:
    """
    Return the plant's missed steps per minute in the first and last window, and its length.

    The window is ten minutes, or a third of the run when it is shorter than 30 minutes.
    The counts are the cumulative ``missed`` of the plant's ``realtime_stats`` events (one
    every 1000 steps, stamped with sim time, which follows the wall clock in real time),
    with the ``finished`` event as the last; None without them (a lockstep run).
    """
    marks = [(0.0, 0)] + [(float(e['t']), int(e['missed'])) for e in events
                          if e.get('node') == 'plant' and 'missed' in e
                          and e['kind'] in ('realtime_stats', 'finished')]
    if len(marks) < 3:
        return None
    end = marks[-1][0]
    window = min(600.0, end / 3.0)

    def missed_at(t: float) -> int:
        return max((count for stamp, count in marks if stamp <= t + 1e-9), default=0)

    first = missed_at(window) / (window / 60.0)
    last = (marks[-1][1] - missed_at(end - window)) / (window / 60.0)
    return first, last, window


def _high_water(pid: int) -> int | None:
    """Return the peak RSS (``VmHWM``, bytes) of a running ``pid``; None once it is gone."""
    try:
        with open(f'/proc/{pid}/status') as status:
            for line in status:
                if line.startswith('VmHWM:'):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def score_soak(bag: Path) -> dict:
    """
    Score ``bag`` with ``suspension score`` in a child process: wall time, peak RSS.

    The peak is the child's ``VmHWM`` read every 10 ms while it runs (the last reading
    before it exits; ``ru_maxrss`` of a child counts the parent's memory at the fork).
    """
    command = [str(Path(sys.executable).with_name('suspension')), 'score', str(bag), '--json']
    started = time.monotonic()
    child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    peak = 0
    while child.poll() is None:
        peak = max(peak, _high_water(child.pid) or 0)
        time.sleep(0.01)
    wall = time.monotonic() - started
    error = child.stderr.read().decode(errors='replace').strip()
    child.stderr.close()
    return {'seconds': wall, 'peak_rss_mb': peak / MB, 'status': child.returncode,
            'stderr': error}


def study_soak(which: str, folder: Path, runs: int = 0) -> dict:
    """
    Run a study on the embedded cluster; the client's RSS after 10 % and 100 % of tasks.

    ``runs``: raise the replicates (paired road seeds) until the study has at least that
    many runs (0: the study's own).
    """
    from suspension_sim.app.study import pending_tasks, run_study, study_gains
    from suspension_sim.app.study_config import load_study, plan_study

    config = load_study(quick=which == 'quick')
    if which == 'quick':
        config = replace(config, duration=min(config.duration, 1.0))
    per_replicate = len(plan_study(config)) // config.replicates
    if runs > len(plan_study(config)):
        config = replace(config, replicates=-(-runs // per_replicate))
    tasks = len(pending_tasks(config, {}, study_gains(config)))
    seen: dict[str, int | None] = {}

    def on_task(done: int, client) -> None:
        if '10 %' not in seen and done >= 0.1 * tasks:
            seen['10 %'] = rss()
        if done >= tasks:
            seen['100 %'] = rss()

    started = time.monotonic()
    run_study(config, folder / f'study_{which}', show_progress=False, report=False,
              on_task=on_task)
    return {'runs': len(plan_study(config)), 'tasks': tasks,
            'seconds': time.monotonic() - started, 'rss': seen}


def _mb(value: int | None) -> str:
    return '-' if value is None else f'{value / MB:.1f}'


def rss_rows(graphs: list[dict], study: dict | None) -> list[tuple]:
    """
    Return one row per process: ``(run, process, who, RSS at 10 %, at 100 %, growth)``.

    RSS in B, the growth None where a sample is missing; ``who`` names the process in the
    summary line (``'lockstep recorder'``, ``'study client'``).
    """
    rows = []
    for run in graphs:
        label = f"{run['mode']} {run['duration']:g} s"
        first, last = run['samples']['10 %'], run['samples']['100 %']
        for name in last or first:
            rows.append((label, name, f"{run['mode']} {name}", first.get(name),
                         last.get(name)))
    if study is not None:
        rows.append((f"study {study['runs']} runs ({study['tasks']} tasks, "
                     f"{study['seconds']:.0f} s)", 'client', 'study client',
                     study['rss'].get('10 %'), study['rss'].get('100 %')))
    return [(*row, None if None in row[3:] else row[4] - row[3]) for row in rows]


def report(graphs: list[dict], scores: list[dict], study: dict | None) -> str:
    lines = ['| run | process | RSS at 10 % (MB) | RSS at 100 % (MB) | growth (MB) |',
             '|---|---|---:|---:|---:|']
    for label, name, _, a, b, growth in rss_rows(graphs, study):
        shown = '-' if growth is None else f'{growth / MB:+.1f}'
        lines.append(f'| {label} | {name} | {_mb(a)} | {_mb(b)} | {shown} |')
    lines += ['', '| run | ok | wall (s) | bag (MB) | bag per sim minute (MB) | score (s) | '
              'score peak RSS (MB) | missed / late steps | missed per minute, first / last '
              'window | controller misses | recorder complete |',
              '|---|---|---:|---:|---:|---:|---:|---|---|---:|---|']
    for run, scored in zip(graphs, scores):
        finished, per_minute = run['finished'], run['per_minute']
        rates = '-' if per_minute is None else \
            f'{per_minute[0]:.2f} / {per_minute[1]:.2f} ({per_minute[2] / 60:g} min)'
        lines.append(
            f"| {run['mode']} {run['duration']:g} s | {run['ok']} | {run['wall']:.1f} | "
            f"{run['bag_bytes'] / MB:.2f} | {run['bag_mb_per_min']:.2f} | "
            f"{scored['seconds']:.2f} | {scored['peak_rss_mb']:.1f} | "
            f"{finished.get('missed', '-')} / {finished.get('late', '-')} | {rates} | "
            f"{finished.get('controller_misses', '-')} | {run['recorder']} |")
    lines += ['', summary_line(graphs, scores, study)]
    return '\n'.join(lines)


def summary_line(graphs: list[dict], scores: list[dict], study: dict | None) -> str:
    """One line of the soak's headline figures (``run_all.py`` quotes it)."""
    growths = [(row[-1] / MB, row[2]) for row in rss_rows(graphs, study) if row[-1] is not None]
    largest = max(growths, default=None)
    parts = ['soak summary: largest RSS growth between 10 % and 100 % '
             + ('-' if largest is None else f'{largest[0]:+.1f} MB ({largest[1]})')]
    for run, scored in zip(graphs, scores):
        parts.append(f"{run['mode']} {run['duration']:g} s: score {scored['seconds']:.2f} s, "
                     f"peak {scored['peak_rss_mb']:.1f} MB, exit {scored['status']}")
        if run['per_minute'] is not None:
            first, last, window = run['per_minute']
            parts.append(f'missed steps per minute {first:.2f} in the first {window / 60:g} '
                         f'min, {last:.2f} in the last; recorder complete {run["recorder"]}')
    if study is not None:
        parts.append(f"study {study['runs']} runs in {study['seconds']:.0f} s")
    return '; '.join(parts)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--duration', type=float, default=3600.0,
                        help='s of sim time of the lockstep run (0: none; default 3600)')
    parser.add_argument('--realtime', type=float, default=1800.0,
                        help='s of the real-time run with the recorder (0: none; default 1800)')
    parser.add_argument('--study', choices=('full', 'quick', 'none'), default='full',
                        help="study.yaml's study, its quick sweep, or none (default full)")
    parser.add_argument('--study-runs', type=int, default=20000,
                        help="raise the study's replicates to at least this many runs "
                        '(default 20000; 0: its own)')
    parser.add_argument('--out', default=None, help='also write the tables to this file')
    args = parser.parse_args(argv)
    # A domain no test run or other benchmark holds, discovery on localhost only; set
    # before rclpy is imported (the graph's nodes inherit it).
    from suspension_msgs_py.ros.domains import claim_domain
    os.environ['ROS_DOMAIN_ID'] = str(claim_domain())
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    with tempfile.TemporaryDirectory(prefix='bench-soak-') as folder:
        folder = Path(folder)
        # Real time first: the machine is then as quiet as the soak leaves it.
        graphs = [graph_soak(duration, mode, folder)
                  for duration, mode in ((args.realtime, 'realtime'),
                                         (args.duration, 'lockstep')) if duration > 0]
        scores = [score_soak(run['bag']) for run in graphs]
        study = None if args.study == 'none' else \
            study_soak(args.study, folder, args.study_runs)
    text = report(graphs, scores, study)
    print(text)
    for scored in scores:
        if scored['status'] != 0:
            print(f"score exited with {scored['status']}: {scored['stderr']}", file=sys.stderr)
    if args.out:
        Path(args.out).write_text(text + '\n', encoding='utf-8')
    return 0 if all(g['ok'] for g in graphs) and all(s['status'] == 0 for s in scores) else 1


if __name__ == '__main__':
    sys.exit(main())
