"""
The experiment's stages after the graph runs: fair tuning, then the robustness atlas.

The paper's printed gains leave some laws barely acting, so the experiment also tunes
every controller the paper's way (particle swarm, :mod:`suspension_sim.app.tune`: the same
roads, budget and seed for each) and sets the tuned gains beside the printed ones on every
road (:mod:`suspension_sim.evaluation.gain_comparison`). Then it runs the Monte Carlo atlas
of :mod:`suspension_sim.app.study` with the tuned gains, so that "which controller wins
where" compares laws rather than tunings. Both stages are scheduled on Dask distributed:
an embedded ``LocalCluster`` by default, or ``--scheduler``. Their files go to ``tuned/``
and ``atlas/`` under the experiment's folder (not ``tune/`` and ``study/``, the defaults of
the two commands under ``results/``: a user's own tune or study there is left alone), and
their sections into its report.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
import sys
import time
from typing import Any, Callable, Sequence

from suspension_control.registry import controller_names
from suspension_sim.app.progress import Progress
from suspension_sim.app.study import dask_client, run_study
from suspension_sim.app.study_analysis import Answer, Claim
from suspension_sim.app.study_config import load_study, StudyConfig
from suspension_sim.app.study_report import answers_section, atlas_section
from suspension_sim.app.tune import tune_controller, TuneResult, write_outputs
from suspension_sim.app.tune_config import load_tune, TuneConfig
from suspension_sim.evaluation.gain_comparison import compare_gains, GainPair
from suspension_sim.evaluation.objective import road_set
from suspension_sim.evaluation.report.markup import Document
from suspension_sim.evaluation.report.tuned import tuned_section
from suspension_sim.params import load_plant
from suspension_sim.scenario import load_scenario, Scenario

TUNE_DIR = 'tuned'
STUDY_DIR = 'atlas'


@dataclass
class TuneStage:
    """What the tune stage found: every controller's tune and the per-road comparison."""

    config: TuneConfig
    results: list[TuneResult]
    comparison: dict[str, list[GainPair]]
    gains_file: Path
    figure: str          # the convergence figure, relative to the experiment's folder
    seconds: float

    def section(self, doc: Document) -> None:
        """Return the report section of the stage."""
        tuned_section(doc, self.results, {
            'objective': self.results[0].objective if self.results else 'comfort',
            'roads': self.config.roads, 'budget': self.config.budget,
            'population': self.config.population, 'seed': self.config.seed},
            self.comparison, self.figure)


@dataclass
class AtlasStage:
    """
    What the atlas stage found: the study's rows (with comfort), verdicts and figures.

    ``answers``: per condition, who wins, by how much, how sure
    (:class:`~suspension_sim.app.study_analysis.Answer`, Holm-corrected with ``claims``);
    :meth:`answers_section` renders them for the top of a report, :meth:`section` the rest.
    """

    config: StudyConfig
    rows: list[dict[str, Any]]
    figures: list[Path]
    gains: str           # which gains the study ran with, for the report
    seconds: float
    answers: list[Answer] = field(default_factory=list)
    claims: list[Claim] = field(default_factory=list)

    def answers_section(self, doc: Document, heading: int = 2) -> None:
        """Write the answers: one row per condition (the experiment's report opens with them)."""
        answers_section(doc, self.answers, self.config, heading=heading)

    def section(self, doc: Document, with_answers: bool = True) -> None:
        """
        Return the report section of the stage.

        ``with_answers=False`` leaves the answers out, for a report that opens with
        :meth:`answers_section`.
        """
        atlas_section(doc, self.rows, self.config, self.figures, prefix=f'{STUDY_DIR}/',
                      found=self.answers, claims=self.claims, with_answers=with_answers)
        doc.para(f'Gains: {self.gains}. Files: `{STUDY_DIR}/results.csv` (one row per run, '
                 f'its settings, seeds and whole-run scores), `{STUDY_DIR}/study.md`.')


def _say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def _scenarios(roads: Sequence[str], durations: dict[str, float] | None) -> list[Scenario]:
    """Return the roads, cut to ``durations`` (s) where given (the quick experiment)."""
    out = []
    for road in roads:
        scenario = load_scenario(road)
        if durations and road in durations:
            scenario = replace(scenario, duration=durations[road],
                               score_end=min(scenario.score_end, durations[road]))
        out.append(scenario)
    return out


def tune_stage(out: Path, quick: bool, roads: Sequence[str],
               durations: dict[str, float] | None = None,
               scheduler: str | None = None) -> TuneStage:
    """
    Tune every controller on Dask (one task each), write ``tuned/``, compare on ``roads``.

    ``quick``: ``tune.yaml``'s quick tune, on roads cut to ``durations``; ``roads`` are the
    experiment's (the per-road comparison), the tune's own roads are ``tune.yaml``'s.
    """
    config = load_tune(quick=quick)
    plant = load_plant()
    tune_roads = road_set(_scenarios(config.roads, durations if quick else None),
                          config.road_weights, plant)
    names = list(controller_names())
    started = time.monotonic()
    _say(f'tuning {len(names)} controllers by PSO ({config.budget} gain sets each over '
         f'{", ".join(config.roads)}) ...')
    results = _tune_all(names, config, tune_roads, plant, scheduler)
    written = write_outputs(results, config, out / TUNE_DIR)
    comparison = compare_gains(_scenarios(roads, durations),
                               {r.controller: r.gains for r in results}, names, plant)
    seconds = time.monotonic() - started
    _say(f'tune: {len(results)} controllers in {seconds:.0f} s; wrote '
         + ', '.join(str(p) for p in written))
    return TuneStage(config, results, comparison, out / TUNE_DIR / 'gains.yaml',
                     f'{TUNE_DIR}/convergence.png', seconds)


def _tune_all(names, config, roads, plant, scheduler) -> list[TuneResult]:
    """Tune each controller as a Dask task; results in ``names`` order, with a progress line."""
    from distributed import as_completed

    progress = Progress('tune', len(names), 'controllers')
    found: dict[str, TuneResult] = {}
    with dask_client(scheduler, None) as client:
        futures = {client.submit(tune_controller, name, config, plant=plant, roads=roads,
                                 show_progress=False, pure=False): name for name in names}
        for future in as_completed(futures):
            result = future.result()
            found[result.controller] = result
            progress.advance(1, f'{result.controller}: objective {result.printed_value:.4g} '
                                f'printed -> {result.tuned_value:.4g} tuned')
    return [found[name] for name in names]


def atlas_stage(out: Path, quick: bool, gains_file: Path | None,
                scheduler: str | None = None,
                on_task: Callable[[int, Any], None] | None = None) -> AtlasStage:
    """
    Run ``study.yaml``'s atlas (``quick``: its quick sweep) into ``atlas/`` with the gains.

    ``gains_file``: a gains file as ``suspension tune`` writes it (its ``mass_estimate``
    too), for the controllers it has a section for; the shared settings take TDANNC's
    Lambda_p, Lambda_d and M_bar from the same gains. The result's ``answers`` are the
    per-condition verdicts for the top of the report.
    """
    config = load_study(quick=quick)
    folder = out / STUDY_DIR
    if (folder / 'study.json').exists():
        # A previous experiment's study may have other gains: this run studies anew.
        for path in folder.iterdir():
            path.unlink()
    _say(f'robustness atlas: {len(config.labels)} controllers, {config.replicates} road seeds '
         'per condition ...')
    started = time.monotonic()
    written = run_study(config, folder, scheduler, None, on_task=on_task,
                        gains_file=gains_file)
    seconds = time.monotonic() - started
    _say(f'atlas: {written["runs"]} runs in {seconds:.0f} s; wrote {written["results"]}, '
         f'{written["markdown"]}')
    if gains_file is None:
        gains = 'printed (`controllers.yaml`)'
    elif Path(gains_file) == out / TUNE_DIR / 'gains.yaml':
        gains = f'tuned by the tune stage above (`{TUNE_DIR}/gains.yaml`)'
    else:
        gains = f'those of `{gains_file}` for the controllers it has, else printed'
    return AtlasStage(config, written['rows'], written['figures'], gains, seconds,
                      written['answers'], written['claims'])


__all__ = ['AtlasStage', 'STUDY_DIR', 'TUNE_DIR', 'TuneStage', 'atlas_stage', 'tune_stage']
