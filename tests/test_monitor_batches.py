"""The graph supervisor decodes the states in batches: the record is the one ``simulate`` gives."""

import dataclasses
from types import SimpleNamespace

from numpy.testing import assert_allclose, assert_array_equal
import pytest
from suspension_msgs_py.ros import convert
from suspension_sim.app import monitor
from suspension_sim.app.graph import run_graph
from suspension_sim.evaluation.scores import score_result
from suspension_sim.evaluation.simulate import run
from suspension_sim.scenario import load_scenario

pytestmark = pytest.mark.e2e


def test_states_decoded_in_batches_equal_simulate_bit_for_bit(monkeypatch):
    # Batches of 64 of 1001 states: 15 decoded during the run, the rest at the end.
    monkeypatch.setattr(monitor, 'DECODE_BATCH', 64)
    result = run_graph('bump', 'tdannc', duration=1.0, timeout=120, progress=False)
    assert result.ok, result.report()
    scenario = dataclasses.replace(load_scenario('bump'), duration=1.0, score_end=1.0)
    reference = run(scenario, 'tdannc')
    assert result.record.samples == reference.samples == 1001
    # Stamps are integer ns (the graph's t is ns / 1e9, simulate's k * dt).
    assert_allclose(result.record.t, reference.t, rtol=0, atol=1e-12)
    for name in ('body_acceleration', 'deflection', 'tire_load', 'applied_force'):
        assert_array_equal(result.record[name], reference[name], err_msg=name)


def test_states_folded_as_they_arrive_give_the_scores_of_simulate(monkeypatch):
    # No per-step history: the batches are folded into the scores and the coverage.
    monkeypatch.setattr(monitor, 'DECODE_BATCH', 64)
    result = run_graph('bump', 'tdannc', duration=1.0, timeout=120, progress=False,
                       keep_states=False)
    assert result.ok, result.report()
    assert result.record.samples == 0 and result.record.meta['samples'] == 1001
    assert result.report()['steps'] == 1000
    covered = result.record.meta['coverage']
    assert covered.complete and covered.present == 1001
    scenario = dataclasses.replace(load_scenario('bump'), duration=1.0, score_end=1.0)
    reference = score_result(run(scenario, 'tdannc'))
    assert list(result.record.scores) == list(reference)
    for name, value in reference.items():
        assert_allclose(result.record.scores[name], value, rtol=1e-12, atol=0, err_msg=name)


def test_the_monitor_keeps_the_latest_periodic_event_of_each_node_in_the_place_of_its_first():
    # An hour in real time sends 3600 realtime_stats: the monitor's memory must not grow
    # with them (the bag keeps every one); every other event is kept.
    held = SimpleNamespace(events=[], _periodic={})
    sent = [('plant', 'started'), ('plant', 'realtime_stats'), ('controller', 'realtime_stats'),
            ('plant', 'controller_deadline_miss'), ('plant', 'realtime_stats'),
            ('plant', 'controller_deadline_miss'), ('plant', 'realtime_stats'),
            ('plant', 'finished')]
    for k, (node, kind) in enumerate(sent):
        monitor.Monitor._on_event(held, convert.event_msg(k * 1_000_000_000, node, kind,
                                                          details={'steps': k}))
    assert [(e['node'], e['kind'], e['steps']) for e in held.events] == [
        ('plant', 'started', '0'), ('plant', 'realtime_stats', '6'),
        ('controller', 'realtime_stats', '2'), ('plant', 'controller_deadline_miss', '3'),
        ('plant', 'controller_deadline_miss', '5'), ('plant', 'finished', '7')]
