"""
Real-time hygiene of a node's process: collector, locked memory, scheduler, CPU placement.

What the ROS 2 real-time demos (pendulum_control) and ros2_control's loop do, for a Python
process: the garbage collector frozen and disabled for the loop (:func:`gc.freeze`), the
memory locked (``mlockall``, no page fault in the loop), SCHED_FIFO at a given priority
for the thread doing the work (the DDS threads at SCHED_RR), every thread of
the process pinned to one CPU. A node kept off that CPU (the recorder, the
road node) asks instead for SCHED_BATCH and every CPU but that one (``batch``,
``avoid_cpu``). Each measure is asked for separately; one the system refuses (no root or
CAP_SYS_NICE, a CPU outside the affinity mask) is reported with the reason and the process
carries on without it. No rclpy here: the nodes apply this and publish what :func:`apply`
returns as their ``realtime_setup`` event. The absolute-deadline loop that runs on these
measures is :mod:`suspension_msgs_py.ros.deadline`.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from dataclasses import dataclass
import gc
import os
import sys
import threading
from typing import Callable, Iterable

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
        Pin every thread of the process to this CPU (-1 = leave the affinity alone).
    batch : bool
        With ``priority`` 0: SCHED_BATCH for every thread (a node kept off the loop's CPU).
    avoid_cpu : int
        Keep every thread off this CPU (-1 = leave the affinity alone); with ``cpu`` -1.
    spin_wait : float
        s before each deadline spent spinning instead of sleeping, 0..1 ms (0 = sleep only).
        Only the plant's deadline loop has one.

    """

    enabled: bool = False
    gc: bool = True
    mlock: bool = True
    priority: int = 50
    cpu: int = -1
    batch: bool = False
    avoid_cpu: int = -1
    # Off by default: on this project's 2-core reference machine the spin, at FIFO
    # priority, starved the recorder (states lost) and raised the p99 jitter (the
    # "graph, plus spin_wait" run of the timer-driven loop this deadline loop replaced).
    spin_wait: float = 0.0

    def __post_init__(self) -> None:
        if not 0 <= self.priority <= 99:
            raise ValueError(f'realtime.priority: must be 0 (off) to 99 (got {self.priority})')
        if self.cpu < -1:
            raise ValueError(f'realtime.cpu: must be a CPU number or -1 (got {self.cpu})')
        if self.avoid_cpu < -1:
            raise ValueError(f'realtime.avoid_cpu: must be a CPU number or -1 '
                             f'(got {self.avoid_cpu})')
        if self.cpu >= 0 and self.avoid_cpu >= 0:
            raise ValueError('realtime.avoid_cpu: only with realtime.cpu -1 (got cpu '
                             f'{self.cpu}, avoid_cpu {self.avoid_cpu})')
        if self.batch and self.priority:
            raise ValueError(f'realtime.batch: only with realtime.priority 0 (got '
                             f'{self.priority})')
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


def threads(proc: str = '/proc/self/task') -> list[int]:
    """Return the ids of every thread of this process (its DDS threads too); [0] if unknown."""
    try:
        return sorted(int(name) for name in os.listdir(proc))
    except OSError:
        return [0]


def shorten_gil_switch(interval: float) -> Outcome:
    """
    Set the interpreter's switch interval (s): how soon a woken thread gets the GIL.

    A deadline loop's thread that wakes while another thread runs Python code waits for
    the GIL until that thread lets go, at the latest after the switch interval (5 ms by
    default: five periods at 1 kHz); its FIFO priority does not shorten that wait.
    """
    before = sys.getswitchinterval()
    sys.setswitchinterval(interval)
    return Outcome('gil', 'applied', f'switch interval {interval * 1e3:g} ms (was '
                   f'{before * 1e3:g} ms)')


def raise_priority(priority: int, system=os, tids: Iterable[int] | None = None,
                   measure: str = 'priority') -> Outcome:
    """
    SCHED_FIFO at ``priority`` for every thread, where permitted (root or CAP_SYS_NICE).

    Linux schedules threads, not processes: each thread of the process (the DDS threads
    rclpy started too) is set, or only those of ``tids`` (``[0]``: the calling thread).
    Threads started afterwards inherit it.
    """
    try:
        for tid in threads() if tids is None else tids:
            system.sched_setscheduler(tid, system.SCHED_FIFO, system.sched_param(priority))
    except (OSError, AttributeError) as exc:
        return Outcome(measure, 'refused', f'SCHED_FIFO {priority} refused: {exc}')
    return Outcome(measure, 'applied', f'SCHED_FIFO {priority}')


def raise_own_priority(priority: int, system=os, tids: Iterable[int] | None = None) -> Outcome:
    """
    SCHED_FIFO ``priority`` for the calling thread, SCHED_RR at the same for the others.

    The calling thread does the node's work (its executor); the others are the DDS threads
    rclpy started (``tids``, default all). With every thread at SCHED_FIFO of one priority
    on one core, a DDS thread that spins keeps the others from running again for good:
    FIFO threads of one priority never preempt each other. Seen here: a real-time plant
    whose Fast DDS asynchronous writer (``dds.asyn``) ran at 100 % of the loop's core
    while its executor thread, runnable at the same priority, got no CPU for minutes, and
    its loop waited for the GIL that thread held. At SCHED_RR a spinning DDS thread gives
    the core up at the end of its time slice (100 ms on Linux). At the same priority, not
    below: one priority below, the FIFO threads on the loop's core (about 90 % of it for
    the plant) left them too little of it, and the recorder lost states (docs/realtime.md).
    Threads started afterwards inherit their creator's.
    """
    own = raise_priority(priority, system, [0])
    if own.state != 'applied':
        return own
    mine = threading.get_native_id()
    try:
        for tid in threads() if tids is None else tids:
            if tid not in (0, mine):
                system.sched_setscheduler(tid, system.SCHED_RR, system.sched_param(priority))
    except (OSError, AttributeError) as exc:
        return Outcome('priority', 'applied', f'SCHED_FIFO {priority} (this thread; SCHED_RR '
                       f'for the others refused: {exc})')
    return Outcome('priority', 'applied', f'SCHED_FIFO {priority} (this thread; the others, '
                   f'the DDS threads, SCHED_RR {priority})')


def batch_priority(system=os, tids: Iterable[int] | None = None) -> Outcome:
    """SCHED_BATCH for every thread: a throughput node yields to the loop's FIFO threads."""
    try:
        for tid in threads() if tids is None else tids:
            system.sched_setscheduler(tid, system.SCHED_BATCH, system.sched_param(0))
    except (OSError, AttributeError) as exc:
        return Outcome('priority', 'refused', f'SCHED_BATCH refused: {exc}')
    return Outcome('priority', 'applied', 'SCHED_BATCH')


def pin_cpu(cpu: int, system=os, tids: Iterable[int] | None = None) -> Outcome:
    """Restrict every thread of the process to CPU ``cpu``; refused for a CPU it may not use."""
    return _place({cpu}, f'CPU {cpu}', system, tids)


def avoid_cpu(cpu: int, system=os, tids: Iterable[int] | None = None) -> Outcome:
    """Keep every thread of the process off CPU ``cpu``, on the other CPUs it may use."""
    try:
        allowed = set(system.sched_getaffinity(0)) - {cpu}
    except (OSError, AttributeError) as exc:
        return Outcome('cpu', 'refused', f'CPUs but {cpu} refused: {exc}')
    if not allowed:
        return Outcome('cpu', 'refused', f'CPUs but {cpu} refused: no other CPU allowed')
    return _place(allowed, f'CPUs {",".join(map(str, sorted(allowed)))} (not {cpu})',
                  system, tids)


def _place(cpus: set[int], what: str, system, tids: Iterable[int] | None) -> Outcome:
    # Linux keeps an affinity per thread: the DDS threads rclpy started are moved as well.
    try:
        for tid in threads() if tids is None else tids:
            system.sched_setaffinity(tid, cpus)
    except (OSError, ValueError, AttributeError) as exc:
        return Outcome('cpu', 'refused', f'{what} refused: {exc}')
    return Outcome('cpu', 'applied', what)


def apply(settings: RealtimeSettings, system=os,
          libc: Callable[[], ctypes.CDLL] = _libc,
          tids: Iterable[int] | None = None) -> list[Outcome]:
    """
    Take every measure ``settings`` asks for; one Outcome per measure of MEASURES.

    ``tids``: the threads placed (default: every thread of the process). SCHED_FIFO goes
    to the calling thread, the node's executor, and the other threads SCHED_RR at the
    same priority (:func:`raise_own_priority`). The collector is frozen last, after the
    other calls made their garbage.
    """
    if not settings.enabled:
        return [Outcome(m, 'off', 'realtime.enabled is false') for m in MEASURES]
    outcomes = {
        'mlock': (lock_memory(libc) if settings.mlock
                  else Outcome('mlock', 'off', 'realtime.mlock is false')),
        'priority': (raise_own_priority(settings.priority, system, tids) if settings.priority
                     else batch_priority(system, tids) if settings.batch
                     else Outcome('priority', 'off', 'realtime.priority is 0')),
        'cpu': (pin_cpu(settings.cpu, system, tids) if settings.cpu >= 0
                else avoid_cpu(settings.avoid_cpu, system, tids) if settings.avoid_cpu >= 0
                else Outcome('cpu', 'off', 'realtime.cpu is -1')),
    }
    outcomes['gc'] = freeze_gc() if settings.gc else Outcome('gc', 'off', 'realtime.gc is false')
    return [outcomes[m] for m in MEASURES]


def event_details(settings: RealtimeSettings, outcomes: list[Outcome]) -> dict[str, str]:
    """Return the ``realtime_setup`` event's details: each outcome and the spin wait."""
    details = {o.measure: o.text() for o in outcomes}
    details['spin_wait_ms'] = f'{settings.spin_wait * 1e3:g}' if settings.enabled else '0'
    return details
