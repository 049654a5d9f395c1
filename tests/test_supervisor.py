"""
The plant's supervision without ROS: start-up, watchdogs, road hold, real-time timing.

Every call gets the wall time from the test: the clock here is synthetic.
"""

import math
import subprocess
import sys

import numpy as np
import pytest
from suspension_msgs_py.timebase import step_grid
from suspension_msgs_py.topics import PASSIVE_FORCE
from suspension_sim.params import load_plant
from suspension_sim.stepper import PlantStepper
from suspension_sim.supervisor import (Applied, Event, FAILSAFE_BATCH, PlantSupervisor,
                                       RealtimeStats, RECOVERY_WINDOW, RESEND_PERIOD, Sample,
                                       STATS_EVERY, SupervisorSettings)
from suspension_sim.timing import LatencyHistogram, RECENT

PARAMS = load_plant()
STEP = PARAMS.step
T0 = 1000.0         # s: the synthetic wall clock at the plant's creation


class Graph:
    """What the supervisor asks about the node graph: matched subscribers, controllers."""

    def __init__(self, subscribers=1, controllers=1):
        self.subscribers, self.controllers = subscribers, controllers

    def __call__(self):
        return self.subscribers, self.controllers


def supervisor(duration=1.0, graph=None, **settings):
    stepper = PlantStepper(PARAMS, PARAMS.mass_schedule(), duration)
    return PlantSupervisor(stepper, SupervisorSettings(**settings), graph or Graph(), T0,
                           {'scenario': 'test', 'mass': 'nominal'})


def chunk(steps, first_step=0):
    """``(first index, heights, velocities)`` of ``steps`` steps: a ramp, so holding shows."""
    first = step_grid(first_step, PARAMS.substeps)[0]
    count = 2 * PARAMS.substeps * steps + 1
    return first, [1e-4 * i for i in range(first, first + count)], [0.01] * count


def road(sup, steps, first_step=0, now=T0):
    return sup.on_road(*chunk(steps, first_step), now)


def started(duration=1.0, road_steps=None, **settings):
    """Return a supervisor past its start (road for the whole run unless ``road_steps``)."""
    sup = supervisor(duration, **settings)
    road(sup, road_steps or sup.stepper.steps)
    out = sup.on_tick(T0)
    assert kinds(out) == ['started'] and samples(out)[0].ns == 0
    return sup


def kinds(out):
    return [o.kind for o in out if isinstance(o, Event)]


def samples(out):
    return [o for o in out if isinstance(o, Sample)]


def applied(out):
    return [o.force for o in out if isinstance(o, Applied)]


def answer(sup, force, now):
    """Answer the current sample with ``force``."""
    return sup.on_command(sup.stepper.time_ns(), force, now)


# -- settings ------------------------------------------------------------------------------
@pytest.mark.parametrize('settings, message', [
    ({'mode': 'fast'}, "mode: must be one of lockstep, realtime (got 'fast')"),
    ({'command_timeout': 0.0}, 'command_timeout: must be positive (got 0.0)'),
    ({'road_timeout': math.nan}, 'road_timeout: must be positive (got nan)'),
    ({'startup_timeout': -1.0}, 'startup_timeout: must be positive (got -1.0)'),
    ({'clock_every': 0}, 'clock_every: must be at least 1 (got 0)'),
])
def test_bad_settings_are_refused_naming_the_parameter(settings, message):
    with pytest.raises(ValueError) as error:
        SupervisorSettings(**settings)
    assert str(error.value) == message


def test_the_supervisor_does_not_need_rclpy():
    code = 'import sys, suspension_sim.supervisor; sys.exit("rclpy" in sys.modules)'
    assert subprocess.run([sys.executable, '-c', code]).returncode == 0


# -- start-up gating -----------------------------------------------------------------------
def test_step_0_waits_for_road_subscribers_recorders_and_a_controller():
    graph = Graph(subscribers=1, controllers=0)
    sup = supervisor(graph=graph, wait_for_subscribers=2, wait_for_recorders=1)
    assert sup.on_tick(T0) == []                      # no road yet
    road(sup, 10)
    assert sup.on_tick(T0 + 0.01) == []               # no recorder yet
    sup.on_recorder_ready()
    assert sup.on_tick(T0 + 0.02) == []               # one subscriber, no controller
    graph.subscribers, graph.controllers = 2, 1
    out = sup.on_tick(T0 + 0.03)
    assert kinds(out) == ['started'] and sup.started and not sup.failsafe
    assert out[0].details == {'mode': 'lockstep', 'steps': 1000, 'scenario': 'test',
                              'mass': 'nominal',
                              'mass_schedule': PARAMS.mass_schedule().describe()}
    assert [(s.ns, s.clock) for s in samples(out)] == [(0, True)]


def test_startup_timeout_without_a_controller_starts_passive():
    sup = supervisor(graph=Graph(controllers=0), startup_timeout=2.0)
    road(sup, 1000)
    assert sup.on_tick(T0 + 1.9) == []
    out = sup.on_tick(T0 + 2.1)
    assert kinds(out) == ['startup_timeout', 'started', 'controller_timeout']
    assert out[0].details == {'subscribers': 1, 'controllers': 0}
    assert sup.failsafe and sup.counts['timeouts'] == 1
    out = sup.on_tick(T0 + 2.2)                       # a batch of passive steps
    assert applied(out) == [PASSIVE_FORCE] * FAILSAFE_BATCH
    assert sup.counts['passive_steps'] == sup.counts['steps'] == FAILSAFE_BATCH


def test_step_0_waits_for_the_controllers_name_when_asked():
    sup = supervisor(wait_for_controller_name=True)
    road(sup, 10)
    assert sup.on_tick(T0 + 0.01) == [] and not sup.started   # a controller, no name
    sup.on_controller_named()
    assert kinds(sup.on_tick(T0 + 0.02)) == ['started']


@pytest.mark.faults
def test_a_controller_never_named_ends_the_run_at_the_startup_timeout():
    sup = supervisor(wait_for_controller_name=True, startup_timeout=2.0)
    road(sup, 1000)
    assert sup.on_tick(T0 + 1.9) == []
    out = sup.on_tick(T0 + 2.1)
    assert kinds(out) == ['controller_unnamed'] and sup.done and sup.aborted
    assert out[0].details['waited_s'] == '2' and out[0].details['action'] == 'run ended'
    assert not sup.started and sup.on_tick(T0 + 3.0) == [] and sup.stepper.k == 0


def test_with_no_controller_at_all_a_wait_for_its_name_still_starts_passive():
    sup = supervisor(graph=Graph(controllers=0), wait_for_controller_name=True,
                     startup_timeout=2.0)
    road(sup, 1000)
    out = sup.on_tick(T0 + 2.1)
    assert kinds(out) == ['startup_timeout', 'started', 'controller_timeout']


def test_startup_timeout_without_a_road_says_so_once_and_waits():
    sup = supervisor(startup_timeout=2.0)
    out = sup.on_tick(T0 + 2.1)
    assert kinds(out) == ['startup_timeout'] and 'road' in out[0].details['reason']
    assert sup.on_tick(T0 + 3.0) == [] and not sup.started
    road(sup, 10)
    assert kinds(sup.on_tick(T0 + 3.1)) == ['started']


def test_sample_0_is_offered_again_until_the_first_command():
    sup = started()
    offers = [sup.on_tick(T0 + i * 0.1) for i in range(1, 10)]
    again = [i for i, out in enumerate(offers, 1) if samples(out)]
    assert again == [3, 6, 9]                         # once RESEND_PERIOD after the last
    assert all(s.ns == 0 for out in offers for s in samples(out))
    answer(sup, 10.0, T0 + 0.95)
    assert sup.stepper.k == 1
    assert sup.on_tick(T0 + 1.3) == []                # answered: no more offers


@pytest.mark.faults
def test_reoffers_never_restart_a_timeout_a_silent_controller_ends_the_run():
    # Re-offers of sample 0 come every RESEND_PERIOD, more often than the command timeout:
    # they used to restart it, and a matched controller that never answered kept the plant
    # at sample 0 forever.
    assert SupervisorSettings().command_timeout > RESEND_PERIOD
    sup = started(startup_timeout=2.0)
    events = []
    for i in range(1, 39):                            # 1.9 s of 50 ms ticks: re-offers only
        events += sup.on_tick(T0 + i * 0.05)
    assert kinds(events) == [] and len(samples(events)) > 5 and not sup.done
    out = sup.on_tick(T0 + 2.05)
    assert kinds(out) == ['controller_no_answer'] and sup.done and sup.aborted
    assert out[0].details == {'topic': '/suspension/force', 'expected_stamp_ns': 0,
                              'arrived': 'no command at all', 'waited_s': '2',
                              'action': 'run ended'}
    assert sup.on_tick(T0 + 3.0) == [] and sup.stepper.k == 0


@pytest.mark.faults
def test_a_controller_that_answers_with_wrong_stamps_ends_the_run_naming_them():
    sup = started(startup_timeout=1.0)
    wall_stamp = 1_765_000_000_123_456_789             # now() instead of the state's stamp
    for i in range(1, 20):
        sup.on_command(wall_stamp + i, 5.0, T0 + i * 0.05)
        assert kinds(sup.on_tick(T0 + i * 0.05)) == []
    out = sup.on_tick(T0 + 1.05)
    assert kinds(out) == ['controller_no_answer'] and sup.aborted
    arrived = out[0].details['arrived']
    assert arrived.startswith('19 commands stamped for no sample of this run, the last '
                              f'{wall_stamp + 19} ns')
    assert sup.counts['foreign_commands'] == 19 and sup.counts['steps'] == 0


def test_an_answer_after_reoffers_starts_the_run_and_the_duplicate_is_harmless():
    sup = started(startup_timeout=1.0)
    for i in range(1, 10):
        sup.on_tick(T0 + i * 0.1)                     # three re-offers of sample 0
    answer(sup, 1.0, T0 + 0.95)
    assert sup.on_command(0, 1.0, T0 + 0.96) == []    # the answer to a re-offer
    assert sup.stepper.k == 1 and not sup.aborted
    assert sup.counts['duplicate_commands'] == 1 and sup.counts['stale_commands'] == 0
    for _ in range(5):
        answer(sup, 1.0, T0 + 0.97)
    # Answers to the other re-offers, steps later: harmless too, but no more than offered.
    for _ in range(3):
        sup.on_command(0, 1.0, T0 + 0.98)
    assert sup.counts['duplicate_commands'] == 3 and sup.counts['stale_commands'] == 1
    # From now on the command timeout runs from the last sample sent; no more re-offers.
    assert sup.on_tick(T0 + 1.4) == []
    assert kinds(sup.on_tick(T0 + 1.5)) == ['controller_timeout'] and not sup.done


@pytest.mark.faults
def test_extra_publishers_on_the_inputs_are_reported_once_per_topic_and_counted():
    sup = started()
    assert sup.on_publishers(1, 1) == []
    out = sup.on_publishers(2, 1)
    assert kinds(out) == ['extra_publishers']
    assert out[0].details['topic'] == '/suspension/force' and out[0].details['publishers'] == 2
    assert sup.on_publishers(3, 1) == []
    assert kinds(sup.on_publishers(1, 2)) == ['extra_publishers']
    assert sup.counts['command_publishers'] == 3 and sup.counts['road_publishers'] == 2


# -- lockstep stepping and the command watchdog --------------------------------------------
def test_each_command_integrates_its_step_like_the_stepper_alone():
    sup = started(duration=0.02, clock_every=5)
    reference = PlantStepper(PARAMS, PARAMS.mass_schedule(), 0.02)
    reference.add_road(*chunk(20))
    clocks = []
    for k in range(20):
        out = answer(sup, 100.0 * math.sin(k), T0 + 0.001 * k)
        force = reference.advance(100.0 * math.sin(k)).applied
        assert applied(out) == [force] and out[1].ns == k * reference.step_ns
        (sample,) = samples(out)
        assert sample.ns == reference.time_ns() and sample.sample == reference.sample()
        clocks.append(sample.clock)
    assert clocks == [(k + 1) % 5 == 0 for k in range(20)]
    assert kinds(out) == ['finished'] and sup.done and sup.counts['steps'] == 20
    assert {'steps', 'loop_seconds', 'stale_commands'} <= set(out[-1].details)
    assert sup.on_tick(T0 + 1.0) == [] and answer(sup, 0.0, T0 + 1.0) == []


def test_stale_and_off_step_commands_are_counted_and_ignored():
    sup = started()
    answer(sup, 1.0, T0)
    answer(sup, 1.0, T0)
    for stamp in (0, sup.stepper.step_ns, 5 * sup.stepper.step_ns, sup.stepper.step_ns + 1,
                  -sup.stepper.step_ns):
        assert sup.on_command(stamp, 2.0, T0 + 0.01) == []
    assert sup.stepper.k == 2
    counts = sup.counts
    assert (counts['stale_commands'], counts['duplicate_commands'],
            counts['foreign_commands']) == (1, 1, 3)


def test_watchdog_goes_passive_after_the_command_timeout_and_recovers():
    sup = started(command_timeout=0.3)
    answer(sup, 5.0, T0)
    assert sup.on_tick(T0 + 0.29) == []
    out = sup.on_tick(T0 + 0.31)
    assert kinds(out) == ['controller_timeout'] and sup.failsafe
    assert out[0].details == {'reason': 'no command for 0.3 s', 'action': 'passive force'}
    assert applied(sup.on_tick(T0 + 0.32)) == [PASSIVE_FORCE] * FAILSAFE_BATCH
    # A late answer to a recent sample shows the controller is back; the next one counts.
    out = sup.on_command(sup.stepper.time_ns(sup.stepper.k - 10), 7.0, T0 + 0.33)
    assert kinds(out) == ['controller_recovered'] and not sup.failsafe
    assert applied(answer(sup, 7.0, T0 + 0.34)) == [7.0]
    assert sup.counts['timeouts'] == 1 and sup.counts['passive_steps'] == FAILSAFE_BATCH


def test_an_answer_to_an_old_sample_does_not_end_the_failsafe():
    sup = started(command_timeout=0.3)
    answer(sup, 5.0, T0)
    for i in range(6):                                # timeout, then 5 passive batches
        sup.on_tick(T0 + 0.31 + i * 0.01)
    assert sup.stepper.k - RECOVERY_WINDOW > 0
    out = sup.on_command(0, 5.0, T0 + 0.4)
    assert kinds(out) == [] and sup.failsafe and sup.counts['stale_commands'] == 1


def test_non_finite_commands_are_rejected_and_absurd_ones_saturated():
    sup = started()
    limit = PARAMS.actuator_force_limit
    out = []
    for force in (math.nan, math.inf, 1e12, -math.inf, 20.0):
        out += answer(sup, force, T0)
    assert applied(out) == [PASSIVE_FORCE, PASSIVE_FORCE, limit, PASSIVE_FORCE, 20.0]
    assert kinds(out) == ['command_rejected', 'actuator_saturated']  # only the first of each
    assert out[2].details['count'] == 1 and math.isnan(out[2].details['commanded'])
    assert sup.counts['rejected'] == 3 and sup.counts['saturated'] == 1


# -- road hold -----------------------------------------------------------------------------
def test_road_hold_after_the_road_timeout_then_recovery():
    sup = started(road_steps=3, road_timeout=0.5, command_timeout=5.0)
    for k in range(3):
        answer(sup, 0.0, T0 + 0.001 * k)
    assert answer(sup, 0.0, T0 + 0.01) == [] and sup.stepper.k == 3      # waits for road
    assert sup.on_tick(T0 + 0.5) == []
    out = sup.on_tick(T0 + 0.52)
    assert kinds(out) == ['road_timeout'] and sup.stepper.k == 4
    held = samples(out)[0].sample
    last = 1e-4 * step_grid(3, PARAMS.substeps)[0]
    assert held.road_height == pytest.approx(last) and held.road_velocity == 0.0
    out = answer(sup, 0.0, T0 + 0.53)                 # still lost: held at once
    assert kinds(out) == [] and sup.stepper.k == 5 and sup.counts['road_held_steps'] == 2
    assert samples(out)[0].sample.road_height == held.road_height
    road(sup, 10, first_step=5, now=T0 + 0.54)
    out = answer(sup, 0.0, T0 + 0.55)
    assert kinds(out) == ['road_recovered'] and sup.counts['road_held_steps'] == 2


# -- real time -----------------------------------------------------------------------------
def test_realtime_steps_follow_the_wall_clock_and_count_missed_steps():
    sup = started(mode='realtime')
    sup.on_command(0, 30.0, T0)
    forces = []
    for ms in (1, 2, 5, 5.0004, 6):
        forces += applied(sup.on_tick(T0 + ms * 1e-3))
    assert forces == [30.0] * 6 and sup.stepper.k == 6
    # The tick at 5 ms does steps 2, 3, 4 (due at 3, 4, 5 ms): step 2 is more than one
    # period late, the plant's own miss; step 3 exactly one period late is not.
    assert sup.counts['late'] == 1 and sup.counts['missed'] == 1
    assert list(sup.stats.jitter) == pytest.approx([0.0, 2e-3, -0.9996e-3, -0.0004e-3], abs=1e-9)
    assert list(sup.stats.lateness) == pytest.approx([0.0, 0.0, 2e-3, 1e-3, 0.0, 0.0], abs=1e-9)


def test_realtime_command_timeout_holds_the_passive_force_until_a_command():
    sup = started(mode='realtime', command_timeout=0.0105)
    sup.on_command(0, 30.0, T0)
    out = []
    for k in range(1, 21):
        out += sup.on_tick(T0 + k * 1e-3)
    # Silent after sample 0: its deadlines missed first (the command held), then passive.
    assert kinds(out) == ['controller_deadline_miss', 'controller_timeout']
    assert applied(out) == [30.0] * 10 + [PASSIVE_FORCE] * 10
    assert sup.counts['controller_misses'] == 9 and sup.counts['passive_steps'] == 10
    out = sup.on_command(sup.stepper.time_ns(), 40.0, T0 + 0.0205)
    assert kinds(out) == ['controller_recovered']
    assert applied(sup.on_tick(T0 + 0.021)) == [40.0]
    # A command for a sample not yet published is not taken.
    sup.on_command(sup.stepper.time_ns(sup.stepper.k + 1), 50.0, T0 + 0.0215)
    assert applied(sup.on_tick(T0 + 0.022)) == [40.0]


def test_realtime_stats_are_reported_every_STATS_EVERY_steps_and_at_the_end():
    duration = 1.5 * STATS_EVERY * STEP
    sup = started(duration=duration, mode='realtime')
    events = []
    for k in range(sup.stepper.steps + 1):
        answer(sup, 0.0, T0 + k * STEP)
        events += [o for o in sup.on_tick(T0 + k * STEP) if isinstance(o, Event)]
    assert [e.kind for e in events] == ['realtime_stats', 'finished']
    stats, finished = events[0].details, events[1].details
    assert stats['steps'] == STATS_EVERY and float(stats['jitter_max_ms']) < 1e-6
    assert stats['first_answer_wait_s'] == finished['first_answer_wait_s'] == f'{0.0:.6f}'
    assert finished['steps'] == sup.stepper.steps and 'lateness_p99_ms' in finished
    assert float(finished['loop_seconds']) == pytest.approx(duration)


def test_realtime_clock_starts_at_the_first_answer_to_sample_0_re_offered_until_then():
    # A controller still in its real-time setup (gc freeze, memory lock) answers after the
    # command timeout: no step before its answer, sample 0 re-offered meanwhile, and the
    # step deadlines counted from the loop's deadline that took the answer.
    sup = started(duration=10 * STEP, mode='realtime', startup_timeout=2.0)
    wait = 2.4 * SupervisorSettings().command_timeout
    out, offered_at = [], [T0]
    for tick in range(1, int(wait / STEP) + 1):
        now = T0 + tick * STEP
        taken = sup.on_tick(now, now)
        offered_at += [now] * len(samples(taken))
        out += taken
    assert sup.stepper.k == 0 and applied(out) == [] and kinds(out) == []
    assert {s.ns for s in samples(out)} == {0} and len(offered_at) > 2
    gaps = [b - a for a, b in zip(offered_at, offered_at[1:])]
    assert all(RESEND_PERIOD < gap <= RESEND_PERIOD + STEP + 1e-9 for gap in gaps), gaps
    answered_at = T0 + wait + 0.5 * STEP
    sup.on_command(0, 30.0, answered_at)
    deadline = T0 + wait + STEP
    assert sup.on_tick(deadline + 1e-4, deadline) == []     # the clock starts: none due yet
    for k in range(sup.stepper.steps):
        out = sup.on_tick(deadline + (k + 1) * STEP, deadline + (k + 1) * STEP)
        answer(sup, 30.0, deadline + (k + 1.5) * STEP)
        assert applied(out) == [30.0] and sup.stepper.k == k + 1
        if k == 2:
            # The answers to the re-offers, once the clock runs: harmless, as many as made.
            for _ in range(len(gaps) + 1):
                sup.on_command(0, 30.0, deadline + (k + 1.6) * STEP)
            assert (sup.counts['duplicate_commands'], sup.counts['stale_commands']) == (
                len(gaps), 1)
    assert list(sup.stats.lateness) == pytest.approx([0.0] * sup.stepper.steps, abs=1e-9)
    assert sup.counts['passive_steps'] == sup.counts['timeouts'] == 0
    assert kinds(out) == ['finished']
    finished = out[-1].details
    assert finished['first_answer_wait_s'] == f'{answered_at - T0:.6f}'
    assert float(finished['loop_seconds']) == pytest.approx(sup.stepper.steps * STEP)


@pytest.mark.faults
def test_realtime_a_silent_controller_ends_the_run_as_in_lockstep():
    ends = {}
    for mode in ('lockstep', 'realtime'):
        sup = started(mode=mode, startup_timeout=1.0)
        out = []
        for i in range(1, 22):
            out += sup.on_tick(T0 + i * 0.05, T0 + i * 0.05)
        ends[mode] = ([(e.kind, e.level, e.details) for e in out if isinstance(e, Event)],
                      len(samples(out)), sup.aborted, sup.done, sup.stepper.k)
    assert ends['realtime'] == ends['lockstep']
    assert [kind for kind, *_ in ends['realtime'][0]] == ['controller_no_answer']
    assert ends['realtime'][2:] == (True, True, 0)


def test_realtime_without_a_controller_the_clock_starts_passive_at_the_startup_timeout():
    sup = supervisor(graph=Graph(controllers=0), startup_timeout=2.0, mode='realtime')
    road(sup, 1000)
    out = sup.on_tick(T0 + 2.1, T0 + 2.1)
    assert kinds(out) == ['startup_timeout', 'started', 'controller_timeout']
    assert applied(sup.on_tick(T0 + 2.1 + 3 * STEP)) == [PASSIVE_FORCE] * 3
    assert sup.counts['passive_steps'] == 3 and sup.first_answer_wait is None


def test_realtime_stats_percentiles_on_a_synthetic_clock():
    stats = RealtimeStats(1e-3)
    ticks = [(0.0, 0), (1e-3, 0), (2.4e-3, 1), (3e-3, 2), (4e-3, 3)]   # (time, steps done)
    assert [stats.steps_due(t, 0.0, done) for t, done in ticks] == [0, 1, 1, 1, 1]
    summary = stats.summary()                         # |jitter| 0, 0.4, 0.4, 0 ms
    assert summary['jitter_max_ms'] == '0.4000' and summary['jitter_p50_ms'] == '0.2000'
    assert 'lateness_p50_ms' not in summary           # no step recorded
    assert stats.summary(last=1)['jitter_max_ms'] == '0.0000'
    assert stats.late == stats.missed == 0
    assert stats.steps_due(7e-3, 0.0, 4) == 3         # two deadlines passed unserved
    assert stats.late == 1 and stats.missed == 0
    stats.step_done(7e-3, 0.0, 4)                     # due at 5 ms, done at 7 ms
    assert stats.missed == 1 and stats.summary()['lateness_max_ms'] == '2.0000'


def test_a_runs_whole_timing_is_counted_in_fixed_memory_within_half_a_microsecond():
    # An hour at 1 kHz must not keep 3.6 million floats: the whole run's percentiles come
    # from 1 us bins, within half a bin of numpy's on the values, the max exact; the
    # periodic reports read the last RECENT values, kept exactly.
    stats = RealtimeStats(1e-3)
    rng = np.random.default_rng(7)
    lateness = rng.exponential(40e-6, 20000)
    lateness[::997] = rng.uniform(1e-3, 5e-3, lateness[::997].size)   # a few missed steps
    for k, late in enumerate(lateness):
        stats.step_done((k + 1) * 1e-3 + late, 0.0, k)
    bins = len(stats.histograms['lateness'].counts)
    assert len(stats.lateness) == RECENT and list(stats.lateness) == pytest.approx(
        list(lateness[-RECENT:]), abs=1e-12)
    summary = stats.summary()
    for name, percent in (('p50', 50), ('p99', 99), ('p999', 99.9)):
        exact = np.percentile(lateness, percent) * 1e3
        assert abs(float(summary[f'lateness_{name}_ms']) - exact) <= 0.5e-3 + 1e-4, name
    assert summary['lateness_max_ms'] == f'{lateness.max() * 1e3:.4f}'
    assert stats.missed == int(np.sum(lateness > 1e-3))
    recent = stats.summary(last=RECENT)
    assert recent['lateness_p99_ms'] == f'{np.percentile(lateness[-RECENT:], 99) * 1e3:.4f}'
    for k in range(20000, 40000):
        stats.step_done((k + 1) * 1e-3, 0.0, k)
    assert len(stats.histograms['lateness'].counts) == bins and len(stats.lateness) == RECENT
    with pytest.raises(ValueError, match='last'):
        stats.summary(last=RECENT + 1)


def test_values_past_the_histograms_limit_stand_for_the_largest_seen():
    histogram = LatencyHistogram()
    for value in (1e-6, 2e-6, 0.5, 2.0):     # two past the 0.1 s limit
        histogram.add(-value)                # magnitudes are counted
    assert histogram.percentiles([0, 25, 100]) == pytest.approx([1e-6, 1.75e-6, 2.0])
    assert histogram.summary('x')['x_max_ms'] == '2000.0000'
    assert LatencyHistogram().summary('x') == {}


def test_a_step_found_overdue_by_several_ticks_is_missed_once_when_it_is_done():
    # Ticks at 1, 2, ... 5 ms find the same undone step 0 (its road has not come); once
    # the road is there, steps 0-4 are done at 6 ms, 5 to 1 ms late: four more than a
    # period late, each counted once however many ticks found it due.
    stats = RealtimeStats(1e-3)
    for tick in range(1, 6):
        stats.steps_due(tick * 1e-3, 0.0, 0)
    assert stats.late == 4 and stats.missed == 0
    assert stats.steps_due(6e-3, 0.0, 0) == 6
    for k in range(5):
        stats.step_done(6e-3, 0.0, k)
    assert stats.missed == 4
    assert stats.steps_due(7e-3, 0.0, 6) == 1 and stats.missed == 4


def test_answers_to_samples_stepped_passive_are_late_not_stale():
    # A controller stalled past the command timeout catches up: it answers every sample of
    # the passive batch. Its own late answers are counted apart from stale ones (which
    # tell of inputs from outside the run); the first recent one ends the failsafe.
    sup = started(command_timeout=0.3)
    answer(sup, 5.0, T0)
    sup.on_tick(T0 + 0.31)
    first = sup.stepper.k
    sup.on_tick(T0 + 0.32)
    assert sup.stepper.k == first + FAILSAFE_BATCH
    for k in range(first, sup.stepper.k):
        sup.on_command(sup.stepper.time_ns(k), 5.0, T0 + 0.33)
    counts = sup.counts
    assert not sup.failsafe
    assert (counts['late_commands'], counts['stale_commands']) == (FAILSAFE_BATCH - 1, 0)
    # An answer to a sample stepped with the controller's own force is still stale.
    sup.on_command(0, 5.0, T0 + 0.34)
    assert (sup.counts['late_commands'], sup.counts['stale_commands']) == (
        FAILSAFE_BATCH - 1, 1)
