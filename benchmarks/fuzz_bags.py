"""
The damaged-bag fuzzer of ``tests/test_bag_fuzz.py``, run longer, with its counts.

Run: ``.venv/bin/python benchmarks/fuzz_bags.py [--cases 80] [--seed 28]`` (the test runs
8 cases from seed 28; the default here is ten times as many from the same seed, so the
test's cases are the first of these). Prints the machine, the date, the command, the
damage kinds, a Markdown table of outcomes per operation (``tests/bagfuzz.py`` says what
each means) and every failure in full. Exit status 1 if any case failed (a traceback, a
hang, a silent score change, an error of more than one line, a repair that did not
repair). Nothing is timed.
"""

from __future__ import annotations

import argparse
import datetime
import os
from pathlib import Path
import platform
import sys
import tempfile
import time

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'tests'))

import bagfuzz  # noqa: E402 - the fuzzer lives with the tests that use it
from suspension_msgs_py.ros.domains import claim_domain  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--cases', type=int, default=80)
    parser.add_argument('--seed', type=int, default=28)
    parser.add_argument('--timeout', type=float, default=120.0,
                        help='s of wall time after which a command counts as a hang')
    args = parser.parse_args()
    # The player node needs a ROS domain of its own, as a test run claims one.
    os.environ.setdefault('ROS_DOMAIN_ID', str(claim_domain()))
    print(f'machine: {platform.node()}, {os.cpu_count()} cores, {platform.python_version()}')
    print(f'date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC')
    print(f'command: python benchmarks/fuzz_bags.py --cases {args.cases} --seed {args.seed}')
    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix='fuzz-bags-') as workdir:
        result = bagfuzz.run(args.cases, args.seed, Path(workdir), timeout=args.timeout,
                             log=lambda line: print(line, flush=True))
    print(f'{args.cases} cases in {time.monotonic() - started:.0f} s; kinds: '
          + ', '.join(f'{kind} {n}' for kind, n in sorted(result['kinds'].items())))
    print(bagfuzz.table(result))
    for failure in result['failures']:
        print('FAILED', *failure)
    return 1 if result['failures'] else 0


if __name__ == '__main__':
    sys.exit(main())
