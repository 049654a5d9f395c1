"""The graph supervisor decodes the states in batches: the record is the one ``simulate`` gives."""

import dataclasses

from numpy.testing import assert_allclose, assert_array_equal
import pytest
from suspension_sim.app import monitor
from suspension_sim.app.graph import run_graph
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
