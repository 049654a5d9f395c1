"""
Run every benchmark script and write their figures to one markdown file.

Run: ``make bench`` (or ``.venv/bin/python benchmarks/run_all.py [--out docs/benchmarks.md]
[--only plant,score [--merge]] [--quick] [--readme README.md]``).

Runs ``bench_plant.py``, ``bench_lockstep.py``, ``bench_realtime.py``, ``bench_score.py``,
``bench_score_long.py`` (score of 1-minute, 5-minute and 1-hour bags), ``bench_batch.py``,
``bench_model_seam.py``, ``bench_laws.py``, ``bench_study.py`` and ``bench_mpc.py`` (the
MPC's solve times) one after the other (``bench_soak.py``, hours long, only when named:
``make soak`` runs ``--only soak --merge``), each as a subprocess of this same Python, from the
repository root, and writes a markdown file: the machine, the date
and the git revision; then per benchmark the exact command line, its wall time, a table of
the headline figures parsed from its output and the whole output. A figure that cannot be
parsed is written as "not parsed", never guessed: the raw output is always kept. A script
that fails has its exit code and the tail of its stderr recorded; the others still run and
this script then exits 1. Nothing is asserted about the figures. With ``--readme`` (as
``make bench`` runs it) the headline table, its date and revision are also quoted into the
README between its quote markers, so the README's figures are never typed by hand.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
import datetime
import importlib.metadata
import os
from pathlib import Path
import platform
import re
import shlex
import subprocess
import sys
import time
from typing import Callable

from summaries import (first, header_row, NOT_PARSED, row, summarize_batch, summarize_laws,
                       summarize_lockstep, summarize_model_seam, summarize_mpc,
                       summarize_plant, summarize_realtime, summarize_score,
                       summarize_score_long, summarize_soak, summarize_soak_realtime,
                       summarize_study, Summary)

REPO = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
#: The README's quote of the headline figures sits between these lines (written, not typed).
QUOTE_BEGIN = '<!-- headline figures: quoted from docs/benchmarks.md by make bench -->'
QUOTE_END = '<!-- end of the quoted headline figures -->'
STDERR_TAIL = 40
# Lines worth repeating above the raw output when a script prints them.
FLAGGED = re.compile(r'FAILED|FAILSAFE|MISSING|VALUES DIFFER|interrupted|Traceback')


@dataclass
class Benchmark:
    name: str
    script: str
    what: str
    quick_args: list[str]
    summarize: Callable[[str], 'Summary']
    #: Run by ``make bench``; False: only when named by ``--only`` (``make soak``).
    default: bool = True
    #: Its own wall-time limit (s), when longer than ``--timeout``.
    timeout: float = 0.0
    #: Its arguments in a full run (``quick_args`` in a quick one).
    args: list[str] = field(default_factory=list)
    #: Its rows' and section's name, when not the script's (a second use of one script).
    name_in_table: str = ''

    @property
    def label(self) -> str:
        return self.name_in_table or self.script


@dataclass
class Result:
    bench: Benchmark
    argv: list[str]
    started: str
    wall: float
    returncode: int | None
    stdout: str
    stderr: str
    error: str = ''                 # could not run or timed out
    load: str = ''                  # load averages before and after


BENCHMARKS = [
    Benchmark('plant', 'bench_plant.py',
              "Plant steps per second on a 10 s scenario, against scipy's solve_ivp.",
              [], summarize_plant),
    Benchmark('lockstep', 'bench_lockstep.py',
              'The lockstep closed loop across processes (road, plant, controller) and '
              'composed in one process (LAW/composed), against the bare round trip of the '
              'same transport measured in the same run.',
              ['--repeat', '1'], summarize_lockstep),
    Benchmark('realtime', 'bench_realtime.py',
              "Real time at 1 kHz against the machine's floor, twice in this order: "
              'cyclictest (C, SCHED_FIFO 80) 60 s, the Python absolute-deadline loop alone, a '
              'bare rclpy timer, and the graph with a recorder, separate and composed (60 s '
              'each).',
              ['--quick'], summarize_realtime),
    Benchmark('score', 'bench_score.py',
              'Scoring throughput on a 10-minute 1 kHz bag, against independent readers '
              'decoding the same bag.',
              [], summarize_score),
    Benchmark('score_long', 'bench_score_long.py',
              '`suspension score` of long bags in a child process, wall time and peak RSS: a '
              '60 s composed lockstep run recorded, then repeated end to end 1, 5 and 60 '
              'times (a minute, 5 minutes, an hour).',
              [], summarize_score_long),
    Benchmark('batch', 'bench_batch.py',
              'Batched closed-loop member-steps per second at N = 1, 64, 1024, 4096 '
              '(TDANNC and passive), against the scalar simulate loop in the same run.',
              ['--repeat', '1'], summarize_batch),
    Benchmark('model_seam', 'bench_model_seam.py',
              'The quarter car on the vehicle-model seam against the plant before it (an older '
              "revision in a temporary worktree): scalar simulate steps/s and a batch's "
              'member-steps/s at N = 4096, alternating, in the same run.',
              ['--repeat', '1'], summarize_model_seam),
    Benchmark('laws', 'bench_laws.py',
              "Each control law's compute time per update (p50, p99, max) against the 1 ms "
              'plant period, on its own closed-loop measurements of 2 s of the class D road.',
              ['--duration', '1'], summarize_laws),
    Benchmark('study', 'bench_study.py',
              'One default `suspension tune`, and `suspension study` throughput on 1 and 2 '
              'Dask workers, against the scalar simulate loop in the same run.',
              ['--replicates', '2'], summarize_study),
    Benchmark('mpc', 'bench_mpc.py',
              "The MPC's OSQP solve time in closed loop (bump, random_d) against its "
              'controller period, per rate and horizon, and the highest rate it holds.',
              ['--duration', '0.5', '--rates', '200,1000'], summarize_mpc),
    Benchmark('soak', 'bench_soak.py',
              'The soak (`make soak`, hours; not in `make bench`): 30 minutes in real time '
              'and an hour of lockstep, both recorded, then a study of 20,000 runs. The RSS '
              'of every process at 10 % and 100 % of each run, the bag per simulated '
              "minute, `suspension score`'s time and peak RSS on each bag, the real-time "
              "run's missed steps per minute in its first and last ten minutes.",
              ['--duration', '60', '--realtime', '60', '--study', 'quick'], summarize_soak,
              default=False, timeout=6 * 3600.0),
    Benchmark('soak_realtime', 'bench_soak.py',
              'The real-time half of the soak alone (`make soak-realtime`, 35 minutes; not in '
              '`make bench`): 30 minutes in real time with the recorder, the RSS of every '
              'process at 10 % and 100 %, the missed steps per minute in the first and last '
              'ten minutes.',
              ['--duration', '0', '--realtime', '60', '--study', 'none'],
              summarize_soak_realtime, default=False, timeout=2 * 3600.0,
              args=['--duration', '0', '--study', 'none'],
              name_in_table='bench_soak.py, real time alone'),
]


# -- the machine --------------------------------------------------------------------------
def read(path: str) -> str:
    try:
        return Path(path).read_text(errors='replace')
    except OSError:
        return ''


def machine() -> list[tuple[str, str]]:
    cpu = first(r'^model name\s*:\s*(.*)$', read('/proc/cpuinfo'))
    mem = first(r'^MemTotal:\s*(\d+) kB', read('/proc/meminfo'))
    os_name = first(r'^PRETTY_NAME="?([^"\n]*)"?$', read('/etc/os-release'))
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = None
    cores = f'{os.cpu_count()}' + (f' ({usable} usable by this process)'
                                   if usable is not None and usable != os.cpu_count() else '')
    try:
        numpy = importlib.metadata.version('numpy')
    except importlib.metadata.PackageNotFoundError:
        numpy = 'not installed'
    return [
        ('platform', f'{platform.platform()} ({platform.machine()})'
                     + (f', {os_name.group(1)}' if os_name else '')),
        ('cores', cores),
        ('CPU', cpu.group(1).strip() if cpu else 'unknown (no model name in /proc/cpuinfo)'),
        ('memory', f'{int(mem.group(1)) / 1024 ** 2:.1f} GiB' if mem else 'unknown'),
        ('Python', f'{platform.python_version()} ({sys.executable})'),
        ('numpy', numpy),
        ('load average at start (1, 5, 15 min)', load_average()),
    ]


def git_revision() -> str:
    def git(*args: str) -> str:
        return subprocess.run(['git', *args], cwd=REPO, capture_output=True, text=True,
                              check=True).stdout
    try:
        rev = git('rev-parse', 'HEAD').strip()
        subject = git('log', '-1', '--format=%s').strip()
        dirty = [line for line in git('status', '--porcelain').splitlines() if line.strip()]
    except (OSError, subprocess.CalledProcessError):
        return 'unknown (not a git checkout?)'
    text = f'`{rev[:12]}` ({subject})'
    if dirty:
        text += (f', with uncommitted changes in {len(dirty)} path(s): '
                 + ', '.join(f'`{line[3:]}`' for line in dirty))
    return text


def load_average() -> str:
    try:
        return ' '.join(f'{x:.2f}' for x in os.getloadavg())
    except OSError:
        return 'unknown'


def now() -> str:
    return datetime.datetime.now().astimezone().isoformat(timespec='seconds')


# -- running ------------------------------------------------------------------------------
def run_one(bench: Benchmark, quick: bool, timeout: float, index: int, total: int) -> Result:
    timeout = max(timeout, bench.timeout)
    argv = [sys.executable, f'benchmarks/{bench.script}',
            *(bench.quick_args if quick else bench.args)]
    print(f'[{index}/{total}] {bench.script} ...', end='', file=sys.stderr, flush=True)
    started, t0, load_before = now(), time.monotonic(), load_average()
    error = ''
    try:
        proc = subprocess.Popen(argv, cwd=REPO, stdin=subprocess.DEVNULL,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                errors='replace')
    except OSError as exc:
        print(' could not start', file=sys.stderr)
        return Result(bench, argv, started, 0.0, None, '', '', f'could not start: {exc}')
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.terminate()            # the scripts stop their node processes on SIGTERM
        try:
            stdout, stderr = proc.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            stdout, stderr = proc.communicate()
        error = f'timed out after {timeout:g} s and was stopped'
    except KeyboardInterrupt:
        proc.terminate()
        proc.communicate()
        raise
    wall = time.monotonic() - t0
    status = '' if proc.returncode == 0 and not error else \
        f' FAILED (exit {proc.returncode}{", " + error if error else ""})'
    print(f' {wall:.0f} s{status}', file=sys.stderr, flush=True)
    return Result(bench, argv, started, wall, proc.returncode, stdout, stderr, error,
                  f'{load_before} before, {load_average()} after')


def failed(result: Result) -> bool:
    return result.returncode != 0 or bool(result.error)


def fence(text: str) -> list[str]:
    ticks = '```'
    while ticks in text:
        ticks += '`'
    return [ticks + 'text', text.rstrip('\n'), ticks]


def summarize(result: Result) -> Summary:
    try:
        return result.bench.summarize(result.stdout)
    except Exception as exc:        # a parser bug must not lose the raw output
        s = Summary()
        s.notes.append(f'The figures were not parsed ({type(exc).__name__}: {exc}); see the '
                       f'raw output.')
        s.headline.append((result.bench.name, NOT_PARSED, NOT_PARSED))
        return s


def render(results: list[Result], args, started: str, total_wall: float,
           machine_rows: list[tuple[str, str]], revision: str) -> str:
    summaries = [summarize(r) for r in results]
    lines = [
        '# Benchmarks',
        '',
        'Figures measured by the scripts in `benchmarks/`, each run once, one after the other, '
        'on the machine below; every ratio is between figures measured side by side in the '
        'same run of its script. Generated by `make bench` (`benchmarks/run_all.py`): do not '
        'edit by hand, run it again. Nothing here is asserted by the tests. A figure the '
        'generator could not read from a script\'s output says "not parsed"; the full output '
        'of each script follows its summary.',
        '',
    ]
    if args.quick:
        lines += ['**Quick run** (`--quick`): shorter settings than the defaults '
                  '(bench_lockstep `--repeat 1`, bench_realtime `--quick`), so the '
                  'figures are noisier than a full `make bench`.', '']
    lines += [
        f'- date: {started}',
        f'- command: `{shlex.join([sys.executable, *sys.argv])}`'
        f' (from `{REPO}`), {total_wall:.0f} s in all',
        f'- git revision: {revision}',
        '- code measured: bench_plant, bench_score, bench_batch and bench_study import the '
        'package installed in the venv (`make bench` reinstalls it first when a source '
        "changed); bench_lockstep and bench_realtime run the working tree's nodes directly; "
        "bench_model_seam runs the working tree's code and an older revision's, each first on "
        'PYTHONPATH',
    ]
    lines += [f'- {name}: {value}' for name, value in machine_rows]
    lines += ['', '## Headline figures', '']
    lines += header_row('benchmark', 'figure', 'value', 'ratios and details (same run)')
    for result, summary in zip(results, summaries):
        if failed(result):
            lines.append(row(result.bench.label, 'FAILED',
                             f'exit code {result.returncode}', result.error or '-'))
        for figure, value, ratio in summary.headline:
            lines.append(row(result.bench.label, figure, value, ratio))
    for result, summary in zip(results, summaries):
        lines += ['', f'## {result.bench.label}', '', result.bench.what, '',
                  f'- command: `{shlex.join(result.argv)}` (from the repository root)',
                  f'- started: {result.started}; wall time {result.wall:.1f} s; exit code '
                  f'{result.returncode}' + (f'; {result.error}' if result.error else ''),
                  f'- load average (1, 5, 15 min): {result.load}']
        if failed(result):
            lines += ['', f'**FAILED** (exit code {result.returncode}'
                      + (f', {result.error}' if result.error else '') + '). Last lines of '
                      'its stderr:', '']
            lines += fence('\n'.join(result.stderr.splitlines()[-STDERR_TAIL:]) or '(empty)')
        lines += [''] + summary.table
        if summary.notes:
            lines += [''] + [f'- {note}' for note in summary.notes]
        flagged = [line.strip() for line in result.stdout.splitlines() if FLAGGED.search(line)]
        if flagged:
            lines += ['', 'Lines of the output flagged (failures, fail-safe, missing or '
                      'differing values):', '']
            lines += fence('\n'.join(flagged))
        lines += ['', 'Full output (stdout):', '']
        lines += fence(result.stdout or '(empty)')
        if result.stderr.strip() and not failed(result):
            lines += ['', f'Its stderr (last {STDERR_TAIL} lines):', '']
            lines += fence('\n'.join(result.stderr.splitlines()[-STDERR_TAIL:]))
    return '\n'.join(lines) + '\n'


def merged(old_text: str, new_text: str, scripts: list[str], note: str) -> str:
    """
    Return ``old_text`` with the headline rows and sections of ``scripts`` from ``new_text``.

    ``--merge``: the figures of the benchmarks re-run replace theirs, in place; the others
    stay as measured before, and ``note`` (which ones, at which revision, when) is added
    under the file's revision line and at the top of each replaced section.
    """
    old, new = old_text.splitlines(), new_text.splitlines()

    def section(lines: list[str], script: str) -> tuple[int, int] | None:
        if f'## {script}' not in lines:
            return None
        start = lines.index(f'## {script}')
        end = next((i for i in range(start + 1, len(lines))
                    if lines[i].startswith('## bench_')), len(lines))
        return start, end

    def rows(lines: list[str], script: str) -> list[str]:
        return [line for line in lines if line.startswith(f'| {script} |')]

    table_end = old.index('## Headline figures') + 2       # its last row, below
    while table_end + 1 < len(old) and old[table_end + 1].startswith('|'):
        table_end += 1
    out: list[str] = []
    placed: set[str] = set()
    for i, line in enumerate(old):
        script = next((s for s in scripts if line.startswith(f'| {s} |')), None)
        if script is not None:
            if script not in placed:
                out += rows(new, script)
                placed.add(script)
            continue
        out.append(line)
        if i == table_end:
            out += [r for s in scripts if s not in placed for r in rows(new, s)]
            placed.update(scripts)
        if line.startswith('- git revision:'):
            out.append(f'- re-measured since: {note}')
    for script in scripts:
        found, fresh = section(out, script), section(new, script)
        if fresh is None:
            continue
        body = new[fresh[0]:fresh[1]]
        body[1:1] = ['', f'Re-measured alone: {note}.']
        if found is None:
            out += [''] + body
        else:
            out[found[0]:found[1]] = body
    return '\n'.join(out).rstrip('\n') + '\n'


def headline_quote(benchmarks_text: str) -> str:
    """
    Return the README's quote of a benchmarks file: its date, revision and headline table.

    Raises ValueError when the file has no headline table (not written by this script).
    """
    lines = benchmarks_text.splitlines()
    try:
        start = lines.index('## Headline figures') + 2
    except ValueError:
        raise ValueError('no "## Headline figures" section') from None
    end = start
    while end < len(lines) and lines[end].startswith('|'):
        end += 1
    facts = [line[2:] for line in lines[:start]
             if line.startswith(('- date:', '- git revision:', '- cores:', '- CPU:'))]
    # One line: the README is a front page.
    return '\n'.join([QUOTE_BEGIN, '', f'Measured on {"; ".join(facts)}.', '',
                      *lines[start:end], '', QUOTE_END])


def quote_into(readme: Path, benchmarks: Path) -> bool:
    """Replace the README's quote with that of ``benchmarks``; False if it has no quote."""
    text = readme.read_text()
    if QUOTE_BEGIN not in text or QUOTE_END not in text:
        return False
    before, rest = text.split(QUOTE_BEGIN, 1)
    _, after = rest.split(QUOTE_END, 1)
    readme.write_text(before + headline_quote(benchmarks.read_text()) + after)
    return True


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', default='docs/benchmarks.md',
                        help='markdown file to write (default docs/benchmarks.md; relative '
                             'to the current directory)')
    parser.add_argument('--only', default=None, metavar='NAME[,NAME]',
                        help='run only these: ' + ', '.join(b.name for b in BENCHMARKS))
    parser.add_argument('--merge', action='store_true',
                        help="with --only: replace only those benchmarks' figures in the "
                             'existing --out, saying so (the README is quoted again)')
    parser.add_argument('--quick', action='store_true',
                        help='shorter settings: bench_lockstep --repeat 1, bench_realtime '
                             '--quick (the others as by default)')
    parser.add_argument('--timeout', type=float, default=1800.0,
                        help='wall-time limit of one script, s (default 1800)')
    parser.add_argument('--readme', default=None, metavar='FILE',
                        help='quote the headline figures into this file, between its quote '
                             'markers (make bench: README.md)')
    parser.add_argument('--quote-only', action='store_true',
                        help='run nothing: quote the headline figures of --out into --readme')
    args = parser.parse_args()
    if args.quote_only:
        if not args.readme or not quote_into(Path(args.readme), Path(args.out)):
            parser.error('--quote-only needs --readme FILE with the quote markers')
        print(f'quoted {args.out} into {args.readme}', file=sys.stderr)
        return 0

    chosen = [b for b in BENCHMARKS if b.default]
    if args.merge and (not args.only or not Path(args.out).is_file()):
        parser.error('--merge needs --only NAME[,NAME] and an existing --out file')
    if args.only:
        names = [n.strip().removeprefix('bench_').removesuffix('.py')
                 for n in args.only.split(',') if n.strip()]
        unknown = [n for n in names if n not in {b.name for b in BENCHMARKS}]
        if unknown or not names:
            parser.error(f'--only {args.only!r}: expected names among '
                         f'{", ".join(b.name for b in BENCHMARKS)}')
        chosen = [b for b in BENCHMARKS if b.name in names]

    out = Path(args.out)
    started, t0 = now(), time.monotonic()
    machine_rows, revision = machine(), git_revision()
    results = []
    try:
        for i, bench in enumerate(chosen, 1):
            results.append(run_one(bench, args.quick, args.timeout, i, len(chosen)))
    except KeyboardInterrupt:
        print(f'\ninterrupted: {out} not written', file=sys.stderr)
        return 130
    text = render(results, args, started, time.monotonic() - t0, machine_rows, revision)
    if args.merge:
        scripts = [r.bench.label for r in results]
        text = merged(out.read_text(), text, scripts,
                      f'{", ".join(scripts)} at {revision.split(" (")[0]} on {started} '
                      f'(`run_all.py --only {args.only} --merge`)')
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + '.tmp')
    tmp.write_text(text)
    tmp.replace(out)
    if args.readme and (args.merge or not args.only) and quote_into(Path(args.readme), out):
        print(f'quoted the headline figures into {args.readme}', file=sys.stderr)
    bad = [r.bench.label for r in results if failed(r)]
    print(f'wrote {out}' + (f'; FAILED: {", ".join(bad)}' if bad else ''), file=sys.stderr)
    return 1 if bad else 0


if __name__ == '__main__':
    sys.exit(main())
