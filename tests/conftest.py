from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "sumo_scenarios" / "paper"
DATA = Path(__file__).resolve().parent / "data"
HELD_OUT = ROOT / "sumo_scenarios" / "held_out"  # the held-out suite: nobody trains on it


@pytest.fixture
def scenarios_dir() -> Path:
    return SCENARIOS


def smoke_config_file(folder: Path, results: Path, extra: str = "") -> Path:
    """pipelines/smoke.toml writing under `results`, with `extra` TOML lines appended."""
    text = (
        (ROOT / "pipelines" / "smoke.toml")
        .read_text()
        .replace("[run]\n", f"[run]\nresults_dir = '{results}'\nscenarios_dir = '{SCENARIOS}'\n", 1)
    )
    path = folder / "smoke.toml"
    path.write_text(text + extra)
    return path
