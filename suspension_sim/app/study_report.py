"""
The atlas as a report: the answers first, then the tables, then the figures.

Every score covers the whole run on the testbed's plant (``config/criteria.yaml``). Comfort
is the ISO 2631-1 Wk-weighted rms body acceleration over the passive car's in the same
condition and road seed (1 = passive), the unweighted ratio beside it. Every ``±`` is the
half-width of a 95 % confidence interval (Student's t, n road seeds, stated with it); the
verdicts are Holm-Bonferroni corrected together (:mod:`suspension_sim.app.study_analysis`).
Paths in the text are relative to the document's folder (``prefix``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from suspension_sim.app.study_analysis import (Answer, Atlas, Claim, inert_axes, verdicts,
                                               win_map, with_comfort)
from suspension_sim.app.study_config import AXES, QUARTER_CAR, STUDY_MODELS, StudyConfig
from suspension_sim.app.study_figures import write_figures
from suspension_sim.evaluation.report.markup import Document
from suspension_sim.evaluation.study_runs import accel_noise_rms, NOISY_SENSORS
from suspension_sim.params import load_plant
from suspension_sim.sensors import load_sensors

#: The least number of paired road seeds a verdict is made on (issue 22).
MIN_SEEDS = 20

#: The quarter car's scores of the nominal table: (column, title, digits); each model's
#: are its :attr:`~suspension_sim.app.study_config.StudyModel.nominal_scores`.
NOMINAL_SCORES = STUDY_MODELS[QUARTER_CAR].nominal_scores
#: What "every limit" is, by model (the answers' text).
LIMITS = {QUARTER_CAR: 'every limit of `config/criteria.yaml`',
          'half_car': 'every limit (finite, each corner within its travel limit, no tire '
                      'load below zero)'}


def _comfort_text(config: StudyConfig) -> str:
    if config.model == QUARTER_CAR:
        return 'Wk rms acceleration over passive'
    return f'{config.study_model.comfort[0]} over passive, {config.model}'


def _seeds_note(config: StudyConfig) -> str:
    note = (f'± is the 95 % CI half-width, Student t over n = {config.replicates} paired road '
            f'seeds (the same seeds, plant draws and sensor noise for every controller)')
    if config.replicates < MIN_SEEDS:
        note += (f'. Only {config.replicates} seeds (fewer than the {MIN_SEEDS} a verdict '
                 f'needs): a smoke test of the pipeline, not a result')
    return note + '.'


def answers_section(doc: Document, found: Sequence[Answer], config: StudyConfig,
                    heading: int = 2) -> None:
    """
    Write the answers: per condition, who wins, by how much over the runner-up, how sure.

    One row per condition of the atlas; the experiment's report places it at its top.
    """
    doc.heading(heading, 'Which controller wins, by how much, how sure')
    doc.para('Per condition of the atlas (the nominal point ISO class B at 20 m/s, then each '
             'axis moved alone, then the map cells): the winner has the lowest mean comfort '
             f'({_comfort_text(config)}, whole run) among the controllers that kept '
             f'{LIMITS[config.model]} in every run; the margin is the paired '
             'comfort difference runner-up - winner over the road seeds; "sure" when its '
             'Holm-Bonferroni adjusted p (over every verdict of the atlas) is below 0.05. '
             + _seeds_note(config))
    doc.table(['condition', 'winner', 'runner-up', 'margin (comfort)', 'Holm p', 'sure',
               'feasible (of ' + str(len(config.controllers)) + ')'],
              [[a.label, a.winner or 'none', a.runner_up or '-', a.margin.text(),
                f'{a.margin.p_holm:.2g}' if a.runner_up else '-',
                ('yes' if a.sure else 'no') if a.runner_up else '-',
                str(sum(1 for n in config.controllers
                        if a.feasible[n][1] and a.feasible[n][0] == a.feasible[n][1]))]
               for a in found], align='lllrrll')


def _nominal_table(doc: Document, atlas: Atlas) -> None:
    config = atlas.config
    c = atlas.index(config.nominal)
    table = []
    for name in config.labels:
        cells = [atlas.estimate(c, name, column).text(digits)
                 for column, _, digits in config.study_model.nominal_scores]
        ok, n = atlas.feasible(c, name)
        table.append([name, *cells, f'{ok}/{n}'])
    doc.para('At the nominal point (' + ', '.join(f'{a} {v}' for a, v in config.nominal.items())
             + '): mean ± 95 % CI over the road seeds; "within limits": runs that kept every '
             'limit, of the runs.')
    doc.table(['controller', *(title for _, title, _ in config.study_model.nominal_scores),
               'within limits'],
              table)


def _noise_note(doc: Document, config: StudyConfig) -> None:
    values = config.axes.get('accel_noise_density')
    if not values:
        return
    sensors = load_sensors(NOISY_SENSORS)
    step = load_plant().step
    doc.para('Body accelerometer noise density and its rms as the law reads it (white noise '
             f"at {1 / step:g} Hz through the sensor's "
             f'{sensors.body_acceleration.bandwidth:g} Hz low-pass): '
             + '; '.join(f'{v:g} ug/sqrt(Hz) = {accel_noise_rms(v, sensors, step):.2g} m/s^2'
                         for v in values if v > 0)
             + '. 0 is the ideal sensor set. The other stages of '
             f'`config/sensors/{NOISY_SENSORS}.yaml` (bias, low-pass, range, resolution, delay) '
             'and its deflection sensor stay at their own values.')


def _axis_tables(doc: Document, atlas: Atlas, inert: dict[str, tuple[bool, str]]) -> None:
    config = atlas.config
    for axis, values in config.axes.items():
        flag, reason = inert[axis]
        doc.heading(3, f'{axis} ({AXES[axis]})' + (': inert' if flag else ''))
        if axis == 'accel_noise_density':
            _noise_note(doc, config)
        doc.para(('Inert: ' if flag else 'Not inert: ') + reason + '.')
        refused = [f'{name} at {value}: {count}' for value in values for name in config.labels
                   for count in [sum(int(r.get('refused', 0) == 1) for r in atlas.cells.get(
                       (atlas.on_axis(axis, value), name), {}).values())] if count]
        if refused:
            doc.para("Runs the law's own gain check refused (not run; counted as outside the "
                     'limits, no comfort): ' + '; '.join(refused) + '.')
        rows = []
        for name in config.labels:
            cells = []
            for value in values:
                c = atlas.on_axis(axis, value)
                ok, n = atlas.feasible(c, name)
                cells.append(atlas.estimate(c, name, 'comfort').text()
                             + ('' if ok == n else f' ({n - ok} of {n} out)'))
            rows.append([name, *cells])
        doc.table(['controller', *(str(v) for v in values)], rows)


def _claim_table(doc: Document, claims: Sequence[Claim], config: StudyConfig) -> None:
    if not claims:
        return
    doc.heading(3, 'Does the NN compensator absorb uncertainty? (difference in differences)')
    doc.para("TDANNC's comfort change from its own nominal minus TDC's, paired over the same "
             'road seeds, at each value of each uncertainty axis; negative: TDANNC degrades '
             'less. Two settings of TDC: fully tuned (the gains in use), and "shared": the '
             "paper's, with TDANNC's Lambda_p, Lambda_d and M_bar. Verdicts Holm-corrected "
             'with every other verdict of the atlas. ' + _seeds_note(config))
    if config.shared and not any(c.setting == 'shared' for c in claims):
        doc.para('The shared setting ran exactly as TDC fully tuned (the gains in use give TDC '
                 "TDANNC's Lambda_p, Lambda_d and M_bar already): it is tested once.")
    doc.table(['axis', 'value', 'TDC setting', 'TDANNC change', 'TDC change',
               'difference in differences', 'Holm p', 'verdict'],
              [[c.axis, str(c.value), c.setting, c.tdannc.text(), c.tdc.text(), c.did.text(),
                f'{c.did.p_holm:.2g}', c.verdict] for c in claims], align='llllrrrl')


def atlas_section(doc: Document, rows, config: StudyConfig, figures: Sequence[Path],
                  prefix: str = '', found: Sequence[Answer] | None = None,
                  claims: Sequence[Claim] | None = None, with_answers: bool = True) -> None:
    """
    Write the atlas section: the answers, the nominal scores, each axis, the map, the claim.

    ``rows`` carry ``comfort`` (:func:`write_report` adds it); ``prefix`` is the folder of
    the figures relative to the document (the experiment's report puts the atlas in
    ``atlas/``); ``with_answers=False`` leaves the answers out (a report that places them at
    its top with :func:`answers_section`).
    """
    if found is None or claims is None:
        found, claims = verdicts(rows, config)
    atlas = Atlas(rows, config)
    doc.heading(2, 'Robustness atlas')
    shared = (f"; `_shared`: the law with {config.shared_from.upper()}'s Lambda_p, Lambda_d "
              "and M_bar, the paper's setting" if config.shared else '')
    doc.para(f'{len(rows)} runs: {len(config.labels)} controllers ({", ".join(config.labels)}'
             f'{shared}), {len(atlas.conditions)} conditions, '
             f'{config.replicates} paired road seeds each, {config.duration:g} s runs on an '
             f'ISO 8608 road, {config.study_model.describe}, every score '
             'over the whole run. ' + _seeds_note(config))
    if with_answers:
        answers_section(doc, found, config, heading=3)
    _nominal_table(doc, atlas)
    _axis_tables(doc, atlas, inert_axes(rows, config))
    (x, y), (xs, ys) = config.map_axes, config.map_values
    doc.heading(3, f'Which controller wins where ({y} down, {x} across)')
    doc.table([f'{y} \\ {x}', *(str(v) for v in xs)],
              [[str(vy), *line] for vy, line in zip(ys, win_map(rows, config, found))])
    doc.para('`name`: lowest mean comfort among the controllers within every limit in every '
             'run, sure over the runner-up after Holm; `name?`: not distinguishable from the '
             'runner-up; `none`: no controller within every limit.')
    _claim_table(doc, claims, config)
    captions = {'study_degradation': 'Comfort along each axis (mean, 95 % CI)',
                'study_road_holding': 'Road holding along each axis (mean, 95 % CI)',
                'study_win_map': 'Which controller wins where',
                'study_nn_claim': 'The NN claim: difference in differences (95 % CI)',
                'study_distributions': 'Every road seed where a cell is spread or bimodal'}
    for path in figures:
        doc.image(prefix + path.name, captions.get(path.stem, path.stem))


def markdown(rows, config: StudyConfig, figures: Sequence[Path],
             found: Sequence[Answer] | None = None,
             claims: Sequence[Claim] | None = None) -> str:
    """Return ``study.md``: the atlas section alone."""
    doc = Document()
    atlas_section(doc, rows, config, figures, found=found, claims=claims)
    return doc.markdown()


def write_report(rows: Sequence[dict[str, Any]], config: StudyConfig,
                 out: Path) -> dict[str, Any]:
    """Figures and ``study.md`` into ``out``; the rows (with comfort), answers and claims."""
    rows = with_comfort(rows, config.study_model.comfort)
    found, claims = verdicts(rows, config)
    atlas = Atlas(rows, config)
    figures = write_figures(atlas, found, claims, win_map(rows, config, found), out)
    path = out / 'study.md'
    path.write_text(markdown(rows, config, figures, found, claims))
    return {'markdown': path, 'figures': figures, 'rows': rows, 'answers': found,
            'claims': claims}


__all__ = ['answers_section', 'atlas_section', 'markdown', 'win_map', 'with_comfort',
           'write_report']
