"""Replays: a test episode of a run, played again exactly as eval played it — headless, in
sumo-gui, or into an animated GIF of sumo-gui's screenshots (`aif-sumo replay`). The
report's stills are drawn from headless replays.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from aif_sumo import methods, store
from aif_sumo.config import Config, load_config
from aif_sumo.errors import InputError
from aif_sumo.rollout import Episode
from aif_sumo.scenario import find_scenario
from aif_sumo.sim import Simulation


def run_config(run: Path) -> Config:
    """The config a run was made with, as its eval stage recorded it."""
    run = Path(run)
    meta = store.read_meta(run / "eval" / "episodes.parquet")
    if not meta.get("config"):
        raise InputError(f"{run}/eval/episodes.parquet: no evaluated run; run `aif-sumo eval`")
    config = load_config(meta["config"])
    if config.run_dir.resolve() != run.resolve():
        raise InputError(f"{run}: its config {meta['config']} now writes to {config.run_dir}")
    return config


def replay(
    config: Config,
    method: str,
    scenario: str,
    seed: int,
    gui: bool = False,
    gif: Path | None = None,
    training_seed: int = 0,
) -> Episode:
    """Play test episode `seed` of `method` (its training run `training_seed`, if it is
    trained) in `scenario` again; with `gif`, in sumo-gui (a display is needed: Xvfb will
    do), every step's view saved into the GIF."""
    if method not in config.eval.methods:
        raise InputError(f"--method {method}: expected one of {', '.join(config.eval.methods)}")
    spec = find_scenario(config.run.scenarios_dir, scenario)
    played = methods.get(method, "--method")
    agent = played.frozen(config, len(spec.objects), training_seed)
    gui = gui or gif is not None
    with tempfile.TemporaryDirectory() as frames:
        with Simulation(
            spec, backend="traci" if gui else "libsumo", gui=gui, seed=config.run.seed
        ) as sim:
            if gif is not None:
                sim.record_frames(Path(frames))
            episode = played.test_episode(config, sim, agent, seed)
        if gif is not None:
            write_gif(sorted(Path(frames).glob("*.png")), Path(gif), spec.step_length_s)
    return episode


def write_gif(frames: list[Path], path: Path, step_s: float) -> None:
    """An animated GIF of `frames`, one per simulation step, in real time."""
    from PIL import Image  # matplotlib's own image library

    if not frames:
        raise InputError(f"{path}: sumo-gui saved no screenshots (is a display available?)")
    images = [Image.open(f).convert("P", palette=Image.Palette.ADAPTIVE) for f in frames]
    tmp = store.atomic_path(path)
    try:
        images[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=round(1000 * step_s),
            loop=0,
        )
        store.commit(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def recorded(config: Config, method: str, scenario: str, seed: int, training_seed: int = 0) -> dict:
    """The eval row of that episode (of the method's training run `training_seed`)."""
    import pyarrow.parquet as pq

    key = [("method", "=", method), ("scenario", "=", scenario), ("seed", "=", seed)]
    rows = pq.read_table(config.run_dir / "eval" / "episodes.parquet", filters=key).to_pylist()
    rows = [r for r in rows if r["training_seed"] in (None, training_seed)]
    if not rows:
        raise InputError(
            f"no eval episode of {method} (training run {training_seed}) in {scenario} with "
            f"seed {seed}"
        )
    return rows[0]
