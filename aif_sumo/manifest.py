"""Make-style stages: each finished stage leaves `results/<run>/manifests/<stage>.json`, the
hash of what it read and the hashes of what it wrote.

What a stage reads: its config tables, the manifests of the stages it reads from (and so,
through them, their outputs), the scenarios and this package's code. A stage is up to date
when that hash is the one in its manifest and its outputs are still the files it wrote;
then `aif-sumo <stage>` does nothing. A changed config table reruns the stages that read
it and, through their new manifests, the stages after them only.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from aif_sumo import store
from aif_sumo.config import Config

_ALL = ("run", "sensor", "demos", "offline", "online", "baselines", "eval")
SECTIONS = {
    "demos": ("run", "sensor", "demos"),
    "offline": ("run", "sensor", "demos", "offline"),
    "online": ("run", "sensor", "demos", "offline", "online"),
    "baselines": ("run", "sensor", "online", "baselines"),  # the protocol is [online]'s
    "eval": ("run", "sensor", "online", "baselines", "eval"),
    "report": _ALL,
}
UPSTREAM = {
    "demos": (),
    "offline": ("demos",),
    "online": ("offline",),
    "baselines": (),
    "eval": ("online", "baselines"),
    "report": ("demos", "offline", "online", "baselines", "eval"),
}
_PACKAGE = Path(__file__).resolve().parent


def path(config: Config, stage: str) -> Path:
    return config.run_dir / "manifests" / f"{stage}.json"


def outputs(config: Config, stage: str) -> list[Path]:
    """The files a stage writes: its folder (hidden work files aside); the report's."""
    if stage == "report":  # and its replays' stills
        stills = sorted((config.run_dir / "replays").glob("*.png"))
        return [config.run_dir / "report.md", config.run_dir / "report.html", *stills]
    folder = config.run_dir / stage
    return sorted(
        p for p in folder.rglob("*")
        if p.is_file() and not any(part.startswith(".") for part in p.relative_to(folder).parts)
    )  # fmt: skip


def fingerprint(config: Config, stage: str) -> str:
    """The hash of everything `stage` reads."""
    h = hashlib.sha256(config.section_hash(*SECTIONS[stage]).encode())
    for up in UPSTREAM[stage]:
        p = path(config, up)
        h.update(p.read_bytes() if p.is_file() else f"no manifest of {up}".encode())
    for f in sources(config):
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def sources(config: Config) -> list[Path]:
    """What every stage reads besides its config and data: this package's code and the
    scenario files."""
    scenarios = Path(config.run.scenarios_dir)
    files = sorted(_PACKAGE.rglob("*.py")) + sorted(scenarios.rglob("*.xml"))
    return files + sorted(scenarios.rglob("*.sumocfg"))


def _digest(p: Path) -> str:
    with open(p, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def _written(config: Config, stage: str) -> dict[str, str]:
    return {str(p.relative_to(config.run_dir)): _digest(p) for p in outputs(config, stage)}


def up_to_date(config: Config, stage: str) -> bool:
    try:
        manifest = json.loads(path(config, stage).read_text())
    except (OSError, ValueError):
        return False
    return manifest.get("inputs") == fingerprint(config, stage) and manifest.get(
        "outputs"
    ) == _written(config, stage)


def record(config: Config, stage: str) -> None:
    """Write the manifest of `stage`, which has just finished."""
    manifest = {
        "stage": stage,
        "inputs": fingerprint(config, stage),
        "config": config.path,
        "seed": config.run.seed,
        "versions": store.versions(),
        "outputs": _written(config, stage),
    }
    store.write_text(path(config, stage), json.dumps(manifest, indent=2) + "\n")
