"""
The MPC's solve time against its controller period, and the rate it holds in real time.

Run: ``.venv/bin/python benchmarks/bench_mpc.py [--duration 1] [--rates 100,200,500,1000]
[--horizon-time 0.2] [--candidates 8]``.

Runs the ``mpc`` law in closed loop (``simulate.run``, the plant's 1 kHz loop) on the bump
and on the random road ``random_d`` (where the travel constraint is active), at each MPC
rate in ``--rates`` (each must divide the plant's 1 kHz), with the horizon of
``controllers.yaml`` in steps and with the horizon of ``--horizon-time`` seconds (``H =
rate x time``). Every call of the law's solve (the QP's update, OSQP's warm-started solve
and the fallback) is timed: wall time (``perf_counter``) and the thread's CPU time (wall
time well above it means the solve was preempted by other processes on this shared
machine). Prints per setting the solves, p50 / p99 / max solve time, p99 over the period
and OSQP's failures; then the highest of the rates whose p99 solve time fits in the period,
on the wall clock (what this machine held, with whatever else ran) and on the CPU clock
(the solve's own work), and ``1 / p99`` at the configured horizon and rate: the solve
rate this machine would hold with that QP.
The solve alone is measured; in the ROS graph the node's own work shares the period.

Then the cost of a tuning candidate: ``--candidates`` gain sets of ``mpc`` and of
``mpc_preview`` drawn from ``tune.yaml``'s box (a seeded Latin hypercube), each evaluated
on the tuning roads as the tuner does (one batch), once as the law runs (OSQP only where
the unconstrained optimum breaks a limit) and once with OSQP at every solve (the check
disabled), alternately, three times each (best of): seconds per candidate, their ratio,
the share of solves that needed no solver, and the largest difference in the objective's
comfort ratio between the two.
Nothing is asserted.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import os
import platform
import time

import numpy as np
from suspension_control import mpc, mpc_design
from suspension_control.registry import load_gains
from suspension_sim.evaluation.simulate import run
from suspension_sim.scenario import load_scenario

ROADS = ('bump', 'random_d')


class SolveTimer:
    """Wrap :meth:`suspension_control.mpc.MemberMpc.solve`: each call's wall and CPU time."""

    def __init__(self) -> None:
        self.original = mpc.MemberMpc.solve
        self.wall: list[float] = []
        self.cpu: list[float] = []

    def __enter__(self) -> 'SolveTimer':
        original, wall, cpu = self.original, self.wall, self.cpu

        def timed(member, state, preview):
            start, start_cpu = time.perf_counter(), time.thread_time()
            try:
                return original(member, state, preview)
            finally:
                wall.append(time.perf_counter() - start)
                cpu.append(time.thread_time() - start_cpu)

        mpc.MemberMpc.solve = timed
        return self

    def __exit__(self, *exc) -> None:
        mpc.MemberMpc.solve = self.original


def measure(road: str, duration: float, rate: float, horizon: int) -> dict:
    """Run ``mpc`` on ``road`` for ``duration`` s; return its solve times and failures."""
    scenario = load_scenario(road)
    scenario = replace(scenario, duration=duration, score_end=min(scenario.score_end,
                                                                  duration))
    gains = dict(load_gains('mpc'), rate=rate, horizon=horizon)
    with SolveTimer() as timer:
        start = time.perf_counter()
        result = run(scenario, 'mpc', gains, record_diagnostics=True)
        total = time.perf_counter() - start
    wall, cpu = np.array(timer.wall[1:]), np.array(timer.cpu[1:])  # the first: cold start
    return {'solves': len(timer.wall), 'failures': result.diagnostics[-1]['solver_failures'],
            'p50': float(np.percentile(wall, 50)), 'p99': float(np.percentile(wall, 99)),
            'max': float(wall.max()), 'cpu_p50': float(np.percentile(cpu, 50)),
            'cpu_p99': float(np.percentile(cpu, 99)),
            'run': total, 'steps': len(result['force']) - 1}


def tune_candidates(law: str, count: int) -> dict:
    """Time ``count`` tuning candidates of ``law`` with the unconstrained check and without."""
    from suspension_sim.app.tune import tuning_roads
    from suspension_sim.app.tune_config import load_tune
    from suspension_sim.app.tune_search import Evaluator, latin_hypercube
    from suspension_sim.evaluation.objective import evaluate
    from suspension_sim.params import load_plant

    config = load_tune()
    roads = tuning_roads(config, load_plant())
    evaluator = Evaluator(law, config, roads)
    positions = latin_hypercube(np.random.default_rng(1), count, len(evaluator.ranges))
    candidates = [evaluator.gains(x) for x in positions]
    build, solve = mpc_design.MpcProblem._build, mpc.MemberMpc.solve
    counts = {'solves': 0, 'unconstrained': 0}

    def osqp_always(problem, *args, **kwargs):
        build(problem, *args, **kwargs)
        problem._free_limits = np.full(problem._free_limits.shape, -1.0)   # never kept

    def counted(member, state, preview):
        solve(member, state, preview)
        counts['solves'] += 1
        counts['unconstrained'] += member.problem.last_status == mpc_design.UNCONSTRAINED

    times: dict[str, list[float]] = {'check': [], 'osqp': []}
    unconstrained_share = 0.0
    comfort: dict[str, np.ndarray] = {}
    try:
        mpc.MemberMpc.solve = counted
        for _ in range(3):
            for kind in ('check', 'osqp'):
                mpc_design.MpcProblem._build = osqp_always if kind == 'osqp' else build
                counts.update(solves=0, unconstrained=0)
                start = time.perf_counter()
                comfort[kind] = evaluate(law, candidates, roads)['comfort']
                times[kind].append((time.perf_counter() - start) / count)
                share = counts['unconstrained'] / max(counts['solves'], 1)
                if kind == 'check':
                    unconstrained_share = share
    finally:
        mpc_design.MpcProblem._build, mpc.MemberMpc.solve = build, solve
    return {'check': min(times['check']), 'osqp': min(times['osqp']),
            'share': unconstrained_share,
            'difference': float(np.nanmax(np.abs(comfort['check'] - comfort['osqp'])))}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[1])
    parser.add_argument('--duration', type=float, default=1.0, help='s of each road')
    parser.add_argument('--rates', default='100,200,500,1000', help='MPC rates (Hz)')
    parser.add_argument('--horizon-time', type=float, default=0.2,
                        help='s, the second horizon of each rate')
    parser.add_argument('--candidates', type=int, default=8,
                        help='tuning candidates per law for the cost of a candidate (0: none)')
    args = parser.parse_args(argv)
    rates = [float(r) for r in args.rates.split(',')]
    configured = load_gains('mpc')
    print(f'machine: {platform.node()}, {os.cpu_count()} CPUs, load average '
          f'{" ".join(f"{v:.2f}" for v in os.getloadavg())}')
    print(f'mpc on {", ".join(ROADS)}, {args.duration:g} s each, plant loop 1 kHz; '
          f'configured: horizon {configured["horizon"]} steps at {configured["rate"]:g} Hz')
    print(f'{"road":9s} {"rate Hz":>8s} {"H":>4s} {"period ms":>9s} {"solves":>6s} '
          f'{"p50 ms":>7s} {"p99 ms":>7s} {"max ms":>7s} {"cpu p50":>7s} {"cpu p99":>7s} '
          f'{"p99/T":>6s} {"cpu/T":>6s} '
          f'{"fails":>5s} {"run s":>6s}')
    held: dict[tuple[str, str], list[float]] = {}     # (clock, horizon kind) -> rates
    worst_p99 = {'wall': 0.0, 'CPU': 0.0}
    for rate in rates:
        horizons: dict[int, list[str]] = {}     # one run where the two horizons agree
        for horizon, kind in ((configured['horizon'], 'configured'),
                              (max(1, round(args.horizon_time * rate)),
                               f'{args.horizon_time:g} s')):
            horizons.setdefault(horizon, []).append(kind)
        for horizon, kinds in horizons.items():
            worst = {'wall': 0.0, 'CPU': 0.0}
            for road in ROADS:
                m = measure(road, args.duration, rate, horizon)
                period = 1.0 / rate
                print(f'{road:9s} {rate:8g} {horizon:4d} {period * 1e3:9.2f} {m["solves"]:6d} '
                      f'{m["p50"] * 1e3:7.3f} {m["p99"] * 1e3:7.3f} {m["max"] * 1e3:7.3f} '
                      f'{m["cpu_p50"] * 1e3:7.3f} {m["cpu_p99"] * 1e3:7.3f} '
                      f'{m["p99"] / period:6.2f} {m["cpu_p99"] / period:6.2f} '
                      f'{m["failures"]:5.0f} {m["run"]:6.2f}')
                worst['wall'] = max(worst['wall'], m['p99'] * rate)
                worst['CPU'] = max(worst['CPU'], m['cpu_p99'] * rate)
                if horizon == configured['horizon'] and rate == configured['rate']:
                    worst_p99['wall'] = max(worst_p99['wall'], m['p99'])
                    worst_p99['CPU'] = max(worst_p99['CPU'], m['cpu_p99'])
            for clock, ratio in worst.items():
                for kind in kinds:
                    if ratio <= 1.0:
                        held.setdefault((clock, kind), []).append(rate)
    for kind, label in (('configured', f'horizon {configured["horizon"]} steps'),
                        (f'{args.horizon_time:g} s', f'horizon {args.horizon_time:g} s')):
        for clock in ('wall', 'CPU'):
            rates_held = held.get((clock, kind), [])
            print(f'highest rate held ({label}, p99 {clock} solve time within the period): '
                  + (f'{max(rates_held):g} Hz (held: {", ".join(f"{r:g}" for r in rates_held)}'
                     f' of {args.rates} Hz)' if rates_held else f'none of {args.rates} Hz'))
    for clock, p99 in worst_p99.items():
        if p99 > 0.0:
            print(f'solve rate at the configured horizon and rate, {clock}: 1 / p99 = '
                  f'{1.0 / p99:.0f} Hz (the worse road)')
    for law in ('mpc', 'mpc_preview') if args.candidates > 0 else ():
        m = tune_candidates(law, args.candidates)
        print(f'tune candidate {law}: {m["check"]:.3f} s with the unconstrained check, '
              f'{m["osqp"]:.3f} s with OSQP at every solve ({m["osqp"] / m["check"]:.2f}x), '
              f'{100 * m["share"]:.1f} % of solves unconstrained, largest comfort difference '
              f'{m["difference"]:.1e} ({args.candidates} candidates from tune.yaml, best of 3)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
