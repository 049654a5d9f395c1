"""
``suspension score`` on long bags: wall time and peak RSS against the bag's length.

Run: ``.venv/bin/python benchmarks/bench_score_long.py [SOURCE] --copies 5 60`` where
SOURCE is a bag a lockstep graph recorded (``suspension graph --scenario random_d
--controller tdannc --duration 60 --bag SOURCE``); without it, such a run (composed) is
recorded first. ``make bench`` runs it as by default, ``--copies 1 5 60``: 1, 5 and 60
minutes. The summary line gives the longest bag's time over ``longest / reference`` times
the reference's, the reference being the 5 copies where they were scored, else the fewest
(the issue's "within 1.2x of 12 times the 5-minute bag's"). A graph run of an hour takes hours
here, and on a loaded machine its recorder may lose states; so each long bag is SOURCE
repeated ``copies`` times end to end: every message of every topic, its log times and its
states' stamps shifted by the source's length, the plant's ``started`` event saying the
steps of the whole, sample 0 of each later copy left out (its stamp is the previous copy's
last). The states are those of the source again, so the scores differ from a true long run
but the work is the same: the same topics, chunks and compression. Each bag is scored by
``suspension score --json`` in a child process (its ``VmHWM``, as ``bench_soak.py`` reads
it), then deleted. Nothing is asserted: a markdown table is printed.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import shutil
import struct
import sys
import tempfile

# bench_soak sits beside this script, which Python puts first on the path.
from bench_soak import score_soak
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message, serialize_message
from suspension_msgs_py import bag, cdr, topics
from suspension_msgs_py.bag.attachments import file_attachments

STATE = topics.absolute(topics.STATE)
EVENTS = topics.absolute(topics.EVENTS)
_STAMP = struct.Struct('<iI')       # header.stamp after the 4-byte CDR encapsulation


def _shifted_state(data: bytes, shift_ns: int) -> bytes:
    stamp = cdr.cdr_stamp_ns(data) + shift_ns
    sec, nanosec = divmod(stamp, 1_000_000_000)
    return data[:4] + _STAMP.pack(sec, nanosec) + data[12:]


def _with_steps(data: bytes, steps: int) -> bytes:
    msg = deserialize_message(data, DiagnosticArray)
    for status in msg.status:
        for value in status.values:
            if value.key == 'steps':
                value.value = str(steps)
    return serialize_message(msg)


def repeated(source: Path, copies: int, target: Path) -> Path:
    """Write ``source`` repeated ``copies`` times end to end into the bag ``target``."""
    reader = bag.BagReader(source)
    infos = reader.topic_info()
    states = list(reader.messages([STATE]))
    first_ns, last_ns = cdr.cdr_stamp_ns(states[0].data), cdr.cdr_stamp_ns(states[-1].data)
    length = last_ns - first_ns
    steps = copies * (infos[STATE].message_count - 1)
    with bag.BagWriter(target) as writer:
        for path in reader.files:
            for found in file_attachments(path):
                writer.add_attachment(found.name, found.data, found.media_type)
        for name, info in infos.items():
            writer.add_topic(name, info.type_name, info.offered_qos_profiles,
                             type_description_hash=info.type_description_hash)
        for copy in range(copies):
            shift = copy * length
            for message in reader.messages():
                data = message.data
                if message.topic == STATE:
                    if copy and cdr.cdr_stamp_ns(data) == first_ns:
                        continue
                    data = _shifted_state(data, shift)
                elif message.topic == EVENTS:
                    if copy:
                        continue        # the events of one run: those of the first copy
                    data = _with_steps(data, steps)
                writer.write(message.topic, data, message.log_time_ns + shift,
                             message.publish_time_ns + shift)
    return target


def record_source(folder: Path, seconds: float) -> Path:
    """Record ``seconds`` of a composed lockstep run (random_d, TDANNC) into ``folder``."""
    from suspension_sim.app.graph import run_graph
    target = folder / 'source'
    result = run_graph('random_d', 'tdannc', duration=seconds, composed=True, progress=False,
                       bag=str(target), keep_states=False, timeout=30 * seconds + 120)
    if not result.ok:
        raise SystemExit(f'bench_score_long: the source run failed: {result.report()}')
    return target


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('source', nargs='?', default=None,
                        help='a recorded lockstep bag (default: record --record s of '
                             'random_d with TDANNC, composed, first)')
    parser.add_argument('--record', type=float, default=60.0, metavar='SECONDS',
                        help='length of the source run recorded without SOURCE (default 60)')
    parser.add_argument('--copies', type=int, nargs='+', default=[1, 5, 60])
    parser.add_argument('--keep', default=None, metavar='DIR',
                        help='write the bags into DIR and keep them (default: deleted)')
    args = parser.parse_args(argv)
    lines = ['| bag | states | size (MB) | score (s) | score peak RSS (MB) | status |',
             '|---|---:|---:|---:|---:|---|']
    found = {}
    with tempfile.TemporaryDirectory(prefix='bench-score-long-') as folder:
        source = (Path(args.source) if args.source
                  else record_source(Path(folder), args.record))
        length = (bag.BagReader(source).count(STATE) - 1) / 1000.0
        print(f'source: {source if args.source else "recorded"}, {length:g} s', flush=True)
        for copies in args.copies:
            target = repeated(source, copies, Path(args.keep or folder) / f'x{copies}')
            size = sum(p.stat().st_size for p in target.iterdir()) / 2 ** 20
            count = bag.BagReader(target).count(STATE)
            scored = found[copies] = score_soak(target)
            lines.append(f'| {copies} x {length:g} s | {count} | {size:.1f} | '
                         f"{scored['seconds']:.2f} | {scored['peak_rss_mb']:.1f} | "
                         f"{scored['status']} {scored['stderr'][:80]} |")
            print(lines[-1], flush=True)
            if not args.keep:
                shutil.rmtree(target)
    print('\n'.join(lines))
    # The reference is the 5-minute bag when there is one.
    longest = max(found)
    shortest = 5 if 5 in found and longest != 5 else min(found)
    ratio = found[longest]['seconds'] / (longest / shortest * found[shortest]['seconds'])
    print(f"summary: {longest} x {length:g} s: score {found[longest]['seconds']:.2f} s, peak "
          f"RSS {found[longest]['peak_rss_mb']:.1f} MB, status {found[longest]['status']}; "
          f"{shortest} x: {found[shortest]['seconds']:.2f} s, peak RSS "
          f"{found[shortest]['peak_rss_mb']:.1f} MB; time ratio {ratio:.2f} of "
          f"{longest / shortest:g} x the {shortest} x bag's")
    return 0


if __name__ == '__main__':
    sys.exit(main())
