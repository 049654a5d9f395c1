"""The short version of ``benchmarks/bench_soak.py``: every figure is measured and printed."""

from pathlib import Path
import subprocess
import sys

import pytest

pytestmark = pytest.mark.e2e

SCRIPT = Path(__file__).resolve().parent.parent / 'benchmarks' / 'bench_soak.py'


def test_a_short_soak_reports_every_process_the_bag_and_the_score(tmp_path):
    out = tmp_path / 'soak.md'
    done = subprocess.run([sys.executable, str(SCRIPT), '--duration', '2', '--realtime', '0',
                           '--study', 'none', '--out', str(out)], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    text = out.read_text()
    assert text.strip() == done.stdout.strip()
    rows = {line.split('|')[2].strip(): line.split('|')[3:6] for line in text.splitlines()
            if line.startswith('| lockstep 2 s |') and 'True' not in line}
    assert set(rows) == {'supervisor', 'recorder', 'road', 'plant', 'controller'}
    for name, (first, last, growth) in rows.items():
        assert float(first) > 10 and float(last) > 10, (name, first, last)
    [run] = [line for line in text.splitlines() if line.startswith('| lockstep 2 s | True |')]
    cells = [c.strip() for c in run.split('|')[1:-1]]
    bag_mb, per_minute, score_s, score_rss = (float(c) for c in cells[3:7])
    # Both printed to 0.01 MB: the size per simulated minute (x 30 for a 2 s run) agrees
    # with the size to within that rounding, times 30.
    assert bag_mb > 0 and abs(per_minute - bag_mb * 30) <= 0.005 * 30 + 0.005
    assert score_s > 0 and score_rss > 10
