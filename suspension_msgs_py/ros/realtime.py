"""
Real-time hygiene of a node's process: collector, locked memory, FIFO priority, CPU.

What the ROS 2 real-time demos (pendulum_control) and ros2_control's loop do, for a Python
process: the garbage collector frozen and disabled for the loop (:func:`gc.freeze`), the
memory locked (``mlockall``, no page fault in the loop), SCHED_FIFO at a given priority,
the process pinned to one CPU, and a wait that sleeps until shortly before a deadline and
spins for the rest (:func:`wait_until`). Each measure is asked for separately; one the
system refuses (no root or CAP_SYS_NICE, a CPU outside the affinity mask) is reported with
the reason and the process carries on without it. No rclpy here: the nodes apply this and
publish what :func:`apply` returns as their ``realtime_setup`` event.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from dataclasses import dataclass
import gc
import os
import time
from typing import Callable

MCL_CURRENT = 1     # <sys/mman.h>
MCL_FUTURE = 2
MEASURES = ('gc', 'mlock', 'priority', 'cpu')
STATES = ('applied', 'refused', 'off')
MAX_SPIN_WAIT = 0.001   # s: at most one 1 kHz step spent spinning


@dataclass
class RealtimeSettings:
    """
    Which measures to take; each off by its own value. Refused with a ValueError.

    Attributes
    ----------
    enabled : bool
        Take the measures at all (the plant: in real-time mode).
    gc : bool
        Collect, freeze and disable the garbage collector for the loop.
    mlock : bool
        Lock the current and future memory of the process (``mlockall``).
    priority : int
        SCHED_FIFO priority, 1..99 (0 = leave the scheduler alone).
    cpu : int
        Pin the process to this CPU (-1 = leave the affinity alone).
    spin_wait : float
        s before each deadline spent spinning instead of sleeping, 0..1 ms (0 = sleep only).

    """

    enabled: bool = False
    gc: bool = True
    mlock: bool = True
    priority: int = 50
    cpu: int = -1
    # Off by default: on this project's 2-core reference machine the spin, at FIFO
    # priority, starved the recorder (states lost) and raised the p99 jitter
    # (docs/benchmarks.md, bench_realtime.py: "graph, plus spin_wait").
    spin_wait: float = 0.0

    def __post_init__(self) -> None:
        if not 0 <= self.priority <= 99:
            raise ValueError(f'realtime.priority: must be 0 (off) to 99 (got {self.priority})')
        if self.cpu < -1:
            raise ValueError(f'realtime.cpu: must be a CPU number or -1 (got {self.cpu})')
        if not 0.0 <= self.spin_wait <= MAX_SPIN_WAIT:
            raise ValueError(f'realtime.spin_wait: must be 0 to {MAX_SPIN_WAIT:g} s '
                             f'(got {self.spin_wait!r})')


@dataclass
class Outcome:
    """What became of one measure: one of STATES, and what was granted or why not."""

    measure: str
    state: str
    detail: str

    def text(self) -> str:
        """Return the outcome as one event detail, e.g. ``applied: SCHED_FIFO 50``."""
        return f'{self.state}: {self.detail}'


def _libc() -> ctypes.CDLL:
    return ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6', use_errno=True)


def freeze_gc() -> Outcome:
    """Collect once, move every object to the permanent generation, disable the collector."""
    gc.collect()
    gc.freeze()
    gc.disable()
    return Outcome('gc', 'applied',
                   f'{gc.get_freeze_count()} objects frozen, collector disabled')


def release_gc() -> None:
    """
    Enable the collector again and collect: the end of a loop :func:`freeze_gc` began.

    Does nothing while the collector is enabled (the measure was off, or already ended).
    """
    if gc.isenabled():
        return
    gc.unfreeze()
    gc.enable()
    gc.collect()


def lock_memory(libc: Callable[[], ctypes.CDLL] = _libc) -> Outcome:
    """``mlockall(MCL_CURRENT | MCL_FUTURE)``: no page of the process is swapped or faulted."""
    try:
        lib = libc()
        if lib.mlockall(MCL_CURRENT | MCL_FUTURE) == 0:
            return Outcome('mlock', 'applied', 'mlockall(MCL_CURRENT | MCL_FUTURE)')
        error = ctypes.get_errno()
        return Outcome('mlock', 'refused', f'mlockall refused: {os.strerror(error)}')
    except (OSError, AttributeError) as exc:
        return Outcome('mlock', 'refused', f'mlockall unavailable: {exc}')


def raise_priority(priority: int, system=os) -> Outcome:
    """SCHED_FIFO at ``priority`` for the process, where permitted (root or CAP_SYS_NICE)."""
    try:
        system.sched_setscheduler(0, system.SCHED_FIFO, system.sched_param(priority))
    except (OSError, AttributeError) as exc:
        return Outcome('priority', 'refused', f'SCHED_FIFO {priority} refused: {exc}')
    return Outcome('priority', 'applied', f'SCHED_FIFO {priority}')


def pin_cpu(cpu: int, system=os) -> Outcome:
    """Restrict the process to CPU ``cpu``; refused for a CPU it may not use."""
    try:
        system.sched_setaffinity(0, {cpu})
    except (OSError, ValueError, AttributeError) as exc:
        return Outcome('cpu', 'refused', f'CPU {cpu} refused: {exc}')
    return Outcome('cpu', 'applied', f'CPU {cpu}')


def apply(settings: RealtimeSettings, system=os,
          libc: Callable[[], ctypes.CDLL] = _libc) -> list[Outcome]:
    """
    Take every measure ``settings`` asks for; one Outcome per measure of MEASURES.

    The collector is frozen last, after the other calls made their garbage.
    """
    if not settings.enabled:
        return [Outcome(m, 'off', 'realtime.enabled is false') for m in MEASURES]
    outcomes = {
        'mlock': (lock_memory(libc) if settings.mlock
                  else Outcome('mlock', 'off', 'realtime.mlock is false')),
        'priority': (raise_priority(settings.priority, system) if settings.priority
                     else Outcome('priority', 'off', 'realtime.priority is 0')),
        'cpu': (pin_cpu(settings.cpu, system) if settings.cpu >= 0
                else Outcome('cpu', 'off', 'realtime.cpu is -1')),
    }
    outcomes['gc'] = freeze_gc() if settings.gc else Outcome('gc', 'off', 'realtime.gc is false')
    return [outcomes[m] for m in MEASURES]


def event_details(settings: RealtimeSettings, outcomes: list[Outcome]) -> dict[str, str]:
    """Return the ``realtime_setup`` event's details: each outcome and the spin wait."""
    details = {o.measure: o.text() for o in outcomes}
    details['spin_wait_ms'] = f'{settings.spin_wait * 1e3:g}' if settings.enabled else '0'
    return details


def wait_until(deadline: float, spin: float, clock: Callable[[], float] = time.monotonic,
               sleep: Callable[[float], None] = time.sleep) -> float:
    """
    Sleep until ``spin`` s before ``deadline`` (s on ``clock``), then spin; return now.

    A sleep wakes up late by the scheduler's latency; the last ``spin`` s spent polling
    the clock end the wait within microseconds of the deadline.
    """
    now = clock()
    if deadline - spin > now:
        sleep(deadline - spin - now)
        now = clock()
    while now < deadline:
        now = clock()
    return now
