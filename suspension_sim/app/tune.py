"""
``suspension tune``: tune a controller's gains by particle swarm, as the paper did.

Each candidate gain set runs every road of ``tune.yaml`` in the batched simulator (a whole
generation is one batch), scored by :mod:`suspension_sim.evaluation.objective`. The swarm
is pymoo's PSO (``--pareto``: NSGA-II on comfort, travel and tire load) over the box of
``tune.yaml``, searched in [0, 1] per gain (log or linear). Every controller gets the same
budget, swarm size, roads and seed, and its printed gains as one particle of the initial
swarm, so the comparison is between laws rather than between tunings.

Output (``--out DIR``): ``gains.yaml`` (a ``controllers.yaml`` section per tuned controller,
accepted by ``suspension simulate --gains`` and ``suspension graph --gains``),
``convergence.png``, ``tune.md`` (the tuned against the printed gains, per road) and
``tune.json``; with ``--pareto`` also ``pareto_<controller>.csv``.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field, replace
import json
import math
import os
from pathlib import Path
import time
from typing import Any, Callable, Sequence

import numpy as np
from suspension_control.registry import controller_names, load_gains
from suspension_msgs_py.config import ConfigError
from suspension_sim.app.progress import Progress
from suspension_sim.app.tune_config import load_tune, TuneConfig
from suspension_sim.evaluation.objective import (evaluate, objective, OBJECTIVES,
                                                 pareto_objectives, road_set, RoadSet)
from suspension_sim.evaluation.report.markup import Document
from suspension_sim.evaluation.report.tuned import tune_tables
from suspension_sim.params import load_plant, PlantParams
from suspension_sim.scenario import load_scenario
import yaml


@dataclass
class TuneResult:
    """The outcome of tuning one controller."""

    controller: str
    objective: str
    evaluations: int
    seconds: float
    printed: dict[str, Any]
    gains: dict[str, Any]
    printed_value: float
    tuned_value: float
    printed_ratios: dict[str, list[float]]
    tuned_ratios: dict[str, list[float]]
    history: list[tuple[int, float]] = field(default_factory=list)
    front: list[dict[str, float]] = field(default_factory=list)


def latin_hypercube(rng: np.random.Generator, count: int, dims: int) -> np.ndarray:
    """``count`` points in [0, 1]^dims, one per stratum of every axis (seeded)."""
    strata = np.array([rng.permutation(count) for _ in range(dims)]).T
    return (strata + rng.random((count, dims))) / count


class Evaluator:
    """Candidate positions in [0, 1]^d to objective values, with the history kept."""

    def __init__(self, controller: str, config: TuneConfig, roads: RoadSet,
                 plant: PlantParams, kind: str, pareto: bool,
                 progress: Progress | None) -> None:
        self.controller, self.config, self.roads = controller, config, roads
        self.plant, self.kind, self.pareto = plant, kind, pareto
        self.ranges = config.space[controller]
        self.base = load_gains(controller)
        self.progress = progress
        self.count = 0
        self.best = math.inf
        self.best_ratios: dict[str, np.ndarray] = {}
        self.history: list[tuple[int, float]] = []
        # The printed gains ride along with the first generation (not counted).
        self.printed = load_gains(controller)
        self.printed_ratios: dict[str, np.ndarray] = {}

    def gains(self, x: Sequence[float]) -> dict[str, Any]:
        gains = dict(self.base)
        gains.update({r.name: r.value(u) for r, u in zip(self.ranges, x)})
        return gains

    def ratios(self, candidates: Sequence[dict]) -> dict[str, np.ndarray]:
        return evaluate(self.controller, candidates, self.roads, self.plant,
                        self.config.tire_check)

    def scalar(self, ratios: dict[str, np.ndarray]) -> np.ndarray:
        return objective(ratios, self.roads, self.config.penalty, self.config.failure_value,
                         self.kind)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        candidates = [self.gains(row) for row in x]
        extra = [] if self.printed_ratios else [self.printed]
        ratios = self.ratios(candidates + extra)
        if extra:
            self.printed_ratios = {k: v[-1:] for k, v in ratios.items()}
            ratios = {k: v[:len(x)] for k, v in ratios.items()}
        values = self.scalar(ratios)
        self.count += len(x)
        best = int(np.argmin(values))
        if values[best] < self.best:
            self.best = float(values[best])
            self.best_ratios = {k: v[best:best + 1] for k, v in ratios.items()}
        self.history.append((self.count, self.best))
        if self.progress is not None:
            self.progress.advance(len(x), f'best {self.best:.4g}')
        if self.pareto:
            return pareto_objectives(ratios, self.roads, self.config.failure_value)
        return values


def _algorithm(config: TuneConfig, pareto: bool, initial: np.ndarray):
    # pymoo is imported here: only tune needs it, and it takes a while to import.
    if pareto:
        from pymoo.algorithms.moo.nsga2 import NSGA2

        return NSGA2(pop_size=config.population, sampling=initial)
    from pymoo.algorithms.soo.nonconvex.pso import PSO

    return PSO(pop_size=config.population, sampling=initial, w=config.pso['w'],
               c1=config.pso['c1'], c2=config.pso['c2'], adaptive=config.pso['adaptive'])


def _minimize(evaluator: Evaluator, config: TuneConfig, pareto: bool, generations: int):
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    class GainProblem(Problem):
        def _evaluate(self, x, out, *args, **kwargs):
            out['F'] = evaluator(x)

    dims = len(evaluator.ranges)
    problem = GainProblem(n_var=dims, n_obj=3 if pareto else 1, xl=0.0, xu=1.0)
    rng = np.random.default_rng(config.seed)
    initial = latin_hypercube(rng, config.population, dims)
    printed = load_gains(evaluator.controller)
    initial[0] = [r.position(printed[r.name]) for r in evaluator.ranges]
    return minimize(problem, _algorithm(config, pareto, initial), ('n_gen', generations),
                    seed=config.seed, verbose=False)


def _pick(evaluator: Evaluator, result, pareto: bool) -> tuple[np.ndarray, list[dict]]:
    """Return the chosen position and, for a Pareto run, the front (feasible best comfort)."""
    if not pareto:
        return np.atleast_2d(result.X)[0], []
    xs, fs = np.atleast_2d(result.X), np.atleast_2d(result.F)
    front = [dict(evaluator.gains(x), comfort=float(f[0]), travel=float(f[1]),
                  tire=float(f[2])) for x, f in zip(xs, fs)]
    feasible = (fs[:, 1] <= 1.0) & (fs[:, 2] <= 1.0)
    scores = np.where(feasible, fs[:, 0], np.inf)
    best = int(np.argmin(scores)) if feasible.any() else int(np.argmin(fs[:, 0]))
    return xs[best], front


def tune_controller(controller: str, config: TuneConfig, kind: str = 'comfort',
                    pareto: bool = False, plant: PlantParams | None = None,
                    roads: RoadSet | None = None, show_progress: bool = True) -> TuneResult:
    """Tune one controller with ``config``'s budget, swarm and seed (see the module)."""
    if kind not in OBJECTIVES:
        raise ConfigError(f'--objective {kind!r}: must be one of {", ".join(OBJECTIVES)}')
    plant = plant or load_plant()
    roads = roads or road_set(config.roads, config.road_weights, plant)
    printed = load_gains(controller)
    start = time.monotonic()
    generations = max(config.budget // config.population, 1)
    progress = Progress(f'tune {controller}', generations * config.population,
                        'evaluations') if show_progress else None
    evaluator = Evaluator(controller, config, roads, plant, kind, pareto, progress)
    if not evaluator.ranges:  # nothing to tune (passive)
        printed_ratios = tuned_ratios = evaluator.ratios([printed])
        gains, front = printed, []
    else:
        result = _minimize(evaluator, config, pareto, generations)
        x, front = _pick(evaluator, result, pareto)
        gains = evaluator.gains(x)
        printed_ratios = evaluator.printed_ratios
        # PSO reports the best position it evaluated, whose ratios the evaluator kept; a
        # Pareto pick is another point of the front, evaluated once more.
        tuned_ratios = evaluator.ratios([gains]) if pareto else evaluator.best_ratios
    printed_value = float(evaluator.scalar(printed_ratios)[0])
    tuned_value = float(evaluator.scalar(tuned_ratios)[0])

    def per_road(ratios):
        return {k: [float(v) for v in ratios[k][0]] for k in ('comfort', 'travel', 'tire')}

    return TuneResult(controller, kind, evaluator.count, time.monotonic() - start, printed,
                      gains, printed_value, tuned_value, per_road(printed_ratios),
                      per_road(tuned_ratios), evaluator.history, front)


def _plain(value: Any) -> Any:
    """Gains as YAML-friendly Python values (tuples to lists, numpy to float)."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value)
    return value


def write_gains(results: Sequence[TuneResult], path: Path) -> None:
    """``gains.yaml``: one ``controllers.yaml`` section per tuned controller."""
    lines = ['# Gains tuned by suspension tune (a controllers.yaml section per controller);',
             '# use with: suspension simulate --controller NAME --gains FILE.']
    for r in results:
        lines.append(f'# {r.controller}: {r.objective} objective {r.tuned_value:.6g} '
                     f'(printed gains {r.printed_value:.6g}), {r.evaluations} evaluations')
    document = {r.controller: {k: _plain(v) for k, v in r.gains.items()} for r in results}
    path.write_text('\n'.join(lines) + '\n' + yaml.safe_dump(document, sort_keys=False))


def write_convergence(results: Sequence[TuneResult], path: Path) -> None:
    """Return the best objective against evaluations, one line per controller."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    for r in results:
        if not r.history:
            continue
        counts, best = zip(*r.history)
        line, = ax.step(counts, best, where='post', label=f'{r.controller} (tuned)')
        ax.axhline(r.printed_value, color=line.get_color(), linestyle=':', linewidth=1.0)
    ax.set_xlabel('evaluations (gain sets, each over every road)')
    ax.set_ylabel(f'best {results[0].objective} objective (dotted: printed gains)')
    ax.set_yscale('log')
    ax.grid(True, which='both', alpha=0.3)
    if any(r.history for r in results):
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def tune_markdown(results: Sequence[TuneResult], roads: Sequence[str]) -> str:
    """Return the tuned against the printed gains: objective, then per-road comfort ratios."""
    doc = Document()
    doc.heading(2, 'Tuned gains against the printed ones')
    doc.para(f'PSO (pymoo), the same budget and seed for every controller; objective '
             f'`{results[0].objective}` (lower is better; comfort ratio 1 = passive).')
    tune_tables(doc, results, roads)
    return doc.markdown()


def write_outputs(results: Sequence[TuneResult], config: TuneConfig, out: Path) -> list[Path]:
    """Every output file of a tune run into ``out``; returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = {name: out / name for name in ('gains.yaml', 'convergence.png', 'tune.md',
                                           'tune.json')}
    write_gains(results, paths['gains.yaml'])
    write_convergence(results, paths['convergence.png'])
    paths['tune.md'].write_text(tune_markdown(results, config.roads))
    document = {'roads': list(config.roads), 'road_weights': list(config.road_weights),
                'seed': config.seed, 'population': config.population,
                'results': [{**r.__dict__, 'printed': _plain(r.printed),
                             'gains': _plain(r.gains)} for r in results]}
    paths['tune.json'].write_text(json.dumps(document, indent=2, default=_plain))
    written = list(paths.values())
    for r in results:
        if r.front:
            front = out / f'pareto_{r.controller}.csv'
            keys = list(r.front[0])
            rows = [','.join(keys)] + [','.join(str(_plain(p[k])) for k in keys)
                                       for p in r.front]
            front.write_text('\n'.join(rows) + '\n')
            written.append(front)
    return written


def _config(args: argparse.Namespace) -> TuneConfig:
    """``tune.yaml`` with the command line's overrides (checked like the file)."""
    config = load_tune(args.config)
    changes: dict[str, Any] = {}
    if args.roads:
        roads = tuple(r.strip() for r in args.roads.split(',') if r.strip())
        changes.update(roads=roads, road_weights=(1.0,) * len(roads))
    for name in ('budget', 'population', 'seed'):
        value = getattr(args, name)
        if value is not None:
            if value < (4 if name == 'population' else 0 if name == 'seed' else 1):
                raise ConfigError(f'--{name} {value}: too small')
            changes[name] = value
    config = replace(config, **changes)
    for road in config.roads:
        load_scenario(road)  # an unknown road is refused by name
    return config


def cmd_tune(args: argparse.Namespace) -> int:
    names = controller_names() if args.controller == 'all' else [args.controller]
    for name in names:
        load_gains(name)  # an unknown controller is refused by name
    config = _config(args)
    plant = load_plant()
    roads = road_set(config.roads, config.road_weights, plant)
    results = [tune_controller(name, config, args.objective, args.pareto, plant, roads)
               for name in names]
    written = write_outputs(results, config, Path(args.out))
    print(tune_markdown(results, config.roads))
    print(f"wrote {', '.join(str(p) for p in written)}")
    return 0


def add_parser(commands: Any, handler: Callable | None = None) -> argparse.ArgumentParser:
    """Register ``suspension tune`` on the CLI's subcommands."""
    tune = commands.add_parser(
        'tune', help='tune controller gains by particle swarm (pymoo) over the paper roads')
    tune.add_argument('--controller', required=True,
                      help=f'one of {", ".join(controller_names())}, or all (the same budget '
                           'and seed for each)')
    tune.add_argument('--roads', default=None, metavar='NAME[,NAME]',
                      help='scenarios to tune on, equally weighted (default: tune.yaml)')
    tune.add_argument('--objective', default='comfort', choices=OBJECTIVES,
                      help='weighted rms body acceleration (comfort, default) or dynamic '
                           'tire load (road_holding), with the eqs. 9-10 penalties')
    tune.add_argument('--budget', type=int, default=None, metavar='EVALS',
                      help='gain sets evaluated per controller (default: tune.yaml)')
    tune.add_argument('--population', type=int, default=None,
                      help='swarm size (default: tune.yaml)')
    tune.add_argument('--seed', type=int, default=None, help='swarm seed (default: tune.yaml)')
    tune.add_argument('--pareto', action='store_true',
                      help='NSGA-II front of comfort / travel / tire load instead of PSO')
    tune.add_argument('--config', default=None, metavar='FILE',
                      help='tune settings (default: config/tune.yaml)')
    tune.add_argument('--out', default=os.path.join('results', 'tune'), metavar='DIR',
                      help='output folder (default: results/tune)')
    tune.set_defaults(handler=handler or cmd_tune)
    return tune
