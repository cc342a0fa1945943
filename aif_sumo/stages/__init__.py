"""The pipeline's stages, one record each: what it reads, what it writes, and what of it is
up to date.

Each stage is a module of its own (a thin command over the library) that imports no other
stage: it reads what the stages before it wrote, from disk. The record below is the whole
pipeline in one table; `aif-sumo <stage>` looks a stage up here.

Make-style, at the grain of the work: a stage is a list of tasks (`aif_sumo.plan`), each
keyed by what it reads. A finished stage leaves `results/<run>/manifests/<stage>.json`: the
key of every task, the digest of every input they read and the digest of every file the
stage wrote. A task is up to date when its key is the one in the manifest and its files are
still those written; `aif-sumo <stage>` runs only the tasks that are not, and keeps the rows
of the others. The stage's key (of all its tasks') names its work folder of finished
episodes (a stage stopped and run again with the same inputs goes on there) and stands in
the metadata of every Parquet file it writes.
"""

from __future__ import annotations

import hashlib
import importlib
import json
from dataclasses import dataclass
from pathlib import Path

from aif_sumo import plan, store
from aif_sumo.config import Config
from aif_sumo.executor import IN_PROCESS, Executor


@dataclass(frozen=True)
class Stage:
    name: str
    module: str  # aif_sumo.stages.<module>: its `run(config, executor, stale)`
    summary: str  # one line: what it makes
    reads: tuple[str, ...]  # the config tables it reads
    after: tuple[str, ...]  # the stages whose outputs it reads
    # what it writes, as patterns under results/<run>/; none: its folder <name>/ (hidden
    # work files aside)
    writes: tuple[str, ...] = ()
    # logs it writes in its folder for a user to read, which nothing downstream reads and no
    # manifest records (patterns under the folder): a run is up to date without them, so
    # they stay out of the committed results/
    logs: tuple[str, ...] = ()

    def run(self, config: Config, executor: Executor = IN_PROCESS, stale: set[str] | None = None):
        """Run the stage's tasks named in `stale` (None: all of them; the others' outputs and
        rows are kept); its summary comes back (`lines()`: what to tell the user)."""
        module = importlib.import_module(f"aif_sumo.stages.{self.module}")
        return module.run(config, executor, stale)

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
            p
            for p in folder.rglob("*")
            if p.is_file()
            and not any(part.startswith(".") for part in p.relative_to(folder).parts)
            and not any(p.relative_to(folder).match(log) for log in self.logs)
        )

    def tasks(self, config: Config) -> list[plan.Task]:
        return plan.tasks(config, self.name)

    def fingerprint(self, config: Config) -> str:
        """The key of the stage: the hash of its tasks' keys."""
        return plan.stage_key(config, self.name)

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

    def manifest(self, config: Config) -> dict:
        try:
            manifest = json.loads(self.manifest_path(config).read_text())
        except (OSError, ValueError):
            return {}
        return manifest if isinstance(manifest.get("tasks"), dict) else {}  # an older format

    def status(self, config: Config) -> dict[str, list[str]]:
        """What is not up to date: each stale task's name with why; the name "" when the
        stage must gather its files again although no task is stale (a task gone, fewer
        episodes, a file of the stage's changed). Empty: up to date."""
        manifest = self.manifest(config)
        if not manifest:
            return {t.name: ["never run"] for t in self.tasks(config)} or {"": ["never run"]}
        done, inputs = manifest["tasks"], manifest.get("inputs", {})
        recorded = manifest.get("outputs", {})
        written = self._written(config)
        changed = sorted(p for p, d in recorded.items() if written.get(p) != d)
        stale: dict[str, list[str]] = {}
        own = set()
        for task in self.tasks(config):
            own.update(task.outputs)
            entry = done.get(task.name)
            if entry is None:
                stale[task.name] = ["new"]
                continue
            why = []
            if entry.get("key") != task.key:
                why = [
                    f"{name} changed" for name, d in task.inputs.items() if inputs.get(name) != d
                ] or ["inputs changed"]
            seeds = task.params.get("seeds")
            if seeds is not None and entry.get("seeds", 0) < len(seeds):
                why.append(f"{len(seeds) - entry.get('seeds', 0)} more episodes")
            why += [
                f"{p} {'changed' if p in written else 'missing'}"
                for p in task.outputs
                if p in changed or p not in recorded
            ]
            if why:
                stale[task.name] = why
        shared = [p for p in changed if p not in own]
        if shared:  # a file of several tasks' rows: they all run again
            why = [f"{p} {'changed' if p in written else 'missing'}" for p in shared]
            return {t.name: stale.get(t.name, []) + why for t in self.tasks(config)} or {"": why}
        if not stale and manifest.get("key") != self.fingerprint(config):
            stale[""] = ["tasks gone or fewer episodes: the stage's files are gathered again"]
        return stale

    def unchanged(self, config: Config) -> set[str]:
        """The tasks whose rows in the stage's files are still good: their key is the one
        recorded, and those files are as written (a task may still be stale: it may have
        more episodes to play)."""
        manifest = self.manifest(config)
        recorded, written = manifest.get("outputs", {}), self._written(config)
        tasks = self.tasks(config)
        own = {p for t in tasks for p in t.outputs}
        if any(written.get(p) != d for p, d in recorded.items() if p not in own):
            return set()
        done = manifest.get("tasks", {})
        return {t.name for t in tasks if done.get(t.name, {}).get("key") == t.key}

    def up_to_date(self, config: Config) -> bool:
        return not self.status(config)

    def record(self, config: Config) -> None:
        """Write the manifest of the stage, which has just finished."""
        tasks = self.tasks(config)
        manifest = {
            "stage": self.name,
            "key": self.fingerprint(config),
            "config": config.path,
            "seed": config.run.seed,
            "versions": store.versions(),
            "tasks": {
                t.name: {
                    "key": t.key,
                    **({"seeds": len(t.params["seeds"])} if "seeds" in t.params else {}),
                }
                for t in tasks
            },
            "inputs": dict(sorted({k: v for t in tasks for k, v in t.inputs.items()}.items())),
            "outputs": self._written(config),
        }
        store.write_text(self.manifest_path(config), json.dumps(manifest, indent=2) + "\n")

    def _written(self, config: Config) -> dict[str, str]:
        return {str(p.relative_to(config.run_dir)): _digest(p) for p in self.outputs(config)}


TRAINING = ("demos", "offline", "online", "baselines")  # what a run playing models_of skips
STAGES = {
    s.name: s
    for s in (
        Stage(
            "demos",
            "demos",
            "expert demonstrations in SUMO",
            reads=("run", "sensor", "demos"),
            after=(),
        ),
        Stage(
            "offline",
            "offline",
            "the situation and First-Person models from the demonstrations",
            reads=("run", "sensor", "demos", "offline"),
            after=("demos",),
        ),
        Stage(
            "online",
            "online",
            "the Active First-Person agent learns in SUMO",
            reads=("run", "sensor", "protocol", "offline", "online"),
            after=("offline",),
            logs=("steps.parquet",),
        ),
        Stage(
            "baselines",
            "baselines",
            "the baselines learn in SUMO with the same budget",
            reads=("run", "sensor", "protocol", "baselines"),
            after=("demos",),
        ),
        Stage(
            "eval",
            "evaluate",
            "every method on every scenario's test seeds, learning frozen",
            reads=("run", "sensor", "protocol", "eval"),
            after=("online", "baselines"),
        ),
        Stage(
            "adapt",
            "adapt",
            "trained learners adapt to held-out roads, against learners "
            "from scratch; what they forget",
            reads=("run", "sensor", "protocol", "online", "baselines", "adapt"),
            after=("online", "baselines"),
        ),
        Stage(
            "report",
            "report",
            "Table 1, the figures and replays as Markdown and HTML",
            reads=(
                "run",
                "sensor",
                "demos",
                "protocol",
                "offline",
                "online",
                "baselines",
                "eval",
                "adapt",
            ),
            after=("demos", "offline", "online", "baselines", "eval", "adapt"),
            writes=("report.md", "report.html", "replays/*.png", "figures/*.png"),
        ),
    )
}


def _digest(p: Path) -> str:
    with open(p, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()
