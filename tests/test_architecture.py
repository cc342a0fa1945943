"""The layers point one way, and the stages are leaves: read off every module's imports (ast),
functions' own imports included, so the rules hold from now on.

    cli, docs → stages → methods (replay, bench) → agents, rollout, … → sim, models, store, …
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
STAGE_MODULES = {p.stem for p in (ROOT / "aif_sumo" / "stages").glob("*.py")} - {"__init__"}

# Each module's layer; a module may import its own layer and those below it. A new module
# must be placed here, which is the moment to ask where it belongs.
LAYERS = {
    "aif_sumo.cli": 4,
    "aif_sumo.docs": 4,  # commands: the pipeline's, the pages' writer
    "aif_sumo.stages": 3,
    "aif_sumo.methods": 2,
    "aif_sumo.plan": 2,
    "aif_sumo.replay": 2,
    "bench": 2,
    "aif_sumo.agents": 1,
    "aif_sumo.rollout": 1,
    "aif_sumo.expert": 1,
    "aif_sumo.training": 1,
    "aif_sumo.gym": 1,
    "aif_sumo.figures": 1,
    "aif_sumo.authoring": 1,
    "aif_sumo.executor": 1,
    "aif_sumo.metrics": 1,
    "aif_sumo.oncoming": 1,
    "aif_sumo.curves": 1,
    "aif_sumo.dynamics": 1,
    "aif_sumo.adaptation": 1,
    "aif_sumo.sim": 0,
    "aif_sumo.models": 0,
    "aif_sumo.store": 0,
    "aif_sumo.config": 0,
    "aif_sumo.scenario": 0,
    "aif_sumo.seeds": 0,
    "aif_sumo.errors": 0,
    "aif_sumo.interrupts": 0,
    "aif_sumo.stats": 0,
    "aif_sumo": 0,
}


def _name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    package = _name(path) if path.name == "__init__.py" else _name(path).rpartition(".")[0]
    return _imported(path.read_text(), package)


def _imported(source: str, package: str) -> set[str]:
    """Every module of ours `source` (a module of `package`) imports, `from a import b` as
    a.b too (b may be a module)."""
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from the package up `level - 1` steps
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            found.add(base)
            found |= {f"{base}.{a.name}" for a in node.names}
    return {m for m in found if m.split(".")[0] in ("aif_sumo", "bench")}


def _layer(module: str) -> int:
    while module not in LAYERS:
        module = module.rpartition(".")[0]
    return LAYERS[module]


MODULES = sorted([*(ROOT / "aif_sumo").rglob("*.py"), *(ROOT / "bench").glob("*.py")])


def _is_stage(module: str) -> bool:
    head, _, tail = module.partition("aif_sumo.stages.")
    return not head and tail.split(".")[0] in STAGE_MODULES


@pytest.mark.parametrize("path", MODULES, ids=lambda p: _name(p))
def test_no_stage_imports_another_and_nothing_below_the_cli_imports_a_stage(path):
    me = _name(path)
    stages = {m for m in _imports(path) if _is_stage(m)}
    if _layer(me) == LAYERS["aif_sumo.cli"]:  # a command runs the stages or reads them
        return
    if _is_stage(me):
        assert stages <= {me}, f"{me} imports another stage: {sorted(stages - {me})}"
    else:
        assert not stages, f"{me} imports a stage: {sorted(stages)}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: _name(p))
def test_imports_point_down_the_layers(path):
    me = _name(path)
    up = sorted(m for m in _imports(path) if _layer(m) > _layer(me))
    assert not up, f"{me} (layer {_layer(me)}) imports a layer above it: {up}"


def test_the_walker_sees_a_violation():
    inside = (
        "import numpy\nfrom aif_sumo.stages import STAGES\ndef f():\n    from . import evaluate\n"
    )
    found = _imported(inside, "aif_sumo.stages")
    assert "numpy" not in found and not _is_stage("aif_sumo.stages.STAGES")
    assert "aif_sumo.stages.evaluate" in found and _is_stage("aif_sumo.stages.evaluate")
    assert _layer("aif_sumo.agents.afp.agent") == 1 and _layer("aif_sumo.stages.report") == 3
