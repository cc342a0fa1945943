from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "sumo_scenarios"
DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture
def scenarios_dir() -> Path:
    return SCENARIOS
