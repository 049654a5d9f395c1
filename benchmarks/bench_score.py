"""
Scoring throughput on a 10-minute 1 kHz bag, beside independent readers decoding it.

Run: ``.venv/bin/python benchmarks/bench_score.py [--minutes 10] [--keep DIR]``.

Builds a bag as the recorder writes one (``suspension_msgs_py.bag.BagWriter``, CDR bytes
from ``rclpy.serialization.serialize_message`` of ``suspension_msgs_py.ros.convert`` messages,
the road chunks from ``suspension_msgs_py.road_layout.encode_road`` as the road node sends them)
holding every per-step topic the plant's graph publishes: 600 001 states, body IMU
samples and commanded forces, 600 000 applied forces, /clock every 10 steps, a road chunk
every 250 steps and the plant's and controller's events. The values are a cheap synthetic
signal (one message per type is serialized by rclpy, the others are that template with
stamp and values patched in; a sample of them is checked against rclpy's own
serialization). Then, in this one run:

(a) ``suspension_sim.evaluation.analysis.load_run`` + ``bag_scores.score_run`` over the whole
    bag (every score, spectrum included), through the MCAP message index
    (default), the same with the chunk CRCs checked instead of the data section's (a bag
    written without one) and with no check at all, to show their cost (the three
    alternating, best of three, wall and CPU time), and through ``BagReader.messages``;
(b) independent readers decoding the same bag's state topic into arrays: ``rosbags``
    (``rosbags.rosbag2.Reader`` + the Jazzy typestore's ``deserialize_cdr``) and
    ``mcap_ros2``'s ``DecoderFactory`` through ``mcap.reader.make_reader``.

Prints the machine, the date, the command, messages per second for each (bag messages/s:
every message the bag holds, per second of scoring; state messages/s: the states decoded
per second) and each time over the message-index path's. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import contextlib
from dataclasses import replace
import datetime
import os
from pathlib import Path
import platform
import shutil
import struct
import sys
import tempfile
import time

import numpy as np
from rclpy.serialization import deserialize_message
from suspension_msgs_py import bag, road_layout, timebase, topics
from suspension_msgs_py.ros import convert
from suspension_sim.evaluation import analysis, bag_scores
from suspension_sim.params import load_plant
from suspension_sim.plant import PlantSample, SAMPLE_CHANNELS
from suspension_sim.scenario import load_scenario

STEP_NS = 1_000_000
CLOCK_EVERY = 10
ROAD_CHUNK = 250
BLOCK = 20_000                    # steps built at once
REFERENCE_BAG = Path(__file__).resolve().parent.parent / 'bags' / 'bump_tdannc'
STATE = topics.absolute(topics.STATE)     # a bag's names: the topics' root names
EVENTS = topics.absolute(topics.EVENTS)


def stamped(template: np.ndarray, stamps_ns: np.ndarray) -> np.ndarray:
    """
    Return copies of a CDR message (uint8), one per stamp.

    The stamp is an int32 sec and a uint32 nanosec after the 4-byte encapsulation header,
    as every stamped message and Clock start.
    """
    rows = np.repeat(template[None, :], stamps_ns.size, axis=0)
    stamps = np.empty((stamps_ns.size, 2), '<u4')
    stamps[:, 0] = stamps_ns // timebase.NS_PER_S
    stamps[:, 1] = stamps_ns % timebase.NS_PER_S
    rows[:, 4:12] = stamps.view(np.uint8)
    return rows


class Template:
    """One serialized message whose stamp and float64 fields are patched per message."""

    def __init__(self, data: bytes, value_offset: int, values: int) -> None:
        self.row = np.frombuffer(data, np.uint8)
        self.value_offset = value_offset
        self.values = values

    @classmethod
    def of(cls, msg, sentinels: list[float]) -> 'Template':
        data = convert.serialize_exact(msg)
        offset = data.find(struct.pack('<' + 'd' * len(sentinels), *sentinels))
        if offset < 0:
            raise RuntimeError(f'{type(msg).__name__}: values not found in the CDR')
        return cls(data, offset, len(sentinels))

    def rows(self, stamps_ns: np.ndarray, values: np.ndarray) -> np.ndarray:
        """(messages, bytes): the template with each stamp and each row of values."""
        rows = stamped(self.row, stamps_ns)
        size = 8 * self.values
        rows[:, self.value_offset:self.value_offset + size] = np.ascontiguousarray(
            values, '<f8').reshape(stamps_ns.size, -1).view(np.uint8)
        return rows


def synthetic(k: np.ndarray) -> dict[str, np.ndarray]:
    """Cheap, plausible plant signals at steps ``k`` (SI units)."""
    t = k * 1e-3
    road = 0.01 * np.sin(2 * np.pi * 0.7 * t) + 0.002 * np.sin(2 * np.pi * 11.0 * t)
    body = 0.8 * road + 0.001 * np.sin(2 * np.pi * 1.3 * t)
    wheel = road + 0.0005 * np.sin(2 * np.pi * 12.5 * t)
    w = 2 * np.pi * np.array([1.3, 12.5])
    return {
        'body_position': body,
        'body_velocity': 0.001 * w[0] * np.cos(w[0] * t),
        'body_acceleration': 1.5 * np.sin(2 * np.pi * 1.3 * t) + 0.4 * np.sin(w[1] * t),
        'wheel_position': wheel,
        'wheel_velocity': 0.0005 * w[1] * np.cos(w[1] * t),
        'wheel_acceleration': -0.0005 * w[1] ** 2 * np.sin(w[1] * t),
        'deflection': body - wheel,
        'tire_load': 300.0 * np.sin(2 * np.pi * 11.0 * t),
        'road_height': road,
        'road_velocity': 0.01 * 2 * np.pi * 0.7 * np.cos(2 * np.pi * 0.7 * t),
        'applied_force': np.where(k > 0, -200.0 * np.sin(2 * np.pi * 1.3 * (t - 1e-3)), 0.0),
        'sprung_mass': np.full(k.shape, 94.38),
    }


def build_bag(path: Path, steps: int) -> tuple[int, float]:
    """Write the bag; returns (messages, seconds)."""
    started = time.perf_counter()
    qos = {name: info.offered_qos_profiles
           for name, info in bag.BagReader(REFERENCE_BAG).topic_info().items()}
    sentinels = [1.0 + i / 7 for i in range(len(SAMPLE_CHANNELS))]
    state = Template.of(convert.state_msg(PlantSample(0.0, *sentinels), 0), sentinels)
    imu_sample = PlantSample(0.0, *[0.0] * 2, 3.25, *[0.0] * 9)
    imu = Template.of(convert.imu_msg(imu_sample, 0), [3.25])
    force = Template.of(convert.force_msg(-123.5, 0), [-123.5])
    clock = np.frombuffer(convert.serialize_exact(convert.clock_msg(0)), np.uint8)
    events = [
        (0, convert.event_msg(0, 'controller', 'controller_active', 'ok',
                              {'controller': 'passive'})),
        (0, convert.event_msg(0, 'plant', 'started', 'ok',
                              {'mode': 'lockstep', 'steps': steps, 'scenario': 'random_d'})),
        (steps * STEP_NS, convert.event_msg(steps * STEP_NS, 'plant', 'finished', 'ok',
                                            {'steps': steps, 'saturated': 0})),
    ]
    with bag.BagWriter(path) as writer:
        for name, type_name in topics.TOPIC_TYPES.items():
            writer.add_topic(topics.absolute(name), type_name, qos.get(topics.absolute(name), ''))
        for ns, msg in events[:2]:
            writer.write(EVENTS, convert.serialize_exact(msg), ns, ns)
        for first in range(0, steps + 1, BLOCK):
            k = np.arange(first, min(first + BLOCK, steps + 1))
            ns = k * STEP_NS
            signals = synthetic(k)
            values = np.stack([signals[name] for name in SAMPLE_CHANNELS], axis=1)
            states = state.rows(ns, values)
            imus = imu.rows(ns, signals['body_acceleration'])
            commands = force.rows(ns, signals['applied_force'] * 1.01)
            applied = force.rows(ns, np.roll(signals['applied_force'], -1))
            clocks = stamped(clock, ns)
            log = (k // CLOCK_EVERY) * CLOCK_EVERY * STEP_NS
            for i, step in enumerate(k.tolist()):
                t_ns, log_ns = step * STEP_NS, int(log[i])
                if step % CLOCK_EVERY == 0:
                    writer.write('/clock', clocks[i].tobytes(), log_ns, t_ns)
                if step % ROAD_CHUNK == 0 and step < steps:
                    grid = np.arange(2 * step, 2 * (step + ROAD_CHUNK) + 1)
                    heights = synthetic(grid / 2.0)['road_height']
                    data = road_layout.encode_road(2 * step, STEP_NS // 2, ['road'], [heights],
                                                   [-heights])
                    writer.write('/road', data, log_ns, t_ns)
                writer.write(STATE, states[i].tobytes(), log_ns, t_ns)
                writer.write('/suspension/body_imu', imus[i].tobytes(), log_ns, t_ns)
                writer.write('/suspension/force', commands[i].tobytes(), log_ns, t_ns)
                if step < steps:
                    writer.write('/suspension/applied_force', applied[i].tobytes(), log_ns,
                                 t_ns)
            if first == 0:
                check_templates(states, imus, commands, signals, ns)
        ns, msg = events[2]
        writer.write(EVENTS, convert.serialize_exact(msg), ns, ns)
        count = writer.message_count
    return count, time.perf_counter() - started


def check_templates(states, imus, commands, signals, ns) -> None:
    """
    Patched messages must deserialize (rclpy) to the messages ``convert`` builds.

    Bytes are not compared: rclpy leaves the alignment padding uninitialised.
    """
    for i in np.linspace(0, ns.size - 1, 50).astype(int).tolist():
        sample = PlantSample(ns[i] / 1e9, *(float(signals[c][i]) for c in SAMPLE_CHANNELS))
        stamp = int(ns[i])
        force = float(signals['applied_force'][i] * 1.01)
        for rows, msg in ((states, convert.state_msg(sample, stamp)),
                          (imus, convert.imu_msg(sample, stamp)),
                          (commands, convert.force_msg(force, stamp))):
            if deserialize_message(rows[i].tobytes(), type(msg)) != msg:
                raise RuntimeError(f"patched {type(msg).__name__} {i} differs from rclpy's")


def timed(fn):
    start = time.perf_counter()
    value = fn()
    return time.perf_counter() - start, value


def score(path: Path, scenario, plant, indexed: bool):
    """(run, scores, (load_run seconds, score_run seconds))."""
    start = time.perf_counter()
    run = analysis.load_run(path, indexed=indexed)
    loaded = time.perf_counter()
    scored = bag_scores.score_run(run, plant, scenario)
    return run, scored, (loaded - start, time.perf_counter() - loaded)


@contextlib.contextmanager
def integrity_checks(mode: str):
    """
    Score with the reader's integrity checks as ``mode`` says; only to measure their cost.

    ``'on'``: as the package reads (this bag has a data section CRC: it is checked, and
    covers the chunks); ``'chunk CRCs'``: as for a bag without one (the reference bags of
    ``bags/``): every chunk's CRC; ``'off'``: neither, as the reader did before it checked
    (the chunk fields are still compared with the index: nothing measurable).
    """
    from suspension_msgs_py.bag import chunks, mcapfile

    saved = chunks.check_crc, mcapfile.data_end
    if mode != 'on':
        mcapfile.data_end = lambda *args: None  # no data section CRC found
    if mode == 'off':
        chunks.check_crc = lambda records, crc: None
    try:
        yield
    finally:
        chunks.check_crc, mcapfile.data_end = saved


def score_checked(path: Path, scenario, plant, mode: str):
    with integrity_checks(mode):
        return score(path, scenario, plant, True)


#: The integrity modes timed (alternating, best of ``REPEAT``: the machine's speed drifts).
MODES = {'on': 'load_run + score_run (message index)',
         'chunk CRCs': 'the same, chunk CRCs (a bag without data CRC)',
         'off': 'the same, integrity checks off'}
REPEAT = 3


def read_rosbags(path: Path) -> tuple[np.ndarray, np.ndarray]:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_typestore, Stores

    typestore = get_typestore(Stores.ROS2_JAZZY)
    stamps, values = [], []
    with Reader(path) as reader:
        connections = [c for c in reader.connections if c.topic == STATE]
        for connection, _, raw in reader.messages(connections=connections):
            msg = typestore.deserialize_cdr(raw, connection.msgtype)
            stamps.append(msg.header.stamp.sec * timebase.NS_PER_S + msg.header.stamp.nanosec)
            values.append(msg.position)
    return np.array(stamps, np.int64), np.array(values)


def read_mcap_ros2(path: Path) -> tuple[np.ndarray, np.ndarray]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    stamps, values = [], []
    for mcap_path in sorted(path.glob('*.mcap')):
        with open(mcap_path, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, _, _, msg in reader.iter_decoded_messages(topics=[STATE]):
                stamps.append(msg.header.stamp.sec * timebase.NS_PER_S + msg.header.stamp.nanosec)
                values.append(msg.position)
    return np.array(stamps, np.int64), np.array(values)


def agrees(run, stamps, values) -> str:
    order = np.argsort(stamps, kind='stable')
    ours = np.stack([run.channels[name] for name in SAMPLE_CHANNELS], axis=1)
    same = np.array_equal(stamps[order], run.meta['t_ns']) and np.array_equal(values[order], ours)
    return 'identical values' if same else 'VALUES DIFFER'


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--minutes', type=float, default=10.0,
                        help='sim time of the bag in minutes (default 10)')
    parser.add_argument('--keep', default=None, metavar='DIR',
                        help='write the bag to this new directory and keep it')
    args = parser.parse_args()

    steps = int(round(args.minutes * 60 * 1000))
    print(f'machine: {platform.machine()}, {os.cpu_count()} CPUs, {platform.platform()}, '
          f'Python {platform.python_version()}, numpy {np.__version__}')
    print(f'date: {datetime.datetime.now().astimezone().isoformat(timespec="seconds")}')
    print(f'command: {" ".join([Path(sys.executable).name, *sys.argv])}')
    workdir = None if args.keep else Path(tempfile.mkdtemp(prefix='bench_score_'))
    path = Path(args.keep) if args.keep else workdir / 'long'
    try:
        count, seconds = build_bag(path, steps)
        size = sum(p.stat().st_size for p in path.glob('*.mcap'))
        print(f'bag: {args.minutes:g} min at 1 kHz, {count} messages ({steps + 1} states), '
              f'{size / 1e6:.1f} MB, built in {seconds:.1f} s')
        plant = load_plant()
        base = load_scenario('random_d')
        scenario = replace(base, duration=steps / 1000, score_start=0.0,
                           score_end=steps / 1000)
        rows = []
        best = dict.fromkeys(MODES, float('inf'))
        cpu = dict.fromkeys(MODES, float('inf'))
        for _ in range(REPEAT):
            for mode in MODES:
                cpu_start = time.process_time()     # every thread of this process
                seconds, found = timed(lambda: score_checked(path, scenario, plant, mode))
                cpu[mode] = min(cpu[mode], time.process_time() - cpu_start)
                best[mode] = min(best[mode], seconds)
                if mode == 'on':
                    run, scored, split = found
        t_fast = best['on']
        rows.extend((MODES[mode], best[mode], count, run.t.size, '') for mode in MODES)
        t_plain, (_, _, plain_split) = timed(lambda: score(path, scenario, plant, False))
        rows.append(('load_run + score_run (BagReader.messages)', t_plain, count, run.t.size,
                     ''))
        t_rosbags, (stamps, values) = timed(lambda: read_rosbags(path))
        rows.append(('rosbags Reader + deserialize_cdr (state topic)', t_rosbags, None,
                     stamps.size, agrees(run, stamps, values)))
        t_mcap, (stamps, values) = timed(lambda: read_mcap_ros2(path))
        rows.append(('mcap_ros2 DecoderFactory (state topic)', t_mcap, None, stamps.size,
                     agrees(run, stamps, values)))
        print(f"scored {scored['samples']} samples over {scenario.score_end:g} s: acc_rms "
              f"{scored['scores']['acc_rms']:.4f} m/s^2, acc_wk_rms "
              f"{scored['scores']['acc_wk_rms']:.4f} m/s^2, {scored['fft']['frequency'].size} "
              f'spectrum bins; states decoded through the array view: '
              f"{run.meta['vectorised']}, one by one: {run.meta['parsed']}")
        print(f'of which load_run (reading, decoding) {split[0]:.2f} s and score_run '
              f'{split[1]:.2f} s; through BagReader.messages {plain_split[0]:.2f} s and '
              f'{plain_split[1]:.2f} s')
        print('integrity checks, CPU seconds of load_run + score_run (all threads, best of '
              f'{REPEAT}; less noisy than wall time on a shared machine): '
              + ', '.join(f'{mode} {cpu[mode]:.2f}' for mode in MODES))
        print()
        print(f'| {"what":<48} | {"time (s)":>8} | {"bag messages/s":>14} | '
              f'{"state messages/s":>16} | {"time / ours":>13} | check |')
        print(f'|{"-" * 50}|{"-" * 10}|{"-" * 16}|{"-" * 18}|{"-" * 15}|-------|')
        for what, seconds, messages, states, note in rows:
            per_bag = f'{messages / seconds:,.0f}' if messages else '-'
            print(f'| {what:<48} | {seconds:8.2f} | {per_bag:>14} | '
                  f'{states / seconds:16,.0f} | {seconds / t_fast:12.1f}x | {note or "-"} |')
    finally:
        if workdir is not None:
            shutil.rmtree(workdir, ignore_errors=True)


if __name__ == '__main__':
    main()
