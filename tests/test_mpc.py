"""The MPC law: the force limit (a failing solver too), the travel limit, warm start, rate."""

from dataclasses import replace

import numpy as np
import pytest
from suspension_control.base import GainError, PlantContext
from suspension_control.linear_design import LinearQuarterCar
from suspension_control.lqr import weights_of
from suspension_control.measurement import Measurement
from suspension_control.mpc import MPCController
from suspension_control.mpc_design import discrete_lqr, SOLVER_TOLERANCE, UNCONSTRAINED
from suspension_control.registry import (create_controller, create_controller_batch,
                                         load_gains)
from suspension_sim.evaluation.batch import Member, run_batch
from suspension_sim.evaluation.scores import score_result
from suspension_sim.evaluation.simulate import run
from suspension_sim.params import load_plant
from suspension_sim.scenario import load_scenario

PLANT = load_plant()
CONTEXT = PlantContext.of(PLANT)
DT = PLANT.step


def gains(**changes):
    values = load_gains('mpc')
    for key in changes:
        assert key in values, f'{key} is not a gain of mpc'
    return dict(values, **changes)


def state_of(m):
    return np.array([m.deflection, m.body_velocity, m.wheel_position - m.road_height,
                     m.wheel_velocity])


def fallback_force(law_gains, context, m):
    """Return the clipped discrete LQR law of ``law_gains`` at ``m``: the failure's force."""
    _, gain = discrete_lqr(LinearQuarterCar.of_context(context), weights_of(law_gains),
                           1.0 / law_gains['rate'])
    return float(np.clip(-(gain @ state_of(m))[0], -context.force_limit,
                         context.force_limit))


#: A body moving up at 0.5 m/s with 2 cm of extension: a large downward force.
MOVING = Measurement(deflection=0.02, body_velocity=0.5, wheel_position=0.004,
                     road_height=0.001, wheel_velocity=-0.3)
#: The same at 4.5 cm of extension: the unconstrained optimum would take the travel past
#: plant.yaml's 5 cm within the horizon, so OSQP must solve.
NEAR_LIMIT = replace(MOVING, deflection=0.045)


def test_the_command_never_exceeds_a_weak_actuators_limit_and_reaches_it():
    free = run('bump', 'mpc')
    limit = 0.3 * float(np.max(np.abs(free['command'])))   # well inside what it asks for
    weak = replace(PLANT, actuator_force_limit=limit)
    result = run('bump', 'mpc', plant=weak, record_diagnostics=True)
    command = np.abs(result['command'])
    assert command.max() <= limit
    assert command.max() == pytest.approx(limit, rel=1e-12)   # the limit is active
    assert result.diagnostics[-1]['solver_failures'] == 0


def test_a_failing_solver_falls_back_to_the_clipped_lqr_law_within_the_limit():
    # One OSQP iteration never meets the tolerance: every solve that needs OSQP (where the
    # unconstrained optimum breaks the 200 N limit) fails.
    weak = replace(PLANT, actuator_force_limit=200.0)
    result = run('bump', 'mpc', gains(max_iterations=1), plant=weak, record_diagnostics=True)
    last = result.diagnostics[-1]
    assert last['solver_failures'] == last['solves'] - last['unconstrained_solves'] > 0
    command = np.abs(result['command'])
    assert command.max() <= 200.0
    assert command.max() == pytest.approx(200.0, rel=1e-12)
    assert result.counts['controller_faults'] == 0
    # At one solve: exactly the clipped discrete LQR law, and a fresh law agrees.
    law = create_controller('mpc', gains(max_iterations=1), CONTEXT)
    law.update(0.0, DT, NEAR_LIMIT)    # its output is the force acting before (bumpless)
    assert law.diagnostics()['law_force'] == fallback_force(law.gains, CONTEXT, NEAR_LIMIT)
    assert abs(law.diagnostics()['law_force']) < CONTEXT.force_limit    # not the clip
    assert law.diagnostics()['solver_failures'] == 1.0


@pytest.mark.parametrize('outcome', ['raises', np.nan, np.inf])
def test_any_solver_failure_gives_the_fallback(monkeypatch, outcome):
    law = create_controller('mpc', gains(), CONTEXT)
    member = law._members[0]

    def broken(x0, preview=None):
        if outcome == 'raises':
            raise RuntimeError('OSQP: maximum iterations reached')
        return np.full(law.gains['horizon'], outcome)

    monkeypatch.setattr(member.problem, 'solve', broken)
    law.update(0.0, DT, MOVING)
    force = law.diagnostics()['law_force']
    assert force == fallback_force(law.gains, CONTEXT, MOVING)
    assert abs(force) <= CONTEXT.force_limit
    assert law.diagnostics()['solver_failures'] == 1.0


def test_the_bumpless_transfer_never_takes_the_command_beyond_the_limit():
    # Activated at +limit while the state asks for -limit, then +limit: the base class's
    # fade (previous force minus the first output, fading over 50 ms) would add to it.
    limit = CONTEXT.force_limit
    down = replace(MOVING, body_velocity=5.0)
    up = replace(MOVING, deflection=-0.02, body_velocity=-5.0)
    law = create_controller('mpc', gains(rate=1000.0), CONTEXT, previous_force=limit)
    assert law.update(0.0, DT, down) == limit                # the fade starts at +limit
    assert law.diagnostics()['law_force'] == -limit
    assert law.update(DT, DT, up) == limit                   # clipped, not 2 limit
    assert law.diagnostics()['law_force'] == limit


def test_the_travel_limit_holds_on_the_bump_where_passive_breaks_it():
    passive = score_result(run('bump', 'passive'))['defl_max']
    limit = 0.7 * passive
    tight = replace(PLANT, travel_limit=limit)
    unconstrained = score_result(run('bump', 'mpc'))['defl_max']   # plant.yaml's 5 cm
    result = run('bump', 'mpc', plant=tight, record_diagnostics=True)
    kept = score_result(result)['defl_max']
    assert passive > limit and unconstrained > 1.2 * limit      # the constraint had to act
    # The QP's model is linear: the plant's cubic spring, friction and asymmetric damper
    # move the travel by up to 0.5 % of the limit (measured: 0.25 % at this limit).
    assert kept <= 1.01 * limit
    assert result.diagnostics[-1]['solver_failures'] == 0
    assert result.counts['saturated_steps'] == 0               # feasible: the force suffices


def test_warm_start_is_used_and_restart_forgets_it():
    law = create_controller('mpc', gains(rate=1000.0), CONTEXT)
    law.update(0.0, DT, NEAR_LIMIT)
    cold = law.diagnostics()['solver_iterations']
    law.update(DT, DT, NEAR_LIMIT)       # the same state: the last solution is the answer
    warm = law.diagnostics()['solver_iterations']
    assert law.diagnostics()['unconstrained_solves'] == 0
    assert warm < cold
    law.activate(0.0)                # a reset: a cold start again
    law.update(2 * DT, DT, NEAR_LIMIT)
    assert law.diagnostics()['solver_iterations'] == cold


def test_an_unconstrained_optimum_is_osqps_solution_without_calling_it(monkeypatch):
    law = create_controller('mpc', gains(rate=1000.0), CONTEXT)
    problem = law._members[0].problem
    state = state_of(MOVING)
    free = problem.solve(state)
    assert problem.last_status == UNCONSTRAINED and problem.last_iterations == 0
    assert np.all(np.abs(free) < CONTEXT.force_limit)
    # The same problem with the check disabled: OSQP, to its tolerance (forces in kN).
    monkeypatch.setattr(problem, '_free_limits', np.full(problem._free_limits.shape, -1.0))
    problem.restart()
    solved = problem.solve(state)
    assert problem.last_status == 'solved' and problem.last_iterations > 0
    np.testing.assert_allclose(free, solved, rtol=0.0, atol=10 * SOLVER_TOLERANCE * 1000.0)


def test_the_law_solves_every_nth_update_and_holds_the_force():
    from suspension_control.estimators import loop_settings

    result = run('bump', 'mpc', record_diagnostics=True)
    every = round(1.0 / (load_gains('mpc')['rate'] * DT))
    command = result['command'][:-1]
    blocks = command[:len(command) // every * every].reshape(-1, every)
    assert every > 1 and np.all(blocks == blocks[:, :1])
    assert result.diagnostics[-1]['solves'] == -(-len(result.diagnostics) // every)
    # The same MPC rate in a loop at that rate: the same solves at the same instants.
    slow = run('bump', 'mpc', loop=loop_settings(divider=every))
    np.testing.assert_array_equal(slow['command'], result['command'])


def test_a_rate_that_divides_neither_plant_nor_loop_is_refused():
    with pytest.raises(GainError, match='rate: 300 Hz must divide the plant rate 1000 Hz'):
        create_controller('mpc', gains(rate=300.0), CONTEXT)
    law = create_controller('mpc', gains(rate=500.0), CONTEXT)
    with pytest.raises(GainError, match='must divide the loop rate 200 Hz'):
        law.update(0.0, 0.005, MOVING)


def test_an_unstable_unconstrained_closed_loop_is_refused(monkeypatch):
    # The discrete LQR of any admissible weights is stable over the mass range (searched:
    # none refused); the check is shown on the Riccati gain negated and tripled.
    import suspension_control.mpc as mpc

    design = mpc.discrete_lqr
    monkeypatch.setattr(mpc, 'discrete_lqr', lambda *args: (None, -3.0 * design(*args)[1]))
    with pytest.raises(GainError, match='unstable at the sprung mass 94.38 kg'):
        create_controller('mpc', gains(), CONTEXT)


def test_a_batch_runs_its_members_in_a_loop_each_its_own_qp():
    assert MPCController.VECTORISED is False and create_controller('lqr', load_gains('lqr')
                                                                   ).VECTORISED is True
    heavy = replace(CONTEXT, mass_nominal=CONTEXT.mass_max, travel_limit=0.01)
    members = [gains(), gains(), gains(weight_travel=1.0e6)]
    contexts = [CONTEXT, heavy, CONTEXT]
    batch = create_controller_batch('mpc', members, contexts)
    assert len({id(m.problem) for m in batch._members}) == 3
    singles = [create_controller('mpc', g, c) for g, c in zip(members, contexts)]
    rng = np.random.default_rng(5)
    for k in range(12):
        values = {name: rng.normal(0.0, 0.02, 3) for name in (
            'deflection', 'body_velocity', 'wheel_position', 'road_height', 'wheel_velocity')}
        forces = batch.update(k * DT, DT, Measurement(**values))
        for i, single in enumerate(singles):
            one = Measurement(**{name: float(v[i]) for name, v in values.items()})
            assert forces[i] == single.update(k * DT, DT, one)
    assert len(set(forces)) == 3


def test_the_batch_says_its_members_ran_in_a_loop():
    bump = replace(load_scenario('bump'), duration=0.1, score_end=0.1)
    looped = run_batch(bump, 'mpc', [Member(), Member(mass='heavy')])
    assert looped.vectorised is False
    assert run_batch(bump, 'lqr', [Member()]).vectorised is True
    single = score_result(run(bump, 'mpc', mass='heavy'))
    assert looped.scores['acc_rms'][1] == pytest.approx(single['acc_rms'], rel=1e-9)
