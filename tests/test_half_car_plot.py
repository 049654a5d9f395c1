"""``suspension plot`` and ``score`` of a half-car bag: the model's panels, samples counted."""

import dataclasses
import json
from pathlib import Path
import re

import matplotlib.image
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from suspension_msgs_py import bag, topics
from suspension_msgs_py.ros import convert
from suspension_sim.app import cli
from suspension_sim.app.plot import plot_bags
from suspension_sim.evaluation.model_bags import ModelBagError, score_model_bag
from suspension_sim.evaluation.model_run import run_model
from suspension_sim.evaluation.report import model_figures
from suspension_sim.models.half_car import HalfCarModel
from suspension_sim.models.quarter_car import QuarterCarModel
from suspension_sim.models.registry import load_model_params
from suspension_sim.scenario import load_scenario

MODEL = HalfCarModel
CONTROLLER = 'skyhook'
STATE, EVENTS = topics.absolute(topics.STATE), topics.absolute(topics.EVENTS)
QUARTER_CAR_BAG = Path(__file__).resolve().parent.parent / 'bags' / 'bump_passive'


@pytest.fixture(scope='module')
def reference():
    """Return a short half-car skyhook run on the bump, in-process."""
    scenario = dataclasses.replace(load_scenario('bump'), duration=1.0, score_end=1.0)
    return run_model(MODEL, scenario, CONTROLLER)


def stamps_ns(record) -> np.ndarray:
    return np.round(record.t * 1e9).astype(np.int64)


def write_bag(path: Path, record, drop=()) -> Path:
    """Write ``record`` as the half car's graph records it (states, events), less ``drop``."""
    steps = record.t.size - 1
    started = convert.event_msg(0, 'plant', 'started', 'ok', {
        'mode': 'lockstep', 'steps': steps, 'scenario': record.scenario, 'mass': 'nominal',
        'model': MODEL.NAME, 'channels': ','.join(MODEL.CHANNELS),
        'actuators': ','.join(MODEL.ACTUATORS)})
    active = convert.event_msg(0, 'controller', 'controller_active', 'ok',
                               {'controller': CONTROLLER, 'model': MODEL.NAME})
    ns = stamps_ns(record)
    values = np.column_stack([record[name] for name in MODEL.CHANNELS])
    with bag.BagWriter(path) as writer:
        writer.add_topic(STATE, 'sensor_msgs/msg/JointState')
        writer.add_topic(EVENTS, 'diagnostic_msgs/msg/DiagnosticArray')
        for event in (started, active):
            writer.write(EVENTS, serialize_message(event), 0, 0)
        for k in range(steps + 1):
            if k not in drop:
                msg = convert.channels_msg(MODEL.CHANNELS, values[k].tolist(), int(ns[k]))
                writer.write(STATE, serialize_message(msg), int(ns[k]), int(ns[k]))
        done = convert.event_msg(int(ns[-1]), 'plant', 'finished', 'ok', {'steps': steps})
        writer.write(EVENTS, serialize_message(done), int(ns[-1]), int(ns[-1]))
    return path


@pytest.fixture
def drawn(monkeypatch):
    """Keep every figure the model's plot saves (and save it)."""
    figures = []
    save = model_figures.save

    def keep(fig, path):
        figures.append(fig)
        return save(fig, path)
    monkeypatch.setattr(model_figures, 'save', keep)
    return figures


def data_axes(fig):
    """Return the figure's panels (every axes with a y label) in order, top to bottom."""
    return [ax for ax in fig.axes if ax.get_ylabel()]


def lines_of(ax):
    """Return the axes' data lines (not the zero line), label -> (x, y)."""
    return {line.get_label(): (line.get_xdata(), line.get_ydata()) for line in ax.get_lines()
            if not line.get_label().startswith('_')}


def expected_panels(record, static):
    """Return the half car's panels as a vehicle-dynamics user reads them, from the run."""
    label = 'Skyhook'
    return [
        ('heave acceleration', {label: record['heave_acceleration']}),
        ('pitch acceleration', {label: record['pitch_acceleration']}),
        ('suspension travel', {f'{label}, {corner}': record[f'{corner}_deflection'] * 1e3
                               for corner in ('front', 'rear')}),
        ('tire load', {f'{label}, {corner}': record[f'{corner}_tire_load'] / static[i]
                       for i, corner in enumerate(('front', 'rear'))}),
        ('actuator force', {f'{label}, {corner} (force_{corner})':
                            record[f'{corner}_applied_force']
                            for corner in ('front', 'rear')}),
    ]


def test_a_half_car_bag_plots_its_models_panels_with_the_bags_data(reference, tmp_path,
                                                                   drawn):
    path = write_bag(tmp_path / 'half_car_skyhook', reference)
    written = plot_bags([path], tmp_path / 'figs')
    assert [Path(p).name for p in written] == [f'plot_{MODEL.NAME}_time.png']
    pixels = matplotlib.image.imread(written[0])
    assert np.ptp(pixels.reshape(-1, pixels.shape[-1]), axis=0).max() > 0
    (fig,) = drawn
    title = fig.get_suptitle()
    samples = reference.t.size
    assert MODEL.NAME in title and f'{samples} of {samples} samples' in title
    assert 'complete' in title
    static = MODEL.static_tire_loads(load_model_params(MODEL.NAME), reference['sprung_mass'])
    panels = data_axes(fig)
    expected = expected_panels(reference, static)
    assert len(panels) == len(expected)
    # Sim time from the bag's stamps; every line the run's channel as the bag holds it.
    t = stamps_ns(reference) / 1e9
    for ax, (ylabel, lines) in zip(panels, expected):
        assert ylabel in ax.get_ylabel()
        plotted = lines_of(ax)
        assert plotted.keys() == lines.keys(), ylabel
        for name, values in lines.items():
            x, y = plotted[name]
            assert np.array_equal(x, t), name
            assert np.array_equal(y, values), name
    assert panels[-1].get_xlabel() == 'sim time (s)'
    # The skyhook laws acted on both corners: the force panel is not the passive zero.
    assert all(np.any(y != 0.0) for _, y in lines_of(panels[-1]).values())


def test_samples_missing_at_the_end_are_counted_in_the_title_and_a_note(reference, tmp_path,
                                                                        drawn, capsys):
    steps = reference.t.size - 1
    cut = range(steps - 9, steps + 1)       # a recorder that stopped early
    path = write_bag(tmp_path / 'cut', reference, drop=set(cut))
    plot_bags([path], tmp_path / 'figs')
    described = f'INCOMPLETE: {len(cut)} missing in 1 gaps'
    assert described in drawn[0].get_suptitle()
    assert f'{steps + 1 - len(cut)} of {steps + 1} samples' in drawn[0].get_suptitle()
    assert described in capsys.readouterr().err
    # The lines hold the samples present only.
    x, _ = next(iter(lines_of(data_axes(drawn[0])[0]).values()))
    assert np.array_equal(x, stamps_ns(reference)[:cut[0]] / 1e9)


def test_samples_missing_between_others_are_refused_with_their_count(reference, tmp_path,
                                                                     capsys):
    gap = set(range(400, 425))
    path = write_bag(tmp_path / 'gap', reference, drop=gap)
    with pytest.raises(ModelBagError, match=f'{len(gap)} samples missing between others'):
        plot_bags([path], tmp_path / 'figs')
    capsys.readouterr()
    assert cli.main(['plot', str(path), '--out', str(tmp_path / 'figs')]) == cli.EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f'{len(gap)} samples missing' in err[0]
    assert not (tmp_path / 'figs' / f'plot_{MODEL.NAME}_time.png').exists()


def test_a_half_car_bag_and_a_quarter_car_bag_are_plotted_apart(reference, tmp_path, capsys):
    path = write_bag(tmp_path / 'half', reference)
    assert cli.main(['plot', str(path), str(QUARTER_CAR_BAG), '--out',
                     str(tmp_path / 'figs')]) == cli.EXIT_USAGE
    assert 'apart' in capsys.readouterr().err


def test_the_window_given_is_the_one_shaded(reference, tmp_path, drawn):
    path = write_bag(tmp_path / 'half', reference)
    plot_bags([path], tmp_path / 'figs', window=(0.2, 0.6))
    shaded = [patch.get_x() for patch in data_axes(drawn[0])[0].patches]
    assert shaded == [0.2]
    spans = [patch.get_x() + patch.get_width() for patch in data_axes(drawn[0])[0].patches]
    assert spans == pytest.approx([0.6])


def test_the_panels_come_from_the_models_declarations():
    # Another model of the seam (here the quarter car's one corner, unprefixed) gets its
    # own comfort channels, corners and actuators.
    for model in (MODEL, QuarterCarModel):
        params = load_model_params(model.NAME)
        panels = model_figures.model_panels(model, params)
        corners = model.corners(params)
        assert len(panels) == len(model.COMFORT_CHANNELS) + 3
        assert [len(panel.lines) for panel in panels[-3:]] == [len(corners)] * 3
        assert [line.label for line in panels[-1].lines] == [
            f'{corner.name} ({actuator})' for corner, actuator in zip(corners, model.ACTUATORS)]


# -- suspension score: the samples counted as a quarter car's bag counts them ------------
def test_score_refuses_a_half_car_bag_with_samples_missing_between_others(reference, tmp_path,
                                                                          capsys):
    gap = set(range(400, 425))
    path = write_bag(tmp_path / 'gap', reference, drop=gap)
    step = load_model_params(MODEL.NAME).step
    ranges = f'{min(gap) * step:.6g}..{max(gap) * step:.6g} s'
    with pytest.raises(ModelBagError, match=re.escape(
            f'{len(gap)} samples missing between others ({ranges}): the scores would run '
            'across a gap')):
        score_model_bag(path)
    capsys.readouterr()
    assert cli.main(['score', str(path)]) == cli.EXIT_USAGE
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and f'{len(gap)} samples missing between others' in err[0]
    assert captured.out == ''


def test_score_of_a_half_car_bag_says_its_samples_present_of_expected(reference, tmp_path,
                                                                      capsys):
    expected = reference.t.size
    cut = range(expected - 10, expected)        # a recorder that stopped early
    path = write_bag(tmp_path / 'cut', reference, drop=set(cut))
    whole = write_bag(tmp_path / 'whole', reference)
    capsys.readouterr()
    assert cli.main(['score', str(path), str(whole)]) == 0
    out = capsys.readouterr().out
    recorded = [line for line in out.splitlines() if line.startswith('recording: ')]
    assert len(recorded) == 2
    assert recorded[0].startswith(f'recording: {expected - len(cut)} of {expected} samples')
    assert f'INCOMPLETE: {len(cut)} missing in 1 gaps' in recorded[0]
    assert recorded[1].startswith(f'recording: {expected} of {expected} samples')
    assert recorded[1].endswith(', complete')
    assert cli.main(['score', '--json', str(path), str(whole)]) == 0
    cut_doc, whole_doc = json.loads(capsys.readouterr().out)
    assert (cut_doc['coverage']['expected_samples'], cut_doc['coverage']['missing_samples'],
            cut_doc['coverage']['complete']) == (expected, len(cut), False)
    assert (whole_doc['coverage']['missing_samples'], whole_doc['coverage']['complete']) == (
        0, True)
