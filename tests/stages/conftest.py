import pytest

from aif_sumo.stages import baselines, demos, evaluate, offline, online, report

from .test_offline import _config


@pytest.fixture(scope="session")
def pipeline(tmp_path_factory):
    """The smoke pipeline run end to end by the library (no manifests), once per session:
    the tests that change its files put them back as they were."""
    config = _config(tmp_path_factory.mktemp("pipeline"))
    for stage in (demos, offline, online, baselines, evaluate, report):
        stage.run(config)
    return config
