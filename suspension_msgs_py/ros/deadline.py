"""
A loop on absolute deadlines in a thread of its own, and the lock-free hand-offs it reads.

What the ROS 2 real-time demos (pendulum_control's rttest) and ros2_control's loop do, in
Python: the thread sleeps in ``clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`` until the
next deadline ``start + n * period`` (through ctypes, which releases the GIL while it
sleeps, so the executor thread runs meanwhile), then calls its body. A deadline is a
number, never "one period after the last wake-up": a late wake does not delay the ones
after it. A wake so late that later deadlines passed too goes on at the next one to come;
the body is told how many passed.

The loop never waits for another thread. What the executor thread receives reaches it
through a :class:`Slot` (the latest value only: one reference swapped, atomic under the
GIL, no lock) or an :class:`Inbox` (every item in order: ``collections.deque``, whose
``append`` and ``popleft`` are atomic). No rclpy here.
"""

from __future__ import annotations

from collections import deque
import ctypes
import ctypes.util
import errno
import threading
import time
from typing import Any, Callable, Iterator

from suspension_msgs_py.ros.realtime import Outcome

CLOCK_MONOTONIC = 1     # <time.h>: the clock of time.monotonic_ns()
TIMER_ABSTIME = 1
NS_PER_S = 1_000_000_000


class _Timespec(ctypes.Structure):
    _fields_ = [('tv_sec', ctypes.c_long), ('tv_nsec', ctypes.c_long)]


class AbsoluteSleep:
    """
    Sleep until an absolute CLOCK_MONOTONIC instant (ns), the GIL released.

    ``clock_nanosleep`` from the C library through ctypes (a ``CDLL`` call drops the GIL);
    where it is missing, :func:`time.sleep` of the time left, and :attr:`outcome` says so.
    """

    def __init__(self, libc: Callable[[], ctypes.CDLL] | None = None) -> None:
        self._timespec = _Timespec()
        self._ref = ctypes.byref(self._timespec)
        try:
            lib = (libc or _libc)()
            call = lib.clock_nanosleep
            call.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.POINTER(_Timespec),
                             ctypes.POINTER(_Timespec)]
            call.restype = ctypes.c_int
            self._call: Callable | None = call
            self.outcome = Outcome('clock', 'applied',
                                   'clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)')
        except (OSError, AttributeError) as exc:
            self._call = None
            self.outcome = Outcome('clock', 'refused', f'clock_nanosleep unavailable ({exc}): '
                                   'time.sleep of the time left')

    def __call__(self, deadline_ns: int) -> None:
        """Return at ``deadline_ns`` (time.monotonic_ns) or just after; at once if it passed."""
        if self._call is None:
            left = deadline_ns - time.monotonic_ns()
            if left > 0:
                time.sleep(left / NS_PER_S)
            return
        self._timespec.tv_sec, self._timespec.tv_nsec = divmod(deadline_ns, NS_PER_S)
        # A signal interrupts the sleep (EINTR): the deadline is absolute, sleep again.
        while self._call(CLOCK_MONOTONIC, TIMER_ABSTIME, self._ref, None) == errno.EINTR:
            pass


def spinning(spin_ns: int, sleep: Callable[[int], None] | None = None,
             clock: Callable[[], int] = time.monotonic_ns) -> Callable[[int], None]:
    """
    Return a sleep that wakes ``spin_ns`` before the deadline and spins on the clock to it.

    The wake-up latency then falls inside the spin; the step starts within microseconds
    of its deadline, at the price of a core kept busy for ``spin_ns`` each period.
    """
    sleep = sleep or AbsoluteSleep()

    def wait(deadline_ns: int) -> None:
        sleep(deadline_ns - spin_ns)
        while clock() < deadline_ns:
            pass

    outcome = getattr(sleep, 'outcome', None)
    wait.outcome = Outcome('clock', outcome.state, f'{outcome.detail}, then a spin of '
                           f'{spin_ns / 1e6:g} ms') if outcome else None
    return wait


def _libc() -> ctypes.CDLL:
    return ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6', use_errno=True)


class Slot:
    """
    Hand the latest value over through a single slot: the writer replaces, the reader takes.

    One reference assignment each way, atomic under the GIL: no lock the loop could wait
    on. The writer hands over a new immutable value (a tuple) each time, so the reader
    knows a new value by its identity and never sees half of one.
    """

    __slots__ = ('value',)

    def __init__(self, value: Any = None) -> None:
        self.value = value

    def put(self, value: Any) -> None:
        self.value = value


class Inbox:
    """A lock-free queue of calls for the loop's thread: every item, in order."""

    def __init__(self) -> None:
        self._items: deque = deque()

    def put(self, *item: Any) -> None:
        self._items.append(item)

    def drain(self) -> Iterator[tuple]:
        """Yield every item put so far (and any put meanwhile), oldest first."""
        items = self._items
        while items:
            yield items.popleft()


class DeadlineLoop:
    """
    Call ``body(deadline_ns, now_ns, passed)`` at ``start + n * period`` in its own thread.

    Parameters
    ----------
    period : float
        s between deadlines.
    body : callable
        ``body(deadline_ns, now_ns, passed) -> bool``: the deadline (time.monotonic_ns)
        the loop slept until, the time it woke, and how many deadlines had passed by then
        (1 when on time). Returns True to go on, False to end the loop.
    setup : callable, optional
        Called first in the loop's thread, e.g. to raise the thread's own priority; returns
        a list of :class:`~suspension_msgs_py.ros.realtime.Outcome` (kept in
        :attr:`outcomes`, with the clock's).
    sleep : callable, optional
        ``sleep(deadline_ns)``; default :class:`AbsoluteSleep`.
    clock : callable, optional
        ``clock() -> ns``; default :func:`time.monotonic_ns`.

    """

    def __init__(self, period: float, body: Callable[[int, int, int], bool],
                 setup: Callable[[], list[Outcome]] | None = None,
                 sleep: Callable[[int], None] | None = None,
                 clock: Callable[[], int] = time.monotonic_ns, name: str = 'deadline-loop'
                 ) -> None:
        self.period_ns = int(round(period * NS_PER_S))
        self.body = body
        self.setup = setup
        self.sleep = sleep or AbsoluteSleep()
        self.clock = clock
        self.outcomes: list[Outcome] = []
        self.error: BaseException | None = None
        self.ready = threading.Event()      # set once setup has run in the thread
        self._stop = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self) -> list[Outcome]:
        """Start the thread; return, once its setup has run, what it applied or refused."""
        self._thread.start()
        self.ready.wait()
        return self.outcomes

    def stop(self, timeout: float = 5.0) -> None:
        """Ask the loop to end after its current deadline, and wait for it."""
        self._stop = True
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def _run(self) -> None:
        try:
            clock_outcome = getattr(self.sleep, 'outcome', None)
            self.outcomes = ([clock_outcome] if clock_outcome else []) + (
                self.setup() if self.setup else [])
        finally:
            self.ready.set()
        try:
            self.run_deadlines()
        except BaseException as exc:  # noqa: B902 - kept for the owner to report
            self.error = exc

    def run_deadlines(self) -> None:
        """Run the loop in the calling thread (the thread's target; tests call it)."""
        period, clock, sleep, body = self.period_ns, self.clock, self.sleep, self.body
        deadline = clock() + period
        while not self._stop:
            sleep(deadline)
            now = clock()
            passed = (now - deadline) // period + 1
            if not body(deadline, now, passed):
                return
            deadline += passed * period
