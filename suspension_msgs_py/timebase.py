"""
The time base: integer nanoseconds of sim time, the step and the road grid.

Every stamp is an integer number of nanoseconds of sim time, so a stamp maps back to its
step index exactly. Step ``k`` starts at ``k * step``; the road is sampled on a grid of half
RK4 sub-steps, shared by every runner, so all evaluate the road at the same instants.
"""

from __future__ import annotations

NS_PER_S = 1_000_000_000


def seconds_to_ns(seconds: float) -> int:
    """``seconds`` of sim time as integer nanoseconds (rounded to the nearest)."""
    return int(round(seconds * NS_PER_S))


def grid_interval(step: float, substeps: int) -> float:
    """Spacing (s) of the road grid: half an RK4 sub-step."""
    return step / (2 * substeps)


def step_grid(k: int, substeps: int) -> range:
    """
    Road-grid indices step ``k`` needs: its ``2 * substeps + 1`` RK4 stage instants.

    Sub-step ``j`` of length ``h = step / substeps`` evaluates the road at its start, middle
    and end; consecutive sub-steps, and consecutive steps, share an end point. Grid index
    ``i`` is the instant ``i * grid_interval(step, substeps)``: every runner evaluates the
    road at exactly the same floating-point times.
    """
    first = 2 * substeps * k
    return range(first, first + 2 * substeps + 1)
