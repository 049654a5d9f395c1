"""
What each law loses when only a damper is available: the report's semi-active section.

Most production cars with controlled suspension have a controllable damper, not a force
actuator. Every active law of the experiment runs (``simulate``, the same gains as in the
rest of the report) on three cars: the active one of ``plant.yaml``; the semi-active damper
beside the passive one (``plant_semi_active.yaml``: the passive law is then the same car);
and the damper in place of the passive one (``plant_semi_active_replacing.yaml``: the
layout of a production car, whose passive law is the damper at its soft end). The clip
(``clipped_steps``) counts the samples where the damper could not give the command.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
from pathlib import Path
import sys
import time
from typing import Any, Mapping, Sequence

from suspension_control.base import GainError
from suspension_control.registry import controller_names, gains_over_printed
from suspension_sim.evaluation.report.markup import Document
from suspension_sim.evaluation.scores import score_result
from suspension_sim.evaluation.simulate import run as simulate
from suspension_sim.params import config_dir, load_plant

SEMI_ACTIVE_DIR = 'semi_active'
#: The roads of the section: the bump (an event) and the class D random road.
ROADS = ('bump', 'random_d')
#: The quick experiment's (the test suite's): the bump alone.
SEMI_ACTIVE_QUICK_ROADS = ('bump',)
#: The cars, by the plant file each is read from (in ``config/``).
CARS = {'active': 'plant.yaml', 'beside': 'plant_semi_active.yaml',
        'replacing': 'plant_semi_active_replacing.yaml'}
#: The scores of the tables: comfort, road holding, travel.
SCORES = {'acc_rms': 'm/s^2', 'fdyn_rms': 'N', 'defl_max': 'mm'}


@dataclass
class SemiActiveStage:
    """Every law's scores on each car and road (``None``: the law refused that car)."""

    laws: list[str]
    gains: dict[str, dict]
    roads: list[str]
    results: dict[str, dict[str, dict[str, Any] | None]] = field(default_factory=dict)
    seconds: float = 0.0

    def section(self, doc: Document) -> None:
        """Write the section: per road, each law on the three cars."""
        doc.heading(2, 'Semi-active dampers: what each law loses')
        doc.para(
            'Each law with the gains of the tables above, through a force actuator '
            '(`active`), through a semi-active damper beside the passive one of the car '
            '(`beside`: the damper can only add damping) and through a damper in place of '
            'the passive one (`replacing`, 200-3000 N s/m: the production layout). '
            '`passive` on `replacing` is the damper at its soft end, a softer car than the '
            'passive one. Clipped: the share of the samples where the damper could not give '
            'the command (`passive` asks for 0 N, which a damper in place of the passive one '
            'gives only at rest). Single runs (`simulate`, over each scenario scoring window).')
        given = [law for law in self.laws if law in self.gains]
        if len(given) < len(self.laws):
            doc.para('Gains: the tuned ones (a gains file) for ' + (', '.join(given) or 'none')
                     + '; the printed ones (`controllers.yaml`) for the others.')
        else:
            doc.para('Gains: the tuned ones (a gains file) for every law.')
        for road in self.roads:
            rows = []
            for law in self.laws:
                cells = [law]
                for score in SCORES:
                    cells += [_cell(self.results[road][law].get(car), score) for car in CARS]
                cells += [_share(self.results[road][law].get(car)) for car in CARS
                          if car != 'active']
                rows.append(cells)
            headers = ['law'] + [f'{score} {unit} {car}' for score, unit in SCORES.items()
                                 for car in CARS] \
                + [f'clipped {car}' for car in CARS if car != 'active']
            doc.heading(3, road)
            doc.table(headers, rows)

    def write(self, folder: Path) -> Path:
        """Write ``semi_active.md`` (the section) and ``semi_active.json`` into ``folder``."""
        folder.mkdir(parents=True, exist_ok=True)
        (folder / 'semi_active.json').write_text(json.dumps(
            {'laws': self.laws, 'cars': CARS, 'roads': self.roads, 'gains': self.gains,
             'results': self.results}, indent=1, sort_keys=True))
        doc = Document()
        self.section(doc)
        path = folder / 'semi_active.md'
        path.write_text(doc.markdown())
        return path


def semi_active_stage(laws: Sequence[str], gains: Mapping[str, dict],
                      folder: Path | None = None,
                      roads: Sequence[str] = ROADS) -> SemiActiveStage:
    """
    Run every law of ``laws`` on every road and car; write the section into ``folder``.

    ``gains``: each law's gains where not those of ``controllers.yaml`` (the tuned ones);
    ``roads``: the scenarios (the quick experiment's: the bump alone).
    A law whose gains a car refuses (a design that fails on it) is kept as refused, with
    the reason, not left out.
    """
    started = time.monotonic()
    cars = {car: load_plant(config_dir() / name) for car, name in CARS.items()}
    stage = SemiActiveStage(list(laws), {k: dict(v) for k, v in gains.items()}, list(roads))
    for road in roads:
        stage.results[road] = {}
        for law in laws:
            stage.results[road][law] = {
                car: _one(road, law, gains.get(law), plant) for car, plant in cars.items()}
    stage.seconds = time.monotonic() - started
    if folder is not None:
        stage.write(Path(folder))
    return stage


def cmd_semi_active(args) -> int:
    """``suspension semi-active``: the report's semi-active section alone, into ``--out``."""
    laws = [law for law in controller_names() if not args.controller
            or law in args.controller]
    unknown = sorted(set(args.controller or ()) - set(controller_names()))
    if unknown:
        print(f'semi-active: unknown controller {", ".join(unknown)} (known: '
              f'{", ".join(controller_names())})', file=sys.stderr)
        return 2
    gains = gains_over_printed(args.gains) if args.gains else {}
    stage = semi_active_stage(laws, gains, Path(args.out),
                              **({'roads': SEMI_ACTIVE_QUICK_ROADS} if args.quick else {}))
    print(f'semi-active: {len(laws)} laws on {len(stage.roads)} roads in '
          f'{stage.seconds:.0f} s: {Path(args.out) / "semi_active.md"}', file=sys.stderr)
    return 0


def _one(road: str, law: str, gains: Mapping | None, plant) -> dict[str, Any]:
    """Return one run's scores and its clipped share, or the reason the law refused."""
    try:
        record = simulate(road, law, gains, plant=plant)
    except GainError as exc:
        return {'refused': str(exc)}
    scores = score_result(record)
    steps = len(record.t)
    return {**{name: scores[name] for name in SCORES},
            'clipped_share': record.counts['clipped_steps'] / steps}


def _cell(result: Mapping[str, Any] | None, score: str) -> str:
    if not result or 'refused' in result:
        return 'refused'
    value = result[score]
    if score == 'defl_max':
        return f'{value * 1e3:.1f}'     # m -> mm
    return f'{value:.1f}' if score == 'fdyn_rms' else f'{value:.3f}'


def _share(result: Mapping[str, Any] | None) -> str:
    if not result or 'refused' in result:
        return 'refused'
    return f'{100 * result["clipped_share"]:.0f} %'
