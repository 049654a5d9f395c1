"""
The atlas's verdicts (suspension_sim.app.study_analysis) on synthetic rows with known answers.

Rows are made for every run of a study plan: each road seed has a passive level shared by
every law (paired), each law a comfort ratio chosen per condition, plus per-seed scatter of
mean exactly 0, so every winner, margin, difference in differences and inert axis is known.
"""

from dataclasses import replace
import re

import numpy as np
import pytest
from suspension_sim.app.study_analysis import answers, inert_axes, verdicts, win_map
from suspension_sim.app.study_config import conditions, load_study, plan_study
from suspension_sim.evaluation.paired_statistics import holm

SEEDS = 20


@pytest.fixture(scope='module')
def config():
    return replace(load_study(quick=True), controllers=('passive', 'tdc', 'tdannc'),
                   shared=('tdc',), replicates=SEEDS)


def _zero_mean(rng, scale):
    x = rng.normal(0.0, scale, SEEDS)
    return x - x.mean()


def comfort_of(label, condition):
    """Return the designed mean comfort of a label in a condition (passive: 1)."""
    base = {'passive': 1.0, 'tdc': 0.6, 'tdannc': 0.5, 'tdc_shared': 0.3}[label]
    if condition['actuator_bandwidth'] == 10.0:
        # TDANNC degrades by 0.3, tuned TDC by 0.1, shared TDC by 0.3.
        base += {'passive': 0.0, 'tdc': 0.1, 'tdannc': 0.3, 'tdc_shared': 0.3}[label]
    if condition['mass_estimate_ratio'] == 0.6 and label == 'tdc':
        base = 0.5          # a tie with TDANNC: no sure winner
    return base


def make_rows(config):
    rng = np.random.default_rng(7)
    passive = 2.0 + rng.uniform(0.0, 1.0, SEEDS)       # each seed's road, shared by all
    scatter = {label: _zero_mean(rng, 0.01) for label in config.labels}
    # Under the actuator lag each law scatters anew around its degraded level.
    lagged = {label: _zero_mean(rng, 0.02) for label in config.labels}
    rows = []
    for run in plan_study(config):
        condition = dict(run.settings)
        comfort = comfort_of(run.controller, condition)
        if run.controller != 'passive':
            comfort += (lagged if condition['actuator_bandwidth'] == 10.0
                        else scatter)[run.controller][run.replicate]
        # TDANNC leaves the road on class D: infeasible there.
        feasible = not (run.controller == 'tdannc' and condition['road_class'] == 'D')
        acc = comfort * passive[run.replicate]
        rows.append({'index': run.index, 'condition': run.condition,
                     'replicate': run.replicate, 'controller': run.controller,
                     'acc_wk_rms': acc, 'acc_rms': 1.1 * acc, 'fdyn_rms_ratio': 0.2,
                     'feasible': int(feasible)})
    return rows


def test_winner_margin_and_sureness(config):
    found = answers(make_rows(config), config)
    assert len(found) == len(conditions(config)) and found[0].label == 'nominal'
    nominal = found[0]
    # tdc_shared has the lowest comfort but is the paper's setting, not a contender.
    assert (nominal.winner, nominal.runner_up) == ('tdannc', 'tdc')
    assert nominal.margin.mean == pytest.approx(0.1, abs=1e-12) and nominal.margin.n == SEEDS
    assert nominal.sure and nominal.margin.p_holm >= nominal.margin.p
    assert nominal.comfort['passive'].mean == 1.0
    by_label = {a.label: a for a in found}
    d = by_label['road_class = D']
    assert (d.winner, d.runner_up) == ('tdc', 'passive') and d.feasible['tdannc'] == (0, SEEDS)
    tie = by_label['mass_estimate_ratio = 0.6']
    assert tie.winner in ('tdc', 'tdannc') and not tie.sure
    assert 'not distinguishable' in tie.text() and 'Holm p' in nominal.text()


def test_difference_in_differences_of_the_nn_claim(config):
    found, claims = verdicts(make_rows(config), config)
    lag = {c.setting: c for c in claims if c.axis == 'actuator_bandwidth' and c.value == 10.0}
    assert lag['tuned'].did.mean == pytest.approx(0.3 - 0.1, abs=1e-12)
    assert lag['tuned'].did.half > 0.0 and lag['tuned'].did.n == SEEDS
    assert lag['tuned'].verdict == 'TDANNC degrades more'
    assert lag['tuned'].tdannc.mean == pytest.approx(0.3, abs=1e-12)
    assert lag['shared'].did.mean == pytest.approx(0.0, abs=1e-12)
    assert lag['shared'].verdict == 'no significant difference'
    # One Holm family: every winner test and every difference in differences.
    raw = [a.margin.p for a in found] + [c.did.p for c in claims]
    adjusted = [a.margin.p_holm for a in found] + [c.did.p_holm for c in claims]
    assert adjusted == pytest.approx(holm(raw), nan_ok=True)
    assert {c.setting for c in claims} == {'tuned', 'shared'}


def test_inert_axes_are_flagged_with_the_reason(config):
    flags = inert_axes(make_rows(config), config)
    # Nothing in the synthetic rows depends on the parameter spread or the delay.
    assert flags['parameter_spread'][0] and flags['actuator_delay'][0]
    assert 'no change beyond its 95 % CI' in flags['parameter_spread'][1]
    assert not flags['actuator_bandwidth'][0]
    # TDC, TDANNC and shared TDC move (not passive, not rms F_dyn): shared TDC the most,
    # 0.3 -> 0.6 of passive, +100 % (within the scatter, which does not cancel in the
    # absolute Wk rms the flag reads).
    assert 'moves 3 of 8' in flags['actuator_bandwidth'][1]
    change = re.search(r'largest change \+([0-9.]+) %', flags['actuator_bandwidth'][1])
    assert float(change.group(1)) == pytest.approx(100.0, abs=2.0)
    assert 'tdc_shared acc_wk_rms at 10.0' in flags['actuator_bandwidth'][1]
    assert not flags['mass_estimate_ratio'][0]


def test_win_map_marks_unsure_and_infeasible_cells(config):
    rows = make_rows(config)
    grid = win_map(rows, config)
    xs, ys = config.map_values
    assert len(grid) == len(ys) and all(len(line) == len(xs) for line in grid)
    assert all(cell == 'tdannc' for line in grid for cell in line)
    for row in rows:
        row['feasible'] = 0
    assert all(cell == 'none' for line in win_map(rows, config) for cell in line)


def test_a_shared_setting_identical_to_the_tuned_one_is_tested_once(config):
    # With the printed gains TDC already has TDANNC's Lambda and M_bar: tdc_shared's runs
    # are TDC's, and the difference in differences is not counted twice in the family.
    rows = make_rows(config)
    tdc = {(r['condition'], r['replicate']): r['acc_wk_rms'] for r in rows
           if r['controller'] == 'tdc'}
    for r in rows:
        if r['controller'] == 'tdc_shared':
            r['acc_wk_rms'] = tdc[(r['condition'], r['replicate'])]
    found, claims = verdicts(rows, config)
    assert claims and {c.setting for c in claims} == {'tuned'}
    _, before = verdicts(make_rows(config), config)
    assert len(before) == 2 * len(claims)
