"""
The headline figures of each benchmark's output, parsed for ``run_all.py``.

One ``summarize_<name>(out) -> Summary`` per script: a markdown table, notes and the
headline rows the README quotes. A figure that cannot be parsed is "not parsed", never
guessed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import re

NOT_PARSED = 'not parsed'


@dataclass
class Summary:
    table: list[str] = field(default_factory=list)        # markdown lines
    notes: list[str] = field(default_factory=list)        # markdown lines
    headline: list[tuple[str, str, str]] = field(default_factory=list)  # figure, value, ratio


def cell(value: str | None) -> str:
    return NOT_PARSED if value is None else value


def row(*cells: str | None) -> str:
    return '| ' + ' | '.join(cell(c).replace('|', '\\|') for c in cells) + ' |'


def header_row(*names: str) -> list[str]:
    return [row(*names), '|' + '---|' * len(names)]


def first(pattern: str, text: str, flags: int = re.M) -> re.Match | None:
    return re.search(pattern, text, flags)


def group(match: re.Match | None, name: str | int) -> str | None:
    return match.group(name) if match else None


# -- bench_plant.py -----------------------------------------------------------------------
PLANT_ROW = re.compile(r'^(?P<name>\S.*?)\s+(?P<time>\d+\.\d+)\s+(?P<rate>\d+)\s+'
                       r'(?P<ratio>\d+(?:\.\d+)?)x\s+(?P<err>[-+\d.eE]+|nan)\s*$', re.M)


def summarize_plant(out: str) -> Summary:
    s = Summary()
    rows = {m['name']: m for m in PLANT_ROW.finditer(out)}

    def find(prefix: str) -> re.Match | None:
        return next((m for name, m in rows.items() if name.startswith(prefix)), None)

    s.table += header_row('integrator', 'time (s)', 'steps/s', 'time / plant RK4',
                          'max error (m)')
    for label, prefix in (('plant RK4 (this project)', 'plant RK4'),
                          ('in-process closed loop, passive controller', 'closed loop'),
                          ('solve_ivp RK45, rtol 1e-6', 'solve_ivp RK45'),
                          ('solve_ivp DOP853, rtol 1e-12 (reference)', 'solve_ivp DOP853')):
        m = find(prefix)
        s.table.append(row(label, group(m, 'time'), group(m, 'rate'),
                           f'{m["ratio"]}x' if m else None, group(m, 'err')))
    scenario = first(r'^scenario .*$', out)
    if scenario:
        s.notes.append(f'Setting: {scenario.group(0)}.')
    plant, rk45, dop = find('plant RK4'), find('solve_ivp RK45'), find('solve_ivp DOP853')

    def times(m: re.Match | None) -> str:
        return f'{m["ratio"]}x as long ({m["rate"]} steps/s)' if m else NOT_PARSED

    s.headline.append(('plant steps/s (RK4, no controller)', cell(group(plant, 'rate')),
                       f'solve_ivp RK45 (rtol 1e-6) takes {times(rk45)}, DOP853 (rtol 1e-12) '
                       f'{times(dop)}'))
    return s


# -- bench_lockstep.py --------------------------------------------------------------------
LOCK_ROW = re.compile(r'^\s+(?P<label>ceiling \(ping-pong\)|closed loop (?P<law>\S+))\s+'
                      r'(?P<best>\d+)\s+(?P<us>\d+)\s+(?P<median>\d+)\s+'
                      r'(?P<bb>[\d.]+%)\s+(?P<mm>[\d.]+%)\s+(?P<runs>[\d ]*?)\s*$', re.M)


def summarize_lockstep(out: str) -> Summary:
    s = Summary()
    header = first(r'^summary \((\d+) runs each', out)
    rows = list(LOCK_ROW.finditer(out[header.start():] if header else ''))
    if header:
        s.notes.append(f'{header.group(1)} repetition(s), interleaved; each ratio is taken '
                       f'against the ceiling measured in this same run.')
    s.table += header_row('measurement', 'best /s (us each)', 'median /s', 'best / best',
                          'median / median', 'each run /s')
    ceiling = next((m for m in rows if m['law'] is None), None)
    laws = [m for m in rows if m['law'] is not None]
    for m in [ceiling] + laws if ceiling else laws:
        label = ('ceiling: ping-pong round trips/s' if m['law'] is None
                 else f'closed loop, {m["law"]}: steps/s')
        s.table.append(row(label, f'{m["best"]} ({m["us"]} us)', m['median'], m['bb'],
                           m['mm'], m['runs'] or None))
    if ceiling is None:
        s.table.append(row('ceiling: ping-pong round trips/s', None, None, None, None, None))
    if not laws:
        s.table.append(row('closed loop: steps/s', None, None, None, None, None))
    for target in re.finditer(r'^\s+target \((.*?)\): (.*)$', out, re.M):
        s.notes.append(f'Target ({target.group(1)}): {target.group(2)}.')
    failed = re.findall(r'^\s+(\S+)\s+FAILED:', out, re.M)
    if failed:
        s.notes.append(f'Runs that failed (not in the figures): {", ".join(failed)}.')
    s.notes += disturbance_notes(out)
    for m in laws:
        s.headline.append((
            f'lockstep closed loop, {m["law"]}: steps/s (best)', m['best'],
            f'{m["bb"]} of the ceiling ({ceiling["best"] if ceiling else NOT_PARSED} '
            f'round trips/s) best/best, {m["mm"]} median/median'))
    if not laws:
        s.headline.append(('lockstep closed loop: steps/s', NOT_PARSED, NOT_PARSED))
    return s


#: A run is called disturbed when other processes kept this many cores busy, or the
#: hypervisor stole this many, while it was measured.
DISTURBED_OTHERS = 0.25
DISTURBED_STEAL = 0.10
_CPU = re.compile(r'other processes (\d+\.\d+|nan)(?: cores)?[,;] steal (\d+\.\d+|nan)')


def disturbance_notes(out: str) -> list[str]:
    """Say what else ran during each measured run, naming the disturbed ones."""
    notes, disturbed, unknown = [], [], 0
    blocks = re.split(r'^(repetition \d+|run \d+):?[^\n]*$', out, flags=re.M)
    worst_others = worst_steal = 0.0
    for name, block in zip(blocks[1::2], blocks[2::2]):
        label = name
        for line in block.splitlines():
            measured = re.match(r'^\s+(\w+)\s*:\s+\d', line)
            if measured:
                label = f'{name}, {measured.group(1)}'
            cpu = _CPU.search(line)
            if not cpu:
                continue
            others, steal = float(cpu.group(1)), float(cpu.group(2))
            if others != others:
                unknown += 1
                continue
            worst_others, worst_steal = max(worst_others, others), max(worst_steal, steal)
            if others > DISTURBED_OTHERS or steal > DISTURBED_STEAL:
                disturbed.append(f'{label} (other processes {others:.2f} cores, steal '
                                 f'{steal:.2f})')
    not_measured = len(re.findall(r'CPU not measured', out))
    if not _CPU.search(out):
        return ['No CPU accounting in the output: what else ran is unknown.'] * bool(out)
    notes.append(f"Other processes (the machine's busy time in /proc/stat less the "
                 f"benchmark's own): up to {worst_others:.2f} cores; hypervisor steal up to "
                 f'{worst_steal:.2f} cores. The load average is no measure of this: it counts '
                 "the benchmark's own runnable processes too.")
    if disturbed:
        notes.append('DISTURBED (other processes over '
                     f'{DISTURBED_OTHERS:g} cores or steal over {DISTURBED_STEAL:g}): '
                     + '; '.join(dict.fromkeys(disturbed)) + '. Their figures are low.')
    else:
        notes.append('No run was disturbed by other processes or steal over the thresholds '
                     f'({DISTURBED_OTHERS:g} and {DISTURBED_STEAL:g} cores).')
    if unknown or not_measured:
        notes.append(f'CPU accounting unknown in {unknown + not_measured} measurement(s) (see '
                     'the raw output for why); they are left out, not counted as zero.')
    return notes


# -- bench_realtime.py --------------------------------------------------------------------
RT_ROW = re.compile(r'^  (?P<label>cyclictest|deadline loop|bare timer|graph separate|'
                    r'graph composed) #(?P<repeat>\d+): (?P<rest>.*)$', re.M)
RT_RATIO = re.compile(r'^  ratio (?P<label>graph \w+) / cyclictest #(?P<repeat>\d+): '
                      r'late_1ms=(?P<late>\S+) p99=(?P<p99>\S+)', re.M)
RT_GRAPHS = {'graph separate': 'separate processes', 'graph composed': 'composed'}


def summarize_realtime(out: str) -> Summary:
    s = Summary()
    setting = first(r'^real time at 1 kHz, (.*)$', out)
    if setting:
        s.notes.append(f'Setting: {setting.group(1)}.')
    head = first(r'^summary \(lateness', out)
    rest = out[head.start():] if head else ''
    rows = list(RT_ROW.finditer(rest))
    ratios = {(m['label'], m['repeat']): m for m in RT_RATIO.finditer(rest)}
    s.table += header_row('run', 'repeat', 'periods', 'later than 1 ms',
                          'lateness p50 / p99 / max (ms)', 'controller misses',
                          "holds from the plant's lateness", 'recorder',
                          'late / p99 over cyclictest')
    for m in rows:
        d = dict(re.findall(r'(\w+)=(\S+)', m['rest']))
        if 'periods' not in d:
            s.table.append(row(m['label'], m['repeat'], m['rest'].strip(), '-', '-', '-',
                               '-', '-', '-'))
            continue
        lateness = [d.get(k) for k in ('p50_ms', 'p99_ms', 'max_ms')]
        graph = m['label'] in RT_GRAPHS
        over = ratios.get((m['label'], m['repeat']))
        s.table.append(row(m['label'], m['repeat'], d.get('periods'), d.get('late_1ms'),
                           None if None in lateness else ' / '.join(lateness),
                           d.get('controller_misses') if graph else '-',
                           d.get('plant_held') if graph else '-',
                           d.get('recorder') if graph else '-',
                           f'{over["late"]} / {over["p99"]}' if over else
                           (None if graph else '-')))
    if not rows:
        s.table.append(row(*[None] * 9))
    for label, name in RT_GRAPHS.items():
        mine = [m for m in rows if m['label'] == label]
        late = [dict(re.findall(r'(\w+)=(\S+)', m['rest'])) for m in mine]
        over = [ratios.get((label, m['repeat'])) for m in mine]
        if not mine or any('late_1ms' not in d for d in late):
            s.headline.append((f'real time, {name}, with a recorder', NOT_PARSED, NOT_PARSED))
            continue
        s.headline.append((
            f'real time, {name}, with a recorder: steps later than 1 ms, p99 lateness '
            f'(repeat {" / ".join(m["repeat"] for m in mine)})',
            f'{" / ".join(d["late_1ms"] for d in late)} late; p99 '
            f'{" / ".join(d["p99_ms"] for d in late)} ms; recorder '
            f'{" / ".join(d.get("recorder", "?") for d in late)}',
            'over cyclictest of the same repeat: late '
            + ' / '.join(cell(o and o['late']) for o in over) + 'x, p99 '
            + ' / '.join(cell(o and o['p99']) for o in over) + 'x'))
    for target in re.finditer(r'^  target \((.*?)\): (.*)$', out, re.M):
        s.notes.append(f'Target ({target.group(1)}): {target.group(2)}.')
    if first(r'SKIPPED: cyclictest not found', out):
        s.notes.append('cyclictest was not installed: no floor, no ratios (Debian: '
                       '`apt-get install rt-tests`).')
    s.notes.append('Lateness: how far behind its deadline each 1 ms period was served '
                   "(cyclictest's latency; the plant's integration of each step behind its "
                   'deadline); later than 1 ms: the periods (steps) served after the next '
                   'one was due, for the graph its own missed steps. Controller misses: '
                   'steps whose command had not arrived by their deadline (the last one held), '
                   "counted apart from the plant's; holds from the plant's lateness: the same, "
                   'but the plant itself was late (a burst after a late wake-up).')
    s.notes += disturbance_notes(out)
    return s


# -- bench_score.py -----------------------------------------------------------------------
SCORE_ROW = re.compile(r'^\|\s*(?P<what>[^|]*?)\s*\|\s*(?P<time>\d+\.\d+)\s*\|\s*'
                       r'(?P<bag>[\d,]+|-)\s*\|\s*(?P<state>[\d,]+)\s*\|\s*'
                       r'(?P<ratio>\d+(?:\.\d+)?)x\s*\|\s*(?P<check>[^|]*?)\s*\|\s*$', re.M)


def summarize_score(out: str) -> Summary:
    s = Summary()
    bag = first(r'^bag: (.*)$', out)
    if bag:
        s.notes.append(f'Bag: {bag.group(1)}.')
    rows = list(SCORE_ROW.finditer(out))
    s.table += header_row('reader', 'time (s)', 'state messages/s', 'bag messages/s',
                          'time / ours', 'check')
    for m in rows:
        s.table.append(row(m['what'], m['time'], m['state'], m['bag'], f'{m["ratio"]}x',
                           m['check']))
    if not rows:
        s.table.append(row(None, None, None, None, None, None))
    split = first(r'^of which (.*)$', out)
    if split:
        s.notes.append(f'Of which {split.group(1)}.')
    ours = next((m for m in rows if 'message index' in m['what']), None)
    readers = [m for m in rows if m['bag'] == '-']
    s.headline.append((
        'scoring: state messages/s (load_run + score_run, message index)',
        cell(group(ours, 'state')),
        '; '.join(f'{m["what"].split(" (")[0]} takes {m["ratio"]}x as long '
                  f'({m["state"]} /s, {m["check"] or "-"})' for m in readers) or NOT_PARSED))
    return s


# -- bench_batch.py -----------------------------------------------------------------------
BATCH_ROW = re.compile(r'^(?P<ctl>\w+)\s+(?P<runner>scalar|batch)\s+(?P<n>\d+)\s+'
                       r'(?P<time>\d+\.\d+)\s+(?P<rate>\d+)\s+(?P<ratio>\d+(?:\.\d+)?)x\s*$',
                       re.M)


def summarize_batch(out: str) -> Summary:
    s = Summary()
    rows = list(BATCH_ROW.finditer(out))
    s.table += header_row('controller', 'runner', 'N', 'time (s)', 'member-steps/s',
                          'vs scalar simulate')
    for m in rows:
        s.table.append(row(m['ctl'], m['runner'], m['n'], m['time'], m['rate'],
                           f'{m["ratio"]}x'))
    if not rows:
        s.table.append(row(None, None, None, None, None, None))
    setting = first(r'^scenario .*$', out)
    if setting:
        s.notes.append(f'Setting: {setting.group(0)}.')
    for m in rows:
        if m['runner'] == 'batch' and m['n'] == '4096':
            s.headline.append((f'batched {m["ctl"]} member-steps/s at N = 4096', m['rate'],
                               f'{m["ratio"]}x the scalar simulate loop (same run)'))
    if not any(m['n'] == '4096' for m in rows):
        s.headline.append(('batched member-steps/s at N = 4096', NOT_PARSED, NOT_PARSED))
    return s


# -- bench_model_seam.py ------------------------------------------------------------------
SEAM_ROW = re.compile(r'^(?P<what>(?:scalar|batch|lockstep) .*?) \((?P<clock>wall|CPU)\)'
                      r'\s+(?P<old>\d+)'
                      r'\s+(?P<new>\d+)\s+(?P<ratio>\d+(?:\.\d+)?)%\s*$', re.M)


def summarize_model_seam(out: str) -> Summary:
    s = Summary()
    rows = list(SEAM_ROW.finditer(out))
    s.table += header_row('measurement', 'clock', 'old revision /s', 'this tree /s',
                          'this / old')
    for m in rows:
        s.table.append(row(m['what'], m['clock'], m['old'], m['new'], f'{m["ratio"]} %'))
    if not rows:
        s.table.append(row(None, None, None, None, None))
    for pattern in (r'^old: .*$', r'^scalar: .*$', r'^targets: .*$'):
        line = first(pattern, out)
        if line:
            s.notes.append(f'{line.group(0)}.')
    for m in rows:
        # The graph's rate is timed on the wall clock only (its processes' CPU is apart).
        if m['clock'] == 'CPU' or m['what'].startswith('lockstep'):
            s.headline.append((f'model seam: {m["what"]}, this tree ({m["clock"]} time)',
                               m['new'],
                               f'{m["ratio"]} % of the old revision ({m["old"]}/s)'))
    if not rows:
        s.headline.append(('model seam: steps/s against the old revision', NOT_PARSED,
                           NOT_PARSED))
    return s


# -- bench_study.py -----------------------------------------------------------------------
def summarize_study(out: str) -> Summary:
    s = Summary()
    scalar = first(r'^scalar simulate (?P<ctl>\w+): (?P<rate>\d+) steps/s$', out)
    tune = first(r'^tune (?P<ctl>\w+): (?P<evals>\d+) evaluations over (?P<roads>\d+) roads '
                 r'\((?P<setting>[^)]*)\) in (?P<time>[\d.]+) s, (?P<rate>[\d.]+) evaluations/s',
                 out)
    setting = first(r'^study: .*$', out)
    workers = {m['w']: m for m in re.finditer(
        r'^study workers (?P<w>\d+): (?P<time>[\d.]+) s, (?P<runs>[\d.]+) runs/s, '
        r'(?P<rate>\d+) run-steps/s, (?P<ratio>[\d.]+)x scalar simulate$', out, re.M)}
    speedup = first(r'^study speed-up with 2 workers: (?P<x>[\d.]+)x one worker '
                    r'\(best/best; each repeat (?P<each>[^)]*)\); '
                    r'results.csv identical: (?P<same>\w+)$', out)
    ceiling = first(r'^ceiling, the same tasks on plain processes: 1 process (?P<one>[\d.]+) s, '
                    r'2 processes (?P<two>[\d.]+) s, (?P<x>[\d.]+)x$', out)
    s.table += header_row('measured', 'time (s)', 'rate', 'vs scalar simulate')
    s.table.append(row(f'tune {group(tune, "ctl") or ""} ({group(tune, "evals")} evaluations '
                       f'x {group(tune, "roads")} roads)', group(tune, 'time'),
                       f'{group(tune, "rate")} evaluations/s' if tune else None, '-'))
    for w in ('1', '2'):
        m = workers.get(w)
        s.table.append(row(f'study, {w} worker(s)', group(m, 'time'),
                           f'{m["runs"]} runs/s, {m["rate"]} run-steps/s' if m else None,
                           f'{m["ratio"]}x' if m else None))
    for w, key in (('1', 'one'), ('2', 'two')):
        s.table.append(row(f'the same tasks, {w} plain process(es)', group(ceiling, key),
                           "no scheduler: the machine's ceiling", '-'))
    for m in re.finditer(r'^idle 10 s, 2 workers, (?P<name>.+?): scheduler process '
                         r'(?P<sched>[\d.]+) s CPU, each worker (?P<worker>[\d.]+) s CPU$',
                         out, re.M):
        s.notes.append(f'Idle for 10 s with 2 workers, under {m["name"]}: the scheduler\'s '
                       f'process used {m["sched"]} s of CPU and each worker {m["worker"]} s.')
    if ceiling:
        s.notes.append(f'Two plain processes run the same tasks {ceiling["x"]}x as fast as '
                       'one: the most two workers can give on this machine. Dask runs with '
                       'config/dask.yaml (its background diagnostics off or slowed).')
    if scalar:
        s.notes.append(f'Scalar simulate ({scalar["ctl"]}) in the same run: '
                       f'{scalar["rate"]} steps/s.')
    if setting:
        s.notes.append(f'Setting: {setting.group(0)}.')
    s.headline.append(('default tune of every controller (s)', cell(group(tune, 'time')),
                       f'{group(tune, "evals")} evaluations over {group(tune, "roads")} roads, '
                       f'{group(tune, "setting")}; target under 600 s'
                       if tune else NOT_PARSED))
    s.headline.append(('study speed-up, 2 workers over 1', cell(group(speedup, 'x')),
                       f'best/best, each repeat {group(speedup, "each")}; results identical: '
                       f'{group(speedup, "same")}; plain processes '
                       f'{group(ceiling, "x") or NOT_PARSED}x' if speedup else NOT_PARSED))
    return s


# -- bench_mpc.py -------------------------------------------------------------------------
MPC_ROW = re.compile(r'^(?P<road>\w+)\s+(?P<rate>[\d.]+)\s+(?P<h>\d+)\s+(?P<period>[\d.]+)\s+'
                     r'(?P<solves>\d+)\s+(?P<p50>[\d.]+)\s+(?P<p99>[\d.]+)\s+(?P<max>[\d.]+)\s+'
                     r'(?P<cpu>[\d.]+)\s+(?P<cpu99>[\d.]+)\s+(?P<ratio>[\d.]+)\s+'
                     r'(?P<cpuratio>[\d.]+)\s+(?P<fails>\d+)\s+[\d.]+\s*$', re.M)


def summarize_mpc(out: str) -> Summary:
    s = Summary()
    rows = list(MPC_ROW.finditer(out))
    s.table += header_row('road', 'MPC rate (Hz)', 'horizon H', 'solves',
                          'solve p50 / p99 / max (ms)', 'CPU p99 (ms)', 'p99 / period',
                          'OSQP failures')
    for m in rows:
        s.table.append(row(m['road'], m['rate'], m['h'], m['solves'],
                           f'{m["p50"]} / {m["p99"]} / {m["max"]}', m['cpu99'], m['ratio'],
                           m['fails']))
    if not rows:
        s.table.append(row(None, None, None, None, None, None, None, None))
    for line in re.finditer(r'^(highest rate held .*|solve rate at .*|tune candidate .*)$',
                            out, re.M):
        s.notes.append(f'{line.group(1)}.')
    return s


# -- bench_laws.py ------------------------------------------------------------------------
LAW_ROW = re.compile(r'^law (?P<law>\S+)\s+(?P<updates>\d+)\s+(?P<p50>\d+\.\d)\s+'
                     r'(?P<p99>\d+\.\d)\s+(?P<max>\d+\.\d)\s+(?P<first>\d+\.\d)\s+'
                     r'(?P<share>\d+\.\d)%\s*$', re.M)


def summarize_laws(out: str) -> Summary:
    s = Summary()
    rows = list(LAW_ROW.finditer(out))
    s.table += header_row('law', 'updates', 'p50 (us)', 'p99 (us)', 'max (us)',
                          'first 50: max (us)', 'p99 / 1 ms period')
    for m in rows:
        s.table.append(row(m['law'], m['updates'], m['p50'], m['p99'], m['max'], m['first'],
                           f'{m["share"]} %'))
    if not rows:
        s.table.append(row(None, None, None, None, None, None, None))
    setting = first(r'^scenario .*$', out)
    if setting:
        s.notes.append(f'Setting: {setting.group(0)}.')
    if rows:
        slowest = max(rows, key=lambda m: float(m['p99']))
        s.headline.append(('slowest law update, p99 (us)', slowest['p99'],
                           f'{slowest["law"]}: {slowest["share"]} % of the 1 ms period'))
    else:
        s.headline.append(('slowest law update, p99 (us)', NOT_PARSED, NOT_PARSED))
    return s


# -- bench_score_long.py ------------------------------------------------------------------
SCORE_LONG_ROW = re.compile(r'^\| (?P<copies>\d+) x (?P<length>[\d.]+) s \| (?P<states>\d+) \| '
                            r'(?P<size>[\d.]+) \| (?P<time>[\d.]+) \| (?P<peak>[\d.]+) \| '
                            r'(?P<status>-?\d+)[^|]*\|$', re.M)
SCORE_LONG_SUMMARY = (r'^summary: (?P<copies>\d+) x (?P<length>[\d.]+) s: score '
                      r'(?P<time>[\d.]+) s, peak RSS (?P<peak>[\d.]+) MB, status '
                      r'(?P<status>-?\d+); (?P<short>\d+) x: (?P<short_time>[\d.]+) s, peak '
                      r'RSS (?P<short_peak>[\d.]+) MB; time ratio (?P<ratio>[\d.]+) of '
                      r'(?P<times>[\d.]+) x')


def summarize_score_long(out: str) -> Summary:
    s = Summary()
    # Each row is printed as it is measured and again in the final table: once each here.
    rows = list({m['copies']: m for m in SCORE_LONG_ROW.finditer(out)}.values())
    s.table += header_row('bag', 'states', 'size (MB)', 'score (s)', 'score peak RSS (MB)',
                          'exit status')
    for m in rows:
        s.table.append(row(f'{m["copies"]} x {m["length"]} s', m['states'], m['size'],
                           m['time'], m['peak'], m['status']))
    if not rows:
        s.table.append(row(None, None, None, None, None, None))
    m = first(SCORE_LONG_SUMMARY, out)
    minutes = (f'{int(m["copies"]) * float(m["length"]) / 60:g} min' if m else NOT_PARSED)
    s.headline.append((
        f'score of a {minutes} bag: peak RSS (MB)', cell(group(m, 'peak')),
        (f'{m["time"]} s, {m["ratio"]} of {m["times"]} x the '
         f'{int(m["short"]) * float(m["length"]) / 60:g}-min bag\'s {m["short_time"]} s '
         f'(peak {m["short_peak"]} MB); exit status {m["status"]}') if m else NOT_PARSED))
    return s


# -- bench_soak.py ------------------------------------------------------------------------
SOAK_GROWTH = re.compile(r'^soak summary: largest RSS growth between 10 % and 100 % '
                         r'(?P<growth>[-+]\d+\.\d+) MB \((?P<where>[^)]*)\)', re.M)
SOAK_REALTIME = re.compile(r'realtime (?P<duration>[\d.]+) s: score [\d.]+ s, peak [\d.]+ MB, '
                           r'exit -?\d+; missed steps per minute (?P<first>[\d.]+) in the '
                           r'first (?P<window>[\d.]+) min, (?P<last>[\d.]+) in the last; '
                           r'recorder complete (?P<complete>\w+)')
SOAK_LOCKSTEP = re.compile(r'lockstep (?P<duration>[\d.]+) s: score (?P<time>[\d.]+) s, '
                           r'peak (?P<peak>[\d.]+) MB, exit (?P<status>-?\d+)')
SOAK_STUDY = re.compile(r'study (?P<runs>\d+) runs in (?P<seconds>\d+) s')


def summarize_soak(out: str) -> Summary:
    s = Summary()
    # The script prints its tables in markdown: they are the section's table as they are.
    s.table += [line for line in out.splitlines()
                if line.startswith('|') or (not line.strip() and s.table)]
    while s.table and not s.table[-1].strip():
        s.table.pop()
    growth, realtime = SOAK_GROWTH.search(out), SOAK_REALTIME.search(out)
    lockstep, study = SOAK_LOCKSTEP.search(out), SOAK_STUDY.search(out)
    details = []
    if lockstep:
        details.append(f'{float(lockstep["duration"]) / 60:g} min lockstep bag: score '
                       f'{lockstep["time"]} s, peak {lockstep["peak"]} MB')
    if study:
        details.append(f'study of {study["runs"]} runs ({study["seconds"]} s)')
    s.headline.append(('soak: largest RSS growth, 10 % to 100 % of a run (MB)',
                       cell(group(growth, 'growth')),
                       f'{group(growth, "where") or NOT_PARSED}; target within 20 MB; '
                       + ('; '.join(details) or NOT_PARSED)))
    s.headline.append((
        'soak: real-time missed steps per minute, first / last window',
        f'{realtime["first"]} / {realtime["last"]}' if realtime else NOT_PARSED,
        (f'{float(realtime["duration"]) / 60:g} min run, windows of {realtime["window"]} min; '
         f'recorder complete: {realtime["complete"]}') if realtime else NOT_PARSED))
    return s


def summarize_soak_realtime(out: str) -> Summary:
    """Summarize the real-time soak alone: one headline row, missed steps and RSS growth."""
    s = summarize_soak(out)
    growth, realtime = SOAK_GROWTH.search(out), SOAK_REALTIME.search(out)
    s.headline = [(
        'soak, real time alone: missed steps per minute, first / last window',
        f'{realtime["first"]} / {realtime["last"]}' if realtime else NOT_PARSED,
        (f'{float(realtime["duration"]) / 60:g} min run, windows of {realtime["window"]} min; '
         f'recorder complete: {realtime["complete"]}; largest RSS growth '
         f'{group(growth, "growth") or NOT_PARSED} MB ({group(growth, "where") or NOT_PARSED})')
        if realtime else NOT_PARSED)]
    return s
