"""The supervisor ends a real-time run whose states stopped coming, rather than wait hours."""

from suspension_sim.app.graph import STALL_LIMIT, StallWatch


def test_a_real_time_run_is_stalled_only_after_its_states_stop_for_the_limit():
    watch = StallWatch(STALL_LIMIT)
    # Before the first state (the nodes still starting) silence is no stall.
    assert not watch.stalled(0, 100.0)
    assert not watch.stalled(0, 100.0 + 10 * STALL_LIMIT)
    assert not watch.stalled(1, 200.0)
    assert not watch.stalled(50, 200.5)
    assert not watch.stalled(50, 200.5 + STALL_LIMIT)           # at the limit: not yet
    assert watch.stalled(50, 200.6 + STALL_LIMIT)
    assert not watch.stalled(51, 300.0)                         # a new state: it goes on


def test_lockstep_never_calls_a_stall_its_plant_waits_with_its_own_time_outs():
    watch = StallWatch(None)
    assert not watch.stalled(10, 0.0)
    assert not watch.stalled(10, 1e6)
