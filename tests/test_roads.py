"""Road profiles: shapes, determinism and the ISO 8608 spectrum of the random road."""

import math

import numpy as np
from numpy.testing import assert_allclose
import pytest
from scipy.signal import welch
from suspension_sim.roads import BumpRoad, iso_class_gq, IsoRandomRoad, SineRoad
from suspension_sim.scenario import load_scenario, scenario_names

SPEED = 20.0
FS = 1000.0


def test_bump_shape_height_and_velocity():
    road = BumpRoad(0.015, 2.0, 10.0)
    assert road(-0.01) == (0.0, 0.0)
    assert road(0.25) == (0.0, 0.0)
    height, velocity = road(0.1)
    assert_allclose(height, 0.03)          # the top of the bump: 2 h
    assert_allclose(velocity, 0.0, atol=1e-15)
    t = np.linspace(0.0, 0.2, 2001)
    heights, velocities = road.evaluate(t)
    assert_allclose(np.gradient(heights, t)[1:-1], velocities[1:-1], atol=1e-3)


def test_plus25_scenario_scales_the_bump():
    base = load_scenario('bump').road
    high = load_scenario('bump_plus25').road
    assert_allclose(high(0.1)[0], 1.25 * base(0.1)[0])


def test_sine_road():
    road = SineRoad(0.006, 1.0)
    assert_allclose(road(0.25), (0.006, 0.0), atol=1e-15)
    assert_allclose(road(0.0), (0.0, 0.006 * 2 * math.pi))


def test_iso_class_values():
    assert iso_class_gq('A') == pytest.approx(16e-6)
    assert iso_class_gq('D') == pytest.approx(1024e-6)
    assert iso_class_gq('H') == pytest.approx(262144e-6)
    with pytest.raises(ValueError):
        iso_class_gq('J')


def test_random_road_is_seeded_and_independent_of_query_order():
    a = IsoRandomRoad(iso_class_gq('D'), SPEED, seed=1)
    b = IsoRandomRoad(iso_class_gq('D'), SPEED, seed=1)
    c = IsoRandomRoad(iso_class_gq('D'), SPEED, seed=2)
    late = b(9.3217)               # b is queried far ahead first
    forward = [a(t) for t in np.arange(0.0, 9.5, 0.0005)]
    assert a(9.3217) == late
    assert forward == [b(t) for t in np.arange(0.0, 9.5, 0.0005)]
    assert a(5.0) != c(5.0)


def test_random_road_velocity_is_the_slope_of_its_height():
    road = IsoRandomRoad(iso_class_gq('D'), SPEED, seed=3)
    for t0 in (0.0, 0.010, 1.5):            # each t0 is a grid point (1 ms grid)
        h0, v0 = road(t0 + 0.0002)
        h1, v1 = road(t0 + 0.0007)
        assert v0 == v1                       # same grid segment: constant slope
        assert_allclose((h1 - h0) / 0.0005, v0, rtol=1e-9)
    assert road(0.0)[0] == 0.0                # starts flat, like the plant


def spatial_psd(road, duration):
    heights = road.grid(duration)
    f, pxx = welch(heights, fs=1.0 / road.sample_interval, nperseg=2 ** 15)
    return f / road.speed, pxx * road.speed   # one-sided, per cycle/m: n = f / v, G(n) = G(f) v


def band_ratios_db(n, g, target, edges):
    ratios = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        band = (n >= lo) & (n < hi)
        assert band.sum() >= 3
        ratios.append(10 * np.log10(np.mean(g[band]) / np.mean(target(n[band]))))
    return np.array(ratios)


@pytest.mark.parametrize('road_class', ['A', 'D', 'H'])
def test_random_road_spectrum_matches_iso8608(road_class):
    gq = iso_class_gq(road_class)
    road = IsoRandomRoad(gq, SPEED, seed=11)
    n, g = spatial_psd(road, 1500.0)
    edges = np.geomspace(0.05, 2.0, 13)

    def iso(n):
        return gq * (n / 0.1) ** -2

    ratios = band_ratios_db(n, g, iso, edges)
    assert np.all(np.abs(ratios) < 3.0), ratios
    # Tighter against the model's own target (which includes the n00 roll-off).
    assert np.all(np.abs(band_ratios_db(n, g, road.target_psd, edges)) < 1.0)


def test_two_sided_noise_convention_is_three_db_high():
    gq = iso_class_gq('D')
    one = IsoRandomRoad(gq, SPEED, seed=5)
    two = IsoRandomRoad(gq, SPEED, seed=5, noise_convention='two_sided')
    assert_allclose(two.grid(10.0), math.sqrt(2.0) * one.grid(10.0))
    n, g = spatial_psd(two, 1500.0)
    ratios = band_ratios_db(n, g, lambda n: gq * (n / 0.1) ** -2, np.geomspace(0.2, 2.0, 6))
    assert_allclose(ratios, 3.0, atol=1.0)


def test_every_paper_scenario_exists_and_loads():
    assert {'bump', 'bump_plus25', 'sine', 'random_d'} <= set(scenario_names())
    bump = load_scenario('bump')
    assert (bump.duration, bump.score_start, bump.score_end) == (3.0, 0.0, 1.0)
    random_d = load_scenario('random_d')
    assert random_d.road.gq == pytest.approx(1024e-6)
    assert random_d.road.seed == 1
    assert (random_d.duration, random_d.score_end) == (10.0, 10.0)
    assert load_scenario('sine').duration == 10.0


def _reference_grid(road, points):
    # The AR(1) recursion of the road drawn in one go, from one generator: what the road
    # gives however it is queried and however many of its blocks it keeps.
    normals = np.random.default_rng(road.seed).standard_normal(
        -(-points // road.BLOCK) * road.BLOCK) * road._sigma
    grid, x = [0.0], 0.0
    for e in normals.tolist():
        x = road._phi * x + e
        grid.append(x)
    return np.array(grid[:points])


def test_a_long_random_road_keeps_a_fixed_memory_and_redraws_old_blocks_exactly():
    road = IsoRandomRoad(iso_class_gq('C'), SPEED, seed=4)
    road.KEPT = 3       # a small window: most queries below redraw evicted blocks
    blocks = 12
    reference = _reference_grid(road, blocks * road.BLOCK + 1)
    interval = road.sample_interval
    times = np.arange(blocks * road.BLOCK) * interval * 0.999 + 0.3 * interval
    heights, _ = road.evaluate(times)                           # forward, all blocks
    assert len(road._blocks) == road.KEPT
    position = times / interval
    segment = np.maximum(np.ceil(position - 1e-9) - 1, 0).astype(int)
    expected = reference[segment] + (reference[segment + 1] - reference[segment]) / interval \
        * (times - segment * interval)
    assert np.array_equal(heights, expected)
    # Scalar queries back and forth over evicted blocks give the same bits.
    for t in (times[5], times[-3], times[road.BLOCK + 7], times[2 * road.BLOCK - 1], 0.0):
        height, velocity = road(float(t))
        arrays = road.evaluate([t])
        assert (height, velocity) == (float(arrays[0][0]), float(arrays[1][0]))
    assert len(road._blocks) <= road.KEPT
    assert np.array_equal(road.grid(blocks * road.BLOCK * interval), reference[
        :blocks * road.BLOCK + 1])
