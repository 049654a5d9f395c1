"""
The real-time loop on absolute deadlines: the hold of a late command, whose miss it is.

No timing is asserted. The supervisor gets its wall clock from the test (synthetic), the
deadline loop a synthetic clock and sleep; the one run of a real plant node takes none of
the real-time measures (they would change the test's own process) and checks only what
happened, not how fast.
"""

import threading

import pytest
from rclpy.parameter import Parameter
from ros_harness import private_context, spin_until, Tap
from suspension_control.nodes.controller import ControllerNode
from suspension_msgs_py.ros.deadline import DeadlineLoop, Inbox, Slot, spinning
from suspension_msgs_py.ros.realtime import RealtimeSettings
from suspension_sim.app.graph import node_parameters, plan_graph
from suspension_sim.app.placement import LOOP_PRIORITY, realtime_parameters
from suspension_sim.nodes.plant import PlantNode
from suspension_sim.nodes.road import RoadNode
from suspension_sim.params import load_plant
from suspension_sim.stepper import PlantStepper
from suspension_sim.supervisor import (Applied, CONTROLLER_BUDGET, Event, PlantSupervisor,
                                       SupervisorSettings)

STEP = load_plant().step
T0 = 500.0      # s: the synthetic wall clock at the plant's creation and start


def started(steps=20):
    """Return a real-time supervisor past its start at T0, with the road of the whole run."""
    params = load_plant()
    stepper = PlantStepper(params, params.mass_schedule(), steps * STEP)
    sup = PlantSupervisor(stepper, SupervisorSettings(mode='realtime'), lambda: (1, 1), T0)
    first = 0
    count = 2 * params.substeps * steps + 1
    sup.on_road(first, [1e-4 * i for i in range(count)], [0.0] * count, T0)
    assert [o.kind for o in sup.on_tick(T0, deadline=T0) if isinstance(o, Event)] == [
        'started']
    return sup


def tick(sup, ms):
    """Tick at T0 + ms (on a deadline when ms is whole); return the forces and events."""
    out = sup.on_tick(T0 + ms * 1e-3)
    return ([o.force for o in out if isinstance(o, Applied)],
            [o for o in out if isinstance(o, Event)])


def answer(sup, k, force, ms):
    sup.on_command(sup.stepper.time_ns(k), force, T0 + ms * 1e-3)


def test_a_late_command_is_held_and_counted_as_the_controllers_deadline_miss():
    sup = started()
    applied, misses = [], []
    for k in range(8):
        # Each sample's answer comes 0.3 ms after it went out, but sample 3's comes only
        # after step 3's deadline (4 ms), at 4.6 ms.
        if k != 3:
            answer(sup, k, 100.0 + k, k + 0.3)
        if k == 4:
            answer(sup, 3, 103.0, 4.6)
        forces, events = tick(sup, k + 1)
        applied += forces
        misses += [e for e in events if e.kind == 'controller_deadline_miss']
    # Step 3 went on with the command of sample 2 (zero-order hold); the plant never waited.
    assert applied == [100.0, 101.0, 102.0, 102.0, 104.0, 105.0, 106.0, 107.0]
    assert sup.counts['controller_misses'] == 1 and sup.counts['plant_held_commands'] == 0
    assert sup.counts['missed'] == 0 and sup.counts['steps'] == 8
    # And recorded: an event at step 3 saying what was held, from which sample.
    miss, = misses
    assert miss.ns == sup.stepper.time_ns(3) and miss.details['step'] == 3
    assert miss.details['held_from_ns'] == sup.stepper.time_ns(2)
    assert miss.details['held_force'] == 102.0 and miss.details['misses'] == 1


def test_the_plants_own_misses_and_the_controllers_are_counted_apart():
    sup = started(steps=12)
    answer(sup, 0, 10.0, 0.2)
    tick(sup, 1)
    answer(sup, 1, 11.0, 1.2)
    # The plant wakes 2.2 ms late: steps 1, 2, 3 in one burst. Samples 2 and 3 go out in
    # that burst: the controller had no time for them, so their holds are the plant's.
    forces, _ = tick(sup, 4.2)
    assert forces == [11.0, 11.0, 11.0]
    assert sup.counts['late'] == 1 and sup.counts['missed'] == 2   # steps 1, 2: > 1 ms late
    assert sup.counts['controller_misses'] == 0 and sup.counts['plant_held_commands'] == 2
    # On time again, the controller does not answer sample 4 (out at 4.2 ms) by step 4's
    # deadline at 5 ms: that miss is its own.
    answer(sup, 3, 13.0, 4.4)
    forces, events = tick(sup, 5)
    assert forces == [13.0] and sup.counts['controller_misses'] == 1
    assert [e.kind for e in events] == ['controller_deadline_miss']
    for k in range(5, 12):
        answer(sup, k, 20.0, k + 0.1)
        tick(sup, k + 1)
    finished = sup.counts
    assert sup.done and finished['steps'] == 12 and finished['missed'] == 2
    assert finished['controller_misses'] == 1 and finished['plant_held_commands'] == 2
    assert CONTROLLER_BUDGET * STEP < 0.8e-3    # step 4's wait of 0.8 ms was the controller's


def test_no_controller_miss_before_its_first_answer_nor_in_lockstep_counts():
    sup = started()
    for ms in range(1, 4):
        tick(sup, ms)
    assert sup.counts['controller_misses'] == 0
    params = load_plant()
    lockstep = PlantSupervisor(PlantStepper(params, params.mass_schedule(), 0.01),
                               SupervisorSettings(), lambda: (1, 1), T0)
    # Lockstep's counts (and so its 'finished' event) are what they were.
    assert 'controller_misses' not in lockstep.counts


class FakeClock:
    """A monotonic ns clock that moves only when the loop sleeps (and by a set lateness)."""

    def __init__(self, late_ns):
        self.now = 10_000_000_000
        self.late_ns = late_ns       # wake-up n -> how late (ns)
        self.asked = []

    def sleep(self, deadline_ns):
        self.asked.append(deadline_ns)
        self.now = max(self.now, deadline_ns) + self.late_ns.get(len(self.asked), 0)

    def __call__(self):
        return self.now


def test_the_loop_sleeps_to_absolute_deadlines_and_a_late_wake_delays_none_after_it():
    clock = FakeClock({3: 2_500_000})          # the third wake is 2.5 periods late
    start = clock.now
    calls = []

    def body(deadline, now, passed):
        calls.append((deadline - start, now - deadline, passed))
        return len(calls) < 6

    DeadlineLoop(1e-3, body, sleep=clock.sleep, clock=clock).run_deadlines()
    ms = 1_000_000
    # Deadlines are start + n ms whatever the wake-ups did; after the late wake at 3 ms
    # (deadlines 3, 4, 5 ms passed) the loop sleeps to 6 ms, not to 3 + 2.5 + 1 ms.
    assert [d for d, _, _ in calls] == [1 * ms, 2 * ms, 3 * ms, 6 * ms, 7 * ms, 8 * ms]
    assert [p for _, _, p in calls] == [1, 1, 3, 1, 1, 1]
    assert calls[2][1] == 2_500_000
    assert clock.asked == [start + n * ms for n in (1, 2, 3, 6, 7, 8)]


def test_an_error_in_the_loop_ends_its_thread_and_is_kept_for_the_node_to_report():
    clock = FakeClock({})

    def body(deadline, now, passed):
        raise ZeroDivisionError('in the body')

    loop = DeadlineLoop(1e-3, body, sleep=clock.sleep, clock=clock)
    assert loop.start() == []       # the fake sleep has no outcome to report
    loop.stop()
    assert not loop.running and isinstance(loop.error, ZeroDivisionError)


def test_the_spin_sleeps_to_its_window_then_polls_the_clock_to_the_deadline():
    looks = []
    now = [0]

    def clock():
        now[0] += 10_000            # each look at the clock takes 10 us
        looks.append(now[0])
        return now[0]

    slept = []

    def sleep(deadline_ns):
        slept.append(deadline_ns)
        now[0] = deadline_ns

    wait = spinning(200_000, sleep=sleep, clock=clock)
    wait(1_000_000)
    assert slept == [800_000] and looks[-1] >= 1_000_000 > looks[-2]


def test_the_hand_offs_give_whole_values_and_every_inbox_item_in_order():
    slot, inbox = Slot(), Inbox()
    seen = []

    def writer():
        for i in range(20000):
            slot.put((i, float(i), i * 1e-3))
            inbox.put(seen.append, i)

    thread = threading.Thread(target=writer)
    thread.start()
    while thread.is_alive():
        value = slot.value
        if value is not None:
            assert value == (value[0], float(value[0]), value[0] * 1e-3)
        for call, *args in inbox.drain():
            call(*args)
    thread.join()
    for call, *args in inbox.drain():
        call(*args)
    assert seen == list(range(20000)) and slot.value[0] == 19999


def test_placement_puts_the_loop_on_one_core_and_the_recorder_and_road_off_it():
    separate = realtime_parameters(composed=False, cpus=[0, 1])
    assert separate['plant'] == {'realtime.enabled': True, 'realtime.priority': LOOP_PRIORITY,
                                 'realtime.cpu': 1}
    for node in ('recorder', 'road'):
        assert separate[node]['realtime.avoid_cpu'] == 1
        assert separate[node]['realtime.priority'] == 0
        RealtimeSettings(**{k.split('.')[1]: v for k, v in separate[node].items()})
    assert separate['road']['realtime.batch'] and not separate['recorder']['realtime.batch']
    assert separate['controller']['realtime.priority'] == LOOP_PRIORITY - 1
    composed = realtime_parameters(composed=True, cpus=[0, 1])
    assert composed['road'] == composed['controller'] == {'realtime.enabled': False}
    alone = realtime_parameters(composed=False, cpus=[0])
    assert alone['plant']['realtime.cpu'] == -1 and alone['road']['realtime.avoid_cpu'] == -1


def test_the_graph_places_only_real_time_runs(tmp_path):
    realtime = plan_graph('bump', 'passive', mode='realtime', bag=str(tmp_path / 'a'))
    params = node_parameters(realtime, 'bump')
    assert params['recorder']['realtime.avoid_cpu'] == params['road']['realtime.avoid_cpu']
    assert params['road']['realtime.batch'] and params['plant']['realtime.cpu'] >= -1
    lockstep = node_parameters(plan_graph('bump', 'passive', bag=str(tmp_path / 'b')), 'bump')
    assert lockstep['controller'] == {'controller': 'passive', 'realtime.enabled': False}
    assert not any(k.startswith('realtime.') for node in ('plant', 'road', 'recorder')
                   for k in lockstep[node])


@pytest.mark.parametrize('fields, message', [
    ({'batch': True, 'priority': 10}, 'realtime.batch: only with realtime.priority 0'),
    ({'avoid_cpu': 1, 'cpu': 0}, 'realtime.avoid_cpu: only with realtime.cpu -1'),
    ({'avoid_cpu': -3}, 'realtime.avoid_cpu: must be a CPU number or -1'),
])
def test_placement_settings_that_contradict_are_refused_by_name(fields, message):
    with pytest.raises(ValueError, match=message):
        RealtimeSettings(**fields)


@pytest.mark.ros
def test_a_real_time_plant_node_steps_in_its_own_thread_from_the_hand_offs():
    with private_context() as (context, executor):
        road = RoadNode(context=context, parameter_overrides=[
            Parameter('duration', value=0.3)])
        plant = PlantNode(context=context, parameter_overrides=[
            Parameter('mode', value='realtime'), Parameter('duration', value=0.3),
            Parameter('wait_for_subscribers', value=2),
            # The test's own process keeps its scheduler, memory and collector.
            Parameter('realtime.enabled', value=False)])
        law = ControllerNode(context=context, parameter_overrides=[
            Parameter('controller', value='tdc')])
        tap = Tap(context)
        for node in (road, plant, law, tap.node):
            executor.add_node(node)
        assert spin_until(executor, lambda: plant.done, 60), plant.counts
        assert spin_until(executor, lambda: 'finished' in tap.kinds(), 10)
        loop = plant.loop
        for node in (road, plant, law, tap.node):
            node.destroy_node()
    assert loop is not None and not loop.running and loop.error is None
    finished = next(e for e in tap.events if e['kind'] == 'finished')
    assert int(finished['steps']) == 300
    # Both kinds of miss are reported, each on its own (their values depend on the machine).
    for key in ('missed', 'late', 'controller_misses', 'plant_held_commands'):
        assert int(finished[key]) >= 0
    assert int(finished['timeouts']) == 0
    setup = next(e for e in tap.events if e['node'] == 'plant' and e['kind'] == 'realtime_setup')
    assert setup['clock'].startswith(('applied: clock_nanosleep', 'refused:'))
    assert setup['loop_priority'].startswith('off') and setup['gil'].startswith('off')
    # The controller's forces reached the integrator through the slot.
    assert any(m.wrench.force.z != 0.0 for m in tap.applied)
