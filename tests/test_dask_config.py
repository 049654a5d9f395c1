"""
``config/dask.yaml``: the embedded cluster's Dask settings, checked and really applied.

A misspelt key or a value of the wrong type is refused naming the file and the key (Dask
itself would ignore it), and the workers of :func:`embedded_cluster` run with the file's
values, not Dask's defaults.
"""

import pytest
from suspension_msgs_py.config import config_dir, ConfigError
from suspension_sim.app.dask_config import DASK_FILE, load_dask_settings
from suspension_sim.app.study import embedded_cluster
import yaml


def write(tmp_path, settings):
    path = tmp_path / DASK_FILE
    path.write_text(yaml.safe_dump(settings))
    return path


def test_the_shipped_file_loads_every_key_as_written():
    written = yaml.safe_load((config_dir() / DASK_FILE).read_text())
    assert load_dask_settings() == written
    assert written['distributed.worker.profile.enabled'] is False


@pytest.mark.parametrize('settings, problem', [
    ({'distributed.worker.profile.enable': False}, 'not a Dask setting'),
    ({'distributed.worker.profile.enabled': 'no'}, 'expected'),
    ({'distributed.admin.tick.interval': 'often'}, 'expected a duration'),
    ({'distributed.scheduler.worker-saturation': -1.0}, 'must not be negative'),
])
def test_a_bad_setting_is_refused_naming_the_file_and_the_key(tmp_path, settings, problem):
    path = write(tmp_path, settings)
    with pytest.raises(ConfigError) as error:
        load_dask_settings(path)
    message = str(error.value)
    assert message.startswith(f'{path}: {next(iter(settings))}: ')
    assert problem in message


def test_the_embedded_workers_run_with_the_files_settings(tmp_path):
    import dask
    from distributed import Client

    path = write(tmp_path, {'distributed.admin.tick.interval': '750ms',
                            'distributed.worker.profile.enabled': False})
    with embedded_cluster(1, path) as cluster, Client(cluster) as client:
        seen = client.run(lambda: (dask.config.get('distributed.admin.tick.interval'),
                                   dask.config.get('distributed.worker.profile.enabled')))
    assert list(seen.values()) == [('750ms', False)]
    # Outside the block this process is back to Dask's defaults.
    assert dask.config.get('distributed.worker.profile.enabled') is True
