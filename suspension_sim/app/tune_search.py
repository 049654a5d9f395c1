"""
The search of ``suspension tune``: swarms of gain sets under constraints (pymoo).

Each swarm seed of ``tune.yaml`` runs its own pymoo algorithm (PSO; NSGA-II for the
Pareto front) through pymoo's ask-and-tell interface. The seeds advance in lockstep, so
that one generation of every live seed is one batch of runs (numpy's per-call cost is
shared). A candidate is a position in ``[0, 1]^d``, one axis per searched gain (log or
linear, :class:`~suspension_sim.app.tune_config.GainRange`); its objective and
constraints are those of :mod:`suspension_sim.evaluation.objective`, handed to pymoo as
``F`` and ``G`` so that pymoo ranks feasibility first.

A seed stops when it has stalled (no relative improvement of its best candidate by more
than ``stall.tolerance`` for ``stall.generations`` generations) or when it has used the
budget (``generations``), which is the same for every controller.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, Callable, Sequence

import numpy as np
from suspension_control.registry import load_gains
from suspension_sim.app.tune_config import TuneConfig
from suspension_sim.evaluation.objective import (better, evaluate, objective,
                                                 pareto_objectives, RoadSet, total_violation)

#: A gain this close to an edge of its box (as a fraction of the box, on its scale) is
#: flagged: the box, not the law, may have chosen it.
EDGE = 0.01


@dataclass
class SeedRun:
    """
    One swarm seed's search.

    ``history``: after each generation, ``(evaluations, J, CV)`` of the seed's best
    candidate so far (feasibility first); ``x``, ``value`` and ``cv``: that candidate's
    position, J and total violation at the end; ``stalled``: it stopped before the budget.
    """

    seed: int
    history: list[tuple[int, float, float]] = field(default_factory=list)
    x: list[float] = field(default_factory=list)
    value: float = math.inf
    cv: float = math.inf
    generations: int = 0
    stalled: bool = False
    front: list[dict[str, float]] = field(default_factory=list)

    @property
    def evaluations(self) -> int:
        """Return the gain sets this seed evaluated."""
        return self.history[-1][0] if self.history else 0


class Evaluator:
    """Positions in ``[0, 1]^d`` to gain sets, and batches of them to ``F`` and ``G``."""

    def __init__(self, controller: str, config: TuneConfig, roads: RoadSet,
                 pareto: bool = False) -> None:
        self.controller, self.config, self.roads, self.pareto = controller, config, roads, pareto
        self.ranges = config.space[controller]
        self.base = load_gains(controller)
        self._cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def gains(self, x: Sequence[float]) -> dict[str, Any]:
        """Return the gain set at position ``x`` (the printed gains elsewhere)."""
        gains = dict(self.base)
        gains.update({r.name: r.value(u) for r, u in zip(self.ranges, x)})
        return gains

    def position(self, gains: dict[str, Any]) -> np.ndarray:
        """Return the position of ``gains`` (clipped into the box)."""
        return np.array([r.position(gains[r.name]) for r in self.ranges])

    def at_edge(self, x: Sequence[float]) -> list[str]:
        """Return the gains of ``x`` within :data:`EDGE` of their box's edges."""
        return [r.name for r, u in zip(self.ranges, x) if u <= EDGE or u >= 1.0 - EDGE]

    def evaluation(self, candidates: Sequence[dict[str, Any]]) -> dict[str, Any]:
        """Return :func:`~suspension_sim.evaluation.objective.evaluate` of gain sets."""
        return evaluate(self.controller, candidates, self.roads)

    def values(self, evaluation: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        """Return pymoo's ``F`` and ``G`` of an evaluation."""
        if self.pareto:
            return pareto_objectives(evaluation, self.config.failure_value)
        value, limits = objective(evaluation, self.config.failure_value)
        return value[:, None], limits

    def prepare(self, positions: np.ndarray) -> None:
        """Evaluate every new row of ``positions`` in one batch, for :meth:`lookup`."""
        # Seeds may ask for the same position (the printed gains start every swarm).
        unique = list({x.tobytes(): x for x in positions}.values())
        f, g = self.values(self.evaluation([self.gains(x) for x in unique]))
        self._cache = {x.tobytes(): (f[i], g[i]) for i, x in enumerate(unique)}

    def lookup(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return ``F`` and ``G`` of rows :meth:`prepare` evaluated."""
        rows = [self._cache[x.tobytes()] for x in positions]
        return np.array([r[0] for r in rows]), np.array([r[1] for r in rows])


def latin_hypercube(rng: np.random.Generator, count: int, dims: int) -> np.ndarray:
    """``count`` points in [0, 1]^dims, one per stratum of every axis (seeded)."""
    strata = np.array([rng.permutation(count) for _ in range(dims)]).T
    return (strata + rng.random((count, dims))) / count


def _algorithm(config: TuneConfig, pareto: bool, initial: np.ndarray):
    # pymoo is imported here: only tune needs it, and it takes a while to import.
    if pareto:
        from pymoo.algorithms.moo.nsga2 import NSGA2

        return NSGA2(pop_size=config.population, sampling=initial)
    from pymoo.algorithms.soo.nonconvex.pso import PSO

    return PSO(pop_size=config.population, sampling=initial, w=config.pso['w'],
               c1=config.pso['c1'], c2=config.pso['c2'], adaptive=config.pso['adaptive'])


def _improved(new: tuple[float, float], old: tuple[float, float], tolerance: float) -> bool:
    """Return True when the best ``(J, CV)`` moved by more than ``tolerance`` (relative)."""
    (value, cv), (old_value, old_cv) = new, old
    if not math.isfinite(old_value) or not math.isfinite(old_cv):
        return math.isfinite(value)   # the first candidate that has a value at all
    if cv <= 0.0 < old_cv:
        return True
    if cv <= 0.0:
        return old_value - value > tolerance * abs(old_value)
    return old_cv - cv > tolerance * old_cv


def run_swarms(evaluator: Evaluator, seeds: Sequence[int], stall: bool = True,
               on_generation: Callable[[int], None] | None = None) -> list[SeedRun]:
    """
    Run one swarm per seed in lockstep until each has stalled or used the budget.

    Every seed starts from a Latin hypercube of its own, with the printed gains (clipped
    into the box) as its first particle. ``stall=False`` runs the whole budget (the
    Pareto front). ``on_generation`` is called with the number of gain sets evaluated.
    """
    from pymoo.core.problem import Problem

    config, dims = evaluator.config, len(evaluator.ranges)

    class GainProblem(Problem):
        def _evaluate(self, x, out, *args, **kwargs):
            out['F'], out['G'] = evaluator.lookup(np.asarray(x))

    objectives = 2 if evaluator.pareto else 1
    constraints = 3 if evaluator.pareto else 4
    problem = GainProblem(n_var=dims, n_obj=objectives, n_ieq_constr=constraints,
                          xl=0.0, xu=1.0)
    printed = evaluator.position(load_gains(evaluator.controller))
    runs, algorithms, reference = [], [], []
    for seed in seeds:
        initial = latin_hypercube(np.random.default_rng(seed), config.population, dims)
        initial[0] = printed
        algorithm = _algorithm(config, evaluator.pareto, initial)
        algorithm.setup(problem, termination=('n_gen', config.generations), seed=seed,
                        verbose=False)
        algorithms.append(algorithm)
        runs.append(SeedRun(seed))
        reference.append((math.inf, math.inf, 0))
    live = list(range(len(seeds)))
    for generation in range(1, config.generations + 1):
        asked = {i: algorithms[i].ask() for i in live}
        evaluator.prepare(np.vstack([asked[i].get('X') for i in live]))
        for i in live:
            algorithms[i].evaluator.eval(problem, asked[i])
            algorithms[i].tell(infills=asked[i])
            _record(runs[i], asked[i], generation, config.population)
            best = (runs[i].value, runs[i].cv)
            if _improved(best, reference[i][:2], config.stall_tolerance):
                reference[i] = (*best, generation)
            elif stall and generation - reference[i][2] >= config.stall_generations:
                runs[i].stalled = True
        if on_generation is not None:
            on_generation(len(live) * config.population)
        live = [i for i in live if not runs[i].stalled]
        if not live:
            break
    if evaluator.pareto:
        for run, algorithm in zip(runs, algorithms):
            run.front = _front(evaluator, algorithm)
    return runs


def _record(run: SeedRun, population, generation: int, size: int) -> None:
    """Keep the seed's best candidate so far (feasibility first) and its history."""
    values, limits, xs = population.get('F'), population.get('G'), population.get('X')
    cvs = total_violation(limits)
    for value, cv, x in zip(values[:, 0], cvs, xs):
        if better(float(value), float(cv), run.value, run.cv):
            run.value, run.cv, run.x = float(value), float(cv), [float(u) for u in x]
    run.generations = generation
    run.history.append((generation * size, run.value, run.cv))


def _front(evaluator: Evaluator, algorithm) -> list[dict[str, float]]:
    """Return the feasible non-dominated candidates of a finished NSGA-II, by comfort."""
    points = []
    for individual in algorithm.opt:
        if total_violation(individual.G) > 0:
            continue
        comfort, holding = (float(v) for v in individual.F)
        points.append(dict(evaluator.gains(individual.X), comfort=comfort,
                           road_holding=holding))
    return sorted(points, key=lambda p: p['comfort'])


__all__ = ['EDGE', 'Evaluator', 'SeedRun', 'latin_hypercube', 'run_swarms']
