"""
Bags that stand alone: the run's configuration travels in the bag.

A graph run on a scenario file of the user's own is recorded, the file is deleted, and the
bag is scored, plotted and described from what it carries; its scores equal the graph's
own. The configuration survives a recorder killed mid-run (``bag repair`` keeps it), and
a bag recorded before bags carried one is scored from the configuration folder, saying so.
"""

from pathlib import Path
import shutil
import sys

from older_bags import user_scenario, without_run_config
import pytest
from suspension_msgs_py.bag import BagReader, BagWriter, repair
from suspension_msgs_py.bag.attachments import RUN_CONFIG, YAML_MEDIA_TYPE
from suspension_msgs_py.config import config_dir
from suspension_sim.app.cli import main
from suspension_sim.app.graph import MODULES, run_graph
from suspension_sim.evaluation.analysis import AnalysisError, bag_run_config, load_run
from suspension_sim.evaluation.bag_scores import score_bags

pytestmark = pytest.mark.e2e

CONTROLLER_MODULE = MODULES['controller']
REFERENCE = Path(__file__).resolve().parent.parent / 'bags' / 'bump_passive'


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """Record a run of a user's scenario file; return the bag and the graph's scores."""
    folder = tmp_path_factory.mktemp('user')
    scenario = folder / 'my_road.yaml'
    scenario.write_text(user_scenario(1.2))
    bag = folder / 'bag'
    result = run_graph(str(scenario), 'tdannc', timeout=120, progress=False, bag=str(bag))
    assert result.ok, result.report()
    scenario.unlink()
    return bag, result.record.scores


def test_a_bag_scores_with_its_scenario_file_deleted(recorded, capsys):
    bag, graph_scores = recorded
    [scored] = score_bags([bag])
    assert scored.scenario == 'my_b'
    assert scored.window == (0.3, 1.2)
    assert scored.config_note is None
    for name, value in graph_scores.items():
        assert scored.scores[name] == pytest.approx(value, rel=1e-12, abs=1e-12), name
    assert main(['score', str(bag)]) == 0
    captured = capsys.readouterr()
    assert 'my_b' in captured.out and 'note:' not in captured.err


def test_bag_info_and_plot_use_the_configuration_in_the_bag(recorded, tmp_path, capsys):
    bag, _ = recorded
    assert main(['bag', 'info', str(bag)]) == 0
    out = capsys.readouterr().out
    assert f'run configuration (in the bag, {RUN_CONFIG})' in out
    assert 'scenario my_b' in out and 'scored 0.3..1.2 s' in out
    assert 'controller tdannc' in out and 'xi ' in out
    assert main(['plot', str(bag), '--out', str(tmp_path / 'fig')]) == 0
    assert 'note:' not in capsys.readouterr().err
    config = load_run(bag).meta['run_config']
    assert config.scenario.road_spec['class'] == 'B'
    assert config.document['plant']['mass_schedule']


def test_a_repaired_bag_keeps_its_configuration(recorded, tmp_path):
    bag, _ = recorded
    cut = tmp_path / 'cut'
    shutil.copytree(bag, cut)
    (cut / 'metadata.yaml').unlink()
    mcap = cut / 'bag_0.mcap'
    data = mcap.read_bytes()
    mcap.write_bytes(data[:len(data) * 2 // 3])      # as a recorder killed mid-run leaves it
    repair(cut)
    run = load_run(cut)
    assert run.meta['run_config'] is not None
    assert run.meta['run_config'].scenario.name == 'my_b'


def test_an_older_bag_is_scored_from_the_configuration_folder_and_says_so(capsys, tmp_path):
    older = without_run_config(REFERENCE, tmp_path / 'older')
    [scored] = score_bags([older])
    assert scored.config_note == (
        f'{older}: the bag carries no run configuration (an older bag, or a recorder started '
        f"without run_config): scenario 'bump' and plant.yaml taken from {config_dir()}")
    [reference] = score_bags([REFERENCE])
    assert reference.config_note is None and reference.scores == scored.scores
    assert main(['score', str(older)]) == 0
    err = capsys.readouterr().err
    assert 'note:' in err and 'the bag carries no run configuration (an older bag, or a ' \
        'recorder started without run_config)' in err
    assert main(['bag', 'info', str(older)]) == 0
    assert 'run configuration: none in the bag (an older bag, or a recorder started without ' \
        'run_config)' in capsys.readouterr().out


def test_a_configuration_of_another_format_is_refused_in_one_line(tmp_path):
    bag = tmp_path / 'other'
    with BagWriter(bag) as writer:
        writer.add_attachment(RUN_CONFIG, b'format: 99\n', YAML_MEDIA_TYPE)
        writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    with pytest.raises(AnalysisError, match=r'other: suspension/run_config.yaml: format 99'):
        bag_run_config(bag, BagReader(bag))


def test_a_road_bag_replays_with_its_scenario_file_deleted(recorded):
    bag, _ = recorded
    result = run_graph(None, 'passive', duration=0.5, timeout=120, progress=False,
                       road_from=str(bag))
    assert result.ok, result.report()
    assert result.record.scenario == 'my_b'
    recorded_road = load_run(bag)['road_height'][:501]
    assert list(result.record['road_height'][:501]) == list(recorded_road)


def test_a_road_replayed_before_the_plant_starts_drives_the_run_and_is_recorded(
        recorded, tmp_path):
    # The bag's whole road (stamps 0..1 s) lies within the player's lead: it is published
    # at once and the player exits. A controller that starts seconds later makes sure the
    # plant starts after that; the player's end is no failure, and the recorder, which the
    # player waited for, has the whole road.
    bag, _ = recorded
    controller = f'sh -c "sleep 3; exec {sys.executable} -m {CONTROLLER_MODULE}"'
    replayed = tmp_path / 'replayed'
    result = run_graph(None, 'external', duration=0.5, timeout=120, progress=False,
                       road_from=str(bag), controller_cmd=controller, bag=str(replayed))
    assert result.ok, result.report()
    assert result.exit_codes['player'] == 0 and result.stopped_with['player'] is None
    recorded_road = [m.data for m in BagReader(bag).messages(topics=['/road'])]
    assert [m.data for m in BagReader(replayed).messages(topics=['/road'])] == recorded_road
    assert list(result.record['road_height']) == list(load_run(bag)['road_height'][:501])
