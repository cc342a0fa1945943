"""Three disjoint seed splits: learners train on "train", settings are chosen on
"validation", and only eval, and what reports eval's own figures, draws "test"."""

import ast
import dataclasses

from aif_sumo import seeds, training
from aif_sumo.config import Config
from aif_sumo.scenario import find_scenario

from .test_architecture import MODULES, _name


def test_the_three_splits_are_disjoint_and_each_seed_knows_its_split():
    drawn = {split: seeds.episode_seeds(split, 10_000) for split in seeds.SPLITS}
    for split, values in drawn.items():
        assert len(set(values)) == len(values)
        assert {seeds.split_of(v) for v in values} == {split}
    train, validation, test = (set(drawn[s]) for s in seeds.SPLITS)
    assert not train & validation and not train & test and not validation & test


def test_training_draws_only_training_seeds_for_every_training_run():
    config = dataclasses.replace(
        Config(), protocol=dataclasses.replace(Config().protocol, start_positions=300)
    )
    scenarios = [find_scenario("", s) for s in config.protocol.scenarios]
    for k in range(3):
        run_seed = seeds.training_seed(config.run.seed, k)
        positions = list(training.start_positions(config, scenarios, run_seed))
        assert {seeds.split_of(seed) for _, _, seed, _ in positions} == {"train"}
    assert len({seeds.training_seed(0, k) for k in range(5)}) == 5  # independent runs


# the modules that may draw test seeds: eval, the plan that lists eval's tasks and the
# benchmark that replays eval's paths (they choose nothing)
# eval's seeds and the adaptation checkpoints': the split their config names
SPLIT_OF_CONFIG = {"aif_sumo.plan", "aif_sumo.stages.adapt"}
MAY_TEST = {"aif_sumo.stages.evaluate", "aif_sumo.stages.adapt", "aif_sumo.plan", "bench.afp"}


def _splits_drawn(path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        name = getattr(node, "func", None)
        name = getattr(name, "id", None) or getattr(name, "attr", None)
        if isinstance(node, ast.Call) and name == "episode_seeds":
            arg = node.args[0] if node.args else None
            found.add(arg.value if isinstance(arg, ast.Constant) else "<not a literal>")
    return found


def test_no_training_or_tuning_code_draws_a_test_seed():
    for path in MODULES:
        drawn = _splits_drawn(path)
        if _name(path) in SPLIT_OF_CONFIG:  # a split key: "test" or "validation" (validated)
            drawn = drawn - {"<not a literal>"} | {"test", "validation"}
        assert "<not a literal>" not in drawn, f"{_name(path)}: say which split it draws"
        if _name(path) not in MAY_TEST:
            assert "test" not in drawn, f"{_name(path)} draws test seeds"
    assert _splits_drawn(next(p for p in MODULES if _name(p) == "bench.frozen")) == {"validation"}
