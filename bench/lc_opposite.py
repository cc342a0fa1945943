"""SUMO's driver on the oncoming tier's validation seeds, at several values of its vType's
`lcOpposite` (its eagerness to pass through the opposite lane): the setting the tier's
ceiling gets, chosen as every other setting is, on validation seeds, so that SUMO's driver
is given its best chance and not a default.

    python -m bench.lc_opposite 1 1.5 2 [--episodes 100]

Prints the safe-overtake % per family and its mean over them, per value. Two workers, one
family each at a time.
"""

from __future__ import annotations

import argparse
import re
import shutil
import tempfile
from pathlib import Path

from aif_sumo import methods
from aif_sumo.config import load_config
from aif_sumo.executor import Executor
from aif_sumo.scenario import find_scenario
from aif_sumo.seeds import episode_seeds
from aif_sumo.sim import Simulation

ONCOMING = Path(__file__).resolve().parent.parent / "sumo_scenarios" / "oncoming"
CONFIG = Path(__file__).resolve().parent.parent / "pipelines" / "oncoming_validate.toml"


def with_lc_opposite(folder: Path, value: str) -> None:
    """Every family's demonstrator in `folder` (a copy of the tier) at `lcOpposite` `value`."""
    for rou in folder.glob("*/*.rou.xml"):
        text = rou.read_text()
        rou.write_text(re.sub(r'lcOpposite="[^"]*"', f'lcOpposite="{value}"', text))


def safe_pct(folder: str, family: str, episodes: int) -> float:
    """SUMO's driver's safe-overtake % on the first `episodes` validation seeds of a family."""
    config = load_config(CONFIG)
    scenario = find_scenario(folder, family)
    sumo = methods.get("sumo")
    with Simulation(scenario, seed=config.run.seed) as sim:
        ended = [
            sumo.test_episode(config, sim, None, seed).outcome
            for seed in episode_seeds("validation", episodes)
        ]
    return 100 * ended.count("overtake") / episodes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("values", nargs="+")
    parser.add_argument("--episodes", type=int, default=100)
    args = parser.parse_args()
    families = load_config(CONFIG).eval.scenarios
    for value in args.values:
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp) / "oncoming"
            shutil.copytree(ONCOMING, folder)
            with_lc_opposite(folder, value)
            jobs = [(str(folder), f, args.episodes) for f in families]
            pct = Executor("local", 2).map(safe_pct, jobs)
        cells = "  ".join(f"{f} {p:.1f}" for f, p in zip(families, pct, strict=True))
        print(f"lcOpposite {value}: mean {sum(pct) / len(pct):.2f}  ({cells})")


if __name__ == "__main__":
    main()
