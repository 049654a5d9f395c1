"""
Real-time hygiene: each measure applied, or refused with its reason, never silently lost.

No timing is asserted: what the measures buy is measured by benchmarks/bench_realtime.py.
The measures change the whole process (its scheduler, its memory, its collector), so the
ones on the real system run in a child process, never in the test's own.
"""

import gc
import json
import os
import re
import subprocess
import sys

import pytest
from suspension_msgs_py.ros import realtime
from suspension_msgs_py.ros.realtime import MEASURES, RealtimeSettings


class Refusing:
    """An ``os`` whose scheduler calls are refused, as for a user without CAP_SYS_NICE."""

    SCHED_FIFO = 1

    @staticmethod
    def sched_param(priority):
        return priority

    @staticmethod
    def sched_setscheduler(pid, policy, param):
        raise PermissionError(1, 'Operation not permitted')

    @staticmethod
    def sched_setaffinity(pid, cpus):
        raise OSError(22, 'Invalid argument')


class NoMlock:
    """A libc whose ``mlockall`` fails."""

    @staticmethod
    def mlockall(flags):
        return -1


def test_refused_measures_are_reported_with_the_reason_and_the_rest_still_taken():
    chosen = RealtimeSettings(enabled=True, priority=80, cpu=3, gc=False, spin_wait=0.0002)
    outcomes = realtime.apply(chosen, system=Refusing, libc=NoMlock)
    assert [o.measure for o in outcomes] == list(MEASURES)
    by = {o.measure: o for o in outcomes}
    assert by['priority'].state == 'refused' and 'Operation not permitted' in by['priority'].detail
    assert by['cpu'].state == 'refused' and 'CPU 3' in by['cpu'].detail
    assert by['mlock'].state == 'refused' and 'mlockall refused' in by['mlock'].detail
    assert by['gc'].state == 'off'
    details = realtime.event_details(chosen, outcomes)
    assert details['priority'].startswith('refused: SCHED_FIFO 80')
    assert details['spin_wait_ms'] == '0.2'


def test_nothing_is_taken_when_disabled_and_each_measure_switches_off_alone():
    off = realtime.apply(RealtimeSettings(enabled=False), system=Refusing, libc=NoMlock)
    assert [(o.measure, o.state) for o in off] == [(m, 'off') for m in MEASURES]
    alone = realtime.apply(RealtimeSettings(enabled=True, gc=False, mlock=False, priority=0,
                                            cpu=-1), system=Refusing, libc=NoMlock)
    assert {o.state for o in alone} == {'off'}
    assert gc.isenabled()


@pytest.mark.parametrize('field, value, message', [
    ('priority', 100, 'realtime.priority: must be 0 (off) to 99'),
    ('cpu', -2, 'realtime.cpu: must be a CPU number or -1'),
    ('spin_wait', 0.002, 'realtime.spin_wait: must be 0 to 0.001 s'),
])
def test_settings_out_of_range_are_refused_by_name(field, value, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        RealtimeSettings(**{field: value})


def test_the_gil_switch_interval_is_shortened_and_reported_with_what_it_was():
    before = sys.getswitchinterval()
    try:
        outcome = realtime.shorten_gil_switch(1e-4)
        assert sys.getswitchinterval() == pytest.approx(1e-4)
        assert outcome.state == 'applied'
        assert outcome.detail == f'switch interval 0.1 ms (was {before * 1e3:g} ms)'
    finally:
        sys.setswitchinterval(before)


CHILD = """
import gc, json, os, threading
from suspension_msgs_py.ros import deadline, realtime
cpu = sorted(os.sched_getaffinity(0))[0]
# A thread started before the measures (as rclpy starts its DDS threads) is placed too,
# at round robin.
started, release = threading.Event(), threading.Event()
def other():
    tid.append(threading.get_native_id())
    started.set()
    release.wait()
tid = []
thread = threading.Thread(target=other)
thread.start()
started.wait()
chosen = realtime.RealtimeSettings(enabled=True, priority=10, cpu=cpu)
outcomes = realtime.apply(chosen)
# The deadline loop's own measures: its clock, and its thread's priority above the rest.
loop = deadline.DeadlineLoop(1e-3, lambda d, n, p: False, setup=lambda: [
    realtime.raise_priority(11, tids=[0], measure='loop_priority')])
outcomes += loop.start()
loop.stop()
print(json.dumps({'outcomes': [[o.measure, o.state, o.detail] for o in outcomes],
                  'gc_enabled': gc.isenabled(), 'policy': os.sched_getscheduler(0),
                  'other_policy': os.sched_getscheduler(tid[0]),
                  'priority': os.sched_getparam(0).sched_priority,
                  'other_priority': os.sched_getparam(tid[0]).sched_priority,
                  'cpus': sorted(os.sched_getaffinity(0)),
                  'other_cpus': sorted(os.sched_getaffinity(tid[0]))}))
release.set()
"""

OFF_CORE = """
import json, os
from suspension_msgs_py.ros import realtime
cpus = sorted(os.sched_getaffinity(0))
chosen = realtime.RealtimeSettings(enabled=True, gc=False, mlock=False, priority=0,
                                   batch=True, avoid_cpu=cpus[-1])
outcomes = realtime.apply(chosen)
print(json.dumps({'outcomes': [[o.measure, o.state, o.detail] for o in outcomes],
                  'policy': os.sched_getscheduler(0), 'before': cpus,
                  'cpus': sorted(os.sched_getaffinity(0))}))
"""


def test_on_this_system_every_measure_is_applied_or_refused_with_a_reason():
    out = subprocess.run([sys.executable, '-c', CHILD], capture_output=True, text=True,
                         timeout=60, check=True).stdout
    report = json.loads(out)
    states = {measure: (state, detail) for measure, state, detail in report['outcomes']}
    for measure, (state, detail) in states.items():
        assert state in ('applied', 'refused') and detail, (measure, state, detail)
    assert states['clock'][1] == 'clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)' \
        or states['clock'][0] == 'refused'
    # What was reported applied is what the process now has: SCHED_FIFO in the calling
    # thread, SCHED_RR at the same priority in a thread started before it (as rclpy's DDS
    # threads are), the CPU in every thread.
    assert states['gc'][0] == 'applied' and not report['gc_enabled']
    if states['priority'][0] == 'applied':
        assert (report['policy'], report['priority']) == (os.SCHED_FIFO, 10)
        assert (report['other_policy'], report['other_priority']) == (os.SCHED_RR, 10)
        assert states['priority'][1] == 'SCHED_FIFO 10 (this thread; the others, the DDS ' \
            'threads, SCHED_RR 10)'
    if states['cpu'][0] == 'applied':
        assert len(report['cpus']) == 1 and report['other_cpus'] == report['cpus']
    assert set(states) == set(MEASURES) | {'clock', 'loop_priority'}


def test_off_the_loop_core_batch_scheduling_and_the_other_cpus_are_applied_or_refused():
    out = subprocess.run([sys.executable, '-c', OFF_CORE], capture_output=True, text=True,
                         timeout=60, check=True).stdout
    report = json.loads(out)
    states = {measure: (state, detail) for measure, state, detail in report['outcomes']}
    assert states['gc'][0] == states['mlock'][0] == 'off'
    for measure in ('priority', 'cpu'):
        assert states[measure][0] in ('applied', 'refused') and states[measure][1], states
    if states['priority'][0] == 'applied':
        assert report['policy'] == os.SCHED_BATCH and states['priority'][1] == 'SCHED_BATCH'
    if states['cpu'][0] == 'applied':
        assert report['cpus'] == report['before'][:-1]
    else:
        # One CPU only: there is no other core to go to, and it says so.
        assert len(report['before']) == 1 and 'no other CPU' in states['cpu'][1]
