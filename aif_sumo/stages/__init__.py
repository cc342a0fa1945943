"""The pipeline's stages, one record each: what it reads, what it writes, and whether it is
up to date.

Each stage is a module of its own (a thin command over the library) that imports no other
stage: it reads what the stages before it wrote, from disk. The record below is the whole
pipeline in one table; `aif-sumo <stage>` looks a stage up here.

Make-style: a finished stage leaves `results/<run>/manifests/<stage>.json`, the hash of what
it read and the hashes of what it wrote. What it read is its config tables, the outputs of
the stages it reads from, the scenarios and this package's code. A stage is up to date when
that hash is the one in its manifest and its outputs are still the files it wrote; then
`aif-sumo <stage>` does nothing. The same hash names its work folder of finished episodes
(a stage stopped and run again with the same inputs goes on there) and stands in the
metadata of every Parquet file it writes.
"""

from __future__ import annotations

import hashlib
import importlib
import json
from dataclasses import dataclass
from pathlib import Path

from aif_sumo import scenario, store
from aif_sumo.config import Config
from aif_sumo.executor import IN_PROCESS, Executor

_PACKAGE = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Stage:
    name: str
    module: str  # aif_sumo.stages.<module>: its `run(config, executor)`
    summary: str  # one line: what it makes
    reads: tuple[str, ...]  # the config tables it reads
    after: tuple[str, ...]  # the stages whose outputs it reads
    # what it writes, as patterns under results/<run>/; none: its folder <name>/ (hidden
    # work files aside)
    writes: tuple[str, ...] = ()

    def run(self, config: Config, executor: Executor = IN_PROCESS):
        """Run the stage; its summary comes back (`lines()`: what to tell the user)."""
        return importlib.import_module(f"aif_sumo.stages.{self.module}").run(config, executor)

    def folder(self, config: Config) -> Path:
        """Where it writes: a training stage's outputs are where the models are."""
        return (config.models_dir if self.trains else config.run_dir) / self.name

    @property
    def trains(self) -> bool:
        return self.name in TRAINING

    def outputs(self, config: Config) -> list[Path]:
        """The files the stage has written."""
        if self.writes:
            return sorted(p for w in self.writes for p in config.run_dir.glob(w) if p.is_file())
        folder = self.folder(config)
        return sorted(
            p for p in folder.rglob("*")
            if p.is_file() and not any(part.startswith(".") for part in p.relative_to(folder).parts)
        )  # fmt: skip

    def fingerprint(self, config: Config) -> str:
        """The hash of everything the stage reads."""
        h = hashlib.sha256(config.section_hash(*self.reads).encode())
        for up in self.after:
            for p in STAGES[up].outputs(config):
                h.update(str(p.relative_to(STAGES[up].folder(config).parent)).encode())
                h.update(_digest(p).encode())
        for f in sources(config):
            h.update(f.read_bytes())
        return h.hexdigest()[:16]

    def meta(self, config: Config, fingerprint: str, **extra) -> dict:
        """The provenance every Parquet file of the stage carries."""
        return {
            "stage": self.name,
            "seed": config.run.seed,
            "config": config.path,
            "config_hash": config.section_hash(*self.reads),
            "inputs": fingerprint,
            **extra,
        }

    def work_folder(self, config: Config, fingerprint: str, within: str = "") -> Path:
        """`<stage>/[within/].parts-<fingerprint>`: the finished work of these inputs, kept
        across interruptions (a run with other inputs clears it)."""
        return store.work_folder(self.folder(config) / within, fingerprint)

    # --- manifests -------------------------------------------------------------------------

    def manifest_path(self, config: Config) -> Path:
        return config.run_dir / "manifests" / f"{self.name}.json"

    def up_to_date(self, config: Config) -> bool:
        try:
            manifest = json.loads(self.manifest_path(config).read_text())
        except (OSError, ValueError):
            return False
        return manifest.get("inputs") == self.fingerprint(config) and manifest.get(
            "outputs"
        ) == self._written(config)

    def record(self, config: Config) -> None:
        """Write the manifest of the stage, which has just finished."""
        manifest = {
            "stage": self.name,
            "inputs": self.fingerprint(config),
            "config": config.path,
            "seed": config.run.seed,
            "versions": store.versions(),
            "outputs": self._written(config),
        }
        store.write_text(self.manifest_path(config), json.dumps(manifest, indent=2) + "\n")

    def _written(self, config: Config) -> dict[str, str]:
        return {str(p.relative_to(config.run_dir)): _digest(p) for p in self.outputs(config)}


TRAINING = ("demos", "offline", "online", "baselines")  # what a run playing models_of skips
STAGES = {s.name: s for s in (
    Stage("demos", "demos", "expert demonstrations in SUMO",
          reads=("run", "sensor", "demos"), after=()),
    Stage("offline", "offline", "the situation and First-Person models from the demonstrations",
          reads=("run", "sensor", "demos", "offline"), after=("demos",)),
    Stage("online", "online", "the Active First-Person agent learns in SUMO",
          reads=("run", "sensor", "demos", "offline", "online"), after=("offline",)),
    # the baselines' protocol (scenarios, budget, actions) is [online]'s
    Stage("baselines", "baselines", "the baselines learn in SUMO with the same budget",
          reads=("run", "sensor", "demos", "online", "baselines"), after=("demos",)),
    # [offline] and [online]: the frozen AFP agent's settings
    Stage("eval", "evaluate", "every method on every scenario's test seeds, learning frozen",
          reads=("run", "sensor", "offline", "online", "eval"), after=("online", "baselines")),
    Stage("report", "report", "Table 1, the figures and replays as Markdown and HTML",
          reads=("run", "sensor", "demos", "offline", "online", "baselines", "eval"),
          after=("demos", "offline", "online", "baselines", "eval"),
          writes=("report.md", "report.html", "replays/*.png", "figures/*.png")),
)}  # fmt: skip


def sources(config: Config) -> list[Path]:
    """What every stage reads besides its config and data: this package's code and the
    scenario files."""
    scenarios = scenario.scenarios_dir(config.run.scenarios_dir)
    files = sorted(_PACKAGE.rglob("*.py")) + sorted(scenarios.rglob("*.xml"))
    return files + sorted(scenarios.rglob("*.sumocfg"))


def _digest(p: Path) -> str:
    with open(p, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()
