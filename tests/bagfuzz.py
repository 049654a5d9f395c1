"""
A seeded fuzzer of damaged bags: what every bag-reading command does with them.

Each case copies a reference bag of ``bags/`` (or ``bump_tdannc`` rewritten with the data
section's CRC, which the reference bags lack) and damages its MCAP file one way
(:data:`KINDS`): flipped bits, a cut, a run of zeroed bytes, a run of bytes spliced from
elsewhere in the file, or a wrong schema text (the file rewritten, complete and valid,
with another type's definition for one topic). Then it runs, in this process, what a user
would: the reader (strict and salvaging), ``suspension score --json`` and ``score
--salvage --json``, ``bag info``, ``bag repair`` (on a copy; then the repaired bag is
read strictly and scored), and for some cases ``plot`` and the player node.

Every outcome is sorted (:func:`run`): ``ok``, ``error`` (exit 1 or 2 with exactly one
line on standard error, or ``bag info``'s status 1 for a cut file; the player: a one-line
refusal), ``partial`` (exit 0, scores that
differ from the reference bag's and say so: ``partial`` set or the coverage incomplete),
and the failures: ``traceback`` (an exception left the command), ``hang`` (a command ran
past ``timeout``), ``silent`` (exit 0 with scores that differ from the reference's and
do not say so), ``multiline`` (an error of more than one line), ``unrepaired`` (a bag
``repair`` accepted still does not read strictly). ``tests/test_bag_fuzz.py`` runs a
short fuzz; ``benchmarks/fuzz_bags.py`` a long one.
"""

from __future__ import annotations

from collections import Counter
import contextlib
import io
import json
import math
from pathlib import Path
import random
import shutil
import signal
import traceback

from suspension_msgs_py.bag import BagError, BagReader, BagWriter
from suspension_msgs_py.bag.layout import BACKUP_SUFFIX

ROOT = Path(__file__).resolve().parent.parent
BAGS = {name: ROOT / 'bags' / name for name in ('bump_tdannc', 'bump_passive')}
KINDS = ('flip', 'truncate', 'zero', 'splice', 'schema')
FAILURES = ('traceback', 'hang', 'silent', 'multiline', 'unrepaired')


class Hang(Exception):
    """A command ran past its time limit."""


@contextlib.contextmanager
def time_limit(seconds: float):
    """Raise :class:`Hang` in the main thread after ``seconds`` of wall time."""
    def expired(signum, frame):
        raise Hang(f'still running after {seconds:g} s')

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def mcap_of(bag: Path) -> Path:
    return next(bag.glob('*.mcap'))


def damage(rng: random.Random, kind: str, source: Path, target: Path) -> str:
    """Write a damaged copy of the bag ``source`` to ``target``; return what was done."""
    if kind == 'schema':
        return _wrong_schema(rng, source, target)
    shutil.copytree(source, target)
    path = mcap_of(target)
    data = bytearray(path.read_bytes())
    size = len(data)
    if kind == 'flip':
        bits = rng.randint(1, 8)
        for _ in range(bits):
            data[rng.randrange(size)] ^= 1 << rng.randrange(8)
        what = f'{bits} bits flipped'
    elif kind == 'truncate':
        cut = rng.randrange(size)
        del data[cut:]
        what = f'cut at byte {cut}'
    elif kind == 'zero':
        start, length = rng.randrange(size), rng.randint(1, 4096)
        data[start:start + length] = bytes(len(data[start:start + length]))
        what = f'{length} bytes zeroed at {start}'
    else:
        start, origin, length = rng.randrange(size), rng.randrange(size), rng.randint(1, 4096)
        piece = bytes(data[origin:origin + length])
        data[start:start + len(piece)] = piece
        what = f'{len(piece)} bytes of {origin} spliced at {start}'
    path.write_bytes(bytes(data))
    return what


def rewrite(source: Path, target: Path, victim: str | None = None, wrong: str = '') -> None:
    """
    Rewrite a bag with :class:`BagWriter` (which writes the data section's CRC too).

    With ``victim``, that topic's definition text is ``wrong``.
    """
    reader = BagReader(source)
    writer = BagWriter(target)
    for name, topic in reader.topic_info().items():
        kwargs = {'definition': wrong} if name == victim else {}
        writer.add_topic(name, topic.type_name, topic.offered_qos_profiles,
                         type_description_hash=topic.type_description_hash, **kwargs)
    for message in reader.messages():
        writer.write(message.topic, message.data, message.log_time_ns, message.publish_time_ns)
    writer.close()


def _wrong_schema(rng: random.Random, source: Path, target: Path) -> str:
    """Rewrite the bag, intact, with one topic's definition text replaced by a wrong one."""
    reader = BagReader(source)
    info = reader.topic_info()
    victim = rng.choice(sorted(info))
    others = [t for t in info.values() if t.type_name != info[victim].type_name]
    wrong = rng.choice([
        'garbage that is no message definition at all\n',
        'float64 x\n',
        '',
    ] + [mcap_definition(reader, t.name) for t in others])
    rewrite(source, target, victim, wrong)
    return f'schema text of {victim} replaced ({len(wrong)} bytes)'


def mcap_definition(reader: BagReader, topic: str) -> str:
    """Return the definition text the bag holds for ``topic``'s type."""
    mcap_file = reader._files[0]
    for channel in mcap_file.channels.values():
        if channel.topic == topic:
            return mcap_file.schemas[channel.schema_id].data.decode('utf-8')
    raise KeyError(topic)


def command(argv: list[str], timeout: float) -> tuple[str, int | None, str, str]:
    """Run ``suspension ARGV`` here: (outcome, exit status, stdout, stderr)."""
    from suspension_sim.app import cli

    out, err = io.StringIO(), io.StringIO()
    try:
        with time_limit(timeout), contextlib.redirect_stdout(out), \
                contextlib.redirect_stderr(err):
            status = cli.main(argv)
    except Hang:
        return 'hang', None, out.getvalue(), err.getvalue()
    except BaseException:   # noqa: BLE001 - what a user would see as a traceback
        return 'traceback', None, out.getvalue(), err.getvalue() + traceback.format_exc()
    errors = err.getvalue().strip().splitlines()
    if status != 0:
        # bag info's status 1 (a truncated file) says so on standard output.
        one_line = len(errors) == 1 or (not errors and status == 1 and argv[:2] == [
            'bag', 'info'] and 'truncated after' in out.getvalue())
        return ('error' if one_line else 'multiline'), status, out.getvalue(), \
            err.getvalue()
    return 'ok', status, out.getvalue(), err.getvalue()


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


def judge_scores(outcome: str, text: str, reference: dict) -> str:
    """Sort an ``ok`` of ``score --json``: ``ok`` (same scores), ``partial`` or ``silent``."""
    if outcome != 'ok':
        return outcome
    (document,) = json.loads(text)
    scores = document['scores']
    same = scores.keys() == reference.keys() and all(
        _same(scores[k], reference[k]) for k in scores)
    if same:
        return 'ok'
    flagged = document.get('partial') is not None or not document['coverage']['complete']
    return 'partial' if flagged else 'silent'


def reference_scores(timeout: float = 120.0) -> dict[str, dict]:
    """Return the scores (``score --json``) of every reference bag."""
    found = {}
    for name, path in BAGS.items():
        outcome, _, text, err = command(['score', '--json', str(path)], timeout)
        assert outcome == 'ok', err
        found[name] = json.loads(text)[0]['scores']
    return found


def read_everything(path: Path, timeout: float) -> str:
    """
    Read the bag strictly, then salvaging: every message, bulk topics, every chunk checked.

    ``ok`` if the strict reader reads it all, ``partial`` if it refuses in one line and the
    salvaging reader reads it, ``error`` if both refuse in one line.
    """
    outcome = 'ok'
    try:
        with time_limit(timeout):
            for salvage in (False, True):
                try:
                    reader = BagReader(path, salvage=salvage)
                    reader.verify()
                    for _ in reader.messages():
                        pass
                    reader.read_topics(reader.topics(), rows=reader.topics())
                    if not salvage:
                        return 'ok'
                except BagError as exc:
                    if '\n' in str(exc):
                        return 'multiline'
                    outcome = 'error' if salvage else 'partial'
        return outcome
    except Hang:
        return 'hang'
    except Exception:   # noqa: BLE001 - anything but a BagError is a traceback
        return 'traceback'


def player_outcome(path: Path, timeout: float) -> str:
    """Start the player node on the bag: ``ok`` or a one-line refusal (``error``)."""
    from rclpy.parameter import Parameter
    from ros_harness import private_context
    from suspension_msgs_py.nodes.player import PlayerNode
    from suspension_msgs_py.ros.runner import StartupError

    try:
        with time_limit(timeout), private_context() as (context, _):
            try:
                node = PlayerNode(context=context,
                                  parameter_overrides=[Parameter('bag', value=str(path))])
                node.destroy_node()
            except StartupError as exc:
                return 'multiline' if '\n' in str(exc) else 'error'
        return 'ok'
    except Hang:
        return 'hang'
    except Exception:   # noqa: BLE001
        return 'traceback'


def run(cases: int, seed: int, workdir: Path, *, timeout: float = 60.0, plot_every: int = 4,
        player_every: int = 4, log=None) -> dict:
    """
    Fuzz ``cases`` damaged bags from ``seed``; return the counts and the failures.

    ``{'counts': {operation: Counter of outcomes}, 'kinds': Counter, 'failures': [(case,
    kind, what, operation, outcome, detail)]}``. Plot and the player run on every
    ``plot_every``-th and ``player_every``-th case (they are the slow ones).
    """
    rng = random.Random(seed)
    reference = reference_scores(timeout)
    # The reference bags were written without the data section's CRC; a rewritten copy
    # has it, so that damage outside the chunks (a message index) is found too.
    sources = dict(BAGS, bump_tdannc_crc=workdir / 'bump_tdannc_crc')
    rewrite(BAGS['bump_tdannc'], sources['bump_tdannc_crc'])
    reference['bump_tdannc_crc'] = reference['bump_tdannc']
    counts: dict[str, Counter] = {}
    kinds: Counter = Counter()
    failures = []

    def note(case, kind, what, operation, outcome, detail=''):
        counts.setdefault(operation, Counter())[outcome] += 1
        if outcome in FAILURES:
            failures.append((case, kind, what, operation, outcome, detail[-2000:]))

    for case in range(cases):
        name = rng.choice(sorted(sources))
        kind = KINDS[case % len(KINDS)] if case < len(KINDS) else rng.choice(KINDS)
        kinds[kind] += 1
        bag = workdir / f'case{case}'
        what = f'{name}: ' + damage(rng, kind, sources[name], bag)
        note(case, kind, what, 'reader', read_everything(bag, timeout))
        for argv, operation in ((['score', '--json', str(bag)], 'score'),
                                (['score', '--salvage', '--json', str(bag)], 'score --salvage')):
            outcome, _, out, err = command(argv, timeout)
            note(case, kind, what, operation, judge_scores(outcome, out, reference[name]), err)
        outcome, _, _, err = command(['bag', 'info', str(bag)], timeout)
        note(case, kind, what, 'bag info', outcome, err)
        repaired = workdir / f'case{case}_repaired'
        shutil.copytree(bag, repaired)
        outcome, _, _, err = command(['bag', 'repair', str(repaired)], timeout)
        if outcome == 'ok':
            try:
                BagReader(repaired).verify()
            except BagError as exc:
                outcome, err = 'unrepaired', str(exc)
        note(case, kind, what, 'bag repair', outcome, err)
        if outcome == 'ok' and any(repaired.glob('*' + BACKUP_SUFFIX)):
            outcome, _, out, err = command(['score', '--salvage', '--json', str(repaired)],
                                           timeout)
            note(case, kind, what, 'score of the repaired bag',
                 judge_scores(outcome, out, reference[name]), err)
        if plot_every and case % plot_every == 0:
            outcome, _, _, err = command(['plot', str(bag), '--out', str(workdir / 'plots')],
                                         timeout)
            note(case, kind, what, 'plot', outcome, err)
        if player_every and case % player_every == 0:
            note(case, kind, what, 'player', player_outcome(bag, timeout))
        shutil.rmtree(repaired)
        shutil.rmtree(bag)
        if log is not None:
            log(f'case {case}: {kind}: {what}')
    return {'counts': counts, 'kinds': kinds, 'failures': failures}


def table(result: dict) -> str:
    """Return the counts as a Markdown table: one row per operation."""
    outcomes = ['ok', 'partial', 'error', *FAILURES]
    lines = ['| operation | ' + ' | '.join(outcomes) + ' |',
             '|---|' + '---:|' * len(outcomes)]
    for operation, counted in result['counts'].items():
        lines.append(f'| {operation} | ' + ' | '.join(str(counted.get(o, 0)) for o in outcomes)
                     + ' |')
    return '\n'.join(lines)
