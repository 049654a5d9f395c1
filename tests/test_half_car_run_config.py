"""
A half-car bag stands alone: it carries its scenario file and ``half_car.yaml``.

A half-car graph run on a scenario file of the user's own is recorded and the file deleted;
the bag scores as the graph did, with the model's parameters of its own run configuration.
A half-car bag whose configuration holds no ``half_car.yaml`` (as recorded before a model's
configuration held it) is scored with the configuration folder's, and says so.
"""

from pathlib import Path

from older_bags import user_scenario, with_run_config
import pytest
from suspension_msgs_py.bag import BagReader
from suspension_msgs_py.bag.attachments import attachment, RUN_CONFIG
from suspension_msgs_py.config import config_dir
from suspension_sim.app.cli import main
from suspension_sim.app.graph import run_graph
from suspension_sim.evaluation.model_bags import load_model_run, score_model_bag
from suspension_sim.models.half_car import HalfCarModel
from suspension_sim.models.registry import load_model_params
import yaml

pytestmark = pytest.mark.e2e

MODEL = HalfCarModel


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """Record a half-car run of a user's scenario file; return the bag and the graph's scores."""
    folder = tmp_path_factory.mktemp('user')
    scenario = folder / 'my_road.yaml'
    scenario.write_text(user_scenario(1.0))
    bag = folder / 'bag'
    result = run_graph(str(scenario), 'skyhook', timeout=300, progress=False, bag=str(bag),
                       model=MODEL.NAME)
    assert result.ok, result.report()
    scenario.unlink()
    return bag, result.record.scores


def carried(bag: Path) -> dict:
    """Return the run configuration ``bag`` carries, as a YAML mapping."""
    return yaml.safe_load(attachment(BagReader(bag).files, RUN_CONFIG).data)


def test_a_half_car_bag_scores_with_its_scenario_file_deleted(recorded, tmp_path, capsys):
    bag, graph_scores = recorded
    record = score_model_bag(bag)
    assert (record.model, record.scenario, record.window) == (MODEL.NAME, 'my_b', (0.3, 1.0))
    assert record.meta['config_note'] is None
    assert record.scores.keys() == graph_scores.keys()
    for name, value in graph_scores.items():
        assert record.scores[name] == pytest.approx(value, rel=1e-12, abs=1e-12), name
    plant = record.meta['run_config'].document['plant']
    assert (plant['model'], plant['source']) == (MODEL.NAME, f'config/{MODEL.CONFIG}')
    assert plant['file'] == (config_dir() / MODEL.CONFIG).read_text(encoding='utf-8')
    assert main(['score', str(bag)]) == 0
    captured = capsys.readouterr()
    assert 'my_b' in captured.out and 'note:' not in captured.err
    assert main(['bag', 'info', str(bag)]) == 0
    assert f'plant ({MODEL.NAME}) from config/{MODEL.CONFIG}' in capsys.readouterr().out
    assert main(['plot', str(bag), '--out', str(tmp_path / 'fig')]) == 0
    assert 'note:' not in capsys.readouterr().err


def test_the_model_parameters_are_those_the_bag_carries(recorded, tmp_path):
    bag, _ = recorded
    document = carried(bag)
    today = load_model_params(MODEL.NAME).front.tire_stiffness
    text = document['plant']['file']
    line = f'tire_stiffness: {today}'
    assert line in text
    document['plant']['file'] = text.replace(line, f'tire_stiffness: {2 * today}', 1)
    record = load_model_run(with_run_config(bag, tmp_path / 'stiffer', document))
    assert record.meta['params'].front.tire_stiffness == 2 * today
    assert record.meta['params'].rear == load_model_params(MODEL.NAME).rear


def test_a_half_car_bag_without_its_models_file_says_so(recorded, tmp_path, capsys):
    bag, graph_scores = recorded
    # As recorded before: the quarter car's plant.yaml in the half car's configuration.
    document = carried(bag)
    quarter = config_dir() / 'plant.yaml'
    document['plant'] = {'source': 'config/plant.yaml',
                         'file': quarter.read_text(encoding='utf-8'),
                         **{k: document['plant'][k] for k in ('mass', 'mass_schedule')}}
    older = with_run_config(bag, tmp_path / 'older', document)
    record = score_model_bag(older)
    assert record.meta['config_note'] == (
        f"{older}: the bag's run configuration carries no {MODEL.CONFIG} (its plant file is "
        f"the quarter_car's): {MODEL.CONFIG} taken from {config_dir()}")
    assert record.scenario == 'my_b'      # the scenario it carries is still the one it ran
    for name, value in graph_scores.items():
        assert record.scores[name] == pytest.approx(value, rel=1e-12, abs=1e-12), name
    assert main(['score', str(older)]) == 0
    assert f'note: {record.meta["config_note"]}' in capsys.readouterr().err
