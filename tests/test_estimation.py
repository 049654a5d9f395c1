"""The estimator's error against the truth on each road: the table of docs/sensors.md."""

import pytest
from suspension_sim.evaluation.estimation import road_errors

#: docs/sensors.md, "The estimator": TDC reading its estimates behind the realistic sensors;
#: rms error and rms truth over the scoring window, position in mm and velocity in mm/s.
README_TABLE = {
    'bump': (5.31, 3.32, 10.4, 12.2),
    'bump_plus25': (6.68, 4.34, 13.1, 15.6),
    'sine': (3.45, 2.54, 7.20, 9.28),
    'random_d': (42.6, 49.2, 68.6, 122.0),
}


def test_readme_estimator_errors_are_what_the_runs_give():
    errors = road_errors('tdc', 'realistic')
    for road, expected in README_TABLE.items():
        e = errors[road]
        got = (e['position_error'], e['position_rms'], e['velocity_error'], e['velocity_rms'])
        assert [1e3 * v for v in got] == pytest.approx(expected, rel=6e-3), road
