"""``write_report``: the runs' tables and figures into ``report.md`` and ``report.html``."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from suspension_sim.evaluation import paper
from suspension_sim.evaluation.record import RunRecord
from suspension_sim.evaluation.report import tables, verdicts
from suspension_sim.evaluation.report.markup import Document
from suspension_sim.evaluation.report.runs import (controller_colours, controller_label,
                                                   mass_label, NOMINAL, SCENARIO_ORDER,
                                                   SCENARIO_TITLES, scenarios, sorted_runs)

DEFAULT_TITLE = 'Active suspension benchmark: results beside the paper'


def write_report(out_dir, runs: Sequence[RunRecord], title: str = DEFAULT_TITLE,
                 notes: Sequence[str] = (), meta: Mapping[str, Any] | None = None,
                 sections: Sequence[Callable[[Document], None]] = (),
                 summary: Callable[[Document], None] | None = None) -> dict:
    """
    Write ``report.md``, ``report.html`` and the figures into ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Created if absent; files of the same names are replaced.
    runs : sequence of RunRecord
        Scored runs (``scores`` filled). Runs whose ``meta['mass_schedule']`` is
        ``'nominal'`` fill the per-road tables and figures; the others form the mass
        study. ``meta['performance_gains']`` (eq. 11 against passive) fills the gain
        tables and spider charts.
    title : str
        The report's title.
    notes : sequence of str
        Free text at the end (e.g. why results differ from the paper).
    meta : mapping, optional
        ``date``, ``machine``, ``command``, ``wall_time`` (s), ``git_revision`` and any
        other key, shown in a table under the title.
    sections : sequence of callable
        More sections, each drawing itself into the document (the experiment's tuned
        comparison and robustness atlas): with them the report has two parts, the paper
        as printed (the runs) and the testbed's verdict (the sections).
    summary : callable, optional
        The answers, drawn right under the title, before any table.

    Returns
    -------
    dict
        ``out_dir``, ``markdown`` and ``html`` (paths), ``figures`` (paths of the PNGs
        written) and ``skipped`` (file name -> reason).

    """
    # matplotlib only when figures are drawn: the tables' helpers do without it.
    from suspension_sim.evaluation.report.figures import draw_figures

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = list(runs)
    colours = controller_colours(run.controller for run in sorted_runs(runs))
    nominal = sorted_runs(run for run in runs if mass_label(run) == NOMINAL)
    study = sorted_runs(run for run in runs if mass_label(run) != NOMINAL)
    by_road = {s: [run for run in nominal if run.scenario == s] for s in scenarios(nominal)}
    figures = draw_figures(out, by_road, nominal, study, colours)

    doc = Document()
    doc.heading(1, title)
    if summary is not None:
        summary(doc)
    _head(doc, dict(meta or {}), runs, by_road, study, out, bool(sections))
    for scenario, road_runs in by_road.items():
        _road_section(doc, scenario, road_runs, figures.placed.get(scenario, []))
    _mass_section(doc, study, nominal, figures.placed.get('', []))
    if sections:
        doc.heading(2, "Part 2: the testbed's verdict")
        doc.para('Every controller tuned the same way under the same limits, on a '
                 'physically valid plant (tire lift-off and bump stops on), every score over '
                 'the whole run: comfort as ISO 2631 Wk-weighted rms body acceleration over '
                 "the passive car's, road holding as rms F_dyn / F_static at most a third "
                 'with no lift-off, travel within the limit (peak on discrete events, 3 sigma '
                 'on random roads), the actuator saturated in at most 1 % of samples.')
    for section in sections:
        section(doc)
    _tail(doc, by_road, figures.placed, figures.skipped, notes)
    md_path, html_path = out / 'report.md', out / 'report.html'
    md_path.write_text(doc.markdown(), encoding='utf-8')
    html_path.write_text(doc.html(title), encoding='utf-8')
    return {'out_dir': str(out), 'markdown': str(md_path), 'html': str(html_path),
            'figures': figures.paths, 'skipped': figures.skipped}


def _head(doc: Document, meta: Mapping[str, Any], runs: Sequence[RunRecord],
          by_road: Mapping[str, Sequence[RunRecord]], study: Sequence[RunRecord],
          out: Path, parts: bool):
    """Draw the run's facts, a summary line, the runs and what the scores mean."""
    if meta:
        tables.meta_table(doc, meta)
    if parts:
        doc.heading(2, 'Part 1: the paper as printed')
        doc.para("The paper's model, gains, scoring windows and criteria (eqs. 9-10), "
                 'unchanged, on the ROS 2 node graph; each run also shows where it leaves '
                 "the model's validity (lift-off, stop contacts, peak tire load).")
    doc.para(f'{len(runs)} runs: roads {", ".join(by_road) or "none"}; controllers '
             + ', '.join(controller_label(c) for c in dict.fromkeys(
                 run.controller for run in sorted_runs(runs)))
             + (f'; {len(study)} runs at other than nominal sprung mass.' if study else '.'))
    doc.heading(2, 'Runs')
    tables.runs_table(doc, runs, out)
    tables.legend_table(doc)


def _road_section(doc: Document, scenario: str, runs: Sequence[RunRecord],
                  placed: Sequence[tuple[str, str]]):
    """One road: the paper's claim, the tables beside it, the verdicts, the figures."""
    doc.heading(2, SCENARIO_TITLES.get(scenario, scenario))
    if scenario in paper.CLAIMS:
        doc.para(f'Paper: {paper.CLAIMS[scenario]}')
    tables.score_table(doc, runs)
    verdicts.verdict_section(doc, runs)
    verdicts.actuator_table(doc, runs)
    verdicts.full_run_table(doc, runs)
    if scenario == 'bump':
        tables.paper_bump_table(doc, runs)
    tables.reduction_table(doc, scenario, runs)
    if scenario == 'random_d':
        doc.para(f'Paper (section 4.3): "{paper.RANDOM_LIMITS_CLAIM}"')
    tables.gain_table(doc, runs)
    if scenario == 'bump_plus25':
        doc.heading(3, "Verdict against the paper's +25 % claim")
        tables.plus25_verdict(doc, runs)
    doc.heading(3, 'Constraints')
    tables.constraint_table(doc, runs)
    verdicts.validity_table(doc, runs)
    for filename, caption in placed:
        doc.image(filename, caption)


def _mass_section(doc: Document, study: Sequence[RunRecord], nominal: Sequence[RunRecord],
                  placed: Sequence[tuple[str, str]]):
    doc.heading(2, 'Sprung-mass study')
    if not study:
        doc.para('No runs at other than nominal sprung mass: skipped.')
        return
    doc.para('Runs at other than nominal sprung mass, beside the nominal run of the same '
             'controller on the same road; each judged against the tire-load bound of the '
             'mass it carried.')
    tables.mass_table(doc, study, nominal)
    for scenario in dict.fromkeys(run.scenario for run in study):
        road = [run for run in study if run.scenario == scenario]
        for mass in dict.fromkeys(mass_label(run) for run in road):
            same = [run for run in road if mass_label(run) == mass]
            if len(same) > 1 and any(run.controller == 'passive' for run in same):
                doc.heading(3, f'{SCENARIO_TITLES.get(scenario, scenario)}, {mass} mass')
                verdicts.verdict_section(doc, same)
    for filename, caption in placed:
        doc.image(filename, caption)


def _tail(doc: Document, by_road: Mapping[str, Sequence[RunRecord]],
          placed: Mapping[str, Sequence[tuple[str, str]]], skipped: Mapping[str, str],
          notes: Sequence[str]):
    """Return the figures written and skipped, the roads without runs, the notes."""
    doc.heading(2, 'Figures')
    written = [name for entries in placed.values() for name, _ in entries]
    doc.para(f'{len(written)} figures written: ' + (', '.join(f'`{n}`' for n in written)
                                                    or 'none') + '.')
    if skipped:
        doc.para('Skipped (their runs are absent):')
        doc.bullets(f'`{name}`: skipped, {reason}' for name, reason in skipped.items())
    absent = [s for s in SCENARIO_ORDER if s not in by_road]
    if absent:
        doc.para('Roads without runs (tables skipped): '
                 + ', '.join(f'`{s}`' for s in absent) + '.')
    if notes:
        doc.heading(2, 'Notes')
        doc.bullets(notes)
