"""
The paper's experiment: every road and controller on the ROS node graph, scored and reported.

``suspension experiment [--out DIR] [--quick] [--separate]`` (what ``make run`` calls) runs,
for each paper road (bump, +25 % bump, sine, ISO 8608 class D) and each registered
controller, the road, plant and controller nodes in lockstep (composed in one process on
one executor, or with ``--separate`` each its own process), recording a bag of each run;
then the sprung-mass study (every controller, passive included, on every road at heavy and
ramped mass, beside the nominal runs), and the half car in-process
(:mod:`suspension_sim.app.half_car_stage`, into ``half_car/``). It scores every bag
(:mod:`suspension_sim.evaluation.bag_scores`), checks each against the in-process reference
run, and writes ``report.md``, ``report.html`` and the figures
(:mod:`suspension_sim.evaluation.report`) into the output folder.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import datetime
import json
import math
import os
from pathlib import Path
import platform
import shlex
import shutil
import subprocess
import sys
import time

from suspension_control.estimators import loop_settings
from suspension_control.registry import gains_over_printed
from suspension_msgs_py.bag import BagError
from suspension_msgs_py.ros.domains import isolate_run
from suspension_sim.app.answers import answers_section, holdout_answers
from suspension_sim.app.experiment_stages import (atlas_stage, AtlasStage, experiment_laws,
                                                  tune_stage, TuneStage)
from suspension_sim.app.external import EXTERNAL, parse_external
from suspension_sim.app.graph import run_graph
from suspension_sim.app.half_car_stage import HALF_CAR_DIR, half_car_stage
from suspension_sim.app.semi_active_stage import (SEMI_ACTIVE_DIR, SEMI_ACTIVE_QUICK_ROADS,
                                                  semi_active_stage)
from suspension_sim.evaluation.analysis import load_run
from suspension_sim.evaluation.bag_scores import score_bags
from suspension_sim.evaluation.criteria import validity_flags
from suspension_sim.evaluation.report import write_report
from suspension_sim.evaluation.scores import BASIC_SCORES, score_result
from suspension_sim.evaluation.simulate import run as simulate
from suspension_sim.params import load_plant
from suspension_sim.scenario import load_scenario

ROADS = ('bump', 'bump_plus25', 'sine', 'random_d')
MASS_SCHEDULES = ('nominal', 'heavy', 'ramp')
QUICK_ROADS = ('bump', 'random_d')
#: The quick mass study: heavy mass on the bump only, passive beside the network law.
QUICK_MASS_CONTROLLERS = ('passive', 'tdannc')
QUICK_DURATION = {'bump': 1.5, 'random_d': 3.0}
REALISTIC_SENSORS = 'realistic'
#: Times a run whose recorder lost states is run again (it is deterministic: same result).
RECORDING_RETRIES = 1
REALISTIC_SUFFIX = ' (realistic)'


@dataclass(frozen=True)
class PlannedRun:
    """One graph run of the experiment."""

    scenario: str
    controller: str
    mass: str = 'nominal'
    duration: float | None = None
    sensors: str | None = None
    command: str | None = None      # the user's controller (``controller`` is external)

    @property
    def label(self) -> str:
        suffix = '' if self.mass == 'nominal' else f'_{self.mass}'
        suffix += f'_{self.sensors}' if self.sensors else ''
        return f'{self.scenario}_{self.controller.replace(":", "_")}{suffix}'

    @property
    def controller_params(self) -> dict:
        """Return the controller node's extra parameters: estimated measurement behind sensors."""
        return {f'measurement.{self.controller}': 'estimated'} if self.sensors else {}


def plan(quick: bool = False, realistic: bool = False, controller_cmd: str | None = None,
         controller: str = EXTERNAL) -> list[PlannedRun]:
    """
    List the runs of the experiment, in order (the mass study reuses the nominal runs).

    With ``controller_cmd``, the user's controller (``controller``: ``external[:NAME]``)
    runs on every road after the registered ones; it has no part in the mass study.
    """
    roads = QUICK_ROADS if quick else ROADS
    names = experiment_laws(quick)
    laws = [(law, None) for law in names]
    if controller_cmd:
        laws.append((controller, controller_cmd))
    runs = [PlannedRun(road, law, duration=QUICK_DURATION.get(road) if quick else None,
                       command=command)
            for road in roads for law, command in laws]
    nominal = [run for run in runs if run.command is None]
    if quick:
        runs += [PlannedRun('bump', law, 'heavy', QUICK_DURATION['bump'])
                 for law in QUICK_MASS_CONTROLLERS if law in names]
    else:
        runs += [PlannedRun(road, law, mass) for road in roads for mass in MASS_SCHEDULES[1:]
                 for law in names]
    if realistic:
        runs += [replace(run, sensors=REALISTIC_SENSORS) for run in nominal
                 if run.controller != 'passive']
    return runs


def _git_revision() -> str | None:
    """
    Name the checkout's commit, ``-dirty`` when it has uncommitted changes; None outside.

    Asked in the working directory first (``make run`` runs in the checkout; the installed
    package may live outside it), then beside this file.
    """
    for where in (Path.cwd(), Path(__file__).resolve().parent):
        try:
            out = subprocess.run(['git', 'describe', '--always', '--dirty', '--abbrev=10'],
                                 capture_output=True, text=True, timeout=5, cwd=where)
        except (OSError, subprocess.SubprocessError):
            continue
        if out.returncode == 0 and out.stdout.strip():
            return out.stdout.strip()
    return None


def _plain(value):
    """Plain JSON values: numpy scalars as Python ones, NaN and infinities as null."""
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    if hasattr(value, 'item'):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def reference_deviation(run: PlannedRun, scores: dict, gains: dict | None = None) -> float:
    """
    Return the largest difference between the graph run's basic scores and ``simulate``'s.

    ``gains`` are the controller's gains when not those of ``controllers.yaml``.
    """
    scenario = load_scenario(run.scenario)
    if run.duration is not None:
        scenario = replace(scenario, duration=run.duration,
                           score_end=min(scenario.score_end, run.duration))
    loop = loop_settings(measurement={run.controller: 'estimated'}) if run.sensors else None
    reference = score_result(simulate(scenario, run.controller, gains,
                                      mass=None if run.mass == 'nominal' else run.mass,
                                      sensors=run.sensors, loop=loop))
    return max(abs(scores[name] - reference[name]) for name in BASIC_SCORES)


def tuned_gains(path: str | os.PathLike | None) -> dict[str, dict]:
    """
    Return the gains of each controller with a section in ``path``, over controllers.yaml's.

    ``path`` is a gains file as ``suspension tune`` writes it; {} without a file.
    """
    return gains_over_printed(path) if path is not None else {}


def _run_recorded(planned: PlannedRun, bag: Path, tag: str, composed: bool,
                  params: dict):
    """
    Run one planned run on the graph into ``bag``; again if it failed or lost states.

    On a busy machine a run can fail for want of CPU alone: a recorder starved of it loses
    states (:func:`lost_states`), and the graph's own monitor can miss the plant's last
    event when the plant exits first. The run is deterministic, so its bag is removed and
    the run made once more, up to :data:`RECORDING_RETRIES` times (a run that fails for a
    reason of its own fails again, and is reported). Return the last :class:`GraphResult`
    and the bag's record (None when the bag cannot be read).
    """
    for attempt in range(1 + RECORDING_RETRIES):
        result = run_graph(planned.scenario, planned.controller,
                           mass=None if planned.mass == 'nominal' else planned.mass,
                           duration=planned.duration, progress=False, bag=str(bag),
                           sensors=planned.sensors, extra_params={'controller': params},
                           controller_cmd=planned.command,
                           composed=composed and planned.sensors is None
                           and planned.command is None)
        recorded = _recorded(bag)
        lost = lost_states(result, recorded) if result.ok else 0
        if result.ok and not lost:
            return result, recorded
        why = (f'the recorder kept {lost} states fewer than the plant stepped (a busy '
               'machine)' if result.ok else 'the run failed')
        again = attempt < RECORDING_RETRIES
        _say(f'{tag} {planned.label}: {why}' + ('; running it again' if again else ''))
        if again and bag.exists():
            shutil.rmtree(bag)     # the recorder writes a new bag directory
    return result, recorded


def _recorded(bag: Path):
    """Return the bag's record, or None when it cannot be read."""
    try:
        return load_run(bag)
    except (BagError, OSError, ValueError):     # AnalysisError is a BagError
        return None


def _run_all(runs: list[PlannedRun], bags: Path, tuned: dict[str, dict],
             composed: bool) -> tuple[dict[str, float], list[str]]:
    """
    Run every planned graph run into ``bags``; return the deviations and the failed runs.

    A run's deviation is its bag's against ``simulate``: the bag is what the report scores.
    """
    deviations: dict[str, float] = {}
    failed: list[str] = []
    for i, planned in enumerate(runs, 1):
        tic = time.monotonic()
        gains = tuned.get(planned.controller)
        params = {**planned.controller_params,
                  **{f'{planned.controller}.{k}': v for k, v in (gains or {}).items()}}
        result, recorded = _run_recorded(planned, bags / planned.label,
                                         f'[{i:2d}/{len(runs)}]', composed, params)
        if not result.ok or recorded is None:
            failed.append(planned.label)
            _say(f'[{i:2d}/{len(runs)}] {planned.label}: FAILED (exit codes '
                 f'{result.exit_codes}; {", ".join(result.untrusted) or "inputs its own"}; '
                 f'logs in {result.log_dir})')
            continue
        lost = lost_states(result, recorded)
        if lost:    # made again and still short: the scoring below says what it kept
            _say(f'[{i:2d}/{len(runs)}] {planned.label}: its bag lacks {lost} states')
            continue
        scores = score_result(recorded)
        if planned.command:
            check = f'external: {result.record.controller}, no in-process reference'
        else:
            deviations[planned.label] = reference_deviation(planned, scores, gains)
            check = f'bag vs simulate: {deviations[planned.label]:.1e}'
        _say(f'[{i:2d}/{len(runs)}] {planned.label:<24} {time.monotonic() - tic:5.1f} s, '
             f'{result.steps_per_second:6.0f} steps/s, acc_rms '
             f'{scores["acc_rms"]:.4f} m/s^2 ({check})')
    return deviations, failed


def lost_states(result, recorded) -> int:
    """
    Return how many of the plant's states the bag's record lacks (0: it has them all).

    A lockstep run paces the plant by the controller, not the recorder: a recorder starved
    of CPU on a busy machine falls behind by more than its topics' queue and loses states
    (and says so). ``recorded``: the bag's record, None when the bag cannot be read.
    """
    expected = int((result.finished or {}).get('steps', -1)) + 1
    samples = recorded.samples if recorded is not None else 0
    return max(expected - samples, 0)


def _score_all(runs: list[PlannedRun], bags: Path, failed: list[str],
               deviations: dict[str, float]) -> tuple[list, list[dict], list[str]]:
    """
    Score the bags of the runs that did not fail, in plan order, as the report takes them.

    A bag that cannot be scored (samples missing inside the scoring window) is added to
    ``failed`` with its reason, and left out of the tables.
    """
    _say(f'scoring {len(runs) - len(failed)} bags ...')
    paths = [str(bags / r.label) for r in runs if r.label not in failed]   # plan order
    unscored: list[tuple[str, str]] = []
    scored = score_bags(paths, failures=unscored)
    for path, reason in unscored:
        failed.append(f'{Path(path).name} (not scored: {reason})')
        _say(f'not scored: {reason}')
    report_runs, saved, incomplete = [], [], []
    plant = load_plant()
    for score in scored:
        recorded = load_run(score.path)
        label = Path(score.path).name
        expected = int((recorded.meta['finished'] or {}).get('steps', -1)) + 1
        if recorded.samples < expected:
            incomplete.append(f'{label} ({recorded.samples} of {expected} states)')
        mass = (recorded.meta['started'] or {}).get('mass', 'nominal')
        recorded.scores = score.scores
        suffix = REALISTIC_SUFFIX if label.endswith(f'_{REALISTIC_SENSORS}') else ''
        recorded.controller += suffix
        recorded.meta.update(mass_schedule=mass, performance_gains=score.gains,
                             full_run_scores=score.full_run,
                             validity=validity_flags(recorded, plant))
        report_runs.append(recorded)
        saved.append({'label': label, 'scenario': score.scenario,
                      'controller': score.controller + suffix, 'mass': mass,
                      'scores': score.scores, 'full_run_scores': score.full_run,
                      'validity': recorded.meta['validity'],
                      'gains': score.gains,
                      'reference_deviation': deviations.get(label)})
    return report_runs, saved, incomplete


def run_experiment(out: str | os.PathLike = 'results', quick: bool = False,
                   keep_bags: bool = True, composed: bool = True,
                   realistic: bool = False, controller_cmd: str | None = None,
                   controller: str = EXTERNAL,
                   gains_file: str | os.PathLike | None = None, tune: bool = True,
                   atlas: bool = True, scheduler: str | None = None) -> dict:
    """
    Run, score and report the experiment into ``out``; return what was written.

    ``composed``: road, plant and controller in one process on one executor (faster, and
    bit-exact with ``simulate`` as the separate processes are); False: one process each.
    ``controller_cmd`` adds the user's controller to the comparison (:func:`plan`).
    ``gains_file``: run the controllers it has a section for with those gains (set as the
    controller node's parameters), the others with ``controllers.yaml``'s.
    ``tune``: tune every controller and set the tuned gains beside the printed ones;
    ``atlas``: the robustness study, with the tuned gains when tuned (else ``gains_file``'s
    or the printed ones); both on Dask, ``scheduler`` or an embedded cluster
    (:mod:`suspension_sim.app.experiment_stages`).
    """
    # The revision the run starts from: its own output may land inside the checkout.
    revision = _git_revision() or 'unknown'
    tuned = tuned_gains(gains_file)
    if controller_cmd:
        parse_external(controller, controller_cmd)     # refused before any run starts
    out = Path(out)
    bags = out / 'bags'
    if bags.exists():
        shutil.rmtree(bags)      # a previous experiment's bags: this run records anew
    bags.mkdir(parents=True)
    runs = plan(quick, realistic, controller_cmd, controller)
    _say(isolate_run())     # every run of the experiment in one domain of its own
    started = time.monotonic()
    deviations, failed = _run_all(runs, bags, tuned, composed)
    report_runs, saved, incomplete = _score_all(runs, bags, failed, deviations)
    (out / 'scores.json').write_text(json.dumps(_plain(saved), indent=1))
    graph_wall = time.monotonic() - started
    stages = []
    if tune:
        stages.append(tune_stage(out, quick, scheduler))
    if atlas:
        studied = stages[0].gains_file if stages else gains_file
        stages.append(atlas_stage(out, quick, studied, scheduler))
    half_car = half_car_stage(out / HALF_CAR_DIR, quick)
    semi_active = semi_active_stage(
        experiment_laws(quick), tuned_gains(stages[0].gains_file) if tune else tuned,
        out / SEMI_ACTIVE_DIR, **({'roads': SEMI_ACTIVE_QUICK_ROADS} if quick else {}))
    wall = time.monotonic() - started
    worst = max(deviations.values(), default=float('nan'))
    meta = {
        'date': datetime.datetime.now().astimezone().isoformat(timespec='seconds'),
        'machine': f'{platform.machine()}, {os.cpu_count()} cores, Python '
                   f'{platform.python_version()}, {platform.platform()}',
        'command': 'suspension experiment' + (' --quick' if quick else '')
                   + ('' if composed else ' --separate')
                   + (' --realistic' if realistic else '') + f' --out {out}'
                   + (f' --controller-cmd {shlex.quote(controller_cmd)}' if controller_cmd
                      else '')
                   + (f' --gains {gains_file}' if gains_file else '')
                   + ('' if tune else ' --no-tune') + ('' if atlas else ' --no-atlas')
                   + (f' --scheduler {scheduler}' if scheduler else ''),
        'node processes': ('road, plant and controller composed in one process' if composed
                           else 'road, plant and controller as separate processes'),
        'wall time': f'{wall:.0f} s: {len(runs)} graph runs {graph_wall:.0f} s'
                     + ''.join(f', {name} {stage.seconds:.0f} s' for name, stage in zip(
                         ('tune', 'atlas') if tune else ('atlas',), stages))
                     + f', half car {half_car.seconds:.0f} s'
                     + f', semi-active {semi_active.seconds:.0f} s',
        'git revision': revision,
        'graph vs in-process reference': f'largest score difference {worst:.1e}',
    }
    notes = list(REPORT_NOTES)
    if incomplete:
        notes.insert(0, 'INCOMPLETE bags: the recorder kept fewer states than the plant '
                     'stepped; these runs are scored over what it kept, and get no gains '
                     'where their road no longer matches the passive run: '
                     + ', '.join(incomplete))
    if failed:
        notes.insert(0, f'FAILED runs (not in the tables): {", ".join(failed)}')
    summary, sections = _answers_first(stages)
    sections += [semi_active.section, half_car.section]
    written = write_report(out, report_runs, title='TDANNC active suspension: the paper '
                           'experiment on the ROS 2 node graph', notes=notes, meta=meta,
                           sections=sections, summary=summary)
    if not keep_bags:
        shutil.rmtree(bags)
    _say(f'report: {out / "report.md"} and {out / "report.html"} ({wall:.0f} s)')
    return {'runs': len(runs), 'failed': failed, 'deviations': deviations, **written}


def _answers_first(stages: list) -> tuple:
    """
    Return the report's opening answers and its Part 2 sections.

    The answers: the held-out check of the tune stage (every controller tuned, on roads the
    tuner never saw), then the atlas's per-condition answers; the atlas's own section then
    leaves its answers out.
    """
    tuned = next((s for s in stages if isinstance(s, TuneStage)), None)
    atlas = next((s for s in stages if isinstance(s, AtlasStage)), None)
    sections = [tuned.section] if tuned else []
    if atlas is None:
        more = None
    else:
        sections.append(lambda doc: atlas.section(doc, with_answers=False))

        def more(doc):
            atlas.answers_section(doc, heading=3)
    if tuned is not None:
        return answers_section(holdout_answers(tuned.holdout), more), sections
    if more is not None:
        return answers_section([], more), sections
    return None, sections


REPORT_NOTES = (
    'Every run is the ROS 2 node graph in lockstep (road, plant and controller composed '
    'in one process unless `--separate`: see "node processes" above), recorded to an MCAP '
    'bag and scored from the bag; each score is checked against the in-process reference '
    'run (`suspension simulate`).',
    'The verdicts of each road are written by the report code from the scores in the tables '
    'beside them; no verdict is typed in by hand.',
    'The model values, the roads, the control laws and gains, and how the project reads '
    "the paper's defects (printed Gamma, adaptive-law sign, Gamma size, PID error, random-"
    'road units and PSD convention) are in docs/model.md of the project.',
)
