"""
Held-out validation: the tuned gains against the printed ones on roads the tuner never saw.

The last test is the verdict the experiment's report rests on: the tuned gains it commits
(``docs/experiment/tuned/gains.yaml``, written by ``make run``) are run afresh on
``tune.yaml``'s held-out roads, and must neither break a limit where the passive car keeps
them nor be less comfortable than the printed gains where both keep them (a law whose tune
found no gain set within the limits excepted: the report names it).
"""

import json
from pathlib import Path
import re
from types import SimpleNamespace

import numpy as np
import pytest
from suspension_control.registry import controller_names, gains_over_printed, load_gains
from suspension_sim.app.tune_config import load_tune
from suspension_sim.evaluation.criteria import CONSTRAINTS, load_criteria
from suspension_sim.evaluation.holdout import Holdout, validate
from suspension_sim.params import load_plant

COMMITTED = Path(__file__).resolve().parent.parent / 'docs' / 'experiment' / 'tuned' / \
    'gains.yaml'


def readme_untuned_laws() -> set[str]:
    """Return the laws the README says the committed report has not tuned yet."""
    readme = (COMMITTED.parents[3] / 'README.md').read_text()
    found = re.search(r'not tuned or ranked in it yet: ([^(]*)\(', readme)
    return {name.strip() for name in found.group(1).replace('\n', ' ').split(',')} if found \
        else set()


def _result(comfort, road_holding):
    """One gain set's evaluation on three roads: comfort and the road-holding constraint."""
    g = {name: np.full((1, 3), -1.0) for name in CONSTRAINTS}
    g['road_holding'] = np.array([road_holding], dtype=float)
    return {'comfort': np.array([comfort], dtype=float), 'g': g, 'scores': {}}


def test_failures_name_every_road_where_the_tune_did_not_generalise():
    roads = SimpleNamespace(names=['a', 'b', 'c'], scenarios=[None] * 3)
    passive_ok = np.array([True, True, False])
    results = {
        # Tuned breaks road holding on b, where passive is feasible: a failure. On c the
        # passive car breaks a limit too: not judged.
        'law1': {'printed': _result([0.9, 0.9, 0.9], [-0.1, -0.1, 0.5]),
                 'tuned': _result([0.5, 0.5, 0.5], [-0.1, 0.2, 0.5])},
        # Both feasible on a and b, the tuned mean comfort over them worse: a failure (road
        # c, where passive breaks a limit, does not count).
        'law2': {'printed': _result([0.9, 0.5, 0.1], [-0.1, -0.1, -0.1]),
                 'tuned': _result([0.8, 0.7, 2.0], [-0.1, -0.1, -0.1])},
        # Both feasible, tuned better on the mean though worse on a: fine.
        'law3': {'printed': _result([0.7, 0.9, 0.9], [-0.1, -0.1, -0.1]),
                 'tuned': _result([0.75, 0.6, 2.0], [-0.1, -0.1, -0.1])},
        # Printed breaks a limit on b, tuned feasible: the tuned gains rank above by
        # feasibility, whatever their comfort on a.
        'law4': {'printed': _result([0.1, 0.1, 0.1], [-0.1, 1.0, 1.0]),
                 'tuned': _result([0.9, 0.9, 0.9], [-0.1, -0.1, -0.1])},
    }
    holdout = Holdout(roads, passive_ok, results)
    failures = holdout.failures()
    assert len(failures) == 2
    assert failures[0].startswith('law1: the tuned gains break road_holding on b')
    assert failures[1] == ("law2: over the 2 judged roads the tuned gains' mean comfort "
                           '0.7500 is worse than the printed 0.7000')
    summary = holdout.summary('law2')
    assert summary['judged_roads'] == 2 and summary['tuned_mean_comfort'] == pytest.approx(0.75)
    assert holdout.summary('law4')['judged_roads'] == 1


def test_a_quick_validation_runs_every_controller_on_the_held_out_roads():
    config = load_tune(quick=True)
    gains = {name: {'printed': load_gains(name), 'tuned': load_gains(name)}
             for name in ('passive', 'skyhook')}
    holdout = validate(gains, config.held_out, load_plant(), load_criteria())
    assert holdout.roads.names == [s.name for s in config.held_out]
    # The same gains twice: equal, never a failure.
    np.testing.assert_array_equal(holdout.comfort('skyhook', 'printed'),
                                  holdout.comfort('skyhook', 'tuned'))
    np.testing.assert_allclose(holdout.comfort('passive', 'tuned'), 1.0, rtol=1e-12)
    assert holdout.failures() == []


# CPU-bound (every law, both gain sets, on every held-out road): over 300 s when the
# machine's two cores also ran a second suite and a soak at once.
@pytest.mark.slow
@pytest.mark.timeout(900)
def test_the_committed_tuned_gains_beat_the_printed_ones_on_the_held_out_roads():
    tuned = gains_over_printed(COMMITTED)
    names = [name for name in controller_names() if name in tuned]
    # Laws registered after the committed report are not in it: the README names them all.
    untuned = set(controller_names()) - set(names) - {'passive'}
    assert untuned == readme_untuned_laws()
    gains = {name: {'printed': load_gains(name), 'tuned': tuned[name]} for name in names}
    holdout = validate(gains, load_tune().held_out, load_plant(), load_criteria())
    assert len(holdout.roads.names) >= 13 and holdout.passive_feasible.sum() >= 10
    # A law whose tune found a gain set within every limit keeps them on the roads it never
    # saw; one whose tune found none (the sliding mode: tune.md, "none feasible") may not,
    # and the report says so. Every broken limit must be of the second kind.
    results = json.loads((COMMITTED.parent / 'tune.json').read_text())['results']
    infeasible = {r['controller'] for r in results if r['tuned_cv'] > 0.0}
    failures = holdout.failures()
    breaking = {line.split(':')[0] for line in failures if 'the tuned gains break' in line}
    assert breaking <= infeasible, failures
    # Tuned gains worse than printed ones that keep every limit on the held-out roads: only
    # where the tuner could not take the printed ones, which break its tighter limits on its
    # own roads (5 % inside the verdict's, no lift-off at all): LQR, LQG and the MPC here,
    # as docs/experiment.md says. The margin buys safety, not comfort.
    refused = {r['controller'] for r in results if r['printed_cv'] > 0.0}
    worse = {line.split(':')[0] for line in failures if 'worse than the printed' in line}
    assert worse <= refused, failures
    assert breaking | worse == {line.split(':')[0] for line in failures}
