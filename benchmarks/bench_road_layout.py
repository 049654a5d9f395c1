"""
The cost of one ``/road`` chunk: the older JointState, JointTrajectory by rclpy, by CDR bytes.

Run: ``.venv/bin/python benchmarks/bench_road_layout.py [--samples 501] [--tracks 1]``.

For a chunk of ``--samples`` grid instants (501: the default 250 plant steps), the best of
5 rounds of 50 of: building the message and serializing it (the road node's publish), and
deserializing it and taking the heights and velocities out (the plant's receipt), for

- the older layout: one sensor_msgs/JointState, the samples in ``position`` and
  ``velocity`` (as the road node built it before, with rclpy);
- trajectory_msgs/JointTrajectory built and read through rclpy's message classes, one
  JointTrajectoryPoint object per grid instant;
- the same JointTrajectory as the nodes send and read it: the CDR bytes of
  ``road_layout.encode_road`` and ``road_layout.decode_road``.

Each figure is also given per plant step (``--steps-per-chunk``, 250). Nothing is asserted.
"""

from __future__ import annotations

import argparse
import math
import os
import time

from builtin_interfaces.msg import Duration
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from suspension_msgs_py import road_layout
from suspension_msgs_py.ros import convert
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

GRID_NS = 500_000


def best_of(call, rounds: int = 5, number: int = 50) -> float:
    """Return the best mean time (s) of ``number`` calls over ``rounds`` rounds."""
    call()
    best = math.inf
    for _ in range(rounds):
        start = time.perf_counter()
        for _ in range(number):
            call()
        best = min(best, (time.perf_counter() - start) / number)
    return best


def older_message(heights, velocities) -> JointState:
    msg = JointState(name=['road'], position=heights[0], velocity=velocities[0],
                     effort=[float(GRID_NS)])
    msg.header.stamp = convert.stamp(1000 * GRID_NS)
    return msg


def rclpy_trajectory(tracks, heights, velocities) -> JointTrajectory:
    msg = JointTrajectory(joint_names=list(tracks))
    msg.header.stamp = convert.stamp(1000 * GRID_NS)
    msg.header.frame_id = road_layout.ROAD_FRAME
    points = []
    for i in range(len(heights[0])):
        sec, nanosec = divmod(i * GRID_NS, 1_000_000_000)
        points.append(JointTrajectoryPoint(
            positions=[row[i] for row in heights], velocities=[row[i] for row in velocities],
            time_from_start=Duration(sec=sec, nanosec=nanosec)))
    msg.points = points
    return msg


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--samples', type=int, default=501)
    parser.add_argument('--tracks', type=int, default=1)
    parser.add_argument('--steps-per-chunk', type=int, default=250)
    args = parser.parse_args()
    tracks = ['road'] if args.tracks == 1 else [f'track{t}' for t in range(args.tracks)]
    heights = [[0.01 * math.sin(0.01 * i + t) for i in range(args.samples)]
               for t in range(len(tracks))]
    velocities = [[math.cos(0.01 * i + t) for i in range(args.samples)]
                  for t in range(len(tracks))]
    cases = {}
    if len(tracks) == 1:
        older = serialize_message(older_message(heights, velocities))
        cases['JointState (older layout), rclpy'] = (
            lambda: serialize_message(older_message(heights, velocities)),
            lambda: (lambda m: (m.position, m.velocity))(deserialize_message(older,
                                                                             JointState)),
            len(convert.serialize_exact(older_message(heights, velocities))))
    built = serialize_message(rclpy_trajectory(tracks, heights, velocities))

    def read_rclpy():
        points = deserialize_message(built, JointTrajectory).points
        return ([[p.positions[t] for p in points] for t in range(len(tracks))],
                [[p.velocities[t] for p in points] for t in range(len(tracks))])

    encoded = road_layout.encode_road(1000, GRID_NS, tracks, heights, velocities)
    cases['JointTrajectory, rclpy messages'] = (
        lambda: serialize_message(rclpy_trajectory(tracks, heights, velocities)), read_rclpy,
        len(encoded))
    cases['JointTrajectory, road_layout bytes'] = (
        lambda: road_layout.encode_road(1000, GRID_NS, tracks, heights, velocities),
        lambda: road_layout.decode_road(encoded, GRID_NS), len(encoded))
    print(f'one /road chunk: {args.samples} grid instants, {len(tracks)} track(s); best of '
          f'5 x 50; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores')
    per = args.steps_per_chunk
    for name, (publish, receive, size) in cases.items():
        sent, read = best_of(publish), best_of(receive)
        print(f'  {name:36s} {size:6d} B  publish {sent * 1e3:7.3f} ms  receive '
              f'{read * 1e3:7.3f} ms  per plant step {sent / per * 1e6:6.2f} + '
              f'{read / per * 1e6:6.2f} us')


if __name__ == '__main__':
    main()
