"""A one-line progress report for long runs: tasks done, the rate and the time left."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """
    Prints ``label: done/total unit (pct), rate /s, T s left`` to a stream.

    On a terminal the line is redrawn in place; otherwise (a log, a test) a new line is
    written at most every ``interval`` seconds, and always at the end.
    """

    def __init__(self, label: str, total: int, unit: str = 'tasks',
                 stream: TextIO | None = None, interval: float = 2.0) -> None:
        self.label = label
        self.total = max(int(total), 0)
        self.unit = unit
        self.stream = stream or sys.stderr
        self.interval = interval
        self.done = 0
        self.extra = ''
        self._start = time.monotonic()
        self._last = -float('inf')
        self._tty = bool(getattr(self.stream, 'isatty', lambda: False)())

    def line(self) -> str:
        elapsed = max(time.monotonic() - self._start, 1e-9)
        rate = self.done / elapsed
        left = (self.total - self.done) / rate if rate > 0 else float('nan')
        pct = 100.0 * self.done / self.total if self.total else 100.0
        eta = f'{left:.0f} s left' if left == left else 'time left unknown'
        extra = f', {self.extra}' if self.extra else ''
        return (f'{self.label}: {self.done}/{self.total} {self.unit} ({pct:.0f} %), '
                f'{rate:.3g} /s, {eta}{extra}')

    def advance(self, count: int = 1, extra: str | None = None) -> None:
        """Count ``count`` more done and redraw when due."""
        self.done += count
        if extra is not None:
            self.extra = extra
        now = time.monotonic()
        if self._tty or now - self._last >= self.interval or self.done >= self.total:
            self._last = now
            end = '\r' if self._tty and self.done < self.total else '\n'
            print(self.line(), end=end, file=self.stream, flush=True)
