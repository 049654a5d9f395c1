"""``suspension plot`` and ``score --window``: figures and scores of any recorded runs."""

import json
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from suspension_msgs_py.config import ConfigError
from suspension_sim.app.cli import main
from suspension_sim.app.plot import parse_window, plot_bags
from suspension_sim.evaluation.scores import welch_psd

BAGS = Path(__file__).resolve().parent.parent / 'bags'
PASSIVE, TDANNC = str(BAGS / 'bump_passive'), str(BAGS / 'bump_tdannc')


def _drawn(path: Path) -> bool:
    """Tell whether the PNG has more than one colour in it (something was drawn)."""
    pixels = matplotlib.image.imread(path)
    return pixels.ndim == 3 and np.ptp(pixels.reshape(-1, pixels.shape[-1]), axis=0).max() > 0


def test_plot_draws_time_psd_and_gains_with_a_passive_bag(tmp_path, capsys):
    assert main(['plot', PASSIVE, TDANNC, '--out', str(tmp_path / 'figs')]) == 0
    names = sorted(p.name for p in (tmp_path / 'figs').iterdir())
    assert names == ['plot_gains.png', 'plot_psd.png', 'plot_time.png']
    assert all(_drawn(tmp_path / 'figs' / name) for name in names)
    assert 'plot_gains.png' in capsys.readouterr().out


def test_plot_without_a_passive_bag_has_no_gains_and_keeps_the_window(tmp_path):
    written = plot_bags([TDANNC], tmp_path, window=(0.5, 2.5))
    assert sorted(Path(p).name for p in written) == ['plot_psd.png', 'plot_time.png']


def test_score_window_sets_the_scoring_window(capsys):
    assert main(['score', TDANNC, '--json']) == 0
    default = json.loads(capsys.readouterr().out)[0]
    assert main(['score', TDANNC, '--json', '--window', '1:3']) == 0
    wide = json.loads(capsys.readouterr().out)[0]
    assert default['score_window'] == [0.0, 1.0] and wide['score_window'] == [1.0, 3.0]
    assert wide['samples'] == 2001 and wide['scores']['acc_rms'] != default['scores']['acc_rms']


@pytest.mark.parametrize('text', ['3', '2:1', 'a:b', '1:-2', ':'])
def test_a_bad_window_is_refused_in_one_line(text, capsys):
    with pytest.raises(ConfigError, match='--window'):
        parse_window(text)
    assert main(['score', TDANNC, '--window', text]) == 2
    assert '--window' in capsys.readouterr().err


def test_psd_integrates_to_the_variance():
    fs = 1000.0
    t = np.arange(10000) / fs
    x = 2.0 * np.sin(2 * np.pi * 5.0 * t) + 0.5
    f, psd = welch_psd(x, fs)
    assert f[np.argmax(psd)] == pytest.approx(5.0, abs=0.5)
    assert np.sum(psd) * (f[1] - f[0]) == pytest.approx(np.var(x), rel=0.02)
